"""The catalog while serving: `rescan` and `serve --watch` read it again, `catalog` pages and describes
each stimulus, and a display that cannot show a stimulus's rate says so when the service starts."""

from __future__ import annotations

import os
import shutil
import time
import tomllib
from pathlib import Path
from typing import Any

import pytest
import tomli_w

from authoring.export.stimfile import write_stimulus
from presenter.core import CoreConfig, PresenterCore, VirtualClock
from presenter.gpu.settings import CompositorSettings
from presenter.rig import core_config, load_rig
from presenter.service.output_port import OffscreenServiceOutput
from presenter.service.server import LoopConfig, Service
from presenter.service.stimuli import CatalogRescan, ServedCatalog, ServedStimulus
from protocol import wire as msg
from protocol.stimulus import ManifestEntry
from protocol.testpattern import make_stereo_frames
from protocol.wire import MAX_MESSAGE_BYTES, encode_reply
from tests.presenter.service.catalog_files import EYE_SIZE, write_catalog, write_rig
from tests.presenter.service.fakes import FakeOutput, FakeTransport


@pytest.fixture(scope="module")
def pristine(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_catalog(tmp_path_factory.mktemp("pristine"), broken=False)


@pytest.fixture
def folder(pristine: Path, tmp_path: Path) -> Path:
    """A copy of the catalog each test may change."""
    return Path(shutil.copytree(pristine, tmp_path / "catalog"))


def fake_service(catalog: ServedCatalog, refresh_hz: float = 60.0) -> tuple[Service, FakeTransport]:
    transport = FakeTransport()
    service = Service(core=PresenterCore(CoreConfig(refresh_hz=refresh_hz)), clock=VirtualClock(refresh_hz),
                      output=FakeOutput(), transport=transport, catalog=catalog, event_log=None, rig_name="test",
                      config=LoopConfig(lockstep=True))  # fmt: skip
    return service, transport


def gl_service(ctx: Any, folder: Path, tmp_path: Path) -> tuple[Service, FakeTransport]:
    rig = load_rig(write_rig(tmp_path))
    output = OffscreenServiceOutput(CompositorSettings.from_rig(rig), ctx=ctx)
    transport = FakeTransport()
    service = Service(core=PresenterCore(core_config(rig)), clock=VirtualClock(60.0, present=output.present),
                      output=output, transport=transport, catalog=ServedCatalog.read(folder), event_log=None,
                      rig_name="small", config=LoopConfig(lockstep=True))  # fmt: skip
    service.refresh()
    return service, transport


def request(service: Service, transport: FakeTransport, command: msg.Command, request_id: int) -> dict[str, Any]:
    transport.send(command, request_id=request_id)
    service.refresh()
    return transport.reply_to(request_id)


def until(
    service: Service, transport: FakeTransport, kind: type[msg.Event], limit_s: float = 60.0, **match: Any
) -> Any:
    """Refresh until an event of `kind` (matching) has been published; rescans and loads run in threads."""
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        for event in transport.of(kind):
            if all(getattr(event, key) == value for key, value in match.items()):
                return event
        service.refresh()
        time.sleep(0.001)
    raise AssertionError(f"no {kind.TOPIC} {match} within {limit_s} s")


def rescan(service: Service, transport: FakeTransport, request_id: int) -> msg.CatalogRescanned:
    seen = len(transport.of(msg.CatalogRescanned))
    assert request(service, transport, msg.Rescan(), request_id)["result"]["state"] in ("started", "running")
    deadline = time.monotonic() + 60.0
    while len(transport.of(msg.CatalogRescanned)) == seen:
        assert time.monotonic() < deadline, "no catalog.rescanned within 60 s"
        service.refresh()
        time.sleep(0.001)
    return transport.of(msg.CatalogRescanned)[seen]


def drop_entry(folder: Path, stimulus_id: str) -> None:
    path = folder / "catalog.toml"
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    data["stimulus"] = [entry for entry in data["stimulus"] if entry["id"] != stimulus_id]
    path.write_text(tomli_w.dumps(data), encoding="utf-8")


def add_stimulus(folder: Path, stimulus_id: str, frames: int, *, overwrite: bool = False) -> None:
    left, right = make_stereo_frames(frames, *EYE_SIZE)
    write_stimulus(folder, stimulus_id, list(left), list(right), fps=30, catalog=folder, overwrite=overwrite)


def test_catalog_describes_each_stimulus(pristine: Path) -> None:
    service, transport = fake_service(ServedCatalog.read(pristine))
    try:
        listed = {e["stimulus"]: e for e in request(service, transport, msg.ListCatalog(), 1)["result"]["stimuli"]}
        assert listed["tp30"]["layout"] == "separate"
        assert (listed["tp30"]["eye_width"], listed["tp30"]["eye_height"]) == EYE_SIZE
        assert listed["tp30"]["duration_s"] == pytest.approx(10 / 30)
        assert listed["tp25"]["duration_s"] == pytest.approx(4 / 25)
    finally:
        service.close()


def test_a_catalog_too_big_for_one_reply_is_listed_in_pages(pristine: Path) -> None:
    entry = ManifestEntry(id="x", manifest="x.stim.toml")
    items = {
        f"{i:0>120}": ServedStimulus(
            stimulus_id=f"{i:0>120}", frames=10, fps=50.0, stim_file="x.mkv", entry=entry, eye_size=(640, 480)
        )  # fmt: skip
        for i in range(1500)
    }
    service, transport = fake_service(ServedCatalog(pristine, items))
    try:
        listed: list[str] = []
        start: int | None = 0
        pages = 0
        while start is not None:
            transport.send(msg.ListCatalog(start=start), request_id=100 + pages)
            service.refresh()
            reply = transport.reply_to(100 + pages)
            assert reply["ok"], reply
            result = reply["result"]
            assert result["total"] == 1500 and result["stimuli"]
            listed += [e["stimulus"] for e in result["stimuli"]]
            assert result["next"] is None or result["next"] == len(listed)
            start, pages = result["next"], pages + 1
        assert listed == list(items) and pages >= 3  # 1500 entries of ~250 bytes: more than 64 KiB
        body = encode_reply(msg.OkReply(id=1, result=msg.CatalogResult(stimuli=(), total=1500)))
        assert len(body) < MAX_MESSAGE_BYTES
        past = request(service, transport, msg.ListCatalog(start=5000), 99)["result"]
        assert (past["stimuli"], past["total"], past["next"]) == ([], 1500, None)
    finally:
        service.close()


def test_the_start_says_which_stimuli_this_display_cannot_show_at_their_rate(pristine: Path) -> None:
    service, transport = fake_service(ServedCatalog.read(pristine))
    transport.send(msg.Shutdown(), request_id=1)
    service.run()
    warnings = [e.message for e in transport.of(msg.LogEvent) if e.level == "warning"]
    (tp25,) = [m for m in warnings if "'tp25'" in m]
    assert tp25.startswith("catalog: stimulus 'tp25' at 25 fps on a 60 Hz display: 2.4 refreshes per frame")
    assert "`allow_resample = true` in the rig file's [display] table" in tp25 and "will not arm" in tp25
    assert not [m for m in warnings if "'tp30'" in m or "'tp60'" in m]  # 2 and 1 refreshes per frame


def test_rescan_serves_added_entries_and_forgets_removed_ones(folder: Path) -> None:
    service, transport = fake_service(ServedCatalog.read(folder))
    try:
        unknown = request(service, transport, msg.Load(stimulus="grasp-new"), 1)["error"]
        assert unknown["code"] == "unknown_stimulus"
        add_stimulus(folder, "grasp-new", 5)
        drop_entry(folder, "tp60")
        event = rescan(service, transport, 2)
        assert (event.ok, event.added, event.removed, event.changed, event.broken) == (
            True, ("grasp-new",), ("tp60",), (), ()
        )  # fmt: skip
        assert event.stimuli == 3 and event.error is None
        listed = {e["stimulus"]: e for e in request(service, transport, msg.ListCatalog(), 3)["result"]["stimuli"]}
        assert set(listed) == {"tp30", "tp25", "grasp-new"} and listed["grasp-new"]["frames"] == 5
        gone = request(service, transport, msg.Load(stimulus="tp60"), 4)["error"]
        assert gone["code"] == "unknown_stimulus" and "tp60" not in gone["allowed"]
        infos = [e.message for e in transport.of(msg.LogEvent) if e.level == "info"]
        assert any("read again: 3 stimuli; 1 added (grasp-new), 1 removed (tp60)" in m for m in infos)
    finally:
        service.close()


def test_a_rescan_that_cannot_read_the_catalog_keeps_the_previous_one(folder: Path) -> None:
    service, transport = fake_service(ServedCatalog.read(folder))
    try:
        (folder / "catalog.toml").write_text("schema_version = [", encoding="utf-8")
        event = rescan(service, transport, 1)
        assert not event.ok and event.stimuli == 3 and "catalog.toml" in (event.error or "")
        listed = [e["stimulus"] for e in request(service, transport, msg.ListCatalog(), 2)["result"]["stimuli"]]
        assert sorted(listed) == ["tp25", "tp30", "tp60"]
        errors = [e.message for e in transport.of(msg.LogEvent) if e.level == "error"]
        assert any("the previous catalog stays" in m for m in errors)
    finally:
        service.close()


def test_a_broken_entry_a_rescan_finds_is_listed_with_its_error(folder: Path) -> None:
    service, transport = fake_service(ServedCatalog.read(folder))
    try:
        (folder / "tp25.mkv").unlink()
        event = rescan(service, transport, 1)
        assert event.broken == ("tp25",) and event.changed == () and event.removed == ()
        listed = {e["stimulus"]: e for e in request(service, transport, msg.ListCatalog(), 2)["result"]["stimuli"]}
        assert listed["tp25"]["ok"] is False and "expected an existing media file" in listed["tp25"]["error"]
        assert listed["tp25"]["layout"] is None and listed["tp25"]["duration_s"] is None
        load = request(service, transport, msg.Load(stimulus="tp25"), 3)["error"]
        assert load["code"] == "load_failed" and "expected an existing media file" in load["message"]
    finally:
        service.close()


@pytest.mark.gl
def test_a_loaded_stimulus_keeps_its_frames_until_loaded_again_and_survives_leaving_the_catalog(
    gl_ctx: Any, folder: Path, tmp_path: Path
) -> None:
    service, transport = gl_service(gl_ctx, folder, tmp_path)
    try:
        assert request(service, transport, msg.Load(stimulus="tp30"), 1)["ok"]
        assert until(service, transport, msg.StimulusLoaded, stimulus="tp30").frames == 10
        assert request(service, transport, msg.Load(stimulus="tp60"), 2)["ok"]
        assert until(service, transport, msg.StimulusLoaded, stimulus="tp60").ok
        add_stimulus(folder, "tp30", 4, overwrite=True)  # same id and files, 4 frames now
        drop_entry(folder, "tp60")
        event = rescan(service, transport, 3)
        assert (event.changed, event.removed) == (("tp30",), ("tp60",))
        warnings = [e.message for e in transport.of(msg.LogEvent) if e.level == "warning"]
        assert any("loaded stimulus 'tp30' changed; its loaded frames are the old ones" in m for m in warnings)
        assert any("loaded stimulus 'tp60' left the catalog" in m for m in warnings)
        # The loaded frames are what a trial plays until `load` loads the new ones.
        armed = request(service, transport, msg.Arm(stimulus="tp30", trial_id=1), 4)
        assert armed["result"]["frames"] == 10
        assert request(service, transport, msg.Blank(), 5)["ok"]
        assert request(service, transport, msg.Load(stimulus="tp30"), 6)["result"]["state"] == "loading"
        reloaded = until(service, transport, msg.StimulusLoaded, stimulus="tp30", frames=4)
        assert reloaded.ok
        assert request(service, transport, msg.Arm(stimulus="tp30", trial_id=2), 7)["result"]["frames"] == 4
        assert request(service, transport, msg.Blank(), 8)["ok"]
        assert request(service, transport, msg.Load(stimulus="tp30"), 9)["result"]["state"] == "loaded"  # no-op now
        # tp60 left the catalog: still armable and unloadable while loaded, then unknown.
        assert request(service, transport, msg.Arm(stimulus="tp60", trial_id=3), 10)["ok"]
        assert request(service, transport, msg.Blank(), 11)["ok"]
        assert request(service, transport, msg.Unload(stimulus="tp60"), 12)["result"]["bytes_freed"] > 0
        assert (
            request(service, transport, msg.Arm(stimulus="tp60", trial_id=4), 13)["error"]["code"] == "unknown_stimulus"
        )
    finally:
        service.close()


def test_watching_rescans_when_the_catalog_or_a_listed_file_changes(folder: Path) -> None:
    watcher = CatalogRescan(ServedCatalog.read(folder), watch_s=0.05)
    try:

        def next_catalog(limit_s: float = 60.0) -> ServedCatalog:
            deadline = time.monotonic() + limit_s
            while time.monotonic() < deadline:
                taken = watcher.take()
                if taken is not None:
                    assert isinstance(taken, ServedCatalog), taken
                    return taken
                time.sleep(0.02)
            raise AssertionError(f"no rescan within {limit_s} s")

        drop_entry(folder, "tp60")
        assert next_catalog().ids == ("tp30", "tp25")
        manifest = folder / "tp30.stim.toml"
        stat = manifest.stat()
        os.utime(manifest, ns=(stat.st_atime_ns, stat.st_mtime_ns + 5_000_000_000))  # a listed file edited
        assert next_catalog().ids == ("tp30", "tp25")
    finally:
        watcher.close()


def test_a_rescan_asked_for_while_one_runs_is_not_started_twice(folder: Path) -> None:
    rescanner = CatalogRescan(ServedCatalog.read(folder))
    try:
        first = rescanner.start()
        second = rescanner.start()
        assert first and not second
        deadline = time.monotonic() + 60.0
        while (taken := rescanner.take()) is None:
            assert time.monotonic() < deadline
            time.sleep(0.01)
        assert isinstance(taken, ServedCatalog) and rescanner.take() is None and rescanner.start()
    finally:
        rescanner.close()


class _ReadAgain:
    """A rescanner whose next rescan has read `catalog` (the service takes it at the next refresh)."""

    def __init__(self, catalog: ServedCatalog) -> None:
        self.catalog: ServedCatalog | None = catalog

    def start(self) -> bool:
        return True

    def take(self) -> ServedCatalog | None:
        catalog, self.catalog = self.catalog, None
        return catalog

    def close(self) -> None:
        pass


def test_a_rescan_whose_ids_take_70_kib_is_published_in_parts(pristine: Path) -> None:
    entry = ManifestEntry(id="x", manifest="x.stim.toml")
    ids = [f"new-{i:0>30}" for i in range(2100)]  # 2,100 ids of 34 characters: about 78 KB of JSON
    items = {i: ServedStimulus(stimulus_id=i, frames=10, fps=50.0, stim_file="x.mkv", entry=entry) for i in ids}
    service, transport = fake_service(ServedCatalog(pristine, {}))
    service.rescanner = _ReadAgain(ServedCatalog(pristine, items))  # type: ignore[assignment]
    try:
        service.refresh()
        parts = transport.of(msg.CatalogRescanned)
        assert len(parts) >= 2 and [p.seq for p in parts] == list(range(len(parts)))
        assert [i for p in parts for i in p.added] == ids  # every id, in order, none dropped
        assert all(p.ok and p.stimuli == len(ids) for p in parts)
        assert any(f"its ids are sent in {len(parts)} events" in e.message for e in transport.of(msg.LogEvent))
    finally:
        service.close()
