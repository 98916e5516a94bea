"""A test driver for the core: the service loop of presenter.core.clock, on a virtual clock."""

from __future__ import annotations

from dataclasses import dataclass

from presenter.core import (
    CoreConfig,
    CoreEvent,
    Flip,
    FrameFlip,
    FramePlan,
    PresenterCore,
    StimulusInfo,
    TrialEnd,
    VirtualClock,
)

REFRESH_HZ = 60.0


@dataclass(frozen=True)
class Step:
    plan: FramePlan
    flip: Flip
    events: tuple[CoreEvent, ...]

    def of(self, kind: type) -> list[CoreEvent]:
        return [event for event in self.events if isinstance(event, kind)]


def make_core(*stimuli: StimulusInfo, refresh_hz: float = REFRESH_HZ, allow_resample: bool = False) -> PresenterCore:
    """A core with these stimuli resident."""
    core = PresenterCore(CoreConfig(refresh_hz=refresh_hz, allow_resample=allow_resample))
    for info in stimuli:
        core.begin_load(info.stimulus_id)
        core.finish_load(info)
    return core


def refresh(core: PresenterCore, clock: VirtualClock) -> Step:
    """One refresh of the service loop: plan, (draw), swap, record."""
    plan = core.plan(clock.next_vsync())
    flip = clock.swap()
    return Step(plan=plan, flip=flip, events=core.record_flip(flip))


def run(core: PresenterCore, clock: VirtualClock, refreshes: int) -> list[Step]:
    return [refresh(core, clock) for _ in range(refreshes)]


def run_until_end(core: PresenterCore, clock: VirtualClock, limit: int = 10_000) -> tuple[list[Step], TrialEnd]:
    """Refreshes until a trial.end comes; fails the test when none comes within `limit`."""
    steps: list[Step] = []
    for _ in range(limit):
        step = refresh(core, clock)
        steps.append(step)
        ends = step.of(TrialEnd)
        if ends:
            end = ends[0]
            assert isinstance(end, TrialEnd)
            return steps, end
    raise AssertionError(f"no trial.end within {limit} refreshes")


def shown_frames(steps: list[Step]) -> list[int]:
    """The stimulus frame of every trial flip, in order."""
    return [e.frame for s in steps for e in s.events if isinstance(e, FrameFlip)]
