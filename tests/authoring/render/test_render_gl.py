"""The renderer on llvmpipe (EGL): geometry lands where the camera models say, stimuli are exact and load.

Every test reads the rendered pixels back: sphere centroids against `Camera.project` / the eye's
projection (principal points off centre, lens distortion), disparity of the off-axis display
cameras, checksums of two renders of one scene, the recorded movie behind frame k being frame k, and
the presenter's own snapshot of a rendered catalog stimulus against the direct render.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from authoring.export import write_stimulus
from authoring.geometry.camera import Camera
from authoring.render.example import example_cameras, write_example_scene
from authoring.render.job import prepare
from authoring.render.pipeline import open_background, render_frames, render_stimulus
from authoring.render.scene import load_scene
from protocol.stimulus import read_catalog, read_entry_manifest
from protocol.testpattern import decode_tag, iter_stereo_frames
from tests.authoring.render.scenes import (
    coverage_centroid,
    point_at_pixel,
    sphere_scene,
    spheres_scene,
    write_cameras,
)

pytestmark = pytest.mark.gl

CAMERAS = 'left = "left.cam.json"\nright = "right.cam.json"'


def _rig(distortion: bool) -> tuple[Camera, Camera]:
    """Two 384x144 cameras 60 mm apart, principal points well off centre, optionally distorted."""
    cams = []
    for side, pp in ((-1.0, (171.3, 62.8)), (1.0, (205.9, 80.2))):
        cams.append(
            Camera.looking_at((side * 0.03, 0.02, 0.5), (0.0, 0.0, 0.0), image_size=(384, 144), fov_deg=42.0,
                              principal_point=pp, k1=-0.3 if distortion else 0.0, k2=0.02 if distortion else 0.0)
        )  # fmt: skip
    return cams[0], cams[1]


def _spheres_scene(folder: Path, left: Camera, pixels: list[tuple[float, float]]) -> tuple[Path, np.ndarray]:
    """Unlit white spheres (radius 3 mm) 0.5 m from the left camera at `pixels`; their centres (K, 3)."""
    centres = np.array([point_at_pixel(left, u, v, 0.5) for u, v in pixels])
    return spheres_scene(folder, centres, CAMERAS), centres


def _centroid_near(image: np.ndarray, uv: np.ndarray, half: int = 12) -> np.ndarray:
    u0, v0 = int(round(uv[0])), int(round(uv[1]))
    window = image[max(0, v0 - half) : v0 + half + 1, max(0, u0 - half) : u0 + half + 1]
    return coverage_centroid(window) + [max(0, u0 - half), max(0, v0 - half)]


@pytest.mark.parametrize("distortion", [False, True], ids=["pinhole", "distorted"])
def test_sphere_centres_land_on_the_camera_models_projection(gl_ctx: Any, tmp_path: Path, distortion: bool) -> None:
    left, right = _rig(distortion)
    write_cameras(tmp_path, left, right)
    pixels = [(192.0, 72.0), (45.0, 35.0), (300.0, 35.0), (45.0, 100.0), (300.0, 100.0)]
    scene, centres = _spheres_scene(tmp_path, left, pixels)
    job = prepare(load_scene(scene))
    rendered = next(render_frames(job, 0, 1))
    worst = 0.0
    for image, camera in zip(rendered, (left, right), strict=True):
        predicted = camera.project(centres)
        for uv in predicted:
            assert 14 < uv[0] < 370 and 14 < uv[1] < 130, "a sphere must be inside the image for this test"
            found = _centroid_near(image, uv)
            worst = max(worst, float(np.linalg.norm(found - uv)))
    assert worst <= 0.5, f"sphere centre off by {worst:.3f} px"
    if distortion:  # the same spheres without the lens model would be far off: the map is really applied
        pinhole = [Camera(**{**_fields(c), "k1": 0.0, "k2": 0.0}).project(centres) for c in (left, right)]
        assert max(np.abs(p - c.project(centres)).max() for p, c in zip(pinhole, (left, right), strict=True)) > 2.0


def _fields(camera: Camera) -> dict[str, Any]:
    return {
        name: getattr(camera, name) for name in ("image_size", "fov_deg", "principal_point", "euler_deg", "position")
    }


DISPLAY = """[cameras.display]
interocular_m = 0.065
screen_size_m = [0.40, 0.15]
distance_m = 0.60
head_m = [0.01, -0.005, 0.0]"""


@pytest.mark.parametrize(("z_m", "sign"), [(0.0, 0), (0.12, 1), (-0.25, -1)], ids=["on-screen", "in-front", "behind"])
def test_display_cameras_give_zero_disparity_on_the_screen_and_signed_disparity_off_it(
    gl_ctx: Any, tmp_path: Path, z_m: float, sign: int
) -> None:
    position = np.array([0.03, 0.012, z_m])
    scene = sphere_scene(tmp_path, eye_size=(384, 144), cameras=DISPLAY, position_m=position)
    job = prepare(load_scene(scene))
    left, right = next(render_frames(job, 0, 1))
    predicted = [eye.project(position[None])[0] for eye in job.eyes]
    found = [_centroid_near(image, uv, half=20) for image, uv in zip((left, right), predicted, strict=True)]
    for f, p in zip(found, predicted, strict=True):
        assert np.linalg.norm(f - p) <= 0.5
    disparity = found[0][0] - found[1][0]  # crossed (in front of the screen): further right in the left eye
    assert abs(found[0][1] - found[1][1]) <= 0.5  # parallel axes: no vertical disparity, ever
    if sign == 0:
        assert abs(disparity) <= 0.5
    else:
        assert np.sign(disparity) == sign and abs(disparity) > 5.0


def _small_example(folder: Path, frames: int = 6) -> Path:
    scene = write_example_scene(folder, frames=frames)
    text = scene.read_text(encoding="utf-8").replace("eye_size = [768, 288]", "eye_size = [192, 72]")
    scene.write_text(text, encoding="utf-8")
    return scene


def _checksums(catalog: Path, stimulus_id: str) -> dict[str, tuple[str, ...]]:
    entry = read_catalog(catalog).lookup(stimulus_id)
    manifest = read_entry_manifest(catalog, entry)  # type: ignore[arg-type]
    assert manifest.checksums is not None
    return dict(manifest.checksums.streams)


def test_the_same_scene_renders_to_the_same_checksums(gl_ctx: Any, tmp_path: Path) -> None:
    scene = _small_example(tmp_path / "scene")
    job = prepare(load_scene(scene))
    for name in ("a", "b"):
        render_stimulus(job, catalog=tmp_path / name, stimulus_id="grasp")
    first, second = _checksums(tmp_path / "a", "grasp"), _checksums(tmp_path / "b", "grasp")
    assert first == second and len(first["left"]) == 6
    assert first["left"] != first["right"]  # two cameras, two pictures
    assert len(set(first["left"])) > 1  # the hand moves


def test_a_background_movie_is_drawn_behind_frame_for_frame(gl_ctx: Any, tmp_path: Path) -> None:
    recording = tmp_path / "recording"
    pairs = list(iter_stereo_frames(8, 384, 144))
    write_stimulus(recording, "rec", [p[0] for p in pairs], [p[1] for p in pairs], fps=50, catalog=recording)
    scene_dir = tmp_path / "scene"
    scene_dir.mkdir()
    left_cam, right_cam = example_cameras()
    write_cameras(scene_dir, left_cam, right_cam)
    ball = point_at_pixel(left_cam, 0.1 * 768, 0.5 * 288, 0.6)  # beside the tag blocks, left of the centre
    scene = sphere_scene(
        scene_dir, eye_size=(384, 144), cameras=CAMERAS, position_m=ball, frames=8,
        extra_output='background_stimulus = "rec"\nbackground_catalog = "../recording"',
    )  # fmt: skip
    scene.write_text(
        scene.read_text(encoding="utf-8").replace("background_rgb = [0.0, 0.0, 0.0]\n", ""), encoding="utf-8"
    )
    job = prepare(load_scene(scene))
    render_stimulus(job, catalog=tmp_path / "out", stimulus_id="over", frames=(2, 8))
    from authoring.media import open_movie

    out = open_movie("over", catalog=tmp_path / "out")
    assert out.info.frame_count == 6
    for k, (left, right) in enumerate(out.pairs()):
        for eye, image in (("left", left), ("right", right)):
            tag = decode_tag(image)
            assert (tag.eye, tag.index) == (eye, k + 2)  # rendered frame k + 2 over recorded frame k + 2
        ball_px = job.eyes[0].project(ball[None])[0]
        assert left[int(ball_px[1]), int(ball_px[0])].min() > 200  # the white ball is drawn over the recording


def test_around_the_actors_the_recorded_frame_shows_through_byte_for_byte(gl_ctx: Any, tmp_path: Path) -> None:
    """Outside the actors' pixels every output pixel is the recorded frame's, both where the composite
    pass lays the drawing over it (the box around the actors: sRGB decoded and encoded again) and where
    the frame is copied as it is (outside the box), so no seam shows at the box's edge."""
    v, u = np.mgrid[0:144, 0:384]
    levels = np.stack([(u + 2 * v) % 256, (3 * u + 5 * v) % 256, (5 * u + 7 * v) % 256], axis=-1).astype(np.uint8)
    frames = [np.ascontiguousarray(np.roll(levels, k, axis=1)) for k in range(2)]
    recording = tmp_path / "recording"
    write_stimulus(recording, "rec", frames, frames[::-1], fps=50, catalog=recording)
    scene_dir = tmp_path / "scene"
    scene_dir.mkdir()
    left, right = _rig(False)
    pixels = [(60.0, 30.0), (300.0, 110.0)]  # two spheres far apart, in both eyes: their box is most of each
    scene, centres = _spheres_scene(scene_dir, left, pixels)
    scene.write_text(
        scene.read_text(encoding="utf-8").replace(
            "background_rgb = [0.0, 0.0, 0.0]\n", 'background_stimulus = "rec"\nbackground_catalog = "../recording"\n'
        ),
        encoding="utf-8",
    )
    write_cameras(scene_dir, left, right)
    job = prepare(load_scene(scene))
    from authoring.media import open_movie

    behind = next(open_movie("rec", catalog=recording).pairs())
    rendered = next(render_frames(job, 0, 1, background=open_background(job, None)))
    for image, recorded, camera in zip(rendered, behind, (left, right), strict=True):
        spheres = camera.project(centres)
        changed = np.argwhere((image != recorded).any(axis=2))[:, ::-1]  # (u, v) of every pixel not the frame's
        near = np.linalg.norm(changed[:, None, :] - spheres[None], axis=2).min(axis=1)
        assert len(changed) > 0 and near.max() <= 8.0, f"pixels {near.max():.1f} px from any sphere differ"
        for uv in spheres:  # each sphere is drawn
            assert np.linalg.norm(changed - uv, axis=1).min() <= 2.0
        between = recorded[50:100, 100:250]  # inside the box, no sphere: (nearly) every level of every channel
        assert all(len(np.unique(between[..., c])) >= 250 for c in range(3))


def test_a_rendered_stimulus_loads_in_the_presenter_each_eye_its_own_view(gl_ctx: Any, tmp_path: Path) -> None:
    scene = _small_example(tmp_path / "scene", frames=4)
    scene.write_text(scene.read_text(encoding="utf-8").replace("[192, 72]", "[384, 144]"), encoding="utf-8")
    job = prepare(load_scene(scene))
    direct = list(render_frames(job, 0, 4))
    render_stimulus(job, catalog=tmp_path / "catalog", stimulus_id="grasp")
    rig = tmp_path / "rig.toml"
    rig.write_text(
        'schema_version = 1\n[output]\nmode = "quad-buffer"\n[display]\nkind = "offscreen"\nrefresh_hz = 50.0\n'
        "size_px = [384, 144]\n[overlays.photodiode]\nenabled = false\n",
        encoding="utf-8",
    )
    shots = tmp_path / "shots"
    done = subprocess.run(
        [sys.executable, "-m", "presenter", "snapshot", "grasp", "--catalog", str(tmp_path / "catalog"),
         "--rig", str(rig), "--frame", "3", "--out", str(shots)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    shown = {
        eye: cv2.cvtColor(cv2.imread(str(shots / f"{eye}.png")), cv2.COLOR_BGR2RGB).astype(int)
        for eye in ("left", "right")
    }
    left, right = (frame.astype(int) for frame in direct[3])
    assert shown["left"].shape == left.shape
    own = [np.abs(shown["left"] - left).mean(), np.abs(shown["right"] - right).mean()]
    crossed = [np.abs(shown["left"] - right).mean(), np.abs(shown["right"] - left).mean()]
    assert max(own) < 3.0, f"the presenter's eyes differ from the render by {own} levels on average"
    assert min(crossed) > 2 * max(own)  # and each eye is its own camera's view, not the other's
