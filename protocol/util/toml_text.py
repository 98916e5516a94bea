"""TOML text as this repository writes it (manifests, catalogs): tomli_w's output, short arrays on one line.

write_atomic(path, inline_short_arrays(tomli_w.dumps(data)))    # protocol.util.atomic_files
"""

from __future__ import annotations

import re

__all__ = ["inline_short_arrays"]

_SHORT_ARRAY_RE = re.compile(r"= \[\n((?:    [-0-9.]+,\n){1,4})\]")


def inline_short_arrays(text: str) -> str:
    """Put tomli_w's one-number-per-line arrays of up to four numbers on one line: [64, 48]."""

    def one_line(match: re.Match[str]) -> str:
        items = [item.strip().rstrip(",") for item in match.group(1).splitlines()]
        return "= [" + ", ".join(items) + "]"

    return _SHORT_ARRAY_RE.sub(one_line, text)
