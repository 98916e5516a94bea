"""mirrorstim protocol: the contract between presenter, authoring and experiment controllers.

This front door holds what a controller uses:

    from protocol import PresenterClient, StimulusLoaded, TrialEnd

the client (`PresenterClient`, `ClientKeys`, `ClockSync`), the wire messages (the commands such as
`Load`, `Arm`, `Play`, their results, the events, the envelopes; reference: `protocol/PROTOCOL.md`),
the exception tree (`ProtocolError` and below, `ErrorCode`) and the stimulus format's essentials
(`Eye`, `LayoutKind`, `RowParity`, `Manifest`, `read_manifest`). Its subpackages, each with its own
front door: `protocol.wire` (messages and codec), `protocol.client`, `protocol.stimulus` (the manifest,
catalog and checksum formats), `protocol.testpattern` (the test-pattern stimulus) and `protocol.schema`
(the records and field specs beneath them all). No GL, no windows, no video decoding.

The front door imports a name when it is first used (`protocol.util.lazy_exports`), so importing
`protocol` or `protocol.wire` loads neither PyAV, numpy nor ZeroMQ: a controller that only builds
and decodes messages pays for none of them.
"""

from __future__ import annotations

import typing

from protocol.util.lazy_exports import lazy_exports as _lazy_exports  # not an export of the package

if typing.TYPE_CHECKING:
    from protocol.client import DEFAULT_COMMANDS, DEFAULT_EVENTS, ClientKeys, ClockSync, PresenterClient, SeqGap
    from protocol.errors import (
        ClientError,
        CommandError,
        DecodeError,
        ErrorCode,
        ProtocolError,
        RequestTimeoutError,
        StimulusFormatError,
        TagError,
        ValidationError,
    )
    from protocol.stimulus import EYES, LAYOUTS, ROW_PARITIES, Eye, LayoutKind, Manifest, RowParity, read_manifest
    from protocol.stimulus.catalog import UnknownStimulusError
    from protocol.stimulus.checksum import ChecksumMismatchError
    from protocol.wire import (
        COMMANDS,
        EVENTS,
        PROTOCOL_VERSION,
        TOPICS,
        Arm,
        ArmResult,
        Blank,
        BlankResult,
        CatalogRescanned,
        CatalogResult,
        Command,
        EndReason,
        ErrorInfo,
        ErrorReply,
        Event,
        Fixation,
        FixationState,
        FrameMissed,
        FrameShown,
        Hello,
        HelloResult,
        ListCatalog,
        ListedStimulus,
        Load,
        LoadResult,
        LogEvent,
        LogLevel,
        OkReply,
        OnEnd,
        Play,
        PlayResult,
        PresenterState,
        Reply,
        Request,
        RequestId,
        Rescan,
        RescanResult,
        Result,
        Shutdown,
        ShutdownResult,
        Status,
        StatusResult,
        StimulusLoaded,
        Stop,
        StopResult,
        Time,
        TimeResult,
        TrialEnd,
        TrialId,
        TrialOnset,
        Unload,
        UnloadResult,
    )

__all__ = [
    "Arm",
    "ArmResult",
    "Blank",
    "BlankResult",
    "COMMANDS",
    "CatalogRescanned",
    "CatalogResult",
    "ChecksumMismatchError",
    "ClientError",
    "ClientKeys",
    "ClockSync",
    "Command",
    "CommandError",
    "DEFAULT_COMMANDS",
    "DEFAULT_EVENTS",
    "DecodeError",
    "EVENTS",
    "EYES",
    "EndReason",
    "ErrorCode",
    "ErrorInfo",
    "ErrorReply",
    "Event",
    "Eye",
    "Fixation",
    "FixationState",
    "FrameMissed",
    "FrameShown",
    "Hello",
    "HelloResult",
    "LAYOUTS",
    "LayoutKind",
    "ListCatalog",
    "ListedStimulus",
    "Load",
    "LoadResult",
    "LogEvent",
    "LogLevel",
    "Manifest",
    "OkReply",
    "OnEnd",
    "PROTOCOL_VERSION",
    "Play",
    "PlayResult",
    "PresenterClient",
    "PresenterState",
    "ProtocolError",
    "ROW_PARITIES",
    "Reply",
    "Request",
    "RequestId",
    "RequestTimeoutError",
    "Rescan",
    "RescanResult",
    "Result",
    "RowParity",
    "SeqGap",
    "Shutdown",
    "ShutdownResult",
    "Status",
    "StatusResult",
    "StimulusFormatError",
    "StimulusLoaded",
    "Stop",
    "StopResult",
    "TOPICS",
    "TagError",
    "Time",
    "TimeResult",
    "TrialEnd",
    "TrialId",
    "TrialOnset",
    "UnknownStimulusError",
    "Unload",
    "UnloadResult",
    "ValidationError",
    "read_manifest",
]

# What each name is imported from when first used (the same as the imports above).
# fmt: off
_EXPORTS: dict[str, tuple[str, ...]] = {
    "protocol.client": ("DEFAULT_COMMANDS", "DEFAULT_EVENTS", "ClientKeys", "ClockSync", "PresenterClient", "SeqGap"),
    "protocol.errors": (
        "ClientError", "CommandError", "DecodeError", "ErrorCode", "ProtocolError", "RequestTimeoutError",
        "StimulusFormatError", "TagError", "ValidationError",
    ),
    "protocol.stimulus": (
        "EYES", "LAYOUTS", "ROW_PARITIES", "Eye", "LayoutKind", "Manifest", "RowParity", "read_manifest",
    ),
    "protocol.stimulus.catalog": ("UnknownStimulusError",),
    "protocol.stimulus.checksum": ("ChecksumMismatchError",),
    "protocol.wire": (
        "COMMANDS", "EVENTS", "PROTOCOL_VERSION", "TOPICS", "Arm", "ArmResult", "Blank", "BlankResult",
        "CatalogRescanned", "CatalogResult", "Command", "EndReason", "ErrorInfo", "ErrorReply", "Event", "Fixation",
        "FixationState", "FrameMissed", "FrameShown", "Hello", "HelloResult", "ListCatalog", "ListedStimulus", "Load",
        "LoadResult", "LogEvent", "LogLevel", "OkReply", "OnEnd", "Play", "PlayResult", "PresenterState", "Reply",
        "Request", "RequestId", "Rescan", "RescanResult", "Result", "Shutdown", "ShutdownResult", "Status",
        "StatusResult", "StimulusLoaded", "Stop", "StopResult", "Time", "TimeResult", "TrialEnd", "TrialId",
        "TrialOnset", "Unload", "UnloadResult",
    ),
}
# fmt: on
__getattr__, __dir__ = _lazy_exports(globals(), _EXPORTS)
