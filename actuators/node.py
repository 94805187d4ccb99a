"""Actuator driver process: chassis commands in, wheel speed set-points out, at a fixed rate.

It also reads the wheel encoders, to start from the robot's speed when it starts in motion."""

from __future__ import annotations

from typing import Any

import numpy as np

from actuators.driver import ActuatorDriver
from mermaid_lite.messages import Command, InvalidMessage, Odometry, Wheels
from mermaid_lite.node import Output, RobotNode


class ActuatorNode(RobotNode):
    name = "actuator"
    upstream = ("navigation",)

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        timing = self.info.timing
        self.driver = ActuatorDriver(self.robot, timing.actuator_period_s, timing.watchdog_s)
        self._pending: list[Command] = []
        self._odometry: Odometry | None = None
        self._knows_speed = False  # the encoders' speed is in: the driver can start from it

    @property
    def inputs(self) -> dict[str, type]:
        return {"command": Command, "sensors/odometry": Odometry}

    @property
    def period_s(self) -> float:
        return self.info.timing.actuator_period_s

    def on_input(self, name: str, message: Any) -> None:
        if isinstance(message, Command):
            self._pending.append(message)
            return
        if len(message.wheel_angles_rad) != self.robot.n_wheels:
            raise InvalidMessage(f"{len(message.wheel_angles_rad)} wheel angles, the robot has "
                                 f"{self.robot.n_wheels} wheels")
        last, self._odometry = self._odometry, message
        if last is not None and message.t > last.t:  # the encoders' speed, for a start in motion
            self.driver.measured((np.array(message.wheel_angles_rad)
                                  - np.array(last.wheel_angles_rad)) / (message.t - last.t))
            self._knows_speed = True

    def step(self, now: float, tick: int) -> list[Output]:
        if not self._knows_speed:  # the world keeps the wheels' start speeds meanwhile
            return []
        for command in self._pending:  # received during the last period
            self.driver.command(command, now)
        self._pending.clear()
        out = self.driver.step(now)
        return [("wheels", Wheels(
            tick=tick, t=tick * self.info.timing.tick_s, speeds_rad_s=[float(s) for s in out.speeds_rad_s],
            watchdog=out.watchdog, command_tick=out.command_tick,
        ))]
