"""Frame-sequential output, refresh by refresh: the left eye's image, then the right's, with the sync mark.

What the display shows on each of its refreshes is read back (the buffer `present` put on screen) and
its test-pattern tag decoded, so each eye is checked as the subject's shutter glasses would pass it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from presenter.core import (
    FramePlan,
    FrameSequentialClock,
    Pacing,
    PresenterCore,
    Received,
    Scheduler,
    StimulusInfo,
    VirtualClock,
)
from presenter.gpu.preload import preload
from presenter.media.frames import ArraySource
from presenter.rig import core_config, core_refresh_hz, load_rig
from presenter.service.app import make_output, sequential_clock
from presenter.service.output_port import OffscreenServiceOutput, OutputPort
from presenter.service.selftest import run_selftest
from protocol.errors import TagError, ValidationError
from protocol.testpattern import decode_tag, make_stereo_frames
from tests.presenter.service.catalog_files import write_rig

SEQUENTIAL = '[output]\nmode = "frame-sequential"\nsync = "line"\nsync_size_px = 3\n'


def _rig(tmp_path: Path, extra: str = "") -> Any:
    text = write_rig(tmp_path).read_text(encoding="utf-8")
    text = text.replace('[output]\nmode = "side-by-side"\n', SEQUENTIAL).replace(
        "refresh_hz = 60.0", "refresh_hz = 120.0"
    )
    path = tmp_path / "sequential.toml"
    path.write_text(text + extra, encoding="utf-8")
    return load_rig(path)


class _Port(OutputPort):
    def receive(self) -> Received | None:
        return None

    def wait(self, timeout_s: float) -> None:
        pass

    def spin(self, timeout_s: float) -> None:
        pass

    def upload(self, deadline: float | None) -> None:
        pass


def _run(gl_ctx: Any, rig: Any, *, frames: int, refreshes: int, slow: int | None = None) -> tuple[list[dict], Any]:  # type: ignore[type-arg]
    """Play a test-pattern trial on the rig's offscreen output; what each display refresh showed."""
    output = make_output(rig, ctx=gl_ctx)
    assert isinstance(output, OffscreenServiceOutput)
    screens: list[dict] = []  # type: ignore[type-arg]

    def present() -> None:  # the display's swap: read what went on screen
        output.present()
        image = output.read_screen()
        try:
            tag = decode_tag(image[: image.shape[0] - 3])  # above the sync line
            eye, frame = tag.eye, tag.index
        except TagError:  # blank: before or after the trial
            eye, frame = None, None
        screens.append({"buffer": output.on_screen, "eye": eye, "frame": frame,
                        "sync": int(image[-1, image.shape[1] // 2].mean()), "patch": int(image[10, -10].mean())})  # fmt: skip

    try:
        display = VirtualClock(rig.display.refresh_hz, present=present)
        if slow is not None:
            display.inject_slow(slow, 1)
        clock = sequential_clock(rig, display, output)
        assert isinstance(clock, FrameSequentialClock)
        left, right = make_stereo_frames(frames, 160, 120)
        fps = core_refresh_hz(rig)
        preload(output.residency, ArraySource.from_rgb(left, right, stimulus_id="tp", fps=fps))
        core = PresenterCore(core_config(rig))
        core.begin_load("tp")
        core.finish_load(StimulusInfo(stimulus_id="tp", frame_count=frames, fps=fps))
        scheduler = Scheduler(core=core, clock=clock, port=_Port(output), pacing=Pacing(lockstep=True))
        core.arm("tp", trial_id=1)
        core.play(1, t_received=clock.now(), next_vsync=scheduler.next_target())
        plans: list[FramePlan] = []
        for _ in range(refreshes):
            plans.append(scheduler.prepare())
            scheduler.flipped(clock.swap())
        return screens, core.status()
    finally:
        output.close()


@pytest.mark.gl
def test_each_refresh_shows_one_eye_left_first_with_its_sync_mark(gl_ctx: Any, tmp_path: Path) -> None:
    rig = _rig(tmp_path)
    screens, status = _run(gl_ctx, rig, frames=5, refreshes=6)
    # 5 frames at 60 Hz on a 120 Hz display: every frame to the left eye, then to the right eye; then blank
    shown = [(s["buffer"], s["eye"], s["frame"]) for s in screens]
    assert shown == [(eye, eye, frame) for frame in range(5) for eye in ("left", "right")] + [
        ("left", None, None),
        ("right", None, None),
    ]
    assert [s["sync"] for s in screens] == [255, 0] * 6  # white line: left; black: right, blank or not
    assert status.missed_refreshes == 0


@pytest.mark.gl
def test_swapped_eyes_keep_the_sync_mark_on_the_displayed_eye(gl_ctx: Any, tmp_path: Path) -> None:
    rig = _rig(tmp_path, "[eyes]\nswap_eyes = true\n")
    screens, _ = _run(gl_ctx, rig, frames=3, refreshes=3)
    # the left refresh (white mark, for the left shutter) shows the stimulus' right eye
    assert [(s["buffer"], s["eye"], s["sync"]) for s in screens[:2]] == [("left", "right", 255), ("right", "left", 0)]


@pytest.mark.gl
def test_a_missed_right_refresh_is_reported_and_the_eyes_stay_in_order(gl_ctx: Any, tmp_path: Path) -> None:
    rig = _rig(tmp_path)
    screens, status = _run(gl_ctx, rig, frames=6, refreshes=6, slow=3)  # the second pair's right image
    assert status.missed_refreshes == 1
    assert [s["buffer"] for s in screens] == ["left", "right"] * 6
    assert all(s["eye"] in (s["buffer"], None) for s in screens), screens  # never the wrong eye, however late
    # both eyes saw the same frames: the pair whose vsync passed while the right image was late is the
    # missed refresh (its frame 2 is not shown, as on any display), then the trial goes on on time
    for eye in ("left", "right"):
        assert [s["frame"] for s in screens if s["buffer"] == eye] == [0, 1, 3, 4, 5, None]


@pytest.mark.gl
def test_a_sync_patch_in_a_corner(gl_ctx: Any, tmp_path: Path) -> None:
    rig = _rig(tmp_path)
    with pytest.raises(ValidationError, match="sync_corner': expected a corner other than the photodiode patch's"):
        dataclasses.replace(rig, output=dataclasses.replace(rig.output, sync="patch", sync_corner="bl"))
    rig = dataclasses.replace(
        rig, output=dataclasses.replace(rig.output, sync="patch", sync_size_px=24, sync_corner="tr")
    )
    screens, _ = _run(gl_ctx, rig, frames=2, refreshes=2)
    assert [s["patch"] for s in screens[:2]] == [255, 0]


@pytest.mark.gl
def test_selftest_passes_a_frame_sequential_rig_at_half_the_display_rate(gl_ctx: Any, tmp_path: Path) -> None:
    rig = _rig(tmp_path)
    report = run_selftest(rig, seconds=0.3, clock=VirtualClock(120.0), ctx=gl_ctx)
    assert report.passed, report.text()
    assert report.refresh_hz == 60.0 and report.refreshes == 18
    assert {r.display_eye for r in report.readings} == {"left", "right"}
    assert np.mean([r.ok for r in report.readings]) == 1.0
