"""Every authoring command that reads a file, fed malformed files: one line naming the file, exit 1.

Hypothesis writes the bytes (random bytes, text that is not UTF-8, JSON and TOML of the wrong shape,
huge and non-finite numbers, deep nesting) into the file a command reads and runs the command line
in-process; whatever the content, the command either accepts it (a few contents are valid files,
such as `{}` for a rest pose) or refuses it with one line on stderr that names the file, exit status 1;
never a Python traceback (an exception escaping `main` fails the test).
"""

from __future__ import annotations

import copy
import json
import shutil
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from authoring.cli import main

# (name, argv with {f} for the malformed file and {o} for an output folder, the file's suffix)
COMMANDS: tuple[tuple[str, tuple[str, ...], str], ...] = (
    ("calibrate", ("calibrate", "{f}", "--out", "{o}/cam.json"), ".json"),
    (
        "calibrate-stereo",
        ("calibrate-stereo", "{f}", "{f}", "--out-left", "{o}/l.json", "--out-right", "{o}/r.json"),
        ".json",
    ),
    ("calibrate-import yaml", ("calibrate-import", "{f}", "--out", "{o}/l.json", "{o}/r.json"), ".yml"),
    (
        "calibrate-import json",
        ("calibrate-import", "{f}", "--image-size", "768", "288", "--out", "{o}/c.json"),
        ".json",
    ),
    ("calibrate-import toml", ("calibrate-import", "{f}", "--out", "{o}/c.json"), ".toml"),
    ("calibrate-export", ("calibrate-export", "{f}", "--out", "{o}/c.toml"), ".json"),
    ("triangulate matches", ("triangulate", "{f}", "--left", "{f}", "--right", "{f}"), ".json"),
    ("fk", ("fk", "--model", "hand-right", "{f}"), ".json"),
    ("ik", ("ik", "--model", "hand-right", "{f}"), ".json"),
    ("animate show", ("animate", "show", "{f}"), ".json"),
    ("animate sample", ("animate", "sample", "{f}"), ".json"),
    ("animate solve", ("animate", "solve", "--model", "hand-right", "--out", "{o}/a.json", "{f}"), ".json"),
    ("warp time", ("warp", "time", "--scale", "2", "--out", "{o}/w.json", "{f}"), ".json"),
    ("project show", ("project", "show", "{f}"), ".json"),
    ("keyframes pose", ("keyframes", "pose", "--frame", "0", "{f}"), ".json"),
    ("features list", ("features", "list", "{f}"), ".json"),
    ("features import", ("features", "import", "{f}", "{f}"), ".json"),
    ("model show gltf", ("model", "show", "{f}"), ".gltf"),
    ("model show glb", ("model", "show", "{f}"), ".glb"),
    ("model show vrml", ("model", "show", "{f}"), ".wrl"),
    ("render", ("render", "{f}", "--catalog", "{o}/catalog", "--id", "x"), ".toml"),
    ("batch", ("batch", "{f}", "--catalog", "{o}/catalog"), ".toml"),
)

_NUMBERS = st.sampled_from(["1e300", "-1e308", "1e999", "NaN", "Infinity", "-Infinity", "1" * 400, "0", "-1"])
_JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-(10**30), 10**30), st.text(max_size=8),
              st.floats(allow_nan=False, allow_infinity=False)),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)),
    max_leaves=12,
)  # fmt: skip
_KEYS = st.sampled_from(["points", "matches", "dofs", "root", "goals", "tips", "features", "fps", "frames", "keys",
                         "tracks", "name", "xyz", "uv", "image_size", "K", "schema_version", "times_s", "values"])  # fmt: skip


@st.composite
def _shaped_json(draw: st.DrawFn) -> bytes:
    """JSON that looks like the files: known keys with values of any type, numbers at their limits."""
    keys = draw(st.lists(_KEYS, min_size=1, max_size=5, unique=True))
    parts = []
    for key in keys:
        value = draw(st.one_of(_NUMBERS, _JSON_VALUES.map(json.dumps)))
        parts.append(f'"{key}": {value}')
    return ("{" + ", ".join(parts) + "}").encode()


_CONTENTS = st.one_of(
    st.binary(max_size=200),
    st.sampled_from([b"", b"\xff\xfe\x00\x01", b"\xc2(", b"[" * 50_000 + b"]" * 50_000, b"{" + b'"a":{' * 30_000,
                     b"[1e999]", b"NaN", b"null", b"[]", b"{}", b'"text"', b"<x/>", b"#VRML V2.0 utf8\n" + b"Group {" * 20_000,
                     b"schema_version = 1\n" + b"[a]\n" * 3 + b"x = 1e999\n", b"a = [" * 10_000]),
    _JSON_VALUES.map(lambda value: json.dumps(value).encode()),
    _shaped_json(),
)  # fmt: skip


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The built-in hand exported as glTF with its DOF table: a valid document to break."""
    folder = tmp_path_factory.mktemp("exported")
    assert main(["model", "export", "hand-right", str(folder / "hand.gltf")]) == 0
    return folder


def _run(argv: tuple[str, ...], bad: Path, content: bytes, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad.write_bytes(content)
    out = tmp_path / "out"
    out.mkdir(exist_ok=True)
    args = [part.format(f=bad, o=out) for part in argv]
    capsys.readouterr()
    status = main(args)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    if status == 0:
        return  # a valid file after all
    assert status == 1, (argv, content[:80], err)
    assert len(lines) == 1 and "Traceback" not in err, (argv, content[:80], err)
    assert bad.stem in lines[0], (argv, lines[0])  # the file is named


@pytest.mark.parametrize(("name", "argv", "suffix"), COMMANDS, ids=[c[0] for c in COMMANDS])
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(content=_CONTENTS)
def test_a_malformed_file_is_one_line_naming_it(
    name: str,
    argv: tuple[str, ...],
    suffix: str,
    content: bytes,
    exported: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    bad = tmp_path / f"input{suffix}"
    if name.startswith("model"):  # a model needs its DOF table beside it to be read at all
        shutil.copy(exported / "hand.dofs.toml", tmp_path / "input.dofs.toml")
    _run(argv, bad, content, tmp_path, capsys)


def _broken(document: dict[str, Any], steps: list[int], value: Any) -> tuple[str, bytes]:
    """The document with the value at the path `steps` choose (indices modulo each level's size, the
    embedded buffer left alone) replaced by `value`; the path, for the failure message."""
    doc = copy.deepcopy(document)
    node: Any = doc
    path = []
    for step in steps:
        keys = [key for key in (list(node) if isinstance(node, dict) else range(len(node))) if key != "buffers"]
        if not keys:
            break
        key = keys[step % len(keys)]
        path.append(str(key))
        if step == steps[-1] or not isinstance(node[key], (dict, list)) or not node[key]:
            node[key] = value
            break
        node = node[key]
    return "/".join(path), json.dumps(doc).encode()


def test_a_broken_gltf_document_is_one_line_naming_it(
    exported: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    document = json.loads((exported / "hand.gltf").read_text(encoding="utf-8"))
    shutil.copy(exported / "hand.dofs.toml", tmp_path / "input.dofs.toml")

    @settings(max_examples=60, deadline=None)
    @given(steps=st.lists(st.integers(0, 1000), min_size=1, max_size=4), value=_JSON_VALUES)
    def check(steps: list[int], value: Any) -> None:
        where, content = _broken(document, steps, value)
        try:
            _run(("model", "show", "{f}"), tmp_path / "input.gltf", content, tmp_path, capsys)
        except Exception as exc:  # the path and value, not the 600 kB document
            raise AssertionError(f"{where} = {value!r}: {exc}") from None

    check()


def test_a_catalog_that_is_a_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "afile").write_text("x", encoding="utf-8")
    for catalog in ("afile", "afile/sub"):
        assert main(["testpattern", "--catalog", str(tmp_path / catalog), "--frames", "2"]) == 1
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "afile" in err, err
    assert (tmp_path / "afile").read_text(encoding="utf-8") == "x"


def _points(path: Path, change: dict[str, Any] | None = None, extra: dict[str, Any] | None = None) -> Path:
    """A POINTS.json of 18 exact projections through a 500 px camera at the origin; point 0 changed."""
    points = []
    for x in (-0.2, 0.0, 0.2):
        for y in (-0.2, 0.1, 0.2):
            for z in (1.0, 1.3):
                points.append({"xyz": [x, y, z], "uv": [500 * x / z + 320, 500 * y / z + 240]})
    points[0].update(change or {})
    path.write_text(json.dumps({"image_size": [640, 480], "points": points, **(extra or {})}), encoding="utf-8")
    return path


def _refused(argv: list[str], capsys: pytest.CaptureFixture[str], *words: str) -> None:
    capsys.readouterr()
    assert main(argv) == 1, argv
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and all(word in err for word in words), err


def test_impossible_values_are_refused_naming_them(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    camera = tmp_path / "cam.json"
    assert main(["calibrate", str(_points(tmp_path / "good.json")), "--out", str(camera)]) == 0
    capsys.readouterr()
    _refused(["calibrate", str(_points(tmp_path / "x.json", extra={"extra": 1})), "--out", str(tmp_path / "c.json")],
             capsys, "unknown key 'extra'", "image_size, points")  # fmt: skip
    _refused(["calibrate", str(_points(tmp_path / "x.json", {"name": "a", "uvw": [1]})), "--out", str(tmp_path / "c.json")],
             capsys, "point 0", "unknown key 'uvw'")  # fmt: skip
    _refused(["calibrate", str(_points(tmp_path / "x.json", {"xyz": [1e300, 0, 1]})), "--out", str(tmp_path / "c.json")],
             capsys, "point 0", "within +-1000 m")  # fmt: skip
    (tmp_path / "m.json").write_text(json.dumps({"matches": [{"left": [100, 100], "right": [120, 100]}]}), "utf-8")
    _refused(["triangulate", str(tmp_path / "m.json"), "--left", str(camera), "--right", str(camera)],
             capsys, "the two cameras are 0 m apart")  # fmt: skip
    (tmp_path / "g.json").write_text(json.dumps({"goals": {"r_index_distal_tip": [1e308, 0, 0]}}), "utf-8")
    _refused(["ik", "--model", "hand-right", str(tmp_path / "g.json")], capsys, "g.json", "within +-1000")
    root = {"goals": {"r_index_distal_tip": [0.1, 0, 0]}, "root": {"position": [1e308, 0, 0]}}
    (tmp_path / "g.json").write_text(json.dumps(root), "utf-8")
    _refused(["ik", "--model", "hand-right", str(tmp_path / "g.json")], capsys, "root.position", "within +-1000")
    anim = str(tmp_path / "a.json")
    _refused(["animate", "new", "--model", "hand-right", "--fps", "50", "--frames", "1000000000", "--out", anim],
             capsys, "1000000000 frames", "at most 1000000 frames")  # fmt: skip
    assert main(["animate", "new", "--model", "hand-right", "--fps", "50", "--frames", "10", "--out", anim]) == 0
    (tmp_path / "pose.json").write_text("{}", "utf-8")
    _refused(["animate", "key", "--time-s", "1e9", anim, str(tmp_path / "pose.json"), "--out", str(tmp_path / "b.json")],
             capsys, "a key at 1e+09 s", "within +-3600 s")  # fmt: skip
    assert not (tmp_path / "b.json").exists() and not (tmp_path / "c.json").exists()


def test_a_frame_rate_past_the_limit_and_an_oversized_file_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from authoring.errors import AuthoringError
    from protocol.schema import load_json

    _refused(["animate", "new", "--model", "hand-right", "--fps", "2000", "--frames", "10",
              "--out", str(tmp_path / "a.json")], capsys, "fps = 2000", "<= 1000")  # fmt: skip
    big = tmp_path / "big.json"
    big.write_text("[" + "0," * 100 + "0]", encoding="utf-8")
    with pytest.raises(AuthoringError, match=r"big.json': 203 bytes: expected a file of at most 100 bytes"):
        load_json(big, "points file", error=AuthoringError, max_bytes=100)
    assert load_json(big, "points file", error=AuthoringError) == [0] * 101
