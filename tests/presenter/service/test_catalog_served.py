"""A catalog with entries that cannot be served: the rest is served, the broken ones are listed with
their errors (in `catalog`, in the log, as `log` events) and `load` of one answers its error."""

from __future__ import annotations

import logging
import tomllib
from pathlib import Path

import pytest
import tomli_w

from presenter.core import CoreConfig, PresenterCore, VirtualClock
from presenter.errors import StimulusError
from presenter.service.server import LoopConfig, Service
from presenter.service.stimuli import LoadOptions, ServedCatalog
from protocol import wire as msg
from tests.presenter.service.catalog_files import write_catalog
from tests.presenter.service.fakes import FakeOutput, FakeTransport


@pytest.fixture(scope="module")
def damaged(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """tp30 and tp60 as written; tp25's media deleted; a foreign movie whose file is missing; an entry
    with an unknown key; an entry without a valid id."""
    folder = write_catalog(tmp_path_factory.mktemp("damaged"), broken=False)
    (folder / "tp25.mkv").unlink()
    path = folder / "catalog.toml"
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    data["stimulus"] += [
        {"id": "pal", "layout": "side-by-side", "media": {"file": "recordings/pal.mkv"}},
        {"id": "typo", "manifest": "tp30.stim.toml", "colour": "red"},
        {"id": "no good id!", "manifest": "tp30.stim.toml"},
    ]
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return folder


def test_reading_keeps_every_entry_that_can_be_served_and_says_why_of_the_others(
    damaged: Path, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.WARNING, logger="presenter.service.stimuli"):
        catalog = ServedCatalog.read(damaged)
    assert catalog.ids == ("tp30", "tp60")
    problems = {item.stimulus_id: item.error for item in catalog.broken}
    assert set(problems) == {"tp25", "pal", "typo"}
    assert "[media] file = 'tp25.mkv': expected an existing media file" in problems["tp25"]
    assert "[stimulus #4.media] file = 'recordings/pal.mkv': expected an existing media file" in problems["pal"]
    assert "[stimulus #5]: unknown key 'colour'" in problems["typo"]
    logged = caplog.text
    assert all(f"stimulus {name!r} cannot be served" in logged for name in problems)
    assert "stimulus #6 left out" in logged and "'no good id!'" in logged
    assert catalog.get("tp25") is None and catalog.problem("tp25") == problems["tp25"]
    with pytest.raises(StimulusError, match="not in the catalog"):
        catalog.spec("tp25", LoadOptions())


def test_the_service_lists_them_refuses_their_load_with_the_error_and_publishes_it(damaged: Path) -> None:
    transport = FakeTransport()
    clock = VirtualClock(60.0)
    service = Service(core=PresenterCore(CoreConfig(refresh_hz=60.0)), clock=clock, output=FakeOutput(),
                      transport=transport, catalog=ServedCatalog.read(damaged), event_log=None, rig_name="test",
                      config=LoopConfig(lockstep=True))  # fmt: skip
    transport.send(msg.ListCatalog(), request_id=1)
    transport.send(msg.Load(stimulus="tp25"), request_id=2)
    transport.send(msg.Arm(stimulus="pal", trial_id=1), request_id=3)
    transport.send(msg.Shutdown(), request_id=4)
    service.run()
    listed = {e["stimulus"]: e for e in transport.reply_to(1)["result"]["stimuli"]}
    assert set(listed) == {"tp30", "tp60", "tp25", "pal", "typo"}
    assert (listed["tp30"]["ok"], listed["tp30"]["error"], listed["tp30"]["frames"]) == (True, None, 10)
    assert (listed["tp25"]["ok"], listed["tp25"]["frames"], listed["tp25"]["fps"]) == (False, None, None)
    assert "expected an existing media file" in listed["tp25"]["error"]
    load = transport.reply_to(2)["error"]
    assert (load["code"], load["field"]) == ("load_failed", "stimulus")
    assert load["message"].startswith("load stimulus 'tp25': its catalog entry cannot be served: stimulus manifest")
    arm = transport.reply_to(3)["error"]
    assert arm["code"] == "not_loaded" and "'pal': its catalog entry cannot be served" in arm["message"]
    published = [e.message for e in transport.of(msg.LogEvent) if e.level == "warning"]
    assert sorted(m.split("'")[1] for m in published if m.startswith("catalog: stimulus")) == ["pal", "tp25", "typo"]
