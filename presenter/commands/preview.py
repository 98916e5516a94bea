"""`presenter preview STIMULUS [--mode MODE] [--rig RIG] [--layout L]`: play a stimulus in a window.

Loads the stimulus onto the GPU and plays it in a loop in one resizable window, drawn by the rig's
compositor settings (mode, eye transforms, overlays; the rig's window kind and monitors are not used:
the preview is always one window). Keys: space play/pause, left/right arrows step a frame (paused),
e swap eyes, m cycle output modes, f toggle fullscreen, i hide/show the status line, h or ? show the
keys, q or Esc quit; c selects an eye's corner, w a s d move it 1 px (W A S D: 10 px), shown at once,
and k writes the eyes' corners into the rig file as `corners_px` (the rest of the file kept); every
key press is printed (`key e: swap eyes -> eyes swapped`). The window
title and a line along the window's bottom say the stimulus, the frame (from 0) and frame count,
playing or paused, the mode, the eyes and the missed refreshes; two-buffer modes (quad-buffer,
dual-projector two-windows) show their two buffers side by side, each labelled. Playback follows the display's
measured refresh (paced on the wall clock where there is no vsync, as under Xvfb), through the
presenter's own core and scheduler: the keys are a controller's commands
(`presenter.output.keyboard.PreviewController`), so each refresh shows the frame, hold and photodiode
patch the presenter would (a rate that does not divide the refresh is resampled, as a rig with
`allow_resample` would).

For tests and demos, `--script` plays keys without a keyboard and `--screenshot-dir` keeps what the
window showed on each `shot` (its back buffer, read before the swap, text included) as PNGs plus
`shots.json`, which says per shot the stimulus frame, the photodiode patch, mode, eyes, where each
buffer lies in the window, the title, the status line and where each text box was drawn.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from presenter.commands.inspect import add_stimulus_arguments, spec_from_args
from presenter.core import (
    Answer,
    Clock,
    FramePlan,
    Pacing,
    PresenterCore,
    Received,
    Scheduler,
    StimulusInfo,
)
from presenter.errors import OutputError, PresenterError
from presenter.gpu.preload import PreloadTask
from presenter.gpu.settings import OUTPUT_MODES
from presenter.media.decode import open_stimulus
from presenter.output.corner_nudge import CornerNudge
from presenter.output.keyboard import (
    CORNER_ACTIONS,
    KEY_HELP,
    PreviewCommand,
    PreviewController,
    ScriptStep,
    action_for_key,
    key_help_lines,
    parse_script,
)
from presenter.output.status_line import SteadyThrottle, overlay_boxes
from presenter.output.swap_clock import pick_clock
from presenter.output.window import WindowOutput
from presenter.rig import RIGS_DIR, Rig, core_config, load_rig, resolve_rig, with_mode, with_overrides
from presenter.rig.corners_file import write_corners
from presenter.rig.geometry import region_size
from presenter.service.output_port import OutputPort
from protocol.util.atomic_files import write_file
from protocol.util.command_line import add_command, positive_int
from protocol.util.json_files import dumps

__all__ = ["register", "run"]

log = logging.getLogger(__name__)

_DEFAULT_RIG = "preview-window"
_PROGRESS_BYTES = 8_000_000  # upload slice between progress updates and window events
_TITLE = "mirrorstim preview"
TITLE_INTERVAL_S = 0.25  # the title's frame number changes at most this often (setting a title is slow)


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "preview",
        help="play a stimulus in a window (space, arrows, e, m, f, i, h, q; c, w a s d, k: corners)",
        description=__doc__.split("\n\n")[0] + "\n\n" + __doc__.split("\n\n")[1],
        examples=[
            "presenter preview stimuli/grasp-01.stim.toml",
            "presenter preview pal.mkv --layout row-interleaved --mode anaglyph",
            "presenter preview grasp-01 --catalog stimuli --rig rigs/polarized-dual-projector.toml",
            "presenter preview grasp-01.stim.toml --script space,shot,e,shot --screenshot-dir /tmp/shots",
            "presenter preview grasp-01 --catalog stimuli --rig lab.toml    # c, then d/D: move a corner; k keeps it",
        ],
    )
    add_stimulus_arguments(parser)
    parser.add_argument(
        "--rig", default=_DEFAULT_RIG, help=f"a rig file or the name of a rig in rigs/ (default {_DEFAULT_RIG})"
    )
    parser.add_argument("--mode", choices=OUTPUT_MODES, help="start in this output mode (m cycles on from it)")
    parser.add_argument("--no-verify", action="store_true", help="skip the manifest's frame checksums")
    tests = parser.add_argument_group("scripted runs (tests, demos)")
    tests.add_argument("--script", metavar="TOKENS", type=_script,
                       help="comma-separated keys (space, left, right, e, m, f, i, h, ?, q, escape, c, w, a, s, d, W, A, S, D, k), tick "
                            "(draw a refresh), shot (draw one and keep a screenshot), resize:WxH; quits at the end")  # fmt: skip
    tests.add_argument("--screenshot-dir", type=Path, metavar="DIR", help="where `shot` screenshots go (created)")
    tests.add_argument("--refreshes", type=positive_int, metavar="N", help="quit after N refreshes")
    parser.set_defaults(func=run)


def _script(text: str) -> tuple[ScriptStep, ...]:
    try:
        return parse_script(text)
    except PresenterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def _rig(args: argparse.Namespace) -> Rig:
    rig = load_rig(args.rig_path)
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


def _shot_record(
    output: WindowOutput, preview: PreviewController, plan: FramePlan, index: int, text: dict[str, Any]
) -> dict[str, Any]:
    settings = output.settings
    return {
        "file": f"shot-{index:03d}.png",
        "frame": plan.left_frame,
        "photodiode": plan.photodiode,
        "vsync": plan.vsync,
        "mode": settings.mode,
        "swap_eyes": settings.swap_eyes,
        "playing": preview.playing,
        "fullscreen": output.fullscreen,
        "window_size_px": list(output.window_size()),
        "buffer_size_px": list(settings.size_px),
        "surfaces": {route.surface: list(route.viewport_px) for route in output.layout.routes},
        "title": output.title,
        **text,
    }


def say(line: str) -> None:
    sys.stdout.write(line + "\n")
    sys.stdout.flush()


class _PreviewPort(OutputPort):
    """The scheduler's `LoopPort` for the preview: the commands are the controller's (keys), the
    images the window's; the shot of a scripted refresh is read before its image is queued."""

    def __init__(
        self, output: WindowOutput, preview: PreviewController, clock: Clock, *, rig_path: Path, display_aspect: float
    ) -> None:
        super().__init__(output)
        self.window = output
        self.preview = preview
        self.clock = clock
        self.rig_path = rig_path  # where k writes the corners
        self.nudge = CornerNudge(display_aspect=display_aspect)
        self.scheduler: Scheduler | None = None
        self.shoot = False  # keep a screenshot of this refresh
        self.shots: list[tuple[np.ndarray, dict[str, Any]]] = []
        self.title = SteadyThrottle(interval_s=TITLE_INTERVAL_S)

    def receive(self) -> Received | None:
        command = self.preview.take()
        if command is None:
            return None
        now = self.clock.now()
        return Received(command=command, t_received=now, act=lambda: self._act(command, now))

    def _act(self, command: PreviewCommand, now: float) -> Answer:
        scheduler = self.scheduler
        target = self.clock.next_vsync() if scheduler is None else scheduler.next_target()
        before = (self.preview.mode, self.preview.swap_eyes, self.preview.fullscreen)
        key = self.preview.key
        if self.preview.act(command, now=now, target=target):
            self._apply_view(before)
            if scheduler is not None:
                scheduler.forget_images()  # drawn with the old settings
        if key is not None and command in CORNER_ACTIONS:
            say(f"key {key}: {KEY_HELP[command]} -> {self._corner_key(command, key)}")
            if scheduler is not None:
                scheduler.forget_images()  # drawn with the old corners
        elif key is not None and command in KEY_HELP:
            say(f"key {key}: {KEY_HELP[command]} -> {self.preview.outcome(command)}")
            if command == "keys" and self.preview.show_keys:
                for line in key_help_lines():
                    say(f"  {line}")
        return Answer(accepted=True, send=lambda: None)

    def _corner_key(self, command: PreviewCommand, key: str) -> str:
        """Carry out a corner key (presenter.output.corner_nudge); what it did, in words."""
        nudge, settings = self.nudge, self.window.settings
        if command == "next-corner":
            return nudge.next_corner(settings)
        if command == "nudge-corner":
            said = nudge.move(settings, key)
            self.window.settings = nudge.applied(settings)
            return said
        if not nudge.corners:
            return "no corner moved: nothing written"
        if self.rig_path.resolve().parent == RIGS_DIR:
            return f"not written: '{self.rig_path}' is a rig shipped in rigs/ (copy it, preview with --rig COPY)"
        layout = "spanning" if settings.dual_projector == "spanning" else "two-windows"
        try:
            write_corners(self.rig_path, nudge.corners, moved_in=region_size(settings.mode, layout, settings.size_px))
        except PresenterError as exc:
            return f"not written: {exc}"
        return f"written into '{self.rig_path}': " + ", ".join(
            f"[eyes.{eye}] corners_px = {[list(point) for point in points]}" for eye, points in nudge.corners.items()
        )

    def _apply_view(self, before: tuple[str, bool, bool]) -> None:
        """Carry a view change into the window: mode, eyes, fullscreen."""
        preview, output = self.preview, self.window
        if (preview.mode, preview.swap_eyes) != before[:2]:
            output.settings = dataclasses.replace(output.settings, mode=preview.mode, swap_eyes=preview.swap_eyes)
            log.info("preview: mode %s, eyes %s", preview.mode, "swapped" if preview.swap_eyes else "as stored")
        if preview.fullscreen != before[2]:
            output.set_fullscreen(preview.fullscreen)

    def wait(self, timeout_s: float) -> None:
        time.sleep(timeout_s)

    def spin(self, timeout_s: float) -> None:
        time.sleep(0)

    def upload(self, deadline: float | None) -> None:
        pass  # the stimulus was preloaded

    def image_final(self, plan: FramePlan) -> None:
        text = self._draw_text(plan)
        if self.shoot:
            record = _shot_record(self.window, self.preview, plan, len(self.shots), text)
            self.shots.append((self.window.read_window(), record))

    def _draw_text(self, plan: FramePlan) -> dict[str, Any]:
        """The title, and the buffer labels, the status line and the keys over the window (not its surfaces)."""
        preview, output = self.preview, self.window
        status = dataclasses.replace(preview.status(), frame=plan.left_frame)
        shown = self.title.offer(status, now=self.clock.now())
        if shown is not None:
            output.set_title(f"{_TITLE}: {shown}")
        line = status.line()
        boxes = overlay_boxes(
            output.layout.routes, output.window_size(), mode=preview.mode,
            line=line if preview.show_line else None, keys=key_help_lines() if preview.show_keys else (),
            labels=preview.show_line,
        )  # fmt: skip
        drawn = output.draw_text(boxes)
        return {
            "status_line": line,
            "text_boxes": [[box.lines[0], *where] for box, where in zip(boxes, drawn, strict=True)],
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
    write_file(
        folder / "shots.json", dumps([record for _, record in shots]) + "\n", "screenshot list", error=OutputError
    )


def run(args: argparse.Namespace) -> int:
    if args.script and any(step.shot for step in args.script) and args.screenshot_dir is None:
        raise PresenterError("--script has shot tokens: expected --screenshot-dir DIR for the screenshots")
    args.rig_path = resolve_rig(args.rig)
    rig = _rig(args)
    if args.screenshot_dir is not None:
        _make_folder(args.screenshot_dir)
    script: list[ScriptStep] = list(args.script or ())
    with WindowOutput(rig, preview=True, title=_TITLE) as output:
        stimulus_id, frame_count, fps = _preload(output, args)
        # A preview plays at the desktop's rate, whatever the rig says (a mismatch is logged, not refused).
        clock = pick_clock(rig, output, allow_refresh_mismatch=True).clock
        config = dataclasses.replace(core_config(rig), refresh_hz=1.0 / clock.period_s, allow_resample=True)
        core = PresenterCore(config)
        for warning in core.begin_load(stimulus_id, fps=fps):
            log.info("preview: %s", warning)
        core.finish_load(StimulusInfo(stimulus_id=stimulus_id, frame_count=frame_count, fps=fps))
        preview = PreviewController(core, stimulus_id=stimulus_id, frame_count=frame_count,
                                    mode=output.settings.mode, swap_eyes=output.settings.swap_eyes)  # fmt: skip
        aspect = output.residency.get(stimulus_id).description.display_aspect
        port = _PreviewPort(output, preview, clock, rig_path=args.rig_path, display_aspect=aspect)
        # Lockstep: the keys are read once a refresh, and the clock's swap paces the loop.
        scheduler = port.scheduler = Scheduler(core=core, clock=clock, port=port, pacing=Pacing(lockstep=True))
        refreshes = 0
        while True:
            step = script.pop(0) if script else None
            if step is not None and step.resize_px is not None:
                output.set_window_size(step.resize_px)
            keys = output.poll() + list(step.keys if step is not None else ())
            quits = [key for key in keys if action_for_key(key) == "quit"]
            if quits:
                say(f"key {quits[0]}: {KEY_HELP['quit']} -> {preview.outcome('quit')}")
            if output.should_close or quits:
                break
            for key in keys:
                preview.press(key)
            port.shoot = step is not None and step.shot
            preview.planned(scheduler.prepare())
            preview.flipped(scheduler.flipped(clock.swap()))
            refreshes += 1
            if (args.script and not script) or (args.refreshes is not None and refreshes >= args.refreshes):
                break
    if port.shots:
        _write_shots(args.screenshot_dir, port.shots)
    log.info("preview of %r: %d refreshes", stimulus_id, refreshes)
    return 0
