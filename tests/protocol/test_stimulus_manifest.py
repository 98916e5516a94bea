"""The `<name>.stim.toml` manifest: round trips, geometry helpers and every refusal with its message."""

from __future__ import annotations

import copy
import os
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest
import tomli_w

from protocol.errors import StimulusFormatError
from protocol.stimulus import (
    Checksums,
    Layout,
    Manifest,
    Media,
    list_image_frames,
    manifest_to_toml,
    read_manifest,
    resolve_media,
    stored_frame_size,
    stream_sources,
    validate_manifest,
    write_manifest,
)

DIGESTS = ("0123456789abcdef", "fedcba9876543210", "00000000ffffffff")


def base() -> dict[str, Any]:
    return {
        "schema_version": 1,
        "id": "grasp-01",
        "layout": "separate",
        "fps": 25,
        "frame_count": 3,
        "eye_size": [768, 288],
        "display_aspect": "4/3",
        "color_matrix": "bt601",
        "color_range": "full",
        "codec": "mjpeg",
        "media": {"file": "grasp-01.mkv"},
        "checksums": {"algorithm": "sha256-planes-v1", "left": list(DIGESTS), "right": list(DIGESTS)},
        "provenance": {"tool": "test", "seed": 7, "speed": 1.5},
    }


def write(tmp_path: Path, data: dict[str, Any], *, media: bool = True) -> Path:
    path = tmp_path / "grasp-01.stim.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    files = data.get("media")
    if media and isinstance(files, dict):
        for key in ("file", "left", "right"):
            name = files.get(key)
            if isinstance(name, str):
                target = tmp_path / name
                if data.get("layout") == "image-folders":
                    target.mkdir(exist_ok=True)
                else:
                    target.write_bytes(b"x")
    return path


def refused(tmp_path: Path, data: dict[str, Any], *parts: str, media: bool = True) -> str:
    path = write(tmp_path, data, media=media)
    with pytest.raises(StimulusFormatError) as info:
        read_manifest(path)
    message = str(info.value)
    assert str(path) in message, message
    for part in parts:
        assert part in message, message
    return message


def test_reads_every_field(tmp_path: Path) -> None:
    manifest = read_manifest(write(tmp_path, base()))
    assert manifest.id == "grasp-01"
    assert manifest.layout == Layout(kind="separate")
    assert manifest.frame_rate == Fraction(25) and manifest.fps == 25.0
    assert manifest.eye_size == (768, 288)
    assert manifest.display_aspect == Fraction(4, 3)
    assert manifest.pixel_aspect == Fraction(1, 2)  # PAL fields: 768x288 shown at 4:3
    assert manifest.roles == ("left", "right")
    assert manifest.checksums == Checksums(algorithm="sha256-planes-v1", streams={"left": DIGESTS, "right": DIGESTS})
    assert manifest.provenance == {"tool": "test", "seed": 7, "speed": 1.5}
    assert manifest.swap_eyes is False


@pytest.mark.parametrize(
    ("written", "exact"),
    [
        (25, Fraction(25)),
        (50, Fraction(50)),
        ("30000/1001", Fraction(30000, 1001)),
        (12.5, Fraction(25, 2)),
        ("24", Fraction(24)),
    ],
)
def test_fps_is_exact(tmp_path: Path, written: object, exact: Fraction) -> None:
    data = base() | {"fps": written}
    assert read_manifest(write(tmp_path, data)).frame_rate == exact


LAYOUT_CASES: list[tuple[Layout, Media, tuple[str, ...], tuple[int, int]]] = [
    (Layout(kind="separate"), Media(file="a.mkv"), ("left", "right"), (64, 48)),
    (Layout(kind="separate"), Media(left="a-left.mkv", right="a-right.mkv"), ("left", "right"), (64, 48)),
    (Layout(kind="side-by-side"), Media(file="a.mkv"), ("frames",), (128, 48)),
    (Layout(kind="top-bottom"), Media(file="a.mkv"), ("frames",), (64, 96)),
    (Layout(kind="row-interleaved", left_rows="odd"), Media(file="a.mkv"), ("frames",), (64, 96)),
    (Layout(kind="frame-sequential", first_eye="right"), Media(file="a.mkv"), ("frames",), (64, 48)),
    (Layout(kind="image-folders"), Media(left="a-left", right="a-right"), ("left", "right"), (64, 48)),
]


@pytest.mark.parametrize(("layout", "media", "roles", "stored"), LAYOUT_CASES, ids=lambda v: str(v))
def test_round_trip_every_layout(
    tmp_path: Path, layout: Layout, media: Media, roles: tuple[str, ...], stored: tuple[int, int]
) -> None:
    frames = 6 if layout.kind == "frame-sequential" else 3
    digests = tuple(f"{i:016x}" for i in range(frames))
    manifest = Manifest(
        id="a",
        media=media,
        layout=layout,
        swap_eyes=True,
        frame_rate=Fraction(30000, 1001),
        frame_count=3,
        eye_size=(64, 48),
        display_aspect=Fraction(16, 9),
        color_matrix="bt709",
        color_range="limited",
        codec="ffv1",
        checksums=Checksums(algorithm="sha256-planes-v1", streams=dict.fromkeys(roles, digests)),
        provenance={"source": "rec-3", "speed_scale": 0.75, "created": "2026-12-13T10:00:00+00:00", "ok": True},
    )
    for _, name in media.items():
        (tmp_path / name).mkdir() if layout.kind == "image-folders" else (tmp_path / name).write_bytes(b"")
    path = tmp_path / "a.stim.toml"
    write_manifest(path, manifest)
    assert read_manifest(path) == manifest
    assert manifest.roles == roles
    assert stored_frame_size(layout, manifest.eye_size) == stored
    assert [s.role for s in stream_sources(tmp_path, layout, media)] == list(roles)
    assert manifest.stream_frames == frames
    assert list(tmp_path.glob(".*")) == []  # the atomic write left no temporary behind


def test_written_text_is_readable(tmp_path: Path) -> None:
    manifest = read_manifest(write(tmp_path, base()))
    text = manifest_to_toml(manifest)
    assert "eye_size = [768, 288]" in text
    assert 'display_aspect = "4/3"' in text
    assert "fps = 25\n" in text


def test_rewrite_keeps_file_mode(tmp_path: Path) -> None:
    path = write(tmp_path, base())
    manifest = read_manifest(path)
    os.chmod(path, 0o640)
    write_manifest(path, manifest)
    assert path.stat().st_mode & 0o777 == 0o640


def test_stream_sources_resolve_against_the_manifest_folder(tmp_path: Path) -> None:
    one = stream_sources(tmp_path, Layout(kind="separate"), Media(file="x.mkv"))
    assert [(s.role, s.path, s.title, s.kind) for s in one] == [
        ("left", tmp_path / "x.mkv", "left", "video"),
        ("right", tmp_path / "x.mkv", "right", "video"),
    ]
    two = stream_sources(tmp_path, Layout(kind="separate"), Media(left="sub/l.mkv", right="/abs/r.mkv"))
    assert [(s.path, s.title) for s in two] == [(tmp_path / "sub/l.mkv", None), (Path("/abs/r.mkv"), None)]
    assert resolve_media(tmp_path, Media(file="m/x.mkv")) == {"file": tmp_path / "m/x.mkv"}


def test_image_frames_in_name_order(tmp_path: Path) -> None:
    for name in ["000002.png", "000000.PNG", "000001.jpg", ".000003.png", "notes.txt"]:
        (tmp_path / name).write_bytes(b"")
    (tmp_path / "000004.png").mkdir()
    assert [p.name for p in list_image_frames(tmp_path)] == ["000000.PNG", "000001.jpg", "000002.png"]
    with pytest.raises(StimulusFormatError, match=f"image folder '{tmp_path / 'absent'}': not a folder"):
        list_image_frames(tmp_path / "absent")


def test_checksums_and_provenance_are_optional(tmp_path: Path) -> None:
    data = base()
    del data["checksums"], data["provenance"]
    manifest = read_manifest(write(tmp_path, data))
    assert manifest.checksums is None and manifest.provenance == {}


def test_media_check_can_be_skipped(tmp_path: Path) -> None:
    assert read_manifest(write(tmp_path, base(), media=False), check_media=False).id == "grasp-01"


def mutated(**changes: Any) -> dict[str, Any]:
    data = copy.deepcopy(base())
    for key, value in changes.items():
        if value is None:
            del data[key]
        else:
            data[key] = value
    return data


REFUSALS: list[tuple[str, dict[str, Any], tuple[str, ...]]] = [
    ("unknown top key", mutated(colour="red"), ("unknown key 'colour'", "allowed keys", "color_matrix")),
    ("bad layout", mutated(layout="sbs"), ("layout = 'sbs'", "side-by-side", "row-interleaved")),
    ("fps zero", mutated(fps=0), ("fps = 0", "positive frame rate")),
    ("fps negative", mutated(fps=-25), ("fps = -25", "positive")),
    ("fps too high", mutated(fps=5000), ("fps = 5000", "up to 1000")),
    ("fps bad text", mutated(fps="fast"), ("fps = 'fast'", "30000/1001")),
    ("fps zero den", mutated(fps="25/0"), ("fps = '25/0'",)),
    ("fps inexact float", mutated(fps=29.97), ("fps = 29.97", "'30000/1001'")),
    ("fps bool", mutated(fps=True), ("fps = true",)),
    ("frame_count zero", mutated(frame_count=0), ("frame_count = 0", "from 1")),
    ("frame_count negative", mutated(frame_count=-3), ("frame_count = -3", "from 1")),
    ("frame_count float", mutated(frame_count=3.0), ("frame_count = 3.0", "integer")),
    ("eye_size three", mutated(eye_size=[1, 2, 3]), ("eye_size = [1, 2, 3]", "[width, height]")),
    ("eye_size zero", mutated(eye_size=[0, 288]), ("eye_size = [0, 288]", "from 1 to 16384")),
    ("eye_size huge", mutated(eye_size=[768, 20000]), ("eye_size = [768, 20000]", "16384")),
    ("eye_size text", mutated(eye_size="768x288"), ("eye_size = '768x288'", "two integers")),
    ("aspect zero", mutated(display_aspect="0/3"), ("display_aspect = '0/3'", "1/10 to 10")),
    ("aspect zero den", mutated(display_aspect="4/0"), ("display_aspect = '4/0'", "'4/3'")),
    ("aspect huge", mutated(display_aspect=40), ("display_aspect = 40", "1/10 to 10")),
    ("aspect negative", mutated(display_aspect="-4/3"), ("display_aspect = '-4/3'",)),
    ("color range", mutated(color_range="tv"), ("color_range = 'tv'", "full, limited")),
    ("color matrix", mutated(color_matrix="bt2020"), ("color_matrix = 'bt2020'", "bt601, bt709")),
    ("schema version", mutated(schema_version=2), ("schema_version = 2", "expected 1")),
    ("no schema version", mutated(schema_version=None), ("missing key 'schema_version'",)),
    ("missing fps", mutated(fps=None), ("missing key 'fps'",)),
    ("unsafe id", mutated(id="../escape"), ("id = '../escape'", "letters, digits")),
    ("empty codec", mutated(codec=""), ("codec = ''", "mjpeg, ffv1, h264")),
    ("swap_eyes text", mutated(swap_eyes="yes"), ("swap_eyes = 'yes'", "true or false")),
    ("unknown media key", mutated(media={"file": "a.mkv", "audio": "a.wav"}), ("[media]", "unknown key 'audio'")),
    ("media not table", mutated(media="a.mkv"), ("media = 'a.mkv'", "a table")),
    ("no media", mutated(media=None), ("missing key 'media'",)),
    (
        "media for layout",
        mutated(layout="side-by-side", checksums=None, media={"left": "l.mkv", "right": "r.mkv"}),
        ("[media]", "fit layout 'side-by-side'", "file", "it has left, right"),
    ),
    (
        "image folders need two",
        mutated(layout="image-folders", media={"file": "a"}),
        ("[media]", "left and right"),
    ),
    (
        "row parity missing",
        mutated(layout="row-interleaved", checksums=None),
        ("missing key 'left_rows'", "even or odd", "for layout 'row-interleaved'"),
    ),
    (
        "row parity bad",
        mutated(layout="row-interleaved", left_rows="top", checksums=None),
        ("left_rows = 'top'", "even, odd"),
    ),
    ("row parity misplaced", mutated(left_rows="even"), ("left_rows = 'even'", "row-interleaved only")),
    (
        "first eye missing",
        mutated(layout="frame-sequential", checksums=None),
        ("missing key 'first_eye'", "for layout 'frame-sequential'"),
    ),
    ("first eye misplaced", mutated(first_eye="left"), ("first_eye = 'left'", "frame-sequential only")),
    (
        "checksum count",
        mutated(checksums={"algorithm": "sha256-planes-v1", "left": list(DIGESTS[:2]), "right": list(DIGESTS)}),
        ("[checksums] left = [", "expected 3 digests", "it lists 2"),
    ),
    (
        "checksum digest",
        mutated(checksums={"algorithm": "sha256-planes-v1", "left": ["XYZ", *DIGESTS[1:]], "right": list(DIGESTS)}),
        ("[checksums] left[0] = 'XYZ'", "16 lower-case hex digits"),
    ),
    (
        "checksum role",
        mutated(checksums={"algorithm": "sha256-planes-v1", "frames": list(DIGESTS)}),
        ("[checksums]", "unknown key 'frames'", "left, right"),
    ),
    (
        "checksum role missing",
        mutated(checksums={"algorithm": "sha256-planes-v1", "left": list(DIGESTS)}),
        ("[checksums]", "missing key 'right'"),
    ),
    (
        "checksum algorithm",
        mutated(checksums={"algorithm": "md5", "left": list(DIGESTS), "right": list(DIGESTS)}),
        ("[checksums] algorithm = 'md5'", "sha256-planes-v1"),
    ),
    (
        "provenance nested",
        mutated(provenance={"source": {"file": "x"}}),
        ("[provenance] source = {file = 'x'}", "flat table"),
    ),
    ("provenance array", mutated(provenance={"speeds": [1, 2]}), ("[provenance] speeds = [1, 2]", "flat table")),
]


@pytest.mark.parametrize(("name", "data", "parts"), REFUSALS, ids=[r[0] for r in REFUSALS])
def test_refusals_name_file_field_value_and_allowed(
    tmp_path: Path, name: str, data: dict[str, Any], parts: tuple[str, ...]
) -> None:
    refused(tmp_path, data, *parts)


def test_refuses_a_missing_media_file(tmp_path: Path) -> None:
    message = refused(tmp_path, base(), "[media] file = 'grasp-01.mkv'", "existing media file", media=False)
    assert str(tmp_path / "grasp-01.mkv") in message


def test_refuses_a_missing_image_folder(tmp_path: Path) -> None:
    data = mutated(layout="image-folders", media={"left": "l", "right": "r"})
    path = write(tmp_path, data, media=False)
    (tmp_path / "l").mkdir()
    with pytest.raises(StimulusFormatError, match=r"\[media\] right = 'r': expected an existing image folder"):
        read_manifest(path)


def test_refuses_a_missing_manifest(tmp_path: Path) -> None:
    path = tmp_path / "absent.stim.toml"
    with pytest.raises(StimulusFormatError, match=f"stimulus manifest '{path}': file not found"):
        read_manifest(path)


def test_refuses_bad_toml(tmp_path: Path) -> None:
    path = tmp_path / "bad.stim.toml"
    path.write_text('id = "a"\nfps = = 25\n', encoding="utf-8")
    with pytest.raises(StimulusFormatError, match=r"bad\.stim\.toml': not valid TOML \(.*line 2"):
        read_manifest(path)


def test_refuses_non_utf8(tmp_path: Path) -> None:
    path = tmp_path / "bad.stim.toml"
    path.write_bytes(b'id = "\xff"\n')
    with pytest.raises(StimulusFormatError, match="not UTF-8 text"):
        read_manifest(path)


def test_write_validates_and_names_the_target(tmp_path: Path) -> None:
    manifest = read_manifest(write(tmp_path, base()))
    bad = Manifest(**{**{f: getattr(manifest, f) for f in Manifest.__dataclass_fields__}, "frame_count": 0})
    target = tmp_path / "new.stim.toml"
    with pytest.raises(StimulusFormatError, match=f"'{target}' frame_count = 0: expected an integer from 1"):
        write_manifest(target, bad)
    assert not target.exists() and list(tmp_path.glob(".*")) == []
    with pytest.raises(StimulusFormatError, match=r"must end in '\.stim\.toml'"):
        write_manifest(tmp_path / "new.toml", manifest)


def test_validate_refuses_programmatic_values() -> None:
    good = Manifest(
        id="a",
        media=Media(file="a.mkv"),
        layout=Layout(kind="side-by-side"),
        frame_rate=Fraction(25),
        frame_count=2,
        eye_size=(4, 4),
        display_aspect=Fraction(1),
        color_matrix="bt601",
        color_range="full",
        codec="ffv1",
    )
    validate_manifest(good)
    fields = {f: getattr(good, f) for f in Manifest.__dataclass_fields__}
    with pytest.raises(StimulusFormatError, match="'<manifest>' layout = 'mono'"):
        validate_manifest(Manifest(**{**fields, "layout": Layout(kind="mono")}))  # type: ignore[arg-type]
    with pytest.raises(StimulusFormatError, match=r"\[provenance\] when = .*flat table"):
        validate_manifest(Manifest(**{**fields, "provenance": {"when": object()}}))
