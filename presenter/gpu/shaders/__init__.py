"""GLSL sources of the compositor, one file per stage; `source(name, defines)` reads one."""

from __future__ import annotations

from importlib import resources

__all__ = ["source"]


def source(name: str, defines: tuple[str, ...] = ()) -> str:
    """The text of `<name>.glsl`, with `#define NAME` lines inserted after its `#version` line."""
    text = resources.files(__name__).joinpath(f"{name}.glsl").read_text(encoding="utf-8")
    if not defines:
        return text
    version, _, rest = text.partition("\n")
    return "\n".join([version, *(f"#define {name}" for name in defines), rest])
