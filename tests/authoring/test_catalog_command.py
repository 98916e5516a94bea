"""`authoring catalog list|verify` on small catalogs with good, foreign, broken and tampered stimuli."""

from __future__ import annotations

import json
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import pytest

from authoring.catalog import MediaProbe, eye_geometry
from authoring.cli import main
from authoring.export import Encoding, write_stimulus
from protocol.stimulus import (
    ForeignEntry,
    Layout,
    Media,
    add_to_catalog,
    read_catalog,
    read_entry_manifest,
    write_manifest,
)
from protocol.testpattern import iter_stereo_frames

W, H, N = 64, 48, 3


def stimulus(folder: Path, stimulus_id: str, **options: object) -> None:
    """N test-pattern frames of W x H per eye written into `folder` (options go to write_stimulus)."""
    left = (frame for frame, _ in iter_stereo_frames(N, W, H))
    right = (frame for _, frame in iter_stereo_frames(N, W, H))
    write_stimulus(folder, stimulus_id, left, right, fps=options.pop("fps", 25), **options)  # type: ignore[arg-type]


def foreign(catalog: Path, stimulus_id: str, layout: Layout, media: Media, **fields: object) -> None:
    """A foreign entry giving only what `fields` says (the rest is for the lister to probe)."""
    add_to_catalog(catalog, ForeignEntry(id=stimulus_id, layout=layout, media=media, **fields))  # type: ignore[arg-type]


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(["catalog", *argv])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture
def mixed(tmp_path: Path) -> Path:
    """tp (good), pal (foreign, nothing given), img (foreign image folders), broken manifest, missing media."""
    cat = tmp_path / "cat"
    stimulus(cat, "tp", catalog=cat, provenance={"scene": "scenes/grasp.scene.toml"})
    interleaved = Layout(kind="row-interleaved", left_rows="even")
    stimulus(cat, "pal", layout=interleaved, encoding=Encoding(codec="ffv1", pix_fmt="yuv444p"), manifest=False)
    foreign(cat, "pal", interleaved, Media(file="pal.mkv"))
    stimulus(cat, "img", layout="image-folders", manifest=False)
    foreign(cat, "img", Layout(kind="image-folders"), Media(left="img-left", right="img-right"))
    stimulus(cat, "broken", catalog=cat)
    manifest = cat / "broken.stim.toml"
    manifest.write_text(manifest.read_text().replace("frame_count = 3", "frame_count = 0"))
    stimulus(cat, "gone", catalog=cat)
    (cat / "gone.mkv").unlink()
    return cat


def test_list_shows_every_entry_and_the_broken_ones_with_their_error(
    mixed: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, out, err = run(capsys, "list", str(mixed))
    assert status == 1
    lines = out.splitlines()
    headings = ["id", "layout", "eye", "size", "display", "aspect", "fps", "frames", "duration", "codec", "provenance"]
    assert lines[0].split() == headings
    rows = {line.split()[0]: line for line in lines[1:6]}
    assert list(rows) == ["tp", "pal", "img", "broken", "gone"]
    tp = rows["tp"].split()
    assert tp[:9] == ["tp", "separate", "64x48", "4:3", "(1.333)", "25", "3", "0.12", "s"] and tp[9] == "mjpeg"
    assert (
        "authoring.export" in rows["tp"]
        and "scene: scenes/grasp.scene.toml" in rows["tp"]
        and "created 20" in rows["tp"]
    )
    assert rows["pal"].split()[:11] == [
        "pal",
        "row-interleaved",
        "(left",
        "even)",
        "64x48*",
        "4:3",
        "(1.333)*",
        "25*",
        "3*",
        "0.12",
        "s*",
    ]  # fmt: skip  (square eye pixels: the 64x96 frame is stored at sample aspect 2, shown at 4:3)
    assert "ffv1*" in rows["pal"] and "foreign movie (no manifest)" in rows["pal"]
    assert rows["img"].split()[:8] == [
        "img",
        "image-folders",
        "64x48*",
        "4:3",
        "(1.333)*",
        "?",
        "3*",
        "?",
    ]  # a folder has no frame rate
    assert "ERROR: stimulus manifest" in rows["broken"] and "broken.stim.toml' frame_count = 0" in rows["broken"]
    assert "ERROR:" in rows["gone"] and "file = 'gone.mkv': expected an existing media file" in rows["gone"]
    assert "* probed from the media file (catalog.toml does not say)" in lines
    assert "? unknown: neither catalog.toml nor the media file says" in lines
    assert lines[-1] == "5 stimuli, 2 cannot be read"
    assert err == "authoring catalog list: 2 of 5 entries cannot be read: broken, gone\n"


def test_list_json_is_one_object_saying_where_each_field_came_from(
    mixed: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, out, _ = run(capsys, "list", str(mixed), "--json")
    assert status == 1
    body = json.loads(out)
    assert body["count"] == 5 and body["broken"] == ["broken", "gone"]
    by_id = {row["id"]: row for row in body["stimuli"]}
    tp = by_id["tp"]
    assert (tp["kind"], tp["eye_size"], tp["fps"], tp["fps_exact"], tp["frame_count"]) == (
        "manifest",
        [64, 48],
        25.0,
        "25",
        3,
    )
    assert tp["duration_s"] == pytest.approx(0.12) and tp["codec"] == "mjpeg" and tp["error"] is None
    assert tp["provenance"]["scene"] == "scenes/grasp.scene.toml" and set(tp["field_sources"].values()) == {"manifest"}
    assert by_id["pal"]["layout"] == {"kind": "row-interleaved", "swap_eyes": False, "left_rows": "even"}
    assert by_id["pal"]["field_sources"] == dict.fromkeys(
        ("eye_size", "display_aspect", "frame_rate", "frame_count", "codec"), "probe"
    )
    assert by_id["img"]["fps"] is None and by_id["img"]["field_sources"]["frame_rate"] == "unknown"
    assert by_id["gone"]["error"].startswith("stimulus manifest") and by_id["gone"]["eye_size"] is None


def test_foreign_fields_the_catalog_gives_are_shown_as_given(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cat = tmp_path / "cat"
    stimulus(cat, "sbs", layout="side-by-side", fps=50, manifest=False)
    foreign(cat, "sbs", Layout(kind="side-by-side"), Media(file="sbs.mkv"), frame_count=2)
    status, out, err = run(capsys, "list", str(cat), "--json")
    (row,) = json.loads(out)["stimuli"]
    assert status == 0 and err == ""
    assert (row["eye_size"], row["fps"], row["frame_count"]) == ([64, 48], 50.0, 2)  # half the stored width
    assert row["field_sources"] == {
        "eye_size": "probe",
        "display_aspect": "probe",
        "frame_rate": "probe",
        "frame_count": "catalog",
        "codec": "probe",
    }


def test_verify_passes_good_stimuli_and_reports_foreign_ones_as_unchecked(
    mixed: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, out, err = run(capsys, "verify", str(mixed), "tp", "pal", "img")
    assert (status, err) == (0, "")
    lines = out.splitlines()
    assert lines[0].split()[:2] == ["tp", "OK"] and "6 frames match their checksums (left 3, right 3)" in lines[0]
    assert lines[1].split()[:2] == ["pal", "UNCHECKED"] and lines[1].endswith(
        "decoded 3 frames (frames 3), no checksums to check"
    )
    assert lines[2].endswith("decoded 6 frames (left 3, right 3), no checksums to check")
    assert lines[3] == "verified 3 stimuli: 1 OK, 2 without checksums, 0 failed"


def test_verify_names_the_stream_and_first_bad_frame(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cat = tmp_path / "cat"
    stimulus(cat, "a", catalog=cat)
    manifest = read_entry_manifest(cat, read_catalog(cat).lookup("a"))
    assert manifest.checksums is not None
    right = list(manifest.checksums.streams["right"])
    wrong = "0123456789abcdef"
    right[1] = wrong
    streams = {**manifest.checksums.streams, "right": tuple(right)}
    write_manifest(cat / "a.stim.toml", replace(manifest, checksums=replace(manifest.checksums, streams=streams)))
    status, out, err = run(capsys, "verify", str(cat))
    assert status == 1
    assert out.splitlines()[0].split()[:2] == ["a", "FAIL"]
    assert (
        f"stream 'right' frame 1: checksum {manifest.checksums.streams['right'][1]} but the manifest lists {wrong}"
        in out
    )
    assert out.splitlines()[-1] == "verified 1 stimulus: 0 OK, 0 without checksums, 1 failed (a)"
    assert err == "authoring catalog verify: 1 of 1 stimuli failed: a\n"


def test_verify_fails_truncated_and_missing_files_and_goes_on(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cat = tmp_path / "cat"
    for name in ("cut", "gone", "fine", "junk"):
        stimulus(cat, name, catalog=cat)
    data = (cat / "cut.mkv").read_bytes()
    (cat / "cut.mkv").write_bytes(data[: len(data) * 6 // 10])  # a copy that stopped early
    (cat / "gone.mkv").unlink()
    (cat / "junk.mkv").write_bytes(b"\0not a movie" * 40)
    stimulus(cat, "short", layout="top-bottom", manifest=False)
    foreign(cat, "short", Layout(kind="top-bottom"), Media(file="short.mkv"), frame_count=N + 2)
    status, out, err = run(capsys, "verify", str(cat))
    assert status == 1
    result = {line.split()[0]: line for line in out.splitlines()[:-1]}
    assert (
        result["cut"].split()[1] == "FAIL"
        and "but the manifest lists 3 checksums; first missing frame is" in result["cut"]
    )
    assert "gone.mkv': expected an existing media file" in result["gone"]
    assert result["fine"].split()[1] == "OK"
    assert "junk.mkv' cannot be opened as a video" in result["junk"]
    assert result["short"].endswith("stream 'frames' decoded 3 frames but the catalog says 5")
    assert err == "authoring catalog verify: 4 of 5 stimuli failed: cut, gone, junk, short\n"


def test_verify_without_checksums_decodes_and_does_not_fail(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cat = tmp_path / "cat"
    stimulus(cat, "plain", catalog=cat)
    manifest = read_entry_manifest(cat, read_catalog(cat).lookup("plain"))
    write_manifest(cat / "plain.stim.toml", replace(manifest, checksums=None))
    status, out, _ = run(capsys, "verify", str(cat), "plain")
    assert status == 0
    assert (
        out.splitlines()[0].split()[1] == "UNCHECKED"
        and "decoded 6 frames (left 3, right 3), no checksums to check" in out
    )


@pytest.mark.parametrize("action", ["list", "verify"])
def test_bad_catalogs_are_one_line_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str], action: str) -> None:
    (tmp_path / "empty").mkdir()
    (tmp_path / "file.txt").write_text("x")
    for folder, message in (
        (tmp_path / "nowhere", "not a folder (expected a folder holding catalog.toml)"),
        (tmp_path / "file.txt", "not a folder"),
        (tmp_path / "empty", "catalog.toml': file not found"),
    ):
        status, out, err = run(capsys, action, str(folder))
        assert (status, out) == (1, "")
        assert err.startswith("authoring catalog: ") and message in err and err.count("\n") == 1


def test_verify_refuses_an_unknown_id_before_decoding_anything(mixed: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run(capsys, "verify", str(mixed), "tp", "nope")
    assert (status, out) == (1, "")
    assert err.count("\n") == 1 and "no stimulus with id 'nope'; known ids: tp, pal, img, broken, gone" in err


@pytest.mark.parametrize(
    ("layout", "eye"),
    [
        (Layout(kind="separate"), ((640, 480), Fraction(50), 100)),
        (Layout(kind="side-by-side"), ((320, 480), Fraction(50), 100)),
        (Layout(kind="top-bottom"), ((640, 240), Fraction(50), 100)),
        (Layout(kind="row-interleaved", left_rows="odd"), ((640, 240), Fraction(50), 100)),
        (Layout(kind="frame-sequential", first_eye="left"), ((640, 480), Fraction(25), 50)),
    ],
)
def test_eye_geometry_undoes_each_layouts_packing(layout: Layout, eye: tuple[tuple[int, int], Fraction, int]) -> None:
    probe = MediaProbe(codec="mjpeg", stored_size=(640, 480), rate=Fraction(50), stream_frames=100)
    geometry = eye_geometry(layout, probe)
    assert (geometry.eye_size, geometry.frame_rate, geometry.frame_count) == eye


def test_list_of_one_good_stimulus_succeeds(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cat = tmp_path / "cat"
    stimulus(cat, "only", catalog=cat, fps="30000/1001")
    status, out, err = run(capsys, "list", str(cat))
    assert (status, err) == (0, "")
    lines = out.splitlines()
    assert lines[1].split()[:9] == ["only", "separate", "64x48", "4:3", "(1.333)", "29.97", "3", "0.10", "s"]
    assert lines[-1] == "1 stimulus" and not any(line.startswith(("*", "?")) for line in lines)
