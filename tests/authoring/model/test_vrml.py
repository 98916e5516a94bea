"""The VRML97 subset reader on hand-written samples."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from authoring.errors import ModelError
from authoring.model.fk import Kinematics
from authoring.model.library import load_model
from authoring.model.vrml import load_vrml, parse_vrml, vrml_graph

FINGER = """#VRML V2.0 utf8
# A two-segment finger; units are metres.
WorldInfo { title "test finger" info [ "not in the subset: skipped" ] }
DEF palm Transform {
  translation 0.01 0 0
  children [
    Shape {
      appearance Appearance { material DEF skin Material { diffuseColor 0.9 0.7 0.6 transparency 0.25 } }
      geometry Box { size 0.08 0.02 0.1 }
    }
    DEF knuckle Transform {
      translation 0 0.05 0          # the joint frame sits at translation + center
      rotation 0 0 1 1.5707963267948966
      center 0 0.01 0
      children [
        Shape {
          appearance Appearance { material USE skin }
          geometry IndexedFaceSet {
            coord DEF pts Coordinate { point [ 0 0 0, 0.01 0 0, 0 0.01 0, 0 0 0.01 ] }
            coordIndex [ 0 2 1 -1, 0 1 3 -1, 1 2 3 -1, 0 3 2 -1 ]
          }
        }
        DEF tip Transform { translation 0 0.03 0 }
      ]
    }
  ]
}
ROUTE clock.fraction_changed TO mover.set_fraction
"""


def test_nodes_transforms_and_shapes() -> None:
    graph = vrml_graph(parse_vrml(FINGER, source="finger"), source="finger")
    assert graph.names == ("palm", "knuckle", "knuckle__post", "tip")
    assert [n.parent for n in graph.nodes] == [None, "palm", "knuckle", "knuckle__post"]
    palm = graph.node("palm")
    assert palm.mesh is not None and len(palm.mesh.vertices_m) == 8
    assert palm.mesh.color_rgba == pytest.approx((0.9, 0.7, 0.6, 0.75))
    np.testing.assert_allclose(graph.node("knuckle").parent_from_node[:3, 3], [0, 0.06, 0])  # T + C
    np.testing.assert_allclose(graph.node("knuckle__post").parent_from_node[:3, 3], [0, -0.01, 0])  # -C
    post = graph.node("knuckle__post")
    assert post.mesh is not None and post.mesh.faces.shape == (4, 3)  # USE'd material, triangles as given
    world = graph.rest_world()
    # tip: T + C + R(90 deg about z) (-C + (0, 0.03, 0)) = (0.01, 0.06, 0) + Rz (0, 0.02, 0) = (0.01 - 0.02, 0.06, 0)
    np.testing.assert_allclose(world[graph.index("tip"), :3, 3], [-0.01, 0.06, 0.0], atol=1e-15)


def test_a_vrml_model_with_a_dof_table_is_posed_by_the_kinematics(tmp_path: Path) -> None:
    (tmp_path / "finger.wrl").write_text(FINGER, encoding="utf-8")
    (tmp_path / "finger.dofs.toml").write_text(
        'schema_version = 1\nname = "finger"\ntips = ["tip"]\n[[dof]]\nname = "bend"\nnode = "knuckle"\n'
        "axis = [0.0, 0.0, 1.0]\nmin_deg = -90.0\nmax_deg = 90.0\nrest_deg = 0.0\nsigma_deg = 30.0\n",
        encoding="utf-8",
    )
    model = load_model(tmp_path / "finger.wrl")
    tip = Kinematics(model).tips([-0.5 * math.pi])[0, 0]
    # bending back by the rest rotation points the segment along +y from the centre: (0.01, 0.06 + 0.02, 0)
    np.testing.assert_allclose(tip, [0.01, 0.08, 0.0], atol=1e-15)


def test_scale_goes_to_a_child_so_joints_stay_rigid() -> None:
    text = "#VRML V2.0 utf8\nDEF j Transform { scale 2 1 1 children [ Shape { geometry Sphere { radius 0.01 } } ] }"
    graph = vrml_graph(parse_vrml(text))
    np.testing.assert_allclose(graph.node("j").parent_from_node, np.eye(4))
    np.testing.assert_allclose(np.diag(graph.node("j__post").parent_from_node), [2, 1, 1, 1])


def test_groups_use_instancing_primitives_and_several_shapes() -> None:
    text = """#VRML V2.0 utf8
    DEF seg Group { children [ Shape { geometry Cylinder { radius 0.01 height 0.04 } }
                               Shape { geometry Cone { bottomRadius 0.01 height 0.02 } } ] }
    Transform { translation 1 0 0 children [ USE seg ] }
    Switch { whichChoice 1 choice [ Group { } DEF chosen Group { } ] }
    """
    graph = vrml_graph(parse_vrml(text))
    assert graph.names == (
        "seg",
        "seg_shape0",
        "seg_shape1",
        "Transform_1",
        "seg_use2",
        "seg_use2_shape0",
        "seg_use2_shape1",
        "Switch_1",
        "chosen",
    )
    cyl = graph.node("seg_shape0").mesh
    assert cyl is not None
    extent = cyl.vertices_m.max(axis=0) - cyl.vertices_m.min(axis=0)
    np.testing.assert_allclose(extent, [0.02, 0.04, 0.02], atol=1e-3)  # VRML cylinders run along +y


def test_files_are_read_and_errors_name_the_line(tmp_path: Path) -> None:
    path = tmp_path / "f.wrl"
    path.write_text(FINGER, encoding="utf-8")
    assert "tip" in load_vrml(path)
    cases = [
        ("#VRML V1.0 ascii\nSeparator { }", "VRML 1.0 is not supported"),
        ("Transform { }", "expected the header '#VRML V2.0 utf8'"),
        ("#VRML V2.0 utf8\nPROTO Finger [ ] { Group { } }", "line 2: PROTO is outside the supported VRML subset"),
        ("#VRML V2.0 utf8\nTransform { children [ USE nothing ] }", "line 2: USE 'nothing' before any DEF"),
        (
            "#VRML V2.0 utf8\nTransform {\n translation 1 2 }",
            "line 2: Transform.translation = \\[1.0, 2.0\\]: expected 3 numbers",
        ),
        ("#VRML V2.0 utf8\nTransform { translation 0 0 0", "unexpected end of file"),
        (
            "#VRML V2.0 utf8\nShape { geometry IndexedFaceSet { coord Coordinate { point [ 0 0 0 ] } coordIndex [ 0 1 2 ] } }",
            "index 1 but only 1 points",
        ),
        ("#VRML V2.0 utf8\nWorldInfo { }", "no Transform, Group or Shape nodes found"),
        ("#VRML V2.0 utf8\nGroup { children [ ' ] }", "unexpected character"),
    ]
    for text, message in cases:
        path.write_text(text, encoding="utf-8")
        with pytest.raises(ModelError, match=message):
            load_vrml(path)
