"""`authoring model show|export`: inspect an articulated model, or write it as glTF + DOF table.

MODEL is a built-in name (hand-right, hand-left, gripper), a `*.dofs.toml` naming its graph, or a
graph file (.glb, .gltf, .wrl) with `<stem>.dofs.toml` beside it. `model show MODEL --preview OUT.png`
renders a contact sheet of it (front, side, back, palm and a fist) for a quick look.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from authoring.errors import ModelError
from authoring.model.library import BUILTIN_MODELS, load_model, save_model
from authoring.model.model import Model
from protocol.util.atomic_files import write_file
from protocol.util.command_line import add_actions, add_command, add_json_option, print_result

MODEL_HELP = (
    f"model: built-in name ({', '.join(BUILTIN_MODELS)}), NAME.dofs.toml, or .glb/.gltf/.wrl with NAME.dofs.toml"
)


def model_summary(model: Model) -> dict[str, Any]:
    """The JSON of `model show`: DOFs with limits, rest, sigma (radians; null sigma = no prior); tips."""

    def rad(x: float) -> float | None:
        return x if math.isfinite(x) else None

    return {
        "name": model.name,
        "nodes": len(model.graph.nodes),
        "meshes": sum(1 for n in model.graph.nodes if n.mesh is not None),
        "skins": [
            {
                "node": n.name,
                "vertices": len(n.mesh.vertices_m),
                "faces": len(n.mesh.faces),
                "joints": list(n.mesh.skin.joints),
            }
            for n in model.graph.nodes
            if n.mesh is not None and n.mesh.skin is not None
        ],  # fmt: skip
        "roots": [n.name for n in model.graph.nodes if n.parent is None],
        "dofs": [
            {
                "name": d.name,
                "node": d.node,
                "axis": list(d.axis),
                "min_rad": d.min_rad,
                "max_rad": d.max_rad,
                "rest_rad": d.rest_rad,
                "sigma_rad": rad(d.sigma_rad),
            }  # fmt: skip
            for d in model.dofs.dofs
        ],
        "tips": list(model.tips),
        "sources": list(model.dofs.sources),
    }


def _preview(model: Model, path: Path) -> list[str]:
    """Write the contact sheet of `model` to `path`; the names of its views."""
    import cv2  # the renderer's imports (moderngl, OpenCV) only when a picture is asked for

    from authoring.render.contact import VIEWS, contact_sheet

    picture = contact_sheet(model)
    ok, encoded = cv2.imencode(".png", cv2.cvtColor(picture, cv2.COLOR_RGB2BGR))
    if not ok:
        raise ModelError(f"--preview '{path}': OpenCV could not encode the picture")
    write_file(path, encoded.tobytes(), "preview picture", error=ModelError)
    return [view[0] for view in VIEWS]


def _show(args: argparse.Namespace) -> int:
    model = load_model(args.model)
    if args.preview is not None:
        views = _preview(model, args.preview)
        print_result(args, {"preview": str(args.preview), "model": model.name, "views": views})
        return 0
    summary = model_summary(model)
    if args.json:
        print_result(args, summary)
        return 0
    print(
        f"model {model.name}: {summary['nodes']} nodes ({summary['meshes']} with meshes), {len(model.dofs)} dofs, "
        f"tips {', '.join(model.tips)}"
    )
    for skin in summary["skins"]:
        print(f"skin {skin['node']}: {skin['faces']} faces over {len(skin['joints'])} joints")
    print(f"{'dof':<22} {'node':<16} {'min deg':>8} {'max deg':>8} {'rest deg':>8} {'sigma deg':>9}")
    for d in model.dofs.dofs:
        sigma = f"{math.degrees(d.sigma_rad):9.1f}" if math.isfinite(d.sigma_rad) else f"{'inf':>9}"
        print(
            f"{d.name:<22} {d.node:<16} {math.degrees(d.min_rad):8.1f} {math.degrees(d.max_rad):8.1f} "
            f"{math.degrees(d.rest_rad):8.1f} {sigma}"
        )
    for source in model.dofs.sources:
        print(f"source: {source}")
    return 0


def _export(args: argparse.Namespace) -> int:
    graph_path, table_path = save_model(load_model(args.model), args.out)
    print_result(args, {"graph": str(graph_path), "dofs": str(table_path)})
    return 0


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "model",
        help="show an articulated model's DOFs and tips, or export it as glTF",
        description=__doc__,
        examples=["authoring model show hand-right", "authoring model export gripper gripper.glb"],
    )
    sub = add_actions(parser, dest="model_command")
    show = add_command(
        sub,
        "show",
        help="list DOFs (limits, rest, sigma) and tips",
        description="List a model's DOFs and tips.",
        examples=["authoring model show hand-right", "authoring model show my-hand.glb --preview hand.png --json"],
    )
    show.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    add_json_option(show)
    show.add_argument("--preview", type=Path, metavar="OUT.png",
                      help="write a contact sheet instead: front, side, back, palm and fist views, rendered")  # fmt: skip
    show.set_defaults(action=_show)
    export = add_command(
        sub,
        "export",
        help="write MODEL as OUT.glb/.gltf plus OUT's .dofs.toml",
        description="Write a model as glTF + DOF table.",
        examples=["authoring model export gripper gripper.glb", "authoring model export hand-left hand-left.gltf"],
    )
    export.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    export.add_argument(
        "out", metavar="OUT", help="output .glb or .gltf; the DOF table goes beside it as <stem>.dofs.toml"
    )
    add_json_option(export)
    export.set_defaults(action=_export)
