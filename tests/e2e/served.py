"""A presenter served in a child process (`python -m presenter serve`), and controllers for it.

The child binds free loopback ports and prints its ready line, which `ServedPresenter.start` waits
for (a handshake, no sleeping); `connect` makes a `PresenterClient` and repeats `hello` until the
presenter's `log` event about it arrives, so the client's subscription is known to be live before
a test counts events. `trial_events` collects one trial's events and `check_accounted` asserts what the
loop guarantees on a wall clock whatever the machine's load: every refresh and every frame of the trial
is either shown or reported missed, and the counts agree.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

from protocol import (
    Event,
    FrameMissed,
    FrameShown,
    LogEvent,
    PresenterClient,
    RequestTimeoutError,
    TrialEnd,
    TrialOnset,
)
from tests.presenter.service.catalog_files import SMALL_RIG, write_catalog

PACED_RIG = SMALL_RIG.replace('kind = "virtual"', 'kind = "paced"')  # for controllers that sleep on the wall clock
READY = re.compile(r"presenter serve: ready; commands (\S+); events (\S+); log (\S+)")
START_TIMEOUT_S = 90.0  # a cold start imports PyAV and makes a GL context; never reached when it works
ANY_PORT = "tcp://127.0.0.1:*"


@dataclass
class ServedPresenter:
    process: subprocess.Popen[str]
    commands: str
    events: str
    log_path: Path
    trials: list[dict[str, object]] = field(default_factory=list)  # what tests expect in events.tsv

    @classmethod
    def start(cls, rig: Path, catalog: Path, log_dir: Path, *extra: str, commands: str = ANY_PORT,
              events: str = ANY_PORT) -> ServedPresenter:  # fmt: skip
        argv = [sys.executable, "-m", "presenter", "serve", "--rig", str(rig), "--catalog", str(catalog),
                "--commands", commands, "--events", events, "--log-dir", str(log_dir), *extra]  # fmt: skip
        process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert process.stdout is not None
        lines: list[str] = []
        reader = threading.Thread(target=lambda: lines.append(process.stdout.readline()), daemon=True)  # type: ignore[union-attr]
        reader.start()
        reader.join(START_TIMEOUT_S)
        match = READY.match(lines[0]) if lines else None
        if match is None:
            process.kill()
            _, err = process.communicate(timeout=30)
            raise AssertionError(f"presenter did not get ready: stdout {lines!r}, stderr {err[-3000:]}")
        return cls(process=process, commands=match[1], events=match[2], log_path=Path(match[3]))

    @classmethod
    def paced(cls, folder: Path) -> ServedPresenter:
        """The test catalog served in `folder` (catalog/, logs/) on the small rig, paced by the wall clock."""
        catalog = write_catalog(folder / "catalog", broken=False)
        rig = folder / "paced.toml"
        rig.write_text(PACED_RIG, encoding="utf-8")
        return cls.start(rig, catalog, folder / "logs")

    def connect(self, name: str, *, timeout_s: float = 10.0) -> PresenterClient:
        client = PresenterClient(self.commands, self.events, timeout_s=timeout_s).connect()
        try:
            handshake(client, name)
        except AssertionError:
            client.close()
            raise
        return client

    def signal(self, signum: signal.Signals) -> None:
        self.process.send_signal(signum)

    def finish(self, timeout_s: float = 60.0) -> tuple[int, str, str]:
        """Wait for the child to exit: (status, stdout after the ready line, stderr)."""
        out, err = self.process.communicate(timeout=timeout_s)
        return self.process.returncode, out, err

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.communicate(timeout=30)


def handshake(client: PresenterClient, name: str) -> LogEvent:
    """`hello` until its `log` event arrives: the subscription is live (after a connect or a restart)."""
    for _ in range(100):
        client.hello(name)
        try:
            return client.wait_event(LogEvent, timeout_s=0.2, match=lambda event: repr(name) in event.message)
        except RequestTimeoutError:
            continue
    raise AssertionError(f"no log event for {name!r}: the event subscription never came up")


@dataclass(frozen=True)
class TrialEvents:
    onset: TrialOnset
    shown: list[FrameShown]
    missed: list[FrameMissed]
    end: TrialEnd


def trial_events(client: PresenterClient, trial_id: str, *, timeout_s: float = 30.0) -> TrialEvents:
    """One trial's onset, frame, frame.missed and end events (the others read meanwhile are dropped)."""
    onset = client.wait_event(TrialOnset, timeout_s=timeout_s, match=lambda e: e.trial_id == trial_id)
    end = client.wait_event(TrialEnd, timeout_s=timeout_s, match=lambda e: e.trial_id == trial_id)
    events: list[Event] = []
    while (event := client.next_event(0)) is not None:
        events.append(event)
    shown = [e for e in events if isinstance(e, FrameShown) and e.trial_id == trial_id]
    missed = [e for e in events if isinstance(e, FrameMissed) and e.trial_id == trial_id]
    return TrialEvents(onset=onset, shown=shown, missed=missed, end=end)


def check_accounted(trial: TrialEvents, *, frames: int, refreshes_per_frame: int) -> None:
    """Every refresh of the trial, from its onset to the last one that showed it, showed it (a `frame`
    event) or is counted in a `frame.missed`; every stimulus frame was shown or is named by one;
    `trial.end` agrees. This holds however many refreshes the machine's load cost (the load decides
    only how many are missed).

    The span can be longer than the schedule: an image planned for the trial's last refresh that
    lands late still shows the trial (its refresh is counted missed, its flip shown). And the trial's
    frames leave the screen on the vsync after that span, or later when the flip that replaces them
    (the blank) is itself late: the last frame then stays until it lands, and `trial.end` says when
    (that refresh was not the trial's, so it is not its miss)."""
    onset, shown, missed, end = trial.onset, trial.shown, trial.missed, trial.end
    assert end.missed_refreshes == sum(m.missed_refreshes for m in missed), (end, missed)
    after_onset = sum(m.missed_refreshes for m in missed if m.vsync > onset.vsync)  # not a late onset's
    span = len(shown) + after_onset  # refreshes from the onset on, shown or missed
    vsyncs = [e.vsync for e in shown]
    assert vsyncs[:1] == [onset.vsync] and vsyncs == sorted(set(vsyncs)), (onset, vsyncs)
    assert vsyncs[-1] < onset.vsync + span <= end.vsync, (onset, end, vsyncs, missed)
    assert span >= frames * refreshes_per_frame, (onset, end, vsyncs, missed)
    unseen = set(range(frames)) - {e.frame for e in shown}
    assert unseen <= {f for m in missed for f in m.frames}, (unseen, missed)
    assert end.frames_shown == len({e.position for e in shown})
