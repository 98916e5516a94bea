"""Kochanek-Bartels tension, continuity and bias per key: interpolation, the track's key operations,
the JSON format (a number or one per key) and its refusals, and the library's edits that keep them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from authoring.animation.interpolate import interpolate, key_tangents
from authoring.animation.io import animation_to_json, load_animation, save_animation
from authoring.animation.retarget import retarget
from authoring.animation.tracks import TCB, Animation, Track
from authoring.animation.warp import scale_time
from authoring.errors import AnimationError
from authoring.model.library import load_model

TIMES = np.array([0.0, 0.4, 1.0, 1.3, 2.0])
VALUES = np.array([0.0, 0.8, -0.3, 0.5, 0.1])  # distinct: a key is known by its value


def _track(seed: int = 0, keys: int = 5) -> Track:
    """A kochanek-bartels track whose keys each have their own tension, continuity and bias."""
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(0.1, 0.5, keys))
    return Track(times_s=times, values_rad=rng.permutation(np.linspace(-1, 1, keys)), interpolation="kochanek-bartels",
                 tension=rng.uniform(-1, 1, keys), continuity=rng.uniform(-1, 1, keys), bias=rng.uniform(-1, 1, keys))  # fmt: skip


def _by_value(track: Track) -> dict[float, tuple[float, float, float]]:
    """Each key's tension, continuity and bias, by its value."""
    return {float(v): track.key_tcb(i) for i, v in enumerate(track.values_rad)}


def test_per_key_values_that_all_agree_interpolate_as_one_number() -> None:
    t = np.linspace(-0.2, 2.2, 97)
    for tension, continuity, bias in [(0.0, 0.0, 0.0), (0.3, -0.6, 0.9), (-1.0, 1.0, -0.25)]:
        one = interpolate(TIMES, VALUES, t, "kochanek-bartels", tension=tension, continuity=continuity, bias=bias)
        each = interpolate(TIMES, VALUES, t, "kochanek-bartels", tension=np.full(5, tension),
                           continuity=[continuity] * 5, bias=np.full(5, bias))  # fmt: skip
        np.testing.assert_array_equal(one, each)
    track = Track(times_s=TIMES, values_rad=VALUES, interpolation="kochanek-bartels", tension=[0.4] * 5)
    assert track.tension == 0.4 and isinstance(track.tension, float)  # kept as one number


def test_a_hermite_value_with_keys_of_their_own_parameters_is_the_hand_computed_one() -> None:
    # keys (0, 0), (1, 1), (3, 0): slopes 1 then -0.5; at t = 0.5 (s = 0.5, h = 1) the Hermite basis
    # is 0.5 v0 + 0.125 out0 + 0.5 v1 - 0.125 in1.
    # key 0 (an end: both slopes 1), t = 0.9: out0 = 0.5 * 0.1 * (1 + 1) * 1 = 0.1
    # key 1, t = 0.5, c = -0.4, b = 0.2: in1 = 0.25 * (1.2 * 1.4 * 1 + 0.8 * 0.6 * -0.5) = 0.36
    # key 2's tension (-0.7) does not reach the first interval.
    kw = {"tension": [0.9, 0.5, -0.7], "continuity": [0.0, -0.4, 0.0], "bias": [0.0, 0.2, 0.0]}
    at = interpolate([0.0, 1.0, 3.0], [0.0, 1.0, 0.0], [0.5], "kochanek-bartels", **kw)  # type: ignore[arg-type]
    assert at[0, 0] == pytest.approx(0.0125 + 0.5 - 0.045, abs=1e-12)
    inc, out = key_tangents([0.0, 1.0, 3.0], [0.0, 1.0, 0.0], "kochanek-bartels", **kw)  # type: ignore[arg-type]
    assert (out[0], inc[1]) == pytest.approx((0.1, 0.36), abs=1e-12)
    # the same key 1 under one number for every key: key 0's tension 0.5 too, a different curve
    one = interpolate(
        [0.0, 1.0, 3.0], [0.0, 1.0, 0.0], [0.5], "kochanek-bartels", tension=0.5, continuity=-0.4, bias=0.2
    )
    assert abs(one[0, 0] - at[0, 0]) > 1e-3


def test_parameters_of_another_length_or_out_of_range_are_refused() -> None:
    with pytest.raises(AnimationError, match="tension: 4 values for 5 keys"):
        Track(times_s=TIMES, values_rad=VALUES, tension=[0.0] * 4)
    with pytest.raises(AnimationError, match=r"bias = 1.5 at key 2: expected a value in \[-1, 1\]"):
        Track(times_s=TIMES, values_rad=VALUES, bias=[0.0, 0.0, 1.5, 0.0, 0.0])
    with pytest.raises(AnimationError, match="continuity = nan"):
        interpolate(TIMES, VALUES, [0.5], "catmull-rom", continuity=[0.0, np.nan, 0.0, 0.0, 0.0])


def test_with_key_keeps_each_keys_parameters_and_gives_a_new_key_its_neighbours_mean() -> None:
    track = _track(1)
    before = _by_value(track)
    replaced = track.with_key(float(track.times_s[2]), 5.0)  # a new value, the replaced key's parameters
    assert replaced.key_tcb(2) == before[float(track.values_rad[2])]
    assert {v: p for v, p in _by_value(replaced).items() if v != 5.0} == {
        v: p for v, p in before.items() if v != float(track.values_rad[2])
    }
    middle = float(track.times_s[1] + track.times_s[2]) / 2
    added = track.with_key(middle, 7.0)
    assert added.key_tcb(2) == pytest.approx(tuple((np.array(track.key_tcb(1)) + track.key_tcb(2)) / 2))
    assert added.with_key(99.0, 8.0).key_tcb(6) == added.key_tcb(5)  # past the end: the last key's
    given = track.with_key(middle, 7.0, (0.1, 0.2, 0.3))
    assert given.key_tcb(2) == pytest.approx((0.1, 0.2, 0.3)) and _by_value(given) == {**before, 7.0: given.key_tcb(2)}
    uniform = Track(times_s=TIMES, values_rad=VALUES, tension=0.5, bias=-0.2)
    assert (uniform.with_key(0.2, 1.0).tension, uniform.with_key(0.2, 1.0).bias) == (0.5, -0.2)  # still one number


@pytest.mark.parametrize("seed", range(6))
def test_take_and_retimed_move_the_parameters_with_their_keys(seed: int) -> None:
    track, rng = _track(seed, keys=6), np.random.default_rng(100 + seed)
    before = _by_value(track)
    kept = track.take(rng.permutation(6)[:3])
    assert _by_value(kept) == {v: before[v] for v in map(float, kept.values_rad)}
    retimed = track.retimed(rng.permutation(6) * 0.3)  # shuffled in time
    assert _by_value(retimed) == before and np.all(np.diff(retimed.times_s) > 0)
    with pytest.raises(AnimationError, match="3 new key times for 6 keys"):
        track.retimed([0.0, 1.0, 2.0])


def _animation(track: Track) -> Animation:
    return Animation(model="hand-right", fps=50.0, frame_count=200, dofs={"r_index_flexion1": track})


def test_per_key_parameters_round_trip_through_json_and_one_number_stays_one(tmp_path: Path) -> None:
    track = _track(2)
    path = tmp_path / "a.json"
    save_animation(_animation(track), path)
    raw = json.loads(path.read_text())["dofs"]["r_index_flexion1"]
    assert all(isinstance(raw[n], list) and len(raw[n]) == 5 for n in TCB)
    back = load_animation(path).dofs["r_index_flexion1"]
    for name in TCB:
        np.testing.assert_array_equal(back.per_key(name), track.per_key(name))
    np.testing.assert_array_equal(back.sample(np.linspace(0, 3, 50)), track.sample(np.linspace(0, 3, 50)))
    # a file of one number a track reads and writes back byte for byte
    uniform = _animation(Track(times_s=TIMES, values_rad=VALUES, interpolation="kochanek-bartels", tension=0.5))
    save_animation(uniform, path)
    text = path.read_text()
    assert json.loads(text)["dofs"]["r_index_flexion1"]["tension"] == 0.5
    save_animation(load_animation(path), tmp_path / "b.json")
    assert (tmp_path / "b.json").read_text() == text
    mixed = track.take([0, 1])
    mixed = Track(times_s=mixed.times_s, values_rad=mixed.values_rad, tension=[0.2, 0.2], bias=[0.1, -0.1])
    out = animation_to_json(_animation(mixed))["dofs"]["r_index_flexion1"]
    assert (out["tension"], out["bias"]) == (0.2, [0.1, -0.1])  # a number where the keys agree


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ([0.0, 0.5], "tension: 2 values for 5 keys: expected one number, or one per key"),
        (
            [0.0, 0.5, "x", 0.0, 0.0],
            r"tension = \[0.0, 0.5, 'x', 0.0, 0.0\]: expected a number in \[-1, 1\], or a list",
        ),
        ([0.0, 0.5, 1.5, 0.0, 0.0], r"tension = 1.5 at key 2: expected a value in \[-1, 1\]"),
        (-2.0, r"tension = -2.0: expected a value in \[-1, 1\]"),
        ("0.5", "tension = '0.5': expected a finite number"),
    ],
)
def test_a_bad_parameter_in_a_file_is_refused_naming_the_file_the_dof_and_the_rule(
    tmp_path: Path, value: object, message: str
) -> None:
    data = animation_to_json(_animation(Track(times_s=TIMES, values_rad=VALUES)))
    data["dofs"]["r_index_flexion1"]["tension"] = value
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(AnimationError, match=f"animation 'bad.json' dof 'r_index_flexion1': .*{message}") as info:
        load_animation(path)
    assert "\n" not in str(info.value)


def test_time_scaling_and_retargeting_keep_each_keys_parameters() -> None:
    track = _track(3)
    scaled, _ = scale_time(_animation(track), 2.0)
    assert _by_value(scaled.dofs["r_index_flexion1"]) == _by_value(track)
    # values far past the joint's limits: retargeting clamps them, and each key keeps its parameters
    moved, report = retarget(
        _animation(track), load_model("hand-left"), rename={"r_index_flexion1": "l_index_flexion1"}
    )
    left = moved.dofs["l_index_flexion1"]
    assert report.clamped and not np.array_equal(left.values_rad, track.values_rad)
    for name in TCB:
        np.testing.assert_array_equal(left.per_key(name), track.per_key(name))
