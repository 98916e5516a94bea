"""One command in, one reply out: what each protocol command does to the core, the loader and the GPU.

    commands = Commands(context)
    reply = commands.handle(request, t_received=clock.now(), sender=routing_id)   # OkReply or ErrorReply

Every refusal is an error reply naming what was attempted, the bad value and what is allowed:
the core's `CoreError`s keep their code (`busy`, `not_armed`, `bad_rate`, ...: each is a protocol
error code), `arm` and `play` answer the core's results as they are, ids the catalog does not list are
`unknown_stimulus`, and those it lists but cannot serve (a missing media file) answer its error:
`load_failed` for `load`, `not_loaded` for `arm` and `unload`. A command that fails for a reason nobody foresaw (a presenter bug) is answered
`internal` and logged with its traceback; the service goes on.

`sender` tells controllers apart (the ROUTER's routing id of the connection); `hello` gives it a name.
The core decides what one controller may do to another's trial (`presenter.core.owner`): `arm`, `play`,
`stop` and `blank` pass it the sender as a `Controller`, and `status` shows the owner's name.

`play` takes its target from `context.next_target()`: the first vsync whose image is not drawn yet.
`load` of a loaded stimulus with the same options is a no-op (`loaded`); with other options, or once a
`rescan` found its catalog entry changed, it is reloaded unless it is armed or playing (`busy`). A
stimulus a rescan dropped from the catalog stays armable and unloadable while it is loaded.
"""

from __future__ import annotations

import collections
import logging
from collections.abc import Callable
from typing import Protocol

import msgspec

from presenter.core import Controller, CoreError, PresenterCore, VsyncTarget
from presenter.errors import PresenterError
from presenter.gpu.residency import Residency
from presenter.service import wire
from presenter.service.eventlog import SOFTWARE
from presenter.service.loader import Loader
from presenter.service.log_rows import ClockOffset
from presenter.service.stimuli import LoadOptions, ServedCatalog, ServedStimulus
from protocol import wire as msg
from protocol.errors import ProtocolError
from protocol.schema import to_data
from protocol.wire import MAX_LIST_ITEMS, MAX_MESSAGE_BYTES

__all__ = ["SOFTWARE", "Commands", "Refusal", "ServiceContext"]

log = logging.getLogger(__name__)

MAX_NAMES = 1024  # hello names kept (per connection); the oldest is forgotten first
CATALOG_ERROR_CHARS = 400  # of an entry's error in the `catalog` reply (the log has it whole)
CATALOG_PAGE_BYTES = MAX_MESSAGE_BYTES - 1024  # of entries in one `catalog` reply (the rest is envelope)


class Refusal(PresenterError):
    """A command the service refuses for a reason of its own (not the core's): code, field, allowed."""

    def __init__(self, message: str, *, code: msg.ErrorCode, field: str = "", allowed: str = "") -> None:
        super().__init__(message)
        self.code = code
        self.field = field
        self.allowed = allowed


class ServiceContext(Protocol):
    """What the commands act on (the service loop provides it)."""

    core: PresenterCore
    catalog: ServedCatalog
    loader: Loader
    rig_name: str
    refresh_hz: float

    @property
    def residency(self) -> Residency: ...

    def now(self) -> float: ...

    def next_target(self) -> VsyncTarget: ...

    def notice(self, level: msg.LogLevel, message: str) -> None: ...

    def record_clock(self, offset: ClockOffset) -> None: ...

    def forget_images(self, stimulus_id: str) -> None: ...

    def request_shutdown(self) -> None: ...

    def start_rescan(self) -> bool: ...


class Commands:
    """Dispatches requests to one method per command (see the module docstring)."""

    def __init__(self, context: ServiceContext) -> None:
        self.context = context
        self.options: dict[str, LoadOptions] = {}  # the options each loaded or loading stimulus has
        self.served: dict[str, ServedStimulus] = {}  # the catalog entry each was loaded from (a rescan may change it)
        self.names: collections.OrderedDict[bytes, str] = collections.OrderedDict()  # connection -> hello name
        self._sender = Controller(key=b"")  # of the command being handled
        self._handlers: dict[type[msg.Command], Callable[[msg.Command, float], msg.Result]] = {
            msg.Hello: self._hello,  # type: ignore[dict-item]
            msg.Time: self._time,  # type: ignore[dict-item]
            msg.ListCatalog: self._catalog,  # type: ignore[dict-item]
            msg.Rescan: self._rescan,  # type: ignore[dict-item]
            msg.Load: self._load,  # type: ignore[dict-item]
            msg.Unload: self._unload,  # type: ignore[dict-item]
            msg.Arm: self._arm,  # type: ignore[dict-item]
            msg.Play: self._play,  # type: ignore[dict-item]
            msg.Stop: self._stop,  # type: ignore[dict-item]
            msg.Blank: self._blank,  # type: ignore[dict-item]
            msg.Fixation: self._fixation,  # type: ignore[dict-item]
            msg.Status: self._status,  # type: ignore[dict-item]
            msg.Shutdown: self._shutdown,  # type: ignore[dict-item]
        }

    def handle(self, request: msg.Request, *, t_received: float, sender: bytes = b"") -> msg.Reply:
        command = request.command
        handler = self._handlers.get(type(command))
        self._sender = self.controller(sender)
        try:
            if handler is None:
                raise Refusal(
                    f"command {command.CMD!r}: this presenter cannot do it yet", code=msg.ErrorCode.UNKNOWN_COMMAND
                )
            return msg.OkReply(id=request.id, result=handler(command, t_received))
        except CoreError as exc:
            info = wire.error_info(msg.ErrorCode(exc.code), str(exc), field=exc.field, allowed=exc.allowed)
            return msg.ErrorReply(id=request.id, error=info)
        except Refusal as exc:
            info = wire.error_info(exc.code, str(exc), field=exc.field, allowed=exc.allowed)
            return msg.ErrorReply(id=request.id, error=info)
        except (PresenterError, ProtocolError) as exc:
            return msg.ErrorReply(
                id=request.id, error=wire.error_info(msg.ErrorCode.BAD_STATE, f"{command.CMD}: {exc}")
            )
        except Exception as exc:  # the request boundary: a bug answers `internal`, the service keeps running
            log.exception("command %r (request id %r) failed", command.CMD, request.id)
            text = f"{command.CMD}: presenter bug: {type(exc).__name__}: {exc}"
            return msg.ErrorReply(id=request.id, error=wire.error_info(msg.ErrorCode.INTERNAL, text))

    def controller(self, sender: bytes) -> Controller:
        """The controller on connection `sender`, with the name it last gave in `hello`."""
        return Controller(key=sender, name=self.names.get(sender, ""))

    # --- the commands ---------------------------------------------------------------------------------

    def _hello(self, command: msg.Hello, t_received: float) -> msg.HelloResult:
        context = self.context
        key = self._sender.key
        self.names.pop(key, None)
        self.names[key] = command.client
        while len(self.names) > MAX_NAMES:
            self.names.popitem(last=False)
        context.notice("info", f"controller {command.client!r} said hello")  # also a handshake for subscribers
        return msg.HelloResult(software=SOFTWARE, rig=context.rig_name, refresh_hz=context.refresh_hz, t=context.now())

    def _time(self, command: msg.Time, t_received: float) -> msg.TimeResult:
        if command.offset is not None:  # the controller's estimate, for the session log (negated: see ClockOffset)
            sender = self._sender
            self.context.record_clock(ClockOffset(
                t_presenter=t_received, source="controller", offset_s=-command.offset,
                uncertainty_s=command.uncertainty, controller=sender.name or f"connection {sender.key.hex()}",
            ))  # fmt: skip
        return msg.TimeResult(t=self.context.now())

    def _catalog(self, command: msg.ListCatalog, t_received: float) -> msg.CatalogResult:
        core, catalog = self.context.core, self.context.catalog
        entries = tuple(
            msg.ListedStimulus(stimulus=item.stimulus_id, frames=item.frames, fps=item.fps,
                             loaded=core.is_resident(item.stimulus_id), layout=item.layout,
                             eye_width=item.eye_size[0] if item.eye_size else None,
                             eye_height=item.eye_size[1] if item.eye_size else None,
                             duration_s=round(item.duration_s, 6))
            for item in catalog.items()
        ) + tuple(
            msg.ListedStimulus(stimulus=item.stimulus_id, frames=None, fps=None, loaded=False, ok=False,
                             error=_cut(item.error, CATALOG_ERROR_CHARS))
            for item in catalog.broken
        )  # fmt: skip
        page: list[msg.ListedStimulus] = []
        room = CATALOG_PAGE_BYTES
        for entry in entries[command.start : command.start + MAX_LIST_ITEMS]:
            room -= len(msgspec.json.encode(to_data(entry))) + 1
            if room < 0 and page:
                break
            page.append(entry)
        after = command.start + len(page)
        return msg.CatalogResult(stimuli=tuple(page), total=len(entries), next=after if after < len(entries) else None)

    def _rescan(self, command: msg.Rescan, t_received: float) -> msg.RescanResult:
        return msg.RescanResult(state="started" if self.context.start_rescan() else "running")

    def _known(self, stimulus_id: str, what: str) -> None:
        catalog = self.context.catalog
        if catalog.get(stimulus_id) is not None:
            return
        if what != "load" and self.context.core.is_resident(stimulus_id):
            return  # a rescan dropped its entry: its frames stay until it is unloaded
        problem = catalog.problem(stimulus_id)
        if problem is not None:
            raise Refusal(
                f"{what} stimulus {stimulus_id!r}: its catalog entry cannot be served: {problem}",
                code=msg.ErrorCode.LOAD_FAILED if what == "load" else msg.ErrorCode.NOT_LOADED,
                field="stimulus",
            )
        raise Refusal(
            f"{what} stimulus {stimulus_id!r}: not in the catalog ({catalog.listing()})",
            code=msg.ErrorCode.UNKNOWN_STIMULUS,
            field="stimulus",
            allowed=catalog.listing(2048),
        )

    def _load(self, command: msg.Load, t_received: float) -> msg.LoadResult:
        stimulus_id = command.stimulus
        self._known(stimulus_id, "load")
        options = LoadOptions(
            layout=command.layout, left_rows=command.left_rows, first_eye=command.first_eye, swap_eyes=command.swap_eyes
        )
        core = self.context.core
        item = self.context.catalog.get(stimulus_id)
        if core.is_resident(stimulus_id):
            same_options = self.options.get(stimulus_id, LoadOptions()) == options
            changed = item is not None and self.served.get(stimulus_id, item) != item
            if same_options and not changed:
                return msg.LoadResult(stimulus=stimulus_id, state="loaded")
            why = "with other options" if not same_options else "again: its catalog entry changed since it was loaded"
            self._unload_resident(stimulus_id, what=f"load {stimulus_id!r} {why}")
        core.begin_load(stimulus_id)
        self.context.loader.start(stimulus_id, options)
        self.options[stimulus_id] = options
        if item is not None:
            self.served[stimulus_id] = item
            try:
                rate = core.frame_rate(stimulus_id, item.fps)
            except CoreError as exc:
                self.context.notice("warning", f"load {stimulus_id!r}: it will not arm on this display: {exc}")
            else:
                if rate.warning is not None:
                    self.context.notice("warning", rate.warning)
        return msg.LoadResult(stimulus=stimulus_id, state="loading")

    def _unload_resident(self, stimulus_id: str, *, what: str) -> int:
        try:
            self.context.core.unload(stimulus_id)
        except CoreError as exc:
            if exc.code == "busy":
                raise CoreError(f"{what}: {exc}", code="busy") from exc
            raise
        self.context.forget_images(stimulus_id)
        self.options.pop(stimulus_id, None)
        self.served.pop(stimulus_id, None)
        return self.context.residency.unload(stimulus_id)

    def _unload(self, command: msg.Unload, t_received: float) -> msg.UnloadResult:
        self._known(command.stimulus, "unload")
        freed = self._unload_resident(command.stimulus, what=f"unload {command.stimulus!r}")
        return msg.UnloadResult(stimulus=command.stimulus, bytes_freed=freed)

    def _arm(self, command: msg.Arm, t_received: float) -> msg.ArmResult:
        self._known(command.stimulus, "arm")
        return self.context.core.arm(
            command.stimulus,
            trial_id=command.trial_id,
            start_frame=command.start_frame,
            end_frame=command.end_frame,
            loops=command.loops,
            on_end=command.on_end,
            by=self._sender,
        )

    def _play(self, command: msg.Play, t_received: float) -> msg.PlayResult:
        started = self.context.core.play(
            command.trial_id,
            t_received=t_received,
            next_vsync=self.context.next_target(),
            at=command.at,
            by=self._sender,
        )
        for warning in started.warnings:
            self.context.notice("warning", warning)
        return started

    def _stop(self, command: msg.Stop, t_received: float) -> msg.StopResult:
        stopped = self.context.core.stop(
            t_received=t_received, then=command.then, trial_id=command.trial_id, by=self._sender
        )
        return msg.StopResult(trial_id=stopped, target_vsync=self.context.next_target().vsync)

    def _blank(self, command: msg.Blank, t_received: float) -> msg.BlankResult:
        self.context.core.blank(t_received=t_received, trial_id=command.trial_id, by=self._sender)
        return msg.BlankResult(target_vsync=self.context.next_target().vsync)

    def _fixation(self, command: msg.Fixation, t_received: float) -> msg.FixationState:
        core = self.context.core
        core.set_fixation(
            core.fixation.changed(
                visible=command.visible,
                x=command.x,
                y=command.y,
                radius=command.radius,
                luminance=command.luminance,
                dim_luminance=command.dim_luminance,
                dimmed=command.dimmed,
            )
        )
        return wire.fixation_result(core.fixation)

    def _status(self, command: msg.Status, t_received: float) -> msg.StatusResult:
        status = self.context.core.status()
        armed = status.armed
        trial_id = status.trial_id if status.trial_id is not None else (armed.trial_id if armed else None)
        stimulus = status.playing_stimulus_id or (armed.stimulus if armed else None) or status.holding_stimulus_id
        return msg.StatusResult(
            state=status.state,
            t=self.context.now(),
            vsync=status.last_vsync,  # None only before the first flip, which comes before any command
            refresh_hz=self.context.refresh_hz,
            trial_id=trial_id,
            stimulus=stimulus,
            frame=status.frame,
            loaded=tuple(info.stimulus_id for info in status.resident),
            loading=status.loading,
            missed_refreshes=status.missed_refreshes,
            fixation=wire.fixation_result(status.fixation),
            owner=None if status.owner is None else self.names.get(status.owner.key, status.owner.name),
        )

    def _shutdown(self, command: msg.Shutdown, t_received: float) -> msg.ShutdownResult:
        self.context.request_shutdown()
        return msg.ShutdownResult()


def _cut(text: str, limit: int) -> str:
    """`text` escaped to the protocol's message rules and cut to `limit` characters."""
    text = wire.error_info(msg.ErrorCode.LOAD_FAILED, text).message
    return text if len(text) <= limit else text[: limit - 3] + "..."
