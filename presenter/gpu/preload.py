"""Preloading: move a stimulus from a `EyeFrameSource` onto the GPU, sliced or in one go.

    task = PreloadTask(residency, source)          # allocation (and the budget check) happens here
    while not task.step(max_bytes=4_000_000):       # the service calls this once per refresh
        ...                                         # non-blocking: uploads what is decoded so far
    stimulus = task.result

`preload(residency, source)` does the same in one blocking call (CLI, tests, benchmarks). Either takes
a `StageProfile` (`presenter.media.stages`) that collects where the GL thread's time goes. Any refusal
(from the source's checks or the budget) frees what the task allocated and leaves every resident
stimulus as it was.
"""

from __future__ import annotations

import logging

from presenter.errors import StimulusError
from presenter.gpu.residency import PendingStimulus, Residency, ResidentStimulus
from presenter.media.frames import EyeFrameSource
from presenter.media.stages import StageClock, StageProfile

__all__ = ["PreloadTask", "preload"]

log = logging.getLogger(__name__)


class PreloadTask:
    """The upload of one stimulus, advanced by `step` on the GL thread."""

    def __init__(self, residency: Residency, source: EyeFrameSource, *, profile: StageProfile | None = None) -> None:
        self.residency = residency
        self.source = source
        self.profile = profile
        try:
            self._pending: PendingStimulus | None = residency.allocate(source.description)
        except StimulusError:
            source.close()
            raise
        self._result: ResidentStimulus | None = None

    @property
    def done(self) -> bool:
        return self._result is not None

    @property
    def result(self) -> ResidentStimulus:
        if self._result is None:
            raise StimulusError(f"stimulus {self.source.description.stimulus_id!r}: preload not finished")
        return self._result

    @property
    def fraction_done(self) -> float:
        if self._result is not None:
            return 1.0
        if self._pending is None:
            return 0.0
        return self._pending.frames_written / (2 * self.source.description.frame_count)

    def step(self, max_bytes: int | None = None, *, block: bool = False) -> bool:
        """Upload up to about `max_bytes` (None: everything); True once the stimulus is resident.

        The bytes count what is uploaded and what is allocated for it (a texture array is allocated
        with its first frame), so a step costs about the same GPU-side work whatever it does.

        Non-blocking unless `block`: returns False when the decoder has nothing ready. A refusal
        raises StimulusError (any other exception passes through too) after freeing this task's GPU
        memory and stopping its decoder.
        """
        if self._result is not None:
            return True
        pending = self._pending
        if pending is None:
            raise StimulusError(f"stimulus {self.source.description.stimulus_id!r}: preload was cancelled")
        uploaded = 0
        refused = True  # until this step returns normally: any exception frees the task's memory
        clock = StageClock(self.profile)
        try:
            while max_bytes is None or uploaded < max_bytes:
                frame = self.source.take(block=block)
                clock.lap("wait")
                if frame is None:
                    if not self.source.finished:
                        refused = False
                        return False
                    self._result = self.residency.commit(pending)
                    self._pending = None
                    refused = False
                    self.source.close()
                    log.info(
                        "stimulus %r resident: %d frames per eye, %.1f MB",
                        self._result.stimulus_id,
                        self._result.description.frame_count,
                        self._result.gpu_bytes / 1e6,
                    )
                    return True
                if frame.index < self.source.description.frame_count:
                    uploaded += pending.write(frame, clock)
            refused = False
        finally:
            clock.close()
            if refused:
                self.cancel()
        return False

    def cancel(self) -> None:
        """Stop decoding and free this task's GPU memory (a finished task keeps its stimulus)."""
        self.source.close()
        if self._pending is not None:
            self.residency.discard(self._pending)
            self._pending = None


def preload(residency: Residency, source: EyeFrameSource, *, profile: StageProfile | None = None) -> ResidentStimulus:
    """Decode and upload a whole stimulus, blocking until it is resident (or refused)."""
    task = PreloadTask(residency, source, profile=profile)
    task.step(None, block=True)
    return task.result
