"""Requests the service refuses, said: one WARNING line each and a `log` event for controllers, at most
a line a second per kind (`presenter.service.throttle`), so that a flood costs a line a second.

    refusals = Refusals(notice=service.notice)         # notice: log at WARNING and publish a `log` event
    refusals.request(sender, "bad_json", "request is not JSON: ...")        # malformed, oversize, envelope
    refusals.command(sender, "arm", "bad_rate", "stimulus 'tp25' at 25 fps ...")   # a command refused
    refusals.flush()                                   # each refresh: counts a flood left unsaid
    refusals.flush(final=True)                         # at shutdown: all of them

A kind is the sender (its connection), what was refused and the error code: a controller that polls
`play` while nothing is armed gets one line a second with the count, and another controller's own
refusals are still said at once. The lines name the controller (its hello name, else its connection),
its IP address where the transport knows it (tcp), the command and the reply's error:

    refused arm from controller 'task-a' (connection 0080000029) at 10.0.0.7 (bad_rate): stimulus 'tp25' ...
    refused arm from controller 'task-a' (connection 0080000029) at 10.0.0.7 (bad_rate): ... (480 such in the last 1.0 s)

(CURVE handshakes a key does not pass are said by `presenter.service.curve.RefusalLog`, with the same
throttle, from ZeroMQ's authenticator thread; the service loop publishes its lines as `log` events.)
"""

from __future__ import annotations

from collections.abc import Callable

from presenter.core import Controller
from presenter.service.throttle import MAX_KINDS, Said, Throttle
from protocol.wire import LogLevel

__all__ = ["Refusals"]

MESSAGE_CHARS = 600  # of the refused request's error in a line (a flood of long ones stays readable)


class Refusals:
    """Says refused requests (see the module docstring)."""

    def __init__(self, notice: Callable[[LogLevel, str], None], *, throttle: Throttle | None = None) -> None:
        self._notice = notice
        self._throttle = throttle if throttle is not None else Throttle()
        self._lines: dict[str, str] = {}  # kind -> its latest line, for a count that flush() says

    @property
    def total(self) -> int:
        return self._throttle.total

    def request(self, sender: Controller, peer: str, code: str, message: str) -> None:
        """A request refused before it reached a command: malformed, oversize or with a bad envelope."""
        self._refused(sender, peer, "a request", code, message)

    def command(self, sender: Controller, peer: str, command: str, code: str, message: str) -> None:
        """A command answered with an error."""
        self._refused(sender, peer, command, code, message)

    def flush(self, *, final: bool = False) -> None:
        """Say the counts a flood left unsaid once their second is over (all of them when `final`)."""
        for said in self._throttle.flush(final=final):
            self._say(said, self._lines.get(said.kind, said.kind))

    def _refused(self, sender: Controller, peer: str, what: str, code: str, message: str) -> None:
        kind = f"{sender.key.hex()} {what} {code}"
        where = f" at {peer}" if peer else ""
        text = message if len(message) <= MESSAGE_CHARS else message[:MESSAGE_CHARS] + "..."
        line = f"refused {what} from {sender.describe()}{where} ({code}): {text}"
        self._lines.pop(kind, None)
        self._lines[kind] = line
        if len(self._lines) > MAX_KINDS:
            del self._lines[next(iter(self._lines))]
        said = self._throttle.admit(kind)
        if said is not None:
            self._say(said, line)

    def _say(self, said: Said, line: str) -> None:
        if said.span_s is None:
            self._notice("warning", line)
        else:
            self._notice("warning", f"{line} ({said.count} such{said.since()})")
