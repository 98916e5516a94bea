"""SCENE.toml: what is read, what defaults to what, and every kind of bad key refused by file/section/key."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

from authoring.errors import RenderError
from authoring.render.example import write_example_scene
from authoring.render.scene import load_scene

BASE = """schema_version = 1
[output]
fps = 50
[cameras]
left = "l.json"
right = "r.json"
[[actor]]
model = "hand-right"
animation = "a.json"
"""


def _scene(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "SCENE.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_the_example_scene_reads_with_its_paths_beside_it(tmp_path: Path) -> None:
    scene = load_scene(write_example_scene(tmp_path, frames=10))
    assert scene.cameras is not None and scene.cameras.left == tmp_path / "left.cam.json"
    assert [a.name for a in scene.actors] == ["hand", "ball"]
    assert (
        scene.actors[0].animation == tmp_path / "grasp.anim.json"
        and scene.actors[1].pose == tmp_path / "ball.pose.json"
    )
    assert scene.actors[1].material.base_rgb == (0.35, 0.55, 0.85) and scene.actors[1].material.roughness == 0.4
    assert scene.output.eye_size == (768, 288) and scene.output.msaa == 4 and scene.output.codec == "mjpeg"
    assert scene.output.fps == 50 and scene.output.frames is None  # the length: the animation's


def test_output_display_and_materials_are_read(tmp_path: Path) -> None:
    text = """schema_version = 1
[output]
fps = "30000/1001"
frames = 12
eye_size = [640, 240]
display_aspect = "4/3"
codec = "ffv1"
msaa = 2
[cameras.display]
interocular_m = 0.06
screen_size_m = [0.8, 0.3]
distance_m = 1.2
[light]
direction = [0, 1, 0]
frame = "world"
[[actor]]
name = "prop"
model = "props/cup.glb"
pose = "cup.pose.json"
material = { base_rgb = [1, 0, 0], shading = "unlit", texture = "t.png" }
[actor.node_materials]
"r_*" = { metallic = 1.0 }
[variant]
speed = 0.5
label = "slow"
"""
    scene = load_scene(_scene(tmp_path, text))
    assert scene.output.fps == Fraction(30000, 1001) and scene.output.frames == 12
    assert scene.output.display_aspect == Fraction(4, 3) and scene.output.codec == "ffv1" and scene.output.msaa == 2
    assert scene.display is not None and scene.display.head_m == (0.0, 0.0, 0.0) and scene.cameras is None
    assert scene.light.frame == "world" and scene.light.direction == (0.0, 1.0, 0.0)
    actor = scene.actors[0]
    assert actor.model == str(tmp_path / "props/cup.glb")  # a file, relative to the scene
    assert actor.material.shading == "unlit" and actor.material.texture == tmp_path / "t.png"
    assert actor.node_materials[0][0] == "r_*" and actor.node_materials[0][1].metallic == 1.0
    assert dict(scene.variant) == {"speed": 0.5, "label": "slow"}
    assert actor.skinning == "linear"  # the default; `skinning = "dual-quaternion"` picks the other blend


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("fps = 50\n", "fps = 50\nfsp = 50\n"), r"\[output\]: unknown key 'fsp'"),
        (("fps = 50\n", "fps = 50\nmsaa = 3\n"), r"\[output\] msaa = 3: expected 1, 2 or 4"),
        (("fps = 50\n", 'fps = 50\ncodec = "vp9"\n'), r"codec = 'vp9': expected one of mjpeg, ffv1, h264"),
        (
            ("fps = 50\n", "fps = 50\neye_size = [4, 4]\n"),
            r"eye_size = \[4, 4\]: expected \[width, height\], each from 8",
        ),
        (("fps = 50", "fps = 0"), r"fps = 0: expected a frame rate from 1 to 1000"),
        (
            ("fps = 50\n", "fps = 50\nbackground_rgb = [2, 0, 0]\n"),
            r"background_rgb = \[2, 0, 0\]: expected \[red, green, blue\], each from 0 to 1",
        ),
        (
            ("fps = 50\n", 'fps = 50\nbackground_rgb = [0, 0, 0]\nbackground_stimulus = "rec"\n'),
            "choose one background",
        ),
        (
            ("fps = 50\n", 'fps = 50\nbackground_layout = "side-by-side"\n'),
            "background_layout = 'side-by-side': expected no background_layout without background_stimulus",
        ),
        (
            ('animation = "a.json"', 'animation = "a.json"\npose = "p.json"'),
            r"\[actor #1\]: expected exactly one of animation",
        ),
        (('animation = "a.json"', ""), r"\[actor #1\]: expected exactly one of animation"),
        (
            ('model = "hand-right"', 'model = "hand-right"\nmaterial = { roughness = 2 }'),
            r"\[actor #1.material\] roughness = 2: expected a finite number in \[0, 1\]",
        ),
        (
            ('model = "hand-right"', 'model = "hand-right"\nmaterial = { shading = "glossy" }'),
            "shading = 'glossy': expected one of lit, unlit",
        ),
        (
            ('model = "hand-right"', 'model = "hand-right"\nskinning = "dqs"'),
            r"\[actor #1\] skinning = 'dqs': expected one of linear, dual-quaternion",
        ),
        (
            ('right = "r.json"', 'right = "r.json"\n[cameras.display]\ninterocular_m = 0.06'),
            r"\[cameras\]: expected either left and right",
        ),
        (
            ('right = "r.json"', 'right = "r.json"\nnear_m = 5\nfar_m = 1'),
            r"\[cameras\] near_m = 5: expected a distance less than far_m = 1",
        ),
        (("schema_version = 1", "schema_version = 2"), "schema_version = 2: expected 1"),
        (
            ("[[actor]]", "[variant]\nnested = { a = 1 }\n[[actor]]"),
            r"\[variant\] nested = .*: expected a string, a number or a boolean",
        ),
    ],
)
def test_bad_keys_are_refused_naming_file_section_and_key(
    tmp_path: Path, change: tuple[str, str], message: str
) -> None:
    path = _scene(tmp_path, BASE.replace(*change, 1))
    with pytest.raises(RenderError, match=message) as caught:
        load_scene(path)
    assert str(path) in str(caught.value)


def test_a_scene_states_its_frame_rate(tmp_path: Path) -> None:
    """No hidden default: neither the animations' rate nor any other is taken for a scene without fps."""
    path = _scene(tmp_path, BASE.replace("fps = 50\n", "eye_size = [64, 24]\n"))
    with pytest.raises(RenderError) as caught:
        load_scene(path)
    assert str(caught.value) == (
        f"scene '{path}' [output]: missing key 'fps'; expected a frame rate from 1 to 1000, e.g. 50 or '30000/1001'"
    )
    path = _scene(tmp_path, BASE.replace("[output]\nfps = 50\n", ""))
    with pytest.raises(RenderError) as caught:
        load_scene(path)
    assert str(caught.value) == (
        f"scene '{path}': missing key 'output'; expected an [output] table with fps = ... (stereo pairs per second)"
    )


def test_a_scene_needs_cameras_and_actors_with_unique_names(tmp_path: Path) -> None:
    no_cameras = 'schema_version = 1\n[output]\nfps = 50\n[[actor]]\nmodel = "ball"\npose = "p.json"\n'
    with pytest.raises(RenderError, match=r"missing key 'cameras'"):
        load_scene(_scene(tmp_path, no_cameras))
    no_actor = BASE.split("[[actor]]")[0]
    with pytest.raises(
        RenderError, match=r"missing key 'actor'; expected an array of 1 to 64 items, each an \[\[actor\]\] table"
    ):
        load_scene(_scene(tmp_path, no_actor))
    twice = BASE + '[[actor]]\nmodel = "hand-right"\npose = "p.json"\n'
    with pytest.raises(RenderError, match=r"\[actor #2\] name = 'hand-right': expected a unique actor name"):
        load_scene(_scene(tmp_path, twice))


def test_unreadable_files_are_one_clear_error(tmp_path: Path) -> None:
    with pytest.raises(RenderError, match="missing.toml': file not found"):
        load_scene(tmp_path / "missing.toml")
    with pytest.raises(RenderError, match="not valid TOML"):
        load_scene(_scene(tmp_path, "schema_version = = 1"))
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(RenderError, match="not UTF-8 text"):
        load_scene(path)
