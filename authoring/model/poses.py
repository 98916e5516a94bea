"""Named poses of the hand's DOF names (the built-in hands and the gripper share them): rest and fist.

`pose_dofs(model, name)` gives `(D,)` radians in the model's DOF order: `rest` is the DOF table's rest
values; `fist` closes every finger (MCP 90, PIP 100, DIP 65 degrees, the ulnar metacarpals cupped, the
fingers drawn together side by side: MCP pivots -3, 0, 3, 7 degrees index to little) and
lays the thumb across the middle phalanges of the index and middle fingers (CMC adducted 5, MCP 50,
IP 60 degrees: found by IK on the built-in right hand, its pulp 17 mm out from their midpoint). Values are clipped to each model's limits; DOFs a model lacks are skipped.
An animation between them: `authoring.animation.pose_animations`.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from authoring.errors import ModelError
from authoring.model.model import Model

__all__ = ["POSE_NAMES", "PoseName", "pose_dofs"]

PoseName = Literal["rest", "fist"]
POSE_NAMES: tuple[PoseName, ...] = ("rest", "fist")
_FINGERS = ("index", "middle", "ring", "pinky")
FIST_DEG: dict[str, float] = {
    **{f"{side}_{f}_flexion1": 90.0 for side in ("r", "l") for f in _FINGERS},
    **{f"{side}_{f}_flexion2": 100.0 for side in ("r", "l") for f in _FINGERS},
    **{f"{side}_{f}_flexion3": 65.0 for side in ("r", "l") for f in _FINGERS},
    **{f"{side}_{f}_pivot1": p for side in ("r", "l") for f, p in zip(_FINGERS, (-3.0, 0.0, 3.0, 7.0), strict=True)},
    **{f"{side}_ring0_flexion": 15.0 for side in ("r", "l")},
    **{f"{side}_pinky0_flexion": 20.0 for side in ("r", "l")},
    **{f"{side}_thumb_flexion1": 3.0 for side in ("r", "l")},
    **{f"{side}_thumb_pivot1": -5.0 for side in ("r", "l")},
    **{f"{side}_thumb_twisting1": -5.0 for side in ("r", "l")},
    **{f"{side}_thumb_flexion2": 50.0 for side in ("r", "l")},
    **{f"{side}_thumb_flexion3": 60.0 for side in ("r", "l")},
}


def pose_dofs(model: Model, name: str) -> NDArray[np.float64]:
    """`(D,)` DOF values (radians) of the named pose for `model` (see the module docstring)."""
    if name not in POSE_NAMES:
        raise ModelError(f"pose {name!r}: expected one of {', '.join(POSE_NAMES)}")
    q = model.dofs.rest()
    if name == "fist":
        for k, dof in enumerate(model.dofs.dofs):
            if dof.name in FIST_DEG:
                q[k] = np.radians(FIST_DEG[dof.name])
    lo, hi = model.dofs.limits()
    return np.clip(q, lo, hi)
