"""Marks and mark sets: one mark per (feature, frame, eye), and every refusal."""

from __future__ import annotations

import pytest

from authoring.errors import TrackingError
from authoring.tracking.marks import Mark, MarkSet, check_feature_name


def _mark(frame: int, eye: str = "left", feature: str = "index_tip", uv: tuple[float, float] = (1.0, 2.0)) -> Mark:
    return Mark(feature=feature, frame=frame, eye=eye, uv=uv)  # type: ignore[arg-type]


def test_mark_set_sorts_replaces_and_removes() -> None:
    marks = MarkSet(marks=(_mark(5), _mark(2, "right"), _mark(2), _mark(1, feature="thumb_tip")))
    assert [m.key for m in marks.marks] == [
        ("index_tip", 2, "left"),
        ("index_tip", 2, "right"),
        ("index_tip", 5, "left"),
        ("thumb_tip", 1, "left"),
    ]
    assert marks.features() == ("index_tip", "thumb_tip")
    replaced = marks.with_marks([_mark(5, uv=(9.0, 9.0))])
    assert replaced.get("index_tip", 5, "left").uv == (9.0, 9.0)  # type: ignore[union-attr]
    assert len(replaced) == 4
    assert len(marks.without("index_tip", 2)) == 2
    assert len(marks.without("index_tip", 2, "left")) == 3
    assert marks.without("index_tip").features() == ("thumb_tip",)
    assert marks.get("index_tip", 3, "left") is None


def test_two_marks_at_one_key_are_refused() -> None:
    with pytest.raises(TrackingError, match="two marks for feature 'index_tip', frame 5, left eye"):
        MarkSet(marks=(_mark(5), _mark(5, uv=(3.0, 3.0))))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"frame": -1}, "frame = -1: expected an integer >= 0"),
        ({"frame": 1.5}, "frame = 1.5"),
        ({"eye": "middle"}, "eye = 'middle': expected left or right"),
        ({"uv": (1.0, float("nan"))}, "expected two finite numbers"),
        ({"source": "guess"}, "source = 'guess': expected one of manual, lk"),
        ({"feature": "9tip"}, "feature name '9tip'"),
    ],
)
def test_invalid_marks_are_refused(kwargs: dict[str, object], message: str) -> None:
    base: dict[str, object] = {"feature": "index_tip", "frame": 0, "eye": "left", "uv": (1.0, 2.0)}
    with pytest.raises(TrackingError, match=message):
        Mark(**{**base, **kwargs})  # type: ignore[arg-type]


def test_feature_names() -> None:
    assert check_feature_name("l_index3.tip-2") == "l_index3.tip-2"
    with pytest.raises(TrackingError, match="at most 64 characters"):
        check_feature_name("x" * 65)
