"""Child process of test_screen's window test: show a patch and the grid in a window rig, print what was read back.

python -m tests.presenter.calibration.window_probe RIG.toml    # one JSON object on stdout
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from presenter.calibration import CalibrationScreen, DotGrid, Patch, measurement_rig


def main(rig_path: str) -> None:
    with CalibrationScreen(measurement_rig(Path(rig_path))) as screen:
        screen.show_patch(Patch(eye="right", channel="green", level=100 / 255, filter="right"))
        patch = screen.read_back() or {}
        grid = DotGrid(size_px=screen.region_size("left"))
        screen.show_grid("left", grid)
        shown = screen.read_back() or {}
    print(json.dumps({
        "patch": {eye: np.unique(image.reshape(-1, 3), axis=0).tolist() for eye, image in patch.items()},
        "grid_error": int(np.abs(shown["left"].astype(int) - grid.image()[..., None]).max()),
        "grid_other_eye_max": int(shown["right"].max()),
    }))  # fmt: skip


if __name__ == "__main__":
    main(sys.argv[1])
