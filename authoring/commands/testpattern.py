"""`authoring testpattern`: write the tagged test-pattern stimulus into a catalog.

Every eye-frame carries the machine-readable tag of `protocol.testpattern` (eye, frame index, check
value) and a readable L/R and frame number, so a presenter, a test or an operator at a rig can prove
which eye got which frame. The default is 10 s at 60 fps (it plays on the default 60 Hz rig) of
768x288 fields shown at 4:3; the paper's PAL case is `--fps 50 --frames-per-eye 500` on a 50 Hz rig.

FFV1 is written in 4:4:4 (`--pix-fmt yuv444p`, its default here): a colour sample per pixel, so a
row-interleaved pattern keeps each eye's colours apart (4:2:0 shares one colour sample between a
row of each eye, and `authoring demux` would give both eyes a mix of the two).
"""

from __future__ import annotations

import argparse
import logging
from fractions import Fraction
from pathlib import Path
from typing import Any

from authoring.export import CODECS, PIXEL_FORMATS, Encoding, write_stimulus
from protocol.stimulus import LAYOUTS, Layout, parse_aspect_text
from protocol.testpattern import iter_stereo_frames
from protocol.util.command_line import add_command, add_json_option, aspect_option, positive_int, print_result, size_px

log = logging.getLogger(__name__)

_DEFAULT_PIX_FMT = {"ffv1": "yuv444p"}  # the codec's own default otherwise


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "testpattern",
        help="write the tagged test-pattern stimulus into a catalog",
        description=__doc__,
        examples=[
            "authoring testpattern --catalog stimuli --fps 60 --frames-per-eye 30",
            "authoring testpattern --catalog made --id sbs --layout side-by-side --fps 60 --frames-per-eye 30",
            "authoring testpattern --catalog made --id pal --layout row-interleaved --codec ffv1 --fps 50 --aspect 4:3",
        ],
    )
    parser.add_argument("--catalog", required=True, type=Path, help="catalog folder (created if missing)")
    parser.add_argument("--id", default="testpattern", help="stimulus id (default: testpattern)")
    parser.add_argument(
        "--frames-per-eye",
        type=positive_int,
        default=600,
        metavar="N",
        help="frames per eye (default: 600 = 10 s at 60 fps)",
    )
    parser.add_argument(
        "--fps",
        default="60",
        help="frame rate, e.g. 50 or 30000/1001 (default: 60, which the "
        "default 60 Hz rig shows; a rate must divide the rig's refresh)",
    )
    parser.add_argument(
        "--size", type=size_px(), default=(768, 288), metavar="WxH", help="per-eye size (default: 768x288)"
    )
    parser.add_argument(
        "--aspect",
        type=aspect_option(parse_aspect_text),
        default=Fraction(4, 3),
        metavar="W:H",
        help="per-eye display aspect, W:H or W/H (default: 4:3, PAL fields)",
    )
    parser.add_argument("--codec", choices=CODECS, default="mjpeg", help="video codec (default: mjpeg)")
    parser.add_argument(
        "--pix-fmt",
        choices=sorted({fmt for formats in PIXEL_FORMATS.values() for fmt in formats}),
        help="pixel format: yuvj420p (mjpeg), yuv420p (h264, or ffv1), yuv444p (ffv1; its default here, "
        "each eye's colours kept apart in a row-interleaved frame)",
    )
    parser.add_argument(
        "--layout",
        choices=LAYOUTS,
        default="separate",
        help="stimulus layout (default: separate, two streams in one Matroska file); row-interleaved puts "
        "the left eye in even rows, frame-sequential shows the left eye first",
    )
    parser.add_argument("--overwrite", action="store_true", help="replace an existing stimulus of that id")
    add_json_option(parser)
    parser.set_defaults(func=run)


def _layout(kind: str) -> Layout:
    if kind == "row-interleaved":
        return Layout(kind="row-interleaved", left_rows="even")
    if kind == "frame-sequential":
        return Layout(kind="frame-sequential", first_eye="left")
    return Layout(kind=kind)  # type: ignore[arg-type]  # argparse restricted it to LAYOUTS


def run(args: argparse.Namespace) -> int:
    width, height = args.size
    written = write_stimulus(
        args.catalog,
        args.id,
        (left for left, _ in iter_stereo_frames(args.frames_per_eye, width, height)),
        (right for _, right in iter_stereo_frames(args.frames_per_eye, width, height)),
        fps=args.fps,
        layout=_layout(args.layout),
        encoding=Encoding(codec=args.codec, pix_fmt=args.pix_fmt or _DEFAULT_PIX_FMT.get(args.codec)),
        display_aspect=args.aspect,
        provenance={"source_recording": "synthetic test pattern (protocol.testpattern)"},
        overwrite=args.overwrite,
        catalog=args.catalog,
    )
    manifest = written.manifest
    result = {
        "id": manifest.id, "frames_per_eye": manifest.frame_count, "fps": manifest.fps, "eye_size": [width, height],
        "codec": args.codec, "layout": args.layout, "manifest": str(written.manifest_path),
    }  # fmt: skip
    print_result(
        args,
        result,
        f"wrote stimulus {manifest.id!r}: {manifest.frame_count} frames per eye at {manifest.fps:g} fps, "
        f"{width}x{height} per eye, {args.codec}, layout {args.layout} -> {written.manifest_path}",
    )
    return 0
