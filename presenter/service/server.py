"""The service loop: one thread owns GL and, once per refresh, reads commands, draws, swaps, reports.

One refresh, for the vsync `k+1` after the flip on `k` (all times on the presenter clock):

    1. apply      the commands waiting (decoded, answered; `t_received = clock.now()`), while the
                  vsync is more than `apply_lead_s` away (what is left is read in step 5)
    2. draw       armed: draw the image the core will plan if nothing happens into the shown image,
                  and the armed trial's first frame into the standby image (each only when changed;
                  in the refresh that applied the `arm`, the onset is drawn after step 5's queue).
                  Otherwise (playing, idle): `core.plan(k+1)`: the shown or the standby image when
                  one holds it (the standby one is promoted), else it is drawn now
    3. upload     armed: slices of stimuli being loaded, while time is left before the switch
    4. switch     armed only: wait for commands until `switch_lead_s` before the vsync, or until a
                  `play` is accepted; only `play` and read-only commands act now, the others wait
                  for step 1. The last `spin_s` of this wait polls without sleeping, so that a late
                  wake-up (a busy or virtual machine) cannot push the choice past the vsync; a wait
                  that a stall still pushed past it goes on to the next vsync's switch point. Then
                  `core.plan(k+1)`: the drawn image, or the standby one (a `play` arrived: promote
                  it), or, rarely, something else, which is drawn late
    5. queue      the image for `k+1` is final: the clock has it flip there even if this thread is
                  late to the swap (as a display flips a queued buffer). Playing, the frame the core
                  will plan for `k+2` if nothing changes (`core.peek`) is drawn into the standby image
                  now, when it differs from this one; unless choosing at a switch, uploads run here.
                  Commands are read until the vsync (while idle, those that change the image wait
                  for step 1 of the next refresh)
    6. swap       the clock waits for the vsync, timestamps; `core.record_flip`; events are
                  published and finished trials queued for the log writer (their `trial.end` is
                  published once the writer has their row on disk, in a later refresh)

So a `play` read until `switch_lead_s` before a vsync starts on that vsync however long drawing
takes, and a playing trial's frames are drawn a refresh before the refresh that shows them: one draw
may take up to about two refreshes (a frame held two refreshes leaves its second refresh to the next
frame's draw), while drawing every refresh must take less than one. A `stop`, a fixation change or a
missed vsync makes the next plan differ from what was drawn ahead; that plan is then drawn in its own
refresh. Nothing in the loop waits on the network: the only waits are the transport's bounded `wait`
and the clock's swap. What the network can cost a refresh is bounded too: each refresh allows the
transport `max_bytes_per_refresh` of requests (`Transport.allow`); what a flood sends beyond that
waits in ZeroMQ's queue for later refreshes, and requests with an envelope no controller sends are
refused unread (see `presenter.service.transport`).

On the virtual clock (`lockstep`) nothing waits: each refresh applies what has arrived, plans, draws
and swaps, and virtual time moves one period, as if locked to a display. Commands then always act
at a vsync boundary, so onsets, holds and frame counts are exact to the vsync; when nothing is
happening the loop waits up to `idle_wait_s` of wall time for a command (`loading_wait_s` while a load
decodes, so the decoder threads get the CPU), which costs no virtual time.
"""

from __future__ import annotations

import collections
import logging
from collections.abc import Iterable
from dataclasses import dataclass

from presenter.core import Clock, CoreError, CoreEvent, CoreStatus, FramePlan, PresenterCore, StimulusInfo, TrialEnd, VsyncTarget
from presenter.gpu.residency import Residency
from presenter.gpu.stereo_plan import StereoPlan, plan_from_frame_plan
from presenter.media.decode import open_stimulus
from presenter.media.frames import FrameSource
from presenter.service import wire
from presenter.service.collector import Collector
from presenter.service.eventlog import EventLog
from presenter.service.handlers import Commands
from presenter.service.loader import LoadDone, Loader, UploadBudget
from presenter.service.output import ServiceOutput
from presenter.service.publisher import MarkerSink, Publisher
from presenter.service.readback import TagSample
from presenter.service.stimuli import CatalogChanges, CatalogRescan, LoadOptions, ServedCatalog, ServedStimulus
from presenter.service.transport import MAX_RECEIVE_BYTES, Incoming, Transport
from protocol import messages as msg
from protocol.codec import decode_request, encode_reply, error_reply
from protocol.errors import ValidationError
from protocol.msg_schema import MAX_LIST_ITEMS

__all__ = ["LoopConfig", "SAFE_COMMANDS", "Service"]

log = logging.getLogger(__name__)

# What may act in the last moments before a vsync while idle or armed: nothing that changes the image.
SAFE_COMMANDS: frozenset[type[msg.Command]] = frozenset(
    {msg.Play, msg.Time, msg.Status, msg.Hello, msg.Catalog, msg.Rescan}
)


@dataclass(frozen=True, slots=True, kw_only=True)
class LoopConfig:
    """How the loop paces itself (see the module docstring)."""

    lockstep: bool = False  # the virtual clock: never wait
    switch_lead_s: float = 0.001  # the image for a vsync is chosen this long before it
    apply_lead_s: float = 0.004  # step 1 reads the socket until this long before the vsync (then step 5 does)
    spin_s: float = 0.003  # while armed, the wait's last stretch before the switch polls without sleeping
    upload_margin_s: float = 0.002  # uploads stop this long before the switch
    upload_bytes_per_refresh: int = 8_000_000
    idle_wait_s: float = 0.05  # lockstep only: wall-clock wait for a command when nothing happens
    loading_wait_s: float = 0.002  # lockstep only: the same while a load decodes (it is not signalled)
    max_commands_per_refresh: int = 1000
    max_bytes_per_refresh: int = 2 * MAX_RECEIVE_BYTES  # received per refresh (a flood waits in ZeroMQ's queue)
    verify_tags_every: int = 0  # read back every N-th refresh of a trial and log its tags (0: never)
    verify_checksums: bool = True
    speculate: bool = True  # draw ahead into the standby image: the armed onset, a playing trial's next frame


class Service:
    """The presenter service (see the module docstring); `run()` returns after shutdown, closed."""

    def __init__(
        self,
        *,
        core: PresenterCore,
        clock: Clock,
        output: ServiceOutput,
        transport: Transport,
        catalog: ServedCatalog,
        event_log: EventLog | None,
        rig_name: str,
        config: LoopConfig,
        rescan: CatalogRescan | None = None,
        markers: MarkerSink | None = None,
    ) -> None:
        self.core = core
        self.clock = clock
        self.output = output
        self.transport = transport
        self.catalog = catalog
        self.event_log = event_log
        self.rig_name = rig_name
        self.refresh_hz = 1.0 / clock.period_s
        self.config = config
        self.loader = Loader(output.residency, self._open_source)
        self.commands = Commands(self)
        self.rescanner = rescan if rescan is not None else CatalogRescan(catalog)
        self.publisher = Publisher(transport, now=clock.now, markers=markers)
        self.collector = Collector()  # takes over Python's garbage collector while `run` runs
        self.refreshes = 0
        self.late_draws = 0  # idle/armed refreshes whose plan matched no prepared image
        self._deferred: collections.deque[tuple[Incoming, msg.Request, float]] = collections.deque()
        self._hold_arms = False  # step 1 of a speculating refresh: arm replies wait for the standby image
        self._held: list[tuple[Incoming, msg.Reply]] = []
        self._inflight: VsyncTarget | None = None
        self._shown: StereoPlan | None = None  # what the shown image holds
        self._standby: StereoPlan | None = None
        self._last_content = "blank"
        self._trial_refresh = 0
        self._active = False  # something happened this refresh (lockstep idle detection)
        self._shutdown = False
        self._closed = False

    # --- ServiceContext (presenter.service.handlers) --------------------------------------------------

    @property
    def residency(self) -> Residency:
        return self.output.residency

    def now(self) -> float:
        return self.clock.now()

    def next_target(self) -> VsyncTarget:
        """The first vsync whose plan is not made yet (the one after the in-flight plan, if any)."""
        inflight = self._inflight
        if inflight is None:
            return self.clock.next_vsync()
        vsync = inflight.vsync + 1
        return VsyncTarget(vsync=vsync, t_predicted=inflight.time_of(vsync), period_s=inflight.period_s)

    def notice(self, level: msg.LogLevel, message: str) -> None:
        log.log(logging.WARNING if level in ("warning", "error") else logging.INFO, "%s", message)
        self.publisher.log(level, message)

    def forget_images(self, stimulus_id: str) -> None:
        for name in ("_shown", "_standby"):
            plan: StereoPlan | None = getattr(self, name)
            if plan is not None and stimulus_id in {ref.stimulus_id for ref in (plan.left, plan.right) if ref}:
                setattr(self, name, None)

    def start_rescan(self) -> bool:
        return self.rescanner.start()

    def request_shutdown(self) -> None:
        """Finish the current refresh, stop a playing trial, close the log and return from `run`.
        Safe to call from a signal handler (it only sets a flag)."""
        self._shutdown = True

    # --- running --------------------------------------------------------------------------------------

    def run(self) -> None:
        self.collector.start()
        for broken in self.catalog.broken:  # logged when the catalog was read; now for subscribers too
            self.publisher.log("warning", f"catalog: stimulus {broken.stimulus_id!r} cannot be served: {broken.error}")
        self._warn_rates(self.catalog.items())
        try:
            self.refresh()  # a first flip before any command: status always has a vsync
            while not self._shutdown:
                self.refresh()
            if self.core.state == "playing" or self._last_content == "frame":
                self.core.stop(t_received=self.clock.now(), then="blank")
            self.refresh()  # the stopped trial's trial.end goes out and into the log
        finally:
            self.collector.stop()
            self.close()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.rescanner.close()
        self.loader.close()
        if self.event_log is not None:
            self.event_log.close()
            self._publish_logged()  # the last rows are on disk: their trial.end may go out now
        self.transport.close()
        self.output.close()

    def refresh(self) -> None:
        """One refresh of the loop (see the module docstring)."""
        config = self.config
        self._active = False
        self._apply_rescan()
        self.transport.allow(config.max_bytes_per_refresh)
        standby = config.speculate and not config.lockstep and self.output.supports_standby
        self._hold_arms = standby
        try:
            self._apply_waiting(None if config.lockstep else self.clock.next_vsync().t_predicted - config.apply_lead_s)
        finally:
            self._hold_arms = False
        target = self.clock.next_vsync()
        speculate = standby and self.core.state != "playing" and self._last_content != "frame"
        switch_at = target.t_predicted - config.switch_lead_s
        armed = speculate and self.core.state == "armed"
        status = self.core.status() if armed else None
        if status is not None:
            self._draw_idle(status)
        # A trial armed in step 1 cannot be played in this refresh by the controller that armed it (its
        # reply waits for the swap): the refresh queues the shown image, then draws the onset into
        # standby, so the long draw never shares a refresh with the choice at the switch.
        choosing = armed and not self._held
        if status is not None and choosing:  # the image is chosen at the switch: a play may come
            self._draw_onset(status)  # drawn since the arm unless something changed (a fixation command)
            self._upload(switch_at - config.upload_margin_s)
            target = self._switch(target)
            plan = self._plan(target)
            self._choose(plan_from_frame_plan(plan), late=True)
            self.clock.queue()  # the image is final: nothing read from now on changes it
        else:
            plan = self._plan(target)
            self._choose(plan_from_frame_plan(plan), late=False)
            self.clock.queue()
            if status is not None:
                self._draw_onset(status)
            elif standby:
                self._draw_ahead(target)
            self._upload(switch_at - config.upload_margin_s)
        if not config.lockstep:
            # Commands are read until its vsync; while idle, those that change the image wait for the
            # next refresh (once a play is read the next image to plan is the one after this one).
            self._wait_until(target.t_predicted, final=speculate and not choosing)
        self._sample(plan)
        flip = self.clock.swap()
        self._inflight = None
        held, self._held = self._held, []
        for incoming, reply in held:  # the armed onset is drawn: the controller may play it now
            self._send(incoming, reply)
        if not self.output.keeps_images:
            self._shown = None
        events = self.core.record_flip(flip)
        self.refreshes += 1
        self._last_content = plan.content
        self._report(events)
        quiet = self.core.state in ("idle", "armed") and not self.loader.busy and self._last_content != "frame"
        self.collector.after_swap(now=flip.t_flip, quiet=quiet)
        if config.lockstep and self._idle():
            # Virtual time does not pass while waiting; the wait only leaves the CPU to the decoder
            # threads (while loading) and ends at once when a command arrives.
            busy = self.loader.busy or (self.event_log is not None and self.event_log.pending)
            self.transport.wait(config.loading_wait_s if busy else config.idle_wait_s)

    def _report(self, events: tuple[CoreEvent, ...]) -> None:
        """Step 6's events: published at once, except that a `trial.end` waits until its row is on disk
        (the session log hands it back from its writer thread, usually in the next refresh)."""
        event_log = self.event_log
        self.publisher.core_events(e for e in events if event_log is None or not isinstance(e, TrialEnd))
        for event in events:
            self._active = True
            if isinstance(event, TrialEnd) and event_log is not None:
                item = self.commands.served.get(event.stimulus_id) or self.catalog.get(event.stimulus_id)
                event_log.trial(event, stim_file=item.stim_file if item else "n/a")
        self._publish_logged()

    def _publish_logged(self) -> None:
        """Publish the `trial.end` of every trial whose row the session log has written since last asked."""
        if self.event_log is None:
            return
        for done in self.event_log.written():
            self._active = True
            if done.error is not None:
                self.notice("error", f"trial {done.end.trial_id!r}: its events.tsv row could not be written: {done.error}")
            self.publisher.trial_end(done.end)

    # --- the catalog ----------------------------------------------------------------------------------

    def _apply_rescan(self) -> None:
        """A finished rescan's catalog replaces the served one (cheap: the reading was done elsewhere);
        what changed is logged and published as `catalog.rescanned`."""
        result = self.rescanner.take()
        if result is None:
            return
        self._active = True
        publisher = self.publisher
        if isinstance(result, Exception):
            text = f"rescan of the catalog '{self.catalog.folder}' failed; the previous catalog stays: {result}"
            self.notice("error", text)
            error = wire.error_info(msg.ErrorCode.INTERNAL, text).message
            publisher.send(msg.CatalogRescanned(seq=publisher.next_seq("catalog.rescanned"), t=self.clock.now(),
                                                ok=False, stimuli=len(self.catalog.ids), error=error))  # fmt: skip
            return
        changes = CatalogChanges.between(self.catalog, result)
        self.catalog = result
        self.notice("info", f"catalog '{result.folder}' read again: {len(result.ids)} stimuli; {changes.summary()}")
        for broken in result.broken:
            if broken.stimulus_id in changes.added or broken.stimulus_id in changes.changed:
                self.notice("warning", f"catalog: stimulus {broken.stimulus_id!r} cannot be served: {broken.error}")
        for stimulus_id in (*changes.changed, *changes.removed):
            if self.core.is_resident(stimulus_id):
                what = "changed" if stimulus_id in changes.changed else "left the catalog"
                self.notice("warning", f"catalog: loaded stimulus {stimulus_id!r} {what}; its loaded frames are "
                                       "the old ones until it is unloaded (or loaded again)")  # fmt: skip
        fresh = set(changes.added) | set(changes.changed)
        self._warn_rates(item for item in result.items() if item.stimulus_id in fresh)
        cut = MAX_LIST_ITEMS
        publisher.send(msg.CatalogRescanned(
            seq=publisher.next_seq("catalog.rescanned"), t=self.clock.now(), ok=True, stimuli=len(result.ids),
            added=changes.added[:cut], removed=changes.removed[:cut], changed=changes.changed[:cut],
            broken=changes.broken[:cut],
        ))  # fmt: skip

    def _warn_rates(self, items: Iterable[ServedStimulus], limit: int = 20) -> None:
        """Log and publish the stimuli this display cannot show at their rate (or shows at another speed)."""
        problems = []
        for item in items:
            try:
                rate = self.core.frame_rate(item.stimulus_id, item.fps)
            except CoreError as exc:
                problems.append(f"catalog: {exc} (it will not arm on this display)")
            else:
                if rate.warning is not None:
                    problems.append(f"catalog: {rate.warning}")
        for text in problems[:limit]:
            self.notice("warning", text)
        if len(problems) > limit:
            self.notice("warning", f"catalog: {len(problems) - limit} more stimuli whose rate does not fit the display")

    # --- the steps ------------------------------------------------------------------------------------

    def _plan(self, target: VsyncTarget) -> FramePlan:
        plan = self.core.plan(target)
        self._inflight = target
        return plan

    def _switch(self, target: VsyncTarget) -> VsyncTarget:
        """Step 4: wait for a `play` until `target`'s switch point; returns the vsync to plan for.

        A wait that ends past its vsync (the machine stalled the thread, even while it spun) goes on
        to the next vsync's switch point: a `play` that came during the stall then starts on the first
        vsync after it is read, instead of after an image chosen without it."""
        while not self.config.lockstep:
            self._wait_until(target.t_predicted - self.config.switch_lead_s, final=True, until_played=True, spin=True)
            after = self.clock.next_vsync()
            if after.vsync == target.vsync or self.core.state == "playing" or self._shutdown:
                return after
            target = after
        return self.clock.next_vsync()

    def _draw_idle(self, status: CoreStatus) -> None:
        """Armed: the shown image as the core will plan it if nothing happens (blank or a held frame)."""
        fixation = status.fixation
        if status.holding_stimulus_id is not None and status.frame is not None:
            idle = FramePlan(vsync=0, t_target=0.0, content="hold", stimulus_id=status.holding_stimulus_id,
                             left_frame=status.frame, right_frame=status.frame, fixation=fixation)  # fmt: skip
        else:
            idle = FramePlan(vsync=0, t_target=0.0, content="blank", fixation=fixation)
        self._draw_shown(plan_from_frame_plan(idle))

    def _draw_onset(self, status: CoreStatus) -> None:
        """Armed: the armed trial's first frame, into the standby image."""
        armed = status.armed
        if armed is not None:
            onset = FramePlan(vsync=0, t_target=0.0, content="frame", stimulus_id=armed.stimulus_id,
                              trial_id=armed.trial_id, left_frame=armed.start_frame, right_frame=armed.start_frame,
                              position=0, loop=0, onset=True, photodiode=True, fixation=status.fixation)  # fmt: skip
            self._draw_standby(plan_from_frame_plan(onset))

    def _draw_ahead(self, target: VsyncTarget) -> None:
        """Playing: the frame the core will plan for the vsync after `target` if nothing changes, drawn
        into the standby image now, while this refresh's image waits for its vsync (see step 5)."""
        ahead = self.clock.next_vsync()  # a clock with a queue knows where the queued image lands
        if ahead.vsync <= target.vsync:
            ahead = self.next_target()
        upcoming = self.core.peek(ahead)
        if upcoming is not None:
            stereo = plan_from_frame_plan(upcoming)
            if stereo != self._shown:
                self._draw_standby(stereo)

    def _draw_standby(self, stereo: StereoPlan) -> None:
        if stereo != self._standby:
            self.output.render_standby(stereo)
            self.output.finish()  # drawn now, not when the next refresh flushes (llvmpipe draws on flush)
            self._standby = stereo

    def _draw_shown(self, stereo: StereoPlan) -> None:
        if stereo != self._shown:
            self.output.render(stereo)
            self.output.finish()
            self._shown = stereo

    def _choose(self, stereo: StereoPlan, *, late: bool) -> None:
        """Show `stereo`: the shown image if it holds it, the standby one if that does, else draw it."""
        if stereo == self._shown:
            return
        if stereo == self._standby:
            self.output.promote_standby()
            self._shown, self._standby = self._standby, None  # what the standby image holds now is undefined
            return
        self.late_draws += late
        self._draw_shown(stereo)

    def _upload(self, deadline: float) -> None:
        if not self.loader.busy:
            return
        config = self.config
        budget = UploadBudget(max_bytes=config.upload_bytes_per_refresh)
        if not config.lockstep:
            budget.deadline, budget.now = deadline, self.clock.now
        for outcome in self.loader.step(budget):
            self._active = True
            stimulus_id = outcome.stimulus_id
            if isinstance(outcome, LoadDone):
                description = outcome.resident.description
                self.forget_images(stimulus_id)
                info = StimulusInfo(stimulus_id=stimulus_id, frame_count=description.frame_count, fps=description.fps)
                self.core.finish_load(info)
                self.publisher.loaded(stimulus_id, frames=info.frame_count, fps=info.fps,
                                      gpu_bytes=outcome.resident.gpu_bytes)  # fmt: skip
                log.info("loaded %r: %d frames at %g fps", stimulus_id, info.frame_count, info.fps)
            else:
                self.core.fail_load(stimulus_id)
                self.commands.options.pop(stimulus_id, None)
                code = msg.ErrorCode.INTERNAL if outcome.internal else msg.ErrorCode.LOAD_FAILED
                self.publisher.loaded(stimulus_id, error_code=code, error_message=outcome.message)
                log.warning("loading %r failed: %s", stimulus_id, outcome.message)

    def _sample(self, plan: FramePlan) -> None:
        every = self.config.verify_tags_every
        if not every or plan.content != "frame" or self.event_log is None or plan.left_frame is None:
            return
        self._trial_refresh = 0 if plan.onset else self._trial_refresh + 1
        if self._trial_refresh % every:
            return
        images = self.output.read_back()
        if images is not None:
            sample = TagSample(vsync=plan.vsync, trial_id=plan.trial_id, frame=plan.left_frame, images=images,
                               settings=self.output.settings)  # fmt: skip
            self.event_log.tag_sample(sample)

    def _idle(self) -> bool:
        """Nothing on screen changes unless a command arrives (a load may be decoding)."""
        return not (
            self._active or self._deferred or self._last_content == "frame" or self.core.state == "playing"
        )  # fmt: skip

    # --- commands -------------------------------------------------------------------------------------

    def _apply_waiting(self, deadline: float | None) -> None:
        """Step 1: the commands deferred by the last refresh, then what the socket holds: at most
        `max_commands_per_refresh`, and after the first only until `deadline`. A backlog (a flood of
        requests while the machine stalled the loop) is then read after this refresh's image is
        queued (step 5), in order, instead of pushing it past its vsync."""
        while self._deferred:
            incoming, request, t_received = self._deferred.popleft()
            self._answer(incoming, request, t_received)
        for read in range(self.config.max_commands_per_refresh):
            if read and deadline is not None and self.clock.now() >= deadline:
                return
            waiting = self.transport.receive()
            if waiting is None:
                return
            self._process(waiting, final=False)

    def _wait_until(self, deadline: float, *, final: bool, until_played: bool = False, spin: bool = False) -> None:
        """Step 4: answer commands as they come until `deadline` (deferring unsafe ones when `final`),
        or, with `until_played`, until a `play` is accepted (its onset can be chosen at once).

        With `spin` (before the switch of an armed trial) the last `spin_s` are spent polling: the thread
        stays on the CPU instead of sleeping, so the scheduler's wake-up latency cannot make it late."""
        sleep_until = deadline - self.config.spin_s if spin else deadline
        while (remaining := deadline - self.clock.now()) > 0 and not self._shutdown:
            incoming = self.transport.receive()
            if incoming is not None:
                self._process(incoming, final=final)
                if until_played and self.core.state == "playing":
                    return
            elif (asleep := sleep_until - self.clock.now()) > 0:
                self.transport.wait(min(asleep, remaining))
            else:
                self.transport.spin(remaining)

    def _process(self, incoming: Incoming, *, final: bool) -> None:
        t_received = self.clock.now()
        self._active = True
        if incoming.refused is not None:  # answered to the sender alone, without its envelope
            refusal = ValidationError(incoming.refused, code=msg.ErrorCode.BAD_ENVELOPE,
                                      allowed="a request sent by a REQ or DEALER socket")  # fmt: skip
            self._send(incoming, error_reply(refusal))
            return
        try:
            request = decode_request(incoming.body)
        except ValidationError as exc:
            self._send(incoming, error_reply(exc))
            return
        if final and type(request.command) not in SAFE_COMMANDS:
            self._deferred.append((incoming, request, t_received))
            return
        self._answer(incoming, request, t_received)

    def _answer(self, incoming: Incoming, request: msg.Request, t_received: float) -> None:
        if self._shutdown and not isinstance(request.command, msg.Shutdown):
            text = f"{request.command.CMD}: the presenter is shutting down"
            self._send(incoming, msg.ErrorReply(id=request.id, error=wire.error_info(msg.ErrorCode.BAD_STATE, text)))
            return
        sender = incoming.envelope[0] if incoming.envelope else b""  # the ROUTER's routing id: the connection
        reply = self.commands.handle(request, t_received=t_received, sender=sender)
        if self._hold_arms and isinstance(request.command, msg.Arm) and isinstance(reply, msg.OkReply):
            self._held.append((incoming, reply))
            return
        self._send(incoming, reply)

    def _send(self, incoming: Incoming, reply: msg.Reply) -> None:
        try:
            body = encode_reply(reply)
        except ValidationError as exc:
            text = f"the reply to request {reply.id!r} could not be sent: {exc}"
            info = msg.ErrorInfo(code=msg.ErrorCode.INTERNAL, message=text[:4096])
            body = encode_reply(msg.ErrorReply(id=reply.id, error=info))
        self.transport.reply(incoming.envelope, body)

    def _open_source(self, stimulus_id: str, options: LoadOptions) -> FrameSource:
        """In a loader worker thread: read the catalog entry and start decoding."""
        spec = self.catalog.spec(stimulus_id, options)
        return open_stimulus(spec, verify_checksums=self.config.verify_checksums)
