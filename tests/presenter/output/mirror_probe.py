"""Child process for the mirror window tests: open each scenario's rig (with `[mirror] enabled = true`)
as a WindowOutput, draw a frame of the test pattern, and write what the subjects' surfaces and the
mirror window hold (run as `python -m`, under X).

    python -m tests.presenter.output.mirror_probe OUT_DIR SCENARIOS_JSON

SCENARIOS_JSON is a list of {"name", "rig", "frame"}. For each scenario: OUT_DIR/<name>-<surface>.npy is
each surface as drawn, <name>-mirror-window.npy the mirror window's back buffer after it was shown
(before its swap), <name>-mirror.npy its composition after `present`, <name>-mirror-off.npy the
composition again with the line empty; OUT_DIR/<name>.json the geometry, then what happened when the
mirror's close button was pressed (the output presents on without it). The GL work stays out of the
pytest process (see window_probe).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import glfw
import numpy as np

from presenter.gpu.stereo_plan import StereoPlan
from presenter.output.window import WindowOutput
from presenter.rig import load_rig
from tests.presenter.output.window_probe import main, stimulus

LINE = "pattern  frame 2  trial t1  playing  missed 0"


def probe(out: Path, name: str, rig_path: str, frame: int) -> dict[str, Any]:
    with WindowOutput(load_rig(rig_path), title=f"probe {name}") as output:
        mirror = output.mirror
        assert mirror is not None and output.shows_status
        output.preload(stimulus())
        output.render(StereoPlan.of("pattern", frame))
        output.show_status(LINE)
        for surface, image in output.read_all().items():
            np.save(out / f"{name}-{surface}.npy", image)
        geometry = mirror.geometry(output.layout.buffer_size_px, len(output.layout.routes))
        mirror.compose(output.mirror_sources(), output.layout.buffer_size_px)
        mirror.show()
        np.save(out / f"{name}-mirror-window.npy", mirror.read_window())
        mirror.swap()
        output.present()  # the way serve updates it
        np.save(out / f"{name}-mirror.npy", mirror.read())
        updates = mirror.updates
        output.render(StereoPlan.of("pattern", frame))
        output.show_status("")
        output.present()
        np.save(out / f"{name}-mirror-off.npy", mirror.read())
        facts: dict[str, Any] = {
            "size_px": list(mirror.size_px),
            "window_size_px": list(mirror.window.size_px),
            "cells": [list(cell) for cell in geometry.cells],
            "band": list(geometry.band),
            "surfaces": list(output.surface_names),
            "updates": [updates, mirror.updates],
            "subject_windows": output.window_count,
            "title": glfw.get_window_title(mirror.handle) if hasattr(glfw, "get_window_title") else None,
        }
        glfw.set_window_should_close(mirror.handle, True)  # as the close button does
        output.render(StereoPlan.of("pattern", frame + 1))
        output.present()
        facts["after_close"] = {"mirror": output.mirror is not None, "should_close": output.should_close,
                                "shows_status": output.shows_status}  # fmt: skip
        output.render(StereoPlan.of("pattern", frame))
        output.present()  # presenting goes on
        facts["after_close"]["presented"] = True
        return facts


if __name__ == "__main__":
    raise SystemExit(main(probe))
