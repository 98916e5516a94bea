"""`presenter inspect`: layout, frames, fps, sizes, codec and GPU bytes, as a table or JSON."""

from __future__ import annotations

import json
import subprocess
import sys

from tests.presenter.media.conftest import Written


def inspect(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "presenter", "inspect", *args], capture_output=True, text=True, check=False, timeout=60
    )


def test_table(written: Written) -> None:
    done = inspect(str(written.manifest("row-interleaved")))
    assert done.returncode == 0, done.stderr
    lines = dict(line.split(None, 1) for line in done.stdout.splitlines() if not line.startswith(("eye", "on", "GPU")))
    assert lines["layout"] == "row-interleaved"
    assert lines["frames"] == "5 per eye, 25 fps, 0.2 s"
    assert "eye size    160x120, display aspect 4:3 (1.333)" in done.stdout
    assert "codec       mjpeg, yuvj420p" in done.stdout
    # 4:2:0 rows of both eyes interleaved: each eye keeps the shared chroma at its own height (4:2:2)
    assert "on the GPU  Y/U/V R8 planes, 4:2:2, bt601 full range" in done.stdout
    assert "GPU bytes   0.4 MB (384000 bytes; 2 per eye pixel; 1 texture array(s) per eye)" in done.stdout


def test_json_for_a_foreign_movie_with_a_layout(written: Written) -> None:
    done = inspect(str(written.folder / "foreign.mkv"), "--layout", "top-bottom", "--json")
    assert done.returncode == 0, done.stderr
    facts = json.loads(done.stdout)
    assert facts["layout"] == "top-bottom" and facts["frames"] == 5 and facts["fps"] == 25.0
    assert facts["eye_size"] == [160, 120] and facts["display_aspect"] == round(4 / 3, 6)
    assert facts["gpu_bytes"] == 2 * 5 * 160 * 120 * 3 // 2
    assert facts["gpu_bytes_per_eye_pixel"] == 1.5
    assert facts["checksums"] is False


def test_image_folders_are_rgb_at_4_bytes_a_texel(written: Written) -> None:
    facts = json.loads(inspect(str(written.manifest("image-folders")), "--json").stdout)
    assert facts["gpu_planes"] == "RGB8 (stored as RGBA8)" and facts["gpu_bytes_per_eye_pixel"] == 4.0


def test_missing_file_is_one_line(written: Written) -> None:
    done = inspect(str(written.folder / "nothing.mkv"), "--layout", "side-by-side")
    assert done.returncode == 1
    assert done.stderr.strip().startswith("presenter inspect: stimulus 'nothing'")
    assert "file not found" in done.stderr and len(done.stderr.strip().splitlines()) == 1
