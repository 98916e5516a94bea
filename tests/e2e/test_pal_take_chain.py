"""A PAL take end to end, through the commands a user runs: demux, calibrate, track, triangulate, render,
catalog and the presenter's snapshot, against a known truth.

The take is made here as a stereo multiplexer makes one: two field cameras with a PAL field's K
([[900, 0, 371.5], [0, 450, 151.25], [0, 0, 1]]: pixels twice as tall as wide) see two white marks
(spheres at known 3D points, moving a few millimetres a frame), rendered at 768x288 each and
row-interleaved into a 768x576 movie (left eye in the even rows), FFV1 4:4:4. Then, as a user would:

1. `authoring demux` splits it into a two-stream stimulus of 768x288 eyes shown at 4:3;
2. `authoring calibrate --fit-pixel-aspect` calibrates each eye from clicks on a calibration object
   (its points projected through the true cameras, rounded to 0.1 px, as a careful click is);
3. `authoring features mark` the marks in frame 0 (rounded clicks), `features propagate` tracks them
   through the demuxed movie (Lucas-Kanade), `authoring triangulate` gives their 3D points, which must
   be the known ones within `MARKS_MM`;
4. `authoring render` draws spheres at known points through the calibrated cameras into a catalog; each
   lands within 0.5 px of where the true cameras project it (centroids of the decoded movie);
   `authoring catalog verify` passes it;
5. `presenter snapshot` in a 4:3-foreign viewport (1280x720 per eye) shows each eye at 4:3, letterboxed.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import av
import numpy as np
import pytest
from PIL import Image

from authoring.cli import main as authoring
from authoring.geometry.camera import Camera
from authoring.geometry.files import read_camera
from authoring.render.job import prepare
from authoring.render.pipeline import render_frames
from authoring.render.scene import load_scene
from tests.authoring.render.scenes import centroids_near, spheres_scene, write_cameras, write_sphere

pytestmark = [pytest.mark.gl, pytest.mark.slow]

PAL_FIELD = (768, 288)
PAL_K = np.array([[900.0, 0.0, 371.5], [0.0, 450.0, 151.25], [0.0, 0.0, 1.0]])
FRAMES = 3
MARKS_START_M = np.array([[-0.04, 0.02, 0.01], [0.05, -0.03, -0.02]])
MARKS_STEP_M = np.array([[0.003, 0.001, 0.0], [-0.002, 0.002, 0.001]])  # per frame
MARK_RADIUS_M = 0.006  # 7 x 3.5 px in a field: big enough for Lucas-Kanade's window to hold it
# 3D error of a tracked, triangulated mark at 0.8 m: a disparity error of 0.1 px is 0.6 mm in depth
# here (Z^2 / (fx * baseline)), so 1 mm allows the tracker about 0.15 px in each eye (measured: 0.26 mm).
MARKS_MM = 1.0
RENDER_PX = 0.5
CLICK_DECIMALS = 1


def _truth() -> tuple[Camera, Camera]:
    """Field cameras 120 mm apart, 0.8 m from the origin, both with the PAL field's K (a pinhole)."""
    cams = []
    for side in (-1.0, 1.0):
        pose = Camera.looking_at((side * 0.06, 0.08, 0.8), (0.0, 0.0, 0.0), image_size=PAL_FIELD, fov_deg=46.0)
        cams.append(Camera.from_krt(PAL_K, pose.R, pose.t, image_size=PAL_FIELD))
    return cams[0], cams[1]


def _calibration_object() -> np.ndarray:
    """18 points in two staggered layers: a non-planar calibration object."""
    front = [(x, y, 0.06) for x in (-0.1, 0.0, 0.1) for y in (-0.07, 0.0, 0.07)]
    back = [(x + 0.05, y + 0.035, -0.06) for x in (-0.1, 0.0, 0.1) for y in (-0.07, 0.0, 0.07)]
    return np.array(front + back)


def _marks(frame: int) -> np.ndarray:
    return np.asarray(MARKS_START_M + frame * MARKS_STEP_M, dtype=float)


def _record_take(folder: Path, truth: tuple[Camera, Camera]) -> Path:
    """The multiplexer's movie: each frame's two rendered fields row-interleaved, left in the even rows."""
    stage = folder / "stage"
    stage.mkdir()
    write_cameras(stage, *truth)
    movie = folder / "take.mkv"
    width, height = PAL_FIELD
    with av.open(str(movie), "w") as container:
        stream = container.add_stream("ffv1", rate=25, options={"level": "3", "slicecrc": "1"})
        stream.width, stream.height, stream.pix_fmt = width, 2 * height, "yuv444p"
        for k in range(FRAMES):
            scene = spheres_scene(stage, _marks(k))
            write_sphere(stage, radius_m=MARK_RADIUS_M)
            left, right = next(render_frames(prepare(load_scene(scene)), 0, 1))
            frame = np.empty((2 * height, width, 3), dtype=np.uint8)
            frame[0::2], frame[1::2] = left, right
            picture = av.VideoFrame.from_ndarray(frame, format="rgb24").reformat(format="yuv444p")
            picture.pts = k
            container.mux(stream.encode(picture))
        container.mux(stream.encode(None))
    return movie


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    status = authoring(list(argv))
    out, err = capsys.readouterr()
    assert status == 0, f"authoring {' '.join(argv)}: {err}"
    return out


def _calibrate(capsys: pytest.CaptureFixture[str], folder: Path, truth: tuple[Camera, Camera]) -> list[Path]:
    grid = _calibration_object()
    cameras = []
    for eye, camera in zip(("left", "right"), truth, strict=True):
        clicks = np.round(camera.project(grid), CLICK_DECIMALS)
        points = folder / f"{eye}.points.json"
        points.write_text(json.dumps({"image_size": list(PAL_FIELD), "points": [
            {"xyz": p.tolist(), "uv": q.tolist()} for p, q in zip(grid, clicks, strict=True)]}))  # fmt: skip
        out = folder / f"{eye}.cam.json"
        _run(capsys, "calibrate", str(points), "--out", str(out), "--fit-pixel-aspect", "--pixel-aspect", "1/2")
        cameras.append(out)
    return cameras


def _track(capsys: pytest.CaptureFixture[str], folder: Path, truth: tuple[Camera, Camera], cams: list[Path]) -> None:
    project = folder / "take.project.json"
    names = [f"mark{i}" for i in range(len(MARKS_START_M))]
    for i, name in enumerate(names):
        for eye, camera in zip(("left", "right"), truth, strict=True):
            u, v = np.round(camera.project(_marks(0)[i : i + 1])[0], CLICK_DECIMALS)
            _run(capsys, "features", "mark", str(project), name, "--frame", "0", "--eye", eye, "--uv", str(u), str(v))
        _run(capsys, "features", "propagate", str(project), name, "--from", "0", "--to", str(FRAMES - 1),
             "--movie", "take", "--catalog", str(folder / "takes"), "--left", str(cams[0]), "--right", str(cams[1]))  # fmt: skip
    features = json.loads(project.read_text())["features"]
    uv = {(name, m["frame"], m["eye"]): m["uv"] for name in names for m in features[name]["marks"] if m["trusted"]}
    keys = [(name, k) for name in names for k in range(FRAMES)]
    assert all((name, k, eye) in uv for name, k in keys for eye in ("left", "right")), sorted(uv)
    matches = folder / "matches.json"
    matches.write_text(json.dumps({"matches": [
        {"left": uv[(name, k, "left")], "right": uv[(name, k, "right")]} for name, k in keys]}))  # fmt: skip
    xyz_file = folder / "xyz.json"
    _run(capsys, "triangulate", str(matches), "--left", str(cams[0]), "--right", str(cams[1]), "--out", str(xyz_file))
    xyz = np.array([p["xyz"] for p in json.loads(xyz_file.read_text())["points"]])
    known = np.array([_marks(k)[int(name[4:])] for name, k in keys])
    error_mm = np.linalg.norm(xyz - known, axis=1) * 1000
    with capsys.disabled():
        print(f"\ntracked marks vs the known 3D points: {error_mm.max():.3f} mm at most over {len(keys)} points")
    assert error_mm.max() <= MARKS_MM


def _decoded_eyes(movie: Path) -> list[np.ndarray]:
    with av.open(str(movie)) as container:
        return [next(container.decode(stream)).to_ndarray(format="rgb24") for stream in container.streams.video]


def _letterboxed_width(image: np.ndarray, bar: np.ndarray) -> tuple[int, int]:
    """(width, height) of what is not the bar colour along the middle row and column."""
    h, w = image.shape[:2]
    row = np.flatnonzero(np.abs(image[h // 2].astype(int) - bar).max(axis=1) > 8)
    col = np.flatnonzero(np.abs(image[:, w // 2].astype(int) - bar).max(axis=1) > 8)
    return int(row[-1] - row[0] + 1), int(col[-1] - col[0] + 1)


def test_a_pal_take_goes_demux_calibrate_track_render_catalog_presenter_at_4_3(
    gl_ctx: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    truth = _truth()
    movie = _record_take(tmp_path, truth)
    # 1. demux: 768x288 eyes of a 4:3 picture
    summary = json.loads(_run(capsys, "demux", str(movie), "--catalog", str(tmp_path / "takes"), "--id", "take",
                              "--codec", "ffv1"))  # fmt: skip
    assert summary["eye_size"] == list(PAL_FIELD) and summary["frames"] == FRAMES
    assert summary["display_aspect"] in ("4/3", 4 / 3)
    # 2. calibrate each eye from clicks on the calibration object
    cams = _calibrate(capsys, tmp_path, truth)
    for camera in (read_camera(c)[0] for c in cams):
        assert camera.pixel_aspect == pytest.approx(0.5, abs=2e-3) and camera.display_aspect == pytest.approx(
            4 / 3, abs=3e-3
        )
    # 3. track the marks on the demuxed movie and triangulate them
    _track(capsys, tmp_path, truth, cams)
    # 4. render known points through the calibrated cameras into a catalog
    shot = tmp_path / "shot"
    shot.mkdir()
    for eye, cam in zip(("left", "right"), cams, strict=True):
        (shot / f"{eye}.cam.json").write_text(cam.read_text())
    points = np.array([[0.02, -0.01, 0.03], [-0.06, 0.04, -0.02], [0.07, 0.05, 0.0]])
    scene = spheres_scene(shot, points)
    scene.write_text(scene.read_text().replace("frames = 1\n", 'frames = 1\ndisplay_aspect = "4/3"\n'))
    _run(capsys, "render", str(scene), "--catalog", str(tmp_path / "stimuli"), "--id", "pal")
    manifest = (tmp_path / "stimuli" / "pal.stim.toml").read_text()
    worst = 0.0
    for image, camera in zip(_decoded_eyes(tmp_path / "stimuli" / "pal.mkv"), truth, strict=True):
        assert image.shape[:2] == (PAL_FIELD[1], PAL_FIELD[0])
        expected = camera.project(points)
        worst = max(worst, float(np.linalg.norm(centroids_near(image, expected) - expected, axis=1).max()))
    with capsys.disabled():
        print(f"\nrendered known points vs the true PAL cameras' projection: {worst:.3f} px at most")
    assert worst <= RENDER_PX
    assert "4/3" in manifest or "1.333" in manifest
    _run(capsys, "catalog", "verify", str(tmp_path / "stimuli"), "pal")
    # 5. the presenter shows each eye at 4:3 in a 16:9 viewport: pillarboxed, 960x720
    rig = tmp_path / "rig.toml"
    rig_text = (Path(__file__).parents[2] / "rigs" / "offscreen-50hz.toml").read_text()
    rig.write_text(rig_text.replace("background_rgb = [0.0, 0.0, 0.0]", "background_rgb = [0.25, 0.25, 0.25]"))
    snap = tmp_path / "snap"
    done = subprocess.run(
        [sys.executable, "-m", "presenter", "snapshot", "pal", "--catalog", str(tmp_path / "stimuli"), "--rig",
         str(rig), "--frame", "0", "--out", str(snap), "--mode", "dual-projector", "--size", "1280x720"],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    for eye in ("left", "right"):
        image = np.asarray(Image.open(snap / f"{eye}.png").convert("RGB"))
        assert image.shape[:2] == (720, 1280)
        bar = image[5, 5].astype(int)  # the corner: the rig's background, outside the picture
        width, height = _letterboxed_width(image, bar)
        print(f"presenter snapshot, {eye} eye: the picture is {width}x{height} of 1280x720")
        assert height == 720 and abs(width - 960) <= 1, (width, height)
