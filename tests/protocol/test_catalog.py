"""`catalog.toml`: round trips of both entry kinds, add/replace, lookup, and every refusal with its message."""

from __future__ import annotations

import os
import time
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest
import tomli_w

from protocol.errors import StimulusFormatError
from protocol.stimulus import (
    BrokenEntry,
    Catalog,
    ForeignEntry,
    Layout,
    Manifest,
    ManifestEntry,
    Media,
    UnknownStimulusError,
    add_to_catalog,
    read_catalog,
    read_catalog_entries,
    read_entry_manifest,
    write_catalog,
    write_manifest,
)
from protocol.util.atomic_files import STALE_AFTER_S, remove_stale_temps, temp_path

PAL = ForeignEntry(
    id="pal-recording",
    media=Media(file="recordings/pal.mkv"),
    layout=Layout(kind="row-interleaved", left_rows="even"),
    swap_eyes=True,
    frame_rate=Fraction(25),
    frame_count=250,
    eye_size=(768, 288),
    display_aspect=Fraction(4, 3),
    color_matrix="bt601",
    color_range="limited",
)


def manifest(stim_id: str) -> Manifest:
    return Manifest(
        id=stim_id,
        media=Media(file=f"{stim_id}.mkv"),
        layout=Layout(kind="separate"),
        frame_rate=Fraction(30000, 1001),
        frame_count=2,
        eye_size=(64, 48),
        display_aspect=Fraction(4, 3),
        color_matrix="bt709",
        color_range="limited",
        codec="h264",
    )


def make_folder(tmp_path: Path, *ids: str) -> Path:
    (tmp_path / "recordings").mkdir(exist_ok=True)
    (tmp_path / "recordings" / "pal.mkv").write_bytes(b"")
    for stim_id in ids:
        (tmp_path / f"{stim_id}.mkv").write_bytes(b"")
        write_manifest(tmp_path / f"{stim_id}.stim.toml", manifest(stim_id))
    return tmp_path


def test_round_trip_both_entry_kinds(tmp_path: Path) -> None:
    folder = make_folder(tmp_path, "grasp-01")
    catalog = Catalog(entries=(ManifestEntry(id="grasp-01", manifest="grasp-01.stim.toml"), PAL))
    path = write_catalog(folder, catalog)
    assert path == folder / "catalog.toml"
    back = read_catalog(folder)
    assert back == catalog and back.source == path
    assert back.ids == ("grasp-01", "pal-recording")
    assert back.lookup("pal-recording") == PAL
    assert PAL.fps == 25.0
    assert list(folder.glob(".*")) == []


def test_foreign_entry_with_only_layout_and_media(tmp_path: Path) -> None:
    folder = make_folder(tmp_path)
    (folder / "catalog.toml").write_text(
        'schema_version = 1\n\n[[stimulus]]\nid = "sbs"\nlayout = "side-by-side"\nmedia = { file = "recordings/pal.mkv" }\n',
        encoding="utf-8",
    )
    entry = read_catalog(folder).lookup("sbs")
    assert entry == ForeignEntry(id="sbs", media=Media(file="recordings/pal.mkv"), layout=Layout(kind="side-by-side"))
    assert isinstance(entry, ForeignEntry) and entry.fps is None and entry.eye_size is None


def test_empty_catalog(tmp_path: Path) -> None:
    write_catalog(tmp_path, Catalog())
    assert read_catalog(tmp_path) == Catalog()


def test_lookup_of_an_unknown_id_lists_the_known_ids(tmp_path: Path) -> None:
    folder = make_folder(tmp_path, "a", "b")
    write_catalog(
        folder,
        Catalog(entries=(ManifestEntry(id="a", manifest="a.stim.toml"), ManifestEntry(id="b", manifest="b.stim.toml"))),
    )
    with pytest.raises(UnknownStimulusError) as info:
        read_catalog(folder).lookup("c")
    assert str(info.value) == f"catalog '{folder / 'catalog.toml'}': no stimulus with id 'c'; known ids: a, b"
    assert info.value.known_ids == ("a", "b") and info.value.stimulus_id == "c"
    with pytest.raises(UnknownStimulusError, match="known ids: none"):
        Catalog().lookup("a")


def test_add_and_replace_entries(tmp_path: Path) -> None:
    folder = make_folder(tmp_path, "a", "b")
    add_to_catalog(folder, ManifestEntry(id="a", manifest="a.stim.toml"))
    add_to_catalog(folder, PAL)
    replaced = ManifestEntry(id="pal-recording", manifest="b.stim.toml")
    catalog = add_to_catalog(folder, replaced)
    assert read_catalog(folder).entries == (ManifestEntry(id="a", manifest="a.stim.toml"), replaced) == catalog.entries
    with pytest.raises(StimulusFormatError, match="id 'a' is already listed"):
        catalog.with_entry(ManifestEntry(id="a", manifest="b.stim.toml"), replace_existing=False)


def test_entry_manifest_is_read_and_its_id_checked(tmp_path: Path) -> None:
    folder = make_folder(tmp_path, "a", "b")
    assert read_entry_manifest(folder, ManifestEntry(id="a", manifest="a.stim.toml")) == manifest("a")
    with pytest.raises(
        StimulusFormatError, match="id = 'x': expected the id of its manifest 'a.stim.toml', which is 'a'"
    ):
        read_entry_manifest(folder, ManifestEntry(id="x", manifest="a.stim.toml"))


def write_raw(folder: Path, data: dict[str, Any]) -> Path:
    path = folder / "catalog.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


def entry(**changes: Any) -> dict[str, Any]:
    data: dict[str, Any] = {
        "id": "pal",
        "layout": "row-interleaved",
        "left_rows": "odd",
        "media": {"file": "recordings/pal.mkv"},
    }
    for key, value in changes.items():
        if value is None:
            data.pop(key, None)
        else:
            data[key] = value
    return data


REFUSALS: list[tuple[str, dict[str, Any], str]] = [
    (
        "unknown top key",
        {"schema_version": 1, "stimuli": []},
        ": unknown key 'stimuli'; allowed keys: schema_version, stimulus",
    ),
    ("schema version", {"schema_version": 3}, " schema_version = 3: expected 1"),
    ("no schema version", {"stimulus": []}, ": missing key 'schema_version'"),
    (
        "stimulus not a list",
        {"schema_version": 1, "stimulus": {"id": "a"}},
        "stimulus = {id = 'a'}: expected [[stimulus]] tables",
    ),
    (
        "duplicate ids",
        {
            "schema_version": 1,
            "stimulus": [{"id": "a", "manifest": "a.stim.toml"}, {"id": "a", "manifest": "b.stim.toml"}],
        },
        " [stimulus #2] id = 'a': expected a unique id; stimulus #1 has it already",
    ),
    (
        "missing manifest",
        {"schema_version": 1, "stimulus": [{"id": "c", "manifest": "c.stim.toml"}]},
        " [stimulus #1] manifest = 'c.stim.toml': expected an existing manifest",
    ),
    (
        "not a manifest name",
        {"schema_version": 1, "stimulus": [{"id": "a", "manifest": "a.mkv"}]},
        " [stimulus #1] manifest = 'a.mkv': expected a path to a <name>.stim.toml file",
    ),
    (
        "manifest entry with layout",
        {"schema_version": 1, "stimulus": [{"id": "a", "manifest": "a.stim.toml", "layout": "separate"}]},
        " [stimulus #1]: unknown key 'layout'; allowed keys: id, manifest",
    ),
    (
        "unknown entry key",
        {"schema_version": 1, "stimulus": [entry(colour="red")]},
        " [stimulus #1]: unknown key 'colour'",
    ),
    (
        "foreign without layout",
        {"schema_version": 1, "stimulus": [entry(layout=None, left_rows=None)]},
        " [stimulus #1]: missing key 'layout'; expected the movie's layout (an entry without a manifest is a foreign movie and "
        "needs its layout)",
    ),
    (
        "foreign bad layout",
        {"schema_version": 1, "stimulus": [entry(layout="interlaced")]},
        " [stimulus #1] layout = 'interlaced': expected one of",
    ),
    (
        "foreign without row parity",
        {"schema_version": 1, "stimulus": [entry(left_rows=None)]},
        " [stimulus #1]: missing key 'left_rows'; expected even or odd (the left eye's rows) for layout 'row-interleaved'",
    ),
    (
        "foreign bad fps",
        {"schema_version": 1, "stimulus": [entry(fps=-1)]},
        " [stimulus #1] fps = -1: expected a positive frame rate",
    ),
    (
        "foreign bad range",
        {"schema_version": 1, "stimulus": [entry(color_range="pc")]},
        " [stimulus #1] color_range = 'pc': expected one of full, limited",
    ),
    (
        "foreign missing media",
        {"schema_version": 1, "stimulus": [entry(media={"file": "recordings/absent.mkv"})]},
        " [stimulus #1.media] file = 'recordings/absent.mkv': expected an existing media file",
    ),
    (
        "foreign unknown media key",
        {"schema_version": 1, "stimulus": [entry(media={"file": "recordings/pal.mkv", "sound": "x"})]},
        " [stimulus #1.media]: unknown key 'sound'",
    ),
    ("bad id", {"schema_version": 1, "stimulus": [entry(id="a b")]}, " [stimulus #1] id = 'a b': expected an id of"),
    (
        "entry not a table",
        {"schema_version": 1, "stimulus": ["a"]},
        " stimulus[0] = 'a': expected a [[stimulus]] table",
    ),
]


@pytest.mark.parametrize(("name", "data", "part"), REFUSALS, ids=[r[0] for r in REFUSALS])
def test_refusals_name_file_entry_and_key(tmp_path: Path, name: str, data: dict[str, Any], part: str) -> None:
    folder = make_folder(tmp_path, "a", "b")
    path = write_raw(folder, data)
    with pytest.raises(StimulusFormatError) as info:
        read_catalog(folder)
    assert str(info.value).startswith(f"catalog '{path}'"), str(info.value)
    assert part in str(info.value), str(info.value)


ENTRY_REFUSALS = [r for r in REFUSALS if isinstance(r[1].get("stimulus"), list) and r[1]["stimulus"]]


@pytest.mark.parametrize(("name", "data", "part"), ENTRY_REFUSALS, ids=[r[0] for r in ENTRY_REFUSALS])
def test_entry_by_entry_a_bad_entry_is_set_aside_with_its_error_and_the_rest_is_read(
    tmp_path: Path, name: str, data: dict[str, Any], part: str
) -> None:
    folder = make_folder(tmp_path, "a", "b")
    path = write_raw(
        folder, {"schema_version": 1, "stimulus": [*data["stimulus"], {"id": "b", "manifest": "b.stim.toml"}]}
    )
    catalog, broken = read_catalog_entries(folder)
    assert catalog.ids[-1:] == ("b",) and catalog.source == path
    (bad,) = broken
    assert bad.error.startswith(f"catalog '{path}'") and part in bad.error, bad.error


def test_entry_by_entry_the_file_itself_must_be_a_catalog(tmp_path: Path) -> None:
    folder = make_folder(tmp_path, "a")
    write_raw(folder, {"schema_version": 3, "stimulus": [{"id": "a", "manifest": "a.stim.toml"}]})
    with pytest.raises(StimulusFormatError, match=r"schema_version = 3: expected 1"):
        read_catalog_entries(folder)


def test_entry_by_entry_a_missing_media_file_names_the_entry_and_a_bad_id_is_none(tmp_path: Path) -> None:
    folder = make_folder(tmp_path, "a")
    write_raw(folder, {"schema_version": 1, "stimulus": [
        {"id": "c", "manifest": "c.stim.toml"}, entry(id="pal", media={"file": "recordings/absent.mkv"}),
        entry(id="a b"), {"id": "a", "manifest": "a.stim.toml"}, {"id": "a", "manifest": "a.stim.toml"}]})  # fmt: skip
    catalog, broken = read_catalog_entries(folder)
    assert catalog.ids == ("a",)
    assert broken == (
        BrokenEntry(index=1, id="c", error=broken[0].error), BrokenEntry(index=2, id="pal", error=broken[1].error),
        BrokenEntry(index=3, id=None, error=broken[2].error), BrokenEntry(index=5, id=None, error=broken[3].error),
    )  # fmt: skip
    assert "[stimulus #1] manifest = 'c.stim.toml': expected an existing manifest" in broken[0].error
    assert "[stimulus #2.media] file = 'recordings/absent.mkv': expected an existing media file" in broken[1].error
    assert "[stimulus #5] id = 'a': expected a unique id; stimulus #4 has it already" in broken[3].error
    with pytest.raises(StimulusFormatError, match="stimulus #1"):
        read_catalog(folder)  # the strict reader refuses the file for its first bad entry


def test_refuses_bad_toml_missing_file_and_non_folder(tmp_path: Path) -> None:
    with pytest.raises(StimulusFormatError, match=f"catalog '{tmp_path / 'catalog.toml'}': file not found"):
        read_catalog(tmp_path)
    (tmp_path / "catalog.toml").write_text("[[stimulus]\n", encoding="utf-8")
    with pytest.raises(StimulusFormatError, match="catalog.toml': not valid TOML"):
        read_catalog(tmp_path)
    with pytest.raises(StimulusFormatError, match="not a folder"):
        read_catalog(tmp_path / "catalog.toml")


def test_write_refuses_duplicates_and_leaves_the_old_file(tmp_path: Path) -> None:
    folder = make_folder(tmp_path, "a")
    write_catalog(folder, Catalog(entries=(ManifestEntry(id="a", manifest="a.stim.toml"),)))
    before = (folder / "catalog.toml").read_text(encoding="utf-8")
    twice = Catalog(entries=(ManifestEntry(id="a", manifest="a.stim.toml"), PAL, PAL))
    with pytest.raises(StimulusFormatError, match=r"\[stimulus #3\] id = 'pal-recording': expected a unique id"):
        write_catalog(folder, twice)
    assert (folder / "catalog.toml").read_text(encoding="utf-8") == before
    assert list(folder.glob(".*")) == []


def test_a_save_removes_what_killed_saves_left_but_not_a_save_in_progress(tmp_path: Path) -> None:
    folder = make_folder(tmp_path, "a")
    catalog = Catalog(entries=(ManifestEntry(id="a", manifest="a.stim.toml"),))
    write_catalog(folder, catalog)
    dead = [temp_path(folder / "catalog.toml", token) for token in ("dead" * 4, "0123456789abcdef")]
    live = temp_path(folder / "catalog.toml", "f" * 16)
    other = temp_path(folder / "a.stim.toml", "dead" * 4)  # another target's: not this save's business
    for path in (*dead, live, other):
        path.write_text("half a catalog", encoding="utf-8")
    old = time.time() - STALE_AFTER_S - 1
    for path in (*dead, other):
        os.utime(path, (old, old))
    write_catalog(folder, catalog)
    assert not any(path.exists() for path in dead) and live.exists() and other.exists()
    assert sorted(p.name for p in folder.glob(".*.tmp")) == [other.name, live.name]
    assert read_catalog(folder) == catalog
    assert remove_stale_temps(folder / "catalog.toml", now=time.time() + STALE_AFTER_S + 1) == [live]
