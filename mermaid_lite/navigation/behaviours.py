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
                                             InterceptBall, PrimitiveAction, Status,
                                             TrackObject)
from mermaid_lite.navigation.beliefs import Beliefs
from mermaid_lite.scenario import DribbleTaskParams
from primitives.dribbling import between_flippers


class Behaviour(abc.ABC):
    name: str

    @abc.abstractmethod
    def update(self, beliefs: Beliefs) -> PrimitiveAction:
        """The primitive action that should drive the robot now (fast, no control work)."""

    def status(self, action: PrimitiveAction) -> Status:
        """The task's outcome so far, after `action` (the one in charge) has stepped: by
        default the action's own."""
        return action.status()


class SingleAction(Behaviour):
    """A task done by one primitive action throughout (stabilize, track, idle)."""

    def __init__(self, name: str, action: PrimitiveAction) -> None:
        self.name = name
        self.action = action

    def update(self, beliefs: Beliefs) -> PrimitiveAction:
        return self.action


class DribbleAndRecover(Behaviour):
    """Dribble the ball to its goal (4.3) and, when it has got out of reach, get it back first.

    The thesis' dribbling corrects small slips itself (the recovery of 4.51 closes on a ball in
    front of the flippers), but not a ball beside the robot or well away from it: turning hard
    about it, the robot swept it off with a flipper (the dribble batch's run 10, into a goal),
    or chased it round the field. Not in the thesis: a ball estimated out of reach (outside
    the flippers' angle or farther than the task's recover_reach_m from the face,
    `between_flippers`) for longer than the task's lost_after_s is intercepted (4.1-4.2:
    approach, closing law and hold); once the robot has braked with it, the dribble starts
    again. A slip in front of the flippers is left to the dribble: the interception, which
    knows nothing of the ball's clearance, would push it on while it brakes (run 49: into an
    obstacle). Recovering is not the task's success.
    """

    name = "dribble"

    def __init__(self, dribble: PrimitiveAction, recover: PrimitiveAction, robot: RobotConfig,
                 task: DribbleTaskParams) -> None:
        self.dribble, self.recover = dribble, recover
        self._robot, self._task = robot, task
        self._active = dribble
        self._out_since: float | None = None  # when the ball was last seen leaving reach

    def update(self, beliefs: Beliefs) -> PrimitiveAction:
        if self._active is self.recover:
            if self.recover.status() is Status.SUCCESS:
                self._active, self._out_since = self.dribble, None
            return self._active
        ball = beliefs.ball  # unseen: no evidence that it got away, the dribble waits for it
        within_reach = ball is None or bool(between_flippers(
            beliefs.pose, ball.position, self._robot, self._task.recover_reach_m))
        if within_reach:
            self._out_since = None
        elif self._out_since is None:
            self._out_since = beliefs.t
        elif beliefs.t - self._out_since > self._task.lost_after_s:
            self._active = self.recover
        return self._active

    def status(self, action: PrimitiveAction) -> Status:
        return Status.RUNNING if action is self.recover else action.status()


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
    if entry.task != "dribble":  # the dribble steers the ball round obstacles itself (5.5)
        return SingleAction(entry.task, _avoiding(action, entry, robot))
    if not entry.dribble.recover:
        return SingleAction(entry.task, action)
    recover = InterceptBall(entry.intercept, robot, ball, field, camera_range_m)
    return DribbleAndRecover(action, _avoiding(recover, entry, robot), robot, entry.dribble)


def _avoiding(action: PrimitiveAction, entry: RosterEntry, robot: RobotConfig
              ) -> PrimitiveAction:
    """The action wrapped by the entry's obstacle avoidance, unless it turns it off."""
    if entry.avoidance.method == "none":
        return action
    return AvoidObstacles(action, robot, entry.avoidance.method, entry.avoidance.safety_margin_m)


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
