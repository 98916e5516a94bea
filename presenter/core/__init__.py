"""The presenter's pure core: state machine, frame schedule, refresh policy, vsync bookkeeping, trial log, clocks.

No GL, zmq or glfw imports here; this is tested without a screen. The scheduler runs the core once per
refresh against a clock, through a port that carries its decisions out (the service, the preview and
the selftest each provide one):

    scheduler = Scheduler(core=core, clock=clock, port=port, pacing=Pacing())
    plan = scheduler.prepare()                   # commands act, images are drawn, the plan is queued
    events = scheduler.flipped(clock.swap())     # held replies go out; the core records the flip

Modules: `clock` (Clock protocol, VirtualClock, PacedClock), `core` (PresenterCore: the states and
every plan), `stimuli` (resident and loading stimuli), `arming` (a trial armed and started),
`planning` (the plan of the next vsync), `scheduler` (Scheduler: when commands act, what is drawn into which image, when),
`schedule` (rate check, frame holds, the photodiode rule), `frame_plan` (FramePlan and the Picture
an image holds), `trial` (one trial and its timing policy), `vsync` (vsync counting and missed
refreshes), `events` (event data and the trial log), `owner` (whose trial it is: Controller and the
rules for two controllers), `errors` (CoreError).
"""

from presenter.core.clock import Clock, Flip, PacedClock, VirtualClock, VsyncTarget
from presenter.core.core import CoreConfig, CoreStatus, PresenterCore, State
from presenter.core.errors import CoreError, CoreErrorCode
from presenter.core.events import (
    CoreEvent,
    EndReason,
    FlipLog,
    FrameFlip,
    FrameMissed,
    StimulusLoaded,
    TrialEnd,
    TrialLog,
    TrialOnset,
)
from presenter.core.frame_plan import Content, FixationState, FramePlan, Picture, TrialId
from presenter.core.owner import Controller
from presenter.core.schedule import RATE_TOLERANCE, FrameRate, Schedule, check_rate, make_schedule, photodiode_white
from presenter.core.scheduler import SAFE_COMMANDS, Answer, Image, LoopPort, Pacing, Received, Scheduler
from presenter.core.sequential import FrameSequentialClock
from presenter.core.stimuli import StimulusInfo
from presenter.core.trial import OnEnd
from presenter.core.vsync import CountedFlip, VsyncTracker, vsyncs_elapsed

__all__ = [
    "RATE_TOLERANCE",
    "SAFE_COMMANDS",
    "Answer",
    "Clock",
    "Content",
    "Controller",
    "CoreConfig",
    "CoreError",
    "CoreErrorCode",
    "CoreEvent",
    "CoreStatus",
    "CountedFlip",
    "EndReason",
    "FixationState",
    "Flip",
    "FlipLog",
    "FrameFlip",
    "FrameMissed",
    "FramePlan",
    "FrameRate",
    "FrameSequentialClock",
    "Image",
    "LoopPort",
    "OnEnd",
    "PacedClock",
    "Pacing",
    "Picture",
    "PresenterCore",
    "Received",
    "Schedule",
    "Scheduler",
    "State",
    "StimulusInfo",
    "StimulusLoaded",
    "TrialEnd",
    "TrialId",
    "TrialLog",
    "TrialOnset",
    "VirtualClock",
    "VsyncTarget",
    "VsyncTracker",
    "check_rate",
    "make_schedule",
    "photodiode_white",
    "vsyncs_elapsed",
]
