"""A readback table of the display calibration: per correction, flat patches shown to both eyes in
quad-buffer mode, the code the numpy formula expects (calibration_reference.py) and the code read back.

    .venv/bin/python -m tests.presenter.gpu.readback_table            # the table, as text
    .venv/bin/python -m tests.presenter.gpu.readback_table --json     # one JSON object
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from presenter.gpu.settings import CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.frames import ArraySource
from presenter.output.offscreen import OffscreenOutput
from presenter.rig import load_rig
from tests.presenter.gpu.calibration_reference import CORRECTIONS, shown, write_rig

# (left eye's patch, right eye's patch at the same place), 8-bit codes
PATCHES = [((0, 0, 0), (255, 255, 255)), ((64, 64, 64), (0, 0, 0)), ((128, 128, 128), (128, 128, 128)),
           ((255, 255, 255), (64, 64, 64)), ((200, 100, 50), (50, 100, 200))]  # fmt: skip
STRIPE_PX = 16


def readback(folder: Path) -> list[dict[str, object]]:
    rows: list[dict[str, object]] = []
    width, height = STRIPE_PX * len(PATCHES), STRIPE_PX
    frames = {eye: np.zeros((1, height, width, 3), np.uint8) for eye in ("left", "right")}
    for index, (left, right) in enumerate(PATCHES):
        frames["left"][0, :, index * STRIPE_PX : (index + 1) * STRIPE_PX] = left
        frames["right"][0, :, index * STRIPE_PX : (index + 1) * STRIPE_PX] = right
    source = ArraySource.from_rgb(frames["left"], frames["right"], stimulus_id="patches")
    values = {eye: frame[0] / 255.0 for eye, frame in frames.items()}
    with OffscreenOutput(CompositorSettings(mode="quad-buffer", size_px=(width, height))) as output:
        output.preload(source)
        for correction, eyes in CORRECTIONS.items():
            case = folder / correction
            case.mkdir()
            rig = load_rig(write_rig(case, "quad-buffer", (width, height), eyes))
            output.settings = CompositorSettings.from_rig(rig, texture_filter="nearest")
            output.render(StereoPlan.of("patches", 0))
            got = output.read_all()
            expected = shown(values, eyes, case, crosstalk=True)
            for index, patch in enumerate(PATCHES):
                centre = (height // 2, index * STRIPE_PX + STRIPE_PX // 2)
                for eye_index, eye in enumerate(("left", "right")):
                    rows.append({
                        "correction": correction, "eye": eye, "input": list(patch[eye_index]),
                        "other_eye_input": list(patch[1 - eye_index]),
                        "expected": [round(float(v) * 255.0, 2) for v in expected[eye][centre]],
                        "shown": [int(v) for v in got[eye][centre]],
                    })  # fmt: skip
    return rows


def table(rows: list[dict[str, object]]) -> str:
    lines = [
        f"{'correction':10} {'eye':5} {'input':15} {'other eye':15} {'expected (numpy)':26} {'shown':15} {'max |d|':>7}"
    ]
    for row in rows:
        expected, got = np.asarray(row["expected"]), np.asarray(row["shown"])
        lines.append(
            f"{row['correction']:10} {row['eye']:5} {str(tuple(row['input'])):15} {str(tuple(row['other_eye_input'])):15} "  # type: ignore[arg-type]
            f"{'(' + ', '.join(f'{v:6.2f}' for v in expected) + ')':26} {str(tuple(got.tolist())):15} "
            f"{np.abs(expected - got).max():7.2f}"
        )
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true", help="one JSON object instead of the table")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="readback-") as folder:
        rows = readback(Path(folder))
    print(json.dumps({"rows": rows}) if args.json else table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
