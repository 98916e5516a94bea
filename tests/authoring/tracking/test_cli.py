"""`authoring features ...` end to end on a project in tmp_path."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from authoring import project as projects
from authoring.cli import main
from authoring.export import Encoding, write_stimulus
from protocol.util.atomic_files import write_atomic
from protocol.util.json_files import dumps
from tests.authoring.geometry.synthetic import rig
from tests.authoring.tracking.movie import SyntheticMovie, trajectory

MARKED = (0, 10, 25)


@pytest.fixture
def cameras(tmp_path: Path) -> tuple[str, str]:
    left, right = rig(0)
    write_atomic(tmp_path / "l.json", dumps(left.to_json()) + "\n")
    write_atomic(tmp_path / "r.json", dumps(right.to_json()) + "\n")
    return str(tmp_path / "l.json"), str(tmp_path / "r.json")


def _mark_all(project: Path) -> None:
    left, right = rig(0)
    for f in MARKED:
        xyz = trajectory(np.array([float(f)]))
        for eye, cam in (("left", left), ("right", right)):
            u, v = cam.project(xyz)[0]
            assert (
                main(
                    [
                        "features",
                        "mark",
                        str(project),
                        "index_tip",
                        "--frame",
                        str(f),
                        "--eye",
                        eye,
                        "--uv",
                        repr(float(u)),
                        repr(float(v)),
                    ]
                )
                == 0
            )


def test_mark_list_and_sample_csv(tmp_path: Path, cameras: tuple[str, str], capsys: pytest.CaptureFixture[str]) -> None:
    project = tmp_path / "p.json"
    _mark_all(project)
    assert "created project" in capsys.readouterr().out
    assert main(["features", "list", str(project), "--left", cameras[0], "--right", cameras[1]]) == 0
    listing = capsys.readouterr().out
    assert "index_tip: 6 marks (0 untrusted), spline pchip" in listing and listing.count("xyz [") == 3
    out = tmp_path / "traj.csv"
    assert (
        main(
            [
                "features",
                "sample",
                str(project),
                "--left",
                cameras[0],
                "--right",
                cameras[1],
                "--sample-frames",
                "0:30:0.5",
                "--fps",
                "50",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    with out.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 61 and rows[0]["feature"] == "index_tip"
    at = {float(r["frame"]): r for r in rows}
    for f in MARKED:
        np.testing.assert_allclose(
            [float(at[f][k]) for k in ("x_m", "y_m", "z_m")], trajectory(np.array([float(f)]))[0], atol=1e-6
        )
        assert at[f]["is_mark"] == "1"
    assert float(at[20.0]["t_s"]) == pytest.approx(0.4)
    assert at[30.0]["extrapolated"] == "1" and at[20.0]["extrapolated"] == "0"


def test_sample_json_with_the_project_cameras_and_a_spline_choice(tmp_path: Path, cameras: tuple[str, str]) -> None:
    project = tmp_path / "p.json"
    _mark_all(project)
    p = projects.load(project)
    left, right = rig(0)
    projects.save(p.with_camera("left", left.to_json()).with_camera("right", right.to_json()), project)
    assert main(["features", "spline", str(project), "index_tip", "makima"]) == 0
    out = tmp_path / "traj.json"
    assert main(["features", "sample", str(project), "--out", str(out)]) == 0
    obj = json.loads(out.read_text())
    feature = obj["features"]["index_tip"]
    assert feature["spline"] == "makima" and obj["fps"] is None
    assert feature["samples"]["frames"] == list(map(float, range(26)))  # the marked range by default
    assert feature["marks_3d"]["frames"] == list(MARKED)
    np.testing.assert_allclose(
        feature["samples"]["uv_left_px"][10], left.project(trajectory(np.array([10.0])))[0], atol=1e-6
    )


def test_unmark_and_import(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    project = tmp_path / "p.json"
    _mark_all(project)
    assert main(["features", "unmark", str(project), "index_tip", "--frame", "10"]) == 0
    assert "removed 2 mark(s)" in capsys.readouterr().out
    marks = tmp_path / "marks.json"
    marks.write_text(json.dumps({"marks": [{"feature": "thumb_tip", "frame": 2, "eye": "left", "uv": [5, 6]}]}))
    assert main(["features", "import", str(project), str(marks)]) == 0
    assert projects.load(project).marks.features() == ("index_tip", "thumb_tip")
    marks.write_text(json.dumps({"marks": [{"feature": "thumb_tip", "frame": 2, "eye": "left", "uv": [5]}]}))
    assert main(["features", "import", str(project), str(marks)]) == 1
    assert "uv = [5]: expected [u, v]" in capsys.readouterr().err


def test_propagate_from_image_folders(
    tmp_path: Path, cameras: tuple[str, str], capsys: pytest.CaptureFixture[str]
) -> None:
    movie = SyntheticMovie(n_frames=8, jumps={("right", 6): (0.0, 5.0)})
    for eye in ("left", "right"):
        (tmp_path / eye).mkdir()
        for f in range(8):
            cv2.imwrite(str(tmp_path / eye / f"{f:04d}.png"), movie.gray(f, eye))  # type: ignore[arg-type]
    project = tmp_path / "p.json"
    for eye in ("left", "right"):
        u, v = movie.true_uv(0, eye)  # type: ignore[arg-type]
        main(["features", "mark", str(project), "index_tip", "--frame", "0", "--eye", eye, "--uv", str(u), str(v)])
    capsys.readouterr()
    assert (
        main(
            [
                "features",
                "propagate",
                str(project),
                "index_tip",
                "--from",
                "0",
                "--to",
                "7",
                "--left-frames",
                str(tmp_path / "left"),
                "--right-frames",
                str(tmp_path / "right"),
                "--left",
                cameras[0],
                "--right",
                cameras[1],
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "propagated index_tip to 6 frame(s) 1..6; untrusted: [6] (epipolar distance" in out
    marks = projects.load(project).marks
    assert marks.get("index_tip", 5, "left").source == "lk"  # type: ignore[union-attr]
    assert marks.get("index_tip", 6, "right").trusted is False  # type: ignore[union-attr]
    assert marks.get("index_tip", 0, "left").source == "manual"  # type: ignore[union-attr]


@pytest.mark.parametrize("layout", ["separate", "side-by-side"])
def test_propagate_in_a_recorded_stereo_movie(
    tmp_path: Path, cameras: tuple[str, str], capsys: pytest.CaptureFixture[str], layout: str
) -> None:
    movie = SyntheticMovie(n_frames=8, jumps={("right", 6): (0.0, 5.0)})
    frames = {
        eye: [cv2.cvtColor(movie.gray(f, eye), cv2.COLOR_GRAY2RGB) for f in range(8)] for eye in ("left", "right")
    }  # type: ignore[arg-type]
    catalog = tmp_path / "catalog"
    write_stimulus(catalog, "recording", frames["left"], frames["right"], fps=50, layout=layout,  # type: ignore[arg-type]
                   encoding=Encoding(codec="ffv1", pix_fmt="yuv444p"), catalog=catalog)  # fmt: skip
    project = tmp_path / "p.json"
    for eye in ("left", "right"):
        u, v = movie.true_uv(0, eye)  # type: ignore[arg-type]
        main(["features", "mark", str(project), "index_tip", "--frame", "0", "--eye", eye, "--uv", str(u), str(v)])
    capsys.readouterr()
    assert main(["features", "propagate", str(project), "index_tip", "--from", "0", "--to", "7", "--movie", "recording",
                 "--catalog", str(catalog), "--left", cameras[0], "--right", cameras[1]]) == 0  # fmt: skip
    assert "propagated index_tip to 6 frame(s) 1..6; untrusted: [6] (epipolar distance" in capsys.readouterr().out
    marks = projects.load(project).marks
    for frame in range(1, 6):
        for eye in ("left", "right"):
            mark = marks.get("index_tip", frame, eye)  # type: ignore[arg-type]
            assert mark is not None and mark.source == "lk"
            assert np.linalg.norm(np.array(mark.uv) - movie.true_uv(frame, eye)) < 0.2  # type: ignore[arg-type]


def test_propagate_needs_one_frame_source(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    project = tmp_path / "p.json"
    _mark_all(project)
    capsys.readouterr()
    for extra, message in (
        ([], "give --movie STIMULUS, or --left-frames DIR and --right-frames DIR"),
        (["--movie", "x", "--left-frames", str(tmp_path)], "give --movie STIMULUS, or --left-frames"),
        (["--left-frames", str(tmp_path)], "--left-frames and --right-frames go together"),
        (["--movie", str(tmp_path / "none.mkv"), "--layout", "side-by-side"], "--movie: movie"),
    ):
        assert main(["features", "propagate", str(project), "index_tip", "--from", "0", "--to", "3", *extra]) == 1
        assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["sample", "{p}", "--out", "{t}/x.csv"], "no left camera: calibrate it into the project"),
        (
            ["sample", "{p}", "--out", "{t}/x.txt", "--left", "{t}/l.json", "--right", "{t}/r.json"],
            "suffix '.txt': expected .csv or .json",
        ),
        (
            [
                "sample",
                "{p}",
                "--out",
                "{t}/x.csv",
                "--sample-frames",
                "5:1",
                "--left",
                "{t}/l.json",
                "--right",
                "{t}/r.json",
            ],
            "--sample-frames '5:1': expected START:STOP",
        ),
        (
            [
                "sample",
                "{p}",
                "--out",
                "{t}/x.csv",
                "--feature",
                "thumb",
                "--left",
                "{t}/l.json",
                "--right",
                "{t}/r.json",
            ],
            "feature 'thumb': no trusted marks",
        ),
        (
            [
                "propagate",
                "{p}",
                "index_tip",
                "--from",
                "3",
                "--to",
                "5",
                "--left-frames",
                "{t}",
                "--right-frames",
                "{t}",
            ],
            "'index_tip' is not marked at frame 3: mark it first",
        ),
        (["list", "{t}/missing.json"], "reading project file"),
    ],
)
def test_refusals(
    tmp_path: Path, cameras: tuple[str, str], capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    project = tmp_path / "p.json"
    _mark_all(project)
    capsys.readouterr()
    args = ["features"] + [a.format(p=project, t=tmp_path) for a in argv]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert message in err and err.startswith("authoring features: ")
