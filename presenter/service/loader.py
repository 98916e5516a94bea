"""Loading while presenting: decoders open in worker threads, GPU upload advances in slices per refresh.

    loader = Loader(residency, open_source)
    loader.start("grasp-01", options)               # returns at once; a worker probes and starts decoding
    outcomes = loader.step(budget)                  # GL thread, once per refresh: upload what fits
    for outcome in outcomes: ...                    # LoadDone(stimulus, resident) / LoadFailed(stimulus, error)

Nothing here blocks the frame thread: probing and opening the media (file I/O) run in a worker
thread, decoding in the decoder's own threads (`presenter.media`), and `step` uploads eye frames
only while the `UploadBudget` allows (bytes per refresh, and, on a wall clock, while one more frame
is expected to finish before the deadline), one frame at a time. GPU memory is reserved (and the rig's budget
checked) when the upload starts. A load that finds no time for STARVED_REFRESHES refreshes in a row
(drawing takes the whole period) then uploads one frame every STARVED_EVERY refreshes anyway, so
that it finishes, and says so in the log. Failures of any kind (catalog, probe, decode, checksum, budget)
become `LoadFailed` with a message naming the file and the problem.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field

from presenter.errors import PresenterError, StimulusError
from presenter.gpu.preload import PreloadTask
from presenter.gpu.residency import Residency, ResidentStimulus
from presenter.media.frames import EyeFrameSource
from presenter.service.priority import normal_priority
from presenter.service.stimuli import LoadOptions
from protocol.errors import ProtocolError

__all__ = ["LoadDone", "LoadFailed", "LoadOutcome", "Loader", "UploadBudget"]

log = logging.getLogger(__name__)

OpenSource = Callable[[str, LoadOptions], EyeFrameSource]
STEP_DECAY = 0.98  # per uploaded frame
REFRESH_DECAY = 0.95  # per refresh: one slow frame cannot hold uploads off for long
STARVED_REFRESHES = 30  # a load left without time this many refreshes in a row uploads one frame anyway,
STARVED_EVERY = 5  # and then one every this many refreshes while it stays so


@dataclass(frozen=True, slots=True, kw_only=True)
class LoadDone:
    stimulus_id: str
    resident: ResidentStimulus


@dataclass(frozen=True, slots=True, kw_only=True)
class LoadFailed:
    stimulus_id: str
    message: str
    internal: bool = False  # a presenter bug rather than a bad stimulus


LoadOutcome = LoadDone | LoadFailed


@dataclass(slots=True, kw_only=True)
class UploadBudget:
    """How much one refresh may upload: `max_bytes`, and, with a `deadline` on the `now` clock, only
    frames expected to finish before it (the loader keeps the expected time of one frame)."""

    max_bytes: int
    deadline: float | None = None
    now: Callable[[], float] = field(default=lambda: 0.0)
    used_bytes: int = 0

    def allows(self, step_s: float) -> bool:
        if self.used_bytes >= self.max_bytes:
            return False
        return self.deadline is None or self.now() + step_s < self.deadline


@dataclass(slots=True, eq=False)
class _Load:
    stimulus_id: str
    opening: Future[EyeFrameSource] | None
    task: PreloadTask | None = None
    starved: int = 0  # refreshes in a row without time for a frame


class Loader:
    """Loads stimuli into `residency` (see the module docstring). `step`, `cancel`, `close`: GL thread."""

    def __init__(self, residency: Residency, open_source: OpenSource, *, workers: int = 2) -> None:
        self.residency = residency
        self._open_source = open_source
        # Workers (and the decoder threads they start) never inherit the frame thread's real-time policy.
        self._pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="load", initializer=normal_priority)
        self._loads: dict[str, _Load] = {}
        # Expected time of one frame's upload: the largest seen, decaying, since allocating a new texture
        # array (every few frames) costs more than writing a layer.
        self.step_s = 0.0

    @property
    def loading(self) -> tuple[str, ...]:
        return tuple(self._loads)

    @property
    def busy(self) -> bool:
        return bool(self._loads)

    def start(self, stimulus_id: str, options: LoadOptions) -> None:
        if stimulus_id in self._loads:
            raise StimulusError(f"load {stimulus_id!r}: it is already loading")
        future = self._pool.submit(self._open_source, stimulus_id, options)
        self._loads[stimulus_id] = _Load(stimulus_id=stimulus_id, opening=future)

    def step(self, budget: UploadBudget) -> list[LoadOutcome]:
        """Start uploads whose source is open and upload frames while the budget allows."""
        self.step_s *= REFRESH_DECAY
        outcomes: list[LoadOutcome] = []
        for load in list(self._loads.values()):
            outcome = self._advance(load, budget)
            if outcome is not None:
                del self._loads[load.stimulus_id]
                outcomes.append(outcome)
        return outcomes

    def _advance(self, load: _Load, budget: UploadBudget) -> LoadOutcome | None:
        if load.opening is not None:
            if not load.opening.done():
                return None
            future, load.opening = load.opening, None
            error = future.exception()
            if error is not None:
                return _failure(load.stimulus_id, error)
            try:
                load.task = PreloadTask(self.residency, future.result())  # reserves memory, checks the budget
            except StimulusError as exc:
                return LoadFailed(stimulus_id=load.stimulus_id, message=str(exc))
        task = load.task
        if task is None:
            return None
        frame_bytes = task.source.description.pixels.frame_bytes
        if not budget.allows(self.step_s):
            load.starved += 1
            if load.starved < STARVED_REFRESHES or (load.starved - STARVED_REFRESHES) % STARVED_EVERY:
                return None
            if load.starved == STARVED_REFRESHES:
                log.warning("loading %r: no time left between refreshes; uploading anyway, slowly (it may cost "
                            "refreshes)", load.stimulus_id)  # fmt: skip
            budget = UploadBudget(max_bytes=1)  # one frame, whatever the time: a load always finishes
        else:
            load.starved = 0
        try:
            while budget.allows(self.step_s):
                before, started = task.fraction_done, budget.now()
                if task.step(max_bytes=1):  # one eye frame per call, so the budget is checked per frame
                    return LoadDone(stimulus_id=load.stimulus_id, resident=task.result)
                if task.fraction_done == before:
                    return None  # the decoder has nothing ready yet
                self.step_s = max(budget.now() - started, self.step_s * STEP_DECAY)
                budget.used_bytes += frame_bytes
        except StimulusError as exc:
            return LoadFailed(stimulus_id=load.stimulus_id, message=str(exc))
        return None

    def cancel(self, stimulus_id: str) -> bool:
        """Stop a load in progress and free what it holds; False if it was not loading."""
        load = self._loads.pop(stimulus_id, None)
        if load is None:
            return False
        _drop(load)
        return True

    def close(self) -> None:
        """Cancel every load and stop the workers (waits for a probe in progress to return)."""
        for load in self._loads.values():
            if load.opening is not None:
                load.opening.cancel()
        self._pool.shutdown(wait=True, cancel_futures=True)
        for load in self._loads.values():
            _drop(load)
        self._loads.clear()


def _drop(load: _Load) -> None:
    if load.task is not None:
        load.task.cancel()
    elif load.opening is not None and not load.opening.cancel():
        load.opening.add_done_callback(_close_opened)  # runs now if done, else when the worker returns


def _close_opened(future: Future[EyeFrameSource]) -> None:
    """Stop the decoder threads of a source that was opened for a cancelled load."""
    if not future.cancelled() and future.exception() is None:
        future.result().close()


def _failure(stimulus_id: str, error: BaseException) -> LoadFailed:
    if isinstance(error, (PresenterError, ProtocolError)):
        return LoadFailed(stimulus_id=stimulus_id, message=str(error))
    log.error("loading %r failed with an unexpected error", stimulus_id, exc_info=error)
    return LoadFailed(stimulus_id=stimulus_id, message=f"{type(error).__name__}: {error}", internal=True)
