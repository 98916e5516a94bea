"""The test-pattern stimulus: eye-frames that say which eye and which frame they are, and their decoder.

`make_frame` / `make_stereo_frames` / `iter_stereo_frames` draw them; `decode_tag` reads one back
from any captured image (mirrored, scaled, tinted). The layout and code word are documented in
`protocol.testpattern.pattern`; behind this front door: `pattern` (frames and decoding), `tag_code`
(the code word and cell grid), `tag_decode` (finding blocks in an image), `tag_font` (the digits).
"""

from __future__ import annotations

from protocol.testpattern.pattern import (
    COPY_BOXES,
    EYE_TINTS,
    MAX_SIZE_PX,
    MIN_HEIGHT_PX,
    MIN_WIDTH_PX,
    Tag,
    decode_tag,
    find_tags,
    iter_stereo_frames,
    make_frame,
    make_stereo_frames,
)
from protocol.testpattern.tag_code import INDEX_MAX, Eye, tag_grid
from protocol.testpattern.tag_decode import BlockReading

__all__ = [
    "BlockReading",
    "COPY_BOXES",
    "EYE_TINTS",
    "Eye",
    "INDEX_MAX",
    "MAX_SIZE_PX",
    "MIN_HEIGHT_PX",
    "MIN_WIDTH_PX",
    "Tag",
    "decode_tag",
    "find_tags",
    "iter_stereo_frames",
    "make_frame",
    "make_stereo_frames",
    "tag_grid",
]
