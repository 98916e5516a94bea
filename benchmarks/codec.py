"""Benchmark: the wire codec alone (no sockets): microseconds per encode and decode of typical messages.

What a command's round trip spends in `protocol.wire.codec`: the controller encodes a request and decodes
the reply, the presenter decodes the request and encodes the reply, and events are encoded once and
decoded by each subscriber. Each figure is the best of `--repeats` timings of `--number` calls (the
best is the least disturbed by other work on a shared machine), in microseconds per call.
"""

from __future__ import annotations

import json
import subprocess
import sys
import timeit
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def cases() -> dict[str, Callable[[], object]]:
    """name -> a call that does one codec operation on a typical message."""
    from protocol.wire import (
        Arm,
        FixationState,
        FrameShown,
        OkReply,
        Play,
        PlayResult,
        Request,
        Status,
        StatusResult,
        codec,
    )

    fixation = FixationState(visible=True, x=0.0, y=0.0, radius=0.01, luminance=1.0, dim_luminance=0.3, dimmed=False)
    status = StatusResult(
        state="playing", t=1234.5678, vsync=74074, refresh_hz=60.0, trial_id=17, stimulus="grasp-01", frame=12,
        loaded=tuple(f"grasp-{i:02d}" for i in range(20)), loading=(), missed_refreshes=0, fixation=fixation,
        owner="task",
    )  # fmt: skip
    play = Request(id=41, command=Play(trial_id=17, at=1234.5))
    arm = Request(id=40, command=Arm(stimulus="grasp-01", trial_id=17))
    status_request = Request(id=42, command=Status())
    play_reply = OkReply(id=41, result=PlayResult(trial_id=17, t_receipt=1234.4, target_vsync=74070, t_target=1234.5))
    status_reply = OkReply(id=42, result=status)
    frame = FrameShown(seq=99, t=1234.5, trial_id=17, frame=12, loop=0, position=12, vsync=74074, t_flip=1234.5)
    play_bytes, arm_bytes = codec.encode_request(play), codec.encode_request(arm)
    status_request_bytes = codec.encode_request(status_request)
    play_reply_bytes, status_reply_bytes = codec.encode_reply(play_reply), codec.encode_reply(status_reply)
    topic, frame_bytes = codec.encode_event(frame)
    return {
        "encode_request play": lambda: codec.encode_request(play),
        "decode_request play": lambda: codec.decode_request(play_bytes),
        "decode_request arm": lambda: codec.decode_request(arm_bytes),
        "decode_request status": lambda: codec.decode_request(status_request_bytes),
        "encode_reply play": lambda: codec.encode_reply(play_reply),
        "decode_reply play": lambda: codec.decode_reply(play_reply_bytes, Play),
        "encode_reply status": lambda: codec.encode_reply(status_reply),
        "decode_reply status": lambda: codec.decode_reply(status_reply_bytes, Status),
        "encode_event frame": lambda: codec.encode_event(frame),
        "decode_event frame": lambda: codec.decode_event(topic, frame_bytes),
    }


def measure(number: int, repeats: int) -> dict[str, float]:
    """name -> best microseconds per call."""
    return {
        name: min(timeit.repeat(call, number=number, repeat=repeats)) / number * 1e6 for name, call in cases().items()
    }


# The measuring child: this file loaded (it imports nothing of the project at its top) with the checkout
# to measure first on sys.path, so that its protocol package is the one timed.
CHILD = (
    "import json, runpy, sys; sys.path.insert(0, sys.argv[1]); "
    "print(json.dumps(runpy.run_path(sys.argv[2])['measure'](int(sys.argv[3]), int(sys.argv[4]))))"
)


def measure_checkout(root: Path, number: int, repeats: int) -> dict[str, float]:
    """`measure` run in a fresh interpreter on the protocol package of the checkout `root`."""
    argv = [sys.executable, "-c", CHILD, str(root.resolve()), str(Path(__file__).resolve()), str(number), str(repeats)]
    done = subprocess.run(argv, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"measuring the codec of {root} failed ({done.returncode}): {done.stderr[-2000:]}")
    figures: dict[str, float] = json.loads(done.stdout)
    return figures


def main(argv: list[str] | None = None) -> int:
    # imported here, not at the top: the child (CHILD) loads this file with another checkout's protocol
    from protocol.util.command_line import add_json_option, positive_int, script_parser

    parser = script_parser(
        __file__,
        description=__doc__.splitlines()[0],
        examples=[
            ".venv/bin/python benchmarks/codec.py                      # this checkout",
            ".venv/bin/python benchmarks/codec.py --root /tmp/other    # another checkout (before/after, same run)",
            ".venv/bin/python benchmarks/codec.py --json               # one JSON object instead of the table",
        ],
    )
    parser.add_argument("--root", type=Path, default=ROOT,
                        help="the checkout whose protocol package is measured (default: this one)")  # fmt: skip
    parser.add_argument("--number", type=positive_int, default=2000, help="calls per timing (default 2000)")
    parser.add_argument("--repeats", type=positive_int, default=15,
                        help="timings per case; the best is kept (default 15)")  # fmt: skip
    add_json_option(parser, "print one JSON object")
    args = parser.parse_args(argv)
    figures = measure_checkout(args.root, args.number, args.repeats)
    if args.json:
        print(json.dumps({"root": str(args.root), "us_per_call": figures}))
        return 0
    print(f"codec, {args.root}: best of {args.repeats} x {args.number} calls, microseconds per call")
    for name, us in figures.items():
        print(f"  {name:<24} {us:8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
