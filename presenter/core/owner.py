"""Whose trial it is: the controller that armed a trial owns it, and what another controller may do.

    a = Controller(key=b"\x00\x80\x00\x00\x29", name="task-a")     # key: the connection (routing id)
    core.arm("grasp-01", trial_id="A1", by=a)
    core.play(by=b)                     # CoreError not_owner: 'A1' belongs to controller 'task-a'
    core.play("A1", by=b)               # naming the trial plays it, from any controller

A controller is known by its connection (`key`, the transport's routing id, so two controllers that
give the same `hello` name stay apart) and shown by the name it gave in `hello`. The rules, which
`PresenterCore` applies and PROTOCOL.md states for controllers:

- `play`, `stop` and `blank` act on another controller's armed or playing trial only when they name
  it (`trial_id`); without it they are refused `not_owner`, naming the owner;
- `arm` over another controller's armed trial is refused `busy` unless the rig allows takeover;
- a command the presenter itself gives (`by=None`: shutdown, the self-test) may do anything, and a
  trial armed that way belongs to no one.

A controller that reconnects (a new socket after a timeout) is a new connection: it names its trial
to go on with it, and a refusal says so, naming both connections (its routing id and the owner's), since
the two give the same name. This is about which trial a command means, not about security (CURVE is that).
"""

from __future__ import annotations

from dataclasses import dataclass

from presenter.core.errors import NOT_OWNER, CoreError
from presenter.core.frame_plan import TrialId

__all__ = ["Controller", "check_owner"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Controller:
    """Who sent a command: its connection (`key`) and the name it gave in `hello` ("" if none)."""

    key: bytes
    name: str = ""

    def describe(self, asker: Controller | None = None) -> str:
        """The controller by its name and its connection, for messages to `asker` (another connection):
        "controller 'task-a' (connection 00800029)", or, where the asker gave the same `hello` name (a
        controller that reconnected), "controller 'task' on another connection (routing id 00800029;
        yours is 0080002a)"; an unnamed one by its connection alone."""
        if not self.name:
            return f"a controller that gave no hello name (connection {self.key.hex()})"
        if asker is not None and asker.name == self.name and not asker.same(self):
            return (f"controller {self.name!r} on another connection (routing id {self.key.hex()}; yours is "
                    f"{asker.key.hex()})")  # fmt: skip
        return f"controller {self.name!r} (connection {self.key.hex()})"

    def same(self, other: Controller | None) -> bool:
        """The same connection (a name can be given twice; a connection is one controller)."""
        return other is not None and other.key == self.key


def check_owner(what: str, trial_id: TrialId, owner: Controller | None, *, by: Controller | None,
                named: TrialId | None) -> None:  # fmt: skip
    """Refuse (`not_owner`) `what` on the trial `trial_id` of `owner` by another controller that did
    not name it; a trial of no one, or a command of the presenter's own (`by` None), passes."""
    if owner is None or by is None or owner.same(by) or named == trial_id:
        return
    verb = what.split()[0]
    reconnected = (f"; a controller that reconnects gets a new connection: {verb} it by naming it (trial_id "
                   f"{trial_id!r}), or wait for its end") if owner.name and owner.name == by.name else ""  # fmt: skip
    raise CoreError(
        f"{what}: trial {trial_id!r} belongs to {owner.describe(by)}, which armed it; another connection "
        f"may {verb} it only by naming it (trial_id {trial_id!r}){reconnected}",
        code=NOT_OWNER,
    )
