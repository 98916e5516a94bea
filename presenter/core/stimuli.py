"""The stimuli the core knows: those resident (decoded and uploaded) and those loading, by id.

Loading is not exclusive (the service decodes in worker threads while a trial plays): `check_new`
refuses a second load of a stimulus loading (`busy`) or resident (`bad_state`), `begin` / `finish`
/ `fail` follow one load. Whether a resident stimulus may be unloaded (armed, playing) is the core's.
"""

from __future__ import annotations

from dataclasses import dataclass

from presenter.core.errors import BAD_STATE, BUSY, CoreError
from presenter.core.events import StimulusLoaded

__all__ = ["Stimuli", "StimulusInfo"]


@dataclass(frozen=True, slots=True, kw_only=True)
class StimulusInfo:
    """What the core needs to know about a resident stimulus."""

    stimulus_id: str
    frame_count: int
    fps: float


class Stimuli:
    """Resident stimuli and loads in progress (see the module docstring)."""

    def __init__(self) -> None:
        self._resident: dict[str, StimulusInfo] = {}
        self._loading: set[str] = set()

    @property
    def resident(self) -> tuple[StimulusInfo, ...]:
        """The resident stimuli, by id."""
        return tuple(self._resident[key] for key in sorted(self._resident))

    @property
    def loading(self) -> tuple[str, ...]:
        """The ids of the loads in progress, sorted."""
        return tuple(sorted(self._loading))

    def get(self, stimulus_id: str) -> StimulusInfo | None:
        """The resident stimulus of this id; None when it is not resident."""
        return self._resident.get(stimulus_id)

    def is_loading(self, stimulus_id: str) -> bool:
        return stimulus_id in self._loading

    def names(self) -> str:
        """The resident ids for messages: 'a, b' or '(none)'."""
        return ", ".join(sorted(self._resident)) or "(none)"

    def check_new(self, stimulus_id: str) -> None:
        """Refuse a load of a stimulus that is loading (`busy`) or resident (`bad_state`)."""
        if stimulus_id in self._loading:
            raise CoreError(f"load {stimulus_id!r}: it is already loading", code=BUSY)
        if stimulus_id in self._resident:
            raise CoreError(f"load {stimulus_id!r}: it is already loaded; unload it first to reload", code=BAD_STATE)

    def begin(self, stimulus_id: str) -> None:
        """A load of it is in progress (after `check_new`)."""
        self._loading.add(stimulus_id)

    def finish(self, info: StimulusInfo) -> StimulusLoaded:
        """The decoder and the GPU upload are done: the stimulus is resident."""
        if info.stimulus_id not in self._loading:
            raise CoreError(f"finish_load {info.stimulus_id!r}: no load of it is in progress", code=BAD_STATE)
        self._loading.discard(info.stimulus_id)
        self._resident[info.stimulus_id] = info
        return StimulusLoaded(stimulus_id=info.stimulus_id, frame_count=info.frame_count, fps=info.fps)

    def fail(self, stimulus_id: str) -> None:
        """A load failed; what was resident before is untouched."""
        if stimulus_id not in self._loading:
            raise CoreError(f"fail_load {stimulus_id!r}: no load of it is in progress", code=BAD_STATE)
        self._loading.discard(stimulus_id)

    def remove(self, stimulus_id: str) -> None:
        """Forget a resident stimulus."""
        del self._resident[stimulus_id]
