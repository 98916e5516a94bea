"""`presenter inspect STIMULUS`: what a stimulus is and what it will take on the GPU, without GL.

Prints layout, frames, fps, per-eye size, display aspect, codec and pixel format, how the GPU stores
it (YUV planes or RGB) and the bytes it will take; `--json` prints one JSON object instead. STIMULUS
is a manifest, a movie or, with `--catalog DIR`, an id in that catalog. A movie without a
`<name>.stim.toml` beside it and without `--layout` is read as its file says: its Matroska
StereoMode, a layout hint in its name (-sbs, -tb, _lr, half-sbs, ...) or its two eye streams;
`inspect` shows what was detected and which stream became which eye. The stimulus options here are
shared with `snapshot` and `preview`.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from typing import Any

from presenter.gpu.residency import array_layers, eye_gpu_bytes, format_bytes, layers_per_chunk, stimulus_gpu_bytes
from presenter.media.frames import StimulusDescription
from presenter.media.probe import ProbedStimulus, probe
from presenter.media.spec import LAYOUT_KINDS, StimulusSpec, spec_from_path
from protocol.stimulus import COLOR_MATRICES, aspect_label, parse_aspect_text
from protocol.util.command_line import add_command, add_json_option, aspect_option

__all__ = ["add_stimulus_arguments", "describe", "register", "run", "spec_from_args"]

DRIVER_MAX_LAYERS = 2048  # GL_MAX_ARRAY_TEXTURE_LAYERS of llvmpipe and of most GPUs


def add_stimulus_arguments(parser: argparse.ArgumentParser) -> None:
    """STIMULUS and the options that say how to read a foreign movie."""
    parser.add_argument(
        "stimulus", metavar="STIMULUS", help="a .stim.toml manifest, a movie, or (with --catalog) an id"
    )
    parser.add_argument("--catalog", metavar="DIR", help="a catalog folder: STIMULUS is an id in it")
    parser.add_argument("--layout", choices=LAYOUT_KINDS, help="layout of a movie without manifest (default separate)")
    parser.add_argument("--right", metavar="PATH", help="the right eye's file (separate) or folder (image-folders)")
    parser.add_argument(
        "--left-rows", choices=("even", "odd"), default="even", help="row-interleaved: the left eye's rows"
    )
    parser.add_argument(
        "--first-eye", choices=("left", "right"), default="left", help="frame-sequential: the first eye"
    )
    parser.add_argument("--swap-eyes", action="store_true", help="a movie whose eyes are stored the other way round")
    parser.add_argument(
        "--aspect",
        type=aspect_option(parse_aspect_text),
        metavar="W:H",
        help="show each eye at this aspect (e.g. 16:9 for half-width side-by-side), whatever the file says",
    )
    parser.add_argument("--color-matrix", choices=COLOR_MATRICES, help="the YUV matrix, whatever the file says")
    parser.add_argument("--range", choices=("tv", "pc"), help="YUV range: tv (limited, 16-235) or pc (full)")
    parser.add_argument(
        "--8-bit",
        dest="to_8bit",
        action="store_true",
        help="10-, 12- and 16-bit movies: convert to 8 bits (half the memory; YUV dithered) instead of 16-bit planes",
    )


def spec_from_args(args: argparse.Namespace) -> StimulusSpec:
    movie_options: dict[str, Any] = {}
    if args.catalog is None and not str(args.stimulus).endswith(".stim.toml"):
        movie_options = {
            "right": args.right,
            "left_rows": args.left_rows,
            "first_eye": args.first_eye,
            "swap_eyes": args.swap_eyes,
        }
    spec = spec_from_path(args.stimulus, catalog=args.catalog, layout=args.layout, **movie_options)
    overrides: dict[str, Any] = {}
    if args.aspect is not None:
        overrides["display_aspect"] = args.aspect
    if args.color_matrix is not None:
        overrides["color_matrix"] = args.color_matrix
    if args.range is not None:
        overrides["color_range"] = "limited" if args.range == "tv" else "full"
    if args.to_8bit:
        overrides["to_8bit"] = True
    return replace(spec, **overrides) if overrides else spec


def describe(description: StimulusDescription, *, max_layers: int = DRIVER_MAX_LAYERS) -> dict[str, Any]:
    """The facts `inspect` prints, as a JSON-able dict."""
    pixels = description.pixels
    eye_pixels = pixels.width * pixels.height
    per_eye = eye_gpu_bytes(pixels, description.frame_count)
    depth = "R8" if pixels.bits == 8 else f"R16 ({pixels.bits}-bit samples)"
    rgb = "RGB8 (stored as RGBA8)" if pixels.bits == 8 else "RGB16 (stored as RGBA16)"
    planes = rgb if pixels.kind == "rgb" else f"Y/U/V {depth} planes, {pixels.subsampling}"
    return {
        "id": description.stimulus_id,
        "files": [str(path) for path in description.sources],
        "layout": description.layout,
        "swap_eyes": description.swap_eyes,
        "frames": description.frame_count,
        "fps": description.fps,
        "duration_s": round(description.duration_s, 6),
        "eye_size": [pixels.width, pixels.height],
        "display_aspect": round(description.display_aspect, 6),
        "codec": description.codec,
        "pixel_format": description.pixel_format,
        "gpu_planes": planes,
        "chroma_size": [pixels.chroma_width, pixels.chroma_height] if pixels.kind == "yuv" else None,
        "color_matrix": pixels.matrix if pixels.kind == "yuv" else None,
        "color_range": pixels.range if pixels.kind == "yuv" else None,
        "checksums": description.checksums,
        "gpu_bytes": stimulus_gpu_bytes(description),
        "gpu_bytes_per_eye": per_eye,
        "gpu_bytes_per_eye_pixel": per_eye / (eye_pixels * description.frame_count),
        "texture_arrays_per_eye": len(layers_per_chunk(description.frame_count, array_layers(pixels, max_layers))),
    }


def eye_streams(probed: ProbedStimulus) -> list[str]:
    """Which stored stream became which eye, and how the layout was told, for people."""
    lines = list(probed.spec.notes)
    for stream in probed.streams:
        where = f"video stream {stream.stream_index} of '{stream.source.path.name}'" if stream.stream_index is not None \
            else f"image folder '{stream.source.path}'"  # fmt: skip
        title = f" (titled {stream.title!r})" if stream.title else ""
        lines.append(f"{stream.source.role}: {where}{title}")
    return lines


def _table(facts: dict[str, Any]) -> str:
    size = facts["eye_size"]
    colour = f", {facts['color_matrix']} {facts['color_range']} range" if facts["color_matrix"] else ""
    lines = [
        ("id", facts["id"]),
        ("files", ", ".join(facts["files"])),
        ("layout", facts["layout"] + (" (eyes swapped in the file)" if facts["swap_eyes"] else "")),
        ("frames", f"{facts['frames']} per eye, {facts['fps']:g} fps, {facts['duration_s']:g} s"),
        ("eye size", f"{size[0]}x{size[1]}, {aspect_label(facts['display_aspect'])}"),
        ("codec", f"{facts['codec']}, {facts['pixel_format']}"),
        ("on the GPU", facts["gpu_planes"] + colour),
        ("GPU bytes", f"{format_bytes(facts['gpu_bytes'])} ({facts['gpu_bytes']} bytes; "
                      f"{facts['gpu_bytes_per_eye_pixel']:g} per eye pixel; "
                      f"{facts['texture_arrays_per_eye']} texture array(s) per eye)"),
        ("checksums", "yes (verified on load)" if facts["checksums"] else "none"),
        *(("streams" if k == 0 else "", line) for k, line in enumerate(facts.get("streams", []))),
    ]  # fmt: skip
    return "\n".join(f"{name:<11} {value}" for name, value in lines)


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "inspect",
        help="print a stimulus' layout, frames, sizes, codec and GPU bytes",
        description=__doc__.split("\n\n")[0],
        examples=[
            "presenter inspect stimuli/grasp-01.stim.toml",
            "presenter inspect pal.mkv --layout row-interleaved --left-rows odd",
            "presenter inspect grasp-01 --catalog stimuli --json",
        ],
    )
    add_stimulus_arguments(parser)
    add_json_option(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    probed = probe(spec_from_args(args))
    facts = describe(probed.description) | {"streams": eye_streams(probed)}
    sys.stdout.write((json.dumps(facts) if args.json else _table(facts)) + "\n")
    return 0
