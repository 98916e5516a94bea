"""The stereo renderer's GL plumbing (`authoring.render.gl`): the offscreen context, with an error that
says what is missing; its shader sources; uniforms set where a variant compiled them in; framebuffer 0
bound around the renderer's own; and the pixel boxes in GL's convention."""

from __future__ import annotations

from importlib import resources
from typing import Any, cast

import moderngl

from authoring.errors import RenderError

__all__ = [
    "GL_FRAMEBUFFER_SRGB",
    "GL_SRGB8",
    "GL_SRGB8_ALPHA8",
    "bind_default_framebuffer",
    "create_context",
    "gl_rect",
    "set_uniform",
    "shader_source",
    "uniform",
]

GL_SRGB8 = 0x8C41
GL_SRGB8_ALPHA8 = 0x8C43
GL_FRAMEBUFFER_SRGB = 0x8DB9
_APT = "apt-get install -y --no-install-recommends libegl1 libgl1 libgl1-mesa-dri"


def create_context() -> moderngl.Context:
    """A standalone EGL context (no display needed), or `RenderError` saying what is missing."""
    try:
        return moderngl.create_standalone_context(backend="egl", require=330)  # type: ignore[arg-type]  # stubs say dict
    except Exception as exc:  # noqa: BLE001 - glcontext raises plain Exceptions whose text names the missing piece
        text = str(exc)
        if "libGL" in text or "libEGL" in text:
            why = f"the OpenGL/EGL libraries are missing ({text}); install them: {_APT}"
        elif "eglInitialize" in text or "0x3001" in text:
            why = f"no Mesa driver answers EGL ({text}); install it: {_APT}"
        else:
            why = f"{text}; offscreen rendering needs EGL and OpenGL 3.3 ({_APT})"
        raise RenderError(f"render: cannot create an offscreen OpenGL context: {why}") from exc


def shader_source(name: str) -> str:
    """The GLSL source `name` of authoring/render/shaders."""
    return resources.files("authoring.render.shaders").joinpath(name).read_text(encoding="utf-8")


def uniform(program: moderngl.Program, name: str) -> moderngl.Uniform:
    """A uniform of `program` (moderngl types a member as any of uniform, block, attribute, varying)."""
    return cast(moderngl.Uniform, program[name])


def set_uniform(program: moderngl.Program, name: str, value: Any) -> None:
    """Set a uniform the program uses (a variant may have compiled it out)."""
    if name in program:
        uniform(program, name).value = value


def bind_default_framebuffer(ctx: moderngl.Context) -> None:
    """Bind framebuffer 0. moderngl binds the framebuffer bound before again after making one: were that
    one deleted since (a renderer's released), making a framebuffer would raise GL_INVALID_OPERATION."""
    ctx.detect_framebuffer(0).use()


def gl_rect(origin: tuple[int, int], height: int, box: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
    """A pixel box (u0, v0, u1, v1) with v down in an eye's region -> GL's (x, y, width, height), y up."""
    u0, v0, u1, v1 = box
    return (origin[0] + u0, origin[1] + height - v1, u1 - u0, v1 - v0)
