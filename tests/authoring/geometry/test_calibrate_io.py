"""`authoring calibrate-import` / `calibrate-export`: OpenCV FileStorage and Anipose calibration.toml in and out.

The OpenCV files are written by cv2.FileStorage itself (a stereoCalibrate result's K1 D1 K2 D2 R T, and
one camera's camera_matrix / distortion_coefficients); the imported cameras must project as
cv2.projectPoints does with the file's numbers; export and import again give the numbers back.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest
import tomli_w

from authoring.cli import main
from authoring.geometry.files import read_camera

PAL_K1 = np.array([[900.0, 0.0, 371.5], [0.0, 450.0, 151.25], [0.0, 0.0, 1.0]])
PAL_K2 = np.array([[905.5, 0.0, 380.25], [0.0, 452.75, 140.0], [0.0, 0.0, 1.0]])
D1 = np.array([-0.21, 0.06, 0.0015, -0.0009, 0.012])
D2 = np.array([-0.18, 0.04, -0.001, 0.0007, 0.01, 0.02, -0.008, 0.003])
R = cv2.Rodrigues(np.array([0.01, -0.12, 0.005]))[0]
T = np.array([-0.12, 0.002, 0.01])
AGREE_PX = 0.05


def _points(n: int = 100) -> np.ndarray:
    rng = np.random.default_rng(7)
    return np.column_stack([rng.uniform(-0.15, 0.15, (n, 2)), rng.uniform(0.6, 1.0, n)])


def _write_stereo(path: Path) -> None:
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    for key, value in (("K1", PAL_K1), ("D1", D1), ("K2", PAL_K2), ("D2", D2), ("R", R), ("T", T)):
        storage.write(key, value)
    storage.write("image_size", np.array([768, 288]))  # written as a 2x1 matrix
    storage.release()


def _write_anipose(path: Path, unit: float) -> dict[str, dict[str, object]]:
    rvecs = [np.array([0.3, -0.2, 0.1]), np.array([0.25, 0.4, -0.05])]
    tvecs = [np.array([10.0, -20.0, 800.0]), np.array([-130.0, 15.0, 790.0])]
    data: dict[str, dict[str, object]] = {
        f"cam_{i}": {"name": name, "size": [768, 288], "matrix": k.tolist(), "distortions": d.tolist(),
                     "rotation": rv.tolist(), "translation": (tv * unit).tolist()}
        for i, (name, k, d, rv, tv) in enumerate(zip("AB", (PAL_K1, PAL_K2), (D1, D2), rvecs, tvecs, strict=True))
    }  # fmt: skip
    data["metadata"] = {"adjusted": True, "error": 0.4}
    path.write_text(tomli_w.dumps(data))
    return data


@pytest.mark.parametrize("suffix", [".yml", ".json"])
def test_import_of_a_stereo_calibration_projects_as_opencv(tmp_path: Path, suffix: str) -> None:
    source = tmp_path / f"stereo{suffix}"
    _write_stereo(source)
    left, right = tmp_path / "left.json", tmp_path / "right.json"
    assert main(["calibrate-import", str(source), "--out", str(left), str(right)]) == 0
    cam_l, cam_r = read_camera(left)[0], read_camera(right)[0]
    xyz = _points()
    expected_l = cv2.projectPoints(xyz, np.zeros(3), np.zeros(3), PAL_K1, D1)[0].reshape(-1, 2)
    expected_r = cv2.projectPoints(xyz, cv2.Rodrigues(R)[0], T, PAL_K2, D2)[0].reshape(-1, 2)
    assert np.abs(cam_l.project(xyz) - expected_l).max() <= AGREE_PX
    assert np.abs(cam_r.project(xyz) - expected_r).max() <= AGREE_PX
    assert cam_l.pixel_aspect == 0.5 and cam_l.image_size == (768, 288)


def test_stereo_export_and_import_give_the_numbers_back(tmp_path: Path) -> None:
    source = tmp_path / "stereo.yml"
    _write_stereo(source)
    cams = [tmp_path / "l.json", tmp_path / "r.json"]
    assert main(["calibrate-import", str(source), "--out", *map(str, cams)]) == 0
    out = tmp_path / "again.yml"
    assert main(["calibrate-export", *map(str, cams), "--out", str(out)]) == 0
    storage = cv2.FileStorage(str(out), cv2.FILE_STORAGE_READ)
    for key, value in (("K1", PAL_K1), ("K2", PAL_K2), ("R", R), ("T", T)):
        np.testing.assert_allclose(storage.getNode(key).mat().reshape(value.shape), value, rtol=1e-12, atol=1e-14)
    for key, value in (("D1", D1), ("D2", D2)):
        np.testing.assert_array_equal(storage.getNode(key).mat().reshape(-1), value)
    assert storage.getNode("R_world_to_left").empty()  # the left camera is the world frame
    # A pair elsewhere in the world keeps its pose through the file.
    moved = tmp_path / "moved"
    moved.mkdir()
    anipose = tmp_path / "calibration.toml"
    _write_anipose(anipose, 0.001)
    pair = [moved / "a.json", moved / "b.json"]
    assert main(["calibrate-import", str(anipose), "--length-unit", "mm", "--out", *map(str, pair)]) == 0
    assert main(["calibrate-export", *map(str, pair), "--out", str(moved / "pair.json")]) == 0
    back = [moved / "a2.json", moved / "b2.json"]
    assert main(["calibrate-import", str(moved / "pair.json"), "--out", *map(str, back)]) == 0
    for before, after in zip(pair, back, strict=True):
        a, b = read_camera(before)[0], read_camera(after)[0]
        np.testing.assert_allclose(b.K, a.K, rtol=1e-12)
        np.testing.assert_allclose(b.R, a.R, atol=1e-12)
        np.testing.assert_allclose(b.t, a.t, atol=1e-12)
        np.testing.assert_array_equal(b.distortion, a.distortion)


def test_one_camera_file_with_its_image_size(tmp_path: Path) -> None:
    source = tmp_path / "camera.yml"
    storage = cv2.FileStorage(str(source), cv2.FILE_STORAGE_WRITE)
    storage.write("image_width", 768)
    storage.write("image_height", 288)
    storage.write("camera_matrix", PAL_K1)
    storage.write("distortion_coefficients", D2.reshape(-1, 1))
    storage.release()
    out = tmp_path / "c.json"
    assert main(["calibrate-import", str(source), "--out", str(out)]) == 0
    camera = read_camera(out)[0]
    xyz = _points()
    expected = cv2.projectPoints(xyz, np.zeros(3), np.zeros(3), PAL_K1, D2)[0].reshape(-1, 2)
    assert np.abs(camera.project(xyz) - expected).max() <= AGREE_PX
    record = json.loads(out.read_text())
    assert record["pixel_aspect"] == 0.5 and len(record["opencv"]["dist_coeffs"]) == 8


def test_anipose_in_and_out(tmp_path: Path) -> None:
    source = tmp_path / "calibration.toml"
    data = _write_anipose(source, 1.0)
    outs = [tmp_path / "a.json", tmp_path / "b.json"]
    assert main(["calibrate-import", str(source), "--out", *map(str, outs)]) == 0
    xyz = _points() * 1000.0  # the board's unit: here, as in the file, millimetres read as metres
    for out, table in zip(outs, (data["cam_0"], data["cam_1"]), strict=True):
        camera = read_camera(out)[0]
        k, d = np.array(table["matrix"]), np.array(table["distortions"])
        expected = cv2.projectPoints(xyz, np.array(table["rotation"]), np.array(table["translation"]), k, d)[0]
        assert np.abs(camera.project(xyz) - expected.reshape(-1, 2)).max() <= AGREE_PX
    again = tmp_path / "again.toml"
    assert main(["calibrate-export", *map(str, outs), "--names", "A", "B", "--out", str(again)]) == 0
    written = tomllib.loads(again.read_text())
    for key in ("cam_0", "cam_1"):
        assert written[key]["name"] == data[key]["name"] and written[key]["size"] == data[key]["size"]
        assert written[key]["distortions"] == data[key]["distortions"]
        for field in ("matrix", "rotation", "translation"):
            np.testing.assert_allclose(written[key][field], data[key][field], rtol=1e-12, atol=1e-12)


def _write_bad(source: Path, content: str) -> None:
    if content == "fisheye":
        data = _write_anipose(source, 1.0)
        data["cam_0"]["fisheye"] = True
        source.write_text(tomli_w.dumps(data))
        return
    storage = cv2.FileStorage(str(source), cv2.FILE_STORAGE_WRITE)
    if content == "skewed":
        storage.write("image_size", np.array([768, 288]))
        storage.write("camera_matrix", PAL_K1 + np.array([[0, 30.0, 0], [0, 0, 0], [0, 0, 0]]))
        storage.write("distortion_coefficients", D1)
    else:
        for key, value in (("K1", PAL_K1), ("D1", D1[:3] if content == "three" else D1), ("K2", PAL_K2), ("D2", D2),
                           ("R", R), ("T", T)):  # fmt: skip
            storage.write(key, value)
        if content == "three":
            storage.write("image_size", np.array([768, 288]))
    storage.release()


@pytest.mark.parametrize(
    ("content", "argv", "n_out", "message"),
    [
        ("no-size", [], 2, "no image_width / image_height or image_size: give the cameras' size with --image-size"),
        ("no-size", ["--image-size", "768", "288"], 1, "--out: 1 file(s) for the 2 camera(s)"),
        ("skewed", [], 1, "camera 'camera': camera from K: fx = 900, fy = 450, skew = 30"),
        ("fisheye", [], 2, "[cam_0]: fisheye = true: expected a pinhole camera"),
        ("three", [], 2, "D1 = [-0.21, 0.06, 0.0015]: expected OpenCV's distortion vector of 4, 5 or 8 numbers"),
    ],
)
def test_bad_calibration_files_are_one_line_naming_the_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, argv: list[str], n_out: int, message: str
) -> None:
    source = tmp_path / f"{content}{'.toml' if content == 'fisheye' else '.yml'}"
    _write_bad(source, content)
    outs = [str(tmp_path / f"o{i}.json") for i in range(n_out)]
    assert main(["calibrate-import", str(source), *argv, "--out", *outs]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and source.name in err[0] and message in err[0], err


def test_help_teaches_both_formats(capsys: pytest.CaptureFixture[str]) -> None:
    for command in ("calibrate-import", "calibrate-export"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = capsys.readouterr().out
        for needed in ("K1, D1, K2, D2, R, T", "calibration.toml", "--length-unit", "Example:", "fy / fx"):
            assert needed in text, (command, needed)
