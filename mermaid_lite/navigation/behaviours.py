"""Behaviours: decide which primitive action drives the robot.

A behaviour is configured in `__init__` and asked every navigation cycle, through `update`,
which action should be in charge now; it does no control work itself. The runtime switches
actions (terminate the old one, initialise the new one) when the answer changes.
"""

from __future__ import annotations

import abc
import math

import numpy as np

from mermaid_lite.config import BallConfig, FieldConfig, RobotConfig
from mermaid_lite.messages import RosterEntry
from mermaid_lite.navigation.actions import (AvoidObstacles, DribbleBall, GoToPosture, Hold,
                                             InterceptBall, PrimitiveAction, TrackObject)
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


def behaviour_for(entry: RosterEntry | None, robot: RobotConfig, ball: BallConfig,
                  field: FieldConfig | None = None, camera_range_m: float = math.inf
                  ) -> Behaviour:
    """The behaviour that runs a roster entry's task (idle for robots without one), its
    primitive action wrapped by obstacle avoidance unless the task turns it off; `field` gives
    the interception its walls, `camera_range_m` how far a lost ball could still be seen."""
    if entry is None:
        return SingleAction("idle", Hold())
    action = task_action(entry, robot, ball, field, camera_range_m)
    if action is None:
        return SingleAction("idle", Hold())
    if entry.avoidance.method != "none" and entry.task != "dribble":
        action = AvoidObstacles(action, robot, entry.avoidance.method,
                                entry.avoidance.safety_margin_m)
    return SingleAction(entry.task, action)


def task_action(entry: RosterEntry, robot: RobotConfig, ball: BallConfig,
                field: FieldConfig | None = None, camera_range_m: float = math.inf
                ) -> PrimitiveAction | None:
    """The primitive action that does a task, or None if the entry lacks what it needs."""
    if entry.task in ("stabilize", "avoid") and entry.goal is not None:
        return GoToPosture(entry.goal, entry.stabilize, robot)
    if entry.task == "track" and entry.target_start is not None:
        return TrackObject(np.asarray(entry.target_start, dtype=float), entry.track)
    if entry.task == "intercept":
        return InterceptBall(entry.intercept, robot, ball, field, camera_range_m)
    if entry.task == "dribble" and entry.goal is not None:
        return DribbleBall(np.asarray(entry.goal.xy, dtype=float), robot, ball, entry.avoidance)
    return None
