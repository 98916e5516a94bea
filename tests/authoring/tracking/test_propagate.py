"""Lucas-Kanade propagation on a synthetic moving pattern, with its forward-backward and epipolar checks."""

from __future__ import annotations

import numpy as np
import pytest

from authoring.errors import TrackingError
from authoring.tracking.lk import track_points
from authoring.tracking.propagate import PropagationOptions, propagate_mark
from tests.authoring.tracking.movie import SyntheticMovie


def _start(movie: SyntheticMovie, frame: int = 0) -> dict[str, tuple[float, float]]:
    return {eye: tuple(movie.true_uv(frame, eye)) for eye in ("left", "right")}  # type: ignore[misc]


def test_lk_follows_a_translating_pattern_to_a_tenth_of_a_pixel() -> None:
    movie = SyntheticMovie(n_frames=2)
    start = movie.true_uv(0, "left")
    uv, ok, fb = track_points(movie.gray(0, "left"), movie.gray(1, "left"), start[None])
    assert ok[0] and fb[0] < 0.1
    assert np.linalg.norm(uv[0] - movie.true_uv(1, "left")) < 0.1


def test_propagation_tracks_both_eyes_and_trusts_every_frame() -> None:
    movie = SyntheticMovie(n_frames=12)
    marks = propagate_mark("index_tip", 0, _start(movie), 11, movie, cameras=movie.cameras)  # type: ignore[arg-type]
    assert [(m.frame, m.eye) for m in marks] == [(f, e) for f in range(1, 12) for e in ("left", "right")]
    assert all(m.trusted and m.source == "lk" and m.note == "" for m in marks)
    errors = [np.linalg.norm(np.subtract(m.uv, movie.true_uv(m.frame, m.eye))) for m in marks]
    assert max(errors) < 0.25  # drift over 11 frames


def test_propagation_runs_backwards_in_time() -> None:
    movie = SyntheticMovie(n_frames=8)
    marks = propagate_mark("index_tip", 7, _start(movie, 7), 3, movie, cameras=movie.cameras)  # type: ignore[arg-type]
    assert sorted({m.frame for m in marks}) == [3, 4, 5, 6]
    assert all(np.linalg.norm(np.subtract(m.uv, movie.true_uv(m.frame, m.eye))) < 0.2 for m in marks)


def test_an_occluded_frame_fails_the_forward_backward_check_and_stops() -> None:
    movie = SyntheticMovie(n_frames=10, occlude=("left", 4))
    marks = propagate_mark("index_tip", 0, _start(movie), 9, movie, cameras=movie.cameras)  # type: ignore[arg-type]
    assert max(m.frame for m in marks) == 4
    flagged = [m for m in marks if not m.trusted]
    assert {(m.frame, m.eye) for m in flagged} == {(4, "left"), (4, "right")}
    left_note = next(m.note for m in flagged if m.eye == "left")
    assert "forward-backward error" in left_note or "optical flow lost the point" in left_note
    assert next(m.note for m in flagged if m.eye == "right").startswith("other eye untrusted: ")
    assert all(m.trusted for m in marks if m.frame < 4)


def test_a_right_track_off_the_epipolar_line_is_flagged() -> None:
    # From frame 5 the right image moves 4 px more vertically: LK follows the image faithfully (the
    # forward-backward check passes) but left and right are no longer the same 3D point.
    movie = SyntheticMovie(n_frames=10, jumps={("right", 5): (0.0, 4.0)})
    marks = propagate_mark("index_tip", 0, _start(movie), 9, movie, cameras=movie.cameras)  # type: ignore[arg-type]
    flagged = [m for m in marks if not m.trusted]
    assert {m.frame for m in flagged} == {5}
    assert "epipolar distance" in flagged[0].note and "> 2 px" in flagged[0].note
    without_cameras = propagate_mark("index_tip", 0, _start(movie), 9, movie)  # type: ignore[arg-type]
    assert all(m.trusted for m in without_cameras)  # nothing to check against: only the FB test runs


def test_keep_going_flags_and_continues() -> None:
    movie = SyntheticMovie(n_frames=8, jumps={("right", 3): (0.0, 4.0)})
    marks = propagate_mark(
        "index_tip",
        0,
        _start(movie),
        7,
        movie,
        cameras=movie.cameras,  # type: ignore[arg-type]
        options=PropagationOptions(stop_at_untrusted=False),
    )
    assert max(m.frame for m in marks) == 7
    assert {m.frame for m in marks if not m.trusted} == {3, 4, 5, 6, 7}


def _fake_tracker(result_uv: tuple[float, float], ok: bool, fb: float):  # type: ignore[no-untyped-def]
    def tracker(prev, nxt, uv):  # type: ignore[no-untyped-def]
        return np.array([result_uv]), np.array([ok]), np.array([fb])

    return tracker


@pytest.mark.parametrize(
    ("result", "ok", "fb", "note"),
    [
        ((100.0, 100.0), False, np.inf, "optical flow lost the point"),
        ((2000.0, 100.0), True, 0.0, "tracked point [2000.0, 100.0] left the image"),
        ((100.0, 100.0), True, 3.5, "forward-backward error 3.50 px > 1 px"),
    ],
)
def test_each_check_flags_with_its_reason(result: tuple[float, float], ok: bool, fb: float, note: str) -> None:
    movie = SyntheticMovie(n_frames=3)
    marks = propagate_mark(
        "index_tip",
        0,
        {"left": (100.0, 100.0)},
        2,
        movie,  # type: ignore[arg-type]
        tracker=_fake_tracker(result, ok, fb),
    )
    assert len(marks) == 1 and not marks[0].trusted and marks[0].note == note
    assert all(np.isfinite(marks[0].uv))


def test_refusals() -> None:
    movie = SyntheticMovie(n_frames=3)
    with pytest.raises(TrackingError, match="stop frame 9 outside the frames 0..2"):
        propagate_mark("index_tip", 0, {"left": (1.0, 1.0)}, 9, movie)  # type: ignore[arg-type]
    with pytest.raises(TrackingError, match="expected left and/or right"):
        propagate_mark("index_tip", 0, {}, 2, movie)  # type: ignore[arg-type]
    with pytest.raises(TrackingError, match="fb_max_px = 0: expected a positive number of pixels"):
        PropagationOptions(fb_max_px=0)
