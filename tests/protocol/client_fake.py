"""A fake presenter for the client tests: a ROUTER and an XPUB in a thread, speaking the codec.

The test side talks to the fake's thread only through thread-safe handshakes: a queue of the
requests it received, a condition on the topics subscribers asked for (XPUB reports them, so a test
publishes only once a subscriber is really listening), and an inproc PAIR for "publish"/"stop".
A handler decides each answer: a Result (ok reply), an ErrorInfo (error reply), a list of raw reply
bodies (sent in order) or None (no reply at all).
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Iterable
from types import TracebackType

import zmq

from protocol.errors import ValidationError
from protocol.wire import (
    ArmResult,
    BlankResult,
    CatalogResult,
    ErrorInfo,
    ErrorReply,
    Event,
    FixationState,
    HelloResult,
    ListedStimulus,
    LoadResult,
    OkReply,
    PlayResult,
    Request,
    RescanResult,
    Result,
    ShutdownResult,
    StatusResult,
    StopResult,
    TimeResult,
    UnloadResult,
    decode_request,
    encode_event,
    encode_reply,
    error_reply,
)

Answer = Result | ErrorInfo | list[bytes] | None
Handler = Callable[[Request], Answer]

FIXATION = FixationState(visible=True, x=0.25, y=-0.5, radius=0.02, luminance=1.0, dim_luminance=0.3, dimmed=False)
RESULTS: dict[str, Result] = {
    "hello": HelloResult(software="fake 1.0", rig="offscreen", refresh_hz=60.0, t=12.5),
    "time": TimeResult(t=100.25),
    "catalog": CatalogResult(stimuli=(ListedStimulus(stimulus="grasp-01", frames=500, fps=50.0, loaded=False),)),
    "rescan": RescanResult(state="started"),
    "load": LoadResult(stimulus="grasp-01", state="loading"),
    "unload": UnloadResult(stimulus="grasp-01", bytes_freed=166_000_000),
    "arm": ArmResult(
        trial_id=7,
        stimulus="grasp-01",
        start_frame=3,
        end_frame=9,
        frames=7,
        loops=2,
        refreshes_per_frame=1.2,
        total_refreshes=17,
        duration_s=0.28,
        warnings=("resampled: 50 fps on 60 Hz",),
    ),
    "play": PlayResult(
        trial_id=7, t_receipt=100.0, target_vsync=6001, t_target=100.0167, late=True, warnings=("at 99.5 had passed",)
    ),
    "stop": StopResult(trial_id=7, target_vsync=6100),
    "blank": BlankResult(target_vsync=6101),
    "fixation": FIXATION,
    "status": StatusResult(
        state="armed",
        t=101.0,
        vsync=6060,
        refresh_hz=60.0,
        trial_id="t-1",
        stimulus="grasp-01",
        frame=None,
        loaded=("grasp-01",),
        loading=(),
        missed_refreshes=0,
        fixation=FIXATION,
    ),
    "shutdown": ShutdownResult(),
}


def canned(request: Request) -> Answer:
    """The default handler: a fixed, valid result per command."""
    return RESULTS[request.command.CMD]


class FakePresenter:
    """Bind (ephemeral ports unless given), answer with `handler`, publish on request, stop on exit."""

    def __init__(
        self,
        handler: Handler = canned,
        *,
        commands: str = "tcp://127.0.0.1:*",
        events: str = "tcp://127.0.0.1:*",
    ) -> None:
        self.handler = handler
        self._bind = (commands, events)
        self.commands = ""  # the resolved endpoints, once started
        self.events = ""
        self.requests: queue.Queue[Request] = queue.Queue()
        self.refused: queue.Queue[ValidationError] = queue.Queue()
        self._subscribed: set[str] = set()
        self._condition = threading.Condition()
        self._ready = threading.Event()
        self._context = zmq.Context()
        self._control_address = f"inproc://fake-presenter-{id(self)}"
        self._control: zmq.Socket[bytes] | None = None
        self._thread = threading.Thread(target=self._run, name="fake-presenter", daemon=True)
        self._failure: BaseException | None = None

    def __enter__(self) -> FakePresenter:
        self._thread.start()
        if not self._ready.wait(10.0):
            raise RuntimeError(f"fake presenter did not bind {self._bind}: {self._failure!r}")
        if self._failure is not None:
            raise RuntimeError(f"fake presenter failed to start: {self._failure!r}")
        self._control = self._context.socket(zmq.PAIR)
        self._control.connect(self._control_address)
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stop()

    def stop(self) -> None:
        if self._control is not None:
            self._control.send_multipart([b"stop"])
            self._thread.join(10.0)
            self._control.close(linger=0)
            self._control = None
            self._context.term()
        if self._failure is not None:
            raise RuntimeError("the fake presenter's thread failed") from self._failure

    def publish(self, *events: Event) -> None:
        if self._control is None:
            raise RuntimeError("fake presenter not started")
        for event in events:
            topic, body = encode_event(event)
            self._control.send_multipart([b"pub", topic, body])

    def publish_raw(self, *frames: bytes) -> None:
        if self._control is None:
            raise RuntimeError("fake presenter not started")
        self._control.send_multipart([b"pub", *frames])

    def subscribed(self, topics: Iterable[str]) -> bool:
        with self._condition:
            return set(topics) <= self._subscribed

    def wait_subscribed(self, topics: Iterable[str], timeout_s: float = 10.0) -> None:
        wanted = set(topics)
        with self._condition:
            if not self._condition.wait_for(lambda: wanted <= self._subscribed, timeout_s):
                raise AssertionError(f"no subscriber for {sorted(wanted - self._subscribed)} within {timeout_s} s")

    def next_request(self, timeout_s: float = 10.0) -> Request:
        return self.requests.get(timeout=timeout_s)

    def _run(self) -> None:
        try:
            self._serve()
        except BaseException as exc:  # noqa: BLE001 - reported to the test thread by stop()/__enter__
            self._failure = exc
            self._ready.set()

    def _serve(self) -> None:
        router = self._context.socket(zmq.ROUTER)
        xpub = self._context.socket(zmq.XPUB)
        control = self._context.socket(zmq.PAIR)
        sockets = (router, xpub, control)
        try:
            for sock in sockets:
                sock.setsockopt(zmq.LINGER, 0)
            router.bind(self._bind[0])
            xpub.bind(self._bind[1])
            control.bind(self._control_address)
            self.commands = router.getsockopt_string(zmq.LAST_ENDPOINT)
            self.events = xpub.getsockopt_string(zmq.LAST_ENDPOINT)
            poller = zmq.Poller()
            for sock in sockets:
                poller.register(sock, zmq.POLLIN)
            self._ready.set()
            while True:
                ready = dict(poller.poll())
                if router in ready:
                    self._answer(router, router.recv_multipart())
                if xpub in ready:
                    message = xpub.recv()
                    with self._condition:
                        if message[:1] == b"\x01":
                            self._subscribed.add(message[1:].decode("ascii"))
                        self._condition.notify_all()
                if control in ready:
                    frames = control.recv_multipart()
                    if frames[0] == b"stop":
                        return
                    xpub.send_multipart(frames[1:])
        finally:
            for sock in sockets:
                sock.close(linger=0)

    def _answer(self, router: zmq.Socket[bytes], frames: list[bytes]) -> None:
        envelope, body = frames[:-1], frames[-1]
        try:
            request = decode_request(body)
        except ValidationError as exc:
            self.refused.put(exc)
            router.send_multipart([*envelope, encode_reply(error_reply(exc))])
            return
        self.requests.put(request)
        answer = self.handler(request)
        if answer is None:
            return
        if isinstance(answer, list):
            bodies = answer
        elif isinstance(answer, ErrorInfo):
            bodies = [encode_reply(ErrorReply(id=request.id, error=answer))]
        else:
            bodies = [encode_reply(OkReply(id=request.id, result=answer))]
        for reply in bodies:
            router.send_multipart([*envelope, reply])
