"""The service: one thread owns GL and, once per refresh, carries out what the scheduler decides.

    service = Service(core=..., clock=..., output=..., transport=..., catalog=..., event_log=..., ...)
    service.run()                     # refreshes until a `shutdown` command (or a signal); then closed

The refresh policy (when commands act, what is drawn into which image, when a held reply goes out,
what is drawn ahead) is `presenter.core.scheduler`'s, pure and tested on the virtual clock; its module
docstring describes the refresh step by step. The service is that scheduler's `LoopPort`: requests come
from the transport (decoded here, answered by `presenter.service.handlers`; a `time` request, which
acts at once in every state, is answered as it is read, through the codec's lean path for the
clock-sync round trip), pictures are drawn by the
output, loading stimuli are uploaded in the slots the scheduler leaves them. Around each refresh it
adds what is no concern of the image: a finished catalog rescan is taken up, the transport is allowed
`max_bytes_per_refresh` of requests (what a flood sends beyond that waits in ZeroMQ's queue for later
refreshes; requests with an envelope no controller sends are refused unread, see
`presenter.service.transport`), every N-th refresh of a trial can be read back and its tags logged,
events are published after the swap and finished trials queued for the log writer (their `trial.end`
is published once the writer has their row on disk, in a later refresh). Nothing waits on the network:
the only waits are the transport's bounded `wait` and `spin` and the clock's swap.

On the virtual clock (`lockstep`) nothing waits for a vsync and virtual time moves one period per
refresh, as if locked to a display; when nothing is happening the loop waits up to `idle_wait_s` of
wall time for a command (`loading_wait_s` while a load decodes, so the decoder threads get the CPU),
which costs no virtual time.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from presenter.core import (
    Answer,
    Clock,
    Controller,
    CoreEvent,
    FramePlan,
    Pacing,
    PresenterCore,
    Received,
    Scheduler,
    StimulusInfo,
    TrialEnd,
    VsyncTarget,
)
from presenter.gpu.residency import Residency
from presenter.media.decode import open_stimulus
from presenter.media.frames import EyeFrameSource
from presenter.output.status_line import StatusDisplay, StatusFeed
from presenter.service import wire
from presenter.service.collector import Collector
from presenter.service.eventlog import EventLog
from presenter.service.handlers import Commands
from presenter.service.loader import LoadDone, Loader, UploadBudget
from presenter.service.log_rows import ClockOffset
from presenter.service.output_port import OutputPort, ServiceOutput
from presenter.service.publisher import MarkerSink, Publisher
from presenter.service.readback import TagSample
from presenter.service.refusals import Refusals
from presenter.service.rescanned import rate_warnings, reload_keys, take_up_rescan
from presenter.service.stimuli import CatalogRescan, LoadOptions, ServedCatalog
from presenter.service.transport import MAX_RECEIVE_BYTES, Incoming, Transport
from protocol import wire as msg
from protocol.errors import ValidationError
from protocol.wire import (
    decode_request,
    encode_reply,
    encode_time_reply,
    error_reply,
    time_request_id,
)

__all__ = ["LoopConfig", "Service"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True, kw_only=True)
class LoopConfig(Pacing):
    """How the scheduler paces a refresh (`presenter.core.Pacing`), and what the service adds to it."""

    upload_bytes_per_refresh: int = 8_000_000  # the most one upload slot sends to the GPU
    idle_wait_s: float = 0.05  # lockstep only: wall-clock wait for a command when nothing happens
    loading_wait_s: float = 0.002  # lockstep only: the same while a load decodes (it is not signalled)
    max_bytes_per_refresh: int = 2 * MAX_RECEIVE_BYTES  # received per refresh (a flood waits in ZeroMQ's queue)
    verify_tags_every: int = 0  # read back every N-th refresh of a trial and log its tags (0: never)
    verify_checksums: bool = True


class Service(OutputPort):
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
        super().__init__(output)
        self.core = core
        self.clock = clock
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
        self.refusals = Refusals(self.notice)  # refused requests: a WARNING line and a `log` event, throttled
        self.collector = Collector()  # takes over Python's garbage collector while `run` runs
        self.scheduler = Scheduler(core=core, clock=clock, port=self, pacing=config)
        # The operator's line, where the output shows one (a window output's mirror window).
        self.status_feed = StatusFeed(output) if isinstance(output, StatusDisplay) and output.shows_status else None
        self.refreshes = 0
        self._trial_refresh = 0
        self._active = False  # something happened this refresh (lockstep idle detection)
        self._reload_requested = False  # SIGHUP: keys and catalog to be read again
        self._closed = False

    @property
    def late_draws(self) -> int:
        """Refreshes whose plan, chosen at a switch, no image held: it was drawn late."""
        return self.scheduler.late_draws

    # --- ServiceContext (presenter.service.handlers) --------------------------------------------------

    @property
    def residency(self) -> Residency:
        return self.output.residency

    def now(self) -> float:
        return self.clock.now()

    def next_target(self) -> VsyncTarget:
        return self.scheduler.next_target()

    def notice(self, level: msg.LogLevel, message: str) -> None:
        log.log(logging.WARNING if level in ("warning", "error") else logging.INFO, "%s", message)
        self.publisher.log(level, message)

    def record_clock(self, offset: ClockOffset) -> None:
        if self.event_log is not None:
            self.event_log.clock_offset(offset)

    def forget_images(self, stimulus_id: str) -> None:
        self.scheduler.forget_images(stimulus_id)

    def start_rescan(self) -> bool:
        """Read the allowed controllers' keys again (CURVE), then start reading the catalog again."""
        reload_keys(self.transport.reload_keys, self.notice)
        return self.rescanner.start()

    def request_reload(self) -> None:
        """What SIGHUP asks: keys and catalog read again, at the start of the next refresh. Safe to call
        from a signal handler (it only sets a flag)."""
        self._reload_requested = True

    def request_shutdown(self) -> None:
        """Finish the current refresh, stop a playing trial, close the log and return from `run`.
        Safe to call from a signal handler (it only sets a flag)."""
        self.scheduler.shutting_down = True

    # --- running --------------------------------------------------------------------------------------

    def run(self) -> None:
        self.collector.start()
        for broken in self.catalog.broken:  # logged when the catalog was read; now for subscribers too
            self.publisher.log("warning", f"catalog: stimulus {broken.stimulus_id!r} cannot be served: {broken.error}")
        for text in rate_warnings(self.core, self.catalog.items()):
            self.notice("warning", text)
        try:
            self.refresh()  # a first flip before any command: status always has a vsync
            while not self.scheduler.shutting_down:
                self.refresh()
            if self.core.state == "playing" or self.scheduler.last_content == "frame":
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
        self.refusals.flush(final=True)
        self.transport.close()
        self.output.close()

    def refresh(self) -> None:
        """One refresh: the scheduler's steps 1-5, the swap, its step 6, then the reports."""
        config = self.config
        self._active = False
        if self._reload_requested:
            self._reload_requested = False
            self._active = True
            self.start_rescan()
        self._apply_rescan()
        self.transport.allow(config.max_bytes_per_refresh)
        plan = self.scheduler.prepare()
        self._sample(plan)
        flip = self.clock.swap()
        events = self.scheduler.flipped(flip)
        if self.status_feed is not None:
            self.status_feed.flipped(events)
        self.refreshes += 1
        self._report(events)
        self.refusals.flush()
        for line in self.transport.refused_handshakes():  # logged already, by the authenticator's thread
            self.publisher.log("warning", line)
        showing = self.scheduler.last_content == "frame"
        quiet = self.core.state in ("idle", "armed") and not self.loader.busy and not showing
        self.collector.after_swap(now=flip.t_flip, quiet=quiet)
        if config.lockstep and not self._active and self.scheduler.quiet:
            # Virtual time does not pass while waiting; the wait only leaves the CPU to the decoder
            # threads (while loading) and ends at once when a command arrives.
            busy = self.loader.busy or (self.event_log is not None and self.event_log.pending)
            self.transport.wait(config.loading_wait_s if busy else config.idle_wait_s)

    def _report(self, events: tuple[CoreEvent, ...]) -> None:
        """The flip's events: published at once, except that a `trial.end` waits until its row is on disk
        (the session log hands it back from its writer thread, usually in the next refresh)."""
        event_log = self.event_log
        self.publisher.publish_core(e for e in events if event_log is None or not isinstance(e, TrialEnd))
        for event in events:
            self._active = True
            if isinstance(event, TrialEnd) and event_log is not None:
                item = self.commands.served.get(event.stimulus_id) or self.catalog.get(event.stimulus_id)
                event_log.trial(event, stim_file=item.stim_file if item else "n/a")
        self._publish_logged()

    def _publish_logged(self) -> None:
        """Publish the `trial.end` of every trial whose row the session log has written (or kept waiting for
        the disk, with a `log` warning) since last asked, and the log's own faults as `log` events."""
        if self.event_log is None:
            return
        for done in self.event_log.written():
            self._active = True
            if done.delayed is not None:  # worded and logged by the writer thread
                self.publisher.log(done.level, done.delayed)
            self.publisher.trial_end(done.end)
        for level, text in self.event_log.notices():
            self._active = True
            self.publisher.log(level, text)

    # --- the catalog ----------------------------------------------------------------------------------

    def _apply_rescan(self) -> None:
        """A finished rescan's catalog replaces the served one (`presenter.service.rescanned`)."""
        result = self.rescanner.take()
        if result is None:
            return
        self._active = True
        self.catalog = take_up_rescan(result, self.catalog, core=self.core, publisher=self.publisher,
                                      notice=self.notice, now=self.clock.now)  # fmt: skip

    # --- LoopPort (presenter.core.scheduler; the drawing is OutputPort's): requests and uploads ---------

    def receive(self) -> Received | None:
        """The next request from the transport, decoded; one that cannot be is answered at once."""
        incoming = self.transport.receive()
        if incoming is None:
            return None
        t_received = self.clock.now()
        self._active = True
        if incoming.refused is not None:  # answered to the sender alone, without its envelope
            allowed = ("a key in allowed_keys" if incoming.code == msg.ErrorCode.NOT_ALLOWED
                       else "a request sent by a REQ or DEALER socket")  # fmt: skip
            refusal = ValidationError(incoming.refused, code=incoming.code, allowed=allowed)
            self._refused(incoming, refusal)
            self._send(incoming, error_reply(refusal))
            return Received(command=None, t_received=t_received, act=_answered)
        time_id = time_request_id(incoming.body)
        if time_id is not None and not self.scheduler.shutting_down:
            # The clock-sync round trip: the same reply the handler would send, without the layers.
            body = encode_time_reply(time_id, self.clock.now())
            if body is not None:
                self.transport.reply(incoming.envelope, body)
                return Received(command=None, t_received=t_received, act=_answered)
        try:
            request = decode_request(incoming.body)
        except ValidationError as exc:
            self._refused(incoming, exc)
            self._send(incoming, error_reply(exc))
            return Received(command=None, t_received=t_received, act=_answered)
        return Received(command=request.command.CMD, t_received=t_received,
                        act=lambda: self._answer(incoming, request, t_received))  # fmt: skip

    def wait(self, timeout_s: float) -> None:
        self.transport.wait(timeout_s)

    def spin(self, timeout_s: float) -> None:
        self.transport.spin(timeout_s)

    def upload(self, deadline: float | None) -> None:
        if not self.loader.busy:
            return
        budget = UploadBudget(max_bytes=self.config.upload_bytes_per_refresh)
        if deadline is not None:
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

    # --- the rest of a refresh ------------------------------------------------------------------------

    def image_final(self, plan: FramePlan) -> None:
        """The image for `plan` is final (the clock may present it now): the status line says so."""
        if self.status_feed is not None:
            self.status_feed.planned(plan, state=self.core.state, now=self.clock.now())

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

    # --- commands -------------------------------------------------------------------------------------

    def _answer(self, incoming: Incoming, request: msg.Request, t_received: float) -> Answer:
        if self.scheduler.shutting_down and not isinstance(request.command, msg.Shutdown):
            text = f"{request.command.CMD}: the presenter is shutting down"
            reply: msg.Reply = msg.ErrorReply(id=request.id, error=wire.error_info(msg.ErrorCode.BAD_STATE, text))
        else:
            sender = incoming.envelope[0] if incoming.envelope else b""  # the ROUTER's routing id: the connection
            reply = self.commands.handle(request, t_received=t_received, sender=sender)
        if isinstance(reply, msg.ErrorReply):
            self.refusals.command(self._sender_of(incoming), incoming.peer(), request.command.CMD,
                                  str(reply.error.code), reply.error.message)  # fmt: skip
        return Answer(accepted=isinstance(reply, msg.OkReply), send=lambda: self._send(incoming, reply))

    def _sender_of(self, incoming: Incoming) -> Controller:
        return self.commands.controller(incoming.envelope[0] if incoming.envelope else b"")

    def _refused(self, incoming: Incoming, exc: ValidationError) -> None:
        """A request refused before any command saw it (malformed, oversize, a bad envelope), said."""
        self.refusals.request(self._sender_of(incoming), incoming.peer(), str(exc.code), str(exc))

    def _send(self, incoming: Incoming, reply: msg.Reply) -> None:
        try:
            body = encode_reply(reply)
        except ValidationError as exc:
            text = f"the reply to request {reply.id!r} could not be sent: {exc}"
            info = msg.ErrorInfo(code=msg.ErrorCode.INTERNAL, message=text[:4096])
            body = encode_reply(msg.ErrorReply(id=reply.id, error=info))
        self.transport.reply(incoming.envelope, body)

    def _open_source(self, stimulus_id: str, options: LoadOptions) -> EyeFrameSource:
        """In a loader worker thread: read the catalog entry and start decoding."""
        spec = self.catalog.spec(stimulus_id, options)
        return open_stimulus(spec, verify_checksums=self.config.verify_checksums)


def _answered() -> Answer:
    """The `act` of a request answered when it was read: nothing more to do."""
    return Answer(accepted=False, send=lambda: None)
