"""Navigation process: beliefs from localisation and perception -> runtime -> chassis command."""

from __future__ import annotations

import zlib
from typing import Any

import numpy as np

from mermaid_lite.messages import Command, Percept, Pose
from mermaid_lite.navigation.behaviours import behaviour_for
from mermaid_lite.navigation.beliefs import Beliefs
from mermaid_lite.navigation.runtime import Runtime
from mermaid_lite.node import Output, RobotNode


class NavigationNode(RobotNode):
    name = "navigation"
    upstream = ("localisation", "perception")

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        entry = next(
            (e for e in self.info.robots if e.team == self.team and e.id == self.robot_id), None
        )
        behaviour = behaviour_for(entry, self.robot, self.info.ball, self.info.field,
                                  self.info.noise.camera.range_m)
        self.runtime = Runtime(behaviour, self.info.timing.navigation_period_s)
        self._pose: Pose | None = None
        self._percept: Percept | None = None
        # Seeded, so that a jittered lockstep run stays deterministic.
        self._rng = np.random.default_rng([self.info.seed, zlib.crc32(self.team.encode()),
                                           self.robot_id])

    @property
    def inputs(self) -> dict[str, type]:
        return {"pose": Pose, "percept": Percept}

    @property
    def period_s(self) -> float:
        return self.info.timing.navigation_period_s

    def next_period_s(self) -> float:
        """The soft rate's period, with the configured jitter (never below one world tick)."""
        timing = self.info.timing
        if timing.navigation_jitter_s == 0.0:
            return timing.navigation_period_s
        drawn = self._rng.normal(timing.navigation_period_s, timing.navigation_jitter_s)
        return max(timing.tick_s, float(drawn))

    def on_input(self, name: str, message: Any) -> None:
        if name == "pose":
            self._pose = message
        else:
            self._percept = message

    def step(self, now: float, tick: int) -> list[Output]:
        pose = self._pose
        if pose is None:
            return []
        percept = self._percept
        beliefs = Beliefs(
            t=pose.t,
            pose=np.array(pose.pose),
            velocity=np.array(pose.velocity),
            ball=percept.ball if percept else None,
            obstacles=tuple(percept.obstacles) if percept else (),
        )
        decision = self.runtime.step(beliefs, now)
        command = decision.command
        return [("command", Command(
            tick=pose.tick, t=pose.t, kind=command.kind,
            value=tuple(float(x) for x in command.value), priority=command.priority,
            period_s=decision.period_s, action=decision.action,
            behaviour=self.runtime.behaviour.name, primitive=command.primitive,
            status=decision.status.value, avoiding=command.avoiding,
            markers=command.markers,
        ))]
