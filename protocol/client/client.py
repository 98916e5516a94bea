"""`PresenterClient`: what an experiment script imports to drive a presenter.

    from protocol import PresenterClient, StimulusLoaded, TrialEnd

    with PresenterClient("tcp://127.0.0.1:5555", "tcp://127.0.0.1:5556") as presenter:
        presenter.wait_for_events("my-task")           # hello, until the event subscription is live
        sync = presenter.sync_time(n=16)               # offset and round trip, best of 16
        presenter.load("grasp-01")
        presenter.wait_event(StimulusLoaded, match=lambda e: e.stimulus == "grasp-01", timeout_s=30)
        presenter.arm("grasp-01", trial_id=1)
        started = presenter.play()                      # the first vsync after the presenter reads it
        end = presenter.wait_event(TrialEnd, timeout_s=10)
        onset_local = sync.to_local(started.t_target)   # presenter times on this machine's clock

Commands go over a ZeroMQ DEALER socket to the presenter's ROUTER, one request at a time
(`protocol.client.command_channel`); events arrive on a SUB socket from its PUB
(`protocol.client.event_queue`); clock offsets are estimated from `time` round trips
(`protocol.client.clock_sync`). Every command method returns the command's typed result
(`protocol.wire`); a refusal raises `CommandError` (code, message, field, allowed). A request
unanswered within `timeout_s` raises `RequestTimeoutError` naming the endpoint and command, and the
DEALER is closed and recreated, so the next request reaches a restarted presenter; replies that do
not carry the current request's id are discarded. Events are checked for per-topic `seq` gaps,
which are logged and kept in `gaps` (never hidden). Local times are `time.monotonic()`. A client is
not thread-safe: use it from one thread (ZeroMQ sockets are not shareable). A presenter on a network
uses CURVE: pass `curve=ClientKeys.from_files(...)` (`protocol.client.curve_keys`).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable, Iterator
from types import TracebackType
from typing import TypeVar

import zmq

from protocol.client.clock_sync import ClockSync, TimeSample, estimate_offset
from protocol.client.command_channel import CommandChannel
from protocol.client.curve_keys import ClientKeys
from protocol.client.event_queue import EventQueue, SeqGap
from protocol.client.sockets import check_timeout
from protocol.errors import ClientError, RequestTimeoutError
from protocol.schema.stimulus_values import Eye, LayoutKind, RowParity
from protocol.wire.commands import (
    Arm,
    Blank,
    Command,
    Fixation,
    Hello,
    ListCatalog,
    Load,
    OnEnd,
    Play,
    Rescan,
    Shutdown,
    Status,
    Stop,
    Time,
    Unload,
)
from protocol.wire.events import CatalogRescanned, Event, LogEvent
from protocol.wire.fields import TrialId
from protocol.wire.messages import TOPICS
from protocol.wire.results import (
    ArmResult,
    BlankResult,
    CatalogResult,
    FixationState,
    HelloResult,
    ListedStimulus,
    LoadResult,
    PlayResult,
    RescanResult,
    Result,
    StatusResult,
    StopResult,
    TimeResult,
    UnloadResult,
)

__all__ = ["DEFAULT_COMMANDS", "DEFAULT_EVENTS", "PresenterClient"]

DEFAULT_COMMANDS = "tcp://127.0.0.1:5555"
DEFAULT_EVENTS = "tcp://127.0.0.1:5556"

logger = logging.getLogger(__name__)

_R = TypeVar("_R", bound=Result)
_E = TypeVar("_E", bound=Event)


class PresenterClient:
    """A connection to one presenter: its command endpoint and (optionally) its event endpoint.

    `topics` chooses the event topics to receive (default all; `events=None` receives none).
    `timeout_s` is the default wait for a reply and for `wait_event`. `curve`: the keys for a presenter
    that uses CURVE (one that binds beyond loopback).
    """

    def __init__(
        self,
        commands: str = DEFAULT_COMMANDS,
        events: str | None = DEFAULT_EVENTS,
        *,
        timeout_s: float = 2.0,
        topics: Iterable[str] | None = None,
        curve: ClientKeys | None = None,
    ) -> None:
        check_timeout("PresenterClient", timeout_s)
        chosen = tuple(TOPICS) if topics is None else tuple(topics)
        unknown = [topic for topic in chosen if topic not in TOPICS]
        if unknown:
            raise ClientError(f"PresenterClient topics {unknown!r}: expected some of {', '.join(TOPICS)}")
        self.commands = commands
        self.events = events
        self.timeout_s = float(timeout_s)
        self.curve = curve
        self.topics: frozenset[str] = frozenset(chosen) if events is not None else frozenset()
        self._context: zmq.Context[zmq.Socket[bytes]] | None = None
        self._channel = CommandChannel(commands, curve=curve)
        self._queue = EventQueue(events, self.topics, curve=curve)
        self._clock_sync: ClockSync | None = None

    # ------------------------------------------------------------------------------ connection

    def connect(self) -> PresenterClient:
        """Open the sockets (connecting is asynchronous: the presenter may start later)."""
        if self._context is not None:
            return self
        self._context = zmq.Context()
        try:
            self._channel.open(self._context)
            self._queue.open(self._context)
        except ClientError:
            self.close()
            raise
        return self

    def close(self) -> None:
        """Close the sockets; pending events are dropped. Safe to call twice."""
        self._channel.close()
        self._queue.close()
        if self._context is not None:
            self._context.term()
            self._context = None

    def __enter__(self) -> PresenterClient:
        return self.connect()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    # -------------------------------------------------------------------------------- requests

    def request(self, command: Command, *, timeout_s: float | None = None) -> Result:
        """Send any command and return its result (an instance of `command.RESULT`)."""
        return self._channel.request(command, timeout_s, default_s=self.timeout_s)

    def _call(self, command: Command, result_type: type[_R], timeout_s: float | None = None) -> _R:
        result = self.request(command, timeout_s=timeout_s)
        if not isinstance(result, result_type):  # decode_reply guarantees it; keep mypy and readers sure
            raise ClientError(
                f"reply to '{command.CMD}' holds {type(result).__name__}: expected {result_type.__name__}"
            )
        return result

    # ------------------------------------------------------------------------- the commands

    def hello(self, name: str = "controller") -> HelloResult:
        """Introduce this controller; returns the presenter's software, rig, refresh rate and clock."""
        return self._call(Hello(client=name), HelloResult)

    def wait_for_events(self, name: str = "controller", *, timeout_s: float = 10.0) -> HelloResult:
        """`hello` until the presenter's `log` event about it arrives, so the event subscription is live.

        ZeroMQ's SUB socket joins a little after it connects and drops what is published before (the
        slow joiner); call this once after connecting, before waiting for events such as
        `stimulus.loaded`. Returns the last `hello`'s result; `RequestTimeoutError` after `timeout_s`.
        """
        deadline = time.monotonic() + check_timeout("wait_for_events", timeout_s)
        while True:
            result = self.hello(name)
            try:
                self.wait_event(LogEvent, timeout_s=0.1, match=lambda event: repr(name) in event.message)
                return result
            except RequestTimeoutError:
                if time.monotonic() > deadline:
                    raise RequestTimeoutError(
                        f"no 'log' event for hello {name!r} from the presenter at {self.events} within {timeout_s:g} s: "
                        "is the events endpoint right?"
                    ) from None

    def time(self) -> float:
        """The presenter's clock now (one round trip; see `sync_time` for an offset estimate)."""
        return self._call(Time(), TimeResult).t

    def sync_time(self, n: int = 16) -> ClockSync:
        """Estimate the presenter-minus-local clock offset from `n` `time` round trips (shortest wins)."""
        if not (isinstance(n, int) and not isinstance(n, bool) and n >= 1):
            raise ClientError(f"sync_time n = {n!r}: expected an integer >= 1")
        samples = []
        for _ in range(n):
            t_send = time.monotonic()
            t_presenter = self._call(Time(), TimeResult).t
            samples.append(TimeSample(t_send=t_send, t_presenter=t_presenter, t_receive=time.monotonic()))
        self._clock_sync = estimate_offset(samples)
        # One more round trip hands the estimate to the presenter's session log (the lab aligns with it).
        self._call(Time(offset=self._clock_sync.offset_s, uncertainty=self._clock_sync.uncertainty_s), TimeResult)
        logger.info(
            "clock offset to %s: %+.6f s +- %.6f s (best of %d)",
            self.commands,
            self._clock_sync.offset_s,
            self._clock_sync.uncertainty_s,
            n,
        )
        return self._clock_sync

    @property
    def clock_sync(self) -> ClockSync | None:
        """The last `sync_time` estimate, or None."""
        return self._clock_sync

    def to_local(self, t_presenter: float) -> float:
        """A presenter time on the local `time.monotonic()` clock (after `sync_time`)."""
        return self._require_sync("to_local").to_local(t_presenter)

    def to_presenter(self, t_local: float) -> float:
        """A local `time.monotonic()` time on the presenter's clock (after `sync_time`)."""
        return self._require_sync("to_presenter").to_presenter(t_local)

    def _require_sync(self, what: str) -> ClockSync:
        if self._clock_sync is None:
            raise ClientError(f"{what}() needs a clock offset: call sync_time() first")
        return self._clock_sync

    def catalog(self) -> tuple[ListedStimulus, ...]:
        """Every stimulus the presenter lists (page by page when they do not fit one reply)."""
        entries: list[ListedStimulus] = []
        start: int | None = 0
        while start is not None:
            page = self._call(ListCatalog(start=start), CatalogResult)
            entries += page.stimuli
            if page.next is not None and page.next <= start:
                raise ClientError(f"catalog: the presenter's next page {page.next} does not follow {start}")
            start = page.next
        return tuple(entries)

    def rescan(self, *, timeout_s: float | None = None) -> CatalogRescanned:
        """Have the presenter read its catalog folder again; returns the `catalog.rescanned` event that
        says what was added, removed, changed or broken (needs the `catalog.rescanned` topic). Ids too
        many for one event come in several in a row (PROTOCOL.md, section 6): this is the first, the
        others wait for `next_event`."""
        self._call(Rescan(), RescanResult)
        return self.wait_event(CatalogRescanned, timeout_s=timeout_s)

    def load(
        self,
        stimulus: str,
        *,
        layout: LayoutKind | None = None,
        left_rows: RowParity | None = None,
        first_eye: Eye | None = None,
        swap_eyes: bool | None = None,
    ) -> LoadResult:
        """Start loading a stimulus; a `StimulusLoaded` event reports when it is ready (or failed)."""
        command = Load(stimulus=stimulus, layout=layout, left_rows=left_rows, first_eye=first_eye, swap_eyes=swap_eyes)
        return self._call(command, LoadResult)

    def unload(self, stimulus: str) -> UnloadResult:
        """Release a loaded stimulus."""
        return self._call(Unload(stimulus=stimulus), UnloadResult)

    def arm(
        self,
        stimulus: str,
        trial_id: TrialId,
        *,
        start_frame: int = 0,
        end_frame: int | None = None,
        loops: int = 1,
        on_end: OnEnd = "blank",
    ) -> ArmResult:
        """Prepare a trial of frames start_frame..end_frame (inclusive; None = the last), `loops` times."""
        command = Arm(
            stimulus=stimulus,
            trial_id=trial_id,
            start_frame=start_frame,
            end_frame=end_frame,
            loops=loops,
            on_end=on_end,
        )
        return self._call(command, ArmResult)

    def play(self, trial_id: TrialId | None = None, *, at: float | None = None) -> PlayResult:
        """Start the armed trial: now (the first vsync after the presenter reads this) or at presenter time `at`.

        Name the trial (`trial_id`) to play one that another controller armed, or that this client armed
        before it reconnected: without it the presenter plays only this connection's own trial."""
        return self._call(Play(trial_id=trial_id, at=at), PlayResult)

    def stop(self, then: OnEnd = "blank", *, trial_id: TrialId | None = None) -> StopResult:
        """Stop the playing trial at the next vsync; then show the background or hold the last frame.

        `trial_id` names it: needed to stop a trial another controller armed (or one this client armed
        before it reconnected); a trial that is not playing (any more) is not stopped."""
        return self._call(Stop(then=then, trial_id=trial_id), StopResult)

    def blank(self, *, trial_id: TrialId | None = None) -> BlankResult:
        """Stop and disarm; show only the background from the next vsync (`trial_id`: as for `stop`)."""
        return self._call(Blank(trial_id=trial_id), BlankResult)

    def fixation(
        self,
        *,
        visible: bool | None = None,
        x: float | None = None,
        y: float | None = None,
        radius: float | None = None,
        luminance: float | None = None,
        dim_luminance: float | None = None,
        dimmed: bool | None = None,
    ) -> FixationState:
        """Change the fixation spot (None keeps a value); returns the whole spot as it now is."""
        command = Fixation(
            visible=visible, x=x, y=y, radius=radius, luminance=luminance, dim_luminance=dim_luminance, dimmed=dimmed
        )
        return self._call(command, FixationState)

    def status(self) -> StatusResult:
        """The presenter's state now (what a late subscriber reads instead of past events)."""
        return self._call(Status(), StatusResult)

    def shutdown(self) -> None:
        """Ask the presenter to exit (it replies first)."""
        self.request(Shutdown())

    # ---------------------------------------------------------------------------------- events

    @property
    def gaps(self) -> tuple[SeqGap, ...]:
        """Every seq gap or presenter restart seen on the event stream, oldest first."""
        return self._queue.gaps

    def next_event(self, timeout_s: float | None = None) -> Event | None:
        """The next event (events kept back by `wait_event` first); None after `timeout_s` (None: wait)."""
        return self._queue.next(timeout_s)

    def iter_events(self, timeout_s: float | None = None) -> Iterator[Event]:
        """Events as they come; the iteration ends when none arrives within `timeout_s` (None: never)."""
        while (event := self.next_event(timeout_s)) is not None:
            yield event

    def wait_event(
        self, event_type: type[_E], *, timeout_s: float | None = None, match: Callable[[_E], bool] | None = None
    ) -> _E:
        """The first event of `event_type` (for which `match` is true); other events are kept for `next_event`."""
        return self._queue.wait_for(event_type, timeout_s, default_s=self.timeout_s, match=match)
