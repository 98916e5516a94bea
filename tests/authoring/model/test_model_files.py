"""DOF tables in TOML, models through glTF, and finding models by name or file."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from authoring.errors import ModelError
from authoring.model.dofs import load_dof_table, save_dof_table
from authoring.model.fk import Kinematics
from authoring.model.gltf_io import load_graph, save_graph
from authoring.model.library import load_model, save_model

TABLE = """schema_version = 1
name = "finger"
graph = "finger.glb"
sources = ["made up for a test"]
tips = ["tip"]

[[dof]]
name = "bend"
node = "joint"
axis = [2.0, 0.0, 0.0]
min_deg = -10.0
max_deg = 90.0
rest_deg = 20.0
sigma_deg = 45.0
"""


def write(tmp_path: Path, text: str, name: str = "finger.dofs.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_table_reads_degrees_into_radians_and_normalises_axes(tmp_path: Path) -> None:
    table = load_dof_table(write(tmp_path, TABLE))
    d = table.dofs[0]
    assert d.axis == (1.0, 0.0, 0.0)
    assert (d.min_rad, d.max_rad, d.rest_rad, d.sigma_rad) == pytest.approx(
        tuple(math.radians(x) for x in (-10, 90, 20, 45))
    )
    assert table.graph == "finger.glb" and table.tips == ("tip",)


def test_table_round_trips_through_toml(tmp_path: Path) -> None:
    hand = load_model("hand-right")
    save_dof_table(hand.dofs, tmp_path / "h.dofs.toml")
    back = load_dof_table(tmp_path / "h.dofs.toml")
    assert back.names == hand.dofs.names and back.tips == hand.tips and back.sources == hand.dofs.sources
    for a, b in zip(back.dofs, hand.dofs.dofs, strict=True):
        assert a.node == b.node and a.axis == pytest.approx(b.axis)
        assert (a.min_rad, a.max_rad, a.rest_rad, a.sigma_rad) == pytest.approx(
            (b.min_rad, b.max_rad, b.rest_rad, b.sigma_rad)
        )


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("schema_version = 1", "schema_version = 2"), "schema_version = 2: expected 1"),
        (('name = "finger"', 'name = "finger"\ncolour = 3'), "unknown key 'colour'"),
        (("sigma_deg = 45.0", "sigma_deg = 45.0\nstiffness = 1"), "unknown key 'stiffness'"),
        (("min_deg = -10.0", "min_deg = 95.0"), r"expected min < max"),
        (("rest_deg = 20.0", "rest_deg = 120.0"), r"rest .* expected within"),
        (("sigma_deg = 45.0", "sigma_deg = 0.0"), r"sigma 0.0 rad: expected > 0"),
        (('node = "joint"\n', ""), "missing key 'node'"),
        (("min_deg = -10.0", "min_deg = -10.0\nmin_rad = 0.1"), "exactly one of min_deg or min_rad"),
        (("axis = [2.0, 0.0, 0.0]", "axis = [0.0, 0.0, 0.0]"), "expected a non-zero finite 3-vector"),
    ],
)
def test_bad_tables_are_refused_naming_file_and_key(tmp_path: Path, edit: tuple[str, str], message: str) -> None:
    path = write(tmp_path, TABLE.replace(*edit))
    with pytest.raises(ModelError, match=message) as info:
        load_dof_table(path)
    assert "finger.dofs.toml" in str(info.value)


def test_invalid_toml_is_one_clear_error(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="invalid TOML"):
        load_dof_table(write(tmp_path, "schema_version = = 1"))


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_model_round_trips_through_gltf(tmp_path: Path, suffix: str) -> None:
    hand = load_model("hand-right")
    graph_path, table_path = save_model(hand, tmp_path / f"hand{suffix}")
    assert table_path.name == "hand.dofs.toml"
    for spec in (graph_path, table_path):
        back = load_model(spec)
        assert back.graph.names == hand.graph.names
        assert [n.parent for n in back.graph.nodes] == [n.parent for n in hand.graph.nodes]
        for a, b in zip(back.graph.nodes, hand.graph.nodes, strict=True):
            np.testing.assert_allclose(a.parent_from_node, b.parent_from_node, atol=1e-7)
            assert (a.mesh is None) == (b.mesh is None)
            if a.mesh is not None and b.mesh is not None:
                np.testing.assert_allclose(a.mesh.vertices_m, b.mesh.vertices_m, atol=1e-7)
                np.testing.assert_array_equal(a.mesh.faces, b.mesh.faces)
                np.testing.assert_allclose(a.mesh.color_rgba, b.mesh.color_rgba, atol=1 / 255)
        q = np.random.default_rng(2).uniform(*hand.dofs.limits())
        np.testing.assert_allclose(Kinematics(back).tips(q), Kinematics(hand).tips(q), atol=1e-7)


def test_graph_alone_round_trips_and_keeps_sibling_order(tmp_path: Path) -> None:
    grip = load_model("gripper")
    save_graph(grip.graph, tmp_path / "g.glb")
    assert load_graph(tmp_path / "g.glb").names == grip.graph.names


def test_finding_models_explains_what_is_wrong(tmp_path: Path) -> None:
    with pytest.raises(
        ModelError, match=r"no such file, and not a built-in model \(hand-right, hand-left, gripper, ball\)"
    ):
        load_model("hand-middle")
    (tmp_path / "x.glb").write_bytes(b"not a glb")
    with pytest.raises(ModelError, match="no dof table 'x.dofs.toml' beside it"):
        load_model(tmp_path / "x.glb")
    write(tmp_path, TABLE.replace('graph = "finger.glb"\n', ""), "nograph.dofs.toml")
    with pytest.raises(ModelError, match="has no 'graph' key"):
        load_model(tmp_path / "nograph.dofs.toml")
    write(tmp_path, TABLE)
    with pytest.raises(ModelError, match="finger.glb' does not exist"):
        load_model(tmp_path / "finger.dofs.toml")
    write(tmp_path, TABLE, "x.dofs.toml")
    with pytest.raises(ModelError, match="not a readable glTF 2.0 file|bad header|too short"):
        load_model(tmp_path / "x.glb")
    with pytest.raises(ModelError, match=r"suffix '.obj': expected .glb or .gltf"):
        save_model(load_model("gripper"), tmp_path / "g.obj")


def test_table_naming_an_unknown_node_is_refused(tmp_path: Path) -> None:
    save_graph(load_model("gripper").graph, tmp_path / "finger.glb")
    write(tmp_path, TABLE)
    with pytest.raises(ModelError, match="dof 'bend' names node 'joint', which is not in the graph"):
        load_model(tmp_path / "finger.dofs.toml")
