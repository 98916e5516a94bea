"""No import circles: the modules of protocol, presenter and authoring form a graph without cycles.

The graph is read from the source with ast, counting every import statement wherever it stands
(inside a function too, since a late import only hides a circle, it does not break it). `from pkg import
name` points at `pkg.name` where that is a module and at `pkg` otherwise; importing a module is not
counted as importing its parent packages, so a package `__init__` may re-export its own modules.

The same holds one level up: inside each package, its subpackages and modules (each subpackage taken
as a whole) import each other without a circle, so that a package can be read after those it uses.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable, Mapping
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("protocol", "presenter", "authoring")


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules_under(root: Path, packages: Iterable[str]) -> dict[str, Path]:
    """Dotted module name -> its file, for every module of the packages."""
    found: dict[str, Path] = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            found[module_name(path, root)] = path
    return found


def imported_modules(name: str, path: Path, known: set[str]) -> set[str]:
    """The known modules that the module `name` (in file `path`) imports anywhere in its body."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    targets: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = name.split(".")
                drop = node.level - 1 if is_package else node.level
                anchor = anchor[: len(anchor) - drop] if drop else anchor
                base = ".".join([*anchor, base]) if base else ".".join(anchor)
            for alias in node.names:
                child = f"{base}.{alias.name}"
                targets.add(child if child in known else base)
    return {target for target in targets if target in known and target != name}


def import_graph(root: Path, packages: Iterable[str]) -> dict[str, set[str]]:
    modules = modules_under(root, packages)
    known = set(modules)
    return {name: imported_modules(name, path, known) for name, path in modules.items()}


def sibling_graphs(graph: Mapping[str, Iterable[str]], packages: Iterable[str]) -> dict[str, dict[str, set[str]]]:
    """For each package, the import graph of its direct children (a subpackage stands for every module
    under it): `{package: {child: {children it imports}}}`."""
    siblings: dict[str, dict[str, set[str]]] = {}
    for package in packages:
        depth = package.count(".") + 2

        def child(module: str, package: str = package, depth: int = depth) -> str | None:
            return ".".join(module.split(".")[:depth]) if module.startswith(package + ".") else None

        edges: dict[str, set[str]] = {}
        for module, targets in graph.items():
            source = child(module)
            if source is not None:
                edges.setdefault(source, set()).update(
                    target for target in map(child, targets) if target is not None and target != source
                )
        siblings[package] = edges
    return siblings


def find_cycles(graph: Mapping[str, Iterable[str]]) -> list[list[str]]:
    """One cycle (as the list of its modules, the first repeated at the end) per strongly connected
    component of more than one module (Tarjan's algorithm, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    components: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work: list[tuple[str, list[str]]] = [(start, sorted(graph.get(start, ())))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, pending = work[-1]
            if pending:
                nxt = pending.pop(0)
                if nxt not in index:
                    index[nxt] = low[nxt] = len(index)
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, sorted(graph.get(nxt, ()))))
                elif nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component: list[str] = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    components.append(sorted(component))
    return [cycle_through(graph, set(component)) for component in components]


def cycle_through(graph: Mapping[str, Iterable[str]], component: set[str]) -> list[str]:
    """A shortest cycle from the component's first module back to itself, inside the component."""
    start = min(component)
    previous: dict[str, str] = {}
    frontier = [start]
    while frontier:
        following: list[str] = []
        for node in frontier:
            for nxt in sorted(graph.get(node, ())):
                if nxt == start:
                    path = [node]
                    while path[-1] != start:
                        path.append(previous[path[-1]])
                    return [*reversed(path), start]
                if nxt in component and nxt not in previous:
                    previous[nxt] = node
                    following.append(nxt)
        frontier = following
    raise AssertionError(f"no cycle through {start}")  # a strongly connected component always has one


def test_no_import_cycles() -> None:
    graph = import_graph(ROOT, PACKAGES)
    assert len(graph) > 100, "the import graph found too few modules"
    cycles = find_cycles(graph)
    assert cycles == [], "import cycles:\n" + "\n".join(" -> ".join(cycle) for cycle in cycles)


def test_no_import_cycles_between_the_parts_of_a_package() -> None:
    modules = modules_under(ROOT, PACKAGES)
    packages = sorted(name for name, path in modules.items() if path.name == "__init__.py")
    siblings = sibling_graphs(import_graph(ROOT, PACKAGES), packages)
    cycles = {package: find_cycles(edges) for package, edges in siblings.items()}
    found = [f"in {package}: " + " -> ".join(cycle) for package, found in cycles.items() for cycle in found]
    assert found == [], "import cycles between the parts of a package:\n" + "\n".join(found)


def test_cycle_finder_sees_a_planted_cycle(tmp_path: Path) -> None:
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text('"""A package."""\n', encoding="utf-8")
    (package / "a.py").write_text("from pkg.sub import b\n", encoding="utf-8")
    (package / "sub" / "__init__.py").write_text("", encoding="utf-8")
    (package / "sub" / "b.py").write_text("from .. import c\n", encoding="utf-8")
    (package / "c.py").write_text("def late() -> None:\n    import pkg.a\n", encoding="utf-8")
    (package / "d.py").write_text("from pkg import a\n", encoding="utf-8")
    graph = import_graph(tmp_path, ["pkg"])
    assert graph["pkg.d"] == {"pkg.a"}
    assert find_cycles(graph) == [["pkg.a", "pkg.sub.b", "pkg.c", "pkg.a"]]
    assert find_cycles({"x": {"y"}, "y": set()}) == []


def test_cycle_finder_sees_a_planted_cycle_between_subpackages() -> None:
    graph = {"pkg.a.one": {"pkg.b.two"}, "pkg.b.two": set(), "pkg.b.three": {"pkg.a"}, "pkg.a": set()}
    assert find_cycles(graph) == []  # no module imports itself round a circle...
    siblings = sibling_graphs(graph, ["pkg", "pkg.a", "pkg.b"])
    assert find_cycles(siblings["pkg"]) == [["pkg.a", "pkg.b", "pkg.a"]]  # ...but the two packages do
    assert find_cycles(siblings["pkg.a"]) == find_cycles(siblings["pkg.b"]) == []
