"""The MeRMaID-like runtime: one behaviour picks the primitive action that drives the robot.

Exactly one primitive action is in charge at a time. Every cycle the runtime measures the real
period T since the previous cycle (the primitive actions run under a soft real-time
constraint, section 2.2) and hands it to the action.
"""

from __future__ import annotations

from dataclasses import dataclass

from mermaid_lite.navigation.actions import ChassisCommand, PrimitiveAction, Status
from mermaid_lite.navigation.behaviours import Behaviour
from mermaid_lite.navigation.beliefs import Beliefs


@dataclass(frozen=True)
class Decision:
    command: ChassisCommand
    period_s: float  # T measured for this cycle
    action: str
    status: Status


class Runtime:
    def __init__(self, behaviour: Behaviour, nominal_period_s: float) -> None:
        self.behaviour = behaviour
        self.nominal_period_s = nominal_period_s
        self.active: PrimitiveAction | None = None
        self._last_now: float | None = None

    def step(self, beliefs: Beliefs, now: float) -> Decision:
        """One navigation cycle at time `now` (seconds on the navigation process' clock)."""
        elapsed = None if self._last_now is None else now - self._last_now
        period = elapsed if elapsed is not None and elapsed > 0.0 else self.nominal_period_s
        self._last_now = now
        action = self.behaviour.update(beliefs)
        if action is not self.active:
            if self.active is not None:
                self.active.terminate()
            action.initialise(beliefs)
            self.active = action
        command = action.step(beliefs, period)
        return Decision(command, period, action.name, self.behaviour.status(action))
