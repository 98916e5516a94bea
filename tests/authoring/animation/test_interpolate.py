"""Interpolation passes through keys, holds outside them, and each method has its shape."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from authoring.animation.interpolate import INTERPOLATIONS, interpolate, interpolate_quaternions, key_tangents, slerp
from authoring.errors import AnimationError
from authoring.model.rotations import normalize_quaternion, quaternion_from_axis_angle

keys = st.lists(st.floats(0.01, 2.0), min_size=2, max_size=8).map(lambda gaps: np.cumsum(gaps))


@given(times=keys, seed=st.integers(0, 1000))
def test_every_method_passes_through_its_keys(times: np.ndarray, seed: int) -> None:
    values = np.random.default_rng(seed).normal(size=(len(times), 3))
    for kind in INTERPOLATIONS:
        np.testing.assert_allclose(interpolate(times, values, times, kind), values, atol=1e-12)
    np.testing.assert_allclose(
        interpolate(times, values, times, "kochanek-bartels", tension=0.3, bias=-0.5), values, atol=1e-12
    )


def test_outside_the_keys_values_hold() -> None:
    t, v = np.array([1.0, 2.0, 4.0]), np.array([3.0, -1.0, 2.0])
    for kind in INTERPOLATIONS:
        np.testing.assert_allclose(interpolate(t, v, [0.0, 0.5, 5.0, 9.0], kind)[:, 0], [3.0, 3.0, 2.0, 2.0])


def test_step_linear_and_catmull_rom_shapes() -> None:
    t, v = np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.0, 1.0, 4.0, 9.0])
    assert interpolate(t, v, [1.5], "step")[0, 0] == 1.0
    assert interpolate(t, v, [1.5], "linear")[0, 0] == 2.5
    # uniform Catmull-Rom on the segment 1..2: 0.5 (2 p1 + (p2 - p0) s + (2 p0 - 5 p1 + 4 p2 - p3) s^2 + (-p0 + 3 p1 - 3 p2 + p3) s^3)
    s, (p0, p1, p2, p3) = 0.5, v
    expected = 0.5 * (
        2 * p1 + (p2 - p0) * s + (2 * p0 - 5 * p1 + 4 * p2 - p3) * s**2 + (-p0 + 3 * p1 - 3 * p2 + p3) * s**3
    )
    assert interpolate(t, v, [1.5], "catmull-rom")[0, 0] == pytest.approx(expected)


def test_kochanek_bartels_parameters() -> None:
    t, v = np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0, 0.0])
    tight = interpolate(t, v, [0.5], "kochanek-bartels", tension=1.0)[0, 0]
    assert tight == pytest.approx(0.5)  # zero tangents: a smoothstep between the keys
    assert interpolate(t, v, [0.5], "kochanek-bartels")[0, 0] == pytest.approx(
        interpolate(t, v, [0.5], "catmull-rom")[0, 0]
    )
    late = interpolate(t, v, [1.25], "kochanek-bartels", bias=1.0)[0, 0]
    early = interpolate(t, v, [1.25], "kochanek-bartels", bias=-1.0)[0, 0]
    assert late > early  # bias +1 carries the rising slope through the peak


def test_refusals_name_the_problem() -> None:
    with pytest.raises(AnimationError, match="key 2 at 1.0 s follows 1.0 s"):
        interpolate([0.0, 1.0, 1.0], [0, 1, 2], [0.5])
    with pytest.raises(
        AnimationError, match="interpolation 'cubic': expected one of step, linear, catmull-rom, kochanek-bartels"
    ):
        interpolate([0.0, 1.0], [0, 1], [0.5], "cubic")  # type: ignore[arg-type]
    with pytest.raises(AnimationError, match=r"tension = 2.0: expected a value in \[-1, 1\]"):
        interpolate([0.0, 1.0], [0, 1], [0.5], "kochanek-bartels", tension=2.0)


def random_quaternions(n: int, seed: int) -> np.ndarray:
    return normalize_quaternion(np.random.default_rng(seed).normal(size=(n, 4)))


@pytest.mark.parametrize("kind", ["step", "slerp", "squad"])
def test_orientations_pass_through_keys_and_stay_unit(kind: str) -> None:
    t = np.array([0.0, 0.4, 1.0, 1.3, 2.0])
    q = random_quaternions(5, 2)
    out = interpolate_quaternions(t, q, t, kind)  # type: ignore[arg-type]
    dots = np.abs(np.sum(out * q, axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-12)  # the same rotation (q and -q are one rotation)
    dense = interpolate_quaternions(t, q, np.linspace(-0.5, 2.5, 301), kind)  # type: ignore[arg-type]
    np.testing.assert_allclose(np.linalg.norm(dense, axis=1), 1.0, atol=1e-12)


def test_slerp_turns_at_constant_speed_along_the_short_way() -> None:
    a = quaternion_from_axis_angle([0, 0, 1], 0.0)[None]
    b = -quaternion_from_axis_angle([0, 0, 1], 1.2)[None]  # the same rotation written in the far hemisphere
    mid = slerp(a, b, np.array([0.25]))
    np.testing.assert_allclose(np.abs(mid), np.abs(quaternion_from_axis_angle([0, 0, 1], 0.3)[None]), atol=1e-12)


def test_squad_is_smooth_at_interior_keys_where_slerp_is_not() -> None:
    t = np.array([0.0, 1.0, 2.0])
    q = np.array([quaternion_from_axis_angle([0, 0, 1], a) for a in (0.0, 0.8, 0.4)])
    h = 1e-5

    def velocity_jump(kind: str) -> float:
        s = interpolate_quaternions(t, q, [1 - 2 * h, 1 - h, 1 + h, 1 + 2 * h], kind)  # type: ignore[arg-type]
        return float(np.linalg.norm((s[1] - s[0]) / h - (s[3] - s[2]) / h))

    assert velocity_jump("squad") < 1e-2 * velocity_jump("slerp")


@pytest.mark.parametrize("kind", INTERPOLATIONS)
def test_key_tangents_are_the_drawn_curves_slopes_arriving_at_and_leaving_each_key(kind: str) -> None:
    t, v = np.array([0.0, 0.3, 1.0, 1.2]), np.array([0.0, 0.8, -0.4, 0.1])
    params = {"tension": 0.2, "continuity": -0.4, "bias": 0.3}
    inc, out = key_tangents(t, v, kind, **params)  # type: ignore[arg-type]
    h = 1e-6
    after = (interpolate(t, v, t[:-1] + h, kind, **params)[:, 0] - v[:-1]) / h  # type: ignore[arg-type]
    before = (v[1:] - interpolate(t, v, t[1:] - h, kind, **params)[:, 0]) / h  # type: ignore[arg-type]
    np.testing.assert_allclose(out[:-1], 0.0 if kind == "step" else after, atol=1e-4)
    np.testing.assert_allclose(inc[1:], 0.0 if kind == "step" else before, atol=1e-4)
    assert key_tangents([0.5], [1.0], kind)[1].tolist() == [0.0]  # type: ignore[arg-type]  # one key: flat
