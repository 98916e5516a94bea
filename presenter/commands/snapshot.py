"""`presenter snapshot STIMULUS --rig RIG --frame N --out DIR`: one PNG per physical buffer.

Preloads the stimulus into an offscreen EGL output built from the rig (its mode, eye transforms,
overlays; `--mode` overrides the mode) and writes exactly what each physical buffer receives for
stimulus frame N: `left.png` and `right.png` for quad-buffer, dual-projector and frame-sequential (two buffers),
`screen.png` for every single-buffer mode. The fixation spot is drawn when the rig shows it, and the
photodiode patch is in the state it has when frame N is shown in a trial that starts at frame 0.
Only frame N is decoded. `--frame 0,25,50` takes several frames (at most 64) and writes each into
`DIR/frame-00025/` and so on; the frames from the first to the last asked are decoded.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any

import cv2

from presenter.commands.inspect import add_stimulus_arguments, spec_from_args
from presenter.core import photodiode_white
from presenter.errors import OutputError, PresenterError, StimulusError
from presenter.gpu.overlays import OverlayState, fixation_spot
from presenter.gpu.preload import PreloadTask
from presenter.gpu.settings import OUTPUT_MODES, CompositorSettings, budget_bytes_from_rig
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.decode import StereoDecoder
from presenter.media.probe import probe
from presenter.output.offscreen import OffscreenOutput
from presenter.rig import Rig, load_rig, resolve_rig, with_mode
from protocol.util.command_line import add_command, add_json_option, frame_list, print_result, size_px

__all__ = ["register", "run"]

log = logging.getLogger(__name__)

_PROGRESS_BYTES = 8_000_000  # upload slice between progress updates


MAX_FRAMES = 64  # asked in one snapshot


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "snapshot",
        help="write what each output buffer receives for one stimulus frame, as PNGs",
        description=__doc__.split("\n\n")[0] + "\n\n" + __doc__.split("\n\n")[1],
        examples=[
            "presenter snapshot stimuli/grasp-01.stim.toml --rig offscreen --frame 12 --out /tmp/shots",
            "presenter snapshot grasp-01 --catalog stimuli --rig quad-buffer --size 1024x768 --frame 0 --out shots",
        ],
    )
    add_stimulus_arguments(parser)
    parser.add_argument("--rig", required=True, help="a rig file, or the name of a rig in rigs/ (e.g. offscreen)")
    parser.add_argument(
        "--frame",
        type=frame_list(MAX_FRAMES),
        required=True,
        metavar="N[,N...]",
        help="stimulus frame, 0-based (or several, comma-separated)",
    )
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the PNGs (created)")
    parser.add_argument("--mode", choices=OUTPUT_MODES, help="override the rig's output mode")
    parser.add_argument("--size", type=size_px(), metavar="WxH", help="buffer size, for rigs without [display] size_px")
    parser.add_argument("--no-verify", action="store_true", help="skip the manifest's frame checksums")
    add_json_option(parser, "print one JSON object (the stimulus, frames and files) instead of the files' paths")
    parser.set_defaults(func=run)


def _rig(args: argparse.Namespace) -> Rig:
    rig = load_rig(resolve_rig(args.rig))
    return with_mode(rig, args.mode) if args.mode else rig


def _overlays(rig: Rig, frame: int) -> OverlayState:
    return OverlayState(fixation=fixation_spot(rig.overlays.fixation), photodiode_white=photodiode_white(frame))


def _preload(output: OffscreenOutput, args: argparse.Namespace) -> str:
    probed = probe(spec_from_args(args))
    count = probed.description.frame_count
    frames: tuple[int, ...] = args.frame
    if frames[-1] >= count:
        raise StimulusError(
            f"stimulus {probed.description.stimulus_id!r}: --frame {frames[-1]}: expected 0..{count - 1}"
        )
    # only the frames shown are decoded and uploaded (seeking to the first): a quick look at any frame of a long clip
    decoder = StereoDecoder(probed, verify_checksums=not args.no_verify, frames=range(frames[0], frames[-1] + 1))
    description = decoder.description
    task = PreloadTask(output.residency, decoder)
    show = sys.stderr.isatty()
    while not task.step(_PROGRESS_BYTES, block=True):
        if show:
            sys.stderr.write(f"\rpreloading {description.stimulus_id}: {task.fraction_done:5.1%}")
    if show:
        sys.stderr.write(f"\rpreloading {description.stimulus_id}: done  \n")
    return description.stimulus_id


def run(args: argparse.Namespace) -> int:
    rig = _rig(args)
    settings = CompositorSettings.from_rig(rig, size_px=args.size)
    _mkdir(args.out)
    with OffscreenOutput(settings, budget_bytes=budget_bytes_from_rig(rig)) as output:
        stimulus_id = _preload(output, args)
        frames: tuple[int, ...] = args.frame
        written: list[str] = []
        for frame in frames:
            folder = args.out if len(frames) == 1 else args.out / f"frame-{frame:05d}"
            _mkdir(folder)
            output.render(StereoPlan.of(stimulus_id, frame - frames[0], _overlays(rig, frame)))
            for name, image in output.read_all().items():
                path = folder / f"{name}.png"
                if not cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
                    raise OutputError(f"writing '{path}' failed")
                written.append(str(path))
    log.info("snapshot of %r frames %s in mode %s", stimulus_id, frames, settings.mode)
    print_result(
        args, {"stimulus": stimulus_id, "frames": list(frames), "mode": settings.mode, "files": written}, written
    )
    return 0


def _mkdir(folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PresenterError(f"--out '{folder}': cannot create the folder: {exc.strerror}") from exc
