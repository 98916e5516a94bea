"""What `authoring catalog verify` checks: decode every frame of a stimulus and compare its checksums.

`verify_entry(folder, index, entry)` decodes every stored stream with the checksum decoder of
`authoring.export.planes` (`stimulus_digests`, the same code that wrote the checksums) and compares
the digests with the manifest's (`protocol.stimulus.find_mismatch`). The result is one of

- `ok`: every frame of every stream has its manifest's checksum;
- `unchecked`: decoded, but there are no checksums to check (a foreign entry, or a manifest without
  [checksums]); still a failure if the manifest or catalog gives a frame count the streams do not have;
- `fail`: the reason names the stream and the first bad frame, a stream cut short (a truncated file
  decodes fewer frames), a missing manifest or media file, or media FFmpeg cannot open or decode.

Nothing raises for a bad stimulus: every problem of the package trees becomes a `fail` result.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from authoring.errors import AuthoringError
from authoring.export import stimulus_digests
from protocol.errors import ProtocolError
from protocol.stimulus import (
    CHECKSUM_ALGORITHM,
    CatalogEntry,
    ForeignEntry,
    Layout,
    Media,
    check_entry,
    find_mismatch,
    read_entry_manifest,
    stream_frame_count,
    stream_roles,
)

__all__ = ["VerifyResult", "VerifyStatus", "planned_frames", "verify_entry"]

VerifyStatus = Literal["ok", "unchecked", "fail"]


@dataclass(frozen=True, slots=True, kw_only=True)
class VerifyResult:
    """The outcome for one stimulus: status, frames decoded (all streams together) and a one-line reason."""

    id: str
    status: VerifyStatus
    frames_decoded: int
    message: str


@dataclass(frozen=True, slots=True, kw_only=True)
class _Target:
    """What to decode and what to expect: media paths relative to `base_dir`, per-stream counts, digests."""

    base_dir: Path
    layout: Layout
    media: Media
    stream_frames: int | None
    checksums: Mapping[str, Sequence[str]] | None
    counted_by: str
    algorithm: str = CHECKSUM_ALGORITHM


def _target(folder: Path, index: int, entry: CatalogEntry) -> _Target:
    check_entry(folder, index, entry)
    if isinstance(entry, ForeignEntry):
        frames = None if entry.frame_count is None else stream_frame_count(entry.layout, entry.frame_count)
        return _Target(
            base_dir=folder, layout=entry.layout, media=entry.media, stream_frames=frames, checksums=None,
            counted_by="the catalog",
        )  # fmt: skip
    manifest = read_entry_manifest(folder, entry)
    return _Target(
        base_dir=(folder / entry.manifest).parent,
        layout=manifest.layout,
        media=manifest.media,
        stream_frames=manifest.stream_frames,
        checksums=None if manifest.checksums is None else manifest.checksums.streams,
        counted_by="the manifest",
        algorithm=CHECKSUM_ALGORITHM if manifest.checksums is None else manifest.checksums.algorithm,
    )


def planned_frames(folder: Path, index: int, entry: CatalogEntry) -> int | None:
    """Frames `verify_entry` will decode (all streams), where the manifest or catalog says; else None."""
    try:
        target = _target(folder, index, entry)
    except (AuthoringError, ProtocolError):
        return None  # verify_entry reports the problem
    if target.stream_frames is None:
        return None
    return target.stream_frames * len(stream_roles(target.layout, target.media))


def verify_entry(
    folder: Path, index: int, entry: CatalogEntry, *, on_frame: Callable[[], None] | None = None
) -> VerifyResult:
    """Decode the `index`-th (from 0) entry of the catalog in `folder` and check it (module docstring)."""
    decoded = 0

    def count() -> None:
        nonlocal decoded
        decoded += 1
        if on_frame is not None:
            on_frame()

    try:
        target = _target(folder, index, entry)
        digests = stimulus_digests(
            target.base_dir, target.layout, target.media, algorithm=target.algorithm, on_frame=count
        )
    except (AuthoringError, ProtocolError) as exc:
        return VerifyResult(id=entry.id, status="fail", frames_decoded=decoded, message=str(exc))
    counts = ", ".join(f"{role} {len(listed)}" for role, listed in digests.items())
    if target.checksums is not None:
        for role in digests:
            mismatch = find_mismatch(role, digests[role], target.checksums.get(role, ()))
            if mismatch is not None:
                return VerifyResult(id=entry.id, status="fail", frames_decoded=decoded, message=mismatch.describe())
        return VerifyResult(
            id=entry.id, status="ok", frames_decoded=decoded,
            message=f"{decoded} frames match their checksums ({counts})",
        )  # fmt: skip
    short = {role: len(listed) for role, listed in digests.items() if len(listed) != target.stream_frames}
    if target.stream_frames is not None and short:
        role, got = next(iter(short.items()))
        return VerifyResult(
            id=entry.id, status="fail", frames_decoded=decoded,
            message=f"stream {role!r} decoded {got} frames but {target.counted_by} says {target.stream_frames}",
        )  # fmt: skip
    return VerifyResult(
        id=entry.id, status="unchecked", frames_decoded=decoded,
        message=f"decoded {decoded} frames ({counts}), no checksums to check",
    )  # fmt: skip
