"""Localisation process: encoders, gyro and fixes in, pose and velocity (world frame) out."""

from __future__ import annotations

from typing import Any

from localisation.estimator import PoseEstimator
from mermaid_lite.messages import Fix, InvalidMessage, Odometry, Pose
from mermaid_lite.node import Output, RobotNode


class LocalisationNode(RobotNode):
    name = "localisation"
    trigger = "sensors/odometry"

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.estimator = PoseEstimator(self.robot, self.info.noise)
        self._tick = 0

    @property
    def inputs(self) -> dict[str, type]:
        return {"sensors/odometry": Odometry, "sensors/fix": Fix}

    def on_input(self, name: str, message: Any) -> None:
        if isinstance(message, Odometry):
            if len(message.wheel_angles_rad) != self.robot.n_wheels:
                raise InvalidMessage(f"{len(message.wheel_angles_rad)} wheel angles, the robot "
                                     f"has {self.robot.n_wheels} wheels")
            self.estimator.odometry(message)
            self._tick = message.tick
        else:
            self.estimator.fix(message)

    def step(self, now: float, tick: int) -> list[Output]:
        if not self.estimator.ready:
            return []
        estimate = self.estimator.estimate()
        return [("pose", Pose(
            tick=self._tick, t=float(estimate.t), pose=_floats(estimate.pose),
            velocity=_floats(estimate.velocity), sigma=_floats(estimate.sigma),
        ))]


def _floats(values: Any) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in values)
    return x, y, z
