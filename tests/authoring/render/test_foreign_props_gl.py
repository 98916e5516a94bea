"""glTF props made by another tool (trimesh) render as the file says, or are refused in one line.

The hypothesis test builds trimesh scenes of random primitives (sphere, box, cylinder) with random
looks (no material, vertex colours, a base colour factor, a base colour texture times a factor), each
under a parent node with a random rotation and translation, exports them to .glb, renders them
unlit through two cameras and checks the pixels against what trimesh and numpy say independently:
each object's colour (glTF's product of factor and vertex colour, both linear, and texture, sRGB-encoded,
computed here in linear light and encoded as the render is) at its centroid's projection (trimesh's centroid placed by trimesh's node transforms, projected
by `Camera.project`) in both eyes, and every drawn pixel inside the projected bounds of the objects.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from PIL import Image

from authoring.cli import main
from authoring.geometry.camera import Camera
from authoring.model.gltf_io import pack_glb, unpack_glb
from authoring.render.job import prepare
from authoring.render.pipeline import render_frames
from authoring.render.scene import load_scene
from tests.authoring.render.scenes import point_at_pixel, write_cameras, write_pose

pytestmark = pytest.mark.gl

EYE = (160, 96)
DEPTH_M = 0.45
SLOTS_PX = ((36.0, 34.0), (80.0, 62.0), (124.0, 34.0))  # where the objects' centres go in the left eye
LOOKS = ("none", "vertex", "factor", "texture")
SHAPES = ("sphere", "box", "cylinder")
TOP, BOTTOM = (230, 40, 20), (20, 60, 230)  # the texture's halves; the texture coordinates sample the top
COLOUR_TOLERANCE = 3  # of 255: 8-bit storage and the sRGB curve's rounding


def _linear(srgb: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)


def _srgb(linear: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.where(linear <= 0.0031308, linear * 12.92, 1.055 * linear ** (1 / 2.4) - 0.055)


def _cameras() -> tuple[Camera, Camera]:
    return tuple(  # type: ignore[return-value]
        Camera.looking_at((side * 0.03, 0.0, DEPTH_M), (0.0, 0.0, 0.0), image_size=EYE, fov_deg=40.0)
        for side in (-1.0, 1.0)
    )


def _primitive(shape: str, size_m: float) -> trimesh.Trimesh:
    if shape == "sphere":
        return trimesh.creation.icosphere(subdivisions=2, radius=size_m)
    if shape == "box":
        return trimesh.creation.box(extents=(1.6 * size_m, 1.4 * size_m, 1.2 * size_m))
    return trimesh.creation.cylinder(radius=size_m, height=1.5 * size_m, sections=16)


def _dress(mesh: trimesh.Trimesh, look: str, rgb: NDArray[np.uint8], rng: np.random.Generator) -> NDArray[np.float64]:
    """Give `mesh` the look; returns the sRGB colour (0..1) glTF says its every point has."""
    count = len(mesh.vertices)
    if look == "none":
        return np.array([0.8, 0.8, 0.8])  # the renderer's grey for a mesh without a colour
    # glTF's vertex colours and factors are linear light, its textures sRGB-encoded; the render is sRGB.
    if look == "vertex":
        mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=np.tile([*rgb, 255], (count, 1)).astype(np.uint8))
        return _srgb(rgb / 255.0)
    if look == "factor":
        mesh.visual = trimesh.visual.TextureVisuals(
            material=trimesh.visual.material.PBRMaterial(baseColorFactor=[*rgb, 255])
        )
        return _srgb(rgb / 255.0)
    image = np.zeros((16, 16, 3), dtype=np.uint8)
    image[:8], image[8:] = TOP, BOTTOM  # the image's top rows first
    # texture coordinates (v up from the bottom) in the top half, away from its edge
    uv = np.column_stack([rng.uniform(0.3, 0.7, count), rng.uniform(0.7, 0.85, count)])
    material = trimesh.visual.material.PBRMaterial(baseColorFactor=[*rgb, 255], baseColorTexture=Image.fromarray(image))
    mesh.visual = trimesh.visual.TextureVisuals(uv=uv, material=material)
    return _srgb(rgb / 255.0 * _linear(np.array(TOP) / 255.0))


def _rotation(rng: np.random.Generator) -> NDArray[np.float64]:
    q = rng.normal(size=4)
    return trimesh.transformations.quaternion_matrix(q / np.linalg.norm(q))


def _write_prop(folder: Path, objects: list[tuple[str, str]], seed: int) -> tuple[Path, list[NDArray[np.float64]]]:
    """props/prop.glb (and its DOF table without DOFs): `objects` (shape, look) in the slots; their colours."""
    rng = np.random.default_rng(seed)
    left, _ = _cameras()
    scene = trimesh.Scene()
    colours = []
    for k, (shape, look) in enumerate(objects):
        mesh = _primitive(shape, float(rng.uniform(0.008, 0.012)))
        colours.append(_dress(mesh, look, rng.integers(40, 240, 3).astype(np.uint8), rng))
        world_from_parent = _rotation(rng)
        world_from_parent[:3, 3] = rng.uniform(-0.05, 0.05, 3)
        world_from_child = _rotation(rng)
        world_from_child[:3, 3] = point_at_pixel(left, *SLOTS_PX[k], DEPTH_M)
        scene.graph.update(frame_from=scene.graph.base_frame, frame_to=f"holder{k}", matrix=world_from_parent)
        scene.add_geometry(mesh, node_name=f"object{k}", geom_name=f"mesh{k}", parent_node_name=f"holder{k}",
                           transform=np.linalg.inv(world_from_parent) @ world_from_child)  # fmt: skip
    (folder / "props").mkdir(parents=True, exist_ok=True)
    glb = folder / "props" / "prop.glb"
    glb.write_bytes(scene.export(file_type="glb"))
    (folder / "props" / "prop.dofs.toml").write_text('schema_version = 1\nname = "prop"\n', encoding="utf-8")
    return glb, colours


def _scene(folder: Path, model: str = "props/prop.glb") -> Path:
    write_cameras(folder, *_cameras())
    write_pose(folder / "prop.pose.json", [0.0, 0.0, 0.0])
    text = (
        "schema_version = 1\n[output]\nfps = 50\nframes = 1\nmsaa = 1\nbackground_rgb = [0.0, 0.0, 0.0]\n"
        '[cameras]\nleft = "left.cam.json"\nright = "right.cam.json"\n'
        f'[[actor]]\nmodel = "{model}"\npose = "prop.pose.json"\nmaterial = {{ shading = "unlit" }}\n'
    )
    path = folder / "SCENE.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _placed(glb: Path) -> list[trimesh.Trimesh]:
    """Each object of the file in world coordinates, as trimesh places it (its own reading of the file)."""
    loaded = trimesh.load_scene(glb, process=False)
    out = []
    for node in sorted(loaded.graph.nodes_geometry):
        matrix, geom_name = loaded.graph.get(node)
        out.append(loaded.geometry[geom_name].copy().apply_transform(matrix))
    return out


def _projected_box(camera: Camera, mesh: trimesh.Trimesh, margin_px: float = 2.0) -> tuple[int, int, int, int]:
    uv = camera.project(trimesh.bounds.corners(mesh.bounds))
    low, high = np.floor(uv.min(axis=0) - margin_px), np.ceil(uv.max(axis=0) + margin_px)
    return int(low[0]), int(low[1]), int(high[0]) + 1, int(high[1]) + 1


objects = st.lists(st.tuples(st.sampled_from(SHAPES), st.sampled_from(LOOKS)), min_size=1, max_size=3)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(objects=objects, seed=st.integers(0, 2**16))
def test_trimesh_scenes_of_any_look_render_where_and_as_trimesh_says(
    gl_ctx: Any, tmp_path_factory: pytest.TempPathFactory, objects: list[tuple[str, str]], seed: int
) -> None:
    folder = tmp_path_factory.mktemp("prop")
    glb, colours = _write_prop(folder, objects, seed)
    job = prepare(load_scene(_scene(folder)))
    eyes = next(render_frames(job, 0, 1))
    placed = _placed(glb)
    assert len(placed) == len(objects)
    for camera, image in zip(_cameras(), eyes, strict=True):
        drawn = image.max(axis=2) > 0
        inside = np.zeros_like(drawn)
        for mesh, colour in zip(placed, colours, strict=True):
            u, v = np.round(camera.project(mesh.centroid[None])[0]).astype(int)
            expected = np.round(colour * 255)
            assert np.abs(image[v, u].astype(float) - expected).max() <= COLOUR_TOLERANCE, (u, v, image[v, u], expected)
            u0, v0, u1, v1 = _projected_box(camera, mesh)
            inside[max(0, v0) : v1, max(0, u0) : u1] = True
            assert drawn[max(0, v0) : v1, max(0, u0) : u1].sum() > 0
        assert drawn.sum() > 0 and not (drawn & ~inside).any(), "pixels drawn outside every object's projected bounds"


def _ball(folder: Path) -> Path:
    """What a lab exports from trimesh: an icosphere, no material, with a DOF table without DOFs."""
    (folder / "props").mkdir(parents=True, exist_ok=True)
    trimesh.creation.icosphere(subdivisions=3, radius=0.02).export(folder / "props" / "ball.glb")
    (folder / "props" / "ball.dofs.toml").write_text('schema_version = 1\nname = "ball"\n', encoding="utf-8")
    return folder / "props" / "ball.glb"


def test_a_trimesh_ball_without_material_renders_grey(
    gl_ctx: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _ball(tmp_path)
    scene = _scene(tmp_path, "props/ball.glb")
    assert main(["render", str(scene), "--preview", str(tmp_path / "look.png")]) == 0, capsys.readouterr().err
    left = next(render_frames(prepare(load_scene(scene)), 0, 1))[0]
    u, v = np.round(_cameras()[0].project(np.zeros((1, 3)))[0]).astype(int)
    assert tuple(left[v, u]) == (204, 204, 204)  # 0.8 grey, unlit


def _points_only(folder: Path) -> Path:
    scene = trimesh.Scene()
    scene.add_geometry(trimesh.PointCloud(np.random.default_rng(0).uniform(-0.01, 0.01, (20, 3))), geom_name="dots")
    (folder / "props").mkdir(parents=True, exist_ok=True)
    (folder / "props" / "prop.glb").write_bytes(scene.export(file_type="glb"))
    (folder / "props" / "prop.dofs.toml").write_text('schema_version = 1\nname = "prop"\n', encoding="utf-8")
    return folder / "props" / "prop.glb"


def _texture_without_uv(folder: Path) -> Path:
    """A textured box whose primitive lost its TEXCOORD_0 (the JSON edited, the buffer kept)."""
    glb, _ = _write_prop(folder, [("box", "texture")], seed=1)
    doc, binary = unpack_glb(glb.read_bytes())
    for mesh in doc["meshes"]:
        for primitive in mesh["primitives"]:
            del primitive["attributes"]["TEXCOORD_0"]
    glb.write_bytes(pack_glb(doc, binary))
    return glb


@pytest.mark.parametrize(
    ("make", "lacks"),
    [
        (_points_only, "no triangle mesh to draw, only PointCloud 'dots'"),
        (_texture_without_uv, "it has a baseColor texture but no texture coordinates (TEXCOORD_0)"),
    ],
    ids=["points only", "texture without texture coordinates"],
)
def test_a_prop_the_renderer_cannot_draw_is_one_line_naming_the_file_and_what_it_lacks(
    gl_ctx: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str], make: Any, lacks: str
) -> None:
    glb = make(tmp_path)
    scene = _scene(tmp_path)
    status = main(["render", str(scene), "--preview", str(tmp_path / "look.png")])
    err = capsys.readouterr().err
    assert status == 1 and err.count("\n") == 1 and "Traceback" not in err, err
    assert str(glb) in err and lacks in err, err
    assert not (tmp_path / "look.png").exists()
