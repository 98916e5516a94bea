"""`authoring render SCENE.toml --catalog DIR --id ID`: render a scene in stereo into a catalog stimulus.

The scene's actors (models with an animation or a fixed pose, and their materials) are drawn offscreen
through its two cameras (the calibrated CAMERA.json pair, principal points and lens distortion
included, or an off-axis display geometry), over a colour or the recorded movie frame for frame, and
encoded as a stimulus (two-stream Matroska, manifest with checksums and provenance) that the presenter
loads unchanged. Nothing is written unless the whole render succeeds: Ctrl-C or SIGTERM stops it
between two pairs, removes what it had staged and exits 1 with one line saying what was stopped.

Prints a summary (id, frames, eye size, fps, seconds, pairs per second, bytes); progress goes to
stderr. `--preview OUT.png` writes a side-by-side picture of one frame (`--frame K`) instead, for a
quick look. `--example DIR` writes an example scene to start from (the default hand grasping a ball).
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from authoring.commands.signals import Stop, stop_on_signals
from authoring.errors import RenderError, RenderStopped
from authoring.export.staging import sweep
from authoring.render.example import write_example_scene
from authoring.render.job import prepare
from authoring.render.pipeline import frame_range, open_background, render_frames, render_stimulus
from authoring.render.scene import __doc__ as SCENE_FORMAT
from authoring.render.scene import load_scene
from protocol.util.atomic_files import write_file
from protocol.util.command_line import add_command, add_json_option, print_result
from protocol.util.progress import Progress

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "render",
        help="render a scene (SCENE.toml) in stereo into a catalog stimulus",
        description=__doc__.split("\n\n", 1)[1] + "\nThe scene file:\n\n" + (SCENE_FORMAT or "").split("\n\n", 1)[1],
        examples=[
            "authoring render --example scene/",
            "authoring render scene/SCENE.toml --preview look.png --frame 50",
            "authoring render scene/SCENE.toml --catalog stimuli --id grasp-01",
            "authoring render scene/SCENE.toml --catalog stimuli --id grasp-01-start --frame-range 0:50 --overwrite",
        ],
    )
    parser.add_argument("scene", metavar="SCENE.toml", nargs="?", type=Path, help="the scene file")
    parser.add_argument("--catalog", type=Path, metavar="DIR", help="catalog folder to add the stimulus to (created)")
    parser.add_argument("--id", metavar="ID", help="the stimulus id (letters, digits, '.', '_', '-')")
    parser.add_argument("--frame-range", metavar="A:B", help="render frames A to B - 1 only (default: all)")
    parser.add_argument("--overwrite", action="store_true", help="replace a stimulus of that id")
    parser.add_argument("--preview", type=Path, metavar="OUT.png", help="write one frame, left | right, instead")
    parser.add_argument("--frame", type=int, default=0, metavar="K", help="the frame --preview shows (default 0)")
    parser.add_argument("--example", type=Path, metavar="DIR", help="write an example scene into DIR and stop")
    parser.add_argument(
        "--example-frames", type=int, default=100, metavar="N", help="its length (default 100 at 50 fps)"
    )
    add_json_option(parser)
    parser.set_defaults(func=run)


def _preview(args: argparse.Namespace, stop: Stop) -> int:
    job = prepare(load_scene(args.scene))
    if not 0 <= args.frame < job.frame_count:
        raise RenderError(f"--frame {args.frame}: expected 0..{job.frame_count - 1} (the scene's frames)")
    background = open_background(job, args.catalog)
    try:
        left, right = next(
            render_frames(job, args.frame, args.frame + 1, background=background, should_stop=stop.is_set)
        )
    except RenderStopped as exc:
        raise _stopped(stop, exc, f"preview of frame {args.frame} {exc}: '{args.preview}' not written") from None
    picture = cv2.cvtColor(np.concatenate([left, right], axis=1), cv2.COLOR_RGB2BGR)
    ok, encoded = cv2.imencode(".png", picture)
    if not ok:
        raise RenderError(f"--preview '{args.preview}': OpenCV could not encode the picture")
    write_file(args.preview, encoded.tobytes(), "preview picture", error=RenderError)
    print_result(args, {"preview": str(args.preview), "frame": args.frame, "eye_size": list(job.eye_size)})
    return 0


def _stopped(stop: Stop, exc: RenderStopped, what: str) -> RenderStopped:
    """The one line a stopped render exits with (`what`), after the signal that stopped it."""
    return RenderStopped(f"{stop.signal_name or 'stopped'}: {what}", drawn=exc.drawn, total=exc.total)


def _render(args: argparse.Namespace, stop: Stop) -> int:
    if args.catalog is None or args.id is None:
        raise RenderError("expected --catalog DIR and --id ID (or --preview OUT.png for a quick look)")
    job = prepare(load_scene(args.scene))
    frames = frame_range(job, args.frame_range)
    if (removed := sweep(args.catalog)) is not None:
        print(removed, file=sys.stderr)
    with Progress(frames[1] - frames[0], f"render {args.id}", unit="pairs") as progress:
        try:
            result = render_stimulus(
                job, catalog=args.catalog, stimulus_id=args.id, frames=frames, overwrite=args.overwrite,
                progress=lambda done, total: progress.update(done - progress.done), should_stop=stop.is_set,
            )  # fmt: skip
        except RenderStopped as exc:
            raise _stopped(stop, exc, str(exc)) from None
    print_result(args, result.summary())
    return 0


def run(args: argparse.Namespace) -> int:
    if args.example is not None:
        if args.example_frames < 2:
            raise RenderError(f"--example-frames {args.example_frames}: expected at least 2 frames")
        scene = write_example_scene(args.example, frames=args.example_frames)
        print_result(args, {"example": str(scene)})
        return 0
    if args.scene is None:
        raise RenderError("expected SCENE.toml (or --example DIR to write one)")
    # from here a signal stops the render before its next pair (its first, if it comes while the scene loads)
    with stop_on_signals(signal.SIGINT, signal.SIGTERM) as stop:
        return _preview(args, stop) if args.preview is not None else _render(args, stop)
