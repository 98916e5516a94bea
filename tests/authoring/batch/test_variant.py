"""A variant built in memory (no GL): the motion warp, the warp curve and the retargeting it asks
for, applied in that order to the base animation, and the scene it renders with."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from authoring.animation.io import load_animation
from authoring.animation.warp import warp_time
from authoring.batch.run import plan_batch
from authoring.batch.spec import load_batch_spec
from authoring.batch.variant import build_variant
from authoring.errors import BatchError
from authoring.export import write_stimulus
from authoring.render.example import write_example_scene
from authoring.render.scene import load_scene
from protocol.testpattern import iter_stereo_frames

SPEC = """\
schema_version = 1
scene = "scene/SCENE.toml"
[[time]]
name = "late"
curve = [[0.0, 0.0], [0.3, 0.05], [0.4, 0.38]]
curve_kind = "linear"
[[motion]]
name = "wide"
dofs = ["r_index_flexion1"]
offsets_deg = [[0.1, 0.0], [0.2, 10.0], [0.3, 0.0]]
[[model]]
name = "left"
model = "hand-left"
rename_prefix = ["r_", "l_"]
[[material]]
name = "blue"
base_rgb = [0.2, 0.3, 0.9]
"""


@pytest.fixture
def spec(tmp_path: Path) -> Path:
    write_example_scene(tmp_path / "scene", frames=20)
    path = tmp_path / "v.toml"
    path.write_text(SPEC, encoding="utf-8")
    return path


def test_motion_then_time_then_retarget_and_the_scene_that_renders_it(spec: Path, tmp_path: Path) -> None:
    (variant,) = load_batch_spec(spec).variants
    assert variant.id == "v-late-wide-left-blue"
    scene = load_scene(tmp_path / "scene" / "SCENE.toml")
    base = load_animation(tmp_path / "scene" / "grasp.anim.json")
    varied, animation, actor, report = build_variant(scene, variant, None)
    assert actor == "hand" and animation.model == "hand-left"
    assert animation.frame_count == 21 and animation.fps == base.fps  # the curve's 0.4 s at 50 fps
    assert set(animation.dofs) == {"l_" + name[2:] for name in base.dofs}
    # new time 0.3 s shows old time 0.05 s; the motion warp's peak, at old 0.2 s, is seen where the curve maps to it
    old = base.dofs["r_middle_flexion2"].sample([0.05])[0]
    assert animation.dofs["l_middle_flexion2"].sample([0.3])[0] == pytest.approx(old, abs=1e-9)
    # the displacement (10 deg at old 0.2 s) is applied before the time warp: it peaks where the curve
    # shows old 0.2 s, at new 0.3 + (0.2 - 0.05) / 3.3 s
    timed, _ = warp_time(base, [(0.0, 0.0), (0.3, 0.05), (0.4, 0.38)], curve="linear")
    frames = np.arange(animation.frame_count) / animation.fps
    added = animation.dofs["l_index_flexion1"].sample(frames) - timed.dofs["r_index_flexion1"].sample(frames)
    assert abs(frames[np.argmax(added)] - (0.3 + 0.15 / 3.3)) <= 0.5 / animation.fps
    assert math.degrees(added.max()) == pytest.approx(10.0, abs=1.0)  # new frames sample old time 66 ms apart
    assert report.startswith("16 mapped; 9 at rest; 0 dropped")
    hand = varied.actors[0]
    assert hand.model == "hand-left" and hand.material.base_rgb == (0.2, 0.3, 0.9) and hand.node_materials == ()
    assert varied.output.frames is None and varied.path == scene.path  # renders its whole length; hashes the real file
    assert varied.variant["time"] == "late" and varied.variant["time_curve"] == "0:0,0.3:0.05,0.4:0.38"
    assert varied.variant["retarget"] == report and varied.variant["material"] == "blue"
    assert np.array_equal(load_animation(tmp_path / "scene" / "grasp.anim.json").dofs["r_index_flexion1"].values_rad,
                          base.dofs["r_index_flexion1"].values_rad)  # the user's file is untouched  # fmt: skip


def test_a_variant_that_cannot_be_built_names_itself_and_the_problem(spec: Path, tmp_path: Path) -> None:
    spec.write_text(SPEC.replace("r_index_flexion1", "r_index_flexion9"), encoding="utf-8")
    (variant,) = load_batch_spec(spec).variants
    with pytest.raises(BatchError, match="variant 'v-late-wide-left-blue': motion warp: dof 'r_index_flexion9'"):
        build_variant(load_scene(tmp_path / "scene" / "SCENE.toml"), variant, None)
    with pytest.raises(BatchError, match="no actor 'ball' to vary"):
        build_variant(load_scene(tmp_path / "scene" / "SCENE.toml"), variant, "ball")


def test_the_plan_refuses_a_motion_dof_the_model_lacks_before_any_worker_starts(spec: Path, tmp_path: Path) -> None:
    spec.write_text(SPEC.replace("r_index_flexion1", "r_index_flexion9"), encoding="utf-8")
    with pytest.raises(BatchError) as caught:
        plan_batch(load_batch_spec(spec), tmp_path / "stimuli")
    assert str(spec) in str(caught.value) and "[[motion]] 'wide' dofs: 'r_index_flexion9' is not a DOF" in str(
        caught.value
    )
    assert not (tmp_path / "stimuli").exists()


def test_a_stimulus_no_batch_made_is_never_replaced(spec: Path, tmp_path: Path) -> None:
    pairs = list(iter_stereo_frames(2, 64, 48))
    catalog = tmp_path / "stimuli"
    write_stimulus(
        catalog, "v-late-wide-left-blue", [p[0] for p in pairs], [p[1] for p in pairs], fps=25, catalog=catalog
    )
    with pytest.raises(BatchError, match="holds a stimulus 'v-late-wide-left-blue' that no batch made"):
        plan_batch(load_batch_spec(spec), catalog)
