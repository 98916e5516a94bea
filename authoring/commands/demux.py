"""`authoring demux IN --catalog DIR --id ID`: split a field-multiplexed recording into a stereo stimulus.

The input is one interlaced movie whose fields are the two cameras (the paper's PAL stream from a
stereo multiplexer: one eye in the even rows, the other in the odd rows). Each eye becomes one
stream of a two-stream Matroska stimulus with its manifest, added to the catalog: eyes of the
frame's width and half its height, one stereo pair per stored frame (the field rate is half a frame
apart per eye and is recorded in the provenance), shown at the stored frame's display aspect.
Prints a summary (id, frames, eye size, fps, display aspect, manifest).
"""

from __future__ import annotations

import argparse
from fractions import Fraction
from pathlib import Path
from typing import Any

from authoring.acquire.demux import FIELDS, demux
from authoring.errors import AcquisitionError
from authoring.export.encode import CODECS
from protocol.schema import parse_fraction_text
from protocol.stimulus import parse_aspect_text
from protocol.util.command_line import add_command, add_json_option, aspect_option, print_result
from protocol.util.progress import Progress

__all__ = ["positive_fraction", "register", "run"]


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "demux",
        help="split a field-multiplexed (interlaced, one eye per field) recording into a stereo stimulus",
        description=__doc__.split("\n\n", 1)[1],
        examples=[
            "authoring demux capture.avi --catalog stimuli --id grasp-recording",
            "authoring demux capture.avi --catalog stimuli --id grasp-recording --left-field bottom --aspect 4:3",
        ],
    )
    parser.add_argument("movie", metavar="IN", type=Path, help="the field-multiplexed movie")
    parser.add_argument("--catalog", type=Path, required=True, metavar="DIR", help="catalog folder (created)")
    parser.add_argument("--id", required=True, metavar="ID", help="the stimulus id (letters, digits, '.', '_', '-')")
    parser.add_argument("--left-field", choices=FIELDS, default="top",
                        help="the field that is the left eye: top (even rows, default) or bottom (odd rows)")  # fmt: skip
    parser.add_argument("--fps", metavar="RATE", help="stereo pairs per second (default: the file's frame rate)")
    parser.add_argument(
        "--aspect",
        type=aspect_option(parse_aspect_text),
        metavar="W:H",
        help="one eye's shown aspect, W:H or W/H (default: the frame's)",
    )
    parser.add_argument("--codec", choices=CODECS, default="mjpeg", help="the stimulus codec (default mjpeg)")
    parser.add_argument("--overwrite", action="store_true", help="replace a stimulus of that id")
    add_json_option(parser)
    parser.set_defaults(func=run)


def positive_fraction(text: str | None, option: str, allowed: str) -> Fraction | None:
    """An option's 'N' or 'N/D' as a positive Fraction (None when not given); one-line error otherwise."""
    if text is None:
        return None
    value = parse_fraction_text(text)
    if value is None or value <= 0:
        raise AcquisitionError(f"{option} {text!r}: expected {allowed}")
    return value


def run(args: argparse.Namespace) -> int:
    fps = positive_fraction(args.fps, "--fps", "a positive rate such as 25 or '30000/1001'")
    aspect = args.aspect
    with Progress(None, f"demux {args.id}", unit="pairs") as progress:

        def on_pair(done: int, total: int) -> None:
            progress.total = total
            progress.update(done - progress.done)

        written = demux(
            args.movie, catalog=args.catalog, stimulus_id=args.id, left_field=args.left_field, fps=fps,
            display_aspect=aspect, codec=args.codec, overwrite=args.overwrite, on_pair=on_pair,
        )  # fmt: skip
    manifest = written.manifest
    print_result(args, {
        "id": manifest.id, "frames": manifest.frame_count, "eye_size": list(manifest.eye_size),
        "fps": str(manifest.frame_rate), "display_aspect": str(manifest.display_aspect),
        "manifest": str(written.manifest_path),
    })  # fmt: skip
    return 0
