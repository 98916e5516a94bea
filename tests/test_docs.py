"""The docs run as written: every command in README.md and docs/*.md, in order, in a fresh folder.

How a page marks what the test does (docs/design.md, "The docs test", says the same for writers):

- A ```console block holds commands: each line starting with `$ ` is one (a line ending in `\\`
  goes on to the next). The lines after a command, up to the next `$ ` line, are what it prints:
  each must match a line of its output, where digits stand for any number and `...` for any text.
- A command runs with bash in the page's folder and must exit 0, or N where its comment says
  `# exits N`. A command ending in ` &` starts in the background; the test waits for its first line
  of output (a handshake, as `presenter serve` prints its ready line) and goes on; `$ kill %N` sends
  SIGTERM to the N-th background command, which must then exit 0 (its shown lines are checked
  against all it printed). Whatever is still running when the page ends is killed.
- A command whose comment says `not run by the tests: REASON` (a display, a camera, runs until
  stopped, takes too long) is not run. It must still be right: a `presenter` or `authoring` command
  must parse with that program's own parser and name only options its subcommand has (so `--help`
  lists them), and `python FILE` / `bash FILE` must name a file that defines every `--option` shown.
- A fenced block whose info string has `file=PATH` (```toml file=lab.toml) is written to PATH in
  the page's folder before the commands after it run: rigs, clicks, specs that a person would type.
- Other shell fences (sh, bash, shell) are refused, so that no command escapes the test.

- `$ cd DIR` moves the page's later commands (and file blocks) into DIR, a folder inside the page's.
- Whatever a page writes goes under `scratch/` (git ignores it): a page whose commands leave any
  other file or folder in its folder, or anything new in the repository (through the linked folders
  below), fails, naming what was left.

Each page runs in its own temporary folder holding links to the repository's rigs/, examples/,
scripts/ and benchmarks/ (the pages are written for the repository's folder), with the test's Python
environment first on PATH. The pages run in parallel threads, each its commands one after another.
A plain `presenter ...` or `authoring ...` command (no shell syntax) runs in the page's one
tests/docs_worker.py process, through the program's own `main(argv)` (what the console script
calls), so that the page pays the programs' imports once; everything else runs with bash.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import dataclasses
import importlib
import io
import json
import os
import re
import select
import shlex
import signal
import subprocess
import sys
import tempfile
import threading
import typing
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = ("README.md", *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").glob("*.md")))
LINKED = ("rigs", "examples", "scripts", "benchmarks")
SCRATCH = "scratch"  # where the pages' commands write (.gitignore has it)
LEFT_IN_REPOSITORY = "(repository)"  # page_runs' entry for what the pages left in the repository
CD = re.compile(r"cd (?P<folder>[^\s;&|<>$`]+)")
NOT_RUN = re.compile(r"#.*\bnot run by the tests: *(?P<reason>\S.*)$")
EXITS = re.compile(r"#.*\bexits (?P<status>\d+)\b")
SHELL_FENCES = {"sh", "bash", "shell", "zsh"}
COMMAND_TIMEOUT_S = 600  # a hang guard, never reached by a working command: nothing here is timed
READY_TIMEOUT_S = 120


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class Command:
    line: int  # where it starts in the page (1-based), for messages
    text: str  # the command as bash reads it (continuations joined)
    shown: tuple[str, ...]  # the output lines the page shows after it


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class FileBlock:
    line: int
    path: str
    text: str


Step = Command | FileBlock


def parse_page(text: str, page: str = "page") -> list[Step]:
    """The commands and files of one page, in order (see the module docstring for the marking)."""
    steps: list[Step] = []
    lines = text.splitlines()
    k = 0
    while k < len(lines):
        fence = re.match(r"^(\s*)(`{3,}|~{3,})\s*(.*)$", lines[k])
        if fence is None:
            k += 1
            continue
        marker, info = fence[2], fence[3].split()
        start = k + 1
        k += 1
        body: list[str] = []
        while k < len(lines) and not lines[k].strip().startswith(marker):
            body.append(lines[k][len(fence[1]) :] if lines[k].startswith(fence[1]) else lines[k])
            k += 1
        k += 1
        language = info[0] if info else ""
        files = [word.split("=", 1)[1] for word in info[1:] if word.startswith("file=")]
        if language in SHELL_FENCES:
            raise ValueError(f"{page}:{start}: a ```{language} block: commands go in ```console blocks "
                             f"(lines starting with '$ '), so that the docs test runs them")  # fmt: skip
        if files:
            steps.append(FileBlock(line=start, path=files[0], text="\n".join(body) + "\n"))
        elif language == "console":
            steps.extend(_commands(body, start, page))
    return steps


def _commands(body: list[str], start: int, page: str) -> list[Command]:
    commands: list[Command] = []
    k = 0
    while k < len(body):
        if not body[k].startswith("$ "):
            raise ValueError(f"{page}:{start + k + 1}: a console block starts with a '$ ' command: {body[k]!r}")
        first = k
        text = body[k][2:]
        while text.endswith("\\") and k + 1 < len(body):
            k += 1
            text = text[:-1].rstrip() + " " + body[k].strip()
        k += 1
        shown = []
        while k < len(body) and not body[k].startswith("$ "):
            if body[k].strip():
                shown.append(body[k].strip())
            k += 1
        commands.append(Command(line=start + first + 1, text=text.strip(), shown=tuple(shown)))
    return commands


def shown_pattern(line: str) -> re.Pattern[str]:
    """A shown output line as a pattern: digits stand for any number, `...` for any text."""
    parts = []
    for piece in re.split(r"(\.\.\.|\d+(?:\.\d+)?)", line):
        if piece == "...":
            parts.append(".*")
        elif re.fullmatch(r"\d+(?:\.\d+)?", piece):
            parts.append(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")
        else:
            parts.append(re.escape(piece))
    return re.compile(r"\s*" + "".join(parts) + r"\s*")


def check_shown(command: Command, output: str) -> None:
    printed = output.splitlines()
    for line in command.shown:
        pattern = shown_pattern(line)
        if not any(pattern.fullmatch(out) for out in printed):
            raise AssertionError(f"line {command.line}: `{command.text}` did not print a line like {line!r}; "
                                 f"it printed:\n{output[-3000:]}")  # fmt: skip


def program_argv(text: str) -> list[str] | None:
    """`presenter ...` / `authoring ...` without shell syntax: its argv, for the docs worker; else None."""
    lexer = shlex.shlex(text, posix=True, punctuation_chars=True)
    lexer.whitespace_split = True
    try:
        words = list(lexer)
    except ValueError:
        return None
    if not words or words[0] not in ("presenter", "authoring"):
        return None
    if any(set(w) <= set("();<>|&") or any(c in w for c in "$`*?~") for w in words):
        return None
    return words


# --- commands that are not run: they must still parse ---------------------------------------------


def _leaf_parser(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.ArgumentParser:
    """The (sub)parser that reads the options of `argv` (`authoring features mark ...` -> mark's)."""
    for word in argv:
        subparsers = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subparsers or word not in subparsers[0].choices:
            break
        parser = subparsers[0].choices[word]
    return parser


def check_not_run(command: Command, folder: Path) -> None:
    """A command the tests do not run: the program's own parser takes it, every option shown exists."""
    argv = shlex.split(command.text, comments=True)
    where = f"line {command.line}: `{command.text}`"
    if argv and argv[0] in ("presenter", "authoring"):
        parser = importlib.import_module(f"{argv[0]}.cli").build_parser()
        leaf = _leaf_parser(parser, argv[1:])
        leaf.format_help()  # what `--help` prints
        known = {option for action in leaf._actions for option in action.option_strings}
        unknown = [w.split("=", 1)[0] for w in argv[1:] if w.startswith("--") and w.split("=", 1)[0] not in known]
        if unknown:
            raise AssertionError(f"{where}: {leaf.prog} has no option {unknown[0]} (it has {sorted(known)})")
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                parser.parse_args(argv[1:])
            except SystemExit as exc:
                raise AssertionError(f"{where}: {argv[0]} refuses it: {err.getvalue().strip()}") from exc
    elif len(argv) >= 2 and argv[0] in ("python", "bash") and not argv[1].startswith("-"):
        path = folder / argv[1]
        if not path.is_file():
            raise AssertionError(f"{where}: no file {argv[1]}")
        if path.suffix == ".py":
            tree = ast.parse(path.read_text(encoding="utf-8"))
            literals = {node.value for node in ast.walk(tree)
                        if isinstance(node, ast.Constant) and isinstance(node.value, str)}  # fmt: skip
            if any(isinstance(node, ast.Name) and node.id == "add_json_option" for node in ast.walk(tree)):
                literals.add("--json")  # the command-line builder's option (protocol.util.command_line)
            unknown = [w for w in argv[2:] if w.startswith("--") and w.split("=", 1)[0] not in literals]
            if unknown:
                raise AssertionError(f"{where}: {argv[1]} defines no option {unknown[0]}")


# --- running a page ---------------------------------------------------------------------------------


@dataclasses.dataclass
class Background:
    command: Command
    process: subprocess.Popen[str]
    output: list[str]
    log: Path
    drain: threading.Thread

    def printed(self) -> str:
        return "".join(self.output) + self.log.read_text(encoding="utf-8", errors="replace")


class PageRun:
    """One page's commands run in order in `folder`; background commands closed in `close()`."""

    def __init__(self, page: str, folder: Path) -> None:
        self.page, self.folder = page, folder
        self.cwd = folder  # where `$ cd` has taken the page
        self.env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
        self.env.pop("MIRRORSTIM_LOG_LEVEL", None)
        self.background: list[Background] = []
        self.ran: list[str] = []
        self.worker: subprocess.Popen[str] | None = None
        self.replies: io.TextIOWrapper | None = None

    def run(self, steps: list[Step]) -> None:
        for step in steps:
            if isinstance(step, FileBlock):
                path = self.cwd / step.path
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(step.text, encoding="utf-8")
            elif NOT_RUN.search(step.text):
                check_not_run(step, self.cwd)
            elif (move := CD.fullmatch(step.text)) is not None:
                self._cd(move["folder"], step)
            elif (job := re.fullmatch(r"kill %(\d+)", step.text)) is not None:
                self._stop(int(job[1]), step)
            elif step.text.endswith("&"):
                self._start(step)
            else:
                self._run(step)

    def _cd(self, folder: str, command: Command) -> None:
        target = (self.cwd / folder).resolve()
        if not target.is_dir() or not target.is_relative_to(self.folder.resolve()):
            raise AssertionError(f"line {command.line}: `{command.text}`: no folder {folder} inside the page's folder")
        self.cwd = target
        self.ran.append(command.text)

    def _run(self, command: Command) -> None:
        exits = EXITS.search(command.text)
        expected = int(exits["status"]) if exits else 0
        argv = program_argv(command.text)
        if argv is not None:
            status, output = self._in_worker(argv)
        else:
            done = subprocess.run(["bash", "-c", command.text], cwd=self.cwd, env=self.env, capture_output=True,
                                  text=True, timeout=COMMAND_TIMEOUT_S, check=False, stdin=subprocess.DEVNULL)  # fmt: skip
            status, output = done.returncode, done.stdout + done.stderr
        self.ran.append(command.text)
        if status != expected:
            raise AssertionError(f"line {command.line}: `{command.text}` exited {status}, expected "
                                 f"{expected}:\n{output[-3000:]}")  # fmt: skip
        check_shown(command, output)

    def _in_worker(self, argv: list[str]) -> tuple[int, str]:
        """A `presenter`/`authoring` command run by this page's tests/docs_worker.py: (status, output)."""
        if self.worker is None:
            replies, write_end = os.pipe()
            log = (self.folder.parent / "worker.log").open("w", encoding="utf-8")
            self.worker = subprocess.Popen([sys.executable, "-P", str(ROOT / "tests" / "docs_worker.py"), str(write_end)],
                                           cwd=self.folder, env=self.env, stdin=subprocess.PIPE, stdout=log,
                                           stderr=log, pass_fds=(write_end,), text=True)  # fmt: skip
            log.close()
            os.close(write_end)
            self.replies = os.fdopen(replies, "r", encoding="utf-8")
        assert self.worker.stdin is not None and self.replies is not None
        out = self.folder.parent / "command.out"
        self.worker.stdin.write(json.dumps({"argv": argv, "out": str(out), "cwd": str(self.cwd)}) + "\n")
        self.worker.stdin.flush()
        ready, _, _ = select.select([self.replies], [], [], COMMAND_TIMEOUT_S)
        reply = self.replies.readline() if ready else ""
        output = out.read_text(encoding="utf-8", errors="replace") if out.exists() else ""
        if not reply:
            log = (self.folder.parent / "worker.log").read_text(encoding="utf-8", errors="replace")
            raise AssertionError(f"the docs worker gave no answer to {argv}:\n{output[-2000:]}\n{log[-2000:]}")
        return int(json.loads(reply)["status"]), output

    def _start(self, command: Command) -> None:
        log = self.folder.parent / f"background-{len(self.background) + 1}.log"
        with log.open("w", encoding="utf-8") as stderr:
            process = subprocess.Popen(["bash", "-c", "exec " + command.text[:-1].strip()], cwd=self.cwd,
                                       env=self.env, stdout=subprocess.PIPE, stderr=stderr, text=True,
                                       stdin=subprocess.DEVNULL, start_new_session=True)  # fmt: skip
        output: list[str] = []
        first = threading.Event()

        def drain() -> None:
            assert process.stdout is not None
            for line in process.stdout:
                output.append(line)
                first.set()
            first.set()

        reader = threading.Thread(target=drain, daemon=True)
        reader.start()
        self.background.append(Background(command=command, process=process, output=output, log=log, drain=reader))
        self.ran.append(command.text)
        first.wait(READY_TIMEOUT_S)
        if not output:
            raise AssertionError(f"line {command.line}: `{command.text}` printed nothing and "
                                 f"{'exited ' + str(process.poll()) if process.poll() is not None else 'went on'}:\n"
                                 f"{log.read_text(encoding='utf-8', errors='replace')[-3000:]}")  # fmt: skip

    def _stop(self, number: int, command: Command) -> None:
        if not 1 <= number <= len(self.background):
            raise AssertionError(f"line {command.line}: `{command.text}`: no background command {number}")
        job = self.background[number - 1]
        if job.process.poll() is None:
            job.process.send_signal(signal.SIGTERM)
        status = job.process.wait(timeout=COMMAND_TIMEOUT_S)
        job.drain.join(COMMAND_TIMEOUT_S)
        self.ran.append(command.text)
        if status != 0:
            raise AssertionError(f"line {command.line}: `{job.command.text}` exited {status} on SIGTERM:\n"
                                 f"{job.printed()[-3000:]}")  # fmt: skip
        check_shown(command, job.printed())
        check_shown(job.command, job.printed())

    def close(self) -> None:
        if self.worker is not None:
            assert self.worker.stdin is not None
            self.worker.stdin.close()  # end of requests: the worker returns
            try:
                self.worker.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.worker.kill()
                self.worker.wait(timeout=60)
        if self.replies is not None:
            self.replies.close()
        for job in self.background:
            if job.process.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(job.process.pid, signal.SIGKILL)
                job.process.wait(timeout=60)
            job.drain.join(60)
            if job.process.stdout is not None:
                job.process.stdout.close()


def run_page(page: str, base: Path, text: str | None = None) -> PageRun:
    """Run the page `page` of the repository (or `text` under that name) in a folder made in `base`."""
    folder = base / "work"
    folder.mkdir(parents=True)
    for name in LINKED:
        (folder / name).symlink_to(ROOT / name, target_is_directory=True)
    steps = parse_page((ROOT / page).read_text(encoding="utf-8") if text is None else text, page)
    run = PageRun(page, folder)
    try:
        run.run(steps)
    finally:
        run.close()
    left = sorted(path.name for path in folder.iterdir() if path.name not in (*LINKED, SCRATCH))
    if left:
        raise AssertionError(f"{page}: its commands left {', '.join(left)} outside {SCRATCH}/: write under {SCRATCH}/")
    return run


def repository_leftovers() -> set[str]:
    """Untracked paths in the repository, ignored ones included, less caches and the environment."""
    done = subprocess.run(["git", "status", "--porcelain", "--ignored", "--untracked-files=all"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120, check=True)  # fmt: skip
    paths = {line[3:] for line in done.stdout.splitlines() if line[:2] in ("??", "!!")}
    caches = re.compile(r"(^|/)(\.venv|__pycache__|\.mypy_cache|\.pytest_cache|\.ruff_cache|\.hypothesis)(/|$)")
    return {path for path in paths if not caches.search(path)}


@pytest.fixture(scope="module")
def page_runs() -> Iterator[dict[str, BaseException | PageRun | set[str]]]:
    """Every page run once, in parallel threads (each in its own folder): the run or its failure."""
    before = repository_leftovers()
    with tempfile.TemporaryDirectory(prefix="mirrorstim-docs-") as base:

        def one(page: str) -> BaseException | PageRun:
            try:
                return run_page(page, Path(base) / page.replace("/", "-"))
            except BaseException as exc:  # noqa: BLE001 - handed to the page's own test, which raises it
                return exc

        with ThreadPoolExecutor(max_workers=len(PAGES)) as pool:
            results: dict[str, BaseException | PageRun | set[str]] = dict(zip(PAGES, pool.map(one, PAGES), strict=True))
        results[LEFT_IN_REPOSITORY] = repository_leftovers() - before
        yield results


@pytest.mark.slow
@pytest.mark.parametrize("page", PAGES)
def test_every_command_of_the_page_runs_as_shown(
    page: str, page_runs: dict[str, BaseException | PageRun | set[str]]
) -> None:
    result = page_runs[page]
    if isinstance(result, BaseException):
        raise result
    assert isinstance(result, PageRun)
    steps = parse_page((ROOT / page).read_text(encoding="utf-8"), page)
    commands = [s for s in steps if isinstance(s, Command)]
    run = [c for c in commands if not NOT_RUN.search(c.text)]
    assert len(result.ran) == len(run), (result.ran, run)


@pytest.mark.slow
def test_the_pages_leave_nothing_in_the_repository(page_runs: dict[str, BaseException | PageRun | set[str]]) -> None:
    left = page_runs[LEFT_IN_REPOSITORY]
    assert left == set(), f"the docs' commands left these in the repository: {sorted(left)}"  # type: ignore[arg-type]


# --- the marking itself ----------------------------------------------------------------------------

SAMPLE = """\
Text.

```toml file=rigs-of-mine/lab.toml
schema_version = 1
```

```console
$ presenter selftest --rig rigs-of-mine/lab.toml \\
    --seconds 1
verdict: PASS
$ presenter serve --rig lab.toml --catalog stimuli   # not run by the tests: runs until stopped
$ presenter selftest --rig typo.toml   # exits 1
```

```python
print("not a command")
```
"""


def test_a_page_is_read_into_files_and_commands_in_order() -> None:
    steps = parse_page(SAMPLE)
    assert steps[0] == FileBlock(line=3, path="rigs-of-mine/lab.toml", text="schema_version = 1\n")
    assert [s.text for s in steps[1:]] == [  # type: ignore[union-attr]
        "presenter selftest --rig rigs-of-mine/lab.toml --seconds 1",
        "presenter serve --rig lab.toml --catalog stimuli   # not run by the tests: runs until stopped",
        "presenter selftest --rig typo.toml   # exits 1",
    ]
    assert steps[1].shown == ("verdict: PASS",) and steps[1].line == 8  # type: ignore[union-attr]
    assert NOT_RUN.search(steps[2].text)["reason"] == "runs until stopped"  # type: ignore[index,union-attr]
    assert EXITS.search(steps[3].text)["status"] == "1"  # type: ignore[index,union-attr]


def test_a_shell_fence_is_refused_and_a_console_block_must_start_with_a_command() -> None:
    with pytest.raises(ValueError, match=r"page:2: a ```bash block"):
        parse_page("x\n```bash\nls\n```\n")
    with pytest.raises(ValueError, match="starts with a '\\$ ' command"):
        parse_page("```console\nls\n```\n")


def test_shown_output_stands_digits_for_numbers_and_dots_for_anything() -> None:
    pattern = shown_pattern("drawing: median 6.13 ms, max 14.01 ms ... refresh")
    assert pattern.fullmatch("drawing: median 12.5 ms, max 3 ms per refresh")
    assert not pattern.fullmatch("drawing: mean 12.5 ms, max 3 ms per refresh")
    command = Command(line=1, text="true", shown=("verdict: PASS",))
    check_shown(command, "x\nverdict: PASS\n")
    with pytest.raises(AssertionError, match="did not print a line like 'verdict: PASS'"):
        check_shown(command, "verdict: FAIL\n")


def test_cd_moves_the_later_commands_and_files_and_a_leftover_outside_scratch_fails(tmp_path: Path) -> None:
    page = """```console
$ mkdir -p scratch/here
$ cd scratch/here
```

```text file=note.txt
written where cd went
```

```console
$ ls
note.txt
$ touch made-here
```
"""
    run = run_page("sample.md", tmp_path / "good", page)
    assert run.cwd == (tmp_path / "good" / "work" / "scratch" / "here").resolve()
    assert sorted(p.name for p in run.cwd.iterdir()) == ["made-here", "note.txt"]
    with pytest.raises(AssertionError, match="sample.md: its commands left stray.txt outside scratch/"):
        run_page("sample.md", tmp_path / "bad", "```console\n$ touch stray.txt\n```\n")
    with pytest.raises(AssertionError, match="line 2: `cd /tmp`: no folder /tmp inside the page's folder"):
        run_page("sample.md", tmp_path / "out", "```console\n$ cd /tmp\n```\n")


def test_a_command_not_run_must_still_parse_with_the_options_it_shows(tmp_path: Path) -> None:
    check_not_run(Command(line=1, text="presenter serve --rig lab.toml --catalog stimuli  # not run by the tests: x",
                          shown=()), tmp_path)  # fmt: skip
    with pytest.raises(AssertionError, match="has no option --catalogue"):
        check_not_run(Command(line=1, text="presenter serve --rig lab.toml --catalogue stimuli", shown=()), tmp_path)
    with pytest.raises(AssertionError, match="refuses it"):
        check_not_run(Command(line=1, text="presenter serve --rig lab.toml", shown=()), tmp_path)  # no --catalog
    (tmp_path / "tool.py").write_text(
        'import argparse\nargparse.ArgumentParser().add_argument("--quick")\n', encoding="utf-8"
    )
    check_not_run(Command(line=1, text="python tool.py --quick", shown=()), tmp_path)
    with pytest.raises(AssertionError, match="defines no option --slow"):
        check_not_run(Command(line=1, text="python tool.py --slow", shown=()), tmp_path)


# --- what the pages say about the code --------------------------------------------------------------


def _schema_keys() -> set[tuple[str, str]]:
    """Every (section, key) a rig file may hold, from the schema's dataclasses."""
    from presenter.rig import Rig

    keys = {("(top)", "schema_version"), ("(top)", "description")}

    def table(hint: object) -> type | None:  # a nested section, optional ones (`X | None`) included
        options = [a for a in typing.get_args(hint) if a is not type(None)] if typing.get_args(hint) else [hint]
        return options[0] if len(options) == 1 and dataclasses.is_dataclass(options[0]) else None  # type: ignore[return-value]

    def walk(cls: type, section: str) -> None:
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            nested = table(hints[f.name])
            if nested is not None:
                walk(nested, f"{section}.{f.name}")
            else:
                keys.add((f"[{section}]", f.name))

    for f in dataclasses.fields(Rig):
        hint = typing.get_type_hints(Rig)[f.name]
        if dataclasses.is_dataclass(hint):
            walk(hint, f.name)
    return keys


@pytest.mark.parametrize("path", ["scratch/rig/lab.toml", "keys/presenter.key_secret", "keys/controllers/task.key",
                                  "demo-output/catalog/catalog.toml", "lab/selftest-logs/x.tsv", ".venv/bin/python"])  # fmt: skip
def test_git_ignores_what_the_docs_and_the_demo_write_and_every_key_file(path: str) -> None:
    done = subprocess.run(["git", "check-ignore", "--no-index", "--quiet", path], cwd=ROOT, timeout=60, check=False)
    assert done.returncode == 0, f"{path} is not ignored by .gitignore"


def test_the_quickstart_lists_every_rig_key_and_no_other() -> None:
    documented = set()
    for line in (ROOT / "docs" / "quickstart.md").read_text(encoding="utf-8").splitlines():
        row = re.match(r"^\| ((?:`\[[\w.]+\]`(?:, )?)+|\(top\)) \| `(\w+)` \|", line)
        if row:
            for section in re.findall(r"`(\[[\w.]+\])`", row[1]) or ["(top)"]:
                documented.add((section, row[2]))
    schema = _schema_keys()
    assert sorted(schema - documented) == [], "rig keys the quickstart's table leaves out"
    assert sorted(documented - schema) == [], "keys in the quickstart's table that the rig schema does not have"


def test_the_pages_link_only_to_files_that_exist() -> None:
    broken = []
    for page in PAGES:
        text = (ROOT / page).read_text(encoding="utf-8")
        for target in re.findall(r"\]\(([^)\s#]+)(?:#[^)]*)?\)", text):
            if "://" not in target and not ((ROOT / page).parent / target).exists():
                broken.append(f"{page}: {target}")
    assert broken == []
