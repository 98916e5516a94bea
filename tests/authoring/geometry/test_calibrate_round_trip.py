"""`calibrate-import` then `calibrate-export` gives the file's numbers back exactly (compared with ==).

The files are written by cv2.FileStorage and tomli_w from seeded random numbers with every bit set (not
round decimals), read back by cv2.FileStorage and tomllib; an edited camera goes out computed from its
parameters instead, so an edit is never hidden behind the old numbers.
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

RNG = np.random.default_rng(2026)


def _k(fx: float, aspect: float) -> np.ndarray:
    cx, cy = RNG.uniform(360, 400), RNG.uniform(130, 160)
    return np.array([[fx, 0.0, cx], [0.0, fx * aspect, cy], [0.0, 0.0, 1.0]])


def _rotation() -> np.ndarray:
    return np.asarray(cv2.Rodrigues(RNG.normal(0, 0.2, 3))[0])


def _storage_numbers(path: Path, keys: tuple[str, ...]) -> dict[str, np.ndarray]:
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        return {key: storage.getNode(key).mat() for key in keys}
    finally:
        storage.release()


@pytest.mark.parametrize("suffix", [".yml", ".json"])
def test_an_opencv_pair_elsewhere_in_the_world_comes_back_bit_for_bit(tmp_path: Path, suffix: str) -> None:
    fields = {
        "K1": _k(901.37, 0.5), "D1": RNG.normal(0, 0.05, (5, 1)), "K2": _k(897.21, 0.5),
        "D2": RNG.normal(0, 0.02, (8, 1)), "R": _rotation(), "T": RNG.normal(0, 0.1, (3, 1)),
        "R_world_to_left": _rotation(), "T_world_to_left": RNG.normal(0, 0.3, (3, 1)),
    }  # fmt: skip
    source = tmp_path / f"stereo{suffix}"
    storage = cv2.FileStorage(str(source), cv2.FILE_STORAGE_WRITE)
    storage.write("image_width", 768)
    storage.write("image_height", 288)
    for key, value in fields.items():
        storage.write(key, value)
    storage.release()
    cams = [str(tmp_path / "l.json"), str(tmp_path / "r.json")]
    assert main(["calibrate-import", str(source), "--out", *cams]) == 0
    out = tmp_path / f"again{suffix}"
    assert main(["calibrate-export", *cams, "--out", str(out)]) == 0
    before, after = _storage_numbers(source, tuple(fields)), _storage_numbers(out, tuple(fields))
    for key in fields:
        assert after[key].shape == before[key].shape, key
        assert (after[key] == before[key]).all(), f"{key}: {after[key].ravel()} != {before[key].ravel()}"


def test_one_opencv_camera_with_a_rodrigues_rotation_comes_back_bit_for_bit(tmp_path: Path) -> None:
    fields = {
        "camera_matrix": _k(1203.9, 1.0), "distortion_coefficients": RNG.normal(0, 0.05, (1, 5)),
        "R": RNG.normal(0, 0.3, (3, 1)), "T": RNG.normal(0, 0.5, (3, 1)),
    }  # fmt: skip
    source = tmp_path / "camera.yml"
    storage = cv2.FileStorage(str(source), cv2.FILE_STORAGE_WRITE)
    storage.write("image_size", np.array([768, 288]))
    for key, value in fields.items():
        storage.write(key, value)
    storage.release()
    camera = str(tmp_path / "c.json")
    assert main(["calibrate-import", str(source), "--out", camera]) == 0
    out = tmp_path / "again.yml"
    assert main(["calibrate-export", camera, "--out", str(out)]) == 0
    before, after = _storage_numbers(source, tuple(fields)), _storage_numbers(out, tuple(fields))
    for key in fields:
        assert after[key].shape == before[key].shape and (after[key] == before[key]).all(), key


def _anipose(path: Path) -> dict[str, object]:
    data: dict[str, object] = {
        f"cam_{i}": {
            "name": name, "size": [768, 288], "matrix": _k(fx, 0.5).tolist(),
            "distortions": RNG.normal(0, 0.05, 5).tolist(), "rotation": RNG.normal(0, 0.3, 3).tolist(),
            "translation": RNG.normal(0, 300.0, 3).tolist(),
        }
        for i, (name, fx) in enumerate((("A", 899.3), ("B", 903.7), ("C", 911.1)))
    }  # fmt: skip
    path.write_text(tomli_w.dumps(data))
    return data


def test_anipose_in_millimetres_comes_back_bit_for_bit(tmp_path: Path) -> None:
    source = tmp_path / "calibration.toml"
    data = _anipose(source)
    cams = [str(tmp_path / f"{n}.json") for n in "ABC"]
    assert main(["calibrate-import", str(source), "--length-unit", "mm", "--out", *cams]) == 0
    out = tmp_path / "again.toml"
    assert main(["calibrate-export", *cams, "--names", "A", "B", "C", "--length-unit", "mm", "--out", str(out)]) == 0
    again = tomllib.loads(out.read_text())
    for key, table in data.items():
        assert isinstance(table, dict)
        for field in ("name", "size", "matrix", "distortions", "rotation", "translation"):
            assert again[key][field] == table[field], f"[{key}] {field}"


def test_an_edited_camera_goes_out_from_its_parameters(tmp_path: Path) -> None:
    source = tmp_path / "calibration.toml"
    data = _anipose(source)
    cams = [tmp_path / f"{n}.json" for n in "ABC"]
    assert main(["calibrate-import", str(source), "--length-unit", "mm", "--out", *map(str, cams)]) == 0
    record = json.loads(cams[1].read_text())
    record["principal_point"][0] += 2.0  # moved by hand; its K, R, t go with it
    del record["K"], record["R"], record["t"]
    cams[1].write_text(json.dumps(record))
    out = tmp_path / "again.toml"
    assert main(["calibrate-export", *map(str, cams), "--length-unit", "mm", "--out", str(out)]) == 0
    again = tomllib.loads(out.read_text())
    original = data["cam_1"]
    assert isinstance(original, dict)
    assert again["cam_1"]["matrix"][0][2] == pytest.approx(original["matrix"][0][2] + 2.0, abs=1e-9)
    assert again["cam_1"]["rotation"] == pytest.approx(original["rotation"], abs=1e-12)
    assert again["cam_0"]["matrix"] == data["cam_0"]["matrix"]  # type: ignore[index]
    # Written in metres, the millimetre numbers cannot be kept: they are converted.
    metres = tmp_path / "metres.toml"
    assert main(["calibrate-export", *map(str, cams), "--out", str(metres)]) == 0
    in_m = tomllib.loads(metres.read_text())["cam_0"]["translation"]
    assert in_m == pytest.approx(np.array(data["cam_0"]["translation"]) / 1000.0, abs=1e-12)  # type: ignore[index]
