"""`presenter serve --rig RIG --catalog DIR`: present stimuli on network triggers until told to stop.

Binds a ZeroMQ ROUTER for commands and a PUB for events (127.0.0.1 unless the rig or the flags
say otherwise; `tcp://127.0.0.1:*` takes any free port), reads the catalog, and runs the service loop
(presenter.service.server) until a `shutdown` command, SIGINT or SIGTERM; then it stops a playing
trial, closes the session log and exits 0 (also when the log's disk is full: what could not be written
is counted, logged and published as `log` events). When ready it prints one line to stdout:

    presenter serve: ready; commands tcp://127.0.0.1:5555; events tcp://127.0.0.1:5556; log DIR/ses-..._events.tsv

so a script can wait for it instead of sleeping. The catalog is read again while serving on a
`rescan` command or SIGHUP (which also read the rig's `allowed_keys` again, where CURVE is on), or
whenever its files change with `--watch`. A launcher may close stdout after reading that line:
the exit status stays that of the shutdown (what is left to say is logged instead).
With `--mirror` or the rig's `[mirror] enabled = true` (window and fullscreen rigs), the operator gets one
more window that shows every buffer the subjects see, side by side, and a status line (stimulus, frame,
trial, state, missed refreshes); it never waits for a vsync, its keys are ignored, and closing it leaves
the service running (`[mirror] size_px` sets its size).
Protocol: protocol/PROTOCOL.md.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from pathlib import Path
from types import FrameType
from typing import Any

from presenter.commands import add_command
from presenter.gpu.settings import OUTPUT_MODES
from presenter.rig import CLOCK_KINDS, Rig, load_rig, resolve_rig, with_mode, with_overrides
from presenter.service.app import ServeOptions, build_service
from presenter.service.errors import ServiceError
from presenter.service.priority import PRIORITIES, frame_priority

__all__ = ["register", "rig_from_args", "run"]

log = logging.getLogger(__name__)

DEFAULT_LOG_DIR = Path("presenter-logs")
# The loop thread must get the GIL back quickly from decoder and writer threads (default: 5 ms).
SWITCH_INTERVAL_S = 0.0005
WATCH_S = 2.0  # serve --watch: how often the catalog's files are looked at


def _positive(text: str) -> int:
    value = int(text) if text.isdigit() else -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number >= 0")
    return value


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0.1 <= value <= 3600.0:
        raise argparse.ArgumentTypeError(f"{text!r}: expected seconds from 0.1 to 3600")
    return value


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "serve",
        help="present stimuli on ZeroMQ triggers from an experiment controller",
        description="\n\n".join(__doc__.split("\n\n")[1:]),
        examples=[
            "presenter serve --rig offscreen --catalog stimuli",
            "presenter serve --rig offscreen --catalog stimuli --clock virtual --log-dir logs --verify-tags 1",
            "presenter serve --rig lab2.toml --catalog /data/stimuli --commands tcp://0.0.0.0:5555 \\",
            "    --events tcp://0.0.0.0:5556",
            "presenter serve --rig lab2.toml --catalog /data/stimuli --mirror   # the operator's mirror window",
            "",
            "On any address but loopback the sockets use CURVE (encrypted; only allowed controllers get in),",
            "with keys the rig names. Make them once with `presenter curve-keys`:",
            "  presenter curve-keys --out keys                           # the presenter's pair",
            "  presenter curve-keys --out keys/controllers --name task   # one per controller (task.key_secret to it)",
            "and in lab2.toml:",
            "  [network]",
            '  secret_key = "keys/presenter.key_secret"          # relative to the rig file',
            '  allowed_keys = "keys/controllers"                 # the controllers NAME.key files',
            "A controller connects with keys/presenter.key and its own task.key_secret (protocol.client).",
        ],
    )
    parser.add_argument("--rig", required=True, help="a rig file, or the name of a rig in rigs/ (e.g. offscreen)")
    parser.add_argument("--catalog", type=Path, required=True, metavar="DIR", help="the catalog folder (catalog.toml)")
    parser.add_argument(
        "--commands", metavar="ENDPOINT", help="ROUTER endpoint (default: the rig's, tcp://127.0.0.1:5555)"
    )
    parser.add_argument("--events", metavar="ENDPOINT", help="PUB endpoint (default: the rig's, tcp://127.0.0.1:5556)")
    parser.add_argument(
        "--clock",
        choices=CLOCK_KINDS,
        help="virtual: deterministic lockstep (tests); paced: wall clock (offscreen, Xvfb); swap: a display's vsync",
    )
    parser.add_argument("--mode", choices=OUTPUT_MODES, help="override the rig's output mode")
    parser.add_argument(
        "--mirror", action="store_true",
        help="open the operator's mirror window: every buffer the subjects see and a status line (as the rig's "
             "[mirror] enabled = true; window and fullscreen rigs)",
    )  # fmt: skip
    parser.add_argument(
        "--log-dir", type=Path, default=DEFAULT_LOG_DIR, metavar="DIR",
        help=f"folder for the session's events.tsv (default: ./{DEFAULT_LOG_DIR})",
    )  # fmt: skip
    parser.add_argument(
        "--verify-tags", type=_positive, default=0, metavar="N",
        help="read back every N-th refresh of each trial and log the eye tags it shows (tests; costs time)",
    )  # fmt: skip
    parser.add_argument("--no-verify", action="store_true", help="skip the manifests' frame checksums when loading")
    parser.add_argument(
        "--watch", type=_seconds, nargs="?", const=WATCH_S, default=None, metavar="SECONDS",
        help=f"read the catalog again when catalog.toml or a listed file changes (checked every {WATCH_S:g} s or "
             "SECONDS); without it, the `rescan` command does that",
    )  # fmt: skip
    parser.add_argument(
        "--lsl", action="store_true",
        help="publish trial onsets, ends and missed refreshes as Lab Streaming Layer markers stamped with their "
             "flip times (needs the lsl extra: pip install 'mirrorstim[lsl]')",
    )  # fmt: skip
    parser.add_argument(
        "--priority", choices=PRIORITIES, default="normal",
        help="realtime: run the frame thread on SCHED_FIFO (Linux; needs CAP_SYS_NICE or an rtprio limit)",
    )  # fmt: skip
    parser.set_defaults(func=run)


def rig_from_args(args: argparse.Namespace) -> Rig:
    """The rig named by --rig, with --mode, --clock and --mirror applied (validated like the file)."""
    rig = load_rig(resolve_rig(args.rig))
    if args.mode:
        rig = with_mode(rig, args.mode)
    if args.clock:
        rig = with_overrides(rig, {"clock.kind": args.clock}, origin="--clock")
    if getattr(args, "mirror", False):
        rig = with_overrides(rig, {"mirror.enabled": True}, origin="--mirror")
    return rig


def run(args: argparse.Namespace) -> int:
    rig = rig_from_args(args)
    options = ServeOptions(
        rig=rig,
        catalog=args.catalog,
        commands=args.commands,
        events=args.events,
        log_dir=args.log_dir,
        verify_tags_every=args.verify_tags,
        verify_checksums=not args.no_verify,
        watch_s=args.watch,
        lsl=args.lsl,
    )
    service = build_service(options)
    try:
        used = frame_priority(args.priority)
    except ServiceError:
        service.close()
        raise
    log.info("frame thread priority: %s", used.text())

    def stop(signum: int, frame: FrameType | None) -> None:
        log.info("signal %s: shutting down", signal.Signals(signum).name)
        service.request_shutdown()

    def reload(signum: int, frame: FrameType | None) -> None:
        service.request_reload()

    previous = {signum: signal.signal(signum, stop) for signum in (signal.SIGINT, signal.SIGTERM)}
    previous[signal.SIGHUP] = signal.signal(signal.SIGHUP, reload)
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    log_path = service.event_log.events_path if service.event_log is not None else "none"
    say(
        f"presenter serve: ready; commands {service.transport.commands_endpoint}; "
        f"events {service.transport.events_endpoint}; log {log_path}"
    )
    try:
        service.run()
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    lost = service.event_log.lost_rows if service.event_log is not None else 0
    unwritten = f"; {lost} row(s) of it could not be written (stderr says why)" if lost else ""
    say(f"presenter serve: stopped after {service.refreshes} refreshes; log {log_path}{unwritten}")
    return 0


def say(line: str) -> None:
    """One line to stdout, flushed. A stdout the launcher has closed (a broken pipe) is replaced by
    /dev/null, so that neither this write nor the interpreter's flush at exit changes the exit status."""
    try:
        sys.stdout.write(line + "\n")
        sys.stdout.flush()
    except (BrokenPipeError, ValueError):  # ValueError: sys.stdout itself was closed
        log.info("stdout is closed; not printed: %s", line)
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            sys.stdout = open(os.devnull, "w", encoding="utf-8")  # noqa: SIM115 - lives until exit
        finally:
            os.close(devnull)
