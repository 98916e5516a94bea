"""End to end over tcp loopback: a served presenter (child process, virtual clock) and controllers.

Twenty trials with varied ranges, loops, end states and `at` onsets: every onset, frame and end event
is checked exactly against the vsync grid; a controller that dies mid-trial; then shutdown, and the
session's events.tsv and the eye tags read back from the offscreen buffers (`--verify-tags 3`).
"""

from __future__ import annotations

import csv
import subprocess
import sys
import textwrap
from collections.abc import Iterator

import pytest

from protocol import FrameMissed, FrameShown, PresenterClient, StimulusLoaded, TrialEnd, TrialOnset
from tests.e2e.served import ServedPresenter
from tests.presenter.service.catalog_files import STIMULI, write_catalog, write_rig

pytestmark = pytest.mark.slow

PERIOD = 1 / 60
HOLDS = {stimulus_id: 60 // fps for stimulus_id, (_, fps) in STIMULI.items()}


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServedPresenter]:
    folder = tmp_path_factory.mktemp("served")
    catalog = write_catalog(folder / "catalog", broken=False)
    presenter = ServedPresenter.start(write_rig(folder), catalog, folder / "logs", "--verify-tags", "3")
    yield presenter
    presenter.kill()


def drain(client: PresenterClient) -> list[object]:
    events = []
    while (event := client.next_event(0)) is not None:
        events.append(event)
    return events


def ensure_loaded(client: PresenterClient, stimulus_id: str) -> None:
    if client.load(stimulus_id).state == "loading":
        loaded = client.wait_event(StimulusLoaded, timeout_s=30, match=lambda e: e.stimulus == stimulus_id)
        assert loaded.ok, loaded.error_message


def trial_plan(index: int) -> dict[str, object]:
    stimulus = "tp30" if index % 2 == 0 else "tp60"
    frames = STIMULI[stimulus][0]
    start = index % 3
    end = None if index % 4 == 1 else min(frames - 1, start + 1 + index % 4)
    return dict(trial_id=f"t{index:02d}", stimulus=stimulus, start_frame=start, end_frame=end,
                loops=1 + index % 3, on_end="hold" if index % 4 == 0 else "blank", at=index % 5 == 4)  # fmt: skip


def test_twenty_trials_every_onset_frame_and_end_exact(served: ServedPresenter) -> None:
    with served.connect("twenty") as client:
        sync = client.sync_time(4)
        assert sync.samples == 4
        for stimulus in ("tp30", "tp60"):
            ensure_loaded(client, stimulus)
        for index in range(20):
            plan = trial_plan(index)
            trial_id = str(plan["trial_id"])
            armed = client.arm(str(plan["stimulus"]), trial_id, start_frame=int(plan["start_frame"]),  # type: ignore[arg-type]
                               end_frame=plan["end_frame"], loops=int(plan["loops"]), on_end=plan["on_end"])  # type: ignore[arg-type]  # fmt: skip
            hold = HOLDS[armed.stimulus]
            last = (
                armed.end_frame
                if hasattr(armed, "end_frame")
                else (plan["end_frame"] or STIMULI[armed.stimulus][0] - 1)
            )
            sequence = [f for _ in range(armed.loops) for f in range(int(plan["start_frame"]), int(last) + 1)]  # type: ignore[arg-type]
            assert armed.frames * armed.loops == len(sequence) and armed.refreshes_per_frame == hold
            drain(client)
            at = client.time() + 0.25 if plan["at"] else None
            played = client.play(trial_id, at=at)
            end = client.wait_event(TrialEnd, timeout_s=30, match=lambda e, t=trial_id: e.trial_id == t)
            events = drain(client)
            (onset,) = [e for e in events if isinstance(e, TrialOnset)]
            shown = [e for e in events if isinstance(e, FrameShown) and e.trial_id == trial_id]
            assert not [e for e in events if isinstance(e, FrameMissed)]
            # onset: exactly the vsync the reply promised, at its predicted time
            assert (onset.trial_id, onset.target_vsync, onset.t_target) == (
                trial_id,
                played.target_vsync,
                played.t_target,
            )
            assert onset.vsync == played.target_vsync  # exact; times to the ulp (the core anchors `at` times)
            assert onset.t_flip == pytest.approx(played.t_target, abs=1e-9)
            assert onset.t_receipt == played.t_receipt < played.t_target
            if at is None:
                assert played.t_target - played.t_receipt == pytest.approx(PERIOD, abs=1e-9)  # the next vsync
            else:
                assert abs(played.t_target - at) <= PERIOD / 2 + 1e-9 and not played.late
            # frames: each held exactly `hold` refreshes, one event per refresh, no vsync skipped
            assert [e.frame for e in shown] == [f for f in sequence for _ in range(hold)]
            assert [e.vsync for e in shown] == list(range(onset.vsync, onset.vsync + len(sequence) * hold))
            assert [e.t_flip for e in shown] == pytest.approx(
                [onset.t_flip + k * PERIOD for k in range(len(shown))], abs=1e-9
            )
            assert [e.loop for e in shown] == [k // (hold * armed.frames) for k in range(len(shown))]
            # end: all frames, nothing missed, on the first vsync after the last frame
            assert (end.frames_shown, end.missed_refreshes, end.reason) == (len(sequence), 0, "completed")
            assert end.vsync == shown[-1].vsync + 1 and end.t_end == pytest.approx(shown[-1].t_flip + PERIOD, abs=1e-9)
            served.trials.append(dict(trial_id=trial_id, stimulus=armed.stimulus, vsync=onset.vsync, t_flip=onset.t_flip,
                                      frames=len(sequence), end_vsync=end.vsync,
                                      shown={e.vsync: e.frame for e in shown}))  # fmt: skip
        assert client.gaps == ()
        assert client.status().missed_refreshes == 0


CONTROLLER = textwrap.dedent(
    """
    import os, sys
    from protocol.client import PresenterClient
    from protocol.wire import StimulusLoaded
    client = PresenterClient(sys.argv[1], None, timeout_s=10).connect()
    client.hello("doomed")
    client.load("tp60")
    client.arm("tp60", "orphan", loops=40)
    played = client.play()
    print(played.target_vsync, flush=True)
    os._exit(0)  # dies mid-trial: no close, no goodbye
    """
)


def test_a_controller_that_dies_mid_trial_leaves_a_complete_logged_trial(served: ServedPresenter) -> None:
    with served.connect("watcher") as watcher:
        ensure_loaded(watcher, "tp60")
        done = subprocess.run([sys.executable, "-c", CONTROLLER, served.commands], capture_output=True, text=True,
                              timeout=60, check=False)  # fmt: skip
        assert done.returncode == 0, done.stderr
        onset = watcher.wait_event(TrialOnset, timeout_s=30, match=lambda e: e.trial_id == "orphan")
        end = watcher.wait_event(TrialEnd, timeout_s=30, match=lambda e: e.trial_id == "orphan")
        assert onset.vsync == int(done.stdout.split()[0])
        assert (end.reason, end.frames_shown, end.missed_refreshes) == ("completed", 240, 0)
        assert watcher.status().state == "idle"
    served.trials.append(dict(trial_id="orphan", stimulus="tp60", vsync=onset.vsync, t_flip=onset.t_flip, frames=240,
                              end_vsync=end.vsync, shown={}))  # fmt: skip


def test_shutdown_exits_0_and_the_log_holds_every_trial_and_every_eye(served: ServedPresenter) -> None:
    with served.connect("closer") as client:
        client.shutdown()
    status, out, err = served.finish()
    assert status == 0, err
    assert "presenter serve: stopped after" in out
    with served.log_path.open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle, delimiter="\t"))
    assert [row["trial_id"] for row in rows] == [str(trial["trial_id"]) for trial in served.trials]
    for row, trial in zip(rows, served.trials, strict=True):
        assert (row["trial_type"], row["stim_file"]) == (trial["stimulus"], f"{trial['stimulus']}.mkv")
        assert (row["onset_vsync"], row["target_vsync"], row["end_vsync"]) == (str(trial["vsync"]),) * 2 + (
            str(trial["end_vsync"]),
        )
        assert float(row["onset"]) == pytest.approx(trial["t_flip"], abs=1e-6)  # virtual time starts at 0
        assert (row["frames_shown"], row["missed_refreshes"], row["reason"]) == (str(trial["frames"]), "0", "completed")
    tags_path = served.log_path.with_name(served.log_path.name.replace("_events.tsv", "_tags.tsv"))
    with tags_path.open(encoding="utf-8") as handle:
        tags = list(csv.DictReader(handle, delimiter="\t"))
    shown = {(str(t["trial_id"]), vsync): frame for t in served.trials for vsync, frame in t["shown"].items()}  # type: ignore[attr-defined]
    checked = [row for row in tags if row["trial_id"] != "orphan"]
    assert len(checked) >= 2 * 20 and {row["display_eye"] for row in checked} == {"left", "right"}
    for row in checked:
        assert row["ok"] == "true" and row["tag_eye"] == row["display_eye"], row
        assert int(row["tag_index"]) == int(row["frame"]) == shown[(row["trial_id"], int(row["vsync"]))], row
