"""`authoring workbench PROJECT.json`: the interactive environment (calibrate, mark, pose, key-frame).

One window: both views of the project's stereo movie (scrub with the timeline or the arrow keys,
zoom with the wheel, pan with the middle button), in three modes (F1-F3):

  calibration  select a point of the calibration object (--object OBJECT.json), click it in an eye
               view; with 7 or more matches, Calibrate: residual vectors and RMS per camera
  features     click a feature in one view, then its match on the epipolar line in the other; track
               it ahead by Lucas-Kanade; trajectories over both views and in front, side, top views
  pose         the model drawn over the movie through the calibrated cameras; drag the wrist (or
               use a SpaceMouse, with pyspacemouse installed), set joints by sliders, drag tips'
               goals and drop them on a feature to snap them (live IK)
  timeline     keys per DOF and root (set, delete, move), play, time warp, retarget, render a
               preview, export to a catalog

Every change is saved into PROJECT.json at once (atomically) and can be undone (ctrl+z, ctrl+y);
closing the window loses nothing. Each action is also a command: `authoring project`, `authoring
calibrate --project`, `authoring features`, `authoring keyframes`, `authoring render`.

--movie sets (or replaces) the project's source movie first, as `authoring project source` does. With
--script SESSION.json the window is driven by the scripted input events (see
authoring.workbench.gui.script), --screenshot-dir DIR receives its screenshots. The GUI needs the
`workbench` extra (pip install 'mirrorstim[workbench]': imgui-bundle) and an X display.
"""

from __future__ import annotations

import argparse
import importlib.util
import logging
from pathlib import Path
from typing import Any

from authoring import project as projects
from authoring.errors import AuthoringError
from authoring.workbench.exchange import project_relative
from protocol.stimulus import LAYOUT_KINDS
from protocol.util.command_line import add_command, size_px

__all__ = ["register", "run"]

logger = logging.getLogger(__name__)


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "workbench", help="the interactive environment: calibrate, mark features, pose and key-frame the model",
        description=__doc__.split("\n\n", 1)[1],
     examples=["authoring workbench take.json", "authoring workbench take.json --movie grasp-recording --catalog stimuli --object OBJECT.json", "authoring workbench take.json --script session.json --screenshot-dir shots   # a scripted session"])  # fmt: skip
    parser.add_argument("project", metavar="PROJECT.json", help="the project file (created if missing)")
    parser.add_argument(
        "--movie", metavar="MOVIE", help="set the source movie first (a file, a manifest, or an id with --catalog)"
    )
    parser.add_argument("--catalog", metavar="DIR", help="--movie is a stimulus id in this catalog")
    parser.add_argument("--layout", choices=LAYOUT_KINDS, help="layout of a --movie file without a manifest")
    parser.add_argument("--object", metavar="OBJECT.json", help="the calibration object's known 3D points")
    parser.add_argument(
        "--size",
        type=size_px((640, 480), (8192, 8192)),
        default=(1280, 800),
        metavar="WxH",
        help="window size (default 1280x800)",
    )
    parser.add_argument("--script", metavar="SESSION.json", help="drive the window by these scripted input events")
    parser.add_argument("--screenshot-dir", type=Path, metavar="DIR", help="where the script's screenshots go")
    parser.add_argument(
        "--cache-mb", type=int, default=1024, metavar="MB", help="decoded frames kept in memory (default 1024)"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if importlib.util.find_spec("imgui_bundle") is None:
        raise AuthoringError("workbench: the GUI needs imgui-bundle: pip install 'mirrorstim[workbench]' "
                             "(or: pip install 'imgui-bundle>=1.9')")  # fmt: skip
    from authoring.workbench import actions
    from authoring.workbench.frames import FrameCache
    from authoring.workbench.gui.app import Workbench
    from authoring.workbench.gui.script import read_script
    from authoring.workbench.gui.window import Window
    from authoring.workbench.history import Session
    from authoring.workbench.spacemouse import open_six_dof
    from authoring.workbench.target import read_object

    if args.cache_mb < 16:
        raise AuthoringError(f"--cache-mb {args.cache_mb}: expected at least 16")
    project, new = projects.load_or_new(args.project)
    if args.movie is not None:
        catalog = None if args.catalog is None else project_relative(args.catalog, args.project)
        spec = args.movie if args.catalog is not None else project_relative(args.movie, args.project)
        source, opened = actions.source_for(spec, catalog=catalog, layout=args.layout, project_path=args.project)
        opened.close()
        project = project.with_source(source)
    movie = actions.open_source(project, args.project)
    target = read_object(args.object) if args.object else None
    script = read_script(args.script) if args.script else None
    session = Session(args.project, project, is_new=new or args.movie is not None)
    cache = FrameCache(movie, budget_bytes=args.cache_mb << 20)
    window = None
    try:
        window = Window.open(f"mirrorstim workbench: {Path(args.project).name}", args.size)
        app = Workbench(window, session, cache, target=target, script=script, screenshots=args.screenshot_dir,
                        six_dof=open_six_dof())  # fmt: skip
    except BaseException:
        cache.close()
        if window is not None:
            window.close()
        raise
    return app.run()
