"""The smallest experiment controller: connect, synchronise clocks, load, play one trial, wait for its end.

    python examples/controller_minimal.py grasp-01                     # a presenter on this machine
    python examples/controller_minimal.py grasp-01 --commands tcp://rig:5555 --events tcp://rig:5556

Needs only the `protocol` package and pyzmq. Every presenter time is read on this machine's clock. A command
the presenter refuses (a stimulus whose frame rate the rig cannot show, say) ends it with that one line on
stderr and exit status 1.
"""

import argparse
import sys

from protocol import ClientError, PresenterClient, StimulusLoaded, TrialEnd, TrialOnset

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("stimulus", help="a stimulus id in the presenter's catalog")
parser.add_argument("--commands", default="tcp://127.0.0.1:5555")
parser.add_argument("--events", default="tcp://127.0.0.1:5556")
args = parser.parse_args()

try:
    with PresenterClient(args.commands, args.events) as presenter:
        presenter.wait_for_events("controller-minimal")  # hello, until events are received
        sync = presenter.sync_time(n=16)  # offset of the presenter's clock, best of 16 round trips
        if presenter.load(args.stimulus).state == "loading":
            loaded = presenter.wait_event(StimulusLoaded, match=lambda e: e.stimulus == args.stimulus, timeout_s=60)
            if not loaded.ok:
                sys.exit(f"controller_minimal: load {args.stimulus}: {loaded.error_message}")
        presenter.arm(args.stimulus, trial_id="trial-1")
        started = presenter.play("trial-1")  # onset at the first vsync after the presenter reads it
        onset = presenter.wait_event(TrialOnset, timeout_s=10)
        end = presenter.wait_event(TrialEnd, timeout_s=600)
        print(
            f"trial-1: onset at {sync.to_local(onset.t_flip):.4f} s on this clock (vsync {onset.vsync}), "
            f"{end.frames_shown} frames shown, {end.missed_refreshes} missed refreshes, {end.reason}"
        )
except ClientError as exc:  # a refused command, or no reply: one line on stderr, exit status 1
    sys.exit(f"controller_minimal: {exc}")
