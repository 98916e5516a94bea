"""Prefaulting on llvmpipe: a texture array made just after `before_allocating` takes memory that is
already mapped, so making it costs (almost) no page faults; without it, one per page."""

from __future__ import annotations

import resource
from typing import Any

import pytest

from presenter.gpu.host_memory import Prefault
from presenter.service.memory import malloc_trim

SIZE = (1024, 1024, 8)  # an 8 MB R8 array: 2048 pages


def _faults_making_an_array(ctx: Any, prefault: Prefault | None) -> int:
    if malloc_trim is not None:
        malloc_trim(0)  # give freed heap memory back, so the array's memory is fresh
    nbytes = SIZE[0] * SIZE[1] * SIZE[2]
    if prefault is not None:
        prefault.before_allocating(nbytes)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    texture = ctx.texture_array(SIZE, 1)
    ctx.finish()
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
    texture.release()
    return faults


@pytest.mark.gl
def test_an_array_made_after_prefaulting_costs_almost_no_page_faults(gl_ctx: Any) -> None:
    prefault = Prefault.for_context(gl_ctx)
    if prefault is None:
        pytest.skip(f"no prefaulting here ({gl_ctx.info['GL_RENDERER']}, or not glibc on Linux >= 5.14)")
    pages = SIZE[0] * SIZE[1] * SIZE[2] // 4096
    assert _faults_making_an_array(gl_ctx, None) > pages // 2  # the driver clears fresh memory: a fault a page
    assert _faults_making_an_array(gl_ctx, prefault) < pages // 10


class _Context:
    def __init__(self, renderer: str) -> None:
        self.info = {"GL_RENDERER": renderer}


def test_only_software_renderers_prefault() -> None:
    assert Prefault.for_context(_Context("NVIDIA GeForce RTX 4090/PCIe/SSE2")) is None
    assert Prefault.for_context(_Context("")) is None
