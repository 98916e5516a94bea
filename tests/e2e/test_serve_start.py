"""A start that survives: a catalog with a missing media file still serves the rest (child process)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
import tomli_w

from protocol import CommandError, StimulusLoaded, TrialEnd
from tests.e2e.served import ServedPresenter
from tests.presenter.service.catalog_files import write_catalog, write_rig

pytestmark = pytest.mark.slow


def test_missing_media_files_are_listed_with_their_error_and_the_rest_is_served(tmp_path: Path) -> None:
    catalog = write_catalog(tmp_path / "catalog", broken=False)
    (catalog / "tp25.mkv").unlink()
    data = tomllib.loads((catalog / "catalog.toml").read_text(encoding="utf-8"))
    data["stimulus"].append({"id": "film", "layout": "side-by-side", "media": {"file": "films/gone.mkv"}})
    (catalog / "catalog.toml").write_text(tomli_w.dumps(data), encoding="utf-8")
    served = ServedPresenter.start(write_rig(tmp_path), catalog, tmp_path / "logs")
    try:
        with served.connect("starter") as client:
            listed = {entry.stimulus: entry for entry in client.catalog()}
            assert {name for name, entry in listed.items() if entry.ok} == {"tp30", "tp60"}
            assert {name for name, entry in listed.items() if not entry.ok} == {"tp25", "film"}
            assert listed["film"].error is not None and "films/gone.mkv" in listed["film"].error
            with pytest.raises(CommandError) as refused:
                client.load("tp25")
            assert refused.value.code == "load_failed" and "expected an existing media file" in refused.value.reason
            assert client.load("tp30").state == "loading"
            assert client.wait_event(StimulusLoaded, timeout_s=30, match=lambda e: e.stimulus == "tp30").ok
            client.arm("tp30", "after-the-damage", end_frame=1)
            client.play()
            end = client.wait_event(TrialEnd, timeout_s=30, match=lambda e: e.trial_id == "after-the-damage")
            assert end.reason == "completed"
            client.shutdown()
        status, _, err = served.finish()
    finally:
        served.kill()
    assert status == 0, err
    assert "stimulus 'tp25' cannot be served" in err and "stimulus 'film' cannot be served" in err
