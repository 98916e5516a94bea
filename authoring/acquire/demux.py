"""Demultiplexing a field-multiplexed recording into a two-stream stimulus (the paper's PAL stream).

A stereo multiplexer (VREX CAM3C, TD003) sends one camera in each field of an interlaced video
signal: the stored frame's even rows (the top field) are one eye and its odd rows (the bottom field)
the other. `demux` reads such a movie in the `row-interleaved` layout, with `left_field` saying which
field is the left eye, and writes each eye as its own stream of a two-stream Matroska stimulus
(manifest, checksums, catalog entry), so the presenter and the tracker read it like any recording.

What the result is, for a W x 2H stored frame at F frames per second (PAL: 768x576 at 25):
- eye size W x H (768x288): a field has half the frame's rows;
- F stereo pairs per second (25): each stored frame holds one field of each eye; the field rate,
  2F (50), and the half-frame between the two eyes' fields are recorded in the provenance;
- display aspect: the stored frame's (width x its sample aspect / height; 4/3 for PAL), since a
  field is shown over the frame's whole height, so each eye pixel is twice as tall as it is wide.

Colour: a 4:2:0 movie (yuv420p, M-JPEG's yuvj420p, DV) keeps one colour sample for two rows, a row of
each eye, so its eyes' colours are already mixed in the file (brightness is not): `demux` splits it
all the same and warns in one line; a 4:2:2 or 4:4:4 recording (FFV1 yuv444p) keeps them apart.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Callable, Iterator
from fractions import Fraction
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from authoring.errors import AcquisitionError, AuthoringError
from authoring.export import Encoding, WrittenStimulus, write_stimulus
from authoring.export.encode import Codec
from authoring.media import open_movie
from authoring.render.pipeline import file_sha256
from protocol.stimulus import ProvenanceValue

__all__ = ["FIELDS", "Field", "demux"]

log = logging.getLogger(__name__)

Field = Literal["top", "bottom"]
FIELDS: tuple[Field, ...] = ("top", "bottom")
_ROWS = {"top": "even", "bottom": "odd"}
Frame = NDArray[np.uint8]


def demux(
    source: Path,
    *,
    catalog: Path,
    stimulus_id: str,
    left_field: Field = "top",
    fps: Fraction | None = None,
    display_aspect: Fraction | None = None,
    codec: Codec = "mjpeg",
    overwrite: bool = False,
    on_pair: Callable[[int, int], None] | None = None,
) -> WrittenStimulus:
    """Write the two eyes of field-multiplexed `source` as stimulus `stimulus_id` of `catalog`.

    `fps` and `display_aspect` override what the file says (a capture card that tagged the field
    rate as its frame rate, or square pixels for a 4:3 signal). `on_pair(done, total)` is called
    after each stereo pair is encoded.
    """
    if left_field not in FIELDS:
        raise AcquisitionError(f"left field {left_field!r}: expected one of {', '.join(FIELDS)}")
    try:
        movie = open_movie(source, layout="row-interleaved", left_rows=_ROWS[left_field])  # type: ignore[arg-type]
    except AuthoringError as exc:
        raise AcquisitionError(f"demux '{source}': {exc}") from exc
    info = movie.info
    if info.chroma_rows > 1:
        log.warning("demux '%s': its %s colour has one sample for every %d rows, shared by both eyes' fields: "
                    "each eye's colours are mixed with the other's (brightness is not); a 4:2:2 or 4:4:4 recording "
                    "keeps them apart", source, info.pixel_format, info.chroma_rows)  # fmt: skip
    rate = fps or info.fps
    aspect = display_aspect or info.display_aspect
    total = info.frame_count

    decoded = movie.pairs()

    def counted() -> Iterator[tuple[Frame, Frame]]:
        for done, pair in enumerate(decoded, start=1):
            yield pair
            if on_pair is not None:
                on_pair(done, total)

    provenance: dict[str, ProvenanceValue] = {
        "tool": "mirrorstim.authoring.demux",
        "source": source.name,
        "source_sha256": file_sha256(source),
        "source_layout": "row-interleaved (one eye per field)",
        "source_frame_size": f"{info.eye_size[0]}x{2 * info.eye_size[1]}",
        "left_field": left_field,
        "field_rate": f"{rate * 2}",
        "field_offset_s": float(1 / (2 * rate)),  # the second field of a frame is captured this much later
    }
    lefts, rights = itertools.tee(counted())  # the writer takes the eyes in lockstep: tee holds one pair
    try:
        return write_stimulus(
            catalog, stimulus_id, (pair[0] for pair in lefts), (pair[1] for pair in rights), fps=rate,
            encoding=Encoding(codec=codec), display_aspect=aspect, provenance=provenance, overwrite=overwrite,
            catalog=catalog,
        )  # fmt: skip
    except AuthoringError as exc:
        raise AcquisitionError(f"demux '{source}': {exc}") from exc
    finally:
        decoded.close()
