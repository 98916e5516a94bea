"""Benchmark: trigger-to-onset latency, command round trips and a soak, on a served presenter.

A presenter runs in a child process (`presenter serve`, paced offscreen clock at 60 Hz, side-by-side,
--size per eye pair) and this process is the controller (protocol.client):

- triggers: `--triggers` trials armed, then played after a random delay (uniform over one period, so
  the receipt falls at a random phase); (onset flip - trigger receipt) in ms and refreshes, and the
  share on the first vsync after receipt among receipts >= 2 ms before that vsync (target >= 99.9 %);
- at: `--at` trials played with `at` 40-90 ms ahead on the presenter clock (via sync_time); the share
  whose onset flipped on the reply's target vsync (target 100 %);
- round trip: `time` and `status` requests idle and while a trial plays (min, p10, median, p99;
  "added" is the median less the echo's), beside a raw pyzmq DEALER/ROUTER echo of the same bytes,
  served by a child process; echo, `time` and `status` alternate in blocks of 100, so each ratio
  compares samples taken under the same load (targets: median <= 2x the echo; p99 < one refresh
  while playing);
- soak: a trial plays for `--minutes` (default 10) while another stimulus is loaded and unloaded every
  5 s and a child process floods the presenter with `status` requests at 1 kHz; missed refreshes
  (target 0), load times, requests answered. Beside it, over the same minutes, a child process that
  only sleeps to 1 ms before each 60 Hz vsync counts how often the machine itself woke it late: the
  baseline for missed refreshes on a shared or virtual machine. It also notes when it woke more than
  3 ms late (a stall of the machine), and the soak counts the presenter's `frame.missed` events that
  flipped within 0.15 s after one;
- flood: while a trial plays, a child process sends `--flood-oversize` (20,000) requests of 70,000
  bytes (over the protocol's limit) and `--flood-multipart` (500) multipart requests of about 1 MB
  each (half one 1 MB envelope frame, half 244 frames of 4 KB), as fast as the presenter takes them;
  missed refreshes during it (target 0), beside those of the same trial for `--flood-quiet-s` just
  before it (the machine's own share), what was answered, the presenter's CPU use and its peak RSS
  (VmHWM) before and after. `--only-flood` runs this case alone;
- peers (`--only-peers`, this case alone): the presenter's RSS before, during and after 200
  connections that each send 900 KB of a 1 MB frame and stall (dropped by the heartbeat), then before,
  during and after 20 subscribers that never read while 20,000 `log` events are published (one per
  `hello`); "after" is once the stalled connections were dropped, or the subscribers closed
  (`benchmarks/peer_floods.py`).

- combined (`--only-combined`, this case alone; in the full run after the others): a second
  presenter at the same --size in `--combined-mode` (default anaglyph, whose one pass samples both
  eyes at every pixel: the costliest mode per pixel), then the triggers case and a soak of
  `--combined-minutes` (default 2; loads, unloads and the status flood as above); targets: >= 99.9 %
  of onsets on the first vsync and 0 missed refreshes, as in side-by-side.

`--priority realtime` runs the presenter's frame thread on SCHED_FIFO, and Mesa's drawing threads one
step below it (and the baseline probe too); `--llvmpipe-threads N` sets Mesa's LP_NUM_THREADS for the
presenter: with 1 (the full run's) the software renderer draws on one thread of its own while the
frame thread goes on, as a GPU draws beside the CPU; with 0 the frame thread draws.
"""

from __future__ import annotations

import argparse
import bisect
import json
import os
import random
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from protocol.util.command_line import (  # noqa: E402
    add_json_option,
    non_negative_int,
    number_in,
    positive_int,
    script_parser,
    size_px,
)

REFRESH_HZ = 60.0
PERIOD_S = 1.0 / REFRESH_HZ
FIRST_VSYNC_LEAD_S = 0.002  # the target's condition: receipt at least this long before the vsync
READY = re.compile(r"presenter serve: ready; commands (\S+); events (\S+); log (\S+)")
ECHO = """
import sys, zmq
ctx = zmq.Context(); sock = ctx.socket(zmq.ROUTER); port = sock.bind_to_random_port("tcp://127.0.0.1")
print(port, flush=True)
while True:
    frames = sock.recv_multipart()
    if frames[-1] == b"quit":
        break
    sock.send_multipart(frames)
"""
PROBE = """
import os, sys, time
seconds, lead = float(sys.argv[1]), float(sys.argv[2])
if sys.argv[3] == "realtime":
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))
stall = float(sys.argv[4])
period = 1 / 60; start = time.monotonic(); late = over = k = 0; worst = 0.0; stalls = []
while (k := k + 1) * period < seconds:
    deadline = start + k * period - lead
    while (left := deadline - time.monotonic()) > 0:
        time.sleep(left)
    woke = time.monotonic() - deadline
    late += woke > lead; over += woke > period; worst = max(worst, woke)
    if woke > stall and len(stalls) < 10000:
        stalls.append(f"{deadline:.4f}")
print(k - 1, late, over, worst, flush=True)
print(" ".join(stalls), flush=True)
"""
PROBE_STALL_S = 0.003  # a wake-up this late is a stall of the machine (the presenter's leads are 1-4 ms)
STALL_WINDOW_S = (0.15, 0.02)  # a missed flip this long after (before) a stall is counted as near it
FLOOD = """
import sys, time, zmq
endpoint, seconds = sys.argv[1], float(sys.argv[2])
ctx = zmq.Context(); sock = ctx.socket(zmq.DEALER); sock.setsockopt(zmq.LINGER, 0); sock.connect(endpoint)
sent = answered = 0
start = time.monotonic(); due = start
while (now := time.monotonic()) < start + seconds:
    if now >= due:
        sent += 1
        sock.send(b'{"v":1,"id":%d,"cmd":"status"}' % sent, zmq.NOBLOCK)
        due += 0.001
    while sock.poll(0):
        sock.recv(); answered += 1
    time.sleep(max(0.0, min(due - time.monotonic(), 0.0005)))
end = time.monotonic() + 2.0
while answered < sent and sock.poll(max(1, int((end - time.monotonic()) * 1000))):
    sock.recv(); answered += 1
print(sent, answered, flush=True)
"""

BIG_FLOOD = """
import sys, time, zmq
endpoint, oversize, multipart = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
ctx = zmq.Context(); sock = ctx.socket(zmq.DEALER); sock.setsockopt(zmq.LINGER, 0); sock.connect(endpoint)
codes = {}
def drain(timeout_ms=0):
    while sock.poll(timeout_ms):
        body = sock.recv_multipart()[-1]
        code = b"ok" if b'"ok":true' in body else body.split(b'"code":"')[1].split(b'"')[0]
        codes[code.decode()] = codes.get(code.decode(), 0) + 1
        timeout_ms = 0
pad = b"x" * 70_000
start = time.monotonic()
for n in range(oversize):
    sock.send(b'{"v":1,"id":%d,"cmd":"status","pad":"%s"}' % (n, pad))  # blocks when the queues are full
    drain()
for n in range(multipart):
    request = b'{"v":1,"id":%d,"cmd":"status"}' % (oversize + n)
    sock.send_multipart(([b"e" * 1_000_000] if n % 2 == 0 else [b"e" * 4096] * 244) + [request])
    drain()
sent_s = time.monotonic() - start
end = time.monotonic() + 60.0
while sum(codes.values()) < oversize + multipart and time.monotonic() < end:
    drain(100)
print(sent_s, time.monotonic() - start, " ".join(f"{k}={v}" for k, v in sorted(codes.items())), flush=True)
"""


def percentile(values: list[float], share: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(share * (len(ordered) - 1))))]


def write_catalog(folder: Path) -> Path:
    """Test-pattern stimuli at the paper's eye size: one to play, one to load and unload, one frame to trigger."""
    from authoring.export import write_stimulus
    from protocol.testpattern import make_stereo_frames

    left, right = make_stereo_frames(60, 768, 288)
    for stimulus_id, frames, fps in (("play", 60, 30), ("swap", 60, 30), ("trigger", 2, 60)):
        if not (folder / f"{stimulus_id}.stim.toml").exists():
            write_stimulus(folder, stimulus_id, list(left[:frames]), list(right[:frames]), fps=fps, catalog=folder,
                           display_aspect="4/3")  # fmt: skip
    return folder


def write_rig(folder: Path, size: tuple[int, int], mode: str = "side-by-side") -> Path:
    path = folder / f"bench-rig-{mode}.toml"
    path.write_text(
        f'schema_version = 1\n[output]\nmode = "{mode}"\n[display]\nkind = "offscreen"\n'
        f"refresh_hz = {REFRESH_HZ}\nsize_px = [{size[0]}, {size[1]}]\n[overlays.photodiode]\nenabled = true\n"
        '[clock]\nkind = "paced"\n',
        encoding="utf-8",
    )
    return path


class Presenter:
    """`presenter serve` in a child process."""

    def __init__(self, rig: Path, catalog: Path, log_dir: Path, priority: str, llvmpipe_threads: int | None) -> None:
        self.priority = priority
        env = dict(os.environ)
        if llvmpipe_threads is not None:
            env["LP_NUM_THREADS"] = str(llvmpipe_threads)
        argv = [sys.executable, "-m", "presenter", "serve", "--rig", str(rig), "--catalog", str(catalog),
                "--commands", "tcp://127.0.0.1:*", "--events", "tcp://127.0.0.1:*", "--log-dir", str(log_dir),
                "--priority", priority]  # fmt: skip
        log_dir.mkdir(parents=True, exist_ok=True)
        self.stderr_path = log_dir / "presenter-stderr.txt"
        with self.stderr_path.open("w", encoding="utf-8") as stderr:  # a file: a full pipe would stall it
            self.process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=stderr, text=True, cwd=ROOT, env=env)
        line = self.process.stdout.readline() if self.process.stdout else ""
        match = READY.match(line)
        if match is None:
            self.process.kill()
            self.process.communicate()
            raise SystemExit(
                f"presenter did not start: {line!r} {self.stderr_path.read_text(encoding='utf-8')[-2000:]}"
            )
        self.commands, self.events = match[1], match[2]

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            self.process.communicate(timeout=60)


class Echo:
    """The raw pyzmq DEALER/ROUTER echo of the same bytes, served by a child process."""

    BODY = b'{"v":1,"id":1,"cmd":"time"}'

    def __init__(self) -> None:
        import zmq

        self.process = subprocess.Popen([sys.executable, "-c", ECHO], stdout=subprocess.PIPE, text=True)
        port = int(self.process.stdout.readline()) if self.process.stdout else 0
        self.context = zmq.Context()
        self.sock = self.context.socket(zmq.DEALER)
        self.sock.setsockopt(zmq.LINGER, 0)
        self.sock.connect(f"tcp://127.0.0.1:{port}")
        self.round_trips(50)  # connect and warm up

    def round_trips(self, samples: int) -> list[float]:
        rtts = []
        for _ in range(samples):
            start = time.perf_counter()
            self.sock.send(self.BODY)
            self.sock.recv()
            rtts.append(time.perf_counter() - start)
        return rtts

    def close(self) -> None:
        self.sock.send(b"quit")
        self.sock.close()
        self.context.term()
        self.process.wait(timeout=30)


def round_trips(client: Any, command: Any, samples: int) -> list[float]:
    rtts = []
    for _ in range(samples):
        start = time.perf_counter()
        client.request(command)
        rtts.append(time.perf_counter() - start)
    return rtts


def interleaved_round_trips(client: Any, echo: Echo, samples: int, block: int = 100) -> dict[str, list[float]]:
    """Echo, `time` and `status` round trips in alternating blocks, so that each ratio compares samples
    taken under the same machine load (a shared machine drifts over seconds)."""
    from protocol import Status, Time

    out: dict[str, list[float]] = {"echo": [], "time": [], "status": []}
    client.request(Time())
    while len(out["echo"]) < samples:
        n = min(block, samples - len(out["echo"]))
        out["echo"] += echo.round_trips(n)
        out["time"] += round_trips(client, Time(), n)
        out["status"] += round_trips(client, Status(), n)
    return out


def stats_ms(values: list[float]) -> dict[str, float]:
    return {"median_ms": statistics.median(values) * 1e3, "p99_ms": percentile(values, 0.99) * 1e3,
            "min_ms": min(values) * 1e3, "p10_ms": percentile(values, 0.10) * 1e3, "max_ms": max(values) * 1e3,
            "n": len(values)}  # fmt: skip


def run_triggers(client: Any, count: int, rng: random.Random) -> dict[str, Any]:
    from protocol import TrialEnd, TrialOnset

    latencies, eligible, first = [], 0, 0
    for index in range(count):
        client.arm("trigger", f"trg-{index}", end_frame=0)
        time.sleep(rng.random() * PERIOD_S)  # a random phase of the refresh
        played = client.play()
        onset = client.wait_event(TrialOnset, timeout_s=5, match=lambda e, i=index: e.trial_id == f"trg-{i}")
        client.wait_event(TrialEnd, timeout_s=5, match=lambda e, i=index: e.trial_id == f"trg-{i}")
        latency = onset.t_flip - played.t_receipt
        latencies.append(latency)
        to_first = latency - (latency // PERIOD_S) * PERIOD_S  # receipt to the first vsync after it
        if to_first >= FIRST_VSYNC_LEAD_S:
            eligible += 1
            first += latency < PERIOD_S
        while client.next_event(0) is not None:
            pass
    return {
        "n": count,
        "latency_ms": stats_ms(latencies),
        "latency_refreshes_median": statistics.median(latencies) / PERIOD_S,
        "latency_refreshes_max": max(latencies) / PERIOD_S,
        "eligible": eligible,
        "on_first_vsync": first,
        "share_first_vsync": first / eligible if eligible else 0.0,
    }


def run_at(client: Any, count: int, rng: random.Random) -> dict[str, Any]:
    from protocol import TrialEnd, TrialOnset

    on_target, errors = 0, []
    for index in range(count):
        if index % 50 == 0:
            client.sync_time(8)
        client.arm("trigger", f"at-{index}", end_frame=0)
        at = client.to_presenter(time.monotonic()) + 0.040 + rng.random() * 0.050
        played = client.play(at=at)
        onset = client.wait_event(TrialOnset, timeout_s=5, match=lambda e, i=index: e.trial_id == f"at-{i}")
        client.wait_event(TrialEnd, timeout_s=5, match=lambda e, i=index: e.trial_id == f"at-{i}")
        on_target += onset.vsync == played.target_vsync and not played.late
        errors.append(abs(onset.t_flip - at))
        while client.next_event(0) is not None:
            pass
    return {"n": count, "on_target": on_target, "share_on_target": on_target / count,
            "max_abs_onset_minus_at_ms": max(errors) * 1e3}  # fmt: skip


def run_soak(
    presenter: Presenter, client: Any, minutes: float, *, loads: bool = True, flood: bool = True
) -> dict[str, Any]:
    from protocol import FrameMissed, StimulusLoaded, TrialEnd, TrialOnset

    seconds = minutes * 60.0
    missed_before = client.status().missed_refreshes
    client.arm("play", "soak", loops=1_000_000)
    client.play()
    onset = client.wait_event(TrialOnset, timeout_s=10, match=lambda e: e.trial_id == "soak")
    flooding = subprocess.Popen([sys.executable, "-c", FLOOD, presenter.commands, str(seconds if flood else 0)],
                                stdout=subprocess.PIPE, text=True)  # fmt: skip
    # The machine's own wake-up jitter over the same minutes: a sleep loop at 60 Hz that wakes 1 ms
    # (the presenter's switch lead) before each vsync; a wake-up later than that is a refresh the
    # presenter could not have made either.
    probe = subprocess.Popen([sys.executable, "-c", PROBE, str(seconds), "0.001", presenter.priority,
                              str(PROBE_STALL_S)], stdout=subprocess.PIPE, text=True)  # fmt: skip
    load_times, cycles, missed_events, missed_at, missed_t = [], 0, 0, [], []
    start = time.monotonic()
    while time.monotonic() - start < seconds:
        cycle_start = time.monotonic()
        if loads:
            client.load("swap")
            loaded = client.wait_event(StimulusLoaded, timeout_s=30, match=lambda e: e.stimulus == "swap")
            load_times.append(time.monotonic() - cycle_start)
            if not loaded.ok:
                raise SystemExit(f"soak: loading 'swap' failed: {loaded.error_message}")
            client.unload("swap")
            cycles += 1
        while (event := client.next_event(max(0.0, cycle_start + 5.0 - time.monotonic()))) is not None:
            if isinstance(event, FrameMissed):
                missed_events += 1
                missed_at.append(round(client.to_local(event.t_flip) - cycle_start, 3))
                missed_t.append(event.t_flip)  # the presenter's clock: this machine's monotonic clock
            if time.monotonic() >= cycle_start + 5.0:
                break
    client.stop()
    end = client.wait_event(TrialEnd, timeout_s=10, match=lambda e: e.trial_id == "soak")
    sent, answered = (int(v) for v in (flooding.communicate(timeout=60)[0].split() or ["0", "0"]))
    summary, _, stall_line = probe.communicate(timeout=60)[0].partition("\n")
    wakeups, late, over, worst = summary.split()
    stalls = sorted(float(t) for t in stall_line.split())
    after, before = STALL_WINDOW_S
    near = sum(bisect.bisect_right(stalls, t + before) > bisect.bisect_left(stalls, t - after) for t in missed_t)
    return {
        "minutes": minutes,
        "refreshes": end.vsync - onset.vsync,
        "missed_refreshes_trial": end.missed_refreshes,
        "missed_refreshes_total": client.status().missed_refreshes - missed_before,
        "frame_missed_events": missed_events,
        "load_unload_cycles": cycles,
        "load_s_median": statistics.median(load_times) if load_times else 0.0,
        "load_s_max": max(load_times) if load_times else 0.0,
        "missed_s_into_cycle": missed_at[:50],
        "status_sent": sent,
        "status_answered": answered,
        "probe_wakeups": int(wakeups),
        "probe_late_1ms": int(late),
        "probe_late_1_refresh": int(over),
        "probe_worst_ms": float(worst) * 1e3,
        "probe_stalls": len(stalls),
        "missed_events_near_probe_stall": near,
    }


def cpu_s(pid: int) -> float:
    """User plus system CPU seconds a process has used (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text(encoding="utf-8").rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def memory_kb(pid: int) -> dict[str, int]:
    """VmRSS and VmHWM (the peak RSS so far) of a process, in kB (Linux /proc)."""
    fields = {}
    for line in Path(f"/proc/{pid}/status").read_text(encoding="utf-8").splitlines():
        key, _, value = line.partition(":")
        if key in ("VmRSS", "VmHWM"):
            fields[key] = int(value.split()[0])
    return fields


def run_flood(presenter: Presenter, client: Any, oversize: int, multipart: int, quiet_s: float) -> dict[str, Any]:
    """The flood case (module docstring): missed refreshes and peak RSS while oversize and multipart
    requests pour in during a trial, after `quiet_s` of the same trial without them (the baseline)."""
    from protocol import FrameMissed, TrialEnd, TrialOnset

    pid = presenter.process.pid
    client.arm("play", "flood", loops=1_000_000)
    client.play()
    onset = client.wait_event(TrialOnset, timeout_s=10, match=lambda e: e.trial_id == "flood")
    quiet = client.status()
    quiet_cpu, quiet_t = cpu_s(pid), time.monotonic()
    while (left := quiet_t + quiet_s - time.monotonic()) > 0:
        client.next_event(min(left, 0.5))
    before = memory_kb(pid)
    missed_before = client.status()
    flood_cpu, flood_t = cpu_s(pid), time.monotonic()
    quiet_share = (flood_cpu - quiet_cpu) / max(1e-9, flood_t - quiet_t)
    flooding = subprocess.Popen([sys.executable, "-c", BIG_FLOOD, presenter.commands, str(oversize), str(multipart)],
                                stdout=subprocess.PIPE, text=True)  # fmt: skip
    peak_rss, missed_events = before["VmRSS"], 0
    while flooding.poll() is None:  # every 50 ms: the presenter's RSS, and the events that came
        peak_rss = max(peak_rss, memory_kb(presenter.process.pid)["VmRSS"])
        sample_at = time.monotonic() + 0.05
        while (event := client.next_event(max(0.0, sample_at - time.monotonic()))) is not None:
            missed_events += isinstance(event, FrameMissed)
            if time.monotonic() >= sample_at:
                break
    out = flooding.communicate(timeout=60)[0].split()
    status_during = client.status()  # the presenter still answers
    flood_cpu, flood_t = cpu_s(pid) - flood_cpu, time.monotonic() - flood_t
    client.stop()
    end = client.wait_event(TrialEnd, timeout_s=10, match=lambda e: e.trial_id == "flood")
    after = memory_kb(presenter.process.pid)
    answered = dict(item.split("=") for item in out[2:])
    return {
        "oversize_sent": oversize,
        "multipart_sent": multipart,
        "send_s": float(out[0]),
        "answered_s": float(out[1]),
        "answered": {key: int(value) for key, value in answered.items()},
        "quiet_s": quiet_s,
        "quiet_refreshes": missed_before.vsync - quiet.vsync,
        "quiet_missed_refreshes": missed_before.missed_refreshes - quiet.missed_refreshes,
        "quiet_cpu_share": quiet_share,
        "flood_refreshes": status_during.vsync - missed_before.vsync,
        "flood_cpu_share": flood_cpu / flood_t,
        "refreshes": end.vsync - onset.vsync,
        "missed_refreshes_trial": end.missed_refreshes,
        "missed_refreshes_total": status_during.missed_refreshes - missed_before.missed_refreshes,
        "frame_missed_events": missed_events,
        "load_average_after": os.getloadavg()[0],
        "rss_mb_before": before["VmRSS"] / 1024,
        "rss_mb_peak_sampled": peak_rss / 1024,
        "rss_mb_after": after["VmRSS"] / 1024,
        "hwm_mb_before": before["VmHWM"] / 1024,
        "hwm_mb_after": after["VmHWM"] / 1024,
    }


def run_peers(
    presenter: Presenter, client: Any, stalled: int = 200, silent: int = 20, events: int = 20_000
) -> dict[str, Any]:
    """The peers case (module docstring): RSS in MB around the stalled-client and silent-subscriber floods."""
    from peer_floods import silent_subscribers, stall

    pid = presenter.process.pid

    def rss_mb() -> float:
        return memory_kb(pid)["VmRSS"] / 1024

    def settled(limit_s: float = 30.0) -> float:  # RSS once it stops falling (the trim runs in a thread)
        last, deadline = rss_mb(), time.monotonic() + limit_s
        while time.monotonic() < deadline:
            client.status()
            time.sleep(0.5)
            now = rss_mb()
            if now >= last - 0.5:
                return now
            last = now
        return last

    result: dict[str, Any] = {"stalled_connections": stalled, "silent_subscribers": silent, "events": events}
    result["stalled_rss_mb_before"] = settled()
    with stall(presenter.commands, stalled):
        client.status()
        result["stalled_rss_mb_during"] = rss_mb()
        dropped_at = time.monotonic()
        while time.monotonic() - dropped_at < 60 and rss_mb() > result["stalled_rss_mb_before"] + 20:
            client.status()  # the heartbeat drops them; the presenter trims once they went
            time.sleep(0.2)
        result["stalled_dropped_s"] = time.monotonic() - dropped_at
        result["stalled_rss_mb_after"] = settled()
    result["silent_rss_mb_before"] = settled()
    with silent_subscribers(presenter.events, silent):
        for _ in range(events):
            client.hello("latency-benchmark")  # each publishes a `log` event
        result["silent_rss_mb_during"] = rss_mb()
    result["silent_rss_mb_after"] = settled()
    return result


def print_peers(p: dict[str, Any]) -> None:
    print(f"stalled: {p['stalled_connections']} connections of 900 KB of a 1 MB frame: RSS "
          f"{p['stalled_rss_mb_before']:.1f} MB before, {p['stalled_rss_mb_during']:.1f} during, "
          f"{p['stalled_rss_mb_after']:.1f} after (dropped within {p['stalled_dropped_s']:.1f} s)")  # fmt: skip
    print(f"silent: {p['silent_subscribers']} subscribers that never read, {p['events']} events: RSS "
          f"{p['silent_rss_mb_before']:.1f} MB before, {p['silent_rss_mb_during']:.1f} during, "
          f"{p['silent_rss_mb_after']:.1f} after they closed")  # fmt: skip


def run(args: argparse.Namespace) -> dict[str, Any]:
    from protocol import PresenterClient

    rng = random.Random(4)
    workdir = Path(args.workdir or tempfile.mkdtemp(prefix="latency-"))
    catalog = write_catalog(workdir / "catalog")
    if args.only_combined:
        return {**machine(args), "combined": run_combined(args, workdir, catalog, rng)}
    presenter = Presenter(
        write_rig(workdir, args.size), catalog, workdir / "logs", args.priority, args.llvmpipe_threads
    )
    result: dict[str, Any] = machine(args)
    try:
        with PresenterClient(presenter.commands, presenter.events, timeout_s=10) as client:
            ready(client, "latency-benchmark")
            if args.only_peers:
                result["peers"] = run_peers(presenter, client)
                client.shutdown()
                return result
            if args.only_flood:
                result["flood"] = run_flood(
                    presenter, client, args.flood_oversize, args.flood_multipart, args.flood_quiet_s
                )
                client.shutdown()
                return result
            echo = Echo()
            try:
                idle = interleaved_round_trips(client, echo, args.round_trips)
                client.arm("play", "rtt", loops=1_000_000)
                client.play()
                playing = interleaved_round_trips(client, echo, args.round_trips)
                client.stop()
            finally:
                echo.close()
            for phase, rtts in (("idle", idle), ("playing", playing)):
                for key in ("echo", "time", "status"):
                    result[f"rtt_{key}_{phase}"] = stats_ms(rtts[key])
            while client.next_event(0.2) is not None:
                pass
            result["triggers"] = run_triggers(client, args.triggers, rng)
            result["at"] = run_at(client, args.at, rng)
            result["soak"] = run_soak(presenter, client, args.minutes, loads=not args.no_loads, flood=not args.no_flood)
            result["flood"] = run_flood(
                presenter, client, args.flood_oversize, args.flood_multipart, args.flood_quiet_s
            )
            client.shutdown()
    finally:
        presenter.close()
    result["combined"] = run_combined(args, workdir, catalog, rng)
    return result


def ready(client: Any, name: str) -> None:
    """Introduce the controller, load the stimuli the cases play and synchronise the clocks."""
    from protocol import StimulusLoaded

    client.hello(name)
    for stimulus in ("play", "trigger"):
        if client.load(stimulus).state == "loading":
            client.wait_event(StimulusLoaded, timeout_s=60, match=lambda e, s=stimulus: e.stimulus == s)
    client.sync_time(16)


def machine(args: argparse.Namespace) -> dict[str, Any]:
    return {"size_px": list(args.size), "refresh_hz": REFRESH_HZ, "cpus": os.cpu_count(), "priority": args.priority,
            "llvmpipe_threads": args.llvmpipe_threads, "load_average": os.getloadavg()[0]}  # fmt: skip


def run_combined(args: argparse.Namespace, workdir: Path, catalog: Path, rng: random.Random) -> dict[str, Any]:
    """The combined case (module docstring): triggers and a soak on a presenter in --combined-mode."""
    from protocol import PresenterClient

    rig = write_rig(workdir, args.size, args.combined_mode)
    presenter = Presenter(rig, catalog, workdir / "logs-combined", args.priority, args.llvmpipe_threads)
    try:
        with PresenterClient(presenter.commands, presenter.events, timeout_s=10) as client:
            ready(client, "latency-benchmark-combined")
            result = {"mode": args.combined_mode, "triggers": run_triggers(client, args.triggers, rng),
                      "soak": run_soak(presenter, client, args.combined_minutes)}  # fmt: skip
            client.shutdown()
    finally:
        presenter.close()
    return result


def combined_targets(result: dict[str, Any]) -> list[tuple[str, str, bool]]:
    c = result["combined"]
    t, soak = c["triggers"], c["soak"]
    return [
        (f">= 99.9% of onsets on the first vsync in {c['mode']} at {result['size_px'][0]}x{result['size_px'][1]}",
         f"{t['share_first_vsync']:.2%} of {t['eligible']}", t["share_first_vsync"] >= 0.999),
        (f"0 missed refreshes in the {soak['minutes']:g}-minute {c['mode']} soak",
         str(soak["missed_refreshes_total"]), soak["missed_refreshes_total"] == 0),
    ]  # fmt: skip


def ratio(result: dict[str, Any], key: str, phase: str) -> float:
    """A command's median round trip over the echo's median measured beside it."""
    return float(result[f"rtt_{key}_{phase}"]["median_ms"] / result[f"rtt_echo_{phase}"]["median_ms"])


def flood_target(result: dict[str, Any]) -> tuple[str, str, bool]:
    f = result["flood"]
    return (f"0 missed refreshes during the flood ({f['oversize_sent']} oversize, {f['multipart_sent']} multipart)",
            str(f["missed_refreshes_total"]), f["missed_refreshes_total"] == 0)  # fmt: skip


def targets(result: dict[str, Any]) -> list[tuple[str, str, bool]]:
    if "flood" not in result:  # --only-combined
        return combined_targets(result)
    if "soak" not in result:  # --only-flood
        return [flood_target(result)]
    period_ms = PERIOD_S * 1e3
    idle, playing = ratio(result, "time", "idle"), ratio(result, "time", "playing")
    return [
        (">= 99.9% of onsets on the first vsync (receipt >= 2 ms before it)",
         f"{result['triggers']['share_first_vsync']:.2%} of {result['triggers']['eligible']}",
         result["triggers"]["share_first_vsync"] >= 0.999),
        ("`at` onsets on the target vsync 100%", f"{result['at']['share_on_target']:.2%} of {result['at']['n']}",
         result["at"]["share_on_target"] == 1.0),
        ("round trip median <= 2x raw echo (time, idle)", f"{idle:.2f}x", idle <= 2.0),
        ("round trip median <= 2x raw echo (time, playing)", f"{playing:.2f}x", playing <= 2.0),
        ("round trip p99 < one refresh while playing (status)", f"{result['rtt_status_playing']['p99_ms']:.2f} ms",
         result["rtt_status_playing"]["p99_ms"] < period_ms),
        (f"0 missed refreshes in the {result['soak']['minutes']:g}-minute soak",
         str(result["soak"]["missed_refreshes_total"]), result["soak"]["missed_refreshes_total"] == 0),
        flood_target(result),
        *combined_targets(result),
    ]  # fmt: skip


def print_flood(f: dict[str, Any]) -> None:
    answered = ", ".join(f"{code} {count}" for code, count in sorted(f["answered"].items()))
    print(f"flood: {f['oversize_sent']} oversize + {f['multipart_sent']} multipart requests sent in {f['send_s']:.1f} s, "
          f"answered ({answered}) within {f['answered_s']:.1f} s; missed {f['missed_refreshes_total']} of "
          f"{f['flood_refreshes']} refreshes (presenter CPU {f['flood_cpu_share']:.0%} of a core)")  # fmt: skip
    print(f"  the same trial for {f['quiet_s']:g} s before it, without the flood: missed {f['quiet_missed_refreshes']} "
          f"of {f['quiet_refreshes']} refreshes (presenter CPU {f['quiet_cpu_share']:.0%} of a core); load average "
          f"{f['load_average_after']:.2f} after")  # fmt: skip
    print(f"  presenter RSS {f['rss_mb_before']:.0f} MB before, {f['rss_mb_peak_sampled']:.0f} MB peak sampled "
          f"every 50 ms, {f['rss_mb_after']:.0f} MB after; VmHWM {f['hwm_mb_before']:.0f} MB before, "
          f"{f['hwm_mb_after']:.0f} MB after")  # fmt: skip


def print_table(result: dict[str, Any]) -> None:
    w, h = result["size_px"]
    mode = "side-by-side" if "flood" in result else result["combined"]["mode"]
    print(f"latency benchmark: paced offscreen {result['refresh_hz']:g} Hz, {mode} {w}x{h}, priority "
          f"{result['priority']}, LP_NUM_THREADS {result['llvmpipe_threads']}, "
          f"{result['cpus']} CPUs (load average {result['load_average']:.2f} at start)")  # fmt: skip
    if "soak" in result:  # not --only-flood
        print_latency(result)
    if "flood" in result:  # not --only-combined
        print_flood(result["flood"])
    if "combined" in result:
        print_combined(result["combined"])
    print("targets:")
    for name, value, met in targets(result):
        print(f"  [{'met' if met else 'NOT met'}] {name}: {value}")


def print_combined(c: dict[str, Any]) -> None:
    t, s = c["triggers"], c["soak"]
    lat = t["latency_ms"]
    print(f"combined ({c['mode']}): triggers ({t['n']}): onset - receipt median {lat['median_ms']:.2f} ms, p99 "
          f"{lat['p99_ms']:.2f}, max {lat['max_ms']:.2f} ms; first vsync {t['on_first_vsync']}/{t['eligible']}")  # fmt: skip
    print(f"  soak {s['minutes']:g} min: missed refreshes {s['missed_refreshes_total']} (in the trial "
          f"{s['missed_refreshes_trial']}), {s['load_unload_cycles']} load/unload cycles, status flood "
          f"{s['status_answered']}/{s['status_sent']} answered; the machine's {s['probe_late_1_refresh']} wake-ups "
          f"> 1 refresh late, {s['probe_stalls']} stalls")  # fmt: skip


def print_latency(result: dict[str, Any]) -> None:
    # min and p10 beside the median: on a virtual machine the echo itself is often bimodal (a fast mode
    # when no CPU had gone idle, a slow one when a wake-up had to bring one back).
    print(f"{'round trip (ms), interleaved blocks':38} {'min':>7} {'p10':>7} {'median':>8} {'p99':>8} {'max':>8} "
          f"{'ratio':>7} {'added':>7}")  # fmt: skip
    for phase in ("idle", "playing"):
        echo = result[f"rtt_echo_{phase}"]
        for key, label in (("echo", "raw pyzmq DEALER/ROUTER echo"), ("time", "time"), ("status", "status")):
            row = result[f"rtt_{key}_{phase}"]
            print(
                f"{label + ', ' + phase:38} {row['min_ms']:7.3f} {row['p10_ms']:7.3f} {row['median_ms']:8.3f} "
                f"{row['p99_ms']:8.3f} {row['max_ms']:8.3f} {ratio(result, key, phase):6.2f}x "
                f"{row['median_ms'] - echo['median_ms']:7.3f}"
            )
    t = result["triggers"]
    lat = t["latency_ms"]
    print(f"triggers ({t['n']}): onset - receipt median {lat['median_ms']:.2f} ms, p99 {lat['p99_ms']:.2f}, "
          f"min {lat['min_ms']:.2f}, max {lat['max_ms']:.2f} ms ({t['latency_refreshes_max']:.2f} refreshes); "
          f"first vsync {t['on_first_vsync']}/{t['eligible']}")  # fmt: skip
    a = result["at"]
    print(
        f"at ({a['n']}): on target {a['on_target']}/{a['n']}, |onset - at| max {a['max_abs_onset_minus_at_ms']:.2f} ms"
    )
    s = result["soak"]
    print(f"soak {s['minutes']:g} min: missed refreshes {s['missed_refreshes_total']} (in the trial {s['missed_refreshes_trial']}), "
          f"{s['load_unload_cycles']} load/unload cycles (load median {s['load_s_median']:.2f} s, max {s['load_s_max']:.2f} s), "
          f"status flood {s['status_answered']}/{s['status_sent']} answered")  # fmt: skip
    print(f"  machine baseline over the soak: a {result['priority']} 60 Hz sleep loop woke > 1 ms late "
          f"{s['probe_late_1ms']} of {s['probe_wakeups']} times, > 1 refresh late {s['probe_late_1_refresh']}, "
          f"worst {s['probe_worst_ms']:.1f} ms")  # fmt: skip
    if "probe_stalls" in s:
        print(f"  it woke > {PROBE_STALL_S * 1e3:g} ms late {s['probe_stalls']} times; of the presenter's "
              f"{s['frame_missed_events']} frame.missed events, {s['missed_events_near_probe_stall']} flipped within "
              f"{STALL_WINDOW_S[0]:g} s after such a stall of the machine")  # fmt: skip


def main() -> int:
    parser = script_parser(
        __file__,
        description=__doc__.split("\n\n")[0],
        examples=[
            ".venv/bin/python benchmarks/latency.py                 # the full run (10-minute soak)",
            ".venv/bin/python benchmarks/latency.py --minutes 1     # a shorter soak",
            ".venv/bin/python benchmarks/latency.py --quick         # for development: fewer of everything",
            ".venv/bin/python benchmarks/latency.py --json          # one JSON object instead of the table",
            ".venv/bin/python benchmarks/latency.py --only-flood    # the flood case alone (about a minute)",
            ".venv/bin/python benchmarks/latency.py --only-peers    # stalled and silent peers alone (under a minute)",
            ".venv/bin/python benchmarks/latency.py --only-combined --quick   # the combined-mode case, short",
            ".venv/bin/python benchmarks/latency.py --size 640x240 --priority realtime --llvmpipe-threads 1",
        ],
    )
    parser.add_argument(
        "--minutes", type=number_in(0.01, 1440, "minutes"), default=10.0, help="soak length (default 10)"
    )
    parser.add_argument("--triggers", type=positive_int, default=1000, help="triggered trials (default 1000)")
    parser.add_argument("--at", type=positive_int, default=200, help="trials started by `play ... at` (default 200)")
    parser.add_argument("--round-trips", type=positive_int, default=2000, help="`time` round trips (default 2000)")
    parser.add_argument("--size", type=size_px(), default=(1536, 576), metavar="WxH",
                        help="framebuffer WxH (default 1536x576, the offscreen rig's)")  # fmt: skip
    parser.add_argument(
        "--priority",
        choices=("normal", "realtime"),
        default="normal",
        help="the presenter's frame thread priority (presenter serve --priority)",
    )
    parser.add_argument(
        "--llvmpipe-threads",
        type=non_negative_int,
        help="LP_NUM_THREADS for the presenter (1: Mesa's software renderer draws on one thread of its own, "
        "beside the frame thread; 0: on the frame thread)",
    )
    parser.add_argument("--quick", action="store_true", help="100 triggers, 50 at, 300 round trips, 0.25-minute soaks")
    parser.add_argument("--no-loads", action="store_true", help="soak without the load/unload cycle (diagnosis)")
    parser.add_argument("--no-flood", action="store_true", help="soak without the status flood (diagnosis)")
    parser.add_argument("--flood-oversize", type=non_negative_int, default=20_000,
                        help="requests of 70,000 bytes in the flood case")  # fmt: skip
    parser.add_argument(
        "--flood-multipart", type=non_negative_int, default=500, help="multipart requests of ~1 MB in the flood case"
    )
    parser.add_argument("--flood-quiet-s", type=number_in(0, 3600, "seconds"), default=15.0,
                        help="the flood case's baseline before it (s)")  # fmt: skip
    parser.add_argument("--only-flood", action="store_true", help="run only the flood case (after loading)")
    parser.add_argument("--only-peers", action="store_true", help="run only the stalled and silent peers case")
    parser.add_argument("--only-combined", action="store_true", help="run only the combined-mode case")
    parser.add_argument("--combined-mode", default="anaglyph",
                        choices=("anaglyph", "row-interleaved", "column-interleaved", "checkerboard"),
                        help="the combined case's output mode (default anaglyph)")  # fmt: skip
    parser.add_argument("--combined-minutes", type=number_in(0.01, 1440, "minutes"), default=2.0,
                        help="the combined case's soak (default 2)")  # fmt: skip
    parser.add_argument("--workdir", help="keep the stimuli and logs here (default: a temporary folder)")
    add_json_option(parser, "print one JSON object instead of the table")
    args = parser.parse_args()
    if args.quick:
        args.triggers, args.at, args.round_trips, args.minutes = 100, 50, 300, min(args.minutes, 0.25)
        args.combined_minutes = min(args.combined_minutes, 0.25)
    result = run(args)
    if args.only_peers:
        if args.json:
            print(json.dumps(result))
        else:
            print_peers(result["peers"])
        return 0
    result["targets"] = [{"target": n, "measured": v, "met": m} for n, v, m in targets(result)]
    if args.json:
        print(json.dumps(result))
    else:
        print_table(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
