"""The real-time presenter service: ZeroMQ commands in, frames out, events and a session log back.

    service = build_service(ServeOptions(rig=rig, catalog=Path("stimuli")))
    service.run()

Modules: `server` (the loop: one thread owns GL and carries out the decisions of
`presenter.core.scheduler`, whose docstring is the timing policy), `handlers` (command ->
core/loader/GPU -> reply), `transport` (ROUTER + PUB, what a request may cost; `endpoints`: one
presenter per endpoint), `curve` (CURVE keys for a presenter on a network; with `transport` the only
zmq imports), `publisher` (events, numbered per topic), `loader` (decoding in worker threads, GPU
upload in slices), `stimuli` (the served catalog; `rescanned`: a rescan taken up), `eventlog`
(BIDS-style events.tsv from a writer thread; `log_rows`: its files' columns and rows, `log_faults`:
a refusing disk's faults), `tsv` (its cells), `readback` (eye
tags of presented images), `report` (a session's picture and summary), `nwb` (a session as an NWB
file), `refusals` (refused requests said, rate-limited by `throttle`, which CURVE's refusals share),
`output_port` (the `ServiceOutput` protocol, its offscreen implementation, and
`OutputPort`, the scheduler's drawing on an output), `wire` (core events and state -> protocol
messages), `app` (assembly from a rig), `errors` (ServiceError).
"""

from presenter.service.app import ServeOptions, build_service, make_clock, make_output
from presenter.service.errors import ServiceError
from presenter.service.output_port import OffscreenServiceOutput, ServiceOutput
from presenter.service.server import LoopConfig, Service

__all__ = [
    "LoopConfig",
    "OffscreenServiceOutput",
    "ServeOptions",
    "Service",
    "ServiceError",
    "ServiceOutput",
    "build_service",
    "make_clock",
    "make_output",
]
