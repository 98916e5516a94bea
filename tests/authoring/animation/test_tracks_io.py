"""Tracks, keys, the frame timeline, sampling for a model, and the JSON format."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from authoring.animation.io import animation_to_json, load_animation, save_animation
from authoring.animation.tracks import Animation, RootTrack, Track
from authoring.errors import AnimationError
from authoring.model.library import load_model


def sample_animation() -> Animation:
    hand = load_model("hand-right")
    anim = Animation(model="hand-right", fps=50.0, frame_count=11)
    q = hand.dofs.rest()
    anim = anim.with_key(hand, 0.0, q, root=([0, 0, 0.5], [1, 0, 0, 0]))
    q2 = q.copy()
    q2[hand.dofs.index("r_index_flexion1")] = 1.2
    anim = anim.with_key(hand, 0.3, q2, root=([0.02, 0, 0.5], [0.96, 0.28, 0, 0]), interpolation="linear")
    return anim.with_key(hand, 0.5, q, root=([0.04, 0, 0.5], [1, 0, 0, 0]))


def test_keys_build_tracks_and_grow_the_timeline() -> None:
    anim = sample_animation()
    hand = load_model("hand-right")
    assert anim.frame_count == 26 and anim.duration_s == pytest.approx(0.5)
    track = anim.dofs["r_index_flexion1"]
    np.testing.assert_allclose(track.times_s, [0.0, 0.3, 0.5])
    assert track.interpolation == "catmull-rom"  # set when the track was made, kept by later keys
    assert anim.root is not None and len(anim.root.times_s) == 3
    replaced = anim.with_key(hand, 0.3, hand.dofs.rest())
    assert len(replaced.dofs["r_index_flexion1"].times_s) == 3
    assert replaced.dofs["r_index_flexion1"].values_rad[1] == pytest.approx(
        hand.dofs.rest()[hand.dofs.index("r_index_flexion1")]
    )


def test_sampling_for_a_model_uses_rest_and_clamps_to_limits() -> None:
    hand = load_model("hand-right")
    j = hand.dofs.index("r_index_flexion2")
    anim = Animation(
        model="x", fps=10.0, frame_count=11,
        dofs={"r_index_flexion2": Track(times_s=np.array([0.0, 1.0]), values_rad=np.array([-0.5, 3.0]), interpolation="linear")},
    )  # fmt: skip
    poses = anim.frames(hand)
    assert poses.dofs_rad.shape == (11, len(hand.dofs))
    assert poses.dofs_rad[0, j] == 0.0 and poses.dofs_rad[-1, j] == pytest.approx(hand.dofs.dofs[j].max_rad)
    other = hand.dofs.index("r_thumb_flexion2")
    np.testing.assert_allclose(poses.dofs_rad[:, other], hand.dofs.dofs[other].rest_rad)
    np.testing.assert_allclose(poses.quaternions_wxyz, np.tile([1.0, 0, 0, 0], (11, 1)))  # no root track: identity
    np.testing.assert_allclose(anim.frame_times(), np.arange(11) / 10)
    np.testing.assert_allclose(anim.frame_times(fps=25.0), np.arange(26) / 25)


def test_json_round_trip_keeps_everything(tmp_path: Path) -> None:
    anim = sample_animation()
    path = tmp_path / "a.json"
    save_animation(anim, path)
    back = load_animation(path)
    assert animation_to_json(back) == animation_to_json(anim)
    hand = load_model("hand-right")
    np.testing.assert_array_equal(back.frames(hand).dofs_rad, anim.frames(hand).dofs_rad)
    assert not list(tmp_path.glob("*.tmp"))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.update(schema_version=2), "schema_version 2 .* expected 1"),
        (lambda d: d.update(extra=1), "unknown key 'extra'"),
        (lambda d: d.update(frame_count=2.5), "frame_count = 2.5: expected an integer"),
        (
            lambda d: d["dofs"]["r_index_flexion1"].update(times_s=[0.0, 0.5, 0.3]),
            "dof 'r_index_flexion1'.*must increase strictly",
        ),
        (
            lambda d: d["dofs"]["r_index_flexion1"].update(interpolation="bezier"),
            "interpolation 'bezier': expected one of",
        ),
        (lambda d: d["dofs"]["r_index_flexion1"].update(values_rad=[0.0]), "expected 3 finite values"),
        (lambda d: d["root"].update(quaternion_wxyz=[[0, 0, 0, 0]] * 3), "a quaternion is zero"),
        (lambda d: d.update(fps=0), "fps = 0.0: expected a frame rate > 0 and <= 1000"),
    ],
)
def test_bad_files_are_refused_naming_the_track(tmp_path: Path, edit, message: str) -> None:  # type: ignore[no-untyped-def]
    data = animation_to_json(sample_animation())
    edit(data)
    path = tmp_path / "a.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(AnimationError, match=message):
        load_animation(path)


def test_tracks_refuse_bad_keys() -> None:
    with pytest.raises(AnimationError, match="key times must be a non-empty list"):
        Track(times_s=np.array([]), values_rad=np.array([]))
    with pytest.raises(AnimationError, match="root position interpolation 'cubic'"):
        RootTrack(
            times_s=np.array([0.0]),
            positions_m=np.zeros((1, 3)),
            quaternions_wxyz=np.array([[1.0, 0, 0, 0]]),
            position_interpolation="cubic",
        )  # type: ignore[arg-type]
    with pytest.raises(AnimationError, match="frame_count = 0: expected an integer >= 1"):
        Animation(model="x", fps=50.0, frame_count=0)
    with pytest.raises(AnimationError, match="key time -1.0 s: expected a finite time >= 0"):
        sample_animation().with_key(load_model("hand-right"), -1.0, load_model("hand-right").dofs.rest())
