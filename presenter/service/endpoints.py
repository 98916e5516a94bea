"""One endpoint serves one presenter: `refuse_shared` is asked before `presenter.service.transport`
binds its sockets, so a second presenter cannot take a running one's controllers.

    refuse_shared("ipc:///run/mirrorstim/commands", "commands (ROUTER)")   # ServiceError, or None

tcp ports, abstract ipc names and inproc names refuse a second binder by themselves; an `ipc://` path
does not (ZeroMQ would take it over silently), so it is probed first; a stopped presenter's socket
file is left for the bind to replace. No zmq here: the probe is a plain Unix socket.
"""

from __future__ import annotations

import os
import socket
import stat

from presenter.service.errors import ServiceError

__all__ = ["PROBE_TIMEOUT_S", "refuse_shared"]

PROBE_TIMEOUT_S = 1.0  # an ipc path's listener accepts at once; a full backlog counts as a listener


def refuse_shared(endpoint: str, role: str) -> None:
    """ServiceError when binding `endpoint` would share it with another live binder, or take it from one.

    tcp ports, abstract ipc names (`ipc://@name`) and inproc names refuse a second binder by themselves
    (EADDRINUSE). An ipc path does not: ZeroMQ removes whatever file is there and binds anew, so a
    second presenter would silently take every new controller from the first (and a plain file at the
    path would be deleted). So the path is probed first: a socket file that something accepts a
    connection on is refused, as is a path that is not a socket; a socket file nobody listens on (a
    dead presenter's) is left for the bind to replace. tipc service addresses may be bound by several
    processes at once by design, so they are refused. Two presenters starting in the same instant can
    both pass the probe; the probe is for the usual case, a presenter still running."""
    kind, _, address = endpoint.partition("://")
    if kind == "tipc":
        raise ServiceError(
            f"cannot bind the {role} socket to {endpoint!r}: tipc addresses can be bound by several presenters at "
            "once; expected tcp://HOST:PORT or ipc://PATH"
        )
    if kind != "ipc" or address in ("", "*") or address.startswith("@"):
        return
    try:
        mode = os.stat(address).st_mode
    except OSError:  # nothing there, or nothing this process can see: the bind says what is wrong
        return
    if not stat.S_ISSOCK(mode):
        raise ServiceError(
            f"cannot bind the {role} socket to {endpoint!r}: '{address}' exists and is not a socket (binding would "
            "delete it); expected a free path, or the socket file a stopped presenter left"
        )
    probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    probe.settimeout(PROBE_TIMEOUT_S)
    try:
        probe.connect(address)
    except TimeoutError:
        pass  # its backlog is full: someone listens
    except (ConnectionRefusedError, FileNotFoundError):
        return  # a socket file nobody listens on: the bind replaces it
    except OSError:
        return  # a path too long for a socket and the like: the bind says what is wrong
    finally:
        probe.close()
    raise ServiceError(
        f"cannot bind the {role} socket to {endpoint!r}: a running process listens on '{address}' (another "
        "presenter?); stop it or choose another endpoint (a stopped presenter's socket file is replaced)"
    )
