"""`OutputPort.draw`: an image for the next vsync is drawn now; the standby image is only started.

The scheduler draws ahead into the standby image while the shown one waits for its vsync. The port
starts that drawing (glFlush) and returns, so that the frame thread answers requests while the GL
driver draws (llvmpipe's own threads, or a GPU); the swap's `present` waits for what the shown image
needs. An image drawn into the shown image is final at once (`finish`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from presenter.core import FixationState, FramePlan
from presenter.gpu.preload import preload
from presenter.gpu.settings import CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.frames import ArraySource
from presenter.service.output_port import OffscreenServiceOutput, OutputPort
from protocol.testpattern import make_stereo_frames
from tests.presenter.service.fakes import FakeOutput


class CountingOutput(FakeOutput):
    """A FakeOutput that records the order of renders, flushes and finishes."""

    def __init__(self) -> None:
        super().__init__()
        self.calls: list[str] = []

    def render(self, plan: StereoPlan) -> None:
        self.calls.append("render")
        super().render(plan)

    def render_standby(self, plan: StereoPlan) -> None:
        self.calls.append("render_standby")
        super().render_standby(plan)

    def flush(self) -> None:
        self.calls.append("flush")

    def finish(self) -> None:
        self.calls.append("finish")


def frame_plan(frame: int) -> FramePlan:
    return FramePlan(vsync=frame, t_target=frame / 60, content="frame", stimulus_id="pattern", left_frame=frame,
                     right_frame=frame, fixation=FixationState())  # fmt: skip


def test_the_standby_image_is_started_and_the_shown_one_finished() -> None:
    output = CountingOutput()
    port = OutputPort(output)
    port.draw("standby", frame_plan(2))
    assert output.calls == ["render_standby", "flush"]  # no finish: the frame thread goes on at once
    port.draw("shown", frame_plan(1))
    assert output.calls == ["render_standby", "flush", "render", "finish"]
    shown, standby = output.images[output.shown], output.images[1 - output.shown]
    assert shown is not None and shown.left is not None and shown.left.frame == 1
    assert standby is not None and standby.left is not None and standby.left.frame == 2


@pytest.mark.gl
def test_a_flushed_standby_image_is_whole_once_promoted_and_presented(gl_ctx: Any) -> None:
    settings = CompositorSettings(mode="side-by-side", size_px=(320, 120))
    output = OffscreenServiceOutput(settings, ctx=gl_ctx)
    try:
        left, right = make_stereo_frames(4, 160, 120)
        source = ArraySource.from_rgb(np.stack(list(left)), np.stack(list(right)), stimulus_id="pattern", fps=30)
        preload(output.residency, source)
        port = OutputPort(output)
        expected = {}
        for frame in (1, 2):
            port.draw("shown", frame_plan(frame))
            output.present()
            expected[frame] = output.read_back()["screen"]
        assert not np.array_equal(expected[1], expected[2])  # the frames differ, so the check below can fail
        port.draw("shown", frame_plan(1))
        port.draw("standby", frame_plan(2))
        output.promote_standby()
        output.present()
        np.testing.assert_array_equal(output.read_back()["screen"], expected[2])
    finally:
        output.close()
