"""Stage profiles: laps charge a thread's page faults and CPU to the stage that ran, and a profiled
preload fills the decoding threads' and the GL thread's stages."""

from __future__ import annotations

import mmap
import threading

import pytest

from presenter.gpu.preload import preload
from presenter.gpu.residency import Residency
from presenter.media import open_stimulus, spec_from_manifest
from presenter.media.stages import STAGES, StageClock, StageProfile
from tests.presenter.media.conftest import Written

PAGES = 512


def _touch_fresh_pages(pages: int) -> None:
    with mmap.mmap(-1, pages * mmap.PAGESIZE) as memory:  # anonymous, 4 KiB pages: one fault per page
        for page in range(pages):
            memory[page * mmap.PAGESIZE] = 1


def test_a_lap_charges_the_faults_since_the_last_one_to_its_stage() -> None:
    profile = StageProfile()
    clock = profile.clock()
    clock.lap("decode")
    _touch_fresh_pages(PAGES)
    clock.lap("allocate")
    clock.lap("upload")
    clock.close()
    totals = profile.totals()
    assert totals["allocate"].minor_faults >= PAGES
    assert totals["upload"].minor_faults < PAGES // 10
    assert totals["allocate"].wall_s > 0 and totals["allocate"].cpu_s > 0  # (CPU may pass wall by a clock tick)


def test_clocks_of_several_threads_add_up_and_an_unprofiled_clock_records_nothing() -> None:
    profile = StageProfile()

    def work() -> None:
        clock = profile.clock()
        _touch_fresh_pages(PAGES)
        clock.lap("decode")
        clock.close()

    threads = [threading.Thread(target=work) for _ in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert profile.totals()["decode"].minor_faults >= 2 * PAGES
    idle = StageClock(None)
    idle.lap("decode")
    idle.close()  # no profile to add to, and nothing measured


@pytest.mark.gl
def test_a_profiled_preload_times_every_stage_it_runs(gl_ctx: object, written: Written) -> None:
    residency = Residency(gl_ctx)
    profile = StageProfile()
    try:
        source = open_stimulus(spec_from_manifest(written.manifest("separate")), profile=profile)
        stimulus = preload(residency, source, profile=profile)
        assert stimulus.description.frame_count == written.frames
    finally:
        residency.release()
    totals = profile.totals()
    assert set(totals) == set(STAGES)
    for stage in ("decode", "checksum", "convert", "wait", "allocate", "upload"):
        assert totals[stage].wall_s > 0, stage
    assert totals["decode"].cpu_s > 0
