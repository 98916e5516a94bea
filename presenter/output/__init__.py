"""Where composed frames go. `offscreen`: an EGL context with no display and readback of every buffer.

Windows (glfw: preview, fullscreen, dual, spanning, quad-buffer) are the real-time service's.
"""

from presenter.output.offscreen import APT_HINT, OffscreenOutput, create_offscreen_context

__all__ = ["APT_HINT", "OffscreenOutput", "create_offscreen_context"]
