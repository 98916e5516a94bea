"""`authoring testpattern` writes the tagged stimulus into a catalog that reads back frame by frame."""

from __future__ import annotations

from pathlib import Path

import av
import numpy as np
import pytest

from authoring.cli import main
from protocol.stimulus import read_catalog, read_entry_manifest
from protocol.testpattern import decode_tag


def test_writes_a_catalog_whose_every_frame_carries_its_tag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    catalog = tmp_path / "cat"
    argv = ["testpattern", "--catalog", str(catalog), "--id", "tp", "--frames-per-eye", "6", "--size", "320x240"]
    assert main([*argv, "--fps", "25", "--codec", "h264"]) == 0
    assert "wrote stimulus 'tp': 6 frames per eye at 25 fps, 320x240 per eye, h264" in capsys.readouterr().out
    entry = read_catalog(catalog).lookup("tp")
    manifest = read_entry_manifest(catalog, entry)
    assert (manifest.frame_count, manifest.eye_size, manifest.fps) == (6, (320, 240), 25.0)
    with av.open(str(catalog / "tp.mkv")) as container:
        titles = [stream.metadata.get("title") for stream in container.streams.video]
        assert titles == ["left", "right"]
        for stream in container.streams.video:
            tags = [decode_tag(np.ascontiguousarray(f.to_ndarray(format="rgb24"))) for f in container.decode(stream)]
            container.seek(0)
            assert [(t.eye, t.index) for t in tags] == [(stream.metadata["title"], i) for i in range(6)]


def test_refuses_zero_frames_and_an_existing_id(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    catalog = tmp_path / "cat"
    with pytest.raises(SystemExit, match="1"):
        main(["testpattern", "--catalog", str(catalog), "--frames-per-eye", "0"])
    assert "argument --frames-per-eye: '0': expected a whole number >= 1" in capsys.readouterr().err
    small = ["testpattern", "--catalog", str(catalog), "--frames-per-eye", "2", "--size", "160x120"]
    assert main(small) == 0
    assert main(small) == 1
    assert "overwrite" in capsys.readouterr().err
    assert main([*small, "--overwrite"]) == 0


def test_refuses_a_malformed_size(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["testpattern", "--catalog", "x", "--size", "big"])
    assert "size 'big': expected WIDTHxHEIGHT in pixels" in capsys.readouterr().err
