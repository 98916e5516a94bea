"""From a recorded stereo movie of a hand action to a catalog of variants, with the `authoring` commands only.

    python examples/recording_to_variants.py take1 --recordings recordings \\
        --left-clicks left.clicks.json --right-clicks right.clicks.json \\
        --marks marks.json --wrist wrist.json --props props.toml \\
        --work work --catalog stimuli --id grasp

The paper's workflow, one `authoring` command per step, each printed before it runs:

 1. calibrate each camera from the clicks on the calibration object (`authoring calibrate`);
 2. load the fingertip marks clicked at a few keyframes into a project (`authoring features import`);
 3. track every mark to the frames around its keyframe by Lucas-Kanade (`authoring features propagate`):
    each frame from the nearest keyframe, since drift grows with the distance from the click;
 4. triangulate the marks and join each fingertip by its spline over every frame (`authoring features sample`);
 5. pose the hand by IK at the keyframes and every few frames under the animator's wrist keys, and
    interpolate the keys (`authoring animate solve`);
 6. render one frame of the replica, in green, over the recording, to look at (`authoring render --preview`);
 7. write the stimulus scene (the replica hand, the props, the calibrated cameras) and a batch spec,
    and render the variants into the catalog (`authoring batch`): the replica at its own speed and
    slowed down, on the hand and on the gripper;
 8. list the catalog (`authoring catalog list`).

Inputs (the lab makes them; formats in each command's --help):
  RECORDING          the recorded stereo movie: an id in the --recordings catalog (`authoring record`
                     writes one; `authoring catalog add` puts an existing movie in)
  --left-clicks      POINTS.json per camera: the calibration object's known 3D points (metres) and the
  --right-clicks     pixels clicked on them, {"image_size": [W, H], "points": [{"xyz", "uv"}, ...]}, >= 7
  --marks            MARKS.json: fingertips clicked in both eyes at a few keyframes, {"marks": [{"feature",
                     "frame", "eye", "uv"}, ...]}; each feature named after a tip of --model (for the right
                     hand r_thumb_distal_tip, r_index_distal_tip, r_middle_distal_tip, r_ring_distal_tip,
                     r_pinky_distal_tip); the keyframes are the frames marked
  --wrist            WRIST.json: the animator's wrist (root) pose at the keyframes, in the calibration
                     object's frame: [{"time_s", "position": [x, y, z], "quaternion": [w, x, y, z]}, ...]
  --props            optional PROPS.toml: [[actor]] tables of the scene format (`authoring render --help`)
                     for the objects in the recording, e.g. the grasped ball; paths relative to this file

Writes into --work: project.json (cameras, matches, marks), left.cam.json, right.cam.json,
trajectories.json, replica.anim.json, overlay.toml and overlay.png, SCENE.toml, variants.toml; into
--catalog the variants <id>-x1-hand, <id>-slow-hand, <id>-x1-gripper and <id>-slow-gripper. Exit status
1, with the step that failed, when any step fails. Run it again after correcting an input: the project is
rebuilt from the inputs, and the batch renders only the variants whose inputs changed.
"""

import argparse
import json
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import NoReturn

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("recording", help="the recorded stereo movie: an id in the --recordings catalog")
parser.add_argument(
    "--recordings", type=Path, required=True, metavar="DIR", help="the catalog that holds the recording"
)
parser.add_argument("--left-clicks", type=Path, required=True, metavar="POINTS.json", help="the left camera's clicks")
parser.add_argument("--right-clicks", type=Path, required=True, metavar="POINTS.json", help="the right camera's clicks")
parser.add_argument("--marks", type=Path, required=True, metavar="MARKS.json", help="fingertips clicked at keyframes")
parser.add_argument("--wrist", type=Path, required=True, metavar="WRIST.json", help="the wrist pose at the keyframes")
parser.add_argument("--props", type=Path, metavar="PROPS.toml", help="[[actor]] tables for the objects in the scene")
parser.add_argument("--work", type=Path, required=True, metavar="DIR", help="where the intermediate files go")
parser.add_argument("--catalog", type=Path, required=True, metavar="DIR", help="the catalog the variants go into")
parser.add_argument("--id", default="replica", help="the variants' ids start with this (default: replica)")
parser.add_argument(
    "--model",
    default="hand-right",
    help="the hand model the marks are named for (default: hand-right; the gripper has its DOF names)",
)
parser.add_argument(
    "--key-every", type=int, default=5, metavar="N", help="IK keys every N frames besides the keyframes"
)
parser.add_argument(
    "--slow", type=float, default=2.0, metavar="SCALE", help="the slow variant's duration factor (default 2)"
)
parser.add_argument("--background-rgb", type=float, nargs=3, default=(0.1, 0.1, 0.1), metavar=("R", "G", "B"),
                    help="the stimuli's background colour, sRGB 0..1 (default 0.1 0.1 0.1)")  # fmt: skip
parser.add_argument("--workers", type=int, metavar="N", help="batch worker processes (default: one per CPU)")
args = parser.parse_args()


def fail(message: str) -> NoReturn:
    sys.exit(f"recording_to_variants: {message}")


def authoring(step: str, *argv: object, capture: bool = False) -> str:
    """Run one `authoring` command, shown as typed; stop the whole script, naming the step, if it fails."""
    words = [str(a) for a in argv]
    print(f"\n== {step}\n$ authoring {' '.join(words)}", flush=True)
    done = subprocess.run([sys.executable, "-m", "authoring", *words], stdout=subprocess.PIPE if capture else None,
                          text=True, check=False)  # fmt: skip
    if done.returncode != 0:
        fail(f"step '{step}' failed: authoring {words[0]} exited {done.returncode} (its message is above)")
    return done.stdout or ""


def wrote(path: Path, what: str) -> None:
    print(f"\n== {what}\nwrote {path}", flush=True)


def toml_value(value: object) -> str:
    """A TOML value for what tomllib read: strings, numbers, booleans, arrays and tables (inline)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"unexpected TOML value {value!r}")


def props_actors(path: Path) -> str:
    """The [[actor]] tables of PROPS.toml, each file it names made absolute (the scene is written elsewhere)."""
    try:
        tables = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        fail(f"--props {path}: {exc}")
    if set(tables) != {"actor"}:
        fail(
            f"--props {path}: expected [[actor]] tables only, found {', '.join(sorted(set(tables) - {'actor'})) or 'none'}"
        )

    def absolute(value: object) -> object:
        if isinstance(value, str) and (path.parent / value).is_file():
            return str((path.parent / value).resolve())
        if isinstance(value, dict):
            return {k: absolute(v) for k, v in value.items()}
        return value

    return "".join("\n[[actor]]\n" + "".join(f"{k} = {toml_value(absolute(v))}\n" for k, v in actor.items())
                   for actor in tables["actor"])  # fmt: skip


# Every input is there before anything runs (each command would say so too, but only when its step comes).
for option, path in (("--left-clicks", args.left_clicks), ("--right-clicks", args.right_clicks),
                     ("--marks", args.marks), ("--wrist", args.wrist), ("--props", args.props)):  # fmt: skip
    if path is not None and not path.is_file():
        fail(f"{option} {path}: no such file")
if not 1 <= args.key_every:
    fail(f"--key-every {args.key_every}: expected a positive number of frames")
props = props_actors(args.props) if args.props else ""
work = args.work
work.mkdir(parents=True, exist_ok=True)
project, left, right = work / "project.json", work / "left.cam.json", work / "right.cam.json"
movie = ["--movie", args.recording, "--catalog", args.recordings]

# The recording's frame rate and length, from its catalog entry.
listing = json.loads(authoring("0. the recording", "catalog", "list", args.recordings, "--json", capture=True))
entry = next((s for s in listing["stimuli"] if s["id"] == args.recording), None)
if entry is None or entry["frame_count"] is None or entry["fps"] is None:
    fail(f"recording {args.recording!r}: not a readable stimulus of catalog {args.recordings} "
         f"(it holds {', '.join(s['id'] for s in listing['stimuli']) or 'nothing'})")  # fmt: skip
frames, fps = int(entry["frame_count"]), float(entry["fps"])
print(f"{args.recording}: {frames} frames at {fps:g} fps")

# 1. Calibration: each camera from its clicks, stored in the project (the right one also prints the
#    pair's predicted 3D error at the object's centre). A lab that measured its baseline with a ruler
#    can calibrate both jointly instead: `authoring calibrate-stereo ... --baseline-mm MM`.
project.unlink(missing_ok=True)  # rebuilt from the inputs on every run
authoring(
    "1. calibrate the left camera", "calibrate", args.left_clicks, "--out", left, "--project", project, "--eye", "left"
)
authoring(
    "1. calibrate the right camera",
    "calibrate",
    args.right_clicks,
    "--out",
    right,
    "--project",
    project,
    "--eye",
    "right",
)

# 2. The fingertips clicked at the keyframes.
authoring("2. import the fingertip marks", "features", "import", project, args.marks)
marks = json.loads(args.marks.read_text(encoding="utf-8"))["marks"]  # valid: `features import` took it
features = sorted({m["feature"] for m in marks})
keys = sorted({m["frame"] for m in marks})
print(f"{len(features)} features marked at keyframes {keys}")

# 3. Lucas-Kanade from each keyframe halfway to its neighbours (and to the ends of the movie). A frame
#    the checks do not trust (forward-backward, epipolar) ends that run: the spline bridges the gap,
#    and a lab marks another keyframe where the gaps are long.
for feature in features:
    reaches = [(keys[0], 0)] if keys[0] > 0 else []
    for a, b in zip(keys[:-1], keys[1:], strict=True):
        middle = (a + b) // 2
        reaches += [(a, middle), (b, middle + 1)] if b - a > 1 else []
    reaches += [(keys[-1], frames - 1)] if keys[-1] < frames - 1 else []
    for start, stop in reaches:
        if start != stop:
            authoring(f"3. track {feature} from frame {start} to {stop}", "features", "propagate", project, feature,
                      "--from", start, "--to", stop, *movie)  # fmt: skip

# 4. Triangulated marks, each fingertip's spline sampled at every frame of the recording.
trajectories = work / "trajectories.json"
authoring("4. triangulate and spline the fingertips", "features", "sample", project, "--sample-frames", f"0:{frames - 1}",
          "--fps", fps, "--out", trajectories)  # fmt: skip

# 5. IK at the keyframes and every --key-every frames, the wrist where the animator put it; the joint
#    keys are interpolated between (Catmull-Rom), the wrist keys too.
replica = work / "replica.anim.json"
solved = sorted(set(keys) | set(range(0, frames, args.key_every)))
authoring("5. pose the hand by IK and key it", "animate", "solve", trajectories, "--root", args.wrist, "--model", args.model,
          "--key-frames", ",".join(map(str, solved)), "--out", replica)  # fmt: skip

# 6. The replica over the recording, in the middle of the longest stretch between keyframes (where the
#    tracking carried it furthest): where the virtual hand covers the real one, the reconstruction holds.
cameras = f'[cameras]\nleft = "{left.name}"\nright = "{right.name}"\n'
rate = f"fps = {fps!r}\n"  # the recording's: the replica, its variants and the recording stay frame for frame
hand = f'\n[[actor]]\nname = "hand"\nmodel = "{args.model}"\nanimation = "{replica.name}"\n'
overlay = work / "overlay.toml"
overlay.write_text(
    f'schema_version = 1\n[output]\n{rate}background_stimulus = "{args.recording}"\n'
    f"background_catalog = {json.dumps(str(args.recordings.resolve()))}\n{cameras}{hand}"
    "material = { base_rgb = [0.3, 0.8, 0.4] }  # green: where the real hand shows past it, the replica is off\n",
    encoding="utf-8",
)  # fmt: skip
wrote(overlay, "6. the replica over the recording")
a, b = max(zip([0, *keys], [*keys, frames - 1], strict=True), key=lambda gap: gap[1] - gap[0])
authoring("6. look at the replica over the recording", "render", overlay, "--preview", work / "overlay.png",
          "--frame", (a + b) // 2)  # fmt: skip

# 7. The stimulus scene and its variants: the speed (x1, and --slow times longer) by the effector
#    (the hand, and the gripper with the same DOF names driven by the same motion).
scene = work / "SCENE.toml"
background = ", ".join(f"{c:g}" for c in args.background_rgb)
scene.write_text(
    f"schema_version = 1\n[output]\n{rate}background_rgb = [{background}]\n{cameras}{hand}{props}", encoding="utf-8"
)
wrote(scene, "7. the stimulus scene")
spec = work / "variants.toml"
spec.write_text(
    f'schema_version = 1\nscene = "{scene.name}"\nactor = "hand"\nid = "{args.id}"\n'
    f'[[time]]\nname = "x1"\nscale = 1.0\n[[time]]\nname = "slow"\nscale = {args.slow!r}\n'
    f'[[model]]\nname = "hand"\nmodel = "{args.model}"\n[[model]]\nname = "gripper"\nmodel = "gripper"\n',
    encoding="utf-8",
)  # fmt: skip
wrote(spec, "7. the variants")
workers = ["--workers", args.workers] if args.workers else []
authoring("7. render the variants", "batch", spec, "--catalog", args.catalog, *workers)

# 8. What the catalog holds now.
authoring("8. the catalog", "catalog", "list", args.catalog)
print(f"\ndone: the variants are in {args.catalog}; look at {work / 'overlay.png'}")
