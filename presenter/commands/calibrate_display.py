"""`presenter calibrate-display colour|dot-grid|geometry --rig RIG`: calibrate a stereo rig's display.

colour: shows full-field patches through the rig's output, one eye at a time, the other black (each
level of white, red, green and blue on each eye, read through that eye's filter; then each eye's full
primaries read through the other eye's filter, for crosstalk), takes the photometer's readings typed at
the prompt (or fits a CSV the photometer's software wrote: --readings), fits each eye and channel
(--fit gamma: a power law; --fit lut: a monotone table) and writes `[eyes.<eye>.colour] gamma` or
`response`, and `[eyes.<eye>] crosstalk`, into a copy of the rig, with a PNG of the fits beside it.
dot-grid: shows the dot-grid pattern on each eye's projector in turn, for one photograph each.
geometry: finds the grid in the two photographs (undistorted with a calibrated camera's file, as
`authoring calibrate` writes it) and writes each eye's `corners_px`, so that both eyes' images fill the
same screen rectangle. The copy is `--output`, or `<rig>-calibrated.toml` beside the rig (in the
working folder for a rig shipped in rigs/); the rig itself is never written unless --output names it.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import cv2

from presenter.calibration import (
    CHANNELS,
    FITS,
    CalibrationScreen,
    ColourRequest,
    DotGrid,
    GeometryRequest,
    Patch,
    colour_step,
    default_output,
    geometry_step,
    measurement_rig,
    parse_reading,
    plan_patches,
    read_camera_intrinsics,
    read_readings_csv,
    write_readings_csv,
)
from presenter.errors import CalibrationError
from presenter.gpu.screen_regions import eye_regions
from presenter.gpu.settings import CompositorSettings
from presenter.media.frames import EYES, Eye
from presenter.rig import RIGS_DIR, resolve_rig
from protocol.stimulus import parse_aspect_text
from protocol.util.atomic_files import write_file
from protocol.util.command_line import (
    add_actions,
    add_command,
    add_json_option,
    aspect_option,
    number_in,
    positive_int,
    print_result,
    size_px,
)
from protocol.util.progress import Progress

__all__ = ["register"]

_WIDTH = 100  # the help's lines, as the module docstring's
_TRIES = 3  # a reading typed wrong is asked again this often (at a terminal)


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers, "calibrate-display", help="calibrate a rig's display: colour, crosstalk, geometry (rig copy, PNG)",
        description=__doc__.split("\n\n")[1],
        examples=[
            "presenter calibrate-display colour --rig lab.toml               # type each reading",
            "presenter calibrate-display colour --rig lab.toml --hold-s 3     # for a photometer that logs",
            "presenter calibrate-display colour --rig lab.toml --readings photometer.csv --fit lut",
            "presenter calibrate-display dot-grid --rig lab-calibrated.toml --png-dir grids",
            "presenter calibrate-display geometry --rig lab-calibrated.toml --camera camera.json \\",
            "    --photo-left left.jpg --photo-right right.jpg --output lab-calibrated.toml",
        ],
    )  # fmt: skip
    actions = add_actions(parser)
    colour = add_command(
        actions, "colour", help="patches, readings, gamma or LUT fits and crosstalk into a rig copy",
        description=__doc__.split("\n\n")[1].split("\ndot-grid:")[0],
        examples=["presenter calibrate-display colour --rig lab.toml --levels 9 --channels white",
                  "presenter calibrate-display colour --rig lab.toml --readings readings.csv --json"],
    )  # fmt: skip
    _common(colour)
    colour.add_argument("--readings", type=Path, metavar="CSV",
                        help="fit these readings (columns eye, channel, level, luminance[, filter]) instead of "
                             "showing the patches")  # fmt: skip
    colour.add_argument("--levels", type=positive_int, default=17,
                        help="drive levels per channel, 0 to 1 (default 17; 65 with a photometer of 2%% accuracy)")  # fmt: skip
    colour.add_argument("--channels", nargs="+", choices=CHANNELS, default=list(CHANNELS),
                        help="channels to sweep (default all four; white alone gives one gamma per eye)")  # fmt: skip
    colour.add_argument("--fit", choices=FITS, default="gamma", help="a power law, or a monotone table (default gamma)")
    colour.add_argument("--hold-s", type=number_in(0.0, 600.0, "seconds"), metavar="S",
                        help="show each patch for S seconds and ask nothing (a photometer logging by itself); "
                             "then run again with --readings")  # fmt: skip
    colour.set_defaults(action=_colour)
    grid = add_command(
        actions, "dot-grid", help="show the dot grid on each eye's projector in turn, for a photograph",
        description=textwrap.fill(
            "Shows the dot grid on the left eye's projector (the right black), waits for Enter (or --hold-s), then "
            "on the right's. Photograph the screen each time from where the subject sits, square-on, the whole "
            "grid in the picture.", _WIDTH),
        examples=["presenter calibrate-display dot-grid --rig lab.toml",
                  "presenter calibrate-display dot-grid --rig offscreen --hold-s 0 --png-dir grids"],
    )  # fmt: skip
    grid.add_argument("--rig", required=True, help="a rig file, or the name of a rig in rigs/")
    _grid_options(grid)
    grid.add_argument("--hold-s", type=number_in(0.0, 600.0, "seconds"), metavar="S",
                      help="show each eye's grid for S seconds instead of waiting for Enter")  # fmt: skip
    grid.add_argument("--png-dir", type=Path, metavar="DIR", help="also write each eye's grid as a PNG here")
    add_json_option(grid)
    grid.set_defaults(action=_dot_grid)
    geometry = add_command(
        actions, "geometry", help="corners_px (or --mesh: a mesh) of both eyes from a photograph of each eye's dot grid",
        description=textwrap.fill(
            "Finds the dot grid in each eye's photograph, undistorts it with the camera file, fits each eye's "
            "homography, chooses the largest rectangle of the eye image's aspect both eyes can fill, and writes "
            "each eye's corners_px, clockwise (mirror_h true where the projection is mirrored; mirror_v, offset_px "
            "and scale neutral: the corners place the picture). With --mesh, for a projection no homography fits, it "
            "writes each eye's mesh file beside the copy instead, fitted to the dots.", _WIDTH),
        examples=["presenter calibrate-display geometry --rig lab.toml --camera cam.json --photo-left l.png "
                  "--photo-right r.png"],
    )  # fmt: skip
    _common(geometry)
    geometry.add_argument("--photo-left", type=Path, required=True, metavar="IMAGE", help="the left eye's grid")
    geometry.add_argument("--photo-right", type=Path, required=True, metavar="IMAGE", help="the right eye's grid")
    geometry.add_argument("--camera", type=Path, metavar="JSON",
                          help="the camera's calibration (authoring calibrate's CAMERA.json: K, distortion); "
                               "without it the photos are taken as undistorted")  # fmt: skip
    geometry.add_argument("--aspect", type=aspect_option(parse_aspect_text),
                          help="the eye image's aspect, W:H (default: the eye region's in the buffer)")  # fmt: skip
    geometry.add_argument("--buffer-size", type=size_px(), metavar="WxH",
                          help="each buffer's size, for a fullscreen rig without [display] size_px")  # fmt: skip
    geometry.add_argument("--mesh", action="store_true",
                          help="write each eye's mesh file (<output stem>-left-mesh.json) instead of corners_px: "
                               "for a projection no homography fits, a lens or screen that curves it")  # fmt: skip
    _grid_options(geometry)
    geometry.set_defaults(action=_geometry)


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--rig", required=True, help="a rig file, or the name of a rig in rigs/")
    parser.add_argument("--output", type=Path, metavar="TOML",
                        help="the rig copy to write (default <rig>-calibrated.toml beside the rig)")  # fmt: skip
    add_json_option(parser)


def _grid_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cols", type=positive_int, default=9, help="dots across, 3 to 64 (default 9)")
    parser.add_argument(
        "--rows", type=positive_int, default=6, help="dots down, 3 to 64, not as many as across (default 6)"
    )


def _say(line: str) -> None:
    sys.stderr.write(line + "\n")
    sys.stderr.flush()


def _ask(patch: Patch, index: int, total: int, screen: CalibrationScreen) -> float:
    where = f"patch {index} of {total} ({patch.name()})"
    attempt = 1
    while True:
        sys.stderr.write(f"{where}: luminance? ")
        sys.stderr.flush()
        screen.poll()
        line = sys.stdin.readline()
        if not sys.stdin.isatty():
            sys.stderr.write(line if line.endswith("\n") else line + "\n")  # the echo a terminal gives
        if not line:
            raise CalibrationError(f"{where}: the input ended: {index - 1} of {total} readings taken")
        try:
            return parse_reading(line, where)
        except CalibrationError as exc:
            if not sys.stdin.isatty() or attempt >= _TRIES:
                raise
            attempt += 1
            _say(f"  {exc}: type it again")


def _show_patches(args: argparse.Namespace, patches: tuple[Patch, ...]) -> dict[Patch, float] | None:
    rig = measurement_rig(resolve_rig(args.rig))
    readings: dict[Patch, float] = {}
    with CalibrationScreen(rig) as screen, Progress(len(patches), "patches", unit="patches") as progress:
        for index, patch in enumerate(patches, start=1):
            screen.show_patch(patch)
            if args.hold_s is not None:
                _say(f"patch {index} of {len(patches)}: {patch.name()}")
                time.sleep(args.hold_s)
            else:
                readings[patch] = _ask(patch, index, len(patches), screen)
            progress.update()
    return None if args.hold_s is not None else readings


def _colour(args: argparse.Namespace) -> int:
    rig = resolve_rig(args.rig)
    measurement_rig(rig)  # a rig the presenter refuses is refused before anything is read or written
    output = default_output(rig, args.output, rigs_dir=RIGS_DIR)
    channels = tuple(dict.fromkeys(args.channels))
    patches = plan_patches(levels=args.levels, channels=channels)
    if args.readings is not None:
        readings = read_readings_csv(args.readings, patches)
    else:
        shown = _show_patches(args, patches)
        if shown is None:
            print_result(args, {"patches": len(patches), "readings": None},
                         f"showed {len(patches)} patches; fit the photometer's CSV with --readings")  # fmt: skip
            return 0
        readings = shown
        typed = output.with_name(f"{output.stem}-readings.csv")
        write_readings_csv(typed, readings)
        _say(f"readings: {typed} (fit them again with --readings)")
    outcome = colour_step(ColourRequest(rig=rig, output=output, readings=readings, channels=channels, fit=args.fit))
    calibration = outcome.calibration
    result = {
        "rig": str(rig), "output": str(output), "fit": args.fit, "patches": len(patches),
        "gamma": {eye: calibration.gammas(eye) for eye in EYES} if args.fit == "gamma" else None,
        "crosstalk": {eye: calibration.crosstalk_key(eye) for eye in EYES},
        "fell": {f"{f.eye} {f.channel}": len(f.falls) for f in calibration.fits if f.falls},
        "written": [str(path) for path in outcome.written], "comments_kept": outcome.comments_kept,
    }  # fmt: skip
    text = [*calibration.text(), *(f"wrote {path}" for path in outcome.written)]
    if not outcome.comments_kept:
        text.append(f"note: {output} was written afresh from the rig's data: its comments are not kept")
    print_result(args, result, text)
    return 0


def _grids(rig_path: Path, args: argparse.Namespace, size: tuple[int, int] | None) -> dict[Eye, DotGrid]:
    rig = measurement_rig(rig_path)
    buffer = size or rig.display.size_px
    if buffer is None:
        raise CalibrationError(f"rig '{rig_path}' has no [display] size_px (fullscreen): give --buffer-size WxH, "
                               "each projector's mode as `presenter displays` lists it")  # fmt: skip
    settings = CompositorSettings.from_rig(rig, size_px=buffer)
    regions = {r.display_eye: r.rect.pixels() for r in eye_regions(settings)}
    return {eye: DotGrid(size_px=(regions[eye][2], regions[eye][3]), cols=args.cols, rows=args.rows)
            for eye in EYES}  # fmt: skip


def _dot_grid(args: argparse.Namespace) -> int:
    rig = measurement_rig(resolve_rig(args.rig))
    written = []
    with CalibrationScreen(rig) as screen:
        for eye in EYES:
            grid = DotGrid(size_px=screen.region_size(eye), cols=args.cols, rows=args.rows)
            screen.show_grid(eye, grid)
            if args.png_dir is not None:
                args.png_dir.mkdir(parents=True, exist_ok=True)
                path = args.png_dir / f"dot-grid-{eye}.png"
                ok, encoded = cv2.imencode(".png", grid.image())
                if not ok:
                    raise CalibrationError(f"encoding '{path}' failed")
                write_file(path, encoded.tobytes(), "dot grid", error=CalibrationError)
                written.append(str(path))
            if args.hold_s is not None:
                time.sleep(args.hold_s)
            else:
                _say(f"the {eye} eye's grid is up: photograph it, then press Enter")
                screen.poll()
                sys.stdin.readline()
    result = {"grid": [args.cols, args.rows], "written": written}
    print_result(args, result, [f"showed the {args.cols}x{args.rows} grid on both eyes"] + written)
    return 0


def _geometry(args: argparse.Namespace) -> int:
    rig = resolve_rig(args.rig)
    output = default_output(rig, args.output, rigs_dir=RIGS_DIR)
    grids = _grids(rig, args, args.buffer_size)
    camera = None if args.camera is None else read_camera_intrinsics(args.camera)
    width, height = grids["left"].size_px
    aspect = float(args.aspect) if args.aspect is not None else width / height
    outcome = geometry_step(GeometryRequest(rig=rig, output=output, photos={"left": args.photo_left,
                                            "right": args.photo_right}, grids=grids, camera=camera, aspect=aspect,
                                            mesh=args.mesh))  # fmt: skip
    geometry = outcome.geometry
    written = [str(path) for path in outcome.written]
    result: dict[str, object] = {
        "rig": str(rig), "output": str(output), "aspect": aspect, "corners_px": outcome.corners(),
        "rectangle_photo_px": [[round(float(v), 2) for v in corner] for corner in geometry.rectangle_photo],
        "residuals_px": {eye: round(value, 4) for eye, value in geometry.residuals_px.items()},
        "undistorted": camera is not None, "written": written, "comments_kept": outcome.comments_kept,
    }  # fmt: skip
    corners = outcome.corners()
    text = [f"{eye} corners_px (TL, TR, BR, BL): {corners[eye]}  (dots fit to {geometry.residuals_px[eye]:.3f} px rms)"
            for eye in EYES]  # fmt: skip
    if outcome.meshes is not None:
        result["mesh_predicted_px"] = {eye: round(mesh.predicted_px, 4) for eye, mesh in outcome.meshes.items()}
        text = [f"{eye} mesh {mesh.nodes_px.shape[1]}x{mesh.nodes_px.shape[0]} nodes (each dot predicted from the "
                f"others to {mesh.predicted_px:.3f} buffer px rms; the homography fits them to "
                f"{geometry.residuals_px[eye]:.3f} photo px)" for eye, mesh in outcome.meshes.items()]  # fmt: skip
    text += [f"wrote {path}" for path in written]
    print_result(args, result, text)
    return 0
