"""What the session log's files hold (`presenter.service.eventlog` writes them): their columns, their
JSON sidecars, and each trial's rows, formatted as bytes (pure: no file is touched here).

    <session>_events.tsv    one row per trial (`EVENT_COLUMNS`: onset duration trial_type stim_file
                            trial_id missed_refreshes, then extras); `trial_row`
    <session>_events.json   the BIDS sidecar (`sidecar_text`): what each column means, the session's
                            time origin, and `log_faults`: a line for every delay or loss of its rows
    <session>_flips.tsv     every flip of every trial (`FLIP_COLUMNS`); `flip_rows`
    <session>_flips.json    its sidecar
    <session>_clock.tsv     the clock offsets the session knows (`CLOCK_COLUMNS`, a `ClockOffset`
                            each): a controller's estimate sent with `time`, and the LSL clock's
                            (serve --lsl), so its times can be aligned; `clock_row`

`onset` is seconds from the session's time origin (`t_origin`, presenter clock, in the sidecar) to
the trial's first flip; `t_onset` etc. are the raw presenter-clock times. A trial stopped before its
onset has `onset` at its target time, `duration` 0 and `onset_vsync` n/a. Text cells are escaped
(`presenter.service.tsv`): ids and messages can neither break rows or columns nor reach a
spreadsheet as formulas.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Literal

from presenter.core import TrialEnd, TrialLog
from presenter.service.tsv import cell

__all__ = [
    "CLOCK_COLUMNS",
    "EVENT_COLUMNS",
    "FLIP_COLUMNS",
    "ClockOffset",
    "amount",
    "clock_row",
    "flip_rows",
    "header",
    "sidecar_text",
    "trial_row",
]

EVENT_COLUMNS: dict[str, str] = {
    "onset": "seconds from the session's time origin (t_origin_s) to the trial's first flip",
    "duration": "seconds from the first flip to the first flip without the trial's frames",
    "trial_type": "the stimulus id",
    "stim_file": "the stimulus media file(s), relative to the catalog folder",
    "trial_id": "the controller's trial id (as text cells are: tab, line breaks, backslash and control or format "
    "characters as backslash escapes, and a cell starting with = + - @ or ' has a ' put before it)",
    "missed_refreshes": "display refreshes missed during the trial",
    "t_onset": "presenter clock (s) of the first flip",
    "t_receipt": "presenter clock (s) when the play command was read",
    "t_target": "presenter clock (s) the onset was scheduled for",
    "target_vsync": "vsync the onset was scheduled for",
    "onset_vsync": "vsync of the first flip",
    "end_vsync": "first vsync without the trial's frames",
    "frames_shown": "stimulus frames that reached the screen (all loops)",
    "start_frame": "first stimulus frame played (0-based)",
    "end_frame": "last stimulus frame played (inclusive)",
    "loops": "times the frames were played",
    "reason": "completed, or stopped (stop, blank or shutdown)",
    "controller": "who armed the trial: its hello name (its connection when it gave none; n/a: the presenter)",
    "start": "now (play without at: the first vsync after it was read) or at (play at a presenter time)",
    "at": "presenter clock (s) the controller asked the onset for (n/a when started now)",
    "fixation_dims": "times the fixation spot went dimmed during the trial (the flips' dimmed column)",
}


FLIP_COLUMNS: dict[str, str] = {
    "trial_id": "the controller's trial id (escaped as in events.tsv)",
    "position": "the frame's place in the played sequence, across loops (0: the trial's first frame)",
    "frame": "the stimulus frame on screen (0-based; both eyes show the same frame)",
    "loop": "0-based loop of the played frames",
    "vsync": "the display refresh this flip landed on",
    "planned_vsync": "the refresh the schedule had this image for (later: the flip was late)",
    "t_flip": "presenter clock (s) of the flip",
    "onset": "seconds from the session's time origin (t_origin_s in events.json) to the flip",
    "interval": "seconds since the trial's previous flip (n/a for its first)",
    "missed": "refreshes missed before this flip (for the first: since the refresh the onset was scheduled for)",
    "photodiode": "1 when the photodiode patch was lit on this flip, else 0",
    "dimmed": "1 when the fixation spot was shown dimmed on this flip, else 0",
}

CLOCK_COLUMNS: dict[str, str] = {
    "t_presenter": "presenter clock (s) when the offset was received (or measured)",
    "onset": "seconds from the session's time origin (t_origin_s in events.json)",
    "source": "controller (an estimate a controller sent with `time`) or lsl (the LSL clock, serve --lsl)",
    "controller": "the controller's hello name (its connection when it gave none; n/a for lsl)",
    "offset": "seconds to add to a presenter time to get the other clock's (controller or LSL), as measured",
    "uncertainty": "seconds the offset may be off by (half the best round trip; n/a when not given)",
}


@dataclass(frozen=True, slots=True, kw_only=True)
class ClockOffset:
    """Another clock against the presenter's: `t_other = t_presenter + offset_s` (a row of clock.tsv).

    A controller's own estimate is presenter minus controller (`t_presenter = t_local + offset`, as
    PROTOCOL.md's clock synchronisation has it): the log stores it negated, so every row reads the same way."""

    t_presenter: float
    source: Literal["controller", "lsl"]
    offset_s: float
    uncertainty_s: float | None = None
    controller: str = ""


def amount(size: int) -> str:
    """A byte count for messages: '64 MiB' or '512 bytes'."""
    return f"{size >> 20} MiB" if size >= 1 << 20 else f"{size} bytes"


def header(columns: tuple[str, ...] | dict[str, str]) -> bytes:
    """A TSV file's first line."""
    return ("\t".join(columns) + "\n").encode("utf-8")


def sidecar_text(columns: dict[str, str], extra: dict[str, object], faults: list[str]) -> str:
    """A TSV file's JSON sidecar: each column's description, `extra` entries, and the faults if any."""
    description: dict[str, object] = {name: {"Description": text} for name, text in columns.items()}
    description.update(extra)
    if faults:
        description["log_faults"] = {
            "Description": "what went wrong with writing this session's rows (delays, losses, a deleted folder)",
            "Value": faults,
        }
    return json.dumps(description, indent=2) + "\n"


def trial_row(end: TrialEnd, stim_file: str, t_origin: float) -> bytes:
    """The trial's events.tsv row (`EVENT_COLUMNS`)."""
    trial = end.log
    t_onset = trial.t_onset if trial.t_onset is not None else trial.t_target
    dims = [flip.dimmed for flip in trial.flips]
    values = (
        t_onset - t_origin,
        trial.duration_s,
        trial.stimulus_id,
        stim_file,
        trial.trial_id,
        trial.missed_refreshes,
        trial.t_onset,
        trial.t_received,
        trial.t_target,
        trial.target_vsync,
        trial.onset_vsync,
        trial.end_vsync,
        trial.frames_shown,
        trial.start_frame,
        trial.end_frame,
        trial.loops,
        trial.reason,
        trial.controller or "n/a",
        "now" if trial.at is None else "at",
        trial.at,
        sum(1 for before, now in zip((False, *dims), dims, strict=False) if now and not before),
    )
    return ("\t".join(cell(value) for value in values) + "\n").encode("utf-8")


def flip_rows(trial: TrialLog, t_origin: float) -> tuple[bytes, int]:
    """The trial's flips.tsv rows (`FLIP_COLUMNS`), one per flip, as one chunk, and how many."""
    trial_id = cell(trial.trial_id)
    rows = []
    previous_vsync, previous_t = trial.target_vsync - 1, None
    for flip in trial.flips:
        interval = "n/a" if previous_t is None else cell(flip.t_flip - previous_t)
        rows.append(
            f"{trial_id}\t{flip.position}\t{flip.frame}\t{flip.loop}\t{flip.vsync}\t{flip.planned_vsync}\t"
            f"{cell(flip.t_flip)}\t{cell(flip.t_flip - t_origin)}\t{interval}\t"
            f"{max(0, flip.vsync - previous_vsync - 1)}\t{int(flip.photodiode)}\t{int(flip.dimmed)}\n"
        )
        previous_vsync, previous_t = flip.vsync, flip.t_flip
    return "".join(rows).encode("utf-8"), len(rows)


def clock_row(offset: ClockOffset, t_origin: float) -> bytes:
    """The offset's clock.tsv row (`CLOCK_COLUMNS`)."""
    values = (offset.t_presenter, offset.t_presenter - t_origin, offset.source, offset.controller or "n/a",
              offset.offset_s, "n/a" if offset.uncertainty_s is None else offset.uncertainty_s)  # fmt: skip
    return ("\t".join(cell(value) for value in values) + "\n").encode("utf-8")
