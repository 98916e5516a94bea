"""The stimulus file format: the `<name>.stim.toml` manifest, its layouts and its frame checksums.

This docstring is the normative definition; this package's `__init__` is also its front door. Behind
it, `protocol.stimulus.model` holds the dataclasses, `protocol.stimulus.manifest_schema` the file's
keys and their rules, `protocol.stimulus.manifest_io` the TOML reading and writing,
`protocol.stimulus.checksum` the digest code, `protocol.stimulus.split` the eye splitting,
`protocol.stimulus.detect` the layout detection of foreign movies, `protocol.stimulus.catalog` the
`catalog.toml` format, `protocol.stimulus.ref` the resolving of a stimulus named on a command line and
`protocol.stimulus.media` the reading of the media themselves with PyAV (opening, probing, planes).
The front door imports each name from its module when it is first used (`protocol.util.lazy_exports`):
the manifest's model costs no PyAV or numpy.

Manifest (TOML, UTF-8; paths relative to the manifest's folder)::

    schema_version = 1
    id = "grasp-01"              # [A-Za-z0-9][A-Za-z0-9._-]{0,127}
    layout = "separate"          # see Layouts
    swap_eyes = false            # optional, default false
    fps = 25                     # stereo pairs (frames per eye) per second: 25, 50, "30000/1001"
    frame_count = 250            # frames per eye, >= 1
    eye_size = [768, 288]        # [width, height] of one eye's picture after splitting the layout
    display_aspect = "4/3"       # width / height at which one eye's picture is shown
    color_matrix = "bt601"       # bt601 | bt709: the YUV->RGB matrix of YUV media
    color_range = "limited"      # full | limited (ignored for RGB media such as image folders)
    codec = "mjpeg"              # informational: mjpeg, ffv1, h264, png, ...

    [media]
    file = "grasp-01.mkv"        # or: left = "...", right = "..." (see Layouts)

    [checksums]                  # optional
    algorithm = "xxh3-planes-v1" # or "sha256-planes-v1" (see Frame checksums)
    left = ["3f1c0a9e5b7d2e41", ...]    # one digest per decoded frame of each stored stream
    right = ["...", ...]

    [provenance]                 # optional flat table of strings, numbers and booleans
    tool = "mirrorstim.authoring.export"
    tool_version = "0.1.0"
    created = "2026-12-13T19:00:00+00:00"

`fps` is stored exactly (an integer, an exactly representable float such as 12.5, or a string "num" /
"num/den"). `display_aspect` is written as a string "num/den" and read like `fps`. Unknown keys are an
error naming file, section and key; a value out of range names file, key, value and what is allowed.

Layouts. Stored streams are named by role; eye order below is *before* `swap_eyes`, which, when true,
exchanges the eyes after splitting (the stream titled `left` is then shown to the right eye).

- `separate`: media `file` = one Matroska file with two video streams whose `title` is `left` and
  `right` (compared case-insensitively; when no stream has such a title the first two video streams, in
  index order, are left and right); roles `left`, `right`. Or media `left` and `right` = two files, each
  using its first video stream; roles `left`, `right`. Stored frame = eye_size.
- `side-by-side`: media `file`; role `frames`; stored frame [2w, h], left eye in columns 0..w-1.
  (A half-width "squeezed" side-by-side is the same layout with eye_size [w, h] and its display_aspect.)
- `top-bottom`: media `file`; role `frames`; stored frame [w, 2h], left eye in rows 0..h-1.
- `row-interleaved`: media `file`; role `frames`; stored frame [w, 2h]; key `left_rows` = "even" | "odd"
  (required): stored row r (0 = top) is row r // 2 of the left eye when r % 2 matches left_rows
  (even: 0, odd: 1), otherwise row r // 2 of the right eye.
- `frame-sequential`: media `file`; role `frames`; 2 * frame_count stored frames at 2 * fps; key
  `first_eye` = "left" | "right" (required): stored frame 2k is first_eye's frame k, 2k + 1 the other's.
- `image-folders`: media `left` and `right` = two folders; roles `left`, `right`. A folder's frames are
  its files (not names starting with ".") whose suffix is .png, .jpg, .jpeg, .bmp, .tif or .tiff
  (any case), ordered by file name as plain strings (so zero-pad the numbers: 000000.png, 000001.png).

Frame checksums, algorithms "xxh3-planes-v1" (written by default) and "sha256-planes-v1" (the first
version's, still read); they differ only in the hash H below. For each stored stream (role), decode
the stream and take its frames in the order the decoder returns them (presentation order; every frame, before any layout
splitting, eye swapping, scaling or colour conversion). For each frame build its planes, the decoder's
native planes with line padding removed, as numpy arrays:

- yuv420p, yuvj420p, yuv422p, yuvj422p, yuv444p, yuvj444p: three uint8 planes Y (H, W), U and V
  (ceil(H / 2^sy), ceil(W / 2^sx)), with (sx, sy) = (1, 1) for 4:2:0, (1, 0) for 4:2:2, (0, 0) for 4:4:4;
- yuv420p10le, yuv422p10le, yuv444p10le and the same with 12le: the same three planes of uint16 samples;
- gray: one uint8 plane (H, W); rgb24 / bgr24: one uint8 plane (H, W, 3) in the format's byte order;
  rgb48le: one uint16 plane (H, W, 3), R, G, B;
- image-folder frames: the file decoded to 8-bit RGB as OpenCV's IMREAD_COLOR does (grey expanded to
  three channels, alpha dropped), channels in R, G, B order: one uint8 plane (H, W, 3).

Other pixel formats have no v1 checksum. Then

    header = ASCII( str(n_planes) + "".join(f";{dtype}:{'x'.join(shape)}" for each plane) + "\\n" )
    digest = H(header || bytes(plane_0) || ... || bytes(plane_n-1)).hexdigest()[:16]

with H = XXH3-128 (the xxHash library's `xxh3_128`, 128 bits, hex digest big-endian as it prints it)
for "xxh3-planes-v1" and H = SHA-256 for "sha256-planes-v1",

where `dtype` is numpy's name ("uint8"; "uint16" planes are hashed little-endian), `shape` is the numpy
shape (rows first) and bytes(plane) are its samples in C (row-major) order without padding. Example:
a 64x48 yuv420p frame has header b"3;uint8:48x64;uint8:24x32;uint8:24x32\\n". Digests are 16 lower-case
hex digits; the manifest lists them per role, one per stored frame (frame_count for every layout but
`frame-sequential`, which has 2 * frame_count).
"""

from __future__ import annotations

import typing

from protocol.util.lazy_exports import lazy_exports as _lazy_exports  # not an export of the package

if typing.TYPE_CHECKING:
    from protocol.stimulus.catalog import (
        CATALOG_FILE,
        BrokenEntry,
        Catalog,
        CatalogEntry,
        ForeignEntry,
        ManifestEntry,
        UnknownStimulusError,
        add_to_catalog,
        catalog_path,
        check_entry,
        read_catalog,
        read_catalog_entries,
        read_entry_manifest,
        validate_catalog,
        write_catalog,
    )
    from protocol.stimulus.checksum import (
        CHECKSUM_ALGORITHM,
        CHECKSUM_ALGORITHMS,
        PIXEL_FORMATS,
        SHA256_ALGORITHM,
        ChecksumMismatch,
        ChecksumMismatchError,
        find_mismatch,
        frame_digest,
        image_digest,
        plane_dtype,
        plane_header,
        plane_shapes,
        tight_planes,
        verify_stream,
    )
    from protocol.stimulus.detect import (
        LAYOUT_OPTIONS,
        Detection,
        FrameTiming,
        MovieFacts,
        default_color_matrix,
        detect_layout,
        eye_of_title,
        eye_streams,
        frame_timing,
    )
    from protocol.stimulus.manifest_io import (
        MANIFEST_SUFFIX,
        manifest_from_toml,
        manifest_to_toml,
        read_manifest,
        validate_manifest,
        verify_checksums,
        write_manifest,
    )
    from protocol.stimulus.manifest_schema import aspect_label, parse_aspect_text
    from protocol.stimulus.media import (
        MediaError,
        MediaProblem,
        StreamFacts,
        movie_facts,
        native_planes,
        open_media,
        open_stream,
        pick_stream,
        probe_stream,
    )
    from protocol.stimulus.model import (
        COLOR_MATRICES,
        COLOR_RANGES,
        EYES,
        IMAGE_SUFFIXES,
        LAYOUTS,
        ROW_PARITIES,
        SCHEMA_VERSION,
        Checksums,
        ColorMatrix,
        ColorRange,
        Description,
        Eye,
        Layout,
        LayoutKind,
        Manifest,
        Media,
        ProvenanceValue,
        RowParity,
        StreamRole,
        StreamSource,
        list_image_frames,
        resolve_media,
        stored_frame_size,
        stream_frame_count,
        stream_roles,
        stream_sources,
    )
    from protocol.stimulus.ref import (
        LAYOUT_KINDS,
        StimulusRef,
        ref_from_catalog,
        ref_from_foreign,
        ref_from_manifest,
        ref_from_movie,
        resolve_stimulus,
    )
    from protocol.stimulus.split import EyePlanes, other_eye, pick_eye_stream, split_stored

__all__ = [
    "BrokenEntry",
    "CATALOG_FILE",
    "CHECKSUM_ALGORITHM",
    "CHECKSUM_ALGORITHMS",
    "COLOR_MATRICES",
    "COLOR_RANGES",
    "Catalog",
    "CatalogEntry",
    "ChecksumMismatch",
    "ChecksumMismatchError",
    "Checksums",
    "ColorMatrix",
    "ColorRange",
    "Description",
    "Detection",
    "EYES",
    "Eye",
    "EyePlanes",
    "ForeignEntry",
    "FrameTiming",
    "IMAGE_SUFFIXES",
    "LAYOUTS",
    "LAYOUT_KINDS",
    "LAYOUT_OPTIONS",
    "Layout",
    "LayoutKind",
    "MANIFEST_SUFFIX",
    "Manifest",
    "ManifestEntry",
    "Media",
    "MediaError",
    "MediaProblem",
    "MovieFacts",
    "PIXEL_FORMATS",
    "ProvenanceValue",
    "ROW_PARITIES",
    "RowParity",
    "SCHEMA_VERSION",
    "SHA256_ALGORITHM",
    "StimulusRef",
    "StreamFacts",
    "StreamRole",
    "StreamSource",
    "UnknownStimulusError",
    "add_to_catalog",
    "aspect_label",
    "catalog_path",
    "check_entry",
    "default_color_matrix",
    "detect_layout",
    "eye_of_title",
    "eye_streams",
    "find_mismatch",
    "frame_digest",
    "frame_timing",
    "image_digest",
    "list_image_frames",
    "manifest_from_toml",
    "manifest_to_toml",
    "movie_facts",
    "native_planes",
    "open_media",
    "open_stream",
    "other_eye",
    "parse_aspect_text",
    "pick_eye_stream",
    "pick_stream",
    "plane_dtype",
    "plane_header",
    "plane_shapes",
    "probe_stream",
    "read_catalog",
    "read_catalog_entries",
    "read_entry_manifest",
    "read_manifest",
    "ref_from_catalog",
    "ref_from_foreign",
    "ref_from_manifest",
    "ref_from_movie",
    "resolve_media",
    "resolve_stimulus",
    "split_stored",
    "stored_frame_size",
    "stream_frame_count",
    "stream_roles",
    "stream_sources",
    "tight_planes",
    "validate_catalog",
    "validate_manifest",
    "verify_checksums",
    "verify_stream",
    "write_catalog",
    "write_manifest",
]

# What each name is imported from when first used (the same as the imports above).
# fmt: off
_EXPORTS: dict[str, tuple[str, ...]] = {
    "protocol.stimulus.catalog": (
        "CATALOG_FILE", "BrokenEntry", "Catalog", "CatalogEntry", "ForeignEntry", "ManifestEntry",
        "UnknownStimulusError", "add_to_catalog", "catalog_path", "check_entry", "read_catalog", "read_catalog_entries",
        "read_entry_manifest", "validate_catalog", "write_catalog",
    ),
    "protocol.stimulus.checksum": (
        "CHECKSUM_ALGORITHM", "CHECKSUM_ALGORITHMS", "PIXEL_FORMATS", "SHA256_ALGORITHM", "ChecksumMismatch",
        "ChecksumMismatchError", "find_mismatch", "frame_digest", "image_digest", "plane_dtype", "plane_header",
        "plane_shapes", "tight_planes", "verify_stream",
    ),
    "protocol.stimulus.detect": (
        "LAYOUT_OPTIONS", "Detection", "FrameTiming", "MovieFacts", "default_color_matrix", "detect_layout",
        "eye_of_title", "eye_streams", "frame_timing",
    ),
    "protocol.stimulus.manifest_io": (
        "MANIFEST_SUFFIX", "manifest_from_toml", "manifest_to_toml", "read_manifest", "validate_manifest",
        "verify_checksums", "write_manifest",
    ),
    "protocol.stimulus.manifest_schema": ("aspect_label", "parse_aspect_text"),
    "protocol.stimulus.media": (
        "MediaError", "MediaProblem", "StreamFacts", "movie_facts", "native_planes", "open_media", "open_stream",
        "pick_stream", "probe_stream",
    ),
    "protocol.stimulus.model": (
        "COLOR_MATRICES", "COLOR_RANGES", "EYES", "IMAGE_SUFFIXES", "LAYOUTS", "ROW_PARITIES", "SCHEMA_VERSION",
        "Checksums", "ColorMatrix", "ColorRange", "Description", "Eye", "Layout", "LayoutKind", "Manifest", "Media",
        "ProvenanceValue", "RowParity", "StreamRole", "StreamSource", "list_image_frames", "resolve_media",
        "stored_frame_size", "stream_frame_count", "stream_roles", "stream_sources",
    ),
    "protocol.stimulus.ref": (
        "LAYOUT_KINDS", "StimulusRef", "ref_from_catalog", "ref_from_foreign", "ref_from_manifest", "ref_from_movie",
        "resolve_stimulus",
    ),
    "protocol.stimulus.split": ("EyePlanes", "other_eye", "pick_eye_stream", "split_stored"),
}
# fmt: on
__getattr__, __dir__ = _lazy_exports(globals(), _EXPORTS)
