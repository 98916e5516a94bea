"""The rig self-test: present the test pattern, time the refreshes, read back and decode every eye.

    report = run_selftest(rig)              # the rig's output and clock; `clock=` / `ctx=` for tests
    print(report.text()); exit(0 if report.passed else 1)
    report = run_selftest(rig, log_dir=Path("selftest"))   # and the session log and its picture there

Two phases, so that reading back never disturbs the timing:

1. timing: a looped trial of test-pattern frames (one frame per refresh, generated in memory with
   `protocol.testpattern`) runs through the real core, scheduler and clock for `seconds` (the
   scheduler in lockstep: no controller's `play` is waited for, so each refresh plans, draws and
   swaps, and the clock's swap paces it; the trial is played `at` the vsync after the next, as a
   controller would, so that the onset's image is drawn in a whole period, and the timing starts
   with it); the flip times give the measured refresh period and its jitter, the core counts
   missed refreshes (naming each), and the draw times say how much of the period drawing takes;
2. readback: each of the frames is drawn once more and every buffer read back (where the output can);
   each displayed eye's tag must name that eye (the other with `swap_eyes`), that frame, and the
   rig's mirroring of that eye.

With `log_dir`, the timing phase's trial is written as a session log (`<session>_events.tsv`,
`<session>_flips.tsv` and their sidecars, as `presenter serve --log-dir` writes them; the session is
named `selftest-YYYYmmddTHHMMSS`) and drawn as `<session>_report.png` (`presenter.service.report`):
every refresh's interval, the missed ones marked, beside the verdict.

The frame thread runs at `priority` as `presenter serve --priority` runs it
(`presenter.service.priority.frame_priority`: None is realtime where the process may have it), set
once the output exists, so that the GL driver's drawing threads follow it; the report says which it
used, and the threads go back to normal scheduling when it ends.

It passes when no refresh was missed, a measured refresh is within the rig's `refresh_tolerance` of
`refresh_hz`, and every displayed eye of every frame was read back and showed what it should (anaglyph
included: each eye's tag is read from its filter's channel). Anything else fails: an eye or frame
that is wrong, or that could not be read, is never passed over. Clocks that make their own vsync grid
(virtual, and paced where there is no vsync: offscreen, Xvfb) measure nothing of a display, so their
refresh is reported as configured and not checked against the rig.
"""

from __future__ import annotations

import datetime as dt
import itertools
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from presenter.core import (
    Clock,
    CoreEvent,
    FramePlan,
    FrameSequentialClock,
    Image,
    Pacing,
    PresenterCore,
    Received,
    Scheduler,
    StimulusInfo,
    TrialEnd,
)
from presenter.gpu.overlays import OverlayState
from presenter.gpu.preload import preload
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.frames import ArraySource
from presenter.rig import Rig, core_config, core_refresh_hz
from presenter.service.app import make_clock, make_output, rig_name, sequential_clock
from presenter.service.eventlog import EventLog
from presenter.service.output_port import OutputPort, ServiceOutput
from presenter.service.priority import Priority, PriorityUsed, frame_priority, release_priority
from presenter.service.readback import TagReading, TagSample, read_tags
from protocol.testpattern import make_stereo_frames

__all__ = ["SelftestReport", "run_selftest"]

STIMULUS = "selftest-pattern"
FRAMES = 12
EYE_SIZE = (320, 240)
MISSES_NAMED = 5  # the missed refreshes a failing report names one by one


@dataclass(frozen=True, slots=True, kw_only=True)
class SelftestReport:
    rig: str
    mode: str
    renderer: str
    clock: str
    refresh_hz: float
    refreshes: int
    missed_refreshes: int
    period_s: tuple[float, float]  # measured mean and standard deviation
    draw_s: tuple[float, float]  # median and maximum draw time
    readings: tuple[TagReading, ...]
    expected_mirror: dict[str, tuple[bool, bool]] = field(default_factory=dict)
    tolerance: float = 0.01
    measured: bool = True  # the clock's flip times are a display's (False: virtual or paced, as configured)
    frames: int = 0  # test-pattern frames read back; each displayed eye must show every one
    picture: Path | None = None  # the session report PNG (with `log_dir`)
    priority: str = "normal"  # the frame thread's scheduling, as `PriorityUsed.text` says it
    missed: tuple[tuple[int, int], ...] = ()  # (refresh, from 1 at the trial's first; frame it was to show)

    def mirror_ok(self, reading: TagReading) -> bool:
        expected = self.expected_mirror.get(reading.display_eye, (False, False))
        return (reading.mirrored_h, reading.mirrored_v) == expected

    @property
    def reasons(self) -> list[str]:
        """Why it fails (empty: it passes)."""
        reasons = []
        if self.missed_refreshes:
            named = ", ".join(f"refresh {refresh} (frame {frame})" for refresh, frame in self.missed[:MISSES_NAMED])
            more = f" and {len(self.missed) - MISSES_NAMED} more" if len(self.missed) > MISSES_NAMED else ""
            reasons.append(
                f"{self.missed_refreshes} of {self.refreshes} refreshes missed: {named or 'a late onset'}{more} "
                f"(drawing took up to {self.draw_s[1] * 1e3:.1f} ms of a {1e3 / self.refresh_hz:.1f} ms period; "
                f"priority {self.priority.split(' ')[0]})"
            )
        measured = 1.0 / self.period_s[0] if self.period_s[0] > 0 else 0.0
        if self.measured and abs(measured - self.refresh_hz) > self.tolerance * self.refresh_hz:
            reasons.append(
                f"measured refresh {measured:.3f} Hz is not within {self.tolerance:.1%} of {self.refresh_hz:g} Hz"
            )
        if not self.readings:
            reasons.append("no buffer was read back: which eye and frame each displayed eye shows was not checked")
        for eye in self.eyes:
            checked = {r.frame for r in self.readings if r.display_eye == eye}
            if len(checked) < self.frames:
                reasons.append(f"{eye} eye: {self.frames - len(checked)} of {self.frames} frames not read back")
        for reading in self.readings:
            where = f"{reading.surface} buffer, {reading.display_eye} eye, frame {reading.frame}"
            if reading.tag_eye is None:
                reasons.append(f"{where}: no tag read: {reading.error}")
            elif not reading.ok:
                reasons.append(f"{where}: shows the {reading.tag_eye} eye's frame {reading.tag_index}, expected the "
                               f"{reading.expected_eye} eye's frame {reading.frame}")  # fmt: skip
            elif not self.mirror_ok(reading):
                reasons.append(f"{where}: mirrored h={reading.mirrored_h} v={reading.mirrored_v}, the rig says "
                               f"h={self.expected_mirror[reading.display_eye][0]} v={self.expected_mirror[reading.display_eye][1]}")  # fmt: skip
        return reasons

    @property
    def eyes(self) -> list[str]:
        return sorted({r.display_eye for r in self.readings})

    @property
    def passed(self) -> bool:
        return not self.reasons

    def text(self) -> str:
        mean, sd = self.period_s
        if self.measured:
            timing = (f"measured {1.0 / mean if mean else 0:.3f} Hz (period {mean * 1e3:.3f} ms, sd {sd * 1e3:.3f} ms; "
                      f"rig {self.refresh_hz:g} Hz)")  # fmt: skip
        else:
            timing = (f"{self.refresh_hz:g} Hz as configured, not measured (the {self.clock} makes its own vsync "
                      "grid: no display to measure)")  # fmt: skip
        lines = [
            f"rig {self.rig}: mode {self.mode}, renderer {self.renderer}, clock {self.clock}",
            f"priority: {self.priority}",
            f"refresh: {self.refreshes} refreshes, {timing}, {self.missed_refreshes} missed",
            f"drawing: median {self.draw_s[0] * 1e3:.2f} ms, max {self.draw_s[1] * 1e3:.2f} ms per refresh",
        ]
        readable = [r for r in self.readings if r.tag_eye is not None]
        lines.append(f"readback: {len(readable)} of {len(self.readings)} eye images decoded")
        for eye in self.eyes:
            mine = [r for r in self.readings if r.display_eye == eye]
            good = sum(1 for r in mine if r.ok and self.mirror_ok(r))
            lines.append(f"  {eye} eye: {good} of {len(mine)} frames correct")
        if self.picture is not None:
            lines.append(f"report: {self.picture}")
        lines.append("verdict: PASS" if self.passed else "verdict: FAIL")
        lines.extend(f"  - {reason}" for reason in self.reasons)
        return "\n".join(lines)


def _period(flips: list[tuple[int, float]]) -> tuple[float, float]:
    """Mean period per vsync over the run, and the sd of each flip interval divided by its vsyncs."""
    if len(flips) < 2 or flips[-1][0] == flips[0][0]:
        return 0.0, 0.0
    mean = (flips[-1][1] - flips[0][1]) / (flips[-1][0] - flips[0][0])
    steps = [(t1 - t0) / (v1 - v0) for (v0, t0), (v1, t1) in itertools.pairwise(flips) if v1 > v0]
    return mean, statistics.pstdev(steps) if len(steps) > 1 else 0.0


class _TimedDraws(OutputPort):
    """The scheduler's `LoopPort` for the timing phase: no controllers, nothing to upload; every draw
    is timed."""

    def __init__(self, output: ServiceOutput) -> None:
        super().__init__(output)
        self.draws_s: list[float] = []

    def receive(self) -> Received | None:
        return None

    def wait(self, timeout_s: float) -> None:
        time.sleep(timeout_s)

    def spin(self, timeout_s: float) -> None:
        time.sleep(0)

    def draw(self, image: Image, plan: FramePlan) -> None:
        started = time.perf_counter()
        super().draw(image, plan)
        self.draws_s.append(time.perf_counter() - started)

    def upload(self, deadline: float | None) -> None:
        pass  # the test pattern is resident before the loop starts


def run_selftest(
    rig: Rig,
    *,
    seconds: float = 2.0,
    clock: Clock | None = None,
    ctx: Any = None,
    log_dir: Path | None = None,
    priority: Priority | None = "normal",
) -> SelftestReport:
    """Run both phases on the rig's output (see the module docstring) with the frame thread at
    `priority` (None: realtime where the process may have it); with `log_dir`, write the timing
    phase's session log and its picture there."""
    output = make_output(rig, ctx=ctx)
    event_log: EventLog | None = None
    used = PriorityUsed(priority="normal", why="not set yet")
    try:
        used = frame_priority(priority)
        refresh_hz = rig.display.refresh_hz
        clock = sequential_clock(rig, clock, output) if clock is not None else make_clock(rig.clock.kind, rig, output)
        refresh_hz = core_refresh_hz(rig)  # frame-sequential: each eye's, half the display's
        if log_dir is not None:
            session = dt.datetime.now().strftime("selftest-%Y%m%dT%H%M%S")
            event_log = EventLog.open(
                log_dir, t_origin=clock.now(), rig=rig_name(rig), refresh_hz=refresh_hz, session=session
            )
        left, right = make_stereo_frames(FRAMES, *EYE_SIZE)
        preload(output.residency, ArraySource.from_rgb(left, right, stimulus_id=STIMULUS, fps=refresh_hz))
        core = PresenterCore(core_config(rig))
        core.begin_load(STIMULUS)
        core.finish_load(StimulusInfo(stimulus_id=STIMULUS, frame_count=FRAMES, fps=refresh_hz))
        refreshes = max(2, round(seconds * refresh_hz))
        output.render(StereoPlan.of(STIMULUS, 0, OverlayState()))  # warm up (programs, textures), not timed
        output.finish()
        port = _TimedDraws(output)
        scheduler = Scheduler(core=core, clock=clock, port=port, pacing=Pacing(lockstep=True))
        core.arm(STIMULUS, trial_id="selftest", loops=-(-refreshes // FRAMES))
        # onset on the vsync after the next, so that its image has a whole period to be drawn, as the
        # service's standby image has; on the next one, the phase at which the run began would decide it
        target = scheduler.next_target()
        core.play(t_received=clock.now(), next_vsync=target, at=target.time_of(target.vsync + 1))
        scheduler.prepare()  # the refresh before the onset: not timed
        ends: list[TrialEnd] = _ends(scheduler.flipped(clock.swap()))
        port.draws_s.clear()
        flips: list[tuple[int, float]] = []
        for _ in range(refreshes):
            scheduler.prepare()
            flip = clock.swap()
            ends.extend(_ends(scheduler.flipped(flip)))
            last = core.status().last_vsync
            flips.append((last if last is not None else len(flips), flip.t_flip))
        draws = list(port.draws_s)
        if not ends:  # still playing: end it on one more refresh, outside the timing
            core.stop(t_received=clock.now())
            scheduler.prepare()
            ends.extend(_ends(scheduler.flipped(clock.swap())))
        # The trial's own count (a late onset included), so that the verdict and the log agree.
        missed = sum(end.log.missed_refreshes for end in ends)
        if event_log is not None:
            for end in ends:
                event_log.trial(end, stim_file=STIMULUS)
        readings: list[TagReading] = []
        for frame in range(FRAMES):
            output.render(StereoPlan.of(STIMULUS, frame, OverlayState()))
            output.finish()
            images = output.read_back()
            if images is not None:
                readings.extend(read_tags(TagSample(vsync=0, trial_id=None, frame=frame, images=images,
                                                    settings=output.settings)))  # fmt: skip
        settings = output.settings
        gl = getattr(output, "ctx", None)
        renderer = str(gl.info.get("GL_RENDERER", "unknown")) if gl is not None else "unknown"
    finally:
        release_priority(used)
        output.close()
        if event_log is not None:
            event_log.close()
    picture = None
    if event_log is not None and log_dir is not None:
        from presenter.service.report import plot_session, read_session  # matplotlib: only when asked

        picture = plot_session(read_session(event_log.events_path), log_dir / f"{event_log.session}_report.png")
    mean, sd = _period(flips)
    return SelftestReport(
        rig=rig_name(rig),
        mode=settings.mode,
        renderer=renderer,
        clock=_clock_name(clock),
        refresh_hz=refresh_hz,
        refreshes=refreshes,
        missed_refreshes=missed,
        period_s=(mean, sd),
        draw_s=(statistics.median(draws), max(draws)) if draws else (0.0, 0.0),
        readings=tuple(readings),
        expected_mirror={
            eye: (settings.transform(eye).mirror_h, settings.transform(eye).mirror_v) for eye in ("left", "right")
        },
        tolerance=rig.display.refresh_tolerance,
        measured=clock.measures_display,
        frames=FRAMES,
        picture=picture,
        priority=used.text(),
        missed=_missed(ends),
    )


def _clock_name(clock: Clock) -> str:
    if isinstance(clock, FrameSequentialClock):
        return f"{type(clock.display).__name__} in left-right pairs"
    return type(clock).__name__


def _missed(ends: list[TrialEnd]) -> tuple[tuple[int, int], ...]:
    """(refresh counted from 1 at the trial's target vsync, the frame it was to show) of every miss."""
    return tuple(
        (vsync - end.log.target_vsync + 1, frame)
        for end in ends
        for miss in end.log.misses
        for vsync, frame in zip(miss.missed_vsyncs, miss.frames_hit, strict=False)
    )


def _ends(events: tuple[CoreEvent, ...]) -> list[TrialEnd]:
    return [event for event in events if isinstance(event, TrialEnd)]
