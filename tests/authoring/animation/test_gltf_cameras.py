"""Calibrated cameras in `authoring animate export`: the glTF camera shows a point where the camera model does.

The projection is rebuilt here from the glTF 2.0 specification (the perspective matrix of yfov,
aspectRatio, znear, zfar) and the documented extras, not from the writer's code, and compared with
`Camera.project` of the calibrated cameras.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import trimesh

from authoring.animation.gltf_cameras import CameraExport, add_cameras, world_from_gltf_camera
from authoring.animation.io import save_animation
from authoring.cli import main
from authoring.errors import AnimationError
from authoring.geometry.camera import Camera
from authoring.model.fk import Kinematics
from authoring.model.library import load_model
from authoring.model.rotations import rigid_transform
from tests.authoring.animation.gltf_readback import GltfCamera, read_gltf_animation, read_gltf_cameras
from tests.authoring.animation.samples import grasp

# a stereo pair 120 mm apart, 0.8 m from the hand (which the grasp holds near z = 0.5 m); principal
# points well off centre and a little roll, so that a lost offset or a flipped axis shows
LEFT = Camera(image_size=(768, 576), fov_deg=40.0, principal_point=(401.7, 266.2), euler_deg=(2.0, 4.0, -1.5),
              position=(-0.06, 0.01, -0.3))  # fmt: skip
RIGHT = Camera(image_size=(768, 576), fov_deg=38.0, principal_point=(371.2, 301.9), euler_deg=(-1.0, -4.5, 2.0),
               position=(0.06, 0.0, -0.3))  # fmt: skip


def gltf_perspective(yfov: float, aspect: float, znear: float, zfar: float) -> np.ndarray:  # type: ignore[type-arg]
    """The projection matrix of a finite glTF perspective camera, as the glTF 2.0 specification gives it."""
    t = math.tan(0.5 * yfov)
    return np.array(
        [
            [1.0 / (aspect * t), 0.0, 0.0, 0.0],
            [0.0, 1.0 / t, 0.0, 0.0],
            [0.0, 0.0, (zfar + znear) / (znear - zfar), 2.0 * zfar * znear / (znear - zfar)],
            [0.0, 0.0, -1.0, 0.0],
        ]
    )


def camera_points(camera: GltfCamera, xyz: np.ndarray) -> np.ndarray:  # type: ignore[type-arg]
    """World points (N, 3) -> points (N, 4) in the glTF camera's frame (homogeneous)."""
    homogeneous = np.hstack([xyz, np.ones((len(xyz), 1))])
    return homogeneous @ np.linalg.inv(camera.world_from_camera).T


def gltf_pixels(camera: GltfCamera, xyz: np.ndarray) -> np.ndarray:  # type: ignore[type-arg]
    """Pixels (N, 2) of world points through the glTF camera plus the principal-point shift of its extras."""
    assert camera.aspect_ratio is not None and camera.zfar_m is not None
    clip = (
        camera_points(camera, xyz)
        @ gltf_perspective(camera.yfov_rad, camera.aspect_ratio, camera.znear_m, camera.zfar_m).T
    )
    assert np.all(clip[:, 3] > 0)  # in front of the camera
    ndc = clip[:, :3] / clip[:, 3:]
    assert np.all(np.abs(ndc[:, 2]) < 1)  # between the clip planes
    sx, sy = camera.extras["ndc_offset"]
    w, h = camera.extras["image_size"]
    return np.column_stack([(ndc[:, 0] + sx + 1.0) * w / 2 - 0.5, (1.0 - ndc[:, 1] - sy) * h / 2 - 0.5])


def world_points() -> np.ndarray:  # type: ignore[type-arg]
    """The hand's tips at three frames of the grasp (the animation's world) and points around them."""
    model = load_model("hand-right")
    poses = grasp().frames(model, 50.0)
    tips = Kinematics(model).tips(poses.dofs_rad, rigid_transform(poses.positions_m, poses.quaternions_wxyz))
    around = np.random.default_rng(11).uniform([-0.15, -0.1, 0.3], [0.15, 0.1, 0.9], (40, 3))
    return np.vstack([tips[[0, 20, 50]].reshape(-1, 3), around])


def export(tmp_path: Path, capsys: pytest.CaptureFixture[str], *extra: str, suffix: str = ".glb",
           left: Camera = LEFT, right: Camera = RIGHT) -> tuple[int, Path, str]:  # fmt: skip
    anim, out = tmp_path / "grasp.json", tmp_path / f"grasp{suffix}"
    save_animation(grasp(), anim)
    for name, camera in (("left.cam.json", left), ("right.cam.json", right)):
        (tmp_path / name).write_text(json.dumps(camera.to_json()), encoding="utf-8")
    status = main(["animate", "export", str(anim), "--out", str(out), *extra])
    captured = capsys.readouterr()
    return status, out, captured.out + captured.err


def with_cameras(tmp_path: Path) -> list[str]:
    return ["--left", str(tmp_path / "left.cam.json"), "--right", str(tmp_path / "right.cam.json")]


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_a_world_point_lands_where_the_calibrated_camera_puts_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], suffix: str
) -> None:
    status, out, printed = export(tmp_path, capsys, *with_cameras(tmp_path), suffix=suffix)
    assert status == 0, printed
    assert json.loads(printed)["cameras"] == ["camera_left", "camera_right"]
    cameras = read_gltf_cameras(out)
    assert set(cameras) == {"camera_left", "camera_right"}
    xyz = world_points()
    for node, camera in (("camera_left", LEFT), ("camera_right", RIGHT)):
        assert np.all(camera.depth(xyz) > 0)
        np.testing.assert_allclose(gltf_pixels(cameras[node], xyz), camera.project(xyz), rtol=0, atol=1e-6)
    sx, sy = cameras["camera_left"].extras["ndc_offset"]
    assert abs(sx) * 768 / 2 > 10 and abs(sy) * 576 / 2 > 10  # without the extras' shift it would be far off


def test_pal_field_cameras_export_their_shown_shape(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pal = [Camera(image_size=(768, 288), fov_deg=c.fov_deg, principal_point=(371.5, 151.25), euler_deg=c.euler_deg,
                  position=c.position, pixel_aspect=0.5) for c in (LEFT, RIGHT)]  # fmt: skip
    status, out, printed = export(tmp_path, capsys, *with_cameras(tmp_path), left=pal[0], right=pal[1])
    assert status == 0, printed
    cameras = read_gltf_cameras(out)
    xyz = world_points()
    for node, camera in zip(("camera_left", "camera_right"), pal, strict=True):
        assert cameras[node].aspect_ratio == pytest.approx(4 / 3, abs=1e-12)  # 768x288 of a 4:3 picture
        assert cameras[node].extras["pixel_aspect"] == 0.5
        np.testing.assert_allclose(gltf_pixels(cameras[node], xyz), camera.project(xyz), rtol=0, atol=1e-6)


def test_distortion_in_the_extras_reproduces_the_distorted_camera(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    distorted = Camera(image_size=(640, 480), fov_deg=45.0, principal_point=(300.0, 250.0), euler_deg=(0, 3, 0),
                       position=(-0.05, 0, -0.3), k1=-0.25, k2=0.08)  # fmt: skip
    status, out, printed = export(tmp_path, capsys, *with_cameras(tmp_path), left=distorted)
    assert status == 0, printed
    camera = read_gltf_cameras(out)["camera_left"]
    assert camera.extras["distortion"] == {"k1": -0.25, "k2": 0.08}
    xyz = world_points()
    gl = camera_points(camera, xyz)
    x, y = gl[:, 0] / -gl[:, 2], -gl[:, 1] / -gl[:, 2]  # normalised, in the OpenCV frame (y down)
    r2 = x * x + y * y
    scale = 1 + camera.extras["distortion"]["k1"] * r2 + camera.extras["distortion"]["k2"] * r2 * r2
    k = np.array(camera.extras["K"])
    pixels = np.column_stack([k[0, 0] * x * scale + k[0, 2], k[1, 1] * y * scale + k[1, 2]])
    np.testing.assert_allclose(pixels, distorted.project(xyz), rtol=0, atol=1e-6)
    assert np.abs(gltf_pixels(camera, xyz) - distorted.project(xyz)).max() > 1.0  # the pinhole alone is off


def test_perspective_and_extras_hold_the_intrinsics(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, printed = export(tmp_path, capsys, *with_cameras(tmp_path), "--znear-m", "0.1", "--zfar-m", "5")
    assert status == 0, printed
    doc, _ = read_gltf_animation(out)
    by_name = {camera["name"]: camera for camera in doc["cameras"]}
    left = by_name["left"]
    assert left["type"] == "perspective"
    # horizontal 40 degrees over 768 px: the vertical field over 576 px is 2 atan(576/768 tan 20 deg)
    assert left["perspective"]["yfov"] == pytest.approx(2 * math.atan(0.75 * math.tan(math.radians(20))), abs=1e-12)
    assert left["perspective"]["aspectRatio"] == pytest.approx(4 / 3, abs=1e-12)
    assert (left["perspective"]["znear"], left["perspective"]["zfar"]) == (0.1, 5.0)
    extras = left["extras"]
    assert extras["image_size"] == [768, 576] and extras["principal_point"] == [401.7, 266.2]
    np.testing.assert_allclose(extras["K"], LEFT.K, atol=1e-12)
    assert extras["distortion"] == {"k1": 0.0, "k2": 0.0} and extras["source"] == "left.cam.json"
    assert extras["fov_deg"] == 40.0 and by_name["right"]["extras"]["source"] == "right.cam.json"
    scene_nodes = [doc["nodes"][i]["name"] for i in doc["scenes"][doc.get("scene", 0)]["nodes"]]
    assert {"camera_left", "camera_right"} <= set(scene_nodes)
    scene = trimesh.load_scene(out)  # another glTF reader (it keeps one camera) sees the same pose
    assert scene.has_camera and scene.camera.name in ("left", "right")
    calibrated = LEFT if scene.camera.name == "left" else RIGHT
    np.testing.assert_allclose(scene.camera_transform, world_from_gltf_camera(calibrated), atol=1e-12)
    np.testing.assert_allclose(
        np.linalg.inv(scene.camera_transform), calibrated.opengl_view(), atol=1e-12
    )  # the camera model's own OpenGL view agrees


def test_without_cameras_the_file_is_what_it_was(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = export(tmp_path, capsys)
    assert status == 0
    plain, plain_channels = read_gltf_animation(out)
    assert "cameras" not in plain and read_gltf_cameras(out) == {}
    status, out, _ = export(tmp_path, capsys, *with_cameras(tmp_path))
    assert status == 0
    doc, channels = read_gltf_animation(out)
    camera_nodes = {i for i, node in enumerate(doc["nodes"]) if "camera" in node}
    assert camera_nodes == {len(doc["nodes"]) - 2, len(doc["nodes"]) - 1}  # appended after the model's nodes
    del doc["cameras"]
    doc["nodes"] = doc["nodes"][:-2]
    for scene in doc["scenes"]:
        scene["nodes"] = [i for i in scene["nodes"] if i not in camera_nodes]
    assert doc == plain
    assert channels.keys() == plain_channels.keys()


def test_camera_files_that_cannot_be_used_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = str(tmp_path / "nope.cam.json")
    (tmp_path / "bad.cam.json").write_text(json.dumps({"image_size": [640], "fov_deg": 40}), encoding="utf-8")
    (tmp_path / "text.cam.json").write_text("{not json", encoding="utf-8")
    left, right = str(tmp_path / "left.cam.json"), str(tmp_path / "right.cam.json")
    cases: list[tuple[list[str], list[str]]] = [
        (["--left", left], ["--left", "without --right", "both calibrated cameras or neither"]),
        (["--right", right], ["--right", "without --left"]),
        (["--left", left, "--right", missing], ["nope.cam.json", "file not found"]),
        (["--left", str(tmp_path / "bad.cam.json"), "--right", right], ["bad.cam.json", "image_size", "[640]"]),
        (["--left", str(tmp_path / "text.cam.json"), "--right", right], ["text.cam.json", "not valid JSON"]),
        (
            [*with_cameras(tmp_path), "--znear-m", "2", "--zfar-m", "1"],
            ["znear_m = 2.0", "zfar_m = 1.0", "0 < znear < zfar"],
        ),
        (["--zfar-m", "10"], ["--znear-m / --zfar-m: only with cameras"]),
    ]
    for extra, words in cases:
        status, out, printed = export(tmp_path, capsys, *extra)
        assert status == 1, extra
        assert printed.startswith("authoring animate: ") and printed.count("\n") == 1, printed
        assert all(word in printed for word in words), (extra, printed)
        assert not out.exists()  # refused before anything is written


def test_a_model_node_named_like_a_camera_is_refused() -> None:
    doc: dict[str, Any] = {"nodes": [{"name": "camera_left"}], "scenes": [{"nodes": [0]}]}
    with pytest.raises(AnimationError, match="already has a node named 'camera_left'"):
        add_cameras(doc, CameraExport(cameras={"left": LEFT}))
