"""Behaviours: decide which primitive action drives the robot.

A behaviour is configured in `__init__` and asked every navigation cycle, through `update`,
which action should be in charge now; it does no control work itself. The runtime switches
actions (terminate the old one, initialise the new one) when the answer changes.
"""

from __future__ import annotations

import abc
import numpy as np

from mermaid_lite.config import BallConfig, RobotConfig
from mermaid_lite.messages import RosterEntry
from mermaid_lite.navigation.actions import (DribbleBall, GoToPosture, Hold, InterceptBall,
                                             PrimitiveAction, TrackObject)
from mermaid_lite.navigation.beliefs import Beliefs


class Behaviour(abc.ABC):
    name: str

    @abc.abstractmethod
    def update(self, beliefs: Beliefs) -> PrimitiveAction:
        """The primitive action that should drive the robot now (fast, no control work)."""


class SingleAction(Behaviour):
    """A task done by one primitive action throughout (stabilize, track, idle)."""

    def __init__(self, name: str, action: PrimitiveAction) -> None:
        self.name = name
        self.action = action

    def update(self, beliefs: Beliefs) -> PrimitiveAction:
        return self.action


def behaviour_for(entry: RosterEntry | None, robot: RobotConfig, ball: BallConfig) -> Behaviour:
    """The behaviour that runs a roster entry's task (idle for robots without one)."""
    if entry is not None and entry.task == "stabilize" and entry.goal and entry.goal.pose:
        goal = np.asarray(entry.goal.pose, dtype=float)
        return SingleAction("stabilize", GoToPosture(goal, entry.stabilize, robot))
    if entry is not None and entry.task == "track" and entry.target_start is not None:
        hint = np.asarray(entry.target_start, dtype=float)
        return SingleAction("track", TrackObject(hint, entry.track))
    if entry is not None and entry.task == "intercept":
        return SingleAction("intercept", InterceptBall(entry.intercept, robot, ball))
    if entry is not None and entry.task == "dribble" and entry.goal is not None:
        goal = np.asarray(entry.goal.xy, dtype=float)
        return SingleAction("dribble", DribbleBall(goal, robot, ball))
    return SingleAction("idle", Hold())
