"""protocol is read bottom up: each part imports only the parts of the layers below it.

    errors  <  schema  <  util  <  wire, stimulus, testpattern  <  client  <  the `protocol` front door

The wire's messages, the stimulus file format and the test pattern build on the schema layer (records,
specs and the values a stimulus is named by, `protocol.schema.stimulus_values`) and never on each
other: a controller's messages do not depend on the file model. `util` sits above `schema` because
its JSON reader reads through the schema layer's bounded file reading. The import graph is the one
tests/test_import_cycles.py reads from the source (late imports counted).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from tests.test_import_cycles import ROOT, import_graph

LAYERS: tuple[tuple[str, ...], ...] = (
    ("protocol.errors",),
    ("protocol.schema",),
    ("protocol.util",),
    ("protocol.wire", "protocol.stimulus", "protocol.testpattern"),
    ("protocol.client",),
    ("protocol",),
)


def part_of(module: str, layers: Sequence[Sequence[str]]) -> str:
    """The part (a subpackage or module of the layers) that `module` belongs to: the longest that holds it."""
    parts = [part for layer in layers for part in layer if module == part or module.startswith(part + ".")]
    if not parts:
        raise AssertionError(f"{module} is in no layer")
    return max(parts, key=len)


def layering_breaks(graph: Mapping[str, set[str]], layers: Sequence[Sequence[str]]) -> list[str]:
    """Every import from one part to another that is not in a lower layer, as 'importer -> imported'."""
    rank = {part: level for level, layer in enumerate(layers) for part in layer}
    breaks = []
    for module, targets in sorted(graph.items()):
        source = part_of(module, layers)
        for target in sorted(targets):
            into = part_of(target, layers)
            if into != source and rank[into] >= rank[source]:
                breaks.append(f"{module} -> {target}")
    return breaks


def test_protocol_parts_import_only_lower_layers() -> None:
    graph = import_graph(ROOT, ["protocol"])
    assert {part_of(module, LAYERS) for module in graph} == {part for layer in LAYERS for part in layer}
    assert layering_breaks(graph, LAYERS) == []


def test_layering_check_sees_an_import_upwards_and_sideways() -> None:
    layers = (("p.low",), ("p.a", "p.b"), ("p",))
    graph = {"p.low.x": {"p.a.y"}, "p.a.y": {"p.low.x", "p.b"}, "p.b": set(), "p": {"p.a.y"}}
    assert layering_breaks(graph, layers) == ["p.a.y -> p.b", "p.low.x -> p.a.y"]
