"""The hand fit's record in the project: the plate it fits against, and each fitted frame's residual.

The project's animation section (`authoring.workbench.animation_section`) holds it under ``fit``:

    "fit": {"plate": "plate1", "unsure_px": 2.5,
            "residuals": [{"frame": 12, "residual_px": 1.31}, ...],
            "failed": [{"frame": 17, "error": "frame 17: the fit diverged ..."}]}

``plate`` is the view without the hand, read as the source movie is (an id in the source's catalog,
or else a movie or manifest relative to the project's folder). A frame is *unsure* where its
residual (the silhouettes' RMS, pixels) is over ``unsure_px``, or where the optimiser failed
(``failed``: the line that stopped the fit there). Being part of the project, the record is saved
with it and undo takes a fit's residuals back with its keys.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from authoring.errors import ProjectError
from authoring.tracking.handfit import FitWeights

__all__ = ["DEFAULT_UNSURE_PX", "FitRecord", "record_from_json", "record_to_json"]

DEFAULT_UNSURE_PX = FitWeights().unsure_px
_KEYS = {"plate", "unsure_px", "residuals", "failed"}


@dataclass(frozen=True, slots=True, kw_only=True)
class FitRecord:
    """The plate, the unsure threshold (px), residuals (frame -> px) and failures (frame -> message)."""

    plate: str | None = None
    unsure_px: float = DEFAULT_UNSURE_PX
    residuals: Mapping[int, float] = field(default_factory=dict)
    failed: Mapping[int, str] = field(default_factory=dict)

    def unsure(self) -> tuple[int, ...]:
        """The frames where the fit is unsure: its residual over `unsure_px`, or the optimiser failed."""
        over = {f for f, r in self.residuals.items() if r > self.unsure_px}
        return tuple(sorted(over | set(self.failed)))

    def with_frames(
        self, frames: Collection[int], residuals: Mapping[int, float], failed: Mapping[int, str]
    ) -> FitRecord:
        """The entries of `frames` replaced by these (a frame of `frames` in neither is left out)."""
        kept = {f: r for f, r in self.residuals.items() if f not in frames}
        gone = {f: e for f, e in self.failed.items() if f not in frames}
        return replace(self, residuals=dict(sorted({**kept, **residuals}.items())),
                       failed=dict(sorted({**gone, **failed}.items())))  # fmt: skip


def _need(ok: bool, where: str, message: str) -> None:
    if not ok:
        raise ProjectError(f"{where} animation fit: {message}")


def _frame(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def record_from_json(obj: Any, where: str = "project") -> FitRecord:
    """A `FitRecord` from its JSON object; ProjectError naming the key that is wrong."""
    _need(isinstance(obj, dict), where, f"expected an object, got {type(obj).__name__}")
    unknown = sorted(set(obj) - _KEYS)
    _need(not unknown, where, f"unknown key {unknown[0]!r}: expected {', '.join(sorted(_KEYS))}" if unknown else "")
    plate = obj.get("plate")
    _need(plate is None or (isinstance(plate, str) and bool(plate)), where, f"plate = {plate!r}: expected a movie")
    unsure = obj.get("unsure_px", DEFAULT_UNSURE_PX)
    _need(isinstance(unsure, (int, float)) and not isinstance(unsure, bool) and math.isfinite(unsure) and unsure > 0,
          where, f"unsure_px = {unsure!r}: expected a number of pixels > 0")  # fmt: skip
    residuals: dict[int, float] = {}
    entries = obj.get("residuals", [])
    _need(isinstance(entries, list), where, "residuals: expected a list of {'frame': F, 'residual_px': R}")
    for i, e in enumerate(entries):
        ok = isinstance(e, dict) and set(e) == {"frame", "residual_px"} and _frame(e["frame"])
        value = e.get("residual_px") if isinstance(e, dict) else None
        ok = (
            ok
            and isinstance(value, (int, float))
            and not isinstance(value, bool)
            and math.isfinite(value)
            and value >= 0
        )
        _need(ok, where, f"residuals[{i}] = {e!r}: expected {{'frame': F >= 0, 'residual_px': R >= 0}}")
        residuals[e["frame"]] = float(e["residual_px"])
    failed: dict[int, str] = {}
    entries = obj.get("failed", [])
    _need(isinstance(entries, list), where, "failed: expected a list of {'frame': F, 'error': MESSAGE}")
    for i, e in enumerate(entries):
        ok = isinstance(e, dict) and set(e) == {"frame", "error"} and _frame(e["frame"]) and isinstance(e["error"], str)
        _need(ok, where, f"failed[{i}] = {e!r}: expected {{'frame': F >= 0, 'error': MESSAGE}}")
        failed[e["frame"]] = e["error"]
    return FitRecord(plate=plate, unsure_px=float(unsure), residuals=residuals, failed=failed)


def record_to_json(record: FitRecord) -> dict[str, Any]:
    """The record's JSON object (frames in order)."""
    out: dict[str, Any] = {} if record.plate is None else {"plate": record.plate}
    out["unsure_px"] = record.unsure_px
    out["residuals"] = [{"frame": f, "residual_px": round(r, 4)} for f, r in sorted(record.residuals.items())]
    out["failed"] = [{"frame": f, "error": e} for f, e in sorted(record.failed.items())]
    return out
