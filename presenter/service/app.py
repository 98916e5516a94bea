"""Assembling a service from a rig: output, clock, catalog, sockets, session log, core.

    service = build_service(ServeOptions(rig=rig, catalog=Path("stimuli"), clock="virtual", log_dir=...))
    service.run()                              # until shutdown; closes everything

The output comes from the rig's display kind (`OUTPUT_FACTORIES`: offscreen here; the window outputs
register theirs), the clock from `[clock] kind` or the `--clock` override: `virtual` runs the loop in
lockstep (tests), `paced` on the wall clock (offscreen and Xvfb, the benchmark and the demo), `swap`
on a real display's vsync, which only a window output can give (`CLOCK_FACTORIES`). Endpoints are
the rig's `[network]` ones (127.0.0.1 by default) unless overridden; an endpoint beyond loopback
turns CURVE on with the rig's keys (`presenter.service.curve`). If any part cannot be made, what
was made is closed again before the error propagates. The catalog is read and the sockets bound before
the GL context is made, so a wrong folder or a taken port fails fast.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from presenter.core import Clock, FrameSequentialClock, PacedClock, PresenterCore, VirtualClock
from presenter.gpu.settings import CompositorSettings, budget_bytes_from_rig
from presenter.rig import ClockKind, Rig, core_config, core_refresh_hz
from presenter.service.curve import server_keys
from presenter.service.errors import ServiceError
from presenter.service.eventlog import EventLog
from presenter.service.log_rows import ClockOffset
from presenter.service.lsl import LslMarkers
from presenter.service.output_port import OffscreenServiceOutput, ServiceOutput
from presenter.service.server import LoopConfig, Service
from presenter.service.stimuli import CatalogRescan, ServedCatalog
from presenter.service.transport import ZmqTransport

__all__ = [
    "CLOCK_FACTORIES",
    "OUTPUT_FACTORIES",
    "ServeOptions",
    "build_service",
    "make_clock",
    "make_output",
    "rig_name",
    "sequential_clock",
]

log = logging.getLogger(__name__)

OutputFactory = Callable[[Rig, Any], ServiceOutput]
ClockFactory = Callable[[Rig, ServiceOutput], Clock]


# Layers per texture array while serving: allocating an array stalls the GL thread (llvmpipe clears
# it: about 2 ms per MB on a busy machine), so arrays stay small enough for an upload slice
# (4 layers of 768x288 YUV 4:2:0: 1.3 MB).
SERVICE_CHUNK_LAYERS = 4


def _offscreen(rig: Rig, ctx: Any) -> ServiceOutput:
    settings = CompositorSettings.from_rig(rig)
    return OffscreenServiceOutput(
        settings, ctx=ctx, budget_bytes=budget_bytes_from_rig(rig), max_layers=SERVICE_CHUNK_LAYERS
    )


def _window(rig: Rig, ctx: Any) -> ServiceOutput:
    if ctx is not None:
        raise ServiceError("a window output makes its own GL context; it cannot share the given one")
    from presenter.output.window import WindowOutput  # glfw only where a window is asked for

    return WindowOutput(rig, budget_bytes=budget_bytes_from_rig(rig))


def _swap_clock(rig: Rig, output: ServiceOutput) -> Clock:
    from presenter.output.swap_clock import pick_clock

    choice = pick_clock(rig, output)  # type: ignore[arg-type]  # only window outputs reach here
    log.info("clock: %s (%s)", choice.kind, choice.reason)
    return choice.clock


# Display kind -> output.
OUTPUT_FACTORIES: dict[str, OutputFactory] = {"offscreen": _offscreen, "window": _window, "fullscreen": _window}

# Clock kind -> clock, given the rig (its refresh_hz, its tolerance) and the output whose present()
# the swap calls; "swap" measures a window's vsync (presenter.output.swap_clock.pick_clock) and falls
# back to pacing where swaps do not wait (Xvfb).
CLOCK_FACTORIES: dict[str, ClockFactory] = {
    "virtual": lambda rig, output: VirtualClock(rig.display.refresh_hz, present=output.present),
    "paced": lambda rig, output: PacedClock(rig.display.refresh_hz, present=output.present),
    "swap": _swap_clock,
}


@dataclass(frozen=True, slots=True, kw_only=True)
class ServeOptions:
    """What `presenter serve` was asked for; None keeps the rig's value."""

    rig: Rig
    catalog: Path
    commands: str | None = None
    events: str | None = None
    clock: ClockKind | None = None
    log_dir: Path | None = None
    verify_tags_every: int = 0
    verify_checksums: bool = True
    session: str | None = None
    watch_s: float | None = None  # look at the catalog's files this often and read it again when they change
    lsl: bool = False  # publish trial markers on a Lab Streaming Layer outlet (presenter.service.lsl)


def rig_name(rig: Rig) -> str:
    """The rig's short name (its file's stem) for `hello` and the log."""
    return (Path(rig.source.split(" (")[0]).stem or "rig")[:64]


def make_output(rig: Rig, *, ctx: Any = None) -> ServiceOutput:
    factory = OUTPUT_FACTORIES.get(rig.display.kind)
    if factory is None:
        raise ServiceError(
            f"rig {rig.source!r} [display] kind = {rig.display.kind!r}: the service has no output for it in this "
            f"build; expected one of {', '.join(sorted(OUTPUT_FACTORIES))}"
        )
    return factory(rig, ctx)


def make_clock(kind: ClockKind, rig: Rig, output: ServiceOutput) -> Clock:
    """The clock of that kind for the rig's display; for frame-sequential output, of its refresh pairs
    (`presenter.core.FrameSequentialClock`)."""
    factory = CLOCK_FACTORIES.get(kind)
    if factory is None:
        raise ServiceError(
            f"clock {kind!r}: not available with this output (a swap clock needs a window on a real display); "
            f"expected one of {', '.join(sorted(CLOCK_FACTORIES))}"
        )
    return sequential_clock(rig, factory(rig, output), output)


def sequential_clock(rig: Rig, clock: Clock, output: ServiceOutput) -> Clock:
    """`clock` as it is, or for a frame-sequential rig the clock of its display's refresh pairs."""
    if rig.output.mode != "frame-sequential" or isinstance(clock, FrameSequentialClock):
        return clock
    return FrameSequentialClock(clock, show_eye=output.show_eye)


def build_service(options: ServeOptions, *, ctx: Any = None, loop: LoopConfig | None = None) -> Service:
    """Everything `presenter serve` runs (see the module docstring); `ctx` shares a GL context (tests)."""
    rig = options.rig
    kind: ClockKind = options.clock or rig.clock.kind
    with contextlib.ExitStack() as undo:
        catalog = ServedCatalog.read(options.catalog)  # the cheap checks first: no GL context for a bad call
        commands, events = options.commands or rig.network.commands, options.events or rig.network.events
        transport = ZmqTransport.bind(commands, events, curve=server_keys(rig, commands=commands, events=events))
        undo.callback(transport.close)
        output = make_output(rig, ctx=ctx)
        undo.callback(output.close)
        clock = make_clock(kind, rig, output)
        event_log = None
        if options.log_dir is not None:
            event_log = EventLog.open(
                options.log_dir,
                t_origin=clock.now(),
                rig=rig_name(rig),
                refresh_hz=core_refresh_hz(rig),
                tags=options.verify_tags_every > 0,
                session=options.session,
                catalog=options.catalog,
            )
            undo.callback(event_log.close)
        config = loop or LoopConfig(
            lockstep=kind == "virtual",
            verify_tags_every=options.verify_tags_every,
            verify_checksums=options.verify_checksums,
        )
        rescan = CatalogRescan(catalog, watch_s=options.watch_s)
        undo.callback(rescan.close)
        markers = LslMarkers.open(rig=rig_name(rig), now=clock.now) if options.lsl else None
        if markers is not None and event_log is not None:  # the session's times, aligned to the LSL clock
            event_log.clock_offset(ClockOffset(t_presenter=clock.now(), source="lsl", offset_s=markers.offset_s))
        service = Service(
            core=PresenterCore(core_config(rig)),
            clock=clock,
            output=output,
            transport=transport,
            catalog=catalog,
            event_log=event_log,
            rig_name=rig_name(rig),
            config=config,
            rescan=rescan,
            markers=markers,
        )
        undo.pop_all()
    return service
