"""Calibrating a rig's display: colour, crosstalk and geometry, written as keys into a copy of the rig.

    readings.py       the patches shown and the photometer's readings of them (typed, or a CSV)
    fit.py            one channel's fits: a power-law gamma, a monotone table
    crosstalk.py      each filter's share of the other eye's light
    colour.py         both eyes' fits and crosstalk, and the rig keys they give
    fit_plot.py       the PNG of the fits (OpenCV)
    dot_grid.py       the dot-grid pattern, in a buffer's pixels
    camera_file.py    K, distortion and image size from authoring's CAMERA.json
    photo_geometry.py the grid found in photographs, homographies, the common rectangle, corners_px
    photo_mesh.py     a mesh from the same dots, where no homography fits (a curving lens or screen)
    rig_copy.py       the rig's text with keys set (comments kept), written atomically
    screen.py         the rig's output showing patches and the grid, every correction off
    procedure.py      the steps: fit or find, then write (nothing is written on a refusal)

`presenter calibrate-display` (presenter.commands.calibrate_display) runs them. Refusals are
`presenter.errors.CalibrationError`, one line naming the file, row, patch or photo.
"""

from presenter.calibration.camera_file import CameraIntrinsics, read_camera_intrinsics
from presenter.calibration.colour import FITS, ColourCalibration, FitKind, calibrate_colour
from presenter.calibration.dot_grid import DotGrid
from presenter.calibration.photo_mesh import PhotoMesh, screen_meshes
from presenter.calibration.procedure import (
    ColourRequest,
    GeometryRequest,
    colour_step,
    default_output,
    geometry_step,
)
from presenter.calibration.readings import (
    CHANNELS,
    Channel,
    Patch,
    parse_reading,
    plan_patches,
    read_readings_csv,
    write_readings_csv,
)
from presenter.calibration.screen import CalibrationScreen, measurement_rig

__all__ = [
    "CHANNELS",
    "FITS",
    "CalibrationScreen",
    "CameraIntrinsics",
    "Channel",
    "ColourCalibration",
    "ColourRequest",
    "DotGrid",
    "FitKind",
    "GeometryRequest",
    "Patch",
    "PhotoMesh",
    "calibrate_colour",
    "colour_step",
    "default_output",
    "geometry_step",
    "measurement_rig",
    "parse_reading",
    "plan_patches",
    "read_camera_intrinsics",
    "read_readings_csv",
    "screen_meshes",
    "write_readings_csv",
]
