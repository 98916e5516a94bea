"""A finished catalog rescan, taken up by the service loop: what changed is logged and published as
`catalog.rescanned`; which served stimuli this display cannot show at their rate; and the allowed
controllers' keys, read again as a rescan starts (a `rescan` command or SIGHUP).

    reload_keys(transport.reload_keys, notice)   # before the rescan starts: a removed key loses access
    catalog = take_up_rescan(result, catalog, core=core, publisher=publisher, notice=notice, now=clock.now)
    for text in rate_warnings(core, catalog.items()):
        notice("warning", text)

The new catalog replaces the served one (cheap: the reading was done elsewhere); a failed rescan keeps
the previous catalog and says why. A loaded stimulus that changed or left the catalog keeps its
loaded frames until it is unloaded, and is named in a warning. The event's id lists are split over as
many `catalog.rescanned` events as the message size takes (`CatalogChanges.parts`), never dropped.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from presenter.core import CoreError, PresenterCore
from presenter.service import wire
from presenter.service.errors import ServiceError
from presenter.service.publisher import Publisher
from presenter.service.stimuli import CatalogChanges, ServedCatalog, ServedStimulus
from protocol import wire as msg
from protocol.wire import MAX_LIST_ITEMS, MAX_MESSAGE_BYTES

__all__ = ["RESCANNED_IDS_BYTES", "rate_warnings", "reload_keys", "take_up_rescan"]

RESCANNED_IDS_BYTES = MAX_MESSAGE_BYTES - 1024  # of ids in one `catalog.rescanned` (the rest: its other fields)

Notice = Callable[[msg.LogLevel, str], None]


def take_up_rescan(
    result: ServedCatalog | Exception, catalog: ServedCatalog, *, core: PresenterCore, publisher: Publisher,
    notice: Notice, now: Callable[[], float],
) -> ServedCatalog:  # fmt: skip
    """The catalog served from now on (`result`, or `catalog` where the rescan failed); what changed
    is noticed and published (see the module docstring)."""
    if isinstance(result, Exception):
        text = f"rescan of the catalog '{catalog.folder}' failed; the previous catalog stays: {result}"
        notice("error", text)
        error = wire.error_info(msg.ErrorCode.INTERNAL, text).message
        publisher.send(msg.CatalogRescanned(seq=publisher.next_seq("catalog.rescanned"), t=now(),
                                            ok=False, stimuli=len(catalog.ids), error=error))  # fmt: skip
        return catalog
    changes = CatalogChanges.between(catalog, result)
    notice("info", f"catalog '{result.folder}' read again: {len(result.ids)} stimuli; {changes.summary()}")
    for broken in result.broken:
        if broken.stimulus_id in changes.added or broken.stimulus_id in changes.changed:
            notice("warning", f"catalog: stimulus {broken.stimulus_id!r} cannot be served: {broken.error}")
    for stimulus_id in (*changes.changed, *changes.removed):
        if core.is_resident(stimulus_id):
            what = "changed" if stimulus_id in changes.changed else "left the catalog"
            notice("warning", f"catalog: loaded stimulus {stimulus_id!r} {what}; its loaded frames are "
                              "the old ones until it is unloaded (or loaded again)")  # fmt: skip
    fresh = set(changes.added) | set(changes.changed)
    for text in rate_warnings(core, (item for item in result.items() if item.stimulus_id in fresh)):
        notice("warning", text)
    parts = changes.parts(RESCANNED_IDS_BYTES, MAX_LIST_ITEMS)
    if len(parts) > 1:
        notice("info", f"catalog.rescanned: its ids are sent in {len(parts)} events (one event holds "
                       f"at most {MAX_MESSAGE_BYTES} bytes)")  # fmt: skip
    for part in parts:
        publisher.send(msg.CatalogRescanned(
            seq=publisher.next_seq("catalog.rescanned"), t=now(), ok=True, stimuli=len(result.ids),
            added=part.added, removed=part.removed, changed=part.changed, broken=part.broken,
        ))  # fmt: skip
    return result


def rate_warnings(core: PresenterCore, items: Iterable[ServedStimulus], limit: int = 20) -> list[str]:
    """The warnings for the stimuli this display cannot show at their rate (or shows at another
    speed): at most `limit`, then one line counting the rest."""
    problems = []
    for item in items:
        try:
            rate = core.frame_rate(item.stimulus_id, item.fps)
        except CoreError as exc:
            problems.append(f"catalog: {exc} (it will not arm on this display)")
        else:
            if rate.warning is not None:
                problems.append(f"catalog: {rate.warning}")
    texts = problems[:limit]
    if len(problems) > limit:
        texts.append(f"catalog: {len(problems) - limit} more stimuli whose rate does not fit the display")
    return texts


def reload_keys(read: Callable[[], str | None], notice: Notice) -> None:
    """The allowed controllers' keys read again (`read`: `Transport.reload_keys`): what changed is an
    info notice; a folder that cannot be read is an error notice, and the keys read before stay."""
    try:
        line = read()
    except ServiceError as exc:
        notice("error", str(exc))
        return
    if line is not None:
        notice("info", line)
