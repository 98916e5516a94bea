"""The scheduler's refresh policy, without GL or sockets: what it draws into which image, when commands
act, when a held reply goes out.

`ScriptedPort` is the loop port: commands arrive at scripted times, each draw costs `draw_s` of
scripted time, and everything the scheduler asks of it is logged. The paced policy runs on a
`PacedClock` whose time and sleep are the script's; lockstep runs on the `VirtualClock`. Time is the
script's, never the machine's, so every outcome below is what the policy guarantees.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import pytest

from presenter.core import (
    Answer,
    CoreConfig,
    FramePlan,
    Image,
    PacedClock,
    Pacing,
    Picture,
    PresenterCore,
    Received,
    Scheduler,
    StimulusInfo,
    TrialEnd,
    TrialOnset,
    VirtualClock,
)
from presenter.core.events import CoreEvent

T0 = 100.0
HZ = 60.0
PERIOD = 1.0 / HZ
GRASP = StimulusInfo(stimulus_id="grasp", frame_count=4, fps=30.0)  # each frame held 2 refreshes


def vsync_time(k: int) -> float:
    return T0 + k * PERIOD


class ScriptedTime:
    def __init__(self) -> None:
        self.t = T0

    def now(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.t += max(0.0, seconds)


Effect = Callable[["Harness"], bool]  # carries a command out on the core; True when accepted


@dataclass
class ScriptedPort:
    """A `LoopPort`: commands at scripted times, draws that cost time, a log of what was asked."""

    time: ScriptedTime | None
    draw_s: float = 0.0
    supports_standby: bool = True
    keeps_images: bool = True
    harness: Harness | None = None
    inbox: list[tuple[float, str, Effect]] = field(default_factory=list)
    log: list[tuple[object, ...]] = field(default_factory=list)
    spin_overrun: float = 0.0  # the next spin ends this long after its deadline (the thread stalled), once
    images: dict[Image, Picture | None] = field(default_factory=lambda: {"shown": None, "standby": None})
    presented: list[Picture | None] = field(default_factory=list)

    def send(self, name: str, effect: Effect, *, at: float = 0.0) -> None:
        self.inbox.append((at, name, effect))
        self.inbox.sort(key=lambda item: item[0])

    def _now(self) -> float:
        assert self.harness is not None
        return self.harness.clock.now()

    def receive(self) -> Received | None:
        if not self.inbox or self.inbox[0][0] > self._now():
            return None
        _, name, effect = self.inbox.pop(0)

        def act() -> Answer:
            assert self.harness is not None
            accepted = effect(self.harness)
            self.log.append(("acted", name, self._now()))
            return Answer(accepted=accepted, send=lambda: self.log.append(("replied", name, self._now())))

        return Received(command=name, t_received=self._now(), act=act)

    def wait(self, timeout_s: float) -> None:
        self.log.append(("wait", timeout_s))
        if self.time is not None:
            arrival = self.inbox[0][0] if self.inbox else None
            deadline = self.time.t + timeout_s
            self.time.t = arrival if arrival is not None and self.time.t <= arrival <= deadline else deadline

    def spin(self, timeout_s: float) -> None:
        self.log.append(("spin", timeout_s))
        if self.spin_overrun and self.time is not None:
            self.time.t += timeout_s + self.spin_overrun
            self.spin_overrun = 0.0
            return
        self.wait(timeout_s)

    def draw(self, image: Image, plan: FramePlan) -> None:
        self.log.append(("draw", image, plan.picture))
        self.images[image] = plan.picture
        if self.time is not None:
            self.time.t += self.draw_s

    def promote(self) -> None:
        self.log.append(("promote",))
        self.images["shown"], self.images["standby"] = self.images["standby"], None

    def upload(self, deadline: float | None) -> None:
        self.log.append(("upload", deadline))

    def image_final(self, plan: FramePlan) -> None:
        self.presented.append(self.images["shown"])
        assert self.images["shown"] == plan.picture  # what is queued is what was planned
        if not self.keeps_images:
            self.images["shown"] = None

    def of(self, kind: str) -> list[tuple[object, ...]]:
        return [entry for entry in self.log if entry[0] == kind]


@dataclass
class Harness:
    core: PresenterCore
    clock: PacedClock | VirtualClock
    port: ScriptedPort
    scheduler: Scheduler
    events: list[CoreEvent] = field(default_factory=list)
    plans: list[FramePlan] = field(default_factory=list)

    def refresh(self) -> FramePlan:
        plan = self.scheduler.prepare()
        self.plans.append(plan)
        self.events.extend(self.scheduler.flipped(self.clock.swap()))
        return plan

    def run_until(self, kind: type, limit: int = 100) -> CoreEvent:
        for _ in range(limit):
            self.refresh()
            found = [event for event in self.events if isinstance(event, kind)]
            if found:
                return found[-1]
        raise AssertionError(f"no {kind.__name__} within {limit} refreshes")


def harness(*, paced: bool = True, draw_s: float = 0.008, standby: bool = True, keeps_images: bool = True) -> Harness:
    time = ScriptedTime() if paced else None
    port = ScriptedPort(time=time, draw_s=draw_s, supports_standby=standby, keeps_images=keeps_images)
    clock: PacedClock | VirtualClock
    if time is not None:
        clock = PacedClock(HZ, time_fn=time.now, sleep_fn=time.sleep, t0_s=T0)
    else:
        clock = VirtualClock(HZ, t0_s=T0)
    core = PresenterCore(CoreConfig(refresh_hz=HZ))
    core.begin_load(GRASP.stimulus_id)
    core.finish_load(GRASP)
    scheduler = Scheduler(core=core, clock=clock, port=port, pacing=Pacing(lockstep=not paced))
    h = Harness(core=core, clock=clock, port=port, scheduler=scheduler)
    port.harness = h
    h.refresh()  # vsync 1: blank
    return h


def arm(trial_id: str = "t", **options: object) -> Effect:
    def effect(h: Harness) -> bool:
        h.core.arm("grasp", trial_id=trial_id, **options)  # type: ignore[arg-type]
        return True

    return effect


def play(h: Harness) -> bool:
    h.core.play(t_received=h.clock.now(), next_vsync=h.scheduler.next_target())
    return True


def fixation(h: Harness) -> bool:
    h.core.set_fixation(h.core.fixation.changed(visible=True))
    return True


def test_lockstep_acts_on_each_command_at_the_refresh_start_and_draws_each_plan_once() -> None:
    h = harness(paced=False)
    h.port.send("arm", arm())
    h.port.send("play", play)
    onset = h.run_until(TrialOnset)
    assert isinstance(onset, TrialOnset) and onset.vsync == onset.target_vsync == 2
    h.run_until(TrialEnd)
    assert not h.port.of("wait") and not h.port.of("spin")  # lockstep never waits
    assert all(entry[1] == "shown" for entry in h.port.of("draw")) and not h.port.of("promote")
    planned = [plan.picture for plan in h.plans]
    changes = [picture for k, picture in enumerate(planned) if k == 0 or picture != planned[k - 1]]
    assert [entry[2] for entry in h.port.of("draw")] == changes  # each new picture drawn once
    assert [plan.left_frame for plan in h.plans if plan.content == "frame"] == [0, 0, 1, 1, 2, 2, 3, 3]
    assert all(entry[1] is None for entry in h.port.of("upload"))  # lockstep uploads by budget, not by time


def test_an_arm_reply_is_held_until_the_swap_and_its_onset_is_drawn_into_standby_after_the_queue() -> None:
    h = harness(draw_s=0.012)
    h.port.send("arm", arm())
    h.refresh()  # vsync 2: the arm acts in step 1
    acted = h.port.of("acted")[0]
    replied = h.port.of("replied")[0]
    assert acted[2] < vsync_time(2) <= replied[2]  # answered after the swap, not when it acted
    draws = h.port.of("draw")
    assert draws[-1][1] == "standby" and draws[-1][2].left_frame == 0 and draws[-1][2].photodiode
    assert not h.port.of("spin")  # no choice at this switch: its controller could not play yet


def test_a_play_before_the_switch_starts_on_that_vsync_from_the_standby_image() -> None:
    h = harness(draw_s=0.012)
    h.port.send("arm", arm())
    h.refresh()  # vsync 2
    h.port.send("play", play, at=vsync_time(3) - 0.003)
    onset = h.run_until(TrialOnset)
    assert isinstance(onset, TrialOnset) and onset.vsync == onset.target_vsync == 3
    assert h.scheduler.late_draws == 0 and h.port.of("promote")
    assert h.port.presented[2] is not None and h.port.presented[2].left_frame == 0  # vsync 3


def test_a_play_after_the_switch_starts_on_the_next_vsync() -> None:
    h = harness(draw_s=0.004)
    h.port.send("arm", arm())
    h.refresh()  # vsync 2
    h.port.send("play", play, at=vsync_time(3) - 0.0005)  # after the switch point of vsync 3
    onset = h.run_until(TrialOnset)
    assert isinstance(onset, TrialOnset) and onset.vsync == onset.target_vsync == 4


def test_a_choice_a_stall_pushed_past_its_vsync_is_made_for_the_next_and_commands_are_read_until_it() -> None:
    h = harness(draw_s=0.004)
    h.port.send("arm", arm())
    h.refresh()  # vsync 2: armed
    h.port.spin_overrun = 0.003  # the spin before vsync 3's switch ends 2 ms after vsync 3
    h.port.send("status", lambda _: True, at=vsync_time(4) - 0.0005)  # after vsync 4's switch point
    plan = h.refresh()
    assert plan.vsync == 4 and plan.content == "blank"
    assert [entry[1] for entry in h.port.of("acted")] == ["arm", "status"]  # read before that vsync's swap
    assert h.port.of("acted")[-1][2] < vsync_time(4)


def test_near_a_vsync_only_safe_commands_act_the_others_wait_for_the_next_refresh() -> None:
    h = harness(draw_s=0.004)
    h.port.send("arm", arm())
    h.refresh()  # vsync 2: armed
    h.port.send("fixation", fixation, at=vsync_time(3) - 0.003)
    h.port.send("status", lambda _: True, at=vsync_time(3) - 0.002)
    h.refresh()  # vsync 3
    assert [entry[1] for entry in h.port.of("acted")] == ["arm", "status"]  # the fixation is deferred
    h.refresh()  # vsync 4: it acts in step 1, and shows from this vsync
    assert [entry[1] for entry in h.port.of("acted")] == ["arm", "status", "fixation"]
    assert [plan.fixation.visible for plan in h.plans[-2:]] == [False, True]


def test_a_playing_trials_frames_are_drawn_a_refresh_ahead_into_standby_and_promoted() -> None:
    h = harness(draw_s=0.025)  # more than a refresh: only a frame drawn ahead can make its vsync
    h.port.send("arm", arm(start_frame=1, on_end="hold"))
    h.refresh()
    h.refresh()  # the arm is answered: the controller plays
    h.port.send("play", play, at=h.clock.now() + 0.002)
    h.run_until(TrialEnd)
    h.refresh()
    assert [plan.left_frame for plan in h.plans if plan.content == "frame"] == [1, 1, 2, 2, 3, 3]
    draws = h.port.of("draw")
    ahead = [entry[2] for entry in draws if entry[1] == "standby"]
    assert [picture.left_frame for picture in ahead] == [1, 2, 3, 3]  # the onset, the frames, the hold
    assert ahead[-1] == Picture(stimulus_id="grasp", left_frame=3, right_frame=3)  # held: the patch black
    assert [entry[2].stimulus_id for entry in draws if entry[1] == "shown"] == [None]  # the first blank only
    assert len(h.port.of("promote")) == 4
    assert h.scheduler.late_draws == 0 and h.core.status().missed_refreshes == 0


def test_a_window_like_output_presents_exactly_what_each_plan_says() -> None:
    h = harness(draw_s=0.003, keeps_images=False)
    h.port.send("arm", arm(end_frame=1))
    h.refresh()
    h.port.send("play", play, at=h.clock.next_vsync().t_predicted - 0.003)
    h.run_until(TrialEnd)
    h.refresh()
    assert h.port.presented == [plan.picture for plan in h.plans]


def test_forgotten_images_are_drawn_again() -> None:
    h = harness(paced=False)
    h.refresh()
    before = len(h.port.of("draw"))
    h.refresh()
    assert len(h.port.of("draw")) == before  # the shown image still holds the blank picture
    h.scheduler.forget_images()
    h.refresh()
    assert len(h.port.of("draw")) == before + 1


def test_next_target_is_the_vsync_after_the_plan_in_flight() -> None:
    h = harness(draw_s=0.004)
    targets: list[int] = []

    def status(hh: Harness) -> bool:
        targets.append(hh.scheduler.next_target().vsync)
        return True

    h.port.send("status", status, at=vsync_time(2) - 0.002)
    h.refresh()  # vsync 2: read in step 5, after the plan for vsync 2 was made
    assert targets == [3]


def test_shutting_down_ends_the_waits() -> None:
    h = harness(draw_s=0.004)
    h.port.send("arm", arm())
    h.refresh()
    h.scheduler.shutting_down = True
    waits = len(h.port.of("wait")) + len(h.port.of("spin"))
    h.refresh()
    assert len(h.port.of("wait")) + len(h.port.of("spin")) == waits


@pytest.mark.parametrize("draw_s", [0.0, 0.004, 0.012])
def test_missed_refreshes_and_shown_frames_always_agree(draw_s: float) -> None:
    h = harness(draw_s=draw_s)
    h.port.send("arm", arm(loops=2))
    h.port.send("play", play, at=vsync_time(2) + 0.001)
    end = h.run_until(TrialEnd)
    assert isinstance(end, TrialEnd)
    assert end.frames_shown == 8 and end.missed_refreshes == h.core.status().missed_refreshes == 0
