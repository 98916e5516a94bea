"""A reader for the VRML97 subset articulated hand models use, into a NodeGraph (pure Python).

Supported: the `#VRML V2.0 utf8` header; `#` comments; `DEF name` / `USE name`; grouping nodes
`Transform` (translation, rotation, scale, scaleOrientation, center, children), `Group`, and `Anchor`,
`Collision`, `Billboard` read as groups, `Switch` (its `whichChoice` child); `Shape` with `Appearance` /
`Material` (diffuseColor, transparency) and geometry `IndexedFaceSet` (coord `Coordinate` point,
coordIndex with -1 separators, ccw; polygons fan-triangulated, so convex as VRML's default assumes),
`Box`, `Sphere`, `Cylinder`, `Cone`. `ROUTE` statements and other nodes (lights, viewpoints, sensors,
interpolators) are skipped; `PROTO` / `EXTERNPROTO` are refused with their line number. Units: metres.

Mapping: each Transform or Group becomes a node named by its DEF (else `<Type>_<k>`). A Transform is
`T C R SR S -SR -C`; the joint frame is `T C R` (joints rotate about `center`, as animating the
`rotation` field would), so when the rest `SR S -SR -C` is not the identity it becomes a child node
`<name>__post` that carries the shapes and the children. A node with one Shape carries its mesh; with
several, each goes to a child `<name>_shape<i>`. A subtree instanced again by USE gets `_use<n>` names.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from authoring.errors import ModelError
from authoring.model.files import read_text
from authoring.model.graph import MeshData, Node, NodeGraph
from authoring.model.rotations import axis_angle_matrix

__all__ = ["load_vrml", "parse_vrml", "vrml_graph"]

log = logging.getLogger(__name__)

_TOKEN = re.compile(
    r"""(?P<ws>[\s,]+)
      | (?P<comment>\#[^\n\r]*)
      | (?P<string>"(?:[^"\\]|\\.)*")
      | (?P<punct>[{}\[\]])
      | (?P<number>[+-]?0[xX][0-9a-fA-F]+|[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
      | (?P<word>[^\s,"\#'{}\[\]\\0-9+\-.][^\s,"\#'{}\[\]\\]*)""",
    re.VERBOSE,
)
_GROUPS = {"Transform", "Group", "Anchor", "Collision", "Billboard", "Switch"}
_GEOMETRY = {"IndexedFaceSet", "Box", "Sphere", "Cylinder", "Cone"}


@dataclass(eq=False)
class VNode:
    """A parsed VRML node: its type, DEF name, fields and source line."""

    type: str
    name: str | None
    line: int
    fields: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class _Tok:
    kind: str
    text: str
    line: int


def _tokenize(text: str, source: str) -> list[_Tok]:
    first = text.lstrip("\ufeff").split("\n", 1)[0].strip()
    if first.startswith("#VRML V1.0"):
        raise ModelError(f"reading VRML {source}: VRML 1.0 is not supported; expected a VRML97 file (#VRML V2.0 utf8)")
    if not first.startswith("#VRML V2.0"):
        raise ModelError(f"reading VRML {source}: line 1 is {first[:40]!r}; expected the header '#VRML V2.0 utf8'")
    out, pos, line = [], 0, 1
    text = text.lstrip("\ufeff")
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            raise ModelError(f"reading VRML {source} line {line}: unexpected character {text[pos]!r}")
        kind = m.lastgroup or ""
        if kind not in ("ws", "comment"):
            out.append(_Tok(kind, m.group(), line))
        line += m.group().count("\n")
        pos = m.end()
    return out


MAX_NESTING = 200  # nodes inside nodes (a hand is about 20 deep); deeper files are refused, not recursed into


class _Parser:
    def __init__(self, tokens: list[_Tok], source: str) -> None:
        self.toks, self.i, self.source = tokens, 0, source
        self.defs: dict[str, VNode] = {}
        self.depth = 0  # nodes being parsed, one inside the other

    def error(self, message: str) -> ModelError:
        line = self.toks[min(self.i, len(self.toks) - 1)].line if self.toks else 1
        return ModelError(f"reading VRML {self.source} line {line}: {message}")

    def peek(self, k: int = 0) -> _Tok | None:
        return self.toks[self.i + k] if self.i + k < len(self.toks) else None

    def take(self) -> _Tok:
        tok = self.peek()
        if tok is None:
            raise self.error("unexpected end of file")
        self.i += 1
        return tok

    def expect(self, text: str) -> None:
        tok = self.take()
        if tok.text != text:
            self.i -= 1
            raise self.error(f"expected {text!r}, found {tok.text!r}")

    def statements(self) -> list[VNode]:
        nodes = []
        while self.peek() is not None:
            node = self.statement()
            if node is not None:
                nodes.append(node)
        return nodes

    def statement(self) -> VNode | None:
        tok = self.peek()
        if tok is None:
            raise self.error("unexpected end of file")
        if tok.text in ("PROTO", "EXTERNPROTO"):
            raise self.error(f"{tok.text} is outside the supported VRML subset (expand the prototype first)")
        if tok.text == "ROUTE":
            for _ in range(4):  # ROUTE a.out TO b.in
                self.take()
            return None
        return self.node()

    def node(self) -> VNode:
        self.depth += 1
        try:
            if self.depth > MAX_NESTING:
                raise self.error(f"nodes nested deeper than {MAX_NESTING}: expected a scene graph a few levels deep")
            return self._node()
        finally:
            self.depth -= 1

    def _node(self) -> VNode:
        tok = self.take()
        if tok.text == "USE":
            name = self.take().text
            if name not in self.defs:
                raise self.error(f"USE {name!r} before any DEF {name!r}")
            return self.defs[name]
        def_name = None
        if tok.text == "DEF":
            def_name = self.take().text
            tok = self.take()
        if tok.kind != "word":
            self.i -= 1
            raise self.error(f"expected a node type, found {tok.text!r}")
        node = VNode(type=tok.text, name=def_name, line=tok.line)
        self.expect("{")
        while (nxt := self.peek()) is not None and nxt.text != "}":
            if nxt.text in ("ROUTE", "PROTO", "EXTERNPROTO"):
                self.statement()
                continue
            fname = self.take()
            if fname.kind != "word":
                self.i -= 1
                raise self.error(f"in {node.type}: expected a field name, found {fname.text!r}")
            node.fields[fname.text] = self.value(node.type, fname.text)
        self.expect("}")
        if def_name is not None:
            self.defs[def_name] = node
        return node

    def _starts_node(self) -> bool:
        tok, nxt = self.peek(), self.peek(1)
        return tok is not None and (
            tok.text in ("DEF", "USE") or (tok.kind == "word" and nxt is not None and nxt.text == "{")
        )

    def value(self, node_type: str, fname: str) -> Any:
        tok = self.peek()
        if tok is None:
            raise self.error(f"{node_type}.{fname}: missing value")
        if tok.text == "[":
            self.take()
            items: list[Any] = []
            while (nxt := self.peek()) is not None and nxt.text != "]":
                items.append(self.node() if self._starts_node() else self.scalar(node_type, fname))
            self.expect("]")
            return items
        if self._starts_node():
            return self.node()
        if tok.text == "NULL":
            self.take()
            return None
        if tok.kind == "number":
            numbers = []
            while (nxt := self.peek()) is not None and nxt.kind == "number":
                numbers.append(self.scalar(node_type, fname))
            return numbers
        return self.scalar(node_type, fname)

    def scalar(self, node_type: str, fname: str) -> Any:
        tok = self.take()
        if tok.kind == "number":
            return float(int(tok.text, 16)) if "x" in tok.text.lower() else float(tok.text)
        if tok.kind == "string":
            return tok.text[1:-1].replace('\\"', '"').replace("\\\\", "\\")
        if tok.text in ("TRUE", "FALSE"):
            return tok.text == "TRUE"
        self.i -= 1
        raise self.error(f"{node_type}.{fname}: unexpected {tok.text!r}")


def parse_vrml(text: str, *, source: str = "<string>") -> list[VNode]:
    """The top-level nodes of a VRML97 text (DEF'd nodes shared, as USE references them)."""
    return _Parser(_tokenize(text, source), source).statements()


def _floats(node: VNode, name: str, default: list[float], source: str) -> list[float]:
    value = node.fields.get(name, default)
    if not isinstance(value, list) or len(value) != len(default) or not all(isinstance(v, float) for v in value):
        raise ModelError(
            f"reading VRML {source} line {node.line}: {node.type}.{name} = {value!r}: expected {len(default)} numbers"
        )
    return value


def _rotation(node: VNode, name: str, source: str) -> np.ndarray:
    x, y, z, angle = _floats(node, name, [0.0, 0.0, 1.0, 0.0], source)
    axis = np.array([x, y, z])
    if np.linalg.norm(axis) < 1e-12:
        if abs(angle) > 1e-12:
            raise ModelError(
                f"reading VRML {source} line {node.line}: {node.type}.{name}: zero axis with angle {angle}"
            )
        return np.eye(3)
    return axis_angle_matrix(axis / np.linalg.norm(axis), angle)


def _h(
    rot: np.ndarray | None = None, t: np.ndarray | list[float] | None = None, scale: list[float] | None = None
) -> np.ndarray:
    m = np.eye(4)
    if rot is not None:
        m[:3, :3] = rot
    if scale is not None:
        m[:3, :3] = m[:3, :3] @ np.diag(scale)
    if t is not None:
        m[:3, 3] = t
    return m


def _transform_parts(node: VNode, source: str) -> tuple[np.ndarray, np.ndarray]:
    """(T C R, SR S -SR -C) of a Transform."""
    t = _floats(node, "translation", [0.0, 0.0, 0.0], source)
    c = np.array(_floats(node, "center", [0.0, 0.0, 0.0], source))
    s = _floats(node, "scale", [1.0, 1.0, 1.0], source)
    if any(abs(v) < 1e-12 for v in s):
        raise ModelError(f"reading VRML {source} line {node.line}: Transform.scale {s}: expected non-zero factors")
    sr = _rotation(node, "scaleOrientation", source)
    pre = _h(t=np.array(t) + c) @ _h(rot=_rotation(node, "rotation", source))
    post = _h(rot=sr) @ _h(scale=s) @ _h(rot=sr.T) @ _h(t=-c)
    return pre, post


def _mesh(shape: VNode, source: str) -> MeshData | None:
    color = (0.8, 0.8, 0.8, 1.0)
    app = shape.fields.get("appearance")
    mat = app.fields.get("material") if isinstance(app, VNode) else None
    if isinstance(mat, VNode):
        r, g, b = _floats(mat, "diffuseColor", [0.8, 0.8, 0.8], source)
        alpha = 1.0 - _floats(mat, "transparency", [0.0], source)[0]
        color = tuple(min(max(v, 0.0), 1.0) for v in (r, g, b, alpha))  # type: ignore[assignment]
    geom = shape.fields.get("geometry")
    if not isinstance(geom, VNode):
        return None
    where = f"reading VRML {source} line {geom.line}: {geom.type}"
    if geom.type == "IndexedFaceSet":
        coord = geom.fields.get("coord")
        points = coord.fields.get("point", []) if isinstance(coord, VNode) else []
        if len(points) % 3:
            raise ModelError(f"{where}.coord.point: {len(points)} numbers is not a list of 3D points")
        verts = np.array(points, dtype=np.float64).reshape(-1, 3)
        faces: list[list[int]] = []
        poly: list[int] = []
        for raw in [*geom.fields.get("coordIndex", []), -1.0]:
            k = int(raw)
            if k < 0:
                faces += [[poly[0], poly[j], poly[j + 1]] for j in range(1, len(poly) - 1)]
                poly = []
            elif k >= len(verts):
                raise ModelError(f"{where}.coordIndex: index {k} but only {len(verts)} points")
            else:
                poly.append(k)
        tri = np.array(faces, dtype=np.int64).reshape(-1, 3)
        if geom.fields.get("ccw", True) is False:
            tri = tri[:, ::-1]
        return MeshData(vertices_m=verts, faces=tri, color_rgba=color)
    if geom.type == "Box":
        m = trimesh.creation.box(extents=_floats(geom, "size", [2.0, 2.0, 2.0], source))
    elif geom.type == "Sphere":
        m = trimesh.creation.icosphere(subdivisions=2, radius=_floats(geom, "radius", [1.0], source)[0])
    elif geom.type in ("Cylinder", "Cone"):
        height = _floats(geom, "height", [2.0], source)[0]
        to_y = _h(rot=np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]))  # trimesh builds along +Z, VRML along +Y
        if geom.type == "Cylinder":
            radius = _floats(geom, "radius", [1.0], source)[0]
            m = trimesh.creation.cylinder(radius=radius, height=height, sections=24, transform=to_y)
        else:
            radius = _floats(geom, "bottomRadius", [1.0], source)[0]
            m = trimesh.creation.cone(
                radius=radius, height=height, sections=24, transform=to_y @ _h(t=[0, 0, -height / 2])
            )
    else:
        log.info("VRML %s line %d: geometry %s skipped (not in the subset)", source, geom.line, geom.type)
        return None
    return MeshData(vertices_m=np.asarray(m.vertices), faces=np.asarray(m.faces), color_rgba=color)


class _Builder:
    def __init__(self, source: str) -> None:
        self.source = source
        self.nodes: list[Node] = []
        self.used: dict[str, int] = {}
        self.counter: dict[str, int] = {}

    def unique(self, vnode: VNode) -> str:
        base = vnode.name or f"{vnode.type}_{self.counter.setdefault(vnode.type, 0) + 1}"
        if vnode.name is None:
            self.counter[vnode.type] += 1
        n = self.used.get(base, 0)
        self.used[base] = n + 1
        return base if n == 0 else f"{base}_use{n + 1}"

    def children(self, vnode: VNode) -> list[VNode]:
        if vnode.type == "Switch":
            choices = [c for c in vnode.fields.get("choice", []) if isinstance(c, VNode)]
            k = int(_floats(vnode, "whichChoice", [-1.0], self.source)[0])
            return [choices[k]] if 0 <= k < len(choices) else []
        kids = vnode.fields.get("children", [])
        return [c for c in (kids if isinstance(kids, list) else [kids]) if isinstance(c, VNode)]

    def add(self, vnode: VNode, parent: str | None) -> None:
        if vnode.type == "Shape":
            mesh = _mesh(vnode, self.source)
            if mesh is not None:
                self.nodes.append(Node(name=self.unique(vnode), parent=parent, mesh=mesh))
            return
        if vnode.type not in _GROUPS:
            log.info("VRML %s line %d: node %s skipped (not in the subset)", self.source, vnode.line, vnode.type)
            return
        name = self.unique(vnode)
        pre, post = _transform_parts(vnode, self.source) if vnode.type == "Transform" else (np.eye(4), np.eye(4))
        kids = self.children(vnode)
        shapes = [(k, m) for k in kids if k.type == "Shape" and (m := _mesh(k, self.source)) is not None]
        single = shapes[0][1] if len(shapes) == 1 else None
        holder = name
        if np.allclose(post, np.eye(4), atol=1e-12):
            self.nodes.append(Node(name=name, parent=parent, parent_from_node=pre, mesh=single))
        else:
            self.nodes.append(Node(name=name, parent=parent, parent_from_node=pre))
            holder = f"{name}__post"
            self.nodes.append(Node(name=holder, parent=name, parent_from_node=post, mesh=single))
        if len(shapes) > 1:
            for i, (_, mesh) in enumerate(shapes):
                self.nodes.append(Node(name=f"{holder}_shape{i}", parent=holder, mesh=mesh))
        for kid in kids:
            if kid.type != "Shape":
                self.add(kid, holder)


def vrml_graph(nodes: list[VNode], *, source: str = "<string>") -> NodeGraph:
    """The NodeGraph of parsed VRML top-level nodes (see the module docstring for the mapping)."""
    builder = _Builder(source)
    for vnode in nodes:
        builder.add(vnode, None)
    if not builder.nodes:
        raise ModelError(f"reading VRML {source}: no Transform, Group or Shape nodes found")
    return NodeGraph.from_unordered(builder.nodes)


def load_vrml(path: str | Path) -> NodeGraph:
    """Read a `.wrl` file (VRML97 subset) into a NodeGraph."""
    p = Path(path)
    text = read_text(p, "VRML")
    source = repr(p.name)
    return vrml_graph(parse_vrml(text, source=source), source=source)
