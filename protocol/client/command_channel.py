"""The client's command connection: one request at a time over a ZeroMQ DEALER to the presenter's ROUTER.

`CommandChannel.request` sends a command and returns its result; a refusal raises `CommandError`
(code, message, field, allowed). A request unanswered within its timeout raises `RequestTimeoutError`
naming the endpoint and command, and the DEALER is closed and recreated, so the next request reaches
a restarted presenter; replies that do not carry the current request's id are discarded. `time`
requests take the codec's lean path: their round trip bounds the clock offset they measure.
"""

from __future__ import annotations

import logging
import math
import time
from typing import NoReturn

import zmq

from protocol.client.curve_keys import ClientKeys
from protocol.client.sockets import check_timeout, connect_socket
from protocol.errors import ClientError, CommandError, RequestTimeoutError, ValidationError
from protocol.wire.codec import decode_reply, encode_request, encode_time_request, time_reply
from protocol.wire.commands import Command, Time
from protocol.wire.messages import ErrorReply, Reply, Request
from protocol.wire.results import Result

__all__ = ["CommandChannel"]

logger = logging.getLogger(__name__)


class CommandChannel:
    """The DEALER socket to one presenter's command endpoint, and the ids of the requests sent on it.

    Request ids go on rising across `open` / `close`, so a reply to a request of an earlier connection
    is never taken for a later one's."""

    def __init__(self, endpoint: str, *, curve: ClientKeys | None = None) -> None:
        self.endpoint = endpoint
        self.curve = curve
        self._context: zmq.Context[zmq.Socket[bytes]] | None = None
        self._dealer: zmq.Socket[bytes] | None = None
        self._receive_timeout: tuple[zmq.Socket[bytes], int] | None = None  # the dealer's RCVTIMEO
        self._last_id = 0

    @property
    def is_open(self) -> bool:
        return self._dealer is not None

    def open(self, context: zmq.Context[zmq.Socket[bytes]]) -> None:
        """Make the DEALER in `context` and connect it (asynchronously: the presenter may start later)."""
        self._context = context
        self._dealer = self._open_dealer()

    def close(self) -> None:
        """Close the DEALER (safe to call twice); the context stays its owner's."""
        if self._dealer is not None:
            self._dealer.close(linger=0)
        self._dealer = None
        self._receive_timeout = None
        self._context = None

    def _open_dealer(self) -> zmq.Socket[bytes]:
        if self._context is None:
            raise ClientError("PresenterClient is not connected: call connect() or use it in a with-block")
        dealer = self._context.socket(zmq.DEALER)
        dealer.setsockopt(zmq.LINGER, 0)
        if self.curve is not None:
            self.curve.apply(dealer)
        connect_socket(dealer, self.endpoint, "commands")
        return dealer

    def request(self, command: Command, timeout_s: float | None, *, default_s: float) -> Result:
        """Send `command` and return its result, waiting at most `timeout_s` (None: `default_s`) for the reply."""
        if self._dealer is None:
            raise ClientError(f"cannot send '{command.CMD}': the client is not connected (call connect())")
        timeout = default_s if timeout_s is None else check_timeout(f"request '{command.CMD}'", timeout_s)
        self._last_id += 1
        request_id = self._last_id
        # the lean path: its round trip bounds the clock offset (a Time carrying an estimate takes the full one)
        clock_sync = type(command) is Time and command.offset is None and command.uncertainty is None
        data = (
            encode_time_request(request_id) if clock_sync else encode_request(Request(id=request_id, command=command))
        )
        deadline = time.monotonic() + timeout
        try:
            self._dealer.send(data, zmq.NOBLOCK)
        except zmq.Again:
            self._time_out(command, request_id, timeout)
        wait_ms = math.ceil(timeout * 1000.0)
        while True:
            try:
                body = self._receive_reply(self._dealer, wait_ms)
            except zmq.Again:
                self._time_out(command, request_id, timeout)
            if clock_sync and (result := time_reply(body, request_id)) is not None:
                return result
            reply = self._match_reply(body, command, request_id)
            if reply is None:  # a stale reply: wait on for this one
                wait_ms = math.ceil((deadline - time.monotonic()) * 1000.0)
                if wait_ms <= 0:
                    self._time_out(command, request_id, timeout)
                continue
            if isinstance(reply, ErrorReply):
                error = reply.error
                raise CommandError(
                    f"presenter at {self.endpoint} refused '{command.CMD}' (request id {request_id}): {error.message}",
                    cmd=command.CMD,
                    request_id=request_id,
                    code=error.code,
                    reason=error.message,
                    field=error.field,
                    allowed=error.allowed,
                )
            return reply.result

    def _receive_reply(self, dealer: zmq.Socket[bytes], timeout_ms: int) -> bytes:
        """The body (last frame) of the next reply, waiting at most `timeout_ms`; zmq.Again if none came.

        A blocking receive with a receive timeout: one call per reply (a poll and then a receive cost
        a good part of a loopback round trip). The timeout is set only when it changes."""
        if self._receive_timeout != (dealer, timeout_ms):
            dealer.setsockopt(zmq.RCVTIMEO, timeout_ms)
            self._receive_timeout = (dealer, timeout_ms)
        body = dealer.recv()
        while dealer.getsockopt(zmq.RCVMORE):
            body = dealer.recv()
        return body

    def _match_reply(self, body: bytes, command: Command, request_id: int) -> Reply | None:
        """The reply to this request, or None for a stale one (another id)."""
        try:
            reply = decode_reply(body, type(command))
        except ValidationError as exc:
            if exc.request_id is not None and exc.request_id != request_id:
                logger.debug("discarding an invalid stale reply (request id %r): %s", exc.request_id, exc)
                return None
            raise ClientError(
                f"invalid reply to '{command.CMD}' (request id {request_id}) from {self.endpoint}: {exc}"
            ) from exc
        if reply.id is not None and reply.id != request_id:
            logger.debug("discarding a stale reply to request id %r while waiting for %d", reply.id, request_id)
            return None
        return reply  # an error reply without id answers the one request in flight

    def _time_out(self, command: Command, request_id: int, timeout: float) -> NoReturn:
        # A lost request's reply may still come: a fresh DEALER (new identity) never receives it.
        if self._dealer is not None:
            self._dealer.close(linger=0)
            self._dealer = None
        self._dealer = self._open_dealer()
        raise RequestTimeoutError(
            f"no reply from the presenter at {self.endpoint} to '{command.CMD}' (request id {request_id}) "
            f"within {timeout:g} s; the command connection was reset and the next request will try again"
        )
