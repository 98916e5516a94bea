"""`presenter serve` argument handling: help, and refusals before any GL context or socket is made."""

from __future__ import annotations

from pathlib import Path

import pytest

from presenter.cli import main
from presenter.service.transport import ZmqTransport
from tests.presenter.service.catalog_files import write_rig


def test_help_teaches_the_flags(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        main(["serve", "--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    for flag in ("--rig", "--catalog", "--commands", "--events", "--clock", "--log-dir", "--verify-tags", "--watch",
                 "--mirror"):  # fmt: skip
        assert flag in text
    assert "presenter serve: ready; commands" in text
    assert "[mirror] enabled = true" in text  # the rig option, next to the flag


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--rig", "no-such-rig", "--catalog", "."], "rig 'no-such-rig': no such file, and no rig of that name"),
        (
            ["--rig", "offscreen", "--catalog", "/nonexistent/stimuli"],
            "--catalog '/nonexistent/stimuli': catalog folder",
        ),
        (
            ["--rig", "offscreen", "--catalog", ".", "--clock", "swap"],
            "[clock] kind = 'swap': expected one of paced, virtual (an offscreen display has no vsync)",
        ),
        (
            ["--rig", "offscreen", "--catalog", ".", "--mirror"],
            "(--mirror)' [mirror] enabled = true: expected false for [display] kind = 'offscreen' (no display to "
            "open the mirror window on)",
        ),
    ],
)
def test_bad_arguments_are_one_line_and_exit_1(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["serve", *argv]) == 1
    err = capsys.readouterr().err
    assert err.startswith("presenter serve: ") and message in err and err.count("\n") == 1


def test_a_bad_option_value_is_one_line_and_exit_1(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        main(["serve", "--rig", "offscreen", "--catalog", ".", "--watch", "0"])
    err = capsys.readouterr().err
    assert done.value.code == 1 and err.count("\n") == 1
    assert err.startswith("presenter serve: argument --watch: '0': expected seconds from 0.1 to 3600")


def test_a_taken_port_is_refused_before_anything_else_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "catalog.toml").write_text("schema_version = 1\n", encoding="utf-8")
    taken = ZmqTransport.bind("tcp://127.0.0.1:*", "tcp://127.0.0.1:*")
    endpoint = taken.commands_endpoint
    try:
        argv = ["serve", "--rig", str(write_rig(tmp_path)), "--catalog", str(tmp_path), "--commands", endpoint]
        assert main(argv) == 1
    finally:
        taken.close()
    assert f"cannot bind the commands (ROUTER) socket to '{endpoint}'" in capsys.readouterr().err
