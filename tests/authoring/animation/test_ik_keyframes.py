"""Joint keys solved from feature trajectories under the animator's root keys."""

from __future__ import annotations

import numpy as np
import pytest

from authoring.animation.ik_keyframes import solve_keys
from authoring.errors import AnimationError
from authoring.ik.cost import CostParams
from authoring.model.fk import Kinematics
from authoring.model.library import load_model
from authoring.model.rotations import rigid_transform
from tests.authoring.animation.samples import grasp


def trajectories(frames: int = 26) -> tuple[dict[str, np.ndarray], object]:
    hand = load_model("hand-right")
    anim = grasp(frames=frames)
    poses = anim.frames(hand)
    tips = Kinematics(hand).tips(poses.dofs_rad, rigid_transform(poses.positions_m, poses.quaternions_wxyz))
    names = {"thumb": "r_thumb_distal_tip", "index": "r_index_distal_tip", "middle": "r_middle_distal_tip"}
    features = {f: tips[:, hand.tips.index(t)] for f, t in names.items()}
    return features, anim


def test_keys_at_chosen_frames_bring_the_tips_onto_the_features() -> None:
    hand = load_model("hand-right")
    features, anim = trajectories()
    mapping = {"thumb": "r_thumb_distal_tip", "index": "r_index_distal_tip", "middle": "r_middle_distal_tip"}
    out, keyed = solve_keys(
        hand, features, mapping, fps=50.0, frames=[0, 10, 25], root=anim.root, params=CostParams(prior_weight=0.0)
    )  # type: ignore[attr-defined]
    assert [k.frame for k in keyed] == [0, 10, 25]
    assert out.frame_count == 26 and out.root is anim.root  # type: ignore[attr-defined]
    np.testing.assert_allclose(out.dofs["r_index_flexion1"].times_s, [0.0, 0.2, 0.5])
    poses = out.sample(hand, [0.0, 0.2, 0.5])
    tips = Kinematics(hand).tips(poses.dofs_rad, rigid_transform(poses.positions_m, poses.quaternions_wxyz))
    # Within 0.1 mm, not exactly: warm-started from frame 10's fist, frame 25's solve settles where the
    # joint-limit barrier (on even without the prior) balances the last 0.09 mm of the index tip's miss.
    # (The tips sit on the pulp, 5-7 mm off the bone axis.)
    for i, f in enumerate((0, 10, 25)):
        for feature, tip in mapping.items():
            assert np.linalg.norm(tips[i, hand.tips.index(tip)] - features[feature][f]) < 1e-4


def test_untracked_frames_use_the_features_that_are_there() -> None:
    hand = load_model("hand-right")
    features, anim = trajectories()
    features["thumb"][5] = np.nan
    _, keyed = solve_keys(
        hand,
        features,
        {"thumb": "r_thumb_distal_tip", "index": "r_index_distal_tip"},
        fps=50.0,
        frames=[5],
        root=anim.root,
    )  # type: ignore[attr-defined]
    assert keyed[0].goals == ("r_index_distal_tip",)


@pytest.mark.parametrize(
    ("mapping", "frames", "message"),
    [
        ({"ring": "r_ring_distal_tip"}, [0], "feature 'ring' has no trajectory"),
        ({"index": "r_elbow"}, [0], "maps to 'r_elbow', not a tip"),
        ({}, [0], "no feature -> tip mapping"),
        ({"index": "r_index_distal_tip"}, [40], r"frames 40..40 outside the trajectories' 0..25"),
    ],
)
def test_bad_requests_are_refused(mapping: dict[str, str], frames: list[int], message: str) -> None:
    features, _ = trajectories()
    with pytest.raises(AnimationError, match=message):
        solve_keys(load_model("hand-right"), features, mapping, fps=50.0, frames=frames)


def test_a_frame_with_nothing_tracked_is_refused() -> None:
    features, _ = trajectories()
    features["index"][3] = np.nan
    with pytest.raises(AnimationError, match="frame 3 has no tracked feature"):
        solve_keys(load_model("hand-right"), features, {"index": "r_index_distal_tip"}, fps=50.0, frames=[3])
