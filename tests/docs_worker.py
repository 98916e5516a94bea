"""Runs the docs' `presenter` and `authoring` commands for tests/test_docs.py, one page per process.

Each program's imports (numpy, SciPy, OpenCV, PyAV, GL) take about a second, more than most of the
docs' commands take to run; this process pays them once per page. It reads one request per line on
stdin, `{"argv": ["authoring", "calibrate", ...], "out": PATH, "cwd": FOLDER}`, runs the command in
FOLDER (where the page's `$ cd` commands have taken it) through that
program's own `main(argv)` (what its console script calls) with file descriptors 1 and 2 sent to
PATH (so whatever the command, its libraries or its child processes print lands there, as in a
terminal), and answers `{"status": N}` on the file descriptor given as its one argument: the exit
status the console script would have had (an escaping exception prints its traceback and gives 1,
as Python does).

    python -P tests/docs_worker.py FD     # -P: tests/ must not shadow the packages it mirrors
"""

from __future__ import annotations

import importlib
import json
import os
import sys
import traceback

PROGRAMS = ("presenter", "authoring")


def run(argv: list[str], out_path: str) -> int:
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    fd = os.open(out_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    try:
        if argv[0] not in PROGRAMS:
            print(f"docs_worker: {argv[0]!r} is not one of {', '.join(PROGRAMS)}", file=sys.stderr)
            return 2
        try:
            return int(importlib.import_module(f"{argv[0]}.cli").main(argv[1:]))
        except SystemExit as exc:
            if exc.code is None or isinstance(exc.code, int):
                return exc.code or 0
            print(exc.code, file=sys.stderr)
            return 1
        except BaseException:  # noqa: BLE001 - reported as the console script would: traceback, status 1
            traceback.print_exc()
            return 1
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])


def main() -> int:
    with os.fdopen(int(sys.argv[1]), "w", encoding="utf-8") as replies:
        for line in sys.stdin:
            request = json.loads(line)
            os.chdir(request["cwd"])
            replies.write(json.dumps({"status": run(request["argv"], request["out"])}) + "\n")
            replies.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
