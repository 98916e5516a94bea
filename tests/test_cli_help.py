"""Every command of both CLIs has a --help that works, with examples, and every command that prints a
result takes --json.

The one output rule (protocol.util.command_line): a command that prints a result prints human text by
default and, with --json, exactly one JSON object. The commands below that print no result are named
with the reason; any other command (a new one included) must accept --json. Every command and
sub-action shows examples under "examples:" in its --help, and each example parses as that command.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shlex

import pytest

from authoring.cli import build_parser as authoring_parser
from presenter.cli import build_parser as presenter_parser

# Commands that print no result of their own, and why.
NO_RESULT = {
    "presenter preview": "an interactive window; it prints the keys pressed as they come",
    "presenter serve": "a service: it prints its ready and stopped lines, and logs events to files",
    "authoring workbench": "an interactive window",
    "authoring features spline": "prints nothing: the project file it changes is the result",
}


def _commands(parser: argparse.ArgumentParser, prefix: str) -> list[tuple[str, argparse.ArgumentParser]]:
    """(`prog command [action]`, parser) of every command and sub-action, depth first."""
    found = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                found.append((f"{prefix} {name}", sub))
                found.extend(_commands(sub, f"{prefix} {name}"))
    return found


def _leaves(parser: argparse.ArgumentParser, prefix: str) -> list[tuple[str, argparse.ArgumentParser]]:
    every = _commands(parser, prefix)
    return [(name, sub) for name, sub in every if not _commands(sub, name)]


ALL = _commands(presenter_parser(), "presenter") + _commands(authoring_parser(), "authoring")
LEAVES = _leaves(presenter_parser(), "presenter") + _leaves(authoring_parser(), "authoring")


@pytest.mark.parametrize(("name", "parser"), ALL, ids=[name for name, _ in ALL])
def test_help_works_and_says_what_the_command_does(name: str, parser: argparse.ArgumentParser) -> None:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as exited:
        parser.parse_args(["--help"])
    assert exited.value.code == 0
    text = out.getvalue()
    assert text.startswith(f"usage: {name}") and "options:" in text


@pytest.mark.parametrize(("name", "parser"), LEAVES, ids=[name for name, _ in LEAVES])
def test_every_command_that_prints_a_result_takes_json(name: str, parser: argparse.ArgumentParser) -> None:
    options = {option for action in parser._actions for option in action.option_strings}
    if name in NO_RESULT:
        assert "--json" not in options, f"{name}: no result, yet --json"
        return
    assert "--json" in options, f"{name} prints a result: expected --json (one JSON object)"
    assert "one JSON object" in parser.format_help().replace("\n", " ").replace("  ", " ")


def test_no_option_means_two_things() -> None:
    """`--frames` meant frames per eye, pairs, a range and refreshes; each now has its own name."""
    spelled = {option for _, parser in LEAVES for action in parser._actions for option in action.option_strings}
    assert not spelled & {"--frames", "--screenshots", "--display-aspect"}
    assert {"--frames-per-eye", "--pairs", "--frame-range", "--refreshes", "--screenshot-dir"} <= spelled


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["authoring", "testpattern", "--catalog", "c", "--aspect", "16:9"], "16/9"),
        (["authoring", "testpattern", "--catalog", "c", "--aspect", "16/9"], "16/9"),
        (["authoring", "catalog", "add", "m.mkv", "--catalog", "c", "--aspect", "16:9"], "16/9"),
        (["authoring", "demux", "m.avi", "--catalog", "c", "--id", "x", "--aspect", "4:3"], "4/3"),
        (["presenter", "inspect", "m.mkv", "--aspect", "16:9"], "16/9"),
    ],
)
def test_aspect_takes_the_same_forms_everywhere(argv: list[str], expected: str) -> None:
    parser = presenter_parser() if argv[0] == "presenter" else authoring_parser()
    assert str(parser.parse_args(argv[1:]).aspect) == expected


def examples_of(name: str, parser: argparse.ArgumentParser) -> list[list[str]]:
    """The example command lines under "examples:" in `parser`'s help that run a command of the program
    (a line ending in a backslash goes on on the next; a '#' starts a comment), as argv lists."""
    _, found, tail = (parser.epilog or "").partition("examples:\n")
    if not found:
        return []
    program = name.split()[0]
    lines, pending = [], ""
    for line in tail.splitlines():
        text = pending + line.strip()
        pending = ""
        if text.endswith("\\"):
            pending = text[:-1]
            continue
        if text.startswith(program + " "):
            lines.append(shlex.split(text, comments=True))
    return lines


@pytest.mark.parametrize(("name", "parser"), ALL, ids=[name for name, _ in ALL])
def test_every_command_shows_examples_of_itself(name: str, parser: argparse.ArgumentParser) -> None:
    examples = examples_of(name, parser)
    assert examples, f"{name} --help shows no examples"
    assert any(" ".join(argv).startswith(name) for argv in examples), f"no example of {name} itself: {examples}"


@pytest.mark.parametrize(("name", "parser"), ALL, ids=[name for name, _ in ALL])
def test_every_example_parses(name: str, parser: argparse.ArgumentParser) -> None:
    program = presenter_parser() if name.startswith("presenter") else authoring_parser()
    for argv in examples_of(name, parser):
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            try:
                args = program.parse_args(argv[1:])
            except SystemExit:
                pytest.fail(f"{name}: example {shlex.join(argv)!r} does not parse: {err.getvalue().strip()}")
        assert args.command == argv[1]


def test_the_example_reader_joins_continued_lines_and_drops_comments() -> None:
    parser = argparse.ArgumentParser(
        epilog="examples:\n  prog run a \\\n      --b c   # why\n\n  Prose, then prog's words.\n  prog run d"
    )
    assert examples_of("prog run", parser) == [["prog", "run", "a", "--b", "c"], ["prog", "run", "d"]]
    assert examples_of("prog run", argparse.ArgumentParser()) == []
