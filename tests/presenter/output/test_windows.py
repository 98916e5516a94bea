"""Window outputs under Xvfb, opened in one child process (`window_probe`), checked here.

Each scenario draws one frame of the test pattern; its windows' back buffers must carry the right
eye tags and equal the offscreen render of the same settings, drawn here in the shared EGL context.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from presenter.gpu.settings import CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan
from presenter.output.offscreen import OffscreenOutput
from presenter.rig import load_rig, resolve_rig
from protocol.testpattern import Tag, decode_tag
from tests.presenter.output.conftest import needs_display, presenter, run_python, write_rig
from tests.presenter.output.window_probe import stimulus

pytestmark = pytest.mark.window

WINDOWED = {"kind": "window", "size_px": [320, 240]}


class Probed:
    def __init__(self, folder: Path, rigs: dict[str, Path], monitor: dict[str, Any]) -> None:
        self.folder, self.rigs, self.monitor = folder, rigs, monitor

    def facts(self, name: str) -> dict[str, Any]:
        return json.loads((self.folder / f"{name}.json").read_text(encoding="utf-8"))

    def image(self, name: str, part: str) -> np.ndarray:
        return np.load(self.folder / f"{name}-{part}.npy")


@pytest.fixture(scope="module")
def probed(tmp_path_factory: pytest.TempPathFactory) -> Probed:
    needs_display()
    folder = tmp_path_factory.mktemp("window-probe")
    listed = presenter("displays", "--json")
    assert listed.returncode == 0, listed.stderr
    monitor = json.loads(listed.stdout)["monitors"][0]
    rigs = {
        "two-windows": write_rig(folder, "two-windows", output={"mode": "dual-projector"}, display=WINDOWED,
                                 eyes={"right": {"mirror_h": True}}),
        "emulated": write_rig(folder, "emulated", output={"mode": "quad-buffer", "quad_buffer": "emulated"},
                              display={"kind": "window", "size_px": [640, 240]}),
        "spanning": write_rig(folder, "spanning", output={"mode": "dual-projector", "dual_projector": "spanning"},
                              display={"kind": "window", "size_px": [640, 240]}),
        "by-name": write_rig(folder, "by-name", output={"mode": "side-by-side"},
                             display={"kind": "fullscreen", "monitors": [monitor["name"]]}),
        "by-index": write_rig(folder, "by-index", output={"mode": "top-bottom"},
                              display={"kind": "fullscreen", "monitors": [0]}, eyes={"swap_eyes": True}),
        "sequential": write_rig(folder, "sequential", output={"mode": "frame-sequential", "sync": "line"},
                                display={"kind": "window", "size_px": [320, 240]}),
        "quad-buffer": resolve_rig("quad-buffer"),
        "missing-monitor": resolve_rig("polarized-dual-projector"),
        "monitor-index": write_rig(folder, "monitor-index", output={"mode": "mono-left"},
                                   display={"kind": "fullscreen", "monitors": [7]}),
    }  # fmt: skip
    scenarios = [{"name": name, "rig": str(path), "frame": 2} for name, path in rigs.items()]
    done = run_python("-m", "tests.presenter.output.window_probe", str(folder), json.dumps(scenarios))
    assert done.returncode == 0, done.stderr
    return Probed(folder, rigs, monitor)


def offscreen(gl_ctx: object, rig_path: Path, size_px: list[int], frame: int = 2) -> dict[str, np.ndarray]:
    settings = CompositorSettings.from_rig(load_rig(rig_path), size_px=(size_px[0], size_px[1]))
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        output.preload(stimulus())
        output.render(StereoPlan.of("pattern", frame))
        return output.read_all()


def assert_same_image(window: np.ndarray, reference: np.ndarray) -> None:
    """Pixel for pixel: the window and the offscreen buffer are drawn by the same driver."""
    assert window.shape == reference.shape
    different = np.argwhere(np.any(window != reference, axis=-1))
    assert different.size == 0, f"{len(different)} pixels differ, first at {different[:3].tolist()}"


def tag(eye: str, *, mirrored_h: bool = False, index: int = 2) -> Tag:
    return Tag(eye=eye, index=index, mirrored_h=mirrored_h, mirrored_v=False)  # type: ignore[arg-type]


@pytest.mark.gl
def test_two_windows_share_the_textures_and_each_shows_its_eye(probed: Probed, gl_ctx: object) -> None:
    facts = probed.facts("two-windows")
    assert facts["windows"] == 2 and facts["window_sizes"] == [[320, 240], [320, 240]]
    assert facts["routes"] == [["left", 0, "window", [0, 0, 320, 240]], ["right", 1, "texture", [0, 0, 320, 240]]]
    first, second = probed.image("two-windows", "window0"), probed.image("two-windows", "window1")
    assert decode_tag(first) == tag("left")
    assert decode_tag(second) == tag("right", mirrored_h=True)  # the right eye's mirror reached window 2
    reference = offscreen(gl_ctx, probed.rigs["two-windows"], facts["buffer_size_px"])
    assert_same_image(first, reference["left"])
    assert_same_image(second, reference["right"])


@pytest.mark.gl
def test_emulated_quad_buffer_in_a_window_shows_both_buffers_side_by_side(probed: Probed, gl_ctx: object) -> None:
    facts = probed.facts("emulated")
    assert facts["windows"] == 1 and facts["buffer_size_px"] == [320, 240]
    assert [route[:3] for route in facts["routes"]] == [["left", 0, "texture"], ["right", 0, "texture"]]
    window = probed.image("emulated", "window0")
    reference = offscreen(gl_ctx, probed.rigs["emulated"], facts["buffer_size_px"])
    assert_same_image(window[:, :320], reference["left"])
    assert_same_image(window[:, 320:], reference["right"])
    assert_same_image(probed.image("emulated", "right"), reference["right"])


@pytest.mark.gl
def test_frame_sequential_swaps_show_the_left_eye_then_the_right_over_the_whole_window(
    probed: Probed, gl_ctx: object
) -> None:
    facts = probed.facts("sequential")
    assert facts["windows"] == 1 and facts["buffer_size_px"] == [320, 240] and facts["swaps"] == 4
    assert facts["routes"] == [["left", 0, "texture", [0, 0, 320, 240]], ["right", 0, "texture", [0, 0, 320, 240]]]
    reference = offscreen(gl_ctx, probed.rigs["sequential"], facts["buffer_size_px"])
    for k, eye in enumerate(("left", "right", "left", "right")):
        shown = probed.image("sequential", f"swap{k}")
        assert_same_image(shown, reference[eye])  # the eye's whole buffer, sync line included
        assert decode_tag(shown[:-4]) == tag(eye)
        assert int(shown[-1, 160].mean()) == (255 if eye == "left" else 0)


def test_promoting_the_standby_image_shows_it_in_every_window(probed: Probed) -> None:
    emulated = probed.image("emulated", "standby-window0")
    assert decode_tag(emulated[:, :320]) == tag("left", index=3) and decode_tag(emulated[:, 320:]) == tag(
        "right", index=3
    )
    assert decode_tag(probed.image("two-windows", "standby-window0")) == tag("left", index=3)
    assert decode_tag(probed.image("two-windows", "standby-window1")) == tag("right", mirrored_h=True, index=3)
    spanning = probed.image("spanning", "standby-window0")
    assert decode_tag(spanning[:, :320]) == tag("left", index=3) and decode_tag(spanning[:, 320:]) == tag(
        "right", index=3
    )


@pytest.mark.gl
def test_a_spanning_window_shows_the_eyes_in_its_halves(probed: Probed, gl_ctx: object) -> None:
    facts = probed.facts("spanning")
    assert facts["windows"] == 1 and facts["surfaces"] == ["screen"] and not facts["fullscreen"]
    window = probed.image("spanning", "window0")
    assert window.shape == (240, 640, 3)
    assert decode_tag(window[:, :320]) == tag("left") and decode_tag(window[:, 320:]) == tag("right")
    assert_same_image(window, offscreen(gl_ctx, probed.rigs["spanning"], [640, 240])["screen"])


def test_fullscreen_on_a_monitor_chosen_by_name_or_index(probed: Probed) -> None:
    width, height = probed.monitor["current"]["size_px"]
    for name in ("by-name", "by-index"):
        facts = probed.facts(name)
        assert facts["fullscreen"] is True, name
        assert facts["window_sizes"] == [[width, height]] and facts["buffer_size_px"] == [width, height], name
        assert facts["monitor_refresh_hz"] == probed.monitor["current"]["refresh_hz"]
    side_by_side = probed.image("by-name", "window0")
    assert decode_tag(side_by_side[:, : width // 2]) == tag("left")
    top_bottom = probed.image("by-index", "window0")  # the rig swaps the eyes
    assert decode_tag(top_bottom[: height // 2]) == tag("right") and decode_tag(top_bottom[height // 2 :]) == tag(
        "left"
    )


def test_quad_buffer_without_a_stereo_visual_is_refused_naming_it(probed: Probed) -> None:
    message = probed.facts("quad-buffer")["error"]
    assert message.startswith("quad-buffer stereo window ")
    assert (
        "the display driver has no stereo visual (no OpenGL framebuffer config with left and right back buffers; "
        in message
    )
    assert "glfw: GLX: Failed to find a suitable GLXFBConfig" in message
    assert message.endswith(
        "use [output] mode = 'dual-projector' (two projectors), or quad_buffer = 'emulated' to draw the two "
        "buffers into two framebuffers"
    )


def test_a_missing_monitor_is_refused_listing_the_monitors_there_are(probed: Probed) -> None:
    there = f"0 {probed.monitor['name']!r} {probed.monitor['current']['size_px'][0]}x"
    by_name = probed.facts("missing-monitor")["error"]
    assert "[display] monitors[0] 'DP-1': no monitor with that name; the monitors there are: " + there in by_name
    by_index = probed.facts("monitor-index")["error"]
    assert "[display] monitors[0] 7: no monitor with that index; the monitors there are: " + there in by_index
