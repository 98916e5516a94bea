"""The service in-process on the shared EGL context and the virtual clock: loading, refusals, the log.

Commands go through an in-memory transport (the network edge has its own tests); stimuli are real
files decoded by worker threads, so the refreshes a load takes vary, but everything a test asserts
about frames and vsyncs is exact.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from presenter.core import PresenterCore, VirtualClock
from presenter.gpu.residency import Residency
from presenter.gpu.settings import CompositorSettings
from presenter.media.frames import ArraySource
from presenter.rig import core_config, load_rig
from presenter.service.eventlog import EventLog
from presenter.service.loader import STARVED_EVERY, STARVED_REFRESHES, Loader, UploadBudget
from presenter.service.output_port import OffscreenServiceOutput
from presenter.service.server import LoopConfig, Service
from presenter.service.stimuli import LoadOptions, ServedCatalog
from protocol import wire as msg
from tests.presenter.service.catalog_files import write_catalog, write_rig
from tests.presenter.service.fakes import FakeTransport

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def catalog_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_catalog(tmp_path_factory.mktemp("catalog"))


def make_service(ctx: Any, catalog_dir: Path, tmp_path: Path, *, budget_bytes: int | None = None,
                 upload_bytes: int = 8_000_000, verify_tags: int = 0, log: bool = False) -> tuple[Service, FakeTransport]:  # fmt: skip
    rig = load_rig(write_rig(tmp_path))
    output = OffscreenServiceOutput(CompositorSettings.from_rig(rig), ctx=ctx, budget_bytes=budget_bytes)
    clock = VirtualClock(60.0, present=output.present)
    transport = FakeTransport()
    event_log = (
        EventLog.open(
            tmp_path / "logs", t_origin=0.0, rig="small", refresh_hz=60.0, tags=verify_tags > 0, session="ses-test"
        )
        if log or verify_tags
        else None
    )
    config = LoopConfig(lockstep=True, upload_bytes_per_refresh=upload_bytes, verify_tags_every=verify_tags)
    service = Service(core=PresenterCore(core_config(rig)), clock=clock, output=output, transport=transport,
                      catalog=ServedCatalog.read(catalog_dir), event_log=event_log, rig_name="small", config=config)  # fmt: skip
    service.refresh()
    return service, transport


def run_until(
    service: Service, transport: FakeTransport, kind: type[msg.Event], limit: int = 100_000, **match: Any
) -> Any:
    for _ in range(limit):
        for event in transport.of(kind):
            if all(getattr(event, key) == value for key, value in match.items()):
                return event
        service.refresh()
    raise AssertionError(f"no {kind.TOPIC} {match} within {limit} refreshes")


def request(service: Service, transport: FakeTransport, command: msg.Command, request_id: int) -> dict[str, Any]:
    transport.send(command, request_id=request_id)
    service.refresh()
    return transport.reply_to(request_id)


def load(service: Service, transport: FakeTransport, stimulus_id: str, request_id: int) -> msg.StimulusLoaded:
    assert request(service, transport, msg.Load(stimulus=stimulus_id), request_id)["result"]["state"] == "loading"
    return run_until(service, transport, msg.StimulusLoaded, stimulus=stimulus_id)


def test_loading_while_a_trial_plays_uploads_in_slices_and_costs_the_trial_nothing(
    gl_ctx: Any, catalog_dir: Path, tmp_path: Path
) -> None:
    service, transport = make_service(gl_ctx, catalog_dir, tmp_path, upload_bytes=1)  # one eye frame a refresh
    try:
        assert load(service, transport, "tp30", 1).ok
        assert request(service, transport, msg.Arm(stimulus="tp30", trial_id=7, loops=100_000), 2)["ok"]
        assert request(service, transport, msg.Play(trial_id=7), 3)["ok"]
        loading = request(service, transport, msg.Load(stimulus="tp60"), 4)
        t_load = service.clock.now()
        loaded = run_until(service, transport, msg.StimulusLoaded, stimulus="tp60")
        stopped = request(service, transport, msg.Stop(), 5)["result"]
        end = run_until(service, transport, msg.TrialEnd, trial_id=7)
        assert loading["result"]["state"] == "loading" and stopped["trial_id"] == 7
        assert (
            loaded.ok and loaded.frames == 6 and loaded.fps == 60.0 and loaded.bytes == 2 * 6 * 160 * 120 * 3 // 2
        )  # YUV 4:2:0 planes
        assert loaded.t - t_load >= 12 / 60.0 - 1e-9  # 12 eye frames, one per refresh, while the trial played
        frames = [e for e in transport.of(msg.FrameShown) if e.trial_id == 7]
        assert len(frames) > 12 and [e.frame for e in frames] == [k // 2 % 10 for k in range(len(frames))]
        assert [e.vsync for e in frames] == list(range(frames[0].vsync, frames[0].vsync + len(frames)))
        assert end.missed_refreshes == 0 and not transport.of(msg.FrameMissed) and end.vsync == frames[-1].vsync + 1
        assert (
            request(service, transport, msg.Arm(stimulus="tp60", trial_id=8), 6)["result"]["refreshes_per_frame"] == 1.0
        )
    finally:
        service.close()


def test_refusals_say_what_was_attempted_and_what_is_allowed(gl_ctx: Any, catalog_dir: Path, tmp_path: Path) -> None:
    service, transport = make_service(gl_ctx, catalog_dir, tmp_path)
    try:

        def error(command: msg.Command, request_id: int) -> dict[str, Any]:
            body = request(service, transport, command, request_id)
            assert body["ok"] is False, body
            return body["error"]

        unknown = error(msg.Load(stimulus="grasp-99"), 1)
        assert unknown["code"] == "unknown_stimulus" and unknown["field"] == "stimulus"
        assert "'grasp-99': not in the catalog" in unknown["message"] and "tp30" in unknown["allowed"]
        assert error(msg.Arm(stimulus="nope", trial_id=1), 2)["code"] == "unknown_stimulus"
        assert error(msg.Unload(stimulus="nope"), 3)["code"] == "unknown_stimulus"
        not_loaded = error(msg.Arm(stimulus="tp30", trial_id=1), 4)
        assert not_loaded["code"] == "not_loaded" and "'tp30' is not loaded" in not_loaded["message"]
        not_armed = error(msg.Play(), 5)
        assert not_armed["code"] == "not_armed" and "nothing is armed" in not_armed["message"]
        assert error(msg.Unload(stimulus="tp30"), 6)["code"] == "not_loaded"
        assert load(service, transport, "tp25", 7).ok
        warning = [
            e.message
            for e in transport.of(msg.LogEvent)
            if "tp25" in e.message and not e.message.startswith("refused ")
        ]  # not a refusal naming it
        assert warning and "will not arm on this display" in warning[0]
        bad_rate = error(msg.Arm(stimulus="tp25", trial_id=2), 8)
        assert bad_rate["code"] == "bad_rate"
        assert "at 25 fps on a 60 Hz display: 2.4 refreshes per frame" in bad_rate["message"]
        assert bad_rate["field"] == "[display] allow_resample" and "allow_resample = true" in bad_rate["allowed"]
        assert load(service, transport, "tp30", 9).ok
        assert request(service, transport, msg.Arm(stimulus="tp30", trial_id=3), 10)["ok"]
        busy = error(msg.Unload(stimulus="tp30"), 11)
        assert busy["code"] == "busy" and "it is armed" in busy["message"]
        wrong = error(msg.Play(trial_id=4), 12)
        assert wrong["code"] == "not_armed" and "the armed trial is 3" in wrong["message"]
        assert request(service, transport, msg.Load(stimulus="tp30"), 13)["result"]["state"] == "loaded"  # no-op
        other = error(msg.Load(stimulus="tp30", swap_eyes=True), 14)  # would reload it while armed
        assert other["code"] == "busy" and "load 'tp30' with other options" in other["message"]
    finally:
        service.close()


def test_a_failed_load_says_why_and_leaves_the_rest_as_it_was(gl_ctx: Any, catalog_dir: Path, tmp_path: Path) -> None:
    service, transport = make_service(gl_ctx, catalog_dir, tmp_path, budget_bytes=900_000)
    try:
        broken = load(service, transport, "broken", 1)  # its media is cut in half
        assert not broken.ok and broken.error_code == "load_failed" and broken.frames is None
        assert "broken.mkv" in broken.error_message
        assert any(word in broken.error_message for word in ("truncated", "corrupt", "mismatch")), broken.error_message
        assert load(service, transport, "tp30", 2).ok  # 576000 bytes: the failed load holds nothing
        over = load(service, transport, "tp60", 3)  # 345600 more
        assert not over.ok and "over the GPU memory budget" in over.error_message
        status = request(service, transport, msg.Status(), 4)["result"]
        assert status["loaded"] == ["tp30"] and status["loading"] == [] and status["state"] == "idle"
        catalog = request(service, transport, msg.ListCatalog(), 5)["result"]["stimuli"]
        assert {(e["stimulus"], e["frames"], e["fps"], e["loaded"]) for e in catalog} >= {
            ("tp30", 10, 30.0, True), ("tp60", 6, 60.0, False), ("broken", 6, 30.0, False)}  # fmt: skip
    finally:
        service.close()


def test_every_eye_is_read_back_and_a_swapped_load_is_caught(gl_ctx: Any, catalog_dir: Path, tmp_path: Path) -> None:
    service, transport = make_service(gl_ctx, catalog_dir, tmp_path, verify_tags=3)
    try:
        assert load(service, transport, "tp30", 1).ok
        request(service, transport, msg.Arm(stimulus="tp30", trial_id="plain", end_frame=4), 2)
        request(service, transport, msg.Play(), 3)
        run_until(service, transport, msg.TrialEnd, trial_id="plain")
        assert request(service, transport, msg.Unload(stimulus="tp30"), 4)["result"]["bytes_freed"] == 576_000
        transport.send(msg.Load(stimulus="tp30", swap_eyes=True), request_id=5)  # a normal file, told it is swapped
        assert run_until(service, transport, msg.StimulusLoaded, stimulus="tp30", seq=1).ok
        request(service, transport, msg.Arm(stimulus="tp30", trial_id="swapped", start_frame=2, end_frame=3), 6)
        request(service, transport, msg.Play(), 7)
        run_until(service, transport, msg.TrialEnd, trial_id="swapped")
    finally:
        service.close()
    assert service.event_log is not None and service.event_log.tags_path is not None
    with service.event_log.tags_path.open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle, delimiter="\t"))
    plain = [row for row in rows if row["trial_id"] == "plain"]
    swapped = [row for row in rows if row["trial_id"] == "swapped"]
    # every 3rd refresh of 10 (frames 0..4 held 2): refreshes 0, 3, 6, 9 -> frames 0, 1, 3, 4; both eyes
    assert [(row["frame"], row["display_eye"]) for row in plain] == [
        (str(f), eye) for f in (0, 1, 3, 4) for eye in ("left", "right")]  # fmt: skip
    assert all(row["ok"] == "true" and row["tag_eye"] == row["display_eye"] == row["expected_eye"]
               and row["tag_index"] == row["frame"] for row in plain)  # fmt: skip
    assert [(row["frame"], row["display_eye"], row["tag_eye"], row["ok"]) for row in swapped] == [
        ("2", "left", "right", "false"), ("2", "right", "left", "false"),
        ("3", "left", "right", "false"), ("3", "right", "left", "false")]  # fmt: skip


def test_shutdown_stops_the_playing_trial_logs_it_and_closes(gl_ctx: Any, catalog_dir: Path, tmp_path: Path) -> None:
    service, transport = make_service(gl_ctx, catalog_dir, tmp_path, log=True)
    assert load(service, transport, "tp30", 1).ok
    request(service, transport, msg.Arm(stimulus="tp30", trial_id="long", loops=100), 2)
    request(service, transport, msg.Play(), 3)
    onset = run_until(service, transport, msg.TrialOnset)
    status = request(service, transport, msg.Status(), 4)["result"]
    assert status["state"] == "playing" and status["trial_id"] == "long" and status["stimulus"] == "tp30"
    transport.send(msg.Shutdown(), request_id=5)
    transport.send(msg.Status(), request_id=6)
    service.run()  # answers, stops the trial, logs it, closes
    assert transport.reply_to(5)["ok"] is True and transport.closed
    late = transport.reply_to(6)
    assert late["error"]["code"] == "bad_state" and "shutting down" in late["error"]["message"]
    end = transport.of(msg.TrialEnd)[-1]
    assert end.reason == "stopped" and end.trial_id == "long"
    assert service.event_log is not None
    with service.event_log.events_path.open(encoding="utf-8") as handle:
        (row,) = list(csv.DictReader(handle, delimiter="\t"))
    assert row["trial_id"] == "long" and row["reason"] == "stopped" and row["trial_type"] == "tp30"
    assert row["stim_file"] == "tp30.mkv" and row["onset_vsync"] == str(onset.vsync)
    assert float(row["onset"]) == pytest.approx(onset.t_flip, abs=1e-6)
    assert int(row["frames_shown"]) == end.frames_shown and row["missed_refreshes"] == "0"


def test_a_load_with_no_time_left_still_finishes_slowly(gl_ctx: Any) -> None:
    frames = np.zeros((2, 8, 8, 3), np.uint8)
    residency = Residency(gl_ctx)
    loader = Loader(
        residency, lambda stimulus_id, options: ArraySource.from_rgb(frames, frames.copy(), stimulus_id="s")
    )
    try:
        loader.start("s", LoadOptions())
        done: list[Any] = []
        refreshes = 0
        while not done and refreshes < 1000:
            refreshes += 1
            done = loader.step(UploadBudget(max_bytes=10**9, deadline=0.0, now=lambda: 1.0))  # always too late
        assert done and done[0].stimulus_id == "s" and "s" in residency
        # 4 eye frames: the first after STARVED_REFRESHES, then one every STARVED_EVERY; the end is seen then too
        assert refreshes == STARVED_REFRESHES + 4 * STARVED_EVERY
    finally:
        loader.close()
        residency.release()
