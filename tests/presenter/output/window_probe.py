"""Child process for the window tests: open each scenario's rig as a WindowOutput, draw one frame of the
test pattern, and write what every window and surface holds (run as `python -m`, under X).

    python -m tests.presenter.output.window_probe OUT_DIR SCENARIOS_JSON

SCENARIOS_JSON is a list of {"name", "rig", "frame"}. For each scenario OUT_DIR/<name>.json says what
was opened (or the OutputError that refused it), OUT_DIR/<name>-window<i>.npy is window i's back buffer
and OUT_DIR/<name>-<surface>.npy each compositor surface. A frame-sequential rig is then swapped by its
pair clock twice: OUT_DIR/<name>-swap<k>.npy is what the window held at its k-th buffer swap. Then frame + 1 goes into the standby image (flushed),
frame is drawn again, the standby image is promoted: OUT_DIR/<name>-standby-window<i>.npy. The GL work must stay out of the pytest
process, which holds the shared EGL context (EGL and GLX in one thread break: a GLX make-current after it fails).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import glfw
import numpy as np

from presenter.core import FrameSequentialClock, VirtualClock
from presenter.errors import OutputError
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.frames import ArraySource
from presenter.output.window import WindowOutput
from presenter.rig import load_rig
from protocol.testpattern import make_stereo_frames

FRAMES = 4
EYE_SIZE = (160, 120)


def stimulus() -> ArraySource:
    left, right = make_stereo_frames(FRAMES, *EYE_SIZE)
    return ArraySource.from_rgb(np.stack(list(left)), np.stack(list(right)), stimulus_id="pattern", fps=25)


def probe(out: Path, name: str, rig_path: str, frame: int) -> dict[str, Any]:
    try:
        output = WindowOutput(load_rig(rig_path), title=f"probe {name}")
    except OutputError as exc:
        return {"error": str(exc)}
    with output:
        output.preload(stimulus())
        output.render(StereoPlan.of("pattern", frame))
        for index in range(output.window_count):
            np.save(out / f"{name}-window{index}.npy", output.read_window(index))
        for surface, image in output.read_all().items():
            np.save(out / f"{name}-{surface}.npy", image)
        facts = {
            "windows": output.window_count,
            "window_sizes": [list(output.window_size(i)) for i in range(output.window_count)],
            "fullscreen": output.fullscreen,
            "surfaces": list(output.surface_names),
            "buffer_size_px": list(output.settings.size_px),
            "monitor_refresh_hz": output.monitor_refresh_hz,
            "routes": [[r.surface, r.window, r.kind, list(r.viewport_px)] for r in output.layout.routes],
        }
        if output.settings.mode == "frame-sequential":
            facts["swaps"] = _sequential_swaps(out, name, output)
        output.present()
        output.render_standby(StereoPlan.of("pattern", frame + 1))
        output.flush()  # as the service's OutputPort leaves a standby image: started, not waited for
        output.render(StereoPlan.of("pattern", frame))
        output.promote_standby()
        for index in range(output.window_count):
            np.save(out / f"{name}-standby-window{index}.npy", output.read_window(index))
        output.present()
        return facts


def _sequential_swaps(out: Path, name: str, output: WindowOutput) -> int:
    """Two pairs through the pair clock; what the window held at each buffer swap."""
    swap_buffers = glfw.swap_buffers
    swaps = [0]

    def recorded(handle: Any) -> None:
        np.save(out / f"{name}-swap{swaps[0]}.npy", output.read_window(0))
        swaps[0] += 1
        swap_buffers(handle)

    glfw.swap_buffers = recorded
    try:
        clock = FrameSequentialClock(VirtualClock(120.0, present=output.present), show_eye=output.show_eye)
        clock.swap()
        clock.swap()
    finally:
        glfw.swap_buffers = swap_buffers
    return swaps[0]


Probe = Callable[[Path, str, str, int], dict[str, Any]]


def main(probe: Probe = probe) -> int:
    """Run `probe` on each scenario of the command line (OUT_DIR SCENARIOS_JSON), writing its facts."""
    out = Path(sys.argv[1])
    for scenario in json.loads(sys.argv[2]):
        facts = probe(out, scenario["name"], scenario["rig"], scenario["frame"])
        (out / f"{scenario['name']}.json").write_text(json.dumps(facts), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
