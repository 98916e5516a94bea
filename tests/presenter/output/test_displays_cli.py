"""`presenter displays` in a child process: under Xvfb it lists the one Xvfb monitor; without X, one line."""

from __future__ import annotations

import json

import pytest

from tests.presenter.output.conftest import needs_display, presenter, without_display


@pytest.mark.window
def test_lists_the_xvfb_monitor_with_its_mode() -> None:
    needs_display()
    listed = presenter("displays", "--json")
    assert listed.returncode == 0, listed.stderr
    monitors = json.loads(listed.stdout)["monitors"]
    assert len(monitors) >= 1
    first = monitors[0]
    assert first["index"] == 0 and first["primary"] is True and first["name"]
    width, height = first["current"]["size_px"]
    assert width >= 320 and height >= 240
    assert first["current"] in first["modes"]
    table = presenter("displays")
    assert table.returncode == 0, table.stderr
    lines = table.stdout.splitlines()
    assert lines[0].startswith(f"0  {first['name']}  at {first['position_px'][0]},{first['position_px'][1]}, primary")
    refresh = first["current"]["refresh_hz"]
    assert lines[1].startswith(f"   current: {width}x{height} @ {refresh} Hz")
    if refresh == 0:  # Xvfb reports no refresh rate
        assert lines[1].endswith("(refresh not reported: no vsync here, e.g. Xvfb)")


def test_without_an_x_display_the_error_is_one_line_naming_display() -> None:
    done = presenter("displays", env=without_display())
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith(
        "presenter displays: no X display to open windows or list monitors on: the DISPLAY environment "
        "variable is not set; run in a desktop session, or under Xvfb with `xvfb-run -a presenter ...`"
    )
