"""What the client's two sockets share: connecting one to an endpoint, and checking a wait in seconds.

Both raise `ClientError` with a message naming the endpoint or the bad value and what is allowed.
"""

from __future__ import annotations

import math

import zmq

from protocol.errors import ClientError

__all__ = ["check_timeout", "connect_socket"]


def check_timeout(what: str, timeout_s: float) -> float:
    """`timeout_s` as a float, or ClientError naming `what` when it is not a finite number > 0."""
    if isinstance(timeout_s, bool) or not isinstance(timeout_s, (int, float)) or not 0 < timeout_s < math.inf:
        raise ClientError(f"{what} timeout_s = {timeout_s!r}: expected a finite number > 0 (seconds)")
    return float(timeout_s)


def connect_socket(sock: zmq.Socket[bytes], endpoint: str, role: str) -> None:
    """Connect `sock` to the presenter's `role` endpoint; closes it and raises ClientError if it cannot."""
    try:
        sock.connect(endpoint)
    except zmq.ZMQError as exc:
        sock.close(linger=0)
        raise ClientError(
            f"cannot connect to the presenter's {role} endpoint {endpoint!r}: {exc} "
            "(expected e.g. 'tcp://127.0.0.1:5555')"
        ) from exc
