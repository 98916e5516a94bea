"""protocol.util.command_line: the shared option validators and the output rule."""

from __future__ import annotations

import argparse
import json
from fractions import Fraction

import pytest

from protocol.stimulus import parse_aspect_text
from protocol.util.command_line import (
    aspect_option,
    frame_list,
    non_negative_int,
    number_in,
    positive_int,
    print_result,
    size_px,
)

aspect = aspect_option(parse_aspect_text)  # as the commands take --aspect


@pytest.mark.parametrize(
    ("parse", "text", "value"),
    [
        (positive_int, "3", 3),
        (non_negative_int, "0", 0),
        (number_in(0.1, 600.0, "seconds"), "2.5", 2.5),
        (size_px(), "768x288", (768, 288)),
        (size_px(), "1024X768", (1024, 768)),
        (aspect, "16:9", Fraction(16, 9)),
        (aspect, "4/3", Fraction(4, 3)),
        (frame_list(64), "12,3,3", (3, 12)),
    ],
)
def test_values_are_read(parse: object, text: str, value: object) -> None:
    assert parse(text) == value  # type: ignore[operator]


@pytest.mark.parametrize(
    ("parse", "text", "message"),
    [
        (positive_int, "0", "'0': expected a whole number >= 1"),
        (positive_int, "-2", "expected a whole number >= 1"),
        (non_negative_int, "x", "'x': expected a whole number >= 0"),
        (number_in(0.1, 600.0, "seconds"), "nan", "'nan': expected seconds from 0.1 to 600"),
        (number_in(0.1, 600.0, "seconds"), "601", "expected seconds from 0.1 to 600"),
        (size_px((640, 480), (8192, 8192)), "320x240", "size '320x240': expected WIDTHxHEIGHT in pixels, 640x480 to"),
        (size_px(), "big", "size 'big': expected WIDTHxHEIGHT in pixels"),
        (aspect, "wide", "aspect 'wide': expected W:H or W/H"),
        (aspect, "20:1", "from 1:10 to 10:1"),
        (frame_list(2), "1,2,3", "up to 2 of them"),
    ],
)
def test_bad_values_say_what_is_allowed(parse: object, text: str, message: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match=message.replace("(", r"\(")):
        parse(text)  # type: ignore[operator]


def test_the_result_is_text_by_default_and_one_json_line_with_json(capsys: pytest.CaptureFixture[str]) -> None:
    result = {"id": "grasp", "frames": 25, "eye_size": [768, 288]}
    print_result(argparse.Namespace(json=False), result)
    assert capsys.readouterr().out == "id: grasp\nframes: 25\neye_size: [768, 288]\n"
    print_result(argparse.Namespace(json=False), result, ["wrote grasp", "25 frames"])
    assert capsys.readouterr().out == "wrote grasp\n25 frames\n"
    print_result(argparse.Namespace(json=True), result, "wrote grasp")
    out = capsys.readouterr().out
    assert out.count("\n") == 1 and json.loads(out) == result
