"""`authoring record LEFT RIGHT --catalog DIR --id ID`: record two cameras into a stereo stimulus.

LEFT and RIGHT are capture sources: an OpenCV device index (`0`), a movie file, or a stream URL
(`rtsp://...`). Each is read in its own thread and timestamped (devices and URLs on arrival, files
by their frames' presentation times; `--clock` overrides), and frames are paired by nearest
timestamp within half a frame, the left camera's clock leading. A dropped frame repeats that eye's
previous frame (the stimulus keeps real time), a duplicated frame is left out; both are reported,
with the offset between the cameras. The result is a two-stream M-JPEG Matroska stimulus with its
manifest (the pairing report in its provenance), added to the catalog.

Recording runs until a source ends, `--seconds` or `--pairs` is reached, or Ctrl-C (which keeps what
was recorded). `--preview` shows both cameras side by side in a window while recording (closing it
stops the recording). Prints a summary: the stimulus and the pairing report.
"""

from __future__ import annotations

import argparse
import signal
from pathlib import Path
from typing import Any

from authoring.acquire.capture import CLOCKS, open_source
from authoring.acquire.record import record
from authoring.commands.demux import positive_fraction
from authoring.commands.signals import stop_on_signals
from authoring.errors import AcquisitionError
from protocol.util.command_line import add_command, add_json_option, positive_int, print_result
from protocol.util.progress import Progress

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "record",
        help="record two capture sources (cameras, files, URLs) into a stereo stimulus",
        description=__doc__.split("\n\n", 1)[1],
        examples=[
            "authoring record 0 1 --catalog stimuli --id grasp-take1 --seconds 10 --fps 25 --preview",
            "authoring record left.mkv right.mkv --catalog stimuli --id grasp-take1",
        ],
    )
    parser.add_argument("left", metavar="LEFT", help="the left camera: device index, movie file or URL")
    parser.add_argument("right", metavar="RIGHT", help="the right camera: device index, movie file or URL")
    parser.add_argument("--catalog", type=Path, required=True, metavar="DIR", help="catalog folder (created)")
    parser.add_argument("--id", required=True, metavar="ID", help="the stimulus id (letters, digits, '.', '_', '-')")
    parser.add_argument("--fps", metavar="RATE", help="stereo pairs per second (default: the left source's rate)")
    parser.add_argument("--seconds", type=float, metavar="S", help="stop after S seconds of recording")
    parser.add_argument("--pairs", type=positive_int, metavar="N", help="stop after N stereo pairs")
    parser.add_argument(
        "--clock", choices=CLOCKS, help="timestamps: media (the file's) or arrival (default per source)"
    )
    parser.add_argument("--preview", action="store_true", help="show both cameras in a window while recording")
    parser.add_argument("--overwrite", action="store_true", help="replace a stimulus of that id")
    add_json_option(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    fps = positive_fraction(args.fps, "--fps", "a positive rate such as 25 or '30000/1001'")
    if args.seconds is not None and not args.seconds > 0:
        raise AcquisitionError(f"--seconds {args.seconds}: expected a positive duration")
    left, right = open_source(args.left, clock=args.clock), open_source(args.right, clock=args.clock)
    with stop_on_signals(signal.SIGINT) as stop, Progress(args.pairs, f"record {args.id}", unit="pairs") as progress:
        window = None
        if args.preview:
            from authoring.acquire.preview import PreviewWindow  # glfw only when asked for

            window = PreviewWindow(f"authoring record {args.id}", left.size)

        def on_pair(count: int, left_rgb: Any, right_rgb: Any) -> None:
            progress.update(count - progress.done)
            if window is not None and not window.show(left_rgb, right_rgb):
                stop.set()

        try:
            recording = record(
                left, right, catalog=args.catalog, stimulus_id=args.id, fps=fps, max_pairs=args.pairs,
                duration_s=args.seconds, overwrite=args.overwrite, stop=stop, on_pair=on_pair,
            )  # fmt: skip
        finally:
            if window is not None:
                window.close()
    manifest = recording.written.manifest
    print_result(args, {
        "id": manifest.id, "frames": manifest.frame_count, "eye_size": list(manifest.eye_size),
        "fps": str(recording.fps), "manifest": str(recording.written.manifest_path),
        "pairing": recording.report.summary(),
    })  # fmt: skip
    return 0
