"""`presenter selftest`: the verdict from timing and readback, in-process and as a command."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path
from typing import Any

import cv2
import pytest

from presenter.core import VirtualClock
from presenter.rig import load_rig
from presenter.service.selftest import run_selftest
from tests.presenter.service.catalog_files import write_rig


@pytest.mark.gl
def test_a_good_rig_passes_with_every_eye_and_frame_read_back(gl_ctx: Any, tmp_path: Path) -> None:
    rig = load_rig(write_rig(tmp_path, "[eyes.right]\nmirror_h = true\n"))
    report = run_selftest(rig, seconds=0.5, clock=VirtualClock(60.0), ctx=gl_ctx)
    assert report.passed, report.text()
    assert report.refreshes == 30 and report.missed_refreshes == 0
    assert report.period_s == (pytest.approx(1 / 60), pytest.approx(0.0, abs=1e-12))
    assert len(report.readings) == 24 and all(r.ok for r in report.readings)
    assert {r.mirrored_h for r in report.readings if r.display_eye == "right"} == {True}  # as the rig says
    text = report.text()
    assert "left eye: 12 of 12 frames correct" in text and text.endswith("verdict: PASS")


@pytest.mark.gl
def test_swapped_eyes_and_missed_refreshes_fail_with_reasons(gl_ctx: Any, tmp_path: Path) -> None:
    rig = load_rig(write_rig(tmp_path, "[eyes]\nswap_eyes = true\n"))
    clock = VirtualClock(60.0)
    clock.inject_slow(10, 2)
    report = run_selftest(rig, seconds=0.5, clock=clock, ctx=gl_ctx)
    assert all(r.ok and r.tag_eye != r.display_eye for r in report.readings)  # swapped, as the rig says
    assert not report.passed and report.missed_refreshes == 2
    assert report.reasons[0].startswith("2 of 30 refreshes missed: refresh 10 (frame 9), refresh 11 (frame 10) ")
    assert "priority: normal (--priority normal)" in report.text()


@pytest.mark.gl
def test_an_eye_mirrored_other_than_the_rig_says_fails(gl_ctx: Any, tmp_path: Path) -> None:
    rig = load_rig(write_rig(tmp_path, "[eyes.left]\nmirror_v = true\n"))
    report = run_selftest(rig, seconds=0.2, clock=VirtualClock(60.0), ctx=gl_ctx)
    assert report.passed  # mirrored as configured
    broken = dataclasses.replace(report, expected_mirror={"left": (False, False), "right": (False, False)})
    assert not broken.passed and "verdict: FAIL" in broken.text()
    assert "left eye, frame 0: mirrored h=False v=True, the rig says h=False v=False" in broken.reasons[0]


def test_the_command_prints_a_verdict_and_exits_by_it(tmp_path: Path) -> None:
    rig = write_rig(tmp_path)
    done = subprocess.run(
        [sys.executable, "-m", "presenter", "selftest", "--rig", str(rig), "--clock", "virtual", "--seconds", "0.2"],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    assert "readback: 24 of 24 eye images decoded" in done.stdout and "verdict: PASS" in done.stdout
    bad = subprocess.run(
        [sys.executable, "-m", "presenter", "selftest", "--rig", str(rig), "--seconds", "0"],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert bad.returncode == 1 and "expected seconds from 0.1 to 600" in bad.stderr and bad.stderr.count("\n") == 1


@pytest.mark.gl
def test_anaglyph_eyes_are_read_from_their_filter_channels_and_a_wrong_eye_fails(gl_ctx: Any, tmp_path: Path) -> None:
    rig = load_rig(write_rig(tmp_path)).with_mode("anaglyph")
    report = run_selftest(rig, seconds=0.2, clock=VirtualClock(60.0), ctx=gl_ctx)
    assert report.passed, report.text()
    assert len(report.readings) == 24 and all(r.ok and r.tag_eye == r.display_eye for r in report.readings)
    # The rig claims swapped eyes, the images are not: every eye is wrong, and the verdict says so.
    claimed = dataclasses.replace(
        report,
        readings=tuple(
            dataclasses.replace(r, expected_eye="right" if r.expected_eye == "left" else "left")
            for r in report.readings
        ),
    )
    assert not claimed.passed and claimed.text().count("verdict: FAIL") == 1
    assert "left eye: 0 of 12 frames correct" in claimed.text()
    assert "shows the left eye's frame 0, expected the right eye's frame 0" in claimed.reasons[0]


@pytest.mark.gl
def test_an_eye_without_a_readable_tag_or_no_readback_at_all_fails(gl_ctx: Any, tmp_path: Path) -> None:
    report = run_selftest(load_rig(write_rig(tmp_path)), seconds=0.2, clock=VirtualClock(60.0), ctx=gl_ctx)
    unread = dataclasses.replace(report.readings[3], tag_eye=None, tag_index=None, error="no tag to read")
    blind = dataclasses.replace(report, readings=(*report.readings[:3], unread, *report.readings[4:]))
    assert not blind.passed and blind.reasons == [f"screen buffer, {unread.display_eye} eye, frame {unread.frame}: "
                                                  "no tag read: no tag to read"]  # fmt: skip
    nothing = dataclasses.replace(report, readings=())
    assert not nothing.passed and "no buffer was read back" in nothing.reasons[0]
    fewer = dataclasses.replace(report, readings=tuple(r for r in report.readings if r.frame != 5))
    assert not fewer.passed and fewer.reasons == ["left eye: 1 of 12 frames not read back",
                                                  "right eye: 1 of 12 frames not read back"]  # fmt: skip


@pytest.mark.gl
def test_clocks_that_make_their_own_grid_report_the_configured_refresh_not_a_measurement(
    gl_ctx: Any, tmp_path: Path
) -> None:
    report = run_selftest(load_rig(write_rig(tmp_path)), seconds=0.2, clock=VirtualClock(60.0), ctx=gl_ctx)
    assert not report.measured
    assert "60 Hz as configured, not measured (the VirtualClock makes its own vsync grid" in report.text()
    assert "measured 60.000" not in report.text() and "sd " not in report.text()
    off_rate = dataclasses.replace(report, period_s=(1 / 50, 0.0))  # not checked: nothing was measured
    assert off_rate.passed
    display = dataclasses.replace(off_rate, measured=True)  # a swap clock's flips: checked against the rig
    assert "measured 50.000 Hz (period 20.000 ms" in display.text()
    assert not display.passed and "measured refresh 50.000 Hz is not within 1.0% of 60 Hz" in display.reasons[0]


@pytest.mark.gl
def test_the_timed_refreshes_are_kept_as_a_session_log_and_drawn(gl_ctx: Any, tmp_path: Path) -> None:
    from presenter.service.report import read_session, summarize

    rig = load_rig(write_rig(tmp_path))
    clock = VirtualClock(60.0)
    clock.inject_slow(5, 1)
    report = run_selftest(rig, seconds=0.5, clock=clock, ctx=gl_ctx, log_dir=tmp_path / "logs")
    assert report.picture is not None and report.picture.parent == tmp_path / "logs"
    assert f"report: {report.picture}" in report.text()
    image = cv2.imread(str(report.picture))
    assert image is not None and image.shape[0] > 200 and image.shape[1] > 200
    (events,) = sorted((tmp_path / "logs").glob("selftest-*_events.tsv"))
    summary = summarize(read_session(events))
    # every timed refresh is a flip of the log, and the log's misses are the verdict's
    assert summary.trials == 1 and summary.flips == report.refreshes
    assert summary.missed_refreshes == report.missed_refreshes == 1


def test_the_command_writes_the_report_with_out(tmp_path: Path) -> None:
    rig = write_rig(tmp_path)
    out = tmp_path / "selftest-logs"
    done = subprocess.run(
        [sys.executable, "-m", "presenter", "selftest", "--rig", str(rig), "--clock", "virtual", "--seconds", "0.2",
         "--out", str(out)],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    (picture,) = out.glob("selftest-*_report.png")
    assert f"report: {picture}" in done.stdout and picture.stat().st_size > 1000
