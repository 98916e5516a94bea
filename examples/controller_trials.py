"""A controller that runs a trial list (CSV) and writes its own results (CSV), as a task script would.

    python examples/controller_trials.py examples/trials.csv --out results.csv

The trial list has the columns `trial_id`, `stimulus`, `delay_s` (the pause before the trial) and
`dim_after_s` (optional: dim the fixation spot that many seconds after the onset, then undim it at
the end, as in a dimming-detection task). Each trial is triggered at a presenter time chosen a little
ahead (`play at`), so the onset lands on a known vsync. The results have one row per trial: the times
on this machine's clock (trigger, onset), the onset's lateness against its target in ms, the frames
shown, the missed refreshes and how the trial ended. A refused command (an `arm` of a stimulus whose rate
the rig cannot show, say) ends it with that one line on stderr and exit status 1, nothing written. Needs
only `protocol` and pyzmq.
"""

import argparse
import csv
import sys
import time
from pathlib import Path

from protocol import ClientError, PresenterClient, StimulusLoaded, TrialEnd, TrialOnset

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("trials", type=Path, help="the trial list (CSV)")
parser.add_argument("--out", type=Path, default=Path("results.csv"), help="the results (CSV)")
parser.add_argument("--commands", default="tcp://127.0.0.1:5555")
parser.add_argument("--events", default="tcp://127.0.0.1:5556")
parser.add_argument("--lead-s", type=float, default=0.05, help="how far ahead each onset is scheduled")
args = parser.parse_args()

with args.trials.open(newline="", encoding="utf-8") as handle:
    trials = list(csv.DictReader(handle))

results = []
try:
    with PresenterClient(args.commands, args.events) as presenter:
        presenter.wait_for_events("controller-trials")
        sync = presenter.sync_time(n=16)
        for stimulus in sorted({trial["stimulus"] for trial in trials}):
            if presenter.load(stimulus).state == "loading":
                loaded = presenter.wait_event(
                    StimulusLoaded, match=lambda e, s=stimulus: e.stimulus == s, timeout_s=120
                )
                if not loaded.ok:
                    sys.exit(f"controller_trials: load {stimulus}: {loaded.error_message}")
        presenter.fixation(visible=True, dimmed=False)
        for trial in trials:
            time.sleep(float(trial["delay_s"]))
            presenter.arm(trial["stimulus"], trial_id=trial["trial_id"])
            trigger_local = time.monotonic()
            started = presenter.play(trial["trial_id"], at=sync.to_presenter(trigger_local + args.lead_s))
            onset = presenter.wait_event(TrialOnset, match=lambda e, t=trial: e.trial_id == t["trial_id"], timeout_s=10)
            if trial.get("dim_after_s"):
                time.sleep(max(0.0, sync.to_local(onset.t_flip) + float(trial["dim_after_s"]) - time.monotonic()))
                presenter.fixation(dimmed=True)
            end = presenter.wait_event(TrialEnd, match=lambda e, t=trial: e.trial_id == t["trial_id"], timeout_s=600)
            presenter.fixation(dimmed=False)
            results.append({
                "trial_id": trial["trial_id"], "stimulus": trial["stimulus"],
                "t_trigger_local": f"{trigger_local:.6f}", "t_onset_local": f"{sync.to_local(onset.t_flip):.6f}",
                "onset_late_ms": f"{1000 * (onset.t_flip - started.t_target):.3f}", "onset_vsync": onset.vsync,
                "target_vsync": started.target_vsync, "frames_shown": end.frames_shown,
                "missed_refreshes": end.missed_refreshes, "reason": end.reason,
            })  # fmt: skip
            print(
                f"{trial['trial_id']}: onset vsync {onset.vsync} (target {started.target_vsync}), "
                f"{end.frames_shown} frames, {end.missed_refreshes} missed, {end.reason}"
            )
except ClientError as exc:  # a refused command, or no reply: one line on stderr, exit status 1
    sys.exit(f"controller_trials: {exc}")

with args.out.open("w", newline="", encoding="utf-8") as handle:
    writer = csv.DictWriter(handle, fieldnames=list(results[0]))
    writer.writeheader()
    writer.writerows(results)
print(f"{len(results)} trials -> {args.out}")
