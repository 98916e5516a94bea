"""Front doors that import what they export on first use (PEP 562), so that importing a package costs
only the modules a caller touches.

    __getattr__, __dir__ = lazy_exports(globals(), {"protocol.wire": ("Load", "Play"), ...})

`protocol` and `protocol.stimulus` bind their names this way: a controller that needs only the wire
messages never loads PyAV, numpy or ZeroMQ, which the media reader, the checksums and the client
import. The package states the same names under `typing.TYPE_CHECKING` (what mypy and readers see)
and in `__all__`; tests/protocol/test_exported_members.py checks that the three lists agree.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping, MutableMapping

__all__ = ["lazy_exports"]


def lazy_exports(
    namespace: MutableMapping[str, object], sources: Mapping[str, Iterable[str]]
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The module `__getattr__` and `__dir__` of the package whose globals are `namespace`:
    `sources` maps each module to the names the package re-exports from it. A name is imported when
    first asked for and then bound in `namespace`, so later lookups are plain attribute reads."""
    module_of = {name: module for module, names in sources.items() for name in names}
    package = str(namespace["__name__"])

    def __getattr__(name: str) -> object:
        module = module_of.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(module_of))

    return __getattr__, __dir__
