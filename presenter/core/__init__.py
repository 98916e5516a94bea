"""The presenter's pure core: state machine, frame schedule, vsync bookkeeping, trial log, clocks.

No GL, zmq or glfw imports here; this is tested without a screen. The service loop drives it once per
refresh (see `presenter.core.clock` for the loop and `presenter.core.core` for the states):

    target = clock.next_vsync(); plan = core.plan(target); draw(plan); events = core.record_flip(clock.swap())

Modules: `clock` (Clock protocol, VirtualClock, PacedClock), `core` (PresenterCore), `schedule`
(rate check and frame holds), `frame_plan` (FramePlan), `trial` (one trial and its timing policy), `vsync`
(vsync counting and missed refreshes), `events` (event data and the trial log), `owner` (whose trial
it is: Controller and the rules for two controllers), `errors` (CoreError).
"""

from presenter.core.clock import Clock, Flip, PacedClock, VirtualClock, VsyncTarget
from presenter.core.core import CoreConfig, CoreStatus, PresenterCore, State, StimulusInfo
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
