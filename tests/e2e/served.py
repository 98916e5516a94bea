"""A presenter served in a child process (`python -m presenter serve`), and controllers for it.

The child binds free loopback ports and prints its ready line, which `ServedPresenter.start` waits
for (a handshake, no sleeping); `connect` makes a `PresenterClient` and repeats `hello` until the
presenter's `log` event about it arrives, so the client's subscription is known to be live before
a test counts events.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

from protocol.client import PresenterClient
from protocol.errors import RequestTimeoutError
from protocol.messages import LogEvent

READY = re.compile(r"presenter serve: ready; commands (\S+); events (\S+); log (\S+)")
START_TIMEOUT_S = 90.0  # a cold start imports PyAV and makes a GL context; never reached when it works
ANY_PORT = "tcp://127.0.0.1:*"


@dataclass
class ServedPresenter:
    process: subprocess.Popen[str]
    commands: str
    events: str
    log_path: Path
    trials: list[dict[str, object]] = field(default_factory=list)  # what tests expect in events.tsv

    @classmethod
    def start(cls, rig: Path, catalog: Path, log_dir: Path, *extra: str, commands: str = ANY_PORT,
              events: str = ANY_PORT) -> ServedPresenter:  # fmt: skip
        argv = [sys.executable, "-m", "presenter", "serve", "--rig", str(rig), "--catalog", str(catalog),
                "--commands", commands, "--events", events, "--log-dir", str(log_dir), *extra]  # fmt: skip
        process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert process.stdout is not None
        lines: list[str] = []
        reader = threading.Thread(target=lambda: lines.append(process.stdout.readline()), daemon=True)  # type: ignore[union-attr]
        reader.start()
        reader.join(START_TIMEOUT_S)
        match = READY.match(lines[0]) if lines else None
        if match is None:
            process.kill()
            _, err = process.communicate(timeout=30)
            raise AssertionError(f"presenter did not get ready: stdout {lines!r}, stderr {err[-3000:]}")
        return cls(process=process, commands=match[1], events=match[2], log_path=Path(match[3]))

    def connect(self, name: str, *, timeout_s: float = 10.0) -> PresenterClient:
        client = PresenterClient(self.commands, self.events, timeout_s=timeout_s).connect()
        try:
            handshake(client, name)
        except AssertionError:
            client.close()
            raise
        return client

    def signal(self, signum: signal.Signals) -> None:
        self.process.send_signal(signum)

    def finish(self, timeout_s: float = 60.0) -> tuple[int, str, str]:
        """Wait for the child to exit: (status, stdout after the ready line, stderr)."""
        out, err = self.process.communicate(timeout=timeout_s)
        return self.process.returncode, out, err

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.communicate(timeout=30)


def handshake(client: PresenterClient, name: str) -> LogEvent:
    """`hello` until its `log` event arrives: the subscription is live (after a connect or a restart)."""
    for _ in range(100):
        client.hello(name)
        try:
            return client.wait_event(LogEvent, timeout_s=0.2, match=lambda event: repr(name) in event.message)
        except RequestTimeoutError:
            continue
    raise AssertionError(f"no log event for {name!r}: the event subscription never came up")
