"""The demo's controller: clock sync, load every stimulus, trials at random intervals, one fixation dim,
every event checked, results as JSON.

    python examples/controller_demo.py --commands tcp://127.0.0.1:5555 --events tcp://127.0.0.1:5556 \\
        --trials 10 --out results.json

What a task script does, with the checks a lab wants before it trusts a rig: each trial's frames are
all accounted for (a `frame` event for each frame shown, a `frame.missed` naming each frame held too
long or skipped, counts that agree with `trial.end`), and no event was lost (`seq` without gaps).
Half the trials start "now" (at the first vsync after the presenter reads `play`), half at a presenter
time chosen ahead (`play at`). The fixation spot is shown throughout and dimmed during one trial.
Exit status 0 when every trial completed and every event arrived; 1 otherwise, and on a refused command
(one line on stderr). Needs only `protocol` and pyzmq.
"""

import argparse
import json
import random
import sys
import time
from pathlib import Path

from protocol import ClientError, FrameMissed, FrameShown, PresenterClient, StimulusLoaded, TrialEnd, TrialOnset

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--commands", default="tcp://127.0.0.1:5555")
parser.add_argument("--events", default="tcp://127.0.0.1:5556")
parser.add_argument("--trials", type=int, default=10)
parser.add_argument("--stimuli", nargs="*", help="stimulus ids (default: every stimulus the catalog serves)")
parser.add_argument("--seed", type=int, default=1, help="the random intervals' seed")
parser.add_argument("--lead-s", type=float, default=0.1, help="how far ahead a `play at` onset is scheduled")
parser.add_argument("--out", type=Path, default=Path("controller-results.json"))
parser.add_argument("--shutdown", action="store_true", help="shut the presenter down at the end")
args = parser.parse_args()

rng = random.Random(args.seed)
results = []
try:
    with PresenterClient(args.commands, args.events, timeout_s=10.0) as presenter:
        presenter.wait_for_events("demo-controller")  # the event subscription is live before anything happens
        hello = presenter.hello("demo-controller")
        sync = presenter.sync_time(n=16)
        print(
            f"controller: presenter {hello.software!r} on rig {hello.rig!r} at {hello.refresh_hz:g} Hz; clock offset "
            f"{sync.offset_s * 1e3:+.3f} ms (best round trip {sync.round_trip_s * 1e3:.3f} ms)",
            flush=True,
        )
        catalog = {entry.stimulus: entry for entry in presenter.catalog() if entry.ok}
        stimuli = args.stimuli or sorted(catalog)
        for stimulus in stimuli:
            if presenter.load(stimulus).state == "loading":
                loaded = presenter.wait_event(
                    StimulusLoaded, match=lambda e, s=stimulus: e.stimulus == s, timeout_s=300
                )
                if not loaded.ok:
                    sys.exit(f"controller: load {stimulus}: {loaded.error_message}")
        presenter.fixation(visible=True, x=0.0, y=0.0, radius=0.015, dimmed=False)
        order = [stimuli[k % len(stimuli)] for k in range(args.trials)]
        rng.shuffle(order)
        dim_trial = args.trials // 2
        for index, stimulus in enumerate(order):
            trial_id = f"trial-{index + 1:02d}"
            delay_s = rng.uniform(0.2, 0.6)
            time.sleep(delay_s)
            armed = presenter.arm(stimulus, trial_id=trial_id)
            scheduled = index % 2 == 1
            t_trigger = time.monotonic()
            at = sync.to_presenter(t_trigger + args.lead_s) if scheduled else None
            started = presenter.play(trial_id, at=at)
            onset = presenter.wait_event(TrialOnset, match=lambda e, t=trial_id: e.trial_id == t, timeout_s=10)
            dimmed = index == dim_trial
            if dimmed:  # a dimming-detection task: dim the spot 0.3 s into the trial, undim it at the end
                time.sleep(max(0.0, sync.to_local(onset.t_flip) + 0.3 - time.monotonic()))
                presenter.fixation(dimmed=True)
            end = presenter.wait_event(TrialEnd, match=lambda e, t=trial_id: e.trial_id == t, timeout_s=600)
            if dimmed:
                presenter.fixation(dimmed=False)
            shown, positions, hit = set(), set(), set()
            frame_events = 0
            for event in presenter.iter_events(timeout_s=0):  # published before the trial.end, so here already
                if isinstance(event, FrameShown) and event.trial_id == trial_id:
                    frame_events += 1
                    shown.add(event.frame)
                    positions.add(event.position)
                elif isinstance(event, FrameMissed) and event.trial_id == trial_id:
                    hit.update(event.frames)
            frames = set(range(armed.start_frame, armed.end_frame + 1))
            accounted = (shown | hit) == frames and len(positions) == end.frames_shown
            result = {
                "trial_id": trial_id, "stimulus": stimulus, "start": "at" if scheduled else "now",
                "delay_s": round(delay_s, 3), "dimmed": dimmed,
                "trigger_to_onset_ms": round((onset.t_flip - sync.to_presenter(t_trigger)) * 1e3, 3),
                "receipt_to_onset_ms": round((onset.t_flip - onset.t_receipt) * 1e3, 3),
                "onset_error_ms": round((onset.t_flip - started.t_target) * 1e3, 3),
                "late_refreshes": onset.vsync - started.target_vsync,
                "onset_vsync": onset.vsync, "frames": armed.frames, "frames_shown": end.frames_shown,
                "frame_events": frame_events, "missed_refreshes": end.missed_refreshes, "reason": end.reason,
                "accounted": accounted,
            }  # fmt: skip
            results.append(result)
            late = "on target" if onset.vsync == started.target_vsync else f"+{onset.vsync - started.target_vsync} late"
            print(f"controller: {trial_id} {stimulus} ({result['start']}): onset vsync {onset.vsync} ({late}), "
                  f"{end.frames_shown}/{armed.frames} frames, {end.missed_refreshes} missed, {end.reason}"
                  f"{'' if accounted else ' - FRAMES NOT ACCOUNTED FOR'}", flush=True)  # fmt: skip
        gaps = [gap.describe() for gap in presenter.gaps]
        if args.shutdown:
            presenter.shutdown()
except ClientError as exc:  # a refused command, or no reply: one line on stderr, exit status 1
    sys.exit(f"controller: {exc}")

summary = {
    "presenter": {"software": hello.software, "rig": hello.rig, "refresh_hz": hello.refresh_hz},
    "clock": {"offset_ms": round(sync.offset_s * 1e3, 3), "round_trip_ms": round(sync.round_trip_s * 1e3, 3)},
    "trials": results,
    "gaps": gaps,
}
args.out.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
ok = not gaps and all(r["accounted"] and r["reason"] == "completed" for r in results)
print(
    f"controller: {len(results)} trials, {'all events received' if not gaps else f'EVENTS LOST: {gaps}'} -> {args.out}"
)
sys.exit(0 if ok else 1)
