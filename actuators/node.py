"""Actuator driver process: chassis commands in, wheel speed set-points out, at a fixed rate."""

from __future__ import annotations

from typing import Any

from actuators.driver import ActuatorDriver
from mermaid_lite.messages import Command, Wheels
from mermaid_lite.node import Output, RobotNode


class ActuatorNode(RobotNode):
    name = "actuator"
    upstream = ("navigation",)

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        timing = self.info.timing
        self.driver = ActuatorDriver(self.robot, timing.actuator_period_s, timing.watchdog_s)
        self._pending: list[Command] = []

    @property
    def inputs(self) -> dict[str, type]:
        return {"command": Command}

    @property
    def period_s(self) -> float:
        return self.info.timing.actuator_period_s

    def on_input(self, name: str, message: Any) -> None:
        self._pending.append(message)

    def step(self, now: float, tick: int) -> list[Output]:
        for command in self._pending:  # received during the last period
            self.driver.command(command, now)
        self._pending.clear()
        out = self.driver.step(now)
        return [("wheels", Wheels(
            tick=tick, t=tick * self.info.timing.tick_s, speeds_rad_s=[float(s) for s in out.speeds_rad_s],
            watchdog=out.watchdog, command_tick=out.command_tick,
        ))]
