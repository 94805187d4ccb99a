"""Perception process: camera frames and the robot's pose in, ball and obstacles (world) out."""

from __future__ import annotations

from typing import Any

import numpy as np

from mermaid_lite.messages import (BallEstimate, BallRelative, Camera, ObstacleEstimate,
                                   Percept, Pose)
from mermaid_lite.node import Output, RobotNode
from perception.ball import BallEstimator
from perception.obstacles import ObstacleTracker
from perception.relative import RelativeBall


class PerceptionNode(RobotNode):
    name = "perception"
    upstream = ("localisation",)
    trigger = "pose"

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.ball = BallEstimator(self.info.ball, self.info.noise, self.robot)
        self.relative = RelativeBall(self.info.ball, self.info.noise, self.robot)
        self.obstacles = ObstacleTracker(self.info.noise)
        self._frames: list[Camera] = []
        self._pose: Pose | None = None

    @property
    def inputs(self) -> dict[str, type]:
        return {"sensors/camera": Camera, "pose": Pose}

    def on_input(self, name: str, message: Any) -> None:
        if isinstance(message, Camera):
            self._frames.append(message)
        else:
            self._pose = message

    def step(self, now: float, tick: int) -> list[Output]:
        pose = self._pose
        if pose is None:
            return []
        robot_pose, robot_sigma = np.array(pose.pose), np.array(pose.sigma)
        robot_velocity = np.array(pose.velocity)
        for frame in self._frames:
            detection = np.array(frame.ball[0]) if frame.ball else None
            kicks = self.ball.kicks
            self.ball.update(detection, robot_pose, robot_sigma, frame.t, robot_velocity)
            self.relative.update(detection, frame.t, robot_pose, robot_velocity,
                                 kicked=self.ball.kicks > kicks)
            self.obstacles.update([(np.array(o.position), o.radius) for o in frame.obstacles],
                                  robot_pose, robot_sigma, frame.t)
        self._frames.clear()
        ball = self.ball.estimate(pose.t)
        relative = self.relative.estimate(pose.t, robot_pose, robot_velocity)
        return [("percept", Percept(
            tick=pose.tick, t=pose.t,
            ball=None if ball is None else BallEstimate(
                position=_pair(ball.position), velocity=_pair(ball.velocity),
                acceleration=_pair(ball.acceleration), sigma=float(ball.sigma),
                age_s=float(ball.age_s),
                relative=None if relative is None else BallRelative(
                    offset=_pair(relative.offset), velocity=_pair(relative.velocity),
                    acceleration=_pair(relative.acceleration), sigma=float(relative.sigma))),
            obstacles=[ObstacleEstimate(position=_pair(o.position), velocity=_pair(o.velocity),
                                        radius=float(o.radius))
                       for o in self.obstacles.estimate(pose.t)],
        ))]


def _pair(values: Any) -> tuple[float, float]:
    x, y = (float(v) for v in values)
    return x, y
