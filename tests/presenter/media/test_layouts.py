"""Splitting stored frames into eye frames, pixel-format handling, and the native planes the presenter uploads."""

from __future__ import annotations

import av
import numpy as np
import pytest

from presenter.errors import StimulusError
from presenter.media.layouts import SplitPlan, decode_format, gpu_planes
from protocol.stimulus import Layout, native_planes

RNG = np.random.default_rng(3)


def yuv420(width: int, height: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    y = RNG.integers(0, 256, (height, width), dtype=np.uint8)
    u = RNG.integers(0, 256, (height // 2, width // 2), dtype=np.uint8)
    return y, u, RNG.integers(0, 256, u.shape, dtype=np.uint8)


def test_side_by_side_and_top_bottom_split_every_plane() -> None:
    y, u, v = yuv420(16, 8)
    pieces = SplitPlan(layout=Layout(kind="side-by-side"), pix_fmt="yuv420p").split("frames", 7, (y, u, v))
    assert [(eye, index) for eye, index, _ in pieces] == [("left", 7), ("right", 7)]
    (_, _, left), (_, _, right) = pieces
    assert np.array_equal(left[0], y[:, :8]) and np.array_equal(right[1], u[:, 4:])
    assert np.array_equal(right[2], v[:, 4:])
    top_bottom = SplitPlan(layout=Layout(kind="top-bottom"), pix_fmt="yuv420p")
    (_, _, top), (_, _, bottom) = top_bottom.split("frames", 0, (y, u, v))
    assert np.array_equal(top[0], y[:4]) and np.array_equal(bottom[2], v[2:])


@pytest.mark.parametrize(("parity", "left_start"), [("even", 0), ("odd", 1)])
def test_row_interleaved_420_shares_the_chroma_rows(parity: str, left_start: int) -> None:
    y, u, v = yuv420(8, 12)
    plan = SplitPlan(layout=Layout(kind="row-interleaved", left_rows=parity), pix_fmt="yuvj420p")
    (eye_a, _, left), (eye_b, _, right) = plan.split("frames", 0, (y, u, v))
    assert (eye_a, eye_b) == ("left", "right")
    assert np.array_equal(left[0], y[left_start::2]) and np.array_equal(right[0], y[1 - left_start :: 2])
    assert left[1] is u and right[2] is v  # 6 chroma rows: one per row pair, i.e. one per row of each eye
    pixels = plan.eye_format(8, 12)
    assert (pixels.width, pixels.height, pixels.chroma_width, pixels.chroma_height) == (8, 6, 4, 6)
    assert pixels.subsampling == "4:2:2"


def test_row_interleaved_rgb_and_444_split_rows() -> None:
    rgb = RNG.integers(0, 256, (6, 4, 3), dtype=np.uint8)
    plan = SplitPlan(layout=Layout(kind="row-interleaved", left_rows="even"), pix_fmt="rgb24")
    (_, _, left), (_, _, right) = plan.split("frames", 0, (rgb,))
    assert np.array_equal(left[0], rgb[0::2]) and np.array_equal(right[0], rgb[1::2])


def test_frame_sequential_and_swap() -> None:
    plan = SplitPlan(layout=Layout(kind="frame-sequential", first_eye="right"), pix_fmt="rgb24")
    frame = (np.zeros((2, 2, 3), np.uint8),)
    assert [(e, i) for k in range(4) for e, i, _ in plan.split("frames", k, frame)] == [
        ("right", 0), ("left", 0), ("right", 1), ("left", 1),
    ]  # fmt: skip
    swapped = SplitPlan(layout=Layout(kind="separate"), pix_fmt="rgb24", swap_eyes=True)
    assert [(e, i) for e, i, _ in swapped.split("left", 3, frame)] == [("right", 3)]


def test_decode_formats() -> None:
    sbs, rows = Layout(kind="side-by-side"), Layout(kind="row-interleaved", left_rows="even")
    assert decode_format("yuvj420p", sbs, 320, 120, where="s") == "yuvj420p"
    # 2 x 161 columns: the halves would split a chroma column, so take the stream as 4:4:4
    assert decode_format("yuv420p", sbs, 322, 120, where="s") == "yuv444p"
    assert decode_format("yuvj420p", sbs, 322, 120, where="s") == "yuvj444p"
    assert decode_format("nv12", rows, 64, 48, where="s") == "yuv420p"
    assert decode_format("bgra", rows, 64, 48, where="s") == "rgb24"
    assert decode_format("gray", rows, 64, 48, where="s") == "gray"
    assert decode_format("p010le", rows, 64, 48, where="s") == "yuv420p10le"  # deep: kept at 16 bits per sample
    assert decode_format("yuv422p10le", rows, 64, 48, where="s") == "yuv422p10le"
    assert decode_format("yuv422p10le", rows, 64, 48, where="s", to_8bit=True) == "yuv422p"  # or dithered to 8
    assert decode_format("yuv420p12le", sbs, 322, 120, where="s") == "yuv444p12le"  # split off chroma: 4:4:4
    with pytest.raises(StimulusError, match="s: unsupported pixel format 'yuva420p': expected one of yuv420p"):
        decode_format("yuva420p", rows, 64, 48, where="s")


def test_split_sizes_are_checked() -> None:
    with pytest.raises(StimulusError, match="side-by-side frame 321x120: the width must be even"):
        SplitPlan(layout=Layout(kind="side-by-side"), pix_fmt="rgb24").check_stored_size(321, 120, where="s")
    with pytest.raises(StimulusError, match="top-bottom frame 320x121: the height must be even"):
        SplitPlan(layout=Layout(kind="top-bottom"), pix_fmt="rgb24").check_stored_size(320, 121, where="s")


def test_gpu_planes_of_packed_formats() -> None:
    bgr = RNG.integers(0, 256, (4, 5, 3), dtype=np.uint8)
    assert np.array_equal(gpu_planes("bgr24", (bgr,))[0], bgr[..., ::-1])
    grey = RNG.integers(0, 256, (4, 5), dtype=np.uint8)
    rgb = gpu_planes("gray", (grey,))[0]
    assert rgb.shape == (4, 5, 3) and np.array_equal(rgb[..., 1], grey)


# pixel format -> (sample type, channels of its one packed plane or None, chroma subsampling (sx, sy))
PLANE_LAYOUTS: dict[str, tuple[type[np.unsignedinteger], int | None, tuple[int, int]]] = {
    "yuv420p": (np.uint8, None, (1, 1)),
    "yuvj422p": (np.uint8, None, (1, 0)),
    "yuv444p": (np.uint8, None, (0, 0)),
    "yuv420p10le": (np.uint16, None, (1, 1)),
    "yuv422p12le": (np.uint16, None, (1, 0)),
    "rgb24": (np.uint8, 3, (0, 0)),
    "bgr24": (np.uint8, 3, (0, 0)),
    "gray": (np.uint8, 1, (0, 0)),
}


def planes_written(pix_fmt: str, width: int, height: int) -> tuple[av.VideoFrame, list[np.ndarray]]:
    """A frame whose planes hold random samples (up to the format's bit depth) and whose line padding
    holds 0xEE bytes, and the samples written, plane by plane."""
    dtype, channels, (sx, sy) = PLANE_LAYOUTS[pix_fmt]
    frame = av.VideoFrame(width, height, pix_fmt)
    top = 1 << (12 if "12" in pix_fmt else 10 if "10" in pix_fmt else 8)
    if channels is not None:
        shapes = [(height, width, channels) if channels > 1 else (height, width)]
    else:
        chroma = (-(-height // (1 << sy)), -(-width // (1 << sx)))
        shapes = [(height, width), chroma, chroma]
    written = []
    for plane, shape in zip(frame.planes, shapes, strict=True):
        samples = RNG.integers(0, top, shape).astype(np.dtype(dtype).newbyteorder("<"))
        row = samples.reshape(shape[0], -1).view(np.uint8)
        assert plane.line_size > row.shape[1], "the frame must have line padding to drop"
        padded = np.full((shape[0], plane.line_size), 0xEE, np.uint8)
        padded[:, : row.shape[1]] = row
        plane.update(padded.tobytes())
        written.append(samples)
    return frame, written


@pytest.mark.parametrize(
    ("pix_fmt", "width", "height"),
    [("yuv420p", 100, 76), ("yuvj422p", 98, 50), ("yuv444p", 33, 17), ("yuv420p10le", 37, 21),
     ("yuv422p12le", 35, 9), ("rgb24", 30, 7), ("bgr24", 13, 5), ("gray", 31, 9)],
)  # fmt: skip
def test_native_planes_read_back_the_samples_without_line_padding(pix_fmt: str, width: int, height: int) -> None:
    frame, written = planes_written(pix_fmt, width, height)
    planes = native_planes(frame)
    assert [(p.dtype, p.shape) for p in planes] == [(w.dtype, w.shape) for w in written]
    assert all(np.array_equal(p, w) for p, w in zip(planes, written, strict=True))
