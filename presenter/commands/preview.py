"""`presenter preview STIMULUS [--mode MODE] [--rig RIG] [--layout L]`: play a stimulus in a window.

Loads the stimulus onto the GPU and plays it in a loop in one resizable window, drawn by the rig's
compositor settings (mode, eye transforms, overlays; the rig's window kind and monitors are not used:
the preview is always one window). Keys: space play/pause, left/right arrows step a frame (paused),
e swap eyes, m cycle output modes, f toggle fullscreen, q or Esc quit. Two-buffer modes (quad-buffer,
dual-projector two-windows) show their two buffers side by side. Playback follows the display's
measured refresh (paced on the wall clock where there is no vsync, as under Xvfb).

For tests and demos, `--script` plays keys without a keyboard and `--screenshot-dir` keeps what the
window showed on each `shot` (its back buffer, read before the swap) as PNGs plus `shots.json`, which
says per shot the stimulus frame, mode, eyes and where each buffer lies in the window.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from presenter.commands import add_command
from presenter.commands.inspect import add_stimulus_arguments, spec_from_args
from presenter.core import photodiode_white
from presenter.errors import OutputError, PresenterError
from presenter.gpu.overlays import OverlayState, fixation_spot
from presenter.gpu.preload import PreloadTask
from presenter.gpu.settings import OUTPUT_MODES
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.decode import open_stimulus
from presenter.output.keys import PreviewState, ScriptStep, parse_script
from presenter.output.swap_clock import pick_clock
from presenter.output.window import WindowOutput
from presenter.rig import load_rig, resolve_rig, with_mode, with_overrides
from presenter.rig_schema import Rig

__all__ = ["register", "run"]

log = logging.getLogger(__name__)

_DEFAULT_RIG = "preview-window"
_PROGRESS_BYTES = 8_000_000  # upload slice between progress updates and window events


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "preview",
        help="play a stimulus in a window (space, arrows, e, m, f, q)",
        description=__doc__.split("\n\n")[0] + "\n\n" + __doc__.split("\n\n")[1],
        examples=[
            "presenter preview stimuli/grasp-01.stim.toml",
            "presenter preview pal.mkv --layout row-interleaved --mode anaglyph",
            "presenter preview grasp-01 --catalog stimuli --rig rigs/polarized-dual-projector.toml",
            "presenter preview grasp-01.stim.toml --script space,shot,e,shot --screenshot-dir /tmp/shots",
        ],
    )
    add_stimulus_arguments(parser)
    parser.add_argument("--rig", default=_DEFAULT_RIG, help=f"a rig file or the name of a rig in rigs/ (default {_DEFAULT_RIG})")
    parser.add_argument("--mode", choices=OUTPUT_MODES, help="start in this output mode (m cycles on from it)")
    parser.add_argument("--no-verify", action="store_true", help="skip the manifest's frame checksums")
    tests = parser.add_argument_group("scripted runs (tests, demos)")
    tests.add_argument("--script", metavar="TOKENS", type=_script,
                       help="comma-separated keys (space, left, right, e, m, f, q, escape), tick (draw a "
                            "refresh), shot (draw one and keep a screenshot), resize:WxH; quits at the end")  # fmt: skip
    tests.add_argument("--screenshot-dir", type=Path, metavar="DIR", help="where `shot` screenshots go (created)")
    tests.add_argument("--frames", type=int, metavar="N", help="quit after N refreshes")
    parser.set_defaults(func=run)


def _script(text: str) -> tuple[ScriptStep, ...]:
    try:
        return parse_script(text)
    except PresenterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def _rig(args: argparse.Namespace) -> Rig:
    rig = load_rig(resolve_rig(args.rig))
    if args.mode:
        rig = with_mode(rig, args.mode)
    if rig.clock.kind == "virtual":  # a virtual clock would spin: a window is paced or swapped
        rig = with_overrides(rig, {"clock.kind": "paced"}, origin="preview")
    return rig


def _preload(output: WindowOutput, args: argparse.Namespace) -> tuple[str, int, float]:
    decoder = open_stimulus(spec_from_args(args), verify_checksums=not args.no_verify)
    description = decoder.description
    task = PreloadTask(output.residency, decoder)
    show = sys.stderr.isatty()
    while not task.step(_PROGRESS_BYTES, block=True):
        output.poll()  # keep the window responsive while loading
        if show:
            sys.stderr.write(f"\rpreloading {description.stimulus_id}: {task.fraction_done:5.1%}")
    if show:
        sys.stderr.write(f"\rpreloading {description.stimulus_id}: done  \n")
    return description.stimulus_id, description.frame_count, description.fps


def _shot_record(output: WindowOutput, state: PreviewState, frame: int, vsync: int, index: int) -> dict[str, Any]:
    settings = output.settings
    return {
        "file": f"shot-{index:03d}.png",
        "frame": frame,
        "vsync": vsync,
        "mode": settings.mode,
        "swap_eyes": settings.swap_eyes,
        "playing": state.playing,
        "fullscreen": output.fullscreen,
        "window_size_px": list(output.window_size()),
        "buffer_size_px": list(settings.size_px),
        "surfaces": {route.surface: list(route.viewport_px) for route in output.layout.routes},
    }


def _make_folder(folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PresenterError(f"--screenshot-dir '{folder}': cannot create the folder: {exc.strerror}") from exc


def _write_shots(folder: Path, shots: list[tuple[np.ndarray, dict[str, Any]]]) -> None:
    for image, record in shots:
        path = folder / record["file"]
        if not cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
            raise OutputError(f"writing '{path}' failed")
        sys.stdout.write(f"{path}\n")
    (folder / "shots.json").write_text(json.dumps([record for _, record in shots], indent=1) + "\n", encoding="utf-8")


def _apply(output: WindowOutput, before: PreviewState, after: PreviewState) -> None:
    """Carry a state change into the window: mode, eyes, fullscreen."""
    if (after.mode, after.swap_eyes) != (before.mode, before.swap_eyes):
        output.settings = dataclasses.replace(output.settings, mode=after.mode, swap_eyes=after.swap_eyes)
        log.info("preview: mode %s, eyes %s", after.mode, "swapped" if after.swap_eyes else "as stored")
    if after.fullscreen != before.fullscreen:
        output.set_fullscreen(after.fullscreen)


def run(args: argparse.Namespace) -> int:
    if args.script and any(step.shot for step in args.script) and args.screenshot_dir is None:
        raise PresenterError("--script has shot tokens: expected --screenshot-dir DIR for the screenshots")
    if args.frames is not None and args.frames < 1:
        raise PresenterError(f"--frames {args.frames}: expected >= 1")
    rig = _rig(args)
    if args.screenshot_dir is not None:
        _make_folder(args.screenshot_dir)
    script = list(args.script or ())
    shots: list[tuple[np.ndarray, dict[str, Any]]] = []
    with WindowOutput(rig, preview=True, title="mirrorstim preview") as output:
        stimulus_id, frame_count, fps = _preload(output, args)
        # A preview plays at the desktop's rate, whatever the rig says (a mismatch is logged, not refused).
        clock = pick_clock(rig, output, allow_refresh_mismatch=True).clock
        fixation = fixation_spot(rig.overlays.fixation)
        state = PreviewState.start(
            frame_count=frame_count, frames_per_vsync=fps * clock.period_s, mode=output.settings.mode,
            swap_eyes=output.settings.swap_eyes, vsync=clock.next_vsync().vsync,
        )  # fmt: skip
        refreshes = 0
        while True:
            step = script.pop(0) if script else None
            if step is not None and step.resize_px is not None:
                output.set_window_size(step.resize_px)
            keys = output.poll() + list(step.keys if step is not None else ())
            target = clock.next_vsync()
            before = state
            for key in keys:
                state = state.on_key(key, vsync=target.vsync)
            if state.quit or output.should_close:
                break
            _apply(output, before, state)
            frame = state.frame_at(target.vsync)
            overlays = OverlayState(fixation=fixation, photodiode_white=photodiode_white(frame))
            output.render(StereoPlan.of(stimulus_id, frame, overlays))
            if step is not None and step.shot:
                shots.append((output.read_window(), _shot_record(output, state, frame, target.vsync, len(shots))))
            clock.swap()
            refreshes += 1
            if (args.script and not script) or (args.frames is not None and refreshes >= args.frames):
                break
    if shots:
        _write_shots(args.screenshot_dir, shots)
    log.info("preview of %r: %d refreshes", stimulus_id, refreshes)
    return 0
