"""`authoring catalog ACTION CATALOG`: look into a stimulus catalog (a folder with catalog.toml).

    list      one row per stimulus: id, layout, eye size, display aspect, fps, frames, duration, codec, provenance
    verify    decode every frame of each stimulus and check the checksums of its manifest
    add       put a lab's existing stereo movies in: layout told from the file, manifest with checksums

`list` shows an entry that cannot be read (a broken manifest, a missing media file) as a row with its
error and goes on; it exits 1 after listing if any entry is broken. A foreign movie (an entry without
a manifest) shows what catalog.toml says; fields it leaves out are probed from the file without
decoding (marked *) or, where the file cannot say, shown as ?. `--json` prints one JSON object.

`verify` prints OK, UNCHECKED (decoded, but no checksums to check: a foreign movie or a manifest
without [checksums]) or FAIL with the reason: the stream and first frame whose checksum differs, a
stream with fewer or more frames than listed (a truncated file), a missing manifest or media file.
It exits 1 naming the stimuli that failed. A long verify shows its progress on stderr.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from authoring.catalog import FIELDS, EntryRow, VerifyResult, layout_text, list_catalog, planned_frames, verify_entry
from authoring.catalog.add import ADD_DOC, AddOptions, add_movie
from authoring.catalog.listing import provenance_summary
from authoring.errors import CatalogError
from authoring.export.staging import sweep
from protocol.stimulus import (
    COLOR_MATRICES,
    EYES,
    LAYOUTS,
    ROW_PARITIES,
    aspect_label,
    parse_aspect_text,
    read_catalog,
)
from protocol.util.command_line import add_actions, add_command, add_json_option, aspect_option, print_result
from protocol.util.progress import Progress

_STATUS_WORDS = {"ok": "OK", "unchecked": "UNCHECKED", "fail": "FAIL"}
_HEADINGS = ("id", "layout", "eye size", "display aspect", "fps", "frames", "duration", "codec", "provenance")


def _stimuli(count: int) -> str:
    return f"{count} stimulus" if count == 1 else f"{count} stimuli"


def _mark(text: str | None, probed: bool) -> str:
    """A table cell: '?' for unknown, a trailing '*' for a value probed from the media."""
    if text is None:
        return "?"
    return text + "*" if probed else text


def _cells(row: EntryRow) -> tuple[str, ...]:
    probed = {name: row.source_of(name) == "probe" for name in FIELDS}
    size = None if row.eye_size is None else f"{row.eye_size[0]}x{row.eye_size[1]}"
    aspect = None if row.display_aspect is None else aspect_label(row.display_aspect).removeprefix("display aspect ")
    fps = None if row.frame_rate is None else f"{float(row.frame_rate):.5g}"
    frames = None if row.frame_count is None else str(row.frame_count)
    duration = None if row.duration_s is None else f"{row.duration_s:.2f} s"
    return (
        row.id,
        "?" if row.layout is None else layout_text(row.layout, row.swap_eyes),
        _mark(size, probed["eye_size"]),
        _mark(aspect, probed["display_aspect"]),
        _mark(fps, probed["frame_rate"]),
        _mark(frames, probed["frame_count"]),
        _mark(duration, probed["frame_rate"] or probed["frame_count"]),
        _mark(row.codec, probed["codec"]),
        provenance_summary(row.provenance) if row.kind == "manifest" else "foreign movie (no manifest)",
    )


def format_table(rows: Sequence[EntryRow]) -> list[str]:
    """The text lines of `catalog list`: a header, a line per row (errors in place), a legend if needed."""
    readable = [_cells(row) for row in rows if row.error is None]
    widths = [max(len(cells[i]) for cells in [_HEADINGS, *readable]) for i in range(len(_HEADINGS) - 1)]
    widths[0] = max([widths[0], *(len(row.id) for row in rows)])

    def join(cells: Sequence[str]) -> str:
        return "  ".join([*(c.ljust(w) for c, w in zip(cells, widths, strict=False)), cells[-1]]).rstrip()

    lines = [join(_HEADINGS)]
    for row in rows:
        lines.append(join(_cells(row)) if row.error is None else f"{row.id.ljust(widths[0])}  ERROR: {row.error}")
    if any(row.source_of(name) == "probe" for row in rows if row.error is None for name in FIELDS):
        lines.append("* probed from the media file (catalog.toml does not say)")
    if any(row.source_of(name) == "unknown" for row in rows if row.error is None for name in FIELDS):
        lines.append("? unknown: neither catalog.toml nor the media file says")
    return lines


def _list(args: argparse.Namespace) -> int:
    _, rows = list_catalog(args.catalog)
    broken = [row.id for row in rows if row.error is not None]
    if args.json:
        body: dict[str, Any] = {
            "catalog": str(args.catalog), "count": len(rows), "broken": broken, "stimuli": [row.to_json() for row in rows],
        }  # fmt: skip
        print_result(args, body)
    else:
        for line in format_table(rows):
            print(line)
        print(_stimuli(len(rows)) + (f", {len(broken)} cannot be read" if broken else ""))
    if broken:
        print(
            f"authoring catalog list: {len(broken)} of {len(rows)} entries cannot be read: {', '.join(broken)}",
            file=sys.stderr,
        )
        return 1
    return 0


def _result_line(result: VerifyResult, width: int) -> str:
    return f"{result.id.ljust(width)}  {_STATUS_WORDS[result.status].ljust(9)}  {result.message}"


def _verify(args: argparse.Namespace) -> int:
    folder: Path = args.catalog
    catalog = read_catalog(folder, check_files=False)
    ids = list(dict.fromkeys(args.ids)) if args.ids else list(catalog.ids)
    entries = [catalog.lookup(stimulus_id) for stimulus_id in ids]  # an unknown id fails here, before decoding
    index = {entry.id: i for i, entry in enumerate(catalog.entries)}
    width = max((len(i) for i in ids), default=0)
    results = []
    for entry in entries:
        with Progress(planned_frames(folder, index[entry.id], entry), f"verify {entry.id}") as progress:
            result = verify_entry(folder, index[entry.id], entry, on_frame=progress.update)
        if not args.json:
            print(_result_line(result, width), flush=True)
        results.append(result)
    failed = [r.id for r in results if r.status == "fail"]
    counts = {status: sum(1 for r in results if r.status == status) for status in _STATUS_WORDS}
    summary = f"verified {_stimuli(len(results))}: {counts['ok']} OK, {counts['unchecked']} without checksums, {counts['fail']} failed"
    body = {
        "catalog": str(folder), "counts": counts, "failed": failed,
        "stimuli": [{"id": r.id, "status": r.status, "message": r.message} for r in results],
    }  # fmt: skip
    print_result(args, body, summary + (f" ({', '.join(failed)})" if failed else ""))
    if failed:
        print(
            f"authoring catalog verify: {len(failed)} of {len(results)} stimuli failed: {', '.join(failed)}",
            file=sys.stderr,
        )
        return 1
    return 0


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "catalog",
        help="list a stimulus catalog, verify its stimuli, add movies to it",
        description=__doc__,
        examples=[
            "authoring catalog list stimuli",
            "authoring catalog verify stimuli grasp-01",
            "authoring catalog add lab-movie.mkv --catalog stimuli --copy",
        ],
    )
    sub = add_actions(parser, dest="catalog_command")
    p = add_command(
        sub,
        "list",
        help="one row per stimulus (unreadable entries with their error)",
        description="List a catalog's stimuli: id, layout, eye size, fps, frames, duration, codec, provenance.",
        examples=["authoring catalog list stimuli", "authoring catalog list stimuli --json"],
    )
    p.add_argument("catalog", metavar="CATALOG", type=Path, help="catalog folder (holding catalog.toml)")
    add_json_option(p)
    p.set_defaults(action=_list)
    p = add_command(
        sub,
        "verify",
        help="decode every frame and check the manifest's checksums",
        description="Decode every frame of each stimulus and compare it with the checksums of its manifest.",
        examples=[
            "authoring catalog verify stimuli                     # every stimulus: media, manifests, frame checksums",
            "authoring catalog verify stimuli grasp-01 grasp-01-slow --json",
        ],
    )
    p.add_argument("catalog", metavar="CATALOG", type=Path, help="catalog folder (holding catalog.toml)")
    p.add_argument("ids", metavar="ID", nargs="*", help="stimuli to verify (default: all, in catalog order)")
    add_json_option(p)
    p.set_defaults(action=_verify)
    p = add_command(
        sub,
        "add",
        help="put existing stereo movies into the catalog (layout told from the file, checksums written)",
        description=(ADD_DOC or "").split("\n\n", 1)[1],
        examples=[
            "authoring catalog add grasp-sbs.mkv --catalog stimuli",
            "authoring catalog add pal.avi --catalog stimuli --layout row-interleaved --left-rows odd --aspect 4:3",
            "authoring catalog add left.mkv --right right.mkv --catalog stimuli --id grasp-02 --copy",
        ],
    )
    p.add_argument(
        "movies", metavar="MOVIE", nargs="+", type=Path, help="movie file(s) (or the left eye's, with --right)"
    )
    p.add_argument("--catalog", required=True, type=Path, metavar="DIR", help="catalog folder (created if missing)")
    p.add_argument("--id", metavar="ID", help="the stimulus id (one movie only; default: from the file name)")
    p.add_argument("--layout", choices=LAYOUTS, help="the layout, when the file does not say it")
    p.add_argument(
        "--right", type=Path, metavar="PATH", help="the right eye's file (separate) or folder (image-folders)"
    )
    p.add_argument("--left-rows", choices=ROW_PARITIES, default="even", help="row-interleaved: the left eye's rows")
    p.add_argument("--first-eye", choices=EYES, default="left", help="frame-sequential: the first eye")
    p.add_argument("--swap-eyes", action="store_true", help="the file's eyes are stored the other way round")
    p.add_argument(
        "--aspect",
        type=aspect_option(parse_aspect_text),
        metavar="W:H",
        help="each eye's shown aspect (e.g. 16:9), whatever the file says",
    )
    p.add_argument("--color-matrix", choices=COLOR_MATRICES, help="the YUV matrix, whatever the file says")
    p.add_argument("--range", choices=("tv", "pc"), help="YUV range: tv (limited, 16-235) or pc (full)")
    media = p.add_mutually_exclusive_group()
    media.add_argument("--copy", action="store_true", help="copy the media into the catalog (default: reference them)")
    media.add_argument("--link", action="store_true", help="symlink the media into the catalog")
    p.add_argument("--overwrite", action="store_true", help="replace a stimulus of that id")
    add_json_option(p)
    p.set_defaults(action=_add)


def _add(args: argparse.Namespace) -> int:
    if args.id is not None and len(args.movies) > 1:
        raise CatalogError(f"--id {args.id!r} with {len(args.movies)} movies: give each its own run, or leave --id out")
    if args.right is not None and len(args.movies) > 1:
        raise CatalogError("--right goes with one (left-eye) movie")
    if (removed := sweep(args.catalog)) is not None:
        print(removed, file=sys.stderr)
    lines: list[str] = []
    rows: list[dict[str, Any]] = []
    for movie in args.movies:
        options = AddOptions(
            stimulus_id=args.id, layout=args.layout, right=args.right, left_rows=args.left_rows,
            first_eye=args.first_eye, swap_eyes=args.swap_eyes, display_aspect=args.aspect,
            color_matrix=args.color_matrix,
            color_range=None if args.range is None else ("limited" if args.range == "tv" else "full"),
            media="copy" if args.copy else "link" if args.link else "reference", overwrite=args.overwrite,
        )  # fmt: skip
        with Progress(None, f"add {movie.name}") as progress:

            def on_frame(done: int, total: int, progress: Progress = progress) -> None:
                progress.total = total
                progress.update(done - progress.done)

            added = add_movie(movie, args.catalog, options, on_frame=on_frame)
        m = added.manifest
        if added.replaced is not None:
            lines.append(added.replaced)
        lines.append(f"added {m.id}: {layout_text(m.layout, m.swap_eyes)}, {m.frame_count} frames per eye at {float(m.frame_rate):g} fps, "
              f"{m.eye_size[0]}x{m.eye_size[1]} per eye, {aspect_label(m.display_aspect)}, {m.codec}, {m.color_matrix} {m.color_range} range "
              f"-> {added.manifest_path}")  # fmt: skip
        notes = list(added.notes or ("layout as given on the command line",))
        lines.extend(f"  {note}" for note in notes)
        rows.append({"id": m.id, "manifest": str(added.manifest_path), "notes": notes, "replaced": added.replaced})
    print_result(args, {"catalog": str(args.catalog), "added": rows}, lines)
    return 0
