"""The service's status line for an output that shows one (a window output's mirror window): each line
describes the refresh about to be presented, counts missed refreshes from the core's events, and is
throttled on presenter time. No GL, no sockets, scripted time."""

from __future__ import annotations

from dataclasses import dataclass, field

from presenter.gpu.stereo_plan import StereoPlan
from presenter.output.status_line import StatusDisplay
from presenter.service.server import Service
from protocol import wire as msg
from tests.presenter.service.fakes import FakeOutput, FakeTransport
from tests.presenter.service.test_paced_loop import make_service, no_wall_clock

__all__ = ["no_wall_clock"]  # the loop must not read the machine's clock here either


@dataclass
class StatusOutput(FakeOutput):
    """A fake output with a status line: what each present showed, with the line it had."""

    shows_status: bool = True
    line: str = ""
    lines: list[str] = field(default_factory=list)
    showed: list[tuple[StereoPlan | None, str]] = field(default_factory=list)

    def show_status(self, line: str) -> None:
        self.line = line
        self.lines.append(line)

    def present(self) -> None:
        super().present()
        self.showed.append((self.presented[-1], self.line))


def refresh_until(service: Service, transport: FakeTransport, kind: type[msg.Event], limit: int = 200) -> None:
    for _ in range(limit):
        service.refresh()
        if transport.of(kind):
            return
    raise AssertionError(f"no {kind.TOPIC} within {limit} refreshes")


def test_each_line_describes_the_refresh_it_is_presented_with_and_counts_missed_refreshes() -> None:
    output = StatusOutput()
    assert isinstance(output, StatusDisplay)
    service, transport, _ = make_service(0.004, output=output)  # after a first refresh
    assert service.status_feed is not None
    assert output.lines == ["blank  idle  missed 0"]
    transport.send(msg.Arm(stimulus="tp", trial_id="e"), request_id=1)
    transport.send(msg.Play(), request_id=2)
    refresh_until(service, transport, msg.TrialOnset)
    service.refresh()
    service.refresh()
    output.draw_s = 0.040  # the frame drawn ahead takes past two refreshes: one refresh is missed
    service.refresh()
    output.draw_s = 0.004
    refresh_until(service, transport, msg.TrialEnd)
    for _ in range(10):
        service.refresh()
    assert len(transport.of(msg.FrameMissed)) == 1
    playing = [line for line in output.lines if "trial e  playing" in line]
    assert playing and playing[0] == "tp  frame 0  trial e  playing  missed 0"
    assert any(line.endswith("missed 1") and "trial e" in line for line in output.lines)
    assert output.lines[-1] == "blank  idle  missed 1"  # the trial ended (blank): the misses stay counted
    # A line given in a refresh describes the image that refresh presented.
    given = 0
    for index, (plan, line) in enumerate(output.showed):
        if line != (output.showed[index - 1][1] if index else ""):
            given += 1
            if "frame" in line and plan is not None and plan.left is not None:
                assert line.startswith(f"tp  frame {plan.left.frame}  "), (index, line, plan)
    assert given == len(output.lines)
    # Counters are throttled to 10 a second of presenter time: fewer lines than refreshes while playing.
    assert len(playing) < 20


def test_an_output_without_a_status_line_gets_none() -> None:
    service, _, _ = make_service(output=FakeOutput())
    assert service.status_feed is None
    hidden, _, _ = make_service(output=StatusOutput(shows_status=False))  # a window output without a mirror
    assert hidden.status_feed is None
