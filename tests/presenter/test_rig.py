"""Rig files: every sample loads; every refusal names file, section, key, the bad value and what is allowed;
overrides are validated like files."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import tomli_w

from presenter.core import PresenterCore
from presenter.errors import RigError
from presenter.rig import (
    OUTPUT_MODES,
    RIGS_DIR,
    core_config,
    load_rig,
    parse_rig,
    resolve_rig,
    rig_to_dict,
    with_overrides,
)

SAMPLES = sorted(RIGS_DIR.glob("*.toml"))
MINIMAL = 'schema_version = 1\n[output]\nmode = "side-by-side"\n[display]\nkind = "offscreen"\nsize_px = [640, 480]\n'


def _write(tmp_path: Path, text: str, name: str = "lab2.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _refusal(tmp_path: Path, text: str) -> str:
    path = _write(tmp_path, text)
    with pytest.raises(RigError) as info:
        load_rig(path)
    message = str(info.value)
    assert message.startswith(f"rig {str(path)!r}"), message
    return message[len(f"rig {str(path)!r}") :]


def test_the_six_sample_rigs_are_there() -> None:
    assert {p.name for p in SAMPLES} >= {
        "offscreen.toml",
        "preview-window.toml",
        "polarized-dual-projector.toml",
        "spanning-dual-projector.toml",
        "quad-buffer.toml",
        "passive-3d-monitor.toml",
    }


@pytest.mark.parametrize("path", SAMPLES, ids=[p.stem for p in SAMPLES])
def test_every_sample_rig_loads_and_is_commented(path: Path) -> None:
    rig = load_rig(path)
    assert rig.source == str(path) and rig.schema_version == 1 and rig.description
    assert rig.output.mode in OUTPUT_MODES
    assert rig.network.commands.startswith("tcp://127.0.0.1:")  # never the lab network by default
    assert path.read_text(encoding="utf-8").startswith("# ")  # an operator's introduction comes first
    assert parse_rig(rig_to_dict(rig), source=rig.source) == rig


def test_sample_rigs_say_what_their_names_say() -> None:
    rigs = {p.stem: load_rig(p) for p in SAMPLES}
    offscreen = rigs["offscreen"]
    assert (offscreen.display.kind, offscreen.display.refresh_hz, offscreen.clock.kind) == ("offscreen", 60.0, "paced")
    pal = rigs["offscreen-50hz"]  # what the animator's 50 fps stimuli play on
    assert (pal.display.kind, pal.display.refresh_hz, pal.clock.kind) == ("offscreen", 50.0, "paced")
    assert pal.output == offscreen.output and pal.network == offscreen.network
    assert rigs["preview-window"].display.kind == "window"
    polarized = rigs["polarized-dual-projector"]
    assert (polarized.output.mode, polarized.output.dual_projector) == ("dual-projector", "two-windows")
    assert len(polarized.display.monitors) == 2
    assert polarized.eyes.left.mirror_h and polarized.eyes.right.mirror_h
    assert rigs["spanning-dual-projector"].output.dual_projector == "spanning"
    assert rigs["quad-buffer"].output.mode == "quad-buffer"
    assert rigs["passive-3d-monitor"].output.mode == "row-interleaved"


def test_defaults_fill_what_a_minimal_rig_leaves_out(tmp_path: Path) -> None:
    rig = load_rig(_write(tmp_path, MINIMAL))
    assert rig.network.commands == "tcp://127.0.0.1:5555" and rig.network.events == "tcp://127.0.0.1:5556"
    assert rig.clock.kind == "paced"  # offscreen has no vsync
    assert rig.display.refresh_hz == 60.0 and not rig.display.allow_resample
    assert rig.eyes.left.scale == 1.0 and rig.eyes.right.offset_px == (0.0, 0.0) and not rig.eyes.swap_eyes
    assert rig.output.background_rgb == (0.0, 0.0, 0.0) and rig.gpu.memory_budget_mb == 2048
    window = load_rig(_write(tmp_path, MINIMAL.replace('"offscreen"', '"window"'), "w.toml"))
    assert window.clock.kind == "swap"


def test_unknown_section_is_refused(tmp_path: Path) -> None:
    message = _refusal(tmp_path, MINIMAL + "[outptu]\nmode = 'anaglyph'\n")
    assert message == (
        ": unknown section [outptu]; allowed keys: clock, controllers, description, display, eyes, gpu, mirror, network, "
        "output, overlays, schema_version"
    )


def test_unknown_subsection_is_refused(tmp_path: Path) -> None:
    message = _refusal(tmp_path, MINIMAL + "[eyes.middle]\nscale = 1.0\n")
    assert message == " [eyes]: unknown section [eyes.middle]; allowed keys: left, right, swap_eyes"


def test_unknown_key_is_refused(tmp_path: Path) -> None:
    message = _refusal(tmp_path, MINIMAL.replace('mode = "side-by-side"', 'mode = "side-by-side"\nmdoe = 1'))
    assert message == (
        " [output]: unknown key 'mdoe'; allowed keys: anaglyph, anaglyph_gains_left, anaglyph_gains_right, background_rgb, dual_projector, left_cells, left_columns, left_rows, mode, quad_buffer, sync, sync_corner, sync_size_px"
    )
    message = _refusal(tmp_path, "colour = 'red'\n" + MINIMAL)
    assert message == (
        ": unknown key 'colour'; allowed keys: clock, controllers, description, display, eyes, gpu, mirror, network, output, "
        "overlays, schema_version"
    )


@pytest.mark.parametrize(
    ("section", "line", "expected"),
    [
        (
            "output",
            'mode = "quadbuffer"',
            " [output] mode = 'quadbuffer': expected one of quad-buffer, dual-projector, side-by-side, top-bottom, "
            "row-interleaved, column-interleaved, checkerboard, anaglyph, frame-sequential, mono-left, mono-right",
        ),
        (
            "output",
            'anaglyph = "blue-yellow"',
            " [output] anaglyph = 'blue-yellow': expected one of dubois, red-cyan, green-magenta, green-magenta-dubois, "
            "amber-blue, amber-blue-dubois",
        ),
        ("output", "left_rows = 0", " [output] left_rows = 0: expected one of even, odd"),
        (
            "output",
            "background_rgb = [1.0, 0.5]",
            " [output] background_rgb = [1.0, 0.5]: expected [red, green, blue], each 0..1",
        ),
        (
            "output",
            "background_rgb = [0, 0, 255]",
            " [output] background_rgb = [0, 0, 255]: expected [red, green, blue], each 0..1",
        ),
        ("display", "refresh_hz = 0", " [display] refresh_hz = 0: expected a number, 0 < refresh_hz <= 1000"),
        ("display", 'refresh_hz = "60"', " [display] refresh_hz = '60': expected a number, 0 < refresh_hz <= 1000"),
        ("display", "allow_resample = 1", " [display] allow_resample = 1: expected true or false"),
        (
            "display",
            "refresh_tolerance = 0.5",
            " [display] refresh_tolerance = 0.5: expected a number, 0 < refresh_tolerance <= 0.2",
        ),
        (
            "display",
            "monitors = [0, 1, 2]",
            " [display] monitors = [0, 1, 2]: expected a list of one or two monitors, each a name (string) or an index (0, 1, ...)",
        ),
        (
            "display",
            "monitors = [-1]",
            " [display] monitors = [-1]: expected a list of one or two monitors, each a name (string) or an index (0, 1, ...)",
        ),
        (
            "gpu",
            "memory_budget_mb = 1.5",
            " [gpu] memory_budget_mb = 1.5: expected a whole number, 1 <= memory_budget_mb <= 1048576",
        ),
        (
            "network",
            'commands = "tcp://127.0.0.1"',
            " [network] commands = 'tcp://127.0.0.1': expected tcp://HOST:PORT (port 1..65535), ipc://PATH or inproc://NAME",
        ),
        (
            "network",
            'events = "udp://127.0.0.1:5556"',
            " [network] events = 'udp://127.0.0.1:5556': expected tcp://HOST:PORT (port 1..65535), ipc://PATH or inproc://NAME",
        ),
        ("clock", 'kind = "wall"', " [clock] kind = 'wall': expected one of virtual, paced, swap"),
        ("eyes.left", "scale = 0", " [eyes.left] scale = 0: expected a number, 0 < scale <= 10"),
        (
            "eyes.right",
            "offset_px = [1, true]",
            " [eyes.right] offset_px = [1, true]: expected [x, y] in pixels (+x right, +y up), each within +-16384",
        ),
        ("eyes.right", 'mirror_h = "yes"', " [eyes.right] mirror_h = 'yes': expected true or false"),
        ("overlays.fixation", "x = 1.2", " [overlays.fixation] x = 1.2: expected a number, -1 <= x <= 1"),
        (
            "overlays.fixation",
            "radius = 0.0",
            " [overlays.fixation] radius = 0.0: expected a number, 0 < radius <= 0.5",
        ),
        (
            "overlays.photodiode",
            'corner = "top-left"',
            " [overlays.photodiode] corner = 'top-left': expected one of tl, tr, bl, br",
        ),
        (
            "overlays.photodiode",
            "size_px = 0",
            " [overlays.photodiode] size_px = 0: expected a whole number, 1 <= size_px <= 2048",
        ),
        ("mirror", "enabled = 1", " [mirror] enabled = 1: expected true or false"),
        ("mirror", "size_px = [640]", " [mirror] size_px = [640]: expected [width, height], whole pixels 1..16384"),
        ("mirror", "every = 0", " [mirror] every = 0: expected a whole number, 1 <= every <= 1000"),
    ],
)
def test_bad_values_are_refused_naming_section_key_value_and_what_is_allowed(
    tmp_path: Path, section: str, line: str, expected: str
) -> None:
    base = MINIMAL.replace('mode = "side-by-side"\n', "") if line.startswith("mode") else MINIMAL
    if section in ("output", "display"):
        text = base.replace(f"[{section}]\n", f"[{section}]\n{line}\n")
    else:
        text = base + f"[{section}]\n{line}\n"
    assert _refusal(tmp_path, text) == expected


def test_display_size_refusals(tmp_path: Path) -> None:
    assert _refusal(tmp_path, MINIMAL.replace("[640, 480]", "[640, 0]")) == (
        " [display] size_px = [640, 0]: expected [width, height], whole pixels 1..16384"
    )
    assert _refusal(tmp_path, MINIMAL.replace("size_px = [640, 480]\n", "")) == (
        " [display]: missing key 'size_px'; expected [width, height] in pixels for kind = 'offscreen' "
        "(only fullscreen can take the monitor's mode)"
    )


def test_missing_or_wrong_schema_version_and_missing_mode(tmp_path: Path) -> None:
    assert _refusal(tmp_path, MINIMAL.replace("schema_version = 1\n", "")) == (
        ": missing key 'schema_version'; expected 1 (the rig schema this presenter reads)"
    )
    assert _refusal(tmp_path, MINIMAL.replace("schema_version = 1", "schema_version = 2")) == (
        " schema_version = 2: expected 1 (the rig schema this presenter reads)"
    )
    assert _refusal(tmp_path, MINIMAL.replace('mode = "side-by-side"\n', "")) == (
        " [output]: missing key 'mode'; expected one of quad-buffer, dual-projector, side-by-side, top-bottom, "
        "row-interleaved, column-interleaved, checkerboard, anaglyph, frame-sequential, mono-left, mono-right"
    )
    assert _refusal(tmp_path, 'schema_version = 1\ndisplay = 3\n[output]\nmode = "anaglyph"\n') == (
        " display = 3: expected a table"
    )


def test_rules_across_sections(tmp_path: Path) -> None:
    dual = MINIMAL.replace('"side-by-side"', '"dual-projector"').replace('kind = "offscreen"', 'kind = "fullscreen"')
    assert _refusal(tmp_path, dual + 'monitors = ["DP-1"]\n[clock]\nkind = "swap"\n') == (
        " [display] monitors = ['DP-1']: expected two monitors (name or index, one per projector) for "
        "[output] mode = 'dual-projector' with dual_projector = 'two-windows' in fullscreen"
    )
    assert _refusal(tmp_path, dual + "monitors = [1, 1]\n") == (
        " [display] monitors = [1, 1]: expected two different monitors"
    )
    assert load_rig(_write(tmp_path, dual + 'monitors = ["DP-1", 1]\n', "ok.toml")).display.monitors == ("DP-1", 1)
    assert _refusal(tmp_path, MINIMAL + '[clock]\nkind = "swap"\n') == (
        " [clock] kind = 'swap': expected one of paced, virtual (an offscreen display has no vsync), "
        "or [display] kind = window, fullscreen"
    )
    assert _refusal(tmp_path, MINIMAL + '[network]\nevents = "tcp://127.0.0.1:5555"\n') == (
        " [network] events = 'tcp://127.0.0.1:5555': expected an endpoint different from commands"
    )
    assert _refusal(tmp_path, MINIMAL + "[mirror]\nenabled = true\n") == (
        " [mirror] enabled = true: expected false for [display] kind = 'offscreen' (no display to open the "
        "mirror window on), or [display] kind = window, fullscreen"
    )
    window = MINIMAL.replace('kind = "offscreen"', 'kind = "window"')
    mirrored = load_rig(_write(tmp_path, window + "[mirror]\nenabled = true\nsize_px = [640, 300]\n", "m.toml"))
    assert (mirrored.mirror.enabled, mirrored.mirror.size_px, mirrored.mirror.every) == (True, (640, 300), 1)
    assert load_rig(_write(tmp_path, window, "plain.toml")).mirror.enabled is False  # off unless asked for


def test_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(RigError, match=r"^rig '.*nope\.toml': file not found$"):
        load_rig(tmp_path / "nope.toml")
    message = _refusal(tmp_path, MINIMAL + "[output\n")
    assert message.startswith(": not valid TOML (") and "line 7" in message


def test_with_mode_and_overrides_are_validated_like_the_file(tmp_path: Path) -> None:
    rig = load_rig(_write(tmp_path, MINIMAL))
    anaglyph = rig.with_mode("anaglyph")
    assert anaglyph.output.mode == "anaglyph" and anaglyph.display == rig.display and rig.output.mode == "side-by-side"
    with pytest.raises(RigError) as info:
        rig.with_mode("quadbuffer")
    assert str(info.value).startswith(
        f"rig '{tmp_path / 'lab2.toml'} (--mode)' [output] mode = 'quadbuffer': expected one of"
    )
    changed = rig.with_overrides({"display.refresh_hz": 120, "eyes.left.mirror_h": True, "overlays.fixation.x": -0.5})
    assert (changed.display.refresh_hz, changed.eyes.left.mirror_h, changed.overlays.fixation.x) == (120.0, True, -0.5)
    with pytest.raises(
        RigError, match=r"\(command line\)' \[display\]: unknown key 'refresh'; allowed keys: allow_resample"
    ):
        with_overrides(rig, {"display.refresh": 120})
    with pytest.raises(RigError, match=r"\(--rate\)' \[display\] refresh_hz = -1: expected a number"):
        with_overrides(rig, {"display.refresh_hz": -1}, origin="--rate")
    with pytest.raises(RigError, match=r"\(command line\)': unknown key 'mode'; allowed keys: clock"):
        with_overrides(rig, {"mode": "anaglyph"})
    with pytest.raises(RigError, match=r"\(command line\): override 'display\.': expected SECTION\.KEY$"):
        with_overrides(rig, {"display.": 1})
    with pytest.raises(RigError, match=r"override 'output\.mode\.x': 'mode' is not a section$"):
        with_overrides(rig, {"output.mode.x": 1})


def test_overriding_the_display_kind_moves_a_default_clock_along(tmp_path: Path) -> None:
    rig = load_rig(_write(tmp_path, MINIMAL))
    assert rig.with_overrides({"display.kind": "window"}).clock.kind == "swap"
    pinned = load_rig(_write(tmp_path, MINIMAL + '[clock]\nkind = "virtual"\n', "v.toml"))
    assert pinned.with_overrides({"display.kind": "window"}).clock.kind == "virtual"


def test_rig_to_dict_is_writable_toml_that_loads_back(tmp_path: Path) -> None:
    rig = load_rig(RIGS_DIR / "polarized-dual-projector.toml")
    path = tmp_path / "copy.toml"
    path.write_text(tomli_w.dumps(rig_to_dict(rig)), encoding="utf-8")
    assert load_rig(path) == dataclasses.replace(rig, source=str(path))


def test_resolve_rig_by_name_or_path(tmp_path: Path) -> None:
    assert resolve_rig("offscreen") == RIGS_DIR / "offscreen.toml"
    assert resolve_rig("quad-buffer.toml") == RIGS_DIR / "quad-buffer.toml"
    own = _write(tmp_path, MINIMAL)
    assert resolve_rig(own) == own
    with pytest.raises(
        RigError, match=r"^rig 'lab9': no such file, and no rig of that name in .*; available: .*offscreen"
    ):
        resolve_rig("lab9")


def test_core_config_carries_rate_rules_and_fixation_defaults() -> None:
    rig = load_rig(RIGS_DIR / "preview-window.toml")
    config = core_config(rig)
    assert (config.refresh_hz, config.allow_resample) == (60.0, True)
    assert config.fixation.visible and config.fixation.radius == 0.015 and not config.fixation.dimmed
    core = PresenterCore(config)
    assert core.fixation == config.fixation


def test_takeover_of_another_controllers_armed_trial_is_off_unless_the_rig_allows_it(tmp_path: Path) -> None:
    assert core_config(load_rig(_write(tmp_path, MINIMAL))).allow_takeover is False
    allowing = load_rig(_write(tmp_path, MINIMAL + "[controllers]\nallow_takeover = true\n"))
    assert allowing.controllers.allow_takeover and core_config(allowing).allow_takeover
    assert "[controllers] allow_takeover = 'yes': expected true or false" in _refusal(
        tmp_path, MINIMAL + "[controllers]\nallow_takeover = 'yes'\n"
    )


def test_curve_keys_are_named_relative_to_the_rig_file_and_the_mode_is_checked(tmp_path: Path) -> None:
    (tmp_path / "lab").mkdir()
    rig = load_rig(_write(tmp_path / "lab", MINIMAL + '[network]\nsecret_key = "keys/p.key_secret"\n'
                          'allowed_keys = "/etc/mirrorstim/controllers"\n'))  # fmt: skip
    assert rig.network.curve == "auto"
    assert rig.network.secret_key == str(tmp_path / "lab" / "keys" / "p.key_secret")
    assert rig.network.allowed_keys == "/etc/mirrorstim/controllers"  # absolute: as written
    assert rig.with_mode("anaglyph").network == rig.network  # an override keeps them
    assert load_rig(_write(tmp_path, MINIMAL)).network.secret_key is None
    assert "[network] curve = 'yes': expected one of auto, on, off" in _refusal(
        tmp_path, MINIMAL + "[network]\ncurve = 'yes'\n"
    )
    assert "[network] secret_key = '': expected a non-empty string" in _refusal(
        tmp_path, MINIMAL + "[network]\nsecret_key = ''\n"
    )
