"""The service's own refusal: it cannot start or serve as configured.

    PresenterError (presenter.errors)
    └── ServiceError   an endpoint that cannot be bound, a log folder that cannot be written,
                       a clock or output the configuration cannot have

Command refusals are not exceptions of this kind: they are error replies (see `presenter.service.wire`).
"""

from __future__ import annotations

from presenter.errors import PresenterError

__all__ = ["ServiceError"]


class ServiceError(PresenterError):
    """The service cannot start or keep serving as configured; the message names what and why."""
