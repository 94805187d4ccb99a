"""Behaviours: decide which primitive action drives the robot.

A behaviour is configured in `__init__` and asked every navigation cycle, through `update`,
which action should be in charge now; it does no control work itself. The runtime switches
actions (terminate the old one, initialise the new one) when the answer changes.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import numpy as np

from mermaid_lite.config import RobotConfig
from mermaid_lite.messages import RosterEntry
from mermaid_lite.navigation.actions import GoToPosture, Hold, PrimitiveAction
from mermaid_lite.navigation.beliefs import Beliefs


class Behaviour(abc.ABC):
    name: ClassVar[str]

    @abc.abstractmethod
    def update(self, beliefs: Beliefs) -> PrimitiveAction:
        """The primitive action that should drive the robot now (fast, no control work)."""


class Idle(Behaviour):
    """Stand still."""

    name = "idle"

    def __init__(self) -> None:
        self._hold = Hold()

    def update(self, beliefs: Beliefs) -> PrimitiveAction:
        return self._hold


class Stabilize(Behaviour):
    """Go to a posture and stay there (the `stabilize` task)."""

    name = "stabilize"

    def __init__(self, action: GoToPosture) -> None:
        self._action = action

    def update(self, beliefs: Beliefs) -> PrimitiveAction:
        return self._action


def behaviour_for(entry: RosterEntry | None, robot: RobotConfig) -> Behaviour:
    """The behaviour that runs a roster entry's task (Idle for robots without one)."""
    if entry is not None and entry.task == "stabilize" and entry.goal is not None:
        return Stabilize(GoToPosture(np.asarray(entry.goal, dtype=float), entry.stabilize, robot))
    return Idle()
