"""The end-to-end demo: author a catalog of stereo stimuli, present them to a controller, show the timing.

1. **Authoring** (the `authoring` commands, printed as they run): the example scene (the default
   right hand reaching for a ball and closing on it, through a pair of calibrated cameras) is rendered
   in stereo as `grasp`; a batch makes its slow variant (time warp x0.5: `grasp-slow`) and the same
   motion on the mechanical gripper (`grasp-gripper`); the tagged test pattern is added
   (`testpattern`). All go into one catalog with manifests and frame checksums.
2. **Presenting**: `presenter serve` runs as its own process on an offscreen rig (EGL; a 50 Hz
   paced clock, the paper's 50 fps at one refresh per frame) and reads back every 25th refresh of
   each trial to check which eye and frame each buffer showed. The demo controller
   (`examples/controller_demo.py`, only `protocol`'s client) syncs clocks, loads everything and runs
   10 trials at random intervals, half "now" and half at a scheduled time, dimming the fixation spot
   during one; it checks that every frame of every trial is accounted for and no event was lost.
3. **Report**: per trial, trigger-to-onset in ms and refreshes late, frames shown, missed
   refreshes; then a summary. `demo-output/` (or `--out DIR`) keeps the catalog, the session logs
   (events.tsv, flips.tsv, tags.tsv), the session report PNG (`presenter report`), a contact sheet of
   sampled frames of both eyes of every stimulus as the presenter renders them, and an anaglyph PNG.

Run through `bash scripts/demo.sh` (sets everything up first). Exit status 0 only if everything
verified; a failing step says what failed and exits 1. `--quick` is the reduced demo the tests run.
"""

from __future__ import annotations

import csv
import json
import re
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from protocol.util.command_line import positive_int, script_parser  # noqa: E402

MARKER = ".mirrorstim-demo"  # in an --out folder the demo made (and may therefore empty again)
MADE = ("catalog", "logs", "work", "snapshots")  # what a demo run writes into --out (besides files)
RIG = """\
schema_version = 1
description = "the demo's rig: offscreen (EGL), side-by-side at 50 Hz (the paper's 50 fps), photodiode"
[output]
mode = "side-by-side"
[display]
kind = "offscreen"
refresh_hz = 50.0
size_px = [1536, 288]
[overlays.photodiode]
enabled = true
[clock]
kind = "paced"
"""
SLOW_BATCH = """\
schema_version = 1
scene = "scene/SCENE.toml"
actor = "hand"
id = "grasp"
[[time]]
name = "slow"
scale = 2.0        # twice as long: the grasp at half speed
"""
GRIPPER_BATCH = """\
schema_version = 1
scene = "scene/SCENE.toml"
actor = "hand"
id = "grasp"
[[model]]
name = "gripper"
model = "gripper"  # the same DOF names on a mechanical structure: the hand's motion, retargeted
"""


class DemoError(Exception):
    """A step failed: the message says which and why."""


class Steps:
    """Runs the demo's commands, printing each as a user would type it, with its time."""

    def __init__(self) -> None:
        self.t0 = time.monotonic()

    def say(self, text: str) -> None:
        print(f"[{time.monotonic() - self.t0:5.1f} s] {text}", flush=True)

    def run(self, *argv: str | Path, quiet: bool = True) -> str:
        shown = " ".join(_shown(str(a)) for a in argv)
        self.say(f"$ {shown}")
        command = (
            [sys.executable, "-m", *map(str, argv)] if argv[0] in ("authoring", "presenter") else list(map(str, argv))
        )
        done = subprocess.run(command, capture_output=quiet, text=True, check=False, cwd=ROOT)
        if done.returncode != 0:
            detail = (done.stderr or "").strip().splitlines()[-3:] if quiet else []
            raise DemoError(f"'{shown}' exited {done.returncode}" + (f": {' | '.join(detail)}" if detail else ""))
        return done.stdout or ""


def _shown(text: str) -> str:
    if text == sys.executable:
        return "python"
    try:
        return str(Path(text).relative_to(Path.cwd()))
    except ValueError:
        return text


def prepare(out: Path) -> None:
    """`out` ready for a run: created, or emptied of what an earlier demo wrote; never anyone else's."""
    if out.exists() and any(out.iterdir()) and not (out / MARKER).exists():
        raise DemoError(f"--out '{out}': the folder exists and was not made by the demo; choose another or remove it")
    out.mkdir(parents=True, exist_ok=True)
    (out / MARKER).write_text("made by scripts/demo.py; it empties this folder when it runs again\n", encoding="utf-8")
    for name in MADE:
        shutil.rmtree(out / name, ignore_errors=True)
    for path in out.glob("*.png"):
        path.unlink()


def author(steps: Steps, out: Path, frames: int) -> dict[str, int]:
    """The demo's catalog; the frame count of each stimulus in it."""
    work, catalog = out / "work", out / "catalog"
    steps.run("authoring", "render", "--example", work / "scene", "--example-frames", str(frames))
    steps.run("authoring", "render", work / "scene" / "SCENE.toml", "--catalog", catalog, "--id", "grasp")
    for name, text in (("slow", SLOW_BATCH), ("gripper", GRIPPER_BATCH)):
        spec = work / f"{name}.batch.toml"
        spec.write_text(text, encoding="utf-8")
        steps.run("authoring", "batch", spec, "--catalog", catalog, "--workers", "1")
    steps.run("authoring", "testpattern", "--catalog", catalog, "--id", "testpattern", "--fps", "50",
              "--frames-per-eye", str(frames))  # fmt: skip
    listed = steps.run("authoring", "catalog", "list", catalog, "--json")
    return {entry["id"]: entry["frame_count"] for entry in json.loads(listed)["stimuli"]}


def present(steps: Steps, out: Path, rig: Path, trials: int) -> dict:  # type: ignore[type-arg]
    """`presenter serve` in its own process, the demo controller against it; the controller's results."""
    argv = [sys.executable, "-m", "presenter", "serve", "--rig", str(rig), "--catalog", str(out / "catalog"),
            "--commands", "tcp://127.0.0.1:*", "--events", "tcp://127.0.0.1:*", "--clock", "paced",
            "--log-dir", str(out / "logs"), "--verify-tags", "25"]  # fmt: skip
    steps.say("$ " + " ".join(_shown(a) for a in argv))
    server = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        assert server.stdout is not None
        line = server.stdout.readline()
        ready = re.match(r"presenter serve: ready; commands (\S+); events (\S+); log (\S+)", line)
        if ready is None:
            raise DemoError(
                f"presenter serve did not start: {(line + server.communicate(timeout=30)[1]).strip()[-600:]}"
            )
        steps.say(f"presenter ready: commands {ready[1]}, events {ready[2]}")
        results = out / "controller-results.json"
        steps.run(sys.executable, ROOT / "examples" / "controller_demo.py", "--commands", ready[1], "--events", ready[2],
                  "--trials", str(trials), "--out", results, "--shutdown", quiet=False)  # fmt: skip
        _, err = server.communicate(timeout=60)
        if server.returncode != 0:
            raise DemoError(f"presenter serve exited {server.returncode}: {err.strip()[-600:]}")
        return json.loads(results.read_text(encoding="utf-8"))  # type: ignore[no-any-return]
    finally:
        if server.poll() is None:
            server.kill()
            server.communicate()


def timing_report(results: dict, out: Path) -> list[str]:  # type: ignore[type-arg]
    """Prints the per-trial table and the summary; returns what did not verify."""
    problems = []
    print(f"\nclock offset {results['clock']['offset_ms']:+.3f} ms, best round trip {results['clock']['round_trip_ms']:.3f} ms "
          f"({results['presenter']['software']}, rig {results['presenter']['rig']}, {results['presenter']['refresh_hz']:g} Hz)")  # fmt: skip
    print(
        f"{'trial':9} {'stimulus':14} {'start':5} {'trigger->onset':>15} {'late':>5} {'frames':>9} {'missed':>6}  dim"
    )
    for trial in results["trials"]:
        onset = (
            f"{trial['trigger_to_onset_ms']:.1f} ms"
            if trial["start"] == "now"
            else f"at {trial['onset_error_ms']:+.1f} ms"
        )
        print(f"{trial['trial_id']:9} {trial['stimulus']:14} {trial['start']:5} {onset:>15} {trial['late_refreshes']:>5} "
              f"{trial['frames_shown']:>4}/{trial['frames']:<4} {trial['missed_refreshes']:>6}  {'yes' if trial['dimmed'] else ''}")  # fmt: skip
        if not trial["accounted"]:
            problems.append(f"{trial['trial_id']}: frames neither shown nor reported missed")
    now = [t["trigger_to_onset_ms"] for t in results["trials"] if t["start"] == "now"]
    at = [abs(t["onset_error_ms"]) for t in results["trials"] if t["start"] == "at"]
    trials = results["trials"]
    print(f"summary: {len(trials)} trials; trigger to onset (now) median {statistics.median(now):.1f} ms, max {max(now):.1f} ms; "
          f"scheduled onsets within {max(at):.2f} ms of their time; {sum(t['late_refreshes'] > 0 for t in trials)} late onsets; "
          f"{sum(t['frames_shown'] for t in trials)} frames shown, {sum(t['missed_refreshes'] for t in trials)} refreshes missed "
          f"(each reported with the frames it hit); "
          f"{'no event lost' if not results['gaps'] else 'EVENTS LOST: ' + '; '.join(results['gaps'])}")  # fmt: skip
    problems += [f"events lost: {gap}" for gap in results["gaps"]]
    # the presenter's own read-back of its output: every test-pattern refresh it sampled showed the right eye and frame
    tested = {t["trial_id"] for t in trials if t["stimulus"] == "testpattern"}
    tags_path = next((out / "logs").glob("*_tags.tsv"))
    with tags_path.open(encoding="utf-8") as handle:
        rows = [row for row in csv.DictReader(handle, delimiter="\t") if row["trial_id"] in tested]
    bad = [row for row in rows if row["ok"] != "true"]
    print(
        f"read-back: the presenter decoded {len(rows)} eye images of test-pattern trials from its output; "
        f"{len(rows) - len(bad)} showed the right eye and frame"
    )
    if tested and (not rows or bad):
        problems.append(f"read-back: {len(bad)} of {len(rows)} eye images wrong ({tags_path})")
    return problems


def contact_sheet(steps: Steps, out: Path, rig: Path, stimuli: list[str], frame_counts: dict[str, int]) -> Path:
    """Sampled frames of both eyes of every stimulus, as the presenter renders them (one buffer per eye)."""
    rows = []
    for stimulus in stimuli:
        count = frame_counts[stimulus]
        frames = sorted({round(k * (count - 1) / 3) for k in range(4)})
        folder = out / "snapshots" / stimulus
        steps.run("presenter", "snapshot", stimulus, "--catalog", out / "catalog", "--rig", rig, "--mode", "dual-projector",
                  "--size", "768x288", "--frame", ",".join(map(str, frames)), "--out", folder)  # fmt: skip
        cells = []
        for frame in frames:
            eyes = [cv2.imread(str(folder / f"frame-{frame:05d}" / f"{eye}.png")) for eye in ("left", "right")]
            if any(image is None for image in eyes):
                raise DemoError(f"presenter snapshot of {stimulus} frame {frame}: no PNGs in '{folder}'")
            pair = np.hstack([cv2.resize(image, (384, 144), interpolation=cv2.INTER_AREA) for image in eyes])
            cells.append(
                _label(np.pad(pair, ((22, 4), (4, 4), (0, 0)), constant_values=255), f"frame {frame}: left | right")
            )
        row = np.hstack(cells)
        rows.append(
            _label(
                np.pad(row, ((26, 0), (0, 0), (0, 0)), constant_values=255), f"{stimulus} ({count} frames)", scale=0.7
            )
        )
    width = max(row.shape[1] for row in rows)
    sheet = np.vstack([np.pad(row, ((0, 0), (0, width - row.shape[1]), (0, 0)), constant_values=255) for row in rows])
    path = out / "contact-sheet.png"
    cv2.imwrite(str(path), sheet)
    return path


def _label(image: np.ndarray, text: str, scale: float = 0.5) -> np.ndarray:
    cv2.putText(image, text, (6, int(28 * scale) + 2), cv2.FONT_HERSHEY_SIMPLEX, scale, (40, 40, 40), 1, cv2.LINE_AA)
    return image


def anaglyph(steps: Steps, out: Path, rig: Path, stimulus: str, frame: int) -> Path:
    folder = out / "snapshots" / "anaglyph"
    steps.run("presenter", "snapshot", stimulus, "--catalog", out / "catalog", "--rig", rig, "--mode", "anaglyph",
              "--size", "768x288", "--frame", str(frame), "--out", folder)  # fmt: skip
    path = out / "anaglyph.png"
    shutil.copyfile(folder / "screen.png", path)
    return path


def main() -> int:
    parser = script_parser(
        __file__,
        description=__doc__,
        examples=[
            ".venv/bin/python scripts/demo.py                  # into demo-output/ (bash scripts/demo.sh sets up first)",
            ".venv/bin/python scripts/demo.py --quick          # the reduced demo the tests run",
            ".venv/bin/python scripts/demo.py --out /tmp/demo --trials 20",
        ],
    )
    parser.add_argument(
        "--out", type=Path, default=Path("demo-output"), help="where everything is kept (default demo-output/)"
    )
    parser.add_argument("--rig", type=Path, help="a rig file to present on (default: the demo's 50 Hz offscreen rig)")
    parser.add_argument(
        "--frames",
        type=positive_int,
        default=100,
        help="frames of the grasp and the test pattern, >= 8 (default 100 = 2 s)",
    )
    parser.add_argument(
        "--trials", type=positive_int, default=10, help="trials the controller runs, 1 to 1000 (default 10)"
    )
    parser.add_argument("--quick", action="store_true", help="the reduced demo the tests run (24 frames, 4 trials)")
    args = parser.parse_args()
    frames, trials = (24, 4) if args.quick else (args.frames, args.trials)
    if frames < 8 or not 1 <= trials <= 1000:
        print("demo: --frames must be at least 8 and --trials 1 to 1000", file=sys.stderr)
        return 1
    out = args.out.resolve()
    steps = Steps()
    try:
        prepare(out)
        rig = args.rig.resolve() if args.rig else out / "demo-offscreen-50hz.toml"
        if args.rig is None:
            rig.write_text(RIG, encoding="utf-8")
        stimuli = author(steps, out, frames)
        results = present(steps, out, rig, trials)
        problems = timing_report(results, out)
        report = steps.run("presenter", "report", out / "logs", "--out", out, "--json")
        (session,) = json.loads(report)["sessions"]
        sheet = contact_sheet(steps, out, rig, list(stimuli), stimuli)
        red_cyan = anaglyph(steps, out, rig, "grasp", frames * 3 // 4)
    except DemoError as exc:
        print(f"demo: FAIL: {exc}", file=sys.stderr)
        return 1
    steps.say(f"session report {session['report']}; contact sheet {sheet}; anaglyph {red_cyan}")
    if problems:
        print("demo: FAIL: " + "; ".join(problems), file=sys.stderr)
        return 1
    print(
        f"demo: PASS in {time.monotonic() - steps.t0:.0f} s; everything is in {out}/ (catalog/, logs/, "
        f"{Path(session['report']).name}, contact-sheet.png, anaglyph.png)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
