"""`authoring calibrate` and `authoring triangulate` end to end, on files in tmp_path."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from authoring.cli import main
from authoring.geometry.files import read_camera
from protocol.util.atomic_files import write_atomic
from protocol.util.json_files import dumps
from tests.authoring.geometry.synthetic import IMAGE_SIZE, box_object, clicks, rig


def _points_file(path: Path, camera_index: int, noise: float = 0.5, n: int = 12) -> Path:
    cam = rig(0)[camera_index]
    xyz = box_object(n, 0)
    uv = clicks(cam, xyz, noise, camera_index)
    path.write_text(
        json.dumps(
            {
                "image_size": list(IMAGE_SIZE),
                "points": [{"xyz": x.tolist(), "uv": u.tolist()} for x, u in zip(xyz, uv, strict=True)],
            }
        )
    )
    return path


def test_calibrate_writes_the_camera_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    points = _points_file(tmp_path / "left_points.json", 0)
    out = tmp_path / "left.json"
    assert main(["calibrate", str(points), "--out", str(out)]) == 0
    obj = json.loads(out.read_text())
    for key in (
        "K",
        "R",
        "t",
        "fov_deg",
        "principal_point",
        "euler_deg",
        "position",
        "rms_px",
        "residuals_px",
        "uncertainty",
        "opencv",
    ):
        assert key in obj, key
    assert np.array(obj["K"]).shape == (3, 3) and np.array(obj["R"]).shape == (3, 3) and len(obj["t"]) == 3
    assert len(obj["residuals_px"]) == 12 and obj["method"] == "fast"
    camera, cov = read_camera(out)
    sigma = np.array([obj["uncertainty"][k] for k in ("x_m", "y_m", "z_m")])
    assert np.all(np.abs(np.subtract(camera.position, rig(0)[0].position)) < 4 * sigma)
    assert cov is not None and cov.names[0] == "fov_deg"
    assert "calibrated (fast) from 12 points: rms" in capsys.readouterr().out


def test_calibrate_paper_method_with_a_stereo_prediction(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    left = tmp_path / "left.json"
    assert main(["calibrate", str(_points_file(tmp_path / "l.json", 0)), "--out", str(left)]) == 0
    right = tmp_path / "right.json"
    code = main(
        [
            "calibrate",
            str(_points_file(tmp_path / "r.json", 1)),
            "--out",
            str(right),
            "--method",
            "paper",
            "--starts",
            "4",
            "--stereo-with",
            str(left),
            "--eye",
            "right",
        ]
    )
    assert code == 0
    obj = json.loads(right.read_text())
    assert obj["method"] == "paper"
    assert 0.0005 < obj["stereo_prediction"]["rms_m"] < 0.02
    assert "predicted 3D error at the object's centre" in capsys.readouterr().out


def test_calibrate_refusal_is_one_line_and_exit_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    points = _points_file(tmp_path / "few.json", 0, n=5)
    assert main(["calibrate", str(points), "--out", str(tmp_path / "c.json")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("authoring calibrate: calibration: 5 point(s) given: at least 7") and err.count("\n") == 1
    assert not (tmp_path / "c.json").exists()


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", "not valid JSON"),
        ('{"points": []}', "missing 'image_size'"),
        ('{"image_size": [768, 576], "points": [{"xyz": [0, 0], "uv": [1, 2]}]}', "point 0: xyz has shape [2]"),
    ],
)
def test_calibrate_refuses_bad_points_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, message: str
) -> None:
    path = tmp_path / "p.json"
    path.write_text(content)
    assert main(["calibrate", str(path), "--out", str(tmp_path / "c.json")]) == 1
    assert message in capsys.readouterr().err


def test_calibrate_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["calibrate", str(tmp_path / "nope.json"), "--out", str(tmp_path / "c.json")]) == 1
    assert "reading points file" in capsys.readouterr().err


def test_triangulate_round_trip(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    left, right = rig(0)
    for name, cam in (("l.json", left), ("r.json", right)):
        write_atomic(tmp_path / name, dumps(cam.to_json()) + "\n")
    xyz = np.random.default_rng(0).uniform(-0.1, 0.1, (5, 3))
    matches = {
        "matches": [
            {"left": a.tolist(), "right": b.tolist()}
            for a, b in zip(left.project(xyz), right.project(xyz), strict=True)
        ]
    }
    (tmp_path / "m.json").write_text(json.dumps(matches))
    out = tmp_path / "xyz.json"
    assert (
        main(
            [
                "triangulate",
                "--left",
                str(tmp_path / "l.json"),
                "--right",
                str(tmp_path / "r.json"),
                str(tmp_path / "m.json"),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    points = json.loads(out.read_text())["points"]
    np.testing.assert_allclose([p["xyz"] for p in points], xyz, atol=1e-9)
    assert all(len(p["reprojection_px"]) == 2 for p in points)
    assert (
        main(
            [
                "triangulate",
                "--left",
                str(tmp_path / "l.json"),
                "--right",
                str(tmp_path / "r.json"),
                str(tmp_path / "m.json"),
                "--json",
            ]
        )
        == 0
    )
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(out.read_text())


def test_triangulate_refuses_empty_matches(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    left, right = rig(0)
    write_atomic(tmp_path / "l.json", dumps(left.to_json()) + "\n")
    write_atomic(tmp_path / "r.json", dumps(right.to_json()) + "\n")
    (tmp_path / "m.json").write_text('{"matches": []}')
    assert (
        main(
            [
                "triangulate",
                "--left",
                str(tmp_path / "l.json"),
                "--right",
                str(tmp_path / "r.json"),
                str(tmp_path / "m.json"),
            ]
        )
        == 1
    )
    assert "'matches' is empty" in capsys.readouterr().err
