"""Fixtures of the workbench tests: the synthetic take in a catalog, and an in-memory frame source."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from tests.authoring.workbench.synthetic import FRAMES, frames, write_take


class TakeFrames:
    """The synthetic take's grey frames (the tracking `GrayFrameSource` protocol), without decoding."""

    def __init__(self) -> None:
        self._gray = {
            eye: [cv2.cvtColor(f, cv2.COLOR_RGB2GRAY) for f in frames(i)] for i, eye in enumerate(("left", "right"))
        }

    @property
    def frame_range(self) -> tuple[int, int]:
        return 0, FRAMES - 1

    def gray(self, frame: int, eye: str) -> NDArray[np.uint8]:
        return self._gray[eye][frame]


@pytest.fixture(scope="session")
def take_frames() -> TakeFrames:
    return TakeFrames()


@pytest.fixture(scope="session")
def take(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with stimuli/ (the take as catalog stimulus 'take') and OBJECT.json; copy before changing."""
    folder = tmp_path_factory.mktemp("take")
    write_take(folder)
    return folder
