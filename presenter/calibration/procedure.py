"""The steps of `presenter calibrate-display`: readings to keys, photographs to corners, each into a rig copy.

    outcome = colour_step(ColourRequest(rig=..., output=..., readings=readings, fit="gamma", ...))
    outcome = geometry_step(GeometryRequest(rig=..., output=..., photos={"left": ..., "right": ...}, ...))

Everything is checked and fitted before anything is written: a refusal (readings, a fit, a photo)
leaves no file behind. Then, beside the rig copy (`output`): for `--fit lut` each eye's response CSV
(`<output stem>-left-response.csv`, named in the copy as a path relative to it), the fit picture
(`<output stem>-fits.png`), and the copy itself, last, each written atomically. The geometry step writes
each eye's `corners_px` and sets that eye's mirror_v, offset_px and scale to their neutral values and
mirror_h to whether the projection is mirrored: the corners place the picture, as mirror_h leaves it.
With `mesh` it writes each eye's mesh file instead (`<output stem>-left-mesh.json`, fitted by
`presenter.calibration.photo_mesh`, named in the copy relative to it) and drops corners_px.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from presenter.calibration.camera_file import CameraIntrinsics
from presenter.calibration.colour import ColourCalibration, FitKind, calibrate_colour
from presenter.calibration.dot_grid import DotGrid
from presenter.calibration.fit_plot import write_fit_png
from presenter.calibration.photo_geometry import ScreenGeometry, find_dots, screen_geometry
from presenter.calibration.photo_mesh import PhotoMesh, screen_meshes
from presenter.calibration.readings import Channel, Readings
from presenter.calibration.rig_copy import write_rig_copy
from presenter.calibration.screen import neutral_eye_keys
from presenter.errors import CalibrationError
from presenter.media.frames import EYES, Eye
from presenter.rig.geometry import quad_fold
from protocol.util.atomic_files import write_file
from protocol.util.json_files import write_json

__all__ = [
    "ColourOutcome",
    "ColourRequest",
    "GeometryOutcome",
    "GeometryRequest",
    "colour_step",
    "default_output",
    "geometry_step",
    "read_photo",
    "rig_corners",
    "rig_mesh",
]

MAX_PHOTO_PIXELS = 80_000_000


@dataclass(frozen=True, slots=True, kw_only=True)
class ColourRequest:
    rig: Path
    output: Path
    readings: Readings
    channels: tuple[Channel, ...]
    fit: FitKind


@dataclass(frozen=True, slots=True, kw_only=True)
class ColourOutcome:
    calibration: ColourCalibration
    written: tuple[Path, ...]  # in the order written, the rig copy last
    comments_kept: bool


def _beside(output: Path, suffix: str) -> Path:
    return output.with_name(f"{output.stem}{suffix}")


def colour_step(request: ColourRequest) -> ColourOutcome:
    """Fit the readings, then write the response tables, the fit picture and the rig copy."""
    calibration = calibrate_colour(request.readings, channels=request.channels, fit=request.fit)
    written: list[Path] = []
    tables: dict[Eye, str] = {}
    if request.fit == "lut":
        for eye in EYES:
            path = _beside(request.output, f"-{eye}-response.csv")
            write_file(path, calibration.response_csv(eye), "response CSV", error=CalibrationError)
            tables[eye] = path.name  # beside the rig copy: a relative path
            written.append(path)
    picture = _beside(request.output, "-fits.png")
    write_fit_png(picture, calibration)
    written.append(picture)
    changes, remove = calibration.rig_changes(tables)
    kept = write_rig_copy(request.rig, request.output, changes, remove=remove)
    written.append(request.output)
    return ColourOutcome(calibration=calibration, written=tuple(written), comments_kept=kept)


@dataclass(frozen=True, slots=True, kw_only=True)
class GeometryRequest:
    rig: Path
    output: Path
    photos: Mapping[Eye, Path]
    grids: Mapping[Eye, DotGrid]
    camera: CameraIntrinsics | None
    aspect: float
    mesh: bool = False  # each eye's mesh file instead of corners_px


@dataclass(frozen=True, slots=True, kw_only=True)
class GeometryOutcome:
    geometry: ScreenGeometry
    written: tuple[Path, ...]  # in the order written, the rig copy last
    comments_kept: bool
    meshes: dict[Eye, PhotoMesh] | None = None  # with `mesh`

    def corners(self) -> dict[str, list[list[float]]]:
        """Each eye's corners_px as the rig copy has them (see `rig_corners`)."""
        return {eye: rig_corners(self.geometry.corners_px[eye])[1] for eye in EYES}


def rig_corners(found: Any) -> tuple[bool, list[list[float]]]:
    """(mirror_h, corners_px) for the corners where the photographs put the image's top-left, top-right,
    bottom-right and bottom-left corners. A rig's corners go clockwise on the buffer and name a
    projection's mirroring with mirror_h (they place the picture as the mirror leaves it): a mirrored
    landing (counter-clockwise) becomes mirror_h with the mirrored picture's corners, the image's
    right-hand corners first. (A landing mirrored both ways is a half turn, clockwise: corners alone.)"""
    corners = [[round(float(v), 3) for v in corner] for corner in found]
    area = sum(corners[i][0] * corners[(i + 1) % 4][1] - corners[(i + 1) % 4][0] * corners[i][1] for i in range(4))
    if area >= 0:
        return False, corners
    return True, [corners[1], corners[0], corners[3], corners[2]]


def rig_mesh(nodes_px: np.ndarray) -> tuple[bool, np.ndarray]:
    """(mirror_h, nodes) for a mesh whose nodes (rows, cols, 2) are where the photographs put the
    picture's grid: a mirrored landing (its corner nodes counter-clockwise, `rig_corners`) becomes
    mirror_h with the mirrored picture's nodes, each row's reversed."""
    corners = [nodes_px[0, 0], nodes_px[0, -1], nodes_px[-1, -1], nodes_px[-1, 0]]
    mirrored, _ = rig_corners(corners)
    return mirrored, nodes_px[:, ::-1] if mirrored else nodes_px


def _check_folds(eye: Eye, nodes: np.ndarray) -> None:
    for row in range(nodes.shape[0] - 1):
        for col in range(nodes.shape[1] - 1):
            cell = [nodes[row, col], nodes[row, col + 1], nodes[row + 1, col + 1], nodes[row + 1, col]]
            fold = quad_fold([(float(x), float(y)) for x, y in cell])
            if fold is not None:
                raise CalibrationError(f"{eye} photo: the fitted mesh folds at row {row}, column {col} ({fold}): "
                                       "are the dots found right? without --mesh the corners' homography is used")  # fmt: skip


def read_photo(path: Path, camera: CameraIntrinsics | None) -> np.ndarray:
    """A photograph as an (H, W) uint8 grey image; its size must be the camera file's."""
    if not path.is_file():
        raise CalibrationError(f"photo '{path}': no such file")
    if path.stat().st_size > 4 * MAX_PHOTO_PIXELS:
        raise CalibrationError(f"photo '{path}': {path.stat().st_size} bytes: expected at most {4 * MAX_PHOTO_PIXELS}")
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise CalibrationError(f"photo '{path}': not an image OpenCV reads (expected PNG, JPEG, TIFF, ...)")
    height, width = image.shape[:2]
    if camera is not None and (width, height) != camera.image_size:
        raise CalibrationError(f"photo '{path}': {width}x{height} pixels: the camera file is of "
                               f"{camera.image_size[0]}x{camera.image_size[1]} (same camera, same resolution)")  # fmt: skip
    return np.asarray(image, dtype=np.uint8)


def geometry_step(request: GeometryRequest) -> GeometryOutcome:
    """Find the dots in both photos, fit, choose the rectangle, then write the rig copy."""
    dots = {eye: find_dots(read_photo(request.photos[eye], request.camera), request.grids[eye],
                           where=f"{eye} photo '{request.photos[eye]}'") for eye in EYES}  # fmt: skip
    geometry = screen_geometry(dots, request.grids, camera=request.camera, aspect=request.aspect)
    if request.mesh:
        return _mesh_copy(request, geometry)
    changes: dict[str, dict[str, Any]] = {}
    for eye in EYES:
        mirrored, corners = rig_corners(geometry.corners_px[eye])
        changes[f"eyes.{eye}"] = {**neutral_eye_keys(), "mirror_h": mirrored, "corners_px": corners}
    kept = write_rig_copy(request.rig, request.output, changes, remove={f"eyes.{eye}": ("mesh",) for eye in EYES})
    return GeometryOutcome(geometry=geometry, written=(request.output,), comments_kept=kept)


def _mesh_copy(request: GeometryRequest, geometry: ScreenGeometry) -> GeometryOutcome:
    """Each eye's mesh fitted and written beside the rig copy, then the copy naming them."""
    meshes = screen_meshes(geometry, request.grids)
    changes: dict[str, dict[str, Any]] = {}
    written: list[Path] = []
    mirrors: dict[Eye, bool] = {}
    for eye in EYES:  # checked, all of them, before anything is written
        mirrors[eye], nodes = rig_mesh(meshes[eye].nodes_px)
        meshes[eye] = PhotoMesh(nodes_px=nodes, predicted_px=meshes[eye].predicted_px)
        _check_folds(eye, nodes)
    for eye, mirrored in mirrors.items():
        path = _beside(request.output, f"-{eye}-mesh.json")
        write_json(path, meshes[eye].mesh_json(), "mesh file", error=CalibrationError)
        written.append(path)
        changes[f"eyes.{eye}"] = {**neutral_eye_keys(), "mirror_h": mirrored, "mesh": path.name}
    kept = write_rig_copy(request.rig, request.output, changes, remove={f"eyes.{eye}": ("corners_px",) for eye in EYES})
    written.append(request.output)
    return GeometryOutcome(geometry=geometry, written=tuple(written), comments_kept=kept, meshes=meshes)


def default_output(rig: Path, output: Path | None, *, rigs_dir: Path) -> Path:
    """`--output`, or `<rig stem>-calibrated.toml` beside the rig (in the working folder for a rig
    shipped in the repository's rigs/)."""
    if output is not None:
        return output
    folder = Path.cwd() if rig.resolve().parent == rigs_dir.resolve() else rig.parent
    return folder / f"{rig.stem}-calibrated.toml"
