"""The refresh policy: what is drawn into which image and when, which commands act when, what is drawn ahead.

    scheduler = Scheduler(core=core, clock=clock, port=port, pacing=Pacing())
    while running:
        plan = scheduler.prepare()          # steps 1-5 below: the image for the next vsync is queued
        events = scheduler.flipped(clock.swap())     # step 6

The scheduler decides; its `LoopPort` carries the decisions out: the service reads requests from its
transport and answers them, draws into its output's images, uploads slices of loading stimuli; the
preview reads keys; the selftest has no controllers at all. Every plan is the core's
(`PresenterCore.plan`, `peek`, `peek_onset`): the scheduler only chooses which of them to draw, into
which image, and when. An output has a *shown* image (what the next swap presents) and, where it
`supports_standby`, a *standby* one that `promote` makes the shown one; the scheduler remembers the
`Picture` each image holds, so a picture is drawn once and an image that holds it is reused.

One refresh, for the vsync `k+1` after the flip on `k` (all times on the presenter clock):

    1. apply      the commands waiting act (the deferred ones first), while the vsync is more than
                  `apply_lead_s` away (what is left is read in step 5). While the standby image is in
                  use, a successful `arm`'s reply is held until the swap: see step 6
    2. draw       armed: the shown image gets what the core will plan if nothing happens
                  (`core.peek`); unless an arm reply is held, the standby one gets the armed trial's
                  first frame (`core.peek_onset`). Otherwise (playing, idle) nothing is drawn yet
    3. upload     armed and choosing at the switch: slices of stimuli being loaded, while time is left
                  before the switch
    4. switch     armed, no arm reply held: wait for commands until `switch_lead_s` before the vsync,
                  or until a `play` acts; only `play` and read-only commands (`SAFE_COMMANDS`) act
                  now, the others wait for step 1. The last `spin_s` of this wait polls without
                  sleeping, so that a late wake-up (a busy or virtual machine) cannot push the choice
                  past the vsync; a wait that a stall still pushed past it goes on to the next
                  vsync's switch point
    5. queue      `core.plan(k+1)`: the image that holds its picture is shown (the standby one is
                  promoted), else it is drawn now (a late draw, when it was chosen at the switch).
                  The image is then final: the clock has it flip on `k+1` even if the thread is late
                  to the swap (as a display flips a queued buffer). Then the standby image gets what
                  comes next: the armed trial's first frame (in the refresh that applied the arm), or
                  the plan the core will make for `k+2` if nothing changes (`core.peek`), when the
                  shown image does not hold it. Unless chosen at a switch, uploads run here. Commands
                  are read until the vsync (while idle or armed, those that change the image wait
                  for step 1 of the next refresh)
    6. swap       the caller swaps (the clock waits for the vsync and timestamps); `flipped`: held
                  arm replies go out (the onset is drawn: the controller may play it now), and
                  `core.record_flip` returns the events

So a `play` read until `switch_lead_s` before a vsync starts on that vsync however long drawing
takes, and a playing trial's frames are drawn a refresh before the refresh that shows them: one draw
may take up to about two refreshes (a frame held two refreshes leaves its second refresh to the next
frame's draw), while drawing every refresh must take less than one. A `stop`, a fixation change or a
missed vsync makes the next plan differ from what was drawn ahead; that plan is then drawn in its own
refresh. The only waits are the port's bounded `wait` and `spin` (and the clock's swap).

In `lockstep` nothing waits and no standby image is used: each refresh applies what has arrived,
plans, draws and queues, and the swap paces the loop. The virtual clock runs so (commands then always
act at a vsync boundary, so onsets, holds and frame counts are exact to the vsync), and so do the
preview and the selftest, which read no controller's `play` to catch at a switch.
"""

from __future__ import annotations

import collections
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol

from presenter.core.clock import Clock, Flip, VsyncTarget
from presenter.core.core import PresenterCore
from presenter.core.events import CoreEvent
from presenter.core.frame_plan import Content, FramePlan, Picture

__all__ = ["SAFE_COMMANDS", "Answer", "Image", "LoopPort", "Pacing", "Received", "Scheduler"]

Image = Literal["shown", "standby"]

# What may act in the last moments before a vsync while idle or armed: nothing that changes the image.
SAFE_COMMANDS: frozenset[str] = frozenset({"play", "time", "status", "hello", "catalog", "rescan"})


@dataclass(frozen=True, slots=True, kw_only=True)
class Pacing:
    """How the scheduler paces a refresh (see the module docstring)."""

    lockstep: bool = False  # never wait before the swap, no standby image (the virtual clock)
    switch_lead_s: float = 0.001  # the image for a vsync is chosen this long before it
    apply_lead_s: float = 0.004  # step 1 reads commands until this long before the vsync (then step 5 does)
    spin_s: float = 0.003  # while armed, the wait's last stretch before the switch polls without sleeping
    upload_margin_s: float = 0.002  # uploads stop this long before the switch
    max_commands_per_refresh: int = 1000  # read in step 1 (a backlog is read in step 5)
    speculate: bool = True  # draw ahead into the standby image: the armed onset, the next plan


@dataclass(frozen=True, slots=True, kw_only=True)
class Answer:
    """A command carried out: whether it was accepted, and how to send its reply (now or later)."""

    accepted: bool
    send: Callable[[], None]


@dataclass(frozen=True, slots=True, kw_only=True)
class Received:
    """A request read from a controller: its command's name (None: it was answered when read, as one
    that could not be decoded), when it was read, and how to carry it out."""

    command: str | None
    t_received: float
    act: Callable[[], Answer]


class LoopPort(Protocol):
    """What carries out the scheduler's decisions (the service, the preview, the selftest)."""

    @property
    def supports_standby(self) -> bool:
        """Whether the output has a standby image that `promote` makes the shown one."""
        ...

    @property
    def keeps_images(self) -> bool:
        """Whether an image stays intact once presented (False: a window's back buffer)."""
        ...

    def receive(self) -> Received | None:
        """The next request waiting, without waiting; None when there is none."""
        ...

    def wait(self, timeout_s: float) -> None:
        """Sleep until a request may be waiting, at most `timeout_s`."""
        ...

    def spin(self, timeout_s: float) -> None:
        """The same without sleeping (polling), at most `timeout_s`."""
        ...

    def draw(self, image: Image, plan: FramePlan) -> None:
        """Draw `plan`'s picture into the shown image (drawn when this returns) or the standby one
        (drawing may go on beside the loop, on the GPU or the driver's threads; it is whole by the
        time the image is presented)."""
        ...

    def promote(self) -> None:
        """Make the standby image the shown one (what the standby image holds then is undefined)."""
        ...

    def upload(self, deadline: float | None) -> None:
        """Upload slices of the stimuli being loaded, until `deadline` (None: one slice's budget)."""
        ...

    def image_final(self, plan: FramePlan) -> None:
        """The shown image holds `plan` and is final: the clock queues it next."""
        ...


class Scheduler:
    """Runs the refresh policy of the module docstring over a core, a clock and a port."""

    def __init__(self, *, core: PresenterCore, clock: Clock, port: LoopPort, pacing: Pacing) -> None:
        self.core = core
        self.clock = clock
        self.port = port
        self.pacing = pacing
        self.late_draws = 0  # plans chosen at a switch that no image held: drawn late
        self.shutting_down = False  # set (from anywhere, a signal handler too): waits end at once
        self._deferred: collections.deque[Received] = collections.deque()
        self._hold_arms = False  # in step 1 while the standby image is in use
        self._held: list[Answer] = []
        self._inflight: VsyncTarget | None = None
        self._planned: FramePlan | None = None
        self._shown: Picture | None = None
        self._standby: Picture | None = None
        self._last_content: Content = "blank"

    # --- what others ask ------------------------------------------------------------------------------

    @property
    def last_content(self) -> Content:
        """What the last flip showed: blank, a trial's frame or a held frame."""
        return self._last_content

    @property
    def quiet(self) -> bool:
        """Nothing on screen changes unless a command comes (no trial shows, none is deferred)."""
        return not (self._deferred or self._last_content == "frame" or self.core.state == "playing")

    def next_target(self) -> VsyncTarget:
        """The first vsync whose plan is not made yet (the one after the plan in flight, if any):
        where a `play` acting now starts."""
        inflight = self._inflight
        if inflight is None:
            return self.clock.next_vsync()
        vsync = inflight.vsync + 1
        return VsyncTarget(vsync=vsync, t_predicted=inflight.time_of(vsync), period_s=inflight.period_s)

    def forget_images(self, stimulus_id: str | None = None) -> None:
        """The images that show `stimulus_id` (None: every image) hold nothing reusable any more
        (the stimulus was unloaded or loaded again, or the output's settings changed)."""
        if stimulus_id is None or _shows(self._shown, stimulus_id):
            self._shown = None
        if stimulus_id is None or _shows(self._standby, stimulus_id):
            self._standby = None

    # --- one refresh ----------------------------------------------------------------------------------

    def prepare(self) -> FramePlan:
        """Steps 1-5 of the module docstring; returns the plan queued for the next vsync."""
        pacing = self.pacing
        standby = pacing.speculate and not pacing.lockstep and self.port.supports_standby
        self._hold_arms = standby
        try:
            self._apply_waiting(None if pacing.lockstep else self.clock.next_vsync().t_predicted - pacing.apply_lead_s)
        finally:
            self._hold_arms = False
        target = self.clock.next_vsync()
        speculate = standby and self.core.state != "playing" and self._last_content != "frame"
        armed = speculate and self.core.state == "armed"
        upload_until = target.t_predicted - pacing.switch_lead_s - pacing.upload_margin_s
        if armed:
            self._draw("shown", self.core.peek(target))
        # A trial armed in step 1 cannot be played in this refresh by the controller that armed it (its
        # reply waits for the swap): the refresh queues the shown image, then draws the onset into
        # standby, so the long draw never shares a refresh with the choice at the switch.
        choosing = armed and not self._held
        if choosing:  # the image is chosen at the switch: a play may come
            self._draw_onset(target)  # drawn since the arm unless something changed (a fixation command)
            self._upload(upload_until)
            target = self._switch(target)  # a stall may have pushed the choice on to a later vsync
            plan = self._queue(target, late=True)
        else:
            plan = self._queue(target, late=False)
            if armed:
                self._draw_onset(self.next_target())
            elif standby:
                self._draw_ahead(target)
            self._upload(upload_until)
        if not pacing.lockstep:
            # Commands are read until the vsync; while idle or armed, those that change the image wait
            # for the next refresh (once a play is read the next image to plan is the one after this one).
            self._wait_until(target.t_predicted, final=speculate and not choosing)
        return plan

    def flipped(self, flip: Flip) -> tuple[CoreEvent, ...]:
        """Step 6, after the swap that showed the prepared plan: held replies go out; the core's events."""
        self._inflight = None
        held, self._held = self._held, []
        for answer in held:  # the armed onset is drawn: the controller may play it now
            answer.send()
        if not self.port.keeps_images:
            self._shown = None
        if self._planned is not None:
            self._last_content = self._planned.content
        return self.core.record_flip(flip)

    # --- the steps ------------------------------------------------------------------------------------

    def _queue(self, target: VsyncTarget, *, late: bool) -> FramePlan:
        """Step 5: plan `target`, show the image that holds it (or draw it), queue it."""
        plan = self.core.plan(target)
        self._inflight, self._planned = target, plan
        picture = plan.picture
        if picture != self._shown:
            if picture == self._standby:
                self.port.promote()
                self._shown, self._standby = self._standby, None
            else:
                self.late_draws += late
                self._draw("shown", plan)
        self.port.image_final(plan)
        self.clock.queue()  # the image is final: nothing read from now on changes it
        return plan

    def _switch(self, target: VsyncTarget) -> VsyncTarget:
        """Step 4: wait for a `play` until `target`'s switch point; returns the vsync to plan for.

        A wait that ends past its vsync (the machine stalled the thread, even while it spun) goes on
        to the next vsync's switch point: a `play` that came during the stall then starts on the first
        vsync after it is read, instead of after an image chosen without it."""
        while True:
            self._wait_until(target.t_predicted - self.pacing.switch_lead_s, final=True, until_played=True, spin=True)
            after = self.clock.next_vsync()
            if after.vsync == target.vsync or self.core.state == "playing" or self.shutting_down:
                return after
            target = after

    def _draw_onset(self, target: VsyncTarget) -> None:
        onset = self.core.peek_onset(target)
        if onset is not None:
            self._draw("standby", onset)

    def _draw_ahead(self, target: VsyncTarget) -> None:
        """The plan the core will make for the vsync after `target` if nothing changes, into the
        standby image now, while this refresh's image waits for its vsync (see step 5)."""
        ahead = self.clock.next_vsync()  # a clock with a queue knows where the queued image lands
        if ahead.vsync <= target.vsync:
            ahead = self.next_target()
        upcoming = self.core.peek(ahead)
        if upcoming.picture != self._shown:
            self._draw("standby", upcoming)

    def _draw(self, image: Image, plan: FramePlan) -> None:
        picture = plan.picture
        if picture == (self._shown if image == "shown" else self._standby):
            return
        self.port.draw(image, plan)
        if image == "shown":
            self._shown = picture
        else:
            self._standby = picture

    def _upload(self, deadline: float) -> None:
        self.port.upload(None if self.pacing.lockstep else deadline)

    # --- commands -------------------------------------------------------------------------------------

    def _apply_waiting(self, deadline: float | None) -> None:
        """Step 1: the commands deferred by the last refresh, then what is waiting: at most
        `max_commands_per_refresh`, and after the first only until `deadline`. A backlog (a flood of
        requests while the machine stalled the loop) is then read after this refresh's image is
        queued (step 5), in order, instead of pushing it past its vsync."""
        while self._deferred:
            self._act(self._deferred.popleft())
        for read in range(self.pacing.max_commands_per_refresh):
            if read and deadline is not None and self.clock.now() >= deadline:
                return
            received = self.port.receive()
            if received is None:
                return
            self._take(received, final=False)

    def _wait_until(self, deadline: float, *, final: bool, until_played: bool = False, spin: bool = False) -> None:
        """Answer commands as they come until `deadline` (deferring those that change the image when
        `final`), or, with `until_played`, until a `play` acts (its onset can be chosen at once).

        With `spin` (before the switch of an armed trial) the last `spin_s` are spent polling: the thread
        stays on the CPU instead of sleeping, so the machine's wake-up latency cannot make it late."""
        sleep_until = deadline - self.pacing.spin_s if spin else deadline
        while (remaining := deadline - self.clock.now()) > 0 and not self.shutting_down:
            received = self.port.receive()
            if received is not None:
                self._take(received, final=final)
                if until_played and self.core.state == "playing":
                    return
            elif (asleep := sleep_until - self.clock.now()) > 0:
                self.port.wait(min(asleep, remaining))
            else:
                self.port.spin(remaining)

    def _take(self, received: Received, *, final: bool) -> None:
        if received.command is None:  # answered when it was read
            return
        if final and received.command not in SAFE_COMMANDS:
            self._deferred.append(received)
            return
        self._act(received)

    def _act(self, received: Received) -> None:
        answer = received.act()
        if self._hold_arms and received.command == "arm" and answer.accepted:
            self._held.append(answer)
        else:
            answer.send()


def _shows(picture: Picture | None, stimulus_id: str) -> bool:
    return picture is not None and picture.stimulus_id == stimulus_id
