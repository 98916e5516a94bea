"""The tag survives what an output path does to a frame: codecs, scaling, mirrors, margins, YUV, overlays.

OpenCV and PyAV stand in for the presenter's image path (tests may use them; protocol does not).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import av
import cv2
import numpy as np
import pytest

from protocol.testpattern import EYE_TINTS, Eye, Tag, decode_tag, find_tags, make_frame

INTERPOLATIONS = {"linear": cv2.INTER_LINEAR, "area": cv2.INTER_AREA, "nearest": cv2.INTER_NEAREST}
FRAMES: list[tuple[Eye, int]] = [
    ("left", 0), ("right", 1), ("left", 777), ("right", 4242), ("left", 32767), ("right", 65535),
]  # fmt: skip


def _tag(eye: Eye, index: int, mirrored_h: bool = False, mirrored_v: bool = False) -> Tag:
    return Tag(eye=eye, index=index, mirrored_h=mirrored_h, mirrored_v=mirrored_v)


def _encode_decode(frames: list[np.ndarray], codec: str, path: Path) -> list[np.ndarray]:
    """Frames through a Matroska file with PyAV's default settings for `codec`, and back to RGB."""
    height, width = frames[0].shape[:2]
    with av.open(str(path), "w") as container:
        stream = container.add_stream(codec, rate=25)
        stream.width, stream.height = width, height
        stream.pix_fmt = "yuvj420p" if codec == "mjpeg" else "yuv420p"
        for frame in frames:
            container.mux(stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")))
        container.mux(stream.encode())
    with av.open(str(path)) as container:
        return [frame.to_ndarray(format="rgb24") for frame in container.decode(video=0)]


@pytest.mark.parametrize("codec", ["mjpeg", "libx264"])
@pytest.mark.parametrize(("width", "height"), [(768, 288), (320, 240)])
def test_tags_survive_codecs_at_default_quality(codec: str, width: int, height: int, tmp_path: Path) -> None:
    frames = [make_frame(eye=eye, index=index, width=width, height=height) for eye, index in FRAMES]
    decoded = _encode_decode(frames, codec, tmp_path / f"{codec}.mkv")
    assert len(decoded) == len(FRAMES)
    for (eye, index), original, image in zip(FRAMES, frames, decoded, strict=True):
        assert np.abs(image.astype(int) - original).max() > 32  # the codec really was lossy
        assert decode_tag(image) == _tag(eye, index)
        # As a side-by-side output squeezes each eye and a row-interleaved one halves the rows.
        squeezed = cv2.resize(image, (width // 2, height), interpolation=cv2.INTER_AREA)
        assert decode_tag(squeezed) == _tag(eye, index)
        assert decode_tag(np.ascontiguousarray(image[::2])) == _tag(eye, index)


SCALES = [p for p in itertools.product((0.5, 1.0, 2.0), repeat=2) if p != (1.0, 1.0)]


@pytest.mark.parametrize(("width", "height"), [(768, 288), (320, 240)])
@pytest.mark.parametrize("interpolation", sorted(INTERPOLATIONS))
@pytest.mark.parametrize(("fx", "fy"), SCALES)
def test_tags_survive_anisotropic_scaling(fx: float, fy: float, interpolation: str, width: int, height: int) -> None:
    frame = make_frame(eye="right", index=40000 + width, width=width, height=height)
    scaled = cv2.resize(frame, None, fx=fx, fy=fy, interpolation=INTERPOLATIONS[interpolation])
    assert scaled.shape[:2] == (round(height * fy), round(width * fx))
    assert decode_tag(scaled) == _tag("right", 40000 + width)


@pytest.mark.parametrize(("mirrored_h", "mirrored_v"), list(itertools.product((False, True), repeat=2)))
@pytest.mark.parametrize("fx", [0.5, 1.0, 2.0])
def test_decoder_reports_mirroring(mirrored_h: bool, mirrored_v: bool, fx: float) -> None:
    frame = make_frame(eye="left", index=1234, width=320, height=240)
    image = frame[:, ::-1] if mirrored_h else frame
    image = image[::-1] if mirrored_v else image
    image = cv2.resize(np.ascontiguousarray(image), None, fx=fx, fy=1.0, interpolation=cv2.INTER_LINEAR)
    assert decode_tag(image) == _tag("left", 1234, mirrored_h, mirrored_v)


def _embed(
    frame: np.ndarray, *, background: tuple[int, int, int], size: tuple[int, int], at: tuple[int, int]
) -> np.ndarray:
    out = np.empty((size[1], size[0], 3), dtype=np.uint8)
    out[:] = background
    h, w = frame.shape[:2]
    out[at[1] : at[1] + h, at[0] : at[0] + w] = frame
    return out


BACKGROUNDS = [
    (0, 0, 0), (16, 16, 16), (128, 128, 128), (255, 255, 255), EYE_TINTS["left"], EYE_TINTS["right"],
]  # fmt: skip


@pytest.mark.parametrize("background", BACKGROUNDS)
@pytest.mark.parametrize("eye", ["left", "right"])
def test_tags_are_found_inside_a_larger_image(background: tuple[int, int, int], eye: Eye) -> None:
    rng = np.random.default_rng(sum(background) + len(eye))
    frame = make_frame(eye=eye, index=2025, width=320, height=240)
    for _ in range(4):
        size = (320 + int(rng.integers(4, 500)), 240 + int(rng.integers(4, 300)))
        at = (int(rng.integers(0, size[0] - 320)), int(rng.integers(0, size[1] - 240)))
        image = _embed(frame, background=background, size=size, at=at)
        assert decode_tag(image) == _tag(eye, 2025)
        assert decode_tag(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)) == _tag(eye, 2025)
    # Letterboxed into a 4:3 screen with a photodiode patch in the letterbox's corner, then mirrored.
    screen = _embed(frame, background=background, size=(320, 400), at=(0, 80))
    screen[:32, :32] = 255 - np.array(background, dtype=np.uint8)
    assert decode_tag(np.ascontiguousarray(screen[::-1, ::-1])) == _tag(eye, 2025, True, True)


def _rgb_to_yuv420_limited(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """BT.601 limited-range Y'CbCr with 2x2-averaged chroma, computed independently in numpy."""
    r, g, b = (rgb[..., k].astype(np.float64) / 255 for k in range(3))
    y = 0.299 * r + 0.587 * g + 0.114 * b
    cb, cr = (b - y) / 1.772, (r - y) / 1.402
    h, w = y.shape
    cb = cb.reshape(h // 2, 2, w // 2, 2).mean(axis=(1, 3))
    cr = cr.reshape(h // 2, 2, w // 2, 2).mean(axis=(1, 3))
    return 16 + 219 * y, 128 + 224 * cb, 128 + 224 * cr


@pytest.mark.parametrize(("width", "height"), [(768, 288), (320, 240), (160, 120)])
def test_tags_survive_yuv420_limited_range(width: int, height: int) -> None:
    frame = make_frame(eye="left", index=31337, width=width, height=height)
    y, cb, cr = _rgb_to_yuv420_limited(frame)
    assert 16 <= y.min() and y.max() <= 235
    # Shown without expanding the range: black at 16, white at 235.
    assert decode_tag(np.round(y).astype(np.uint8)) == _tag("left", 31337)
    cb_full, cr_full = (np.repeat(np.repeat(c, 2, axis=0), 2, axis=1) for c in (cb, cr))
    cb_full, cr_full = cb_full - 128, cr_full - 128
    rgb_squeezed = np.stack(  # back to RGB without expanding the range
        [y + 1.402 * cr_full, y - 0.344136 * cb_full - 0.714136 * cr_full, y + 1.772 * cb_full], axis=-1
    )
    assert decode_tag(np.clip(np.round(rgb_squeezed), 0, 255).astype(np.uint8)) == _tag("left", 31337)
    # And through swscale (PyAV): RGB -> yuv420p (limited) -> RGB.
    yuv = av.VideoFrame.from_ndarray(frame, format="rgb24").reformat(format="yuv420p")
    through = yuv.to_ndarray(format="rgb24")
    assert decode_tag(through) == _tag("left", 31337)


def _overlays(image: np.ndarray, *, corner: str, patch: int, spot: bool = True) -> np.ndarray:
    """A photodiode patch (8 % of the height) in `corner` and a white fixation disc (3 %) at the centre."""
    out = image.copy()
    h, w = out.shape[:2]
    s = round(0.08 * h)
    rows = slice(0, s) if corner[0] == "t" else slice(h - s, h)
    cols = slice(0, s) if corner[1] == "l" else slice(w - s, w)
    out[rows, cols] = patch
    if spot:
        cv2.circle(out, (w // 2, h // 2), max(1, round(0.03 * h)), (255, 255, 255), thickness=-1)
    return out


@pytest.mark.parametrize("corner", ["tl", "tr", "bl", "br"])
@pytest.mark.parametrize("patch", [0, 255])
@pytest.mark.parametrize(("width", "height"), [(768, 288), (320, 240), (160, 240), (160, 120)])
def test_tags_survive_fixation_spot_and_photodiode_patch(corner: str, patch: int, width: int, height: int) -> None:
    frame = make_frame(eye="right", index=999, width=width, height=height)
    assert decode_tag(_overlays(frame, corner=corner, patch=patch)) == _tag("right", 999)
    # A patch big enough to cover a whole copy still leaves the other one.
    big = frame.copy()
    big[: height // 3] = patch
    assert decode_tag(big) == _tag("right", 999)
    big = frame.copy()
    big[-(height // 3) :] = patch
    assert decode_tag(big) == _tag("right", 999)


def test_plain_red_cyan_anaglyph_decodes_per_channel() -> None:
    left = make_frame(eye="left", index=5, width=320, height=240)
    right = make_frame(eye="right", index=5, width=320, height=240)
    anaglyph = np.stack([left[..., 0], right[..., 1], right[..., 2]], axis=-1)
    assert decode_tag(np.ascontiguousarray(anaglyph[..., 0])) == _tag("left", 5)
    assert decode_tag(np.ascontiguousarray(anaglyph[..., 2])) == _tag("right", 5)


def test_find_tags_locates_both_eyes_of_a_side_by_side_screen() -> None:
    left = make_frame(eye="left", index=77, width=640, height=480)
    right = make_frame(eye="right", index=77, width=640, height=480)
    halves = [cv2.resize(e, (320, 480), interpolation=cv2.INTER_AREA) for e in (left, right)]
    screen = np.concatenate(halves, axis=1)
    readings = sorted(find_tags(screen), key=lambda r: (r.x0, r.y0))
    assert [(r.eye, r.index) for r in readings] == [("left", 77)] * 2 + [("right", 77)] * 2
    for r in readings:
        half = 0 if r.eye == "left" else 320
        assert half + 0.15 * 320 < r.x0 < r.x1 < half + 0.85 * 320  # inside its own half, where drawn
        assert not (r.mirrored_h or r.mirrored_v)
    assert decode_tag(screen[:, :320]) == _tag("left", 77)
    assert decode_tag(screen[:, 320:]) == _tag("right", 77)


@pytest.mark.parametrize("gain", [0.4, 0.7])
@pytest.mark.parametrize("gamma", [1.0, 2.2, 1 / 2.2])
def test_tags_survive_dimming_and_gamma(gain: float, gamma: float) -> None:
    frame = make_frame(eye="left", index=2468, width=320, height=240)
    image = np.round(255 * gain * (frame / 255.0) ** gamma).astype(np.uint8)
    assert image.max() <= round(255 * gain)
    assert decode_tag(image) == _tag("left", 2468)


def test_tags_survive_a_whole_presenter_like_path(tmp_path: Path) -> None:
    """x264, a side-by-side squeeze, letterboxing on a grey screen, rear-projection mirror, overlays."""
    frames = [make_frame(eye="right", index=k, width=768, height=288) for k in (100, 101, 102)]
    for k, image in zip((100, 101, 102), _encode_decode(frames, "libx264", tmp_path / "s.mkv"), strict=True):
        half = cv2.resize(image, (480, 288), interpolation=cv2.INTER_LINEAR)
        screen = _embed(half[:, ::-1], background=(128, 128, 128), size=(480, 360), at=(0, 36))
        screen = _overlays(screen, corner="br", patch=255 if k % 2 else 0)
        assert decode_tag(screen) == _tag("right", k, mirrored_h=True)
