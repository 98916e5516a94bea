"""The display calibration keys of a rig ([eyes.*.colour], crosstalk, response files): what they read
into, the defaults, and every refusal as one line naming the rig, the section, the key and the rule."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from presenter.errors import RigError
from presenter.gpu.settings import CompositorSettings
from presenter.rig import load_rig, parse_rig, rig_to_dict

MINIMAL = 'schema_version = 1\n[output]\nmode = "side-by-side"\n[display]\nkind = "offscreen"\nsize_px = [640, 480]\n'


def _rig_file(folder: Path, tables: str, files: dict[str, str] | None = None) -> Path:
    for name, text in (files or {}).items():
        (folder / name).write_text(text, encoding="utf-8")
    path = folder / "lab2.toml"
    path.write_text(MINIMAL + tables, encoding="utf-8")
    return path


def test_keys_read_into_the_eyes_and_round_trip(tmp_path: Path) -> None:
    csv = "code,r,g,b\n0,0.5,0.4,0.3\n0.5,20,10,30\n1,100.5,50.4,80.3\n"
    tables = (
        "[eyes.left]\ncrosstalk = 0.03\ncrosstalk_floor = [0.03, 0.04, 0.05]\n"
        "[eyes.left.colour]\ngamma = 2.1\ngain_rgb = [0.9, 1, 1]\nmatrix = [[0.9, 0.1, 0], [0, 1, 0], [0, 0, 1]]\n"
        '[eyes.right.colour]\nresponse = "right.csv"\ntarget_gamma = 1.0\n'
    )
    rig = load_rig(_rig_file(tmp_path, tables, {"right.csv": csv}))
    left, right = rig.eyes.left, rig.eyes.right
    assert left.crosstalk == (0.03,) * 3 and left.crosstalk_floor == (0.03, 0.04, 0.05)
    assert left.colour is not None and left.colour.gamma == (2.1,) * 3 and left.colour.target_gamma == 2.2
    assert right.colour is not None and right.colour.response == str(tmp_path / "right.csv")  # beside the rig
    assert right.colour.display_gamma == (1.0,) * 3 and right.crosstalk == (0.0,) * 3
    assert parse_rig(rig_to_dict(rig), source=rig.source) == rig
    # the compositor's calibration: the response normalised per channel, (L - L(0)) / (L(1) - L(0))
    settings = CompositorSettings.from_rig(rig)
    colour = settings.right_calibration.colour
    assert colour is not None and colour.response_codes == (0.0, 0.5, 1.0)
    assert np.allclose(colour.response_luminance, [[0, 0, 0], [0.195, 0.192, 0.372], [1, 1, 1]], atol=1e-3)
    assert settings.left_calibration.colour is not None
    assert np.allclose(settings.left_calibration.colour.linear_matrix, [[0.81, 0.1, 0], [0, 1, 0], [0, 0, 1]])


def test_no_keys_no_calibration(tmp_path: Path) -> None:
    settings = CompositorSettings.from_rig(load_rig(_rig_file(tmp_path, "")))
    assert settings.left_calibration.colour is None and not settings.left_calibration.cancels_crosstalk
    assert settings.right_calibration.colour is None and not settings.right_calibration.cancels_crosstalk


BAD_KEYS = [
    ("[eyes.left]\ncrosstalk = 0.5", "[eyes.left] crosstalk = 0.5: expected a number or [r, g, b], each 0 <= crosstalk < 0.5"),
    ("[eyes.left]\ncrosstalk = [0.1, -0.1, 0]",
     "[eyes.left] crosstalk = [0.1, -0.1, 0]: expected a number or [r, g, b], each 0 <= crosstalk < 0.5"),
    ("[eyes.right]\ncrosstalk_floor = 0.7",
     "[eyes.right] crosstalk_floor = 0.7: expected a number or [r, g, b], each 0 <= crosstalk_floor < 0.5"),
    ('[eyes.left.colour]\ngamma = 2.2\nresponse = "x.csv"',
     "[eyes.left.colour] response = 'x.csv': expected either gamma or response, not both"),
    ("[eyes.left.colour]\nmatrix = [[1, 0], [0, 1]]",
     "[eyes.left.colour] matrix = [[1, 0], [0, 1]]: expected 3 rows of 3 numbers, each within +-16 (linear light, row-major)"),
    ("[eyes.left.colour]\nmatrix = [[1, 2, 3], [2, 4, 6], [0, 0, 1]]",
     "[eyes.left.colour] matrix = [[1, 2, 3], [2, 4, 6], [0, 0, 1]]: expected a matrix that is not singular (|determinant| >= 1e-06)"),
    ("[eyes.left.colour]\ngama = 2.2",
     "[eyes.left.colour]: unknown key 'gama'; allowed keys: gain_rgb, gamma, matrix, response, target_gamma"),
    ("[eyes.left.colour]\ngain_rgb = [0, 1, 1]", "[eyes.left.colour] gain_rgb = [0, 1, 1]: expected [r, g, b], each 0 < gain <= 1"),
    ("[eyes.left.colour]\ngamma = [2.2, 2.2]",
     "[eyes.left.colour] gamma = [2.2, 2.2]: expected a number or [r, g, b], each 0.1 <= gamma <= 4"),
    ("[eyes.right.colour]\ntarget_gamma = 0", "[eyes.right.colour] target_gamma = 0: expected a number, 0.1 <= target_gamma <= 10"),
]  # fmt: skip


@pytest.mark.parametrize(("tables", "expected"), BAD_KEYS)
def test_bad_keys_are_refused_in_one_line(tmp_path: Path, tables: str, expected: str) -> None:
    path = _rig_file(tmp_path, tables + "\n")
    with pytest.raises(RigError) as info:
        load_rig(path)
    assert str(info.value) == f"rig {str(path)!r} {expected}"


BAD_FILES = [
    ("code,r,g,b\n0,0,0,0\n0.5,1,3,1\n1,2,2,3\n", "column g, line 4: expected luminance strictly increasing with code"),
    ("code,r,g,b\n0,0,0,0\n0.5,1,1,1\n0.5,2,2,2\n1,3,3,3\n",
     "column code: expected 0 in the first row, 1 in the last, strictly increasing"),
    ("code,red,g,b\n0,0,0,0\n1,1,1,1\n", "expected the header line 'code,r,g,b'"),
    ("code,r,g,b\n0,0,0,0\n", "1 data row(s): expected 2 to 4096 rows of code,r,g,b"),
    ("code,r,g,b\n" + "".join(f"{i / 4096},{i},{i},{i}\n" for i in range(4097)),
     "4097 data row(s): expected 2 to 4096 rows of code,r,g,b"),
    ("code,r,g,b\n0,0,0,0\n0.5,1,1,1\n0.9,2,2,2\n", "column code: expected 0 in the first row, 1 in the last, strictly increasing"),
    ("code,r,g,b\n0,0,0,0\n0.5,x,1,1\n1,2,2,2\n", "line 3: expected four numbers (code,r,g,b)"),
    ("code,r,g,b\n0,0,0,0\n0.5,nan,1,1\n1,2,2,2\n", "line 3: expected four numbers (code,r,g,b)"),
    ("code,r,g,b\n0,0,0,0\n1,1,1\n", "line 3: expected four numbers (code,r,g,b)"),
]  # fmt: skip


@pytest.mark.parametrize(("text", "expected"), BAD_FILES)
def test_bad_response_files_refuse_the_rig(tmp_path: Path, text: str, expected: str) -> None:
    path = _rig_file(tmp_path, '[eyes.right.colour]\nresponse = "right.csv"\n', {"right.csv": text})
    with pytest.raises(RigError) as info:
        load_rig(path)
    response = tmp_path / "right.csv"
    assert str(info.value) == f"rig {str(path)!r} [eyes.right.colour] response = '{response}': {expected}"


def test_a_missing_response_file_is_named(tmp_path: Path) -> None:
    path = _rig_file(tmp_path, '[eyes.left.colour]\nresponse = "nowhere.csv"\n')
    with pytest.raises(
        RigError, match=r"\[eyes.left.colour\] response = '.*nowhere.csv': cannot read it \(No such file"
    ):
        load_rig(path)


def test_a_response_too_fine_for_the_inverse_table_stops_the_presenter(tmp_path: Path) -> None:
    # two rows inside one cell of the pass' inverse table, a sharp bend between: beyond 1 code of 16 bits
    path = _rig_file(tmp_path, '[eyes.left.colour]\nresponse = "bent.csv"\n',
                     {"bent.csv": "code,r,g,b\n0,0,0,0\n0.1,0.3,0.3,0.3\n0.9,0.300001,0.300001,0.300001\n1,1,1,1\n"})  # fmt: skip
    rig = load_rig(path)
    with pytest.raises(RigError) as info:
        CompositorSettings.from_rig(rig)
    message = str(info.value)
    assert message.startswith(f"rig {str(path)!r} [eyes.left.colour] response = '{tmp_path / 'bent.csv'}': expected")
    assert "16384-entry inverse table holds within 1 code of 16 bits; it is " in message
    assert message.endswith("codes off (measure more rows where the curve bends)")
