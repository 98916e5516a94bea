"""`presenter serve` on a window output under Xvfb: the window kinds are wired into the service.

Xvfb has no vsync, so the swap clock must fall back to pacing and say so. Pacing runs on the wall clock
of a shared machine, so a refresh may be missed: the trial must account for every refresh and frame
(shown, or reported in `frame.missed`), and the tag read-back of the window's buffer must show each
eye its own frame, with or without the operator's mirror window.
"""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from protocol import StimulusLoaded
from tests.e2e.served import ServedPresenter, check_accounted, trial_events
from tests.presenter.service.catalog_files import STIMULI, write_catalog

pytestmark = [pytest.mark.window, pytest.mark.slow]

WINDOW_RIG = """\
schema_version = 1
description = "side-by-side window for the service test"
[output]
mode = "side-by-side"
[display]
kind = "window"
refresh_hz = 60.0
size_px = [640, 240]
[clock]
kind = "swap"
"""


@pytest.mark.parametrize("mirror", [False, True], ids=["window", "window-and-mirror"])
def test_serve_in_a_window_plays_a_trial_with_each_eye_its_own_frames(
    tmp_path: Path, mirror: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    catalog = write_catalog(tmp_path / "catalog", broken=False)
    rig = tmp_path / "window.toml"
    rig.write_text(WINDOW_RIG, encoding="utf-8")
    if mirror:  # the operator's mirror window only reads the subject's buffers: their tags stay right
        monkeypatch.setenv("MIRRORSTIM_LOG_LEVEL", "INFO")
    extra = ["--mirror"] if mirror else []
    served = ServedPresenter.start(rig, catalog, tmp_path / "logs", "--verify-tags", "1", *extra)
    try:
        with served.connect("window-test") as client:
            assert client.load("tp30").state in ("loading", "loaded")
            loaded = client.wait_event(StimulusLoaded, timeout_s=60, match=lambda e: e.stimulus == "tp30")
            assert loaded.ok, loaded.error_message
            client.arm("tp30", trial_id="w1")
            client.play("w1")
            trial = trial_events(client, "w1")
            assert trial.end.reason == "completed"
            frames, fps = STIMULI["tp30"]
            check_accounted(trial, frames=frames, refreshes_per_frame=round(60.0 / fps))
            client.shutdown()
        status, _, err = served.finish()
    finally:
        served.kill()
    assert status == 0, err
    assert "paced" in err  # the fallback from the swap clock is logged with its reason
    assert ("opened the operator's mirror window 640x264" in err) == mirror, err[-2000:]
    tags = next(served.log_path.parent.glob("*_tags.tsv"))
    with tags.open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle, delimiter="\t"))
    assert rows, "no tag read-back rows"
    assert {row["display_eye"] for row in rows} == {"left", "right"}
    for row in rows:
        assert row["ok"] == "true", row
        assert (row["tag_eye"], row["tag_index"]) == (row["expected_eye"], row["frame"]), row
