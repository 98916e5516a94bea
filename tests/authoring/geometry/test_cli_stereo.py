"""`authoring calibrate-stereo` and `authoring calibrate --principal-point-sigma` end to end."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from authoring.cli import main
from authoring.geometry.files import read_camera
from tests.authoring.geometry.synthetic import IMAGE_SIZE, box_object, clicks, rig


def _points_file(path: Path, camera_index: int) -> Path:
    cam = rig(0)[camera_index]
    xyz = box_object(12, 0)
    uv = clicks(cam, xyz, 0.5, camera_index)
    path.write_text(
        json.dumps(
            {
                "image_size": list(IMAGE_SIZE),
                "points": [{"xyz": x.tolist(), "uv": u.tolist()} for x, u in zip(xyz, uv, strict=True)],
            }
        )
    )
    return path


def _matches_file(path: Path, n: int = 30) -> Path:
    rng = np.random.default_rng(9)
    scene = rng.uniform(-0.1, 0.1, (n, 3))
    left, right = (c.project(scene) + rng.normal(0, 0.5, (n, 2)) for c in rig(0))
    path.write_text(
        json.dumps({"matches": [{"left": a.tolist(), "right": b.tolist()} for a, b in zip(left, right, strict=True)]})
    )
    return path


def test_calibrate_stereo_writes_both_cameras(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_l, out_r, out_p = tmp_path / "left.json", tmp_path / "right.json", tmp_path / "xyz.json"
    code = main(
        [
            "calibrate-stereo",
            str(_points_file(tmp_path / "l.json", 0)),
            str(_points_file(tmp_path / "r.json", 1)),
            "--out-left",
            str(out_l),
            "--out-right",
            str(out_r),
            "--matches",
            str(_matches_file(tmp_path / "m.json")),
            "--out-points",
            str(out_p),
            "--principal-point-sigma",
            "10",
            "--baseline-mm",
            "120",
            "--baseline-sigma-mm",
            "1",
        ]
    )
    assert code == 0
    for path, truth in ((out_l, rig(0)[0]), (out_r, rig(0)[1])):
        obj = json.loads(path.read_text())
        assert obj["stereo_refinement"]["n_matches"] == 30
        assert obj["stereo_refinement"]["priors"]["baseline_sigma_m"] == pytest.approx(0.001)
        camera, cov = read_camera(path)
        assert cov is not None and len(obj["residuals_px"]) == 12
        sigma = np.array([obj["uncertainty"][k] for k in ("x_m", "y_m", "z_m")])
        assert np.all(np.abs(np.subtract(camera.position, truth.position)) < 4 * sigma)
    assert len(json.loads(out_p.read_text())["points"]) == 30
    assert "joint refinement with 30 matches" in capsys.readouterr().out


def test_calibrate_stereo_refuses_a_baseline_without_its_sigma(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(
        [
            "calibrate-stereo",
            str(_points_file(tmp_path / "l.json", 0)),
            str(_points_file(tmp_path / "r.json", 1)),
            "--out-left",
            str(tmp_path / "a.json"),
            "--out-right",
            str(tmp_path / "b.json"),
            "--baseline-mm",
            "120",
        ]
    )
    assert code == 1
    assert "expected both (the measured baseline and its standard deviation) or neither" in capsys.readouterr().err
    assert not (tmp_path / "a.json").exists()


def test_calibrate_with_a_principal_point_prior(tmp_path: Path) -> None:
    points = _points_file(tmp_path / "l.json", 0)
    plain, prior = tmp_path / "plain.json", tmp_path / "prior.json"
    assert main(["calibrate", str(points), "--out", str(plain)]) == 0
    assert main(["calibrate", str(points), "--out", str(prior), "--principal-point-sigma", "5"]) == 0
    a, b = json.loads(plain.read_text()), json.loads(prior.read_text())
    assert "priors" not in a and b["priors"]["principal_point_sigma_px"] == 5.0
    centre = np.array([(IMAGE_SIZE[0] - 1) / 2, (IMAGE_SIZE[1] - 1) / 2])
    assert np.linalg.norm(np.subtract(b["principal_point"], centre)) < np.linalg.norm(
        np.subtract(a["principal_point"], centre)
    )
    assert b["uncertainty"]["cx_px"] < a["uncertainty"]["cx_px"]


def test_calibrate_refuses_a_prior_with_a_fixed_principal_point(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(
        [
            "calibrate",
            str(_points_file(tmp_path / "l.json", 0)),
            "--out",
            str(tmp_path / "c.json"),
            "--fix-principal-point",
            "--principal-point-sigma",
            "5",
        ]
    )
    assert code == 1
    assert "--principal-point-sigma 5 with a fixed principal point: choose one" in capsys.readouterr().err
