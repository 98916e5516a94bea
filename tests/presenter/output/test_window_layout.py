"""Which windows each rig opens, where every surface goes, and choosing monitors: pure, no display."""

from __future__ import annotations

import pytest

from presenter.errors import OutputError
from presenter.output.displays import MonitorInfo, VideoMode, choose_monitor, format_monitors, monitors_to_json
from presenter.output.window_layout import PREVIEW_SIZE_PX, Route, plan_routes, plan_windows
from presenter.rig import Rig, load_rig, resolve_rig, with_overrides

DP1 = MonitorInfo(
    index=0, name="DP-1", position_px=(0, 0), current=VideoMode(size_px=(1920, 1080), refresh_hz=60),
    modes=(VideoMode(size_px=(1920, 1080), refresh_hz=60), VideoMode(size_px=(1280, 720), refresh_hz=120)),
    physical_size_mm=(600, 340),
)  # fmt: skip
DP2 = MonitorInfo(index=1, name="DP-2", position_px=(1920, 0), current=VideoMode(size_px=(1920, 1080), refresh_hz=60))
HDMI = MonitorInfo(
    index=2, name="HDMI-1", position_px=(3840, 0), current=VideoMode(size_px=(1280, 1024), refresh_hz=75)
)
MONITORS = (DP1, DP2, HDMI)


def rig(name: str, **overrides: object) -> Rig:
    base = load_rig(resolve_rig(name))
    return with_overrides(base, overrides) if overrides else base


def test_dual_projector_opens_one_fullscreen_window_per_named_monitor() -> None:
    left, right = plan_windows(rig("polarized-dual-projector"), MONITORS)
    assert (left.monitor, right.monitor) == (DP1, DP2)
    assert left.fullscreen and right.fullscreen and not left.stereo
    assert (left.size_px, right.size_px, left.role, right.role) == ((1920, 1080), (1920, 1080), "left", "right")
    by_index = plan_windows(rig("polarized-dual-projector", **{"display.monitors": [2, 0]}), MONITORS)
    assert [w.monitor for w in by_index] == [HDMI, DP1]
    assert by_index[0].size_px == (1280, 1024)  # each window takes its monitor's current mode


def test_a_missing_monitor_is_refused_with_the_monitors_there_are() -> None:
    with pytest.raises(OutputError) as refused:
        plan_windows(rig("polarized-dual-projector"), (DP1, HDMI))
    source = str(resolve_rig("polarized-dual-projector"))
    assert str(refused.value) == (
        f"rig {source!r} [display] monitors[1] 'DP-2': no monitor with that name; the monitors there are: "
        "0 'DP-1' 1920x1080 @ 60 Hz at 0,0; 2 'HDMI-1' 1280x1024 @ 75 Hz at 3840,0"
    )
    with pytest.raises(
        OutputError, match=r"monitors\[0\] 5: no monitor with that index; the monitors there are: 0 'DP-1'"
    ):
        plan_windows(rig("quad-buffer", **{"display.monitors": [5]}), MONITORS)


def test_quad_buffer_asks_for_a_stereo_window_and_emulated_for_a_plain_one() -> None:
    (stereo,) = plan_windows(rig("quad-buffer"), MONITORS)
    assert stereo.stereo and stereo.fullscreen and stereo.monitor == DP1 and stereo.size_px == (1920, 1080)
    (plain,) = plan_windows(rig("quad-buffer", **{"output.quad_buffer": "emulated"}), MONITORS)
    assert not plain.stereo


def test_spanning_is_one_window_on_its_monitor_or_over_two() -> None:
    (one,) = plan_windows(rig("spanning-dual-projector"), MONITORS)
    assert one.fullscreen and one.monitor == DP1
    (over_two,) = plan_windows(rig("spanning-dual-projector", **{"display.monitors": ["DP-1", "DP-2"]}), MONITORS)
    assert (over_two.size_px, over_two.position_px, over_two.decorated, over_two.fullscreen) == (
        (3840, 1080), (0, 0), False, False,
    )  # fmt: skip


def test_windowed_rigs_and_the_preview() -> None:
    (window,) = plan_windows(rig("preview-window"), MONITORS)
    assert (window.size_px, window.fullscreen, window.resizable, window.monitor) == ((1280, 720), False, True, None)
    (preview,) = plan_windows(rig("polarized-dual-projector"), MONITORS, preview=True)
    assert (preview.size_px, preview.resizable, preview.stereo, preview.fullscreen) == (
        PREVIEW_SIZE_PX,
        True,
        False,
        False,
    )
    assert preview.monitor == DP1 and preview.position_px == (0, 0)  # on the rig's first monitor
    (stereo_preview,) = plan_windows(rig("quad-buffer"), MONITORS, preview=True)
    assert not stereo_preview.stereo
    two = plan_windows(rig("preview-window", **{"output.mode": "dual-projector"}), ())
    assert [w.position_px for w in two] == [(0, 0), (1280 + 16, 0)] and [w.size_px for w in two] == [(1280, 720)] * 2
    with pytest.raises(
        OutputError, match=r"kind = 'offscreen': no window to open; use presenter.output.OffscreenOutput"
    ):
        plan_windows(rig("offscreen"), MONITORS)
    with pytest.raises(OutputError, match=r"a fullscreen window needs a monitor, and glfw reports none"):
        plan_windows(rig("spanning-dual-projector", **{"display.monitors": []}), ())


def test_routes_per_mode_and_window_count() -> None:
    one = plan_routes(("screen",), [(640, 480)])
    assert one.buffer_size_px == (640, 480) and one.routes == (
        Route(surface="screen", window=0, kind="window", viewport_px=(0, 0, 640, 480)),
    )
    side = plan_routes(("left", "right"), [(641, 480)])  # two buffers in one window: side by side
    assert side.buffer_size_px == (320, 480)
    assert [(r.kind, r.viewport_px) for r in side.routes] == [
        ("texture", (0, 0, 320, 480)),
        ("texture", (321, 0, 320, 480)),
    ]
    two = plan_routes(("left", "right"), [(800, 600), (800, 600)])
    assert [(r.surface, r.window, r.kind) for r in two.routes] == [("left", 0, "window"), ("right", 1, "texture")]
    stereo = plan_routes(("left", "right"), [(800, 600)], stereo=True)
    assert [r.kind for r in stereo.routes] == ["stereo-left", "stereo-right"] and stereo.route("right").window == 0


def test_route_refusals() -> None:
    with pytest.raises(OutputError, match=r"the windows are 800x600 and 1024x768: expected the same size"):
        plan_routes(("left", "right"), [(800, 600), (1024, 768)])
    with pytest.raises(OutputError, match=r"two windows .* draws the surfaces left, right; this mode draws screen"):
        plan_routes(("screen",), [(800, 600), (800, 600)])
    with pytest.raises(
        OutputError, match=r"a quad-buffer stereo window draws the surfaces left, right; this mode draws screen"
    ):
        plan_routes(("screen",), [(800, 600)], stereo=True)
    with pytest.raises(OutputError, match=r"surface 'left': this output has screen"):
        plan_routes(("screen",), [(800, 600)]).route("left")


def test_choose_monitor_by_index_or_name() -> None:
    assert choose_monitor(MONITORS, 1) == DP2
    assert choose_monitor(MONITORS, "HDMI-1") == HDMI and choose_monitor(MONITORS, "hdmi-1") == HDMI
    twins = (DP1, MonitorInfo(index=1, name="dp-1", position_px=(9, 9), current=DP1.current))
    assert choose_monitor(twins, "dp-1").index == 1  # an exact match wins over a case-insensitive one
    same = (DP1, MonitorInfo(index=1, name="DP-1", position_px=(9, 9), current=DP1.current))
    with pytest.raises(OutputError, match=r"monitor 'DP-1': several monitors have that name .*; choose one by index"):
        choose_monitor(same, "DP-1")
    with pytest.raises(OutputError, match=r"monitor -1: no monitor with that index; the monitors there are: 0 'DP-1'"):
        choose_monitor(MONITORS, -1)
    with pytest.raises(OutputError, match=r"monitor 0: no monitor with that index; the monitors there are: none"):
        choose_monitor((), 0)


def test_the_displays_table_and_json() -> None:
    xvfb = MonitorInfo(
        index=0, name="screen", position_px=(0, 0), current=VideoMode(size_px=(1920, 1080), refresh_hz=0)
    )
    text = format_monitors((DP1, xvfb))
    assert text.splitlines() == [
        "0  DP-1  at 0,0, primary, 600x340 mm",
        "   current: 1920x1080 @ 60 Hz",
        "   modes:   1920x1080 @ 60 Hz, 1280x720 @ 120 Hz",
        "0  screen  at 0,0, primary",
        "   current: 1920x1080 @ 0 Hz (refresh not reported: no vsync here, e.g. Xvfb)",
        "   modes:   (none reported)",
    ]
    assert format_monitors(()) == "no monitors"
    (entry,) = monitors_to_json((DP2,))
    assert entry == {
        "index": 1, "name": "DP-2", "position_px": [1920, 0], "primary": False, "physical_size_mm": [0, 0],
        "current": {"size_px": [1920, 1080], "refresh_hz": 60, "bits": [8, 8, 8]}, "modes": [],
    }  # fmt: skip
