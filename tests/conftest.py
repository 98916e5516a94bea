"""Shared test fixtures: one standalone EGL context for the session, hypothesis profile.

GL tests take the `gl_ctx` fixture (and carry the `gl` marker); where no EGL context can be made the
fixture skips them with the reason. Tests with the `window` marker skip where no X display is set.
Under `CI=true` both fail instead, with the same reason: a CI machine that lacks EGL or Xvfb must not
pass a run in which the GL and window tests never ran. Every GL test starts and ends with
`ctx.error == "GL_NO_ERROR"`.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

import pytest
from hypothesis import HealthCheck, settings

from tests.facilities import NO_DISPLAY, skip_or_fail

settings.register_profile(
    "mirrorstim",
    derandomize=True,  # seeded: the same cases on every run and machine
    deadline=None,  # tests never assert wall-clock times
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "mirrorstim"))

_gl_state: dict[str, Any] = {}


def pytest_runtest_setup(item: pytest.Item) -> None:
    if item.get_closest_marker("window") is not None and not os.environ.get("DISPLAY"):
        skip_or_fail(NO_DISPLAY)


def _egl_context() -> Any:
    if "ctx" in _gl_state:
        return _gl_state["ctx"]
    if "reason" in _gl_state:
        skip_or_fail(_gl_state["reason"])
    try:
        import moderngl

        ctx = moderngl.create_standalone_context(backend="egl", require=330)
    except Exception as exc:  # noqa: BLE001 - any failure to make a context means "skip GL tests"
        _gl_state["reason"] = f"no EGL OpenGL context: {exc}"
        skip_or_fail(_gl_state["reason"])
    _gl_state["ctx"] = ctx
    return ctx


@pytest.fixture
def gl_ctx(request: pytest.FixtureRequest) -> Iterator[Any]:
    """The session's shared EGL context; checks that the test leaves no GL error behind."""
    if request.node.get_closest_marker("gl") is None:
        raise RuntimeError(f"{request.node.nodeid} uses gl_ctx but is not marked @pytest.mark.gl")
    ctx = _egl_context()
    assert ctx.error == "GL_NO_ERROR", "a previous test left a GL error"
    yield ctx
    assert ctx.error == "GL_NO_ERROR", f"{request.node.nodeid} left a GL error"
    if ctx.fbo is not None and type(ctx.fbo.mglo).__name__ == "InvalidObject":
        # moderngl re-binds the framebuffer it last bound after its next clear or read: once that one is
        # released, every later test's draw on this context would fail with GL_INVALID_OPERATION
        ctx.detect_framebuffer(0).use()
        raise AssertionError(f"{request.node.nodeid} released the bound framebuffer: bind another one first")


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    ctx = _gl_state.pop("ctx", None)
    if ctx is not None:
        ctx.release()
