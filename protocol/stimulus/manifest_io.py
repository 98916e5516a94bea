"""Reading and writing `<name>.stim.toml` manifests (format: `protocol.stimulus`).

`read_manifest` parses, validates (the keys are declared in `protocol.stimulus.manifest_schema`) and checks
that the media exist; `write_manifest` validates and writes atomically. A manifest built in Python is
validated as its file would be: `validate_manifest` reads back what `manifest_to_dict` would write.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any

import tomli_w

from protocol.errors import ErrorCode, StimulusFormatError
from protocol.schema.files import load_toml, missing_reason, read_record, refuse
from protocol.schema.specs import format_fraction
from protocol.stimulus.checksum import verify_stream
from protocol.stimulus.manifest_schema import ManifestFile
from protocol.stimulus.model import Checksums, Layout, Manifest, Media, resolve_media
from protocol.util.atomic_files import write_atomic
from protocol.util.toml_text import inline_short_arrays

__all__ = [
    "KIND",
    "MANIFEST_SUFFIX",
    "check_media_exist",
    "manifest_from_toml",
    "manifest_to_dict",
    "manifest_to_toml",
    "read_manifest",
    "storage_to_toml",
    "validate_manifest",
    "verify_checksums",
    "write_manifest",
]

MANIFEST_SUFFIX = ".stim.toml"
KIND = "stimulus manifest"
_HEADER = "# mirrorstim stimulus manifest; the format is defined in protocol/stimulus/__init__.py\n"
_VIDEO_KEYS = ("fps", "frame_count", "eye_size", "display_aspect", "color_matrix", "color_range")


def manifest_from_toml(data: Mapping[str, Any], path: Path | str = "<manifest>") -> Manifest:
    """A validated `Manifest` from parsed TOML; `path` only names the file in error messages."""
    keys = read_record(ManifestFile, data, kind=KIND, path=path)
    checksums = keys.checksums
    return Manifest(
        id=keys.id,
        media=keys.media,
        layout=keys.layout_of,
        swap_eyes=keys.swap_eyes,
        frame_rate=keys.fps,
        frame_count=keys.frame_count,
        eye_size=keys.eye_size,
        display_aspect=keys.display_aspect,
        color_matrix=keys.color_matrix,
        color_range=keys.color_range,
        codec=keys.codec,
        checksums=None if checksums is None else Checksums(algorithm=checksums.algorithm, streams=checksums.streams()),
        provenance=keys.provenance,
    )


def storage_to_toml(layout: Layout, swap_eyes: bool, video: Mapping[str, Any]) -> dict[str, Any]:
    """The layout keys, then the video keys that are set (`video`: fps, frame_count, ... as the
    record holds them), in the order a person reads them."""
    data: dict[str, Any] = {"layout": layout.kind}
    if layout.left_rows is not None:
        data["left_rows"] = layout.left_rows
    if layout.first_eye is not None:
        data["first_eye"] = layout.first_eye
    data["swap_eyes"] = swap_eyes
    for key in _VIDEO_KEYS:
        value = video.get(key)
        if value is None:
            continue
        data[key] = _as_toml(value)
    return data


def _as_toml(value: object) -> object:
    """A field value as TOML holds it: a Fraction as 25 or "30000/1001", a tuple as a list."""
    if isinstance(value, Fraction):
        return value.numerator if value.denominator == 1 else format_fraction(value)
    return list(value) if isinstance(value, tuple) else value


def manifest_to_dict(manifest: Manifest) -> dict[str, Any]:
    """The manifest as the TOML-shaped dict its file holds (values as they are: no validation here)."""
    video = {"fps": manifest.frame_rate, "frame_count": manifest.frame_count, "eye_size": manifest.eye_size,
             "display_aspect": manifest.display_aspect, "color_matrix": manifest.color_matrix,
             "color_range": manifest.color_range}  # fmt: skip
    data: dict[str, Any] = {"schema_version": manifest.schema_version, "id": manifest.id}
    data |= storage_to_toml(manifest.layout, manifest.swap_eyes, video)
    data["codec"] = manifest.codec
    data["media"] = dict(manifest.media.items())
    if manifest.checksums is not None:
        data["checksums"] = {"algorithm": manifest.checksums.algorithm} | {
            role: list(digests) for role, digests in manifest.checksums.streams.items()
        }
    if manifest.provenance:
        data["provenance"] = dict(manifest.provenance)
    return data


def validate_manifest(manifest: Manifest, path: Path | str = "<manifest>") -> None:
    """Refuse a manifest whose fields break the format, as its file would be refused: messages name
    `path`, the section, the key and the value."""
    manifest_from_toml(manifest_to_dict(manifest), path)


def manifest_to_toml(manifest: Manifest) -> str:
    """The manifest as TOML text (validate first: `write_manifest` does)."""
    return _HEADER + inline_short_arrays(tomli_w.dumps(manifest_to_dict(manifest)))


def check_media_exist(
    base_dir: Path, layout: Layout, media: Media, *, kind: str, path: Path | str, data: object, at: str = ""
) -> None:
    """Refuse media that is not there: a missing file, or a missing folder for image-folders. `data`
    is the file's data the media was read from and `at` its place there (for the message)."""
    folders = layout.kind == "image-folders"
    for key, target in resolve_media(base_dir, media).items():
        if (folders and target.is_dir()) or (not folders and target.is_file()):
            continue
        reason = missing_reason(target, folder=folders)
        what = f"an existing image folder ({reason})" if folders else f"an existing media file ({reason})"
        raise refuse(data, f"media.{key}", ErrorCode.OUT_OF_RANGE, what, kind=kind, path=path, at=at)


def read_manifest(path: Path | str, *, check_media: bool = True) -> Manifest:
    """Read and validate a manifest; with `check_media` also refuse media paths that do not exist."""
    path = Path(path)
    data = load_toml(path, KIND)
    manifest = manifest_from_toml(data, path)
    if check_media:
        check_media_exist(path.parent, manifest.layout, manifest.media, kind=KIND, path=path, data=data)
    return manifest


def write_manifest(path: Path | str, manifest: Manifest) -> None:
    """Validate and write atomically (temp file in the same folder, fsync, os.replace)."""
    path = Path(path)
    if not path.name.endswith(MANIFEST_SUFFIX):
        raise StimulusFormatError(f"{KIND} '{path}': file name must end in {MANIFEST_SUFFIX!r}")
    validate_manifest(manifest, path)
    write_atomic(path, manifest_to_toml(manifest))


def verify_checksums(manifest: Manifest, computed: Mapping[str, Sequence[str]], *, source: str = "") -> None:
    """Compare computed digests (role -> digests in decode order) with the manifest's.

    Raises `ChecksumMismatchError` naming the stream and the first bad frame; a role the manifest lists
    but `computed` lacks is an error too. Without checksums in the manifest there is nothing to check.
    """
    if manifest.checksums is None:
        return
    for role in manifest.roles:
        if role not in computed:
            raise StimulusFormatError(f"stimulus {source or manifest.id!r}: no digests computed for stream {role!r}")
        verify_stream(role, computed[role], manifest.checksums.streams[role], source=source or manifest.id)
