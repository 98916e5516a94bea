"""What killed and refused runs of `catalog add` and `render` leave, and what the next run says about it.

A run is killed for real (SIGKILL, in a child process, at a point the test chooses: halfway through
the frames, or right before `catalog.toml` is saved), never by a timer. A read-only catalog is a
read-only tmpfs (root can mount one; a refusal to mount goes through `skip_or_fail`), always unmounted."""

from __future__ import annotations

import errno
import shutil
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from authoring.cli import main
from authoring.export import write_stimulus
from authoring.export.staging import sweep
from protocol.command_line import file_system_refusal
from protocol.stimulus import read_catalog
from protocol.testpattern import iter_stereo_frames
from tests.facilities import tmpfs

W, H, N = 64, 48, 8

KILL_HALFWAY = """
import os, signal, sys
from pathlib import Path
from authoring.catalog.add import AddOptions, add_movie
def die(done, total):
    if done == total // 2:
        os.kill(os.getpid(), signal.SIGKILL)
add_movie(Path(sys.argv[1]), Path(sys.argv[2]), AddOptions(stimulus_id=sys.argv[3], media="copy"), on_frame=die)
"""

KILL_BEFORE_LISTING = """
import os, signal, sys
from pathlib import Path
import authoring.catalog.add as add
add.add_to_catalog = lambda *args: os.kill(os.getpid(), signal.SIGKILL)
add.add_movie(Path(sys.argv[1]), Path(sys.argv[2]), add.AddOptions(stimulus_id=sys.argv[3], media="copy"))
"""

KILL_WHILE_ENCODING = """
import os, signal, sys
from pathlib import Path
from authoring.export import write_stimulus
from authoring.export.staging import sweep
from protocol.testpattern import iter_stereo_frames
def frames():
    for index, (left, _) in enumerate(iter_stereo_frames(8, 64, 48)):
        if index == 4:
            os.kill(os.getpid(), signal.SIGKILL)
        yield left
write_stimulus(Path(sys.argv[1]), sys.argv[2], frames(), (f for _, f in iter_stereo_frames(8, 64, 48)), fps=50)
"""


def killed(script: str, *args: Path | str) -> None:
    """Run `script` in a child that kills itself (SIGKILL) where the script says."""
    child = subprocess.run([sys.executable, "-c", script, *map(str, args)], capture_output=True, text=True,
                           timeout=120, check=False)  # fmt: skip
    assert child.returncode == -signal.SIGKILL, child.stderr


def movie(folder: Path) -> Path:
    """A foreign test-pattern movie (no manifest) of N frames per eye."""
    left = (frame for frame, _ in iter_stereo_frames(N, W, H))
    right = (frame for _, frame in iter_stereo_frames(N, W, H))
    written = write_stimulus(folder, "pattern", left, right, fps=25, manifest=False)
    return written.media["file"]


def hidden(folder: Path) -> list[str]:
    return sorted(path.name for path in folder.iterdir() if path.name.startswith("."))


def add(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(["catalog", "add", *argv])
    out, err = capsys.readouterr()
    return status, out, err


def test_a_killed_catalog_add_leaves_a_copy_that_the_next_run_removes_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source, cat = movie(tmp_path / "src"), tmp_path / "cat"
    killed(KILL_HALFWAY, source, cat, "grasp")
    (leftover,) = hidden(cat)
    assert leftover.startswith(".pattern.mkv.") and leftover.endswith(".tmp")
    status, out, err = add(capsys, str(source), "--catalog", str(cat), "--id", "grasp", "--copy")
    assert status == 0, err
    (line,) = err.splitlines()
    assert line.startswith(f"removed 1 temporary file that killed runs left in '{cat}'") and leftover in line
    assert "gone" in line and hidden(cat) == [] and read_catalog(cat).ids == ("grasp",)


def test_a_catalog_add_killed_before_listing_its_entry_is_replaced_by_the_rerun_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source, cat = movie(tmp_path / "src"), tmp_path / "cat"
    killed(KILL_BEFORE_LISTING, source, cat, "grasp")
    assert (cat / "grasp.stim.toml").is_file() and not (cat / "catalog.toml").exists()
    status, out, err = add(capsys, str(source), "--catalog", str(cat), "--id", "grasp", "--copy")
    assert status == 0, err
    replaced = [line for line in out.splitlines() if line.startswith("replaced")]
    assert replaced == [f"replaced an entry that catalog '{cat}' does not list (grasp.stim.toml, pattern.mkv: a "
                        "catalog add killed before it listed it) with this run's"]  # fmt: skip
    assert read_catalog(cat).ids == ("grasp",) and hidden(cat) == []
    assert main(["catalog", "verify", str(cat)]) == 0


def test_an_unlisted_entry_does_not_take_the_media_of_a_listed_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source, cat = movie(tmp_path / "src"), tmp_path / "cat"
    assert add(capsys, str(source), "--catalog", str(cat), "--id", "listed", "--copy")[0] == 0
    shutil.copyfile(cat / "listed.stim.toml", cat / "orphan.stim.toml")  # names pattern.mkv, which 'listed' uses
    status, _, err = add(capsys, str(source), "--catalog", str(cat), "--id", "orphan", "--copy")
    assert status == 1 and "pattern.mkv' exists: replace it with --overwrite" in err  # not silently replaced
    status, out, err = add(capsys, str(source), "--catalog", str(cat), "--id", "orphan")  # referenced, not copied
    assert status == 0, err
    assert "replaced an entry that catalog" in out and "(orphan.stim.toml: a catalog add killed" in out
    assert read_catalog(cat).ids == ("listed", "orphan")


def test_the_next_write_into_a_catalog_removes_what_a_killed_encoder_staged(tmp_path: Path) -> None:
    cat = tmp_path / "cat"
    cat.mkdir()
    killed(KILL_WHILE_ENCODING, cat, "grasp")
    assert [name for name in hidden(cat) if name.startswith(".grasp.mkv.")] != []
    line = sweep(cat)  # what `authoring render` and `catalog add` call before they stage
    assert line is not None and "\n" not in line and ".grasp.mkv." in line and hidden(cat) == []
    assert sweep(cat) is None


@pytest.mark.gl
def test_a_rerun_of_render_removes_a_killed_renders_staged_media(
    gl_ctx: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cat = tmp_path / "cat"
    cat.mkdir()
    killed(KILL_WHILE_ENCODING, cat, "grasp")
    (leftover,) = hidden(cat)
    scene = example_scene(tmp_path)
    status = main(["render", str(scene), "--catalog", str(cat), "--id", "grasp", "--frames", "0:2"])
    _, err = capsys.readouterr()
    assert status == 0, err
    (line,) = [line for line in err.splitlines() if line.startswith("removed")]
    assert leftover in line and hidden(cat) == [] and read_catalog(cat).ids == ("grasp",)


def example_scene(tmp_path: Path) -> Path:
    assert main(["render", "--example", str(tmp_path / "scene"), "--example-frames", "2"]) == 0
    scene = tmp_path / "scene" / "SCENE.toml"
    scene.write_text(scene.read_text(encoding="utf-8").replace("[768, 288]", "[192, 72]"), encoding="utf-8")
    return scene


# --- a read-only or full file system: one line, exit status 1 -----------------------------------------


def test_a_file_system_refusal_is_one_line_naming_the_path_and_the_errno() -> None:
    full = OSError(errno.ENOSPC, "No space left on device", "cat/.grasp.mkv.12-0123abcd.tmp")
    assert file_system_refusal(full) == ("'cat/.grasp.mkv.12-0123abcd.tmp' (the temporary file of 'cat/grasp.mkv'): "
                                         "No space left on device (ENOSPC)")  # fmt: skip
    assert file_system_refusal(OSError(errno.EROFS, "Read-only file system")) == (
        "the file system refused: Read-only file system (EROFS)"
    )
    assert file_system_refusal(OSError(errno.EBADF, "Bad file descriptor")) is None  # a bug keeps its traceback


@pytest.fixture
def read_only(tmp_path: Path) -> Iterator[Path]:
    """A read-only tmpfs, unmounted after the test."""
    with tmpfs(tmp_path / "ro", "size=2M,ro", "the read-only catalog tests mount a read-only tmpfs") as folder:
        yield folder


def one_refusal(err: str, command: str, folder: Path) -> str:
    (line,) = err.splitlines()
    assert line.startswith(f"authoring {command}: '{folder}/") and "Traceback" not in err
    assert line.endswith("Read-only file system (EROFS)")
    return line


def test_catalog_add_into_a_read_only_catalog_is_one_line(
    read_only: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = movie(tmp_path / "src")
    status, _, err = add(capsys, str(source), "--catalog", str(read_only), "--copy")
    assert status == 1
    assert "(the temporary file of" in one_refusal(err, "catalog", read_only)
    status, _, err = add(capsys, str(source), "--catalog", str(read_only))  # only the manifest to write
    assert status == 1 and ".pattern.stim.toml." in one_refusal(err, "catalog", read_only)


@pytest.mark.gl
def test_render_into_a_read_only_catalog_is_one_line(
    gl_ctx: Any, read_only: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scene = example_scene(tmp_path)
    capsys.readouterr()
    assert main(["render", str(scene), "--catalog", str(read_only), "--id", "grasp"]) == 1
    assert ".grasp.mkv." in one_refusal(capsys.readouterr().err, "render", read_only)
