"""Fixed-rate actuator driver: chassis commands to wheel speed set-points (sections 2.2, 3.4).

Navigation hands in velocity or acceleration commands at its own soft rate; the driver runs at
a fixed period and does the conversions itself (section 2.2): it integrates acceleration
commands, and limits every set-point with the saturation of section 3.4 in wheel space.

- state: the chassis velocity set-point u = (vx, vy, omega) (m/s, m/s, rad/s, robot frame);
  the command in use and the time it was handed in (s);
- inputs: `Command`s (robot frame, with a priority mode) and the time `now` of each step (s);
- output: `DriverOutput`, wheel speed set-points J u / r (rad/s, (A1.7)), whether the watchdog
  is braking, and the tick of the command in use;
- parameters: `RobotConfig` (r, L, gamma_i, omega^a_MAX in rad/s, alpha^a_MAX in rad/s^2), the
  period Delta (s) and the watchdog timeout (s).

Each step moves u towards a target while no wheel speed leaves +-omega^a_MAX and no wheel
changes by more than alpha^a_MAX Delta:
- velocity command: the target is the command, speed-saturated with its priority (3.47)-(3.55);
- acceleration command: the command is acceleration-saturated with its priority (3.56) and
  integrated over Delta; the target is that velocity scaled into the speed limits (direction
  kept);
- watchdog (no command handed in for the timeout): the target is rest, reached without priority.
The move is the change target - u; its wheel accelerations, change / Delta, are limited with the
same saturation and the command's priority (3.56), so with no priority u moves along the line to
the target. A prioritised move can leave the speed limits (it is not a convex combination of u
and the target); then the move without priority, which cannot, is made instead.
A command older (by tick) than the one in use is ignored. While braking, no command is in use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from actuators.saturation import saturate
from mermaid_lite.config import RobotConfig
from mermaid_lite.messages import Command, Priority
from primitives.kinematics import wheel_jacobian

_SLACK = 1e-9  # relative float slack when comparing against a limit or a time on the tick grid


@dataclass(frozen=True)
class DriverOutput:
    """Wheel speed set-points of one step."""

    speeds_rad_s: np.ndarray  # one per wheel
    watchdog: bool  # braking because no command was handed in for the timeout
    command_tick: int  # tick of the command in use, -1 if none (also while braking)


class ActuatorDriver:
    """Turns the latest chassis command into wheel speed set-points, one `step` per period."""

    def __init__(self, robot: RobotConfig, period_s: float, watchdog_s: float) -> None:
        if not (period_s > 0.0 and watchdog_s > 0.0):
            raise ValueError("period_s and watchdog_s must be positive")
        self._j = wheel_jacobian(robot.wheel_angles_rad, robot.wheel_distance_m)
        self._r = robot.wheel_radius_m
        self._speed_max = robot.max_wheel_speed_rad_s
        self._accel_max = robot.max_wheel_accel_rad_s2
        self._period = period_s
        self._watchdog_s = watchdog_s
        self._u = np.zeros(3)
        self._cmd: Command | None = None
        self._received = 0.0

    def measured(self, wheel_speeds_rad_s: np.ndarray) -> None:
        """Before the first command, start from the wheel speeds the encoders measure (a robot
        that is already moving is then slowed within the limits, not stopped in one step)."""
        if self._cmd is None:
            chassis = self._r * np.linalg.pinv(self._j) @ np.asarray(wheel_speeds_rad_s)
            self._u = self._limit(chassis, self._speed_max, "none")

    def command(self, cmd: Command, now: float) -> bool:
        """Hand in a command received at `now`; one older than the command in use is ignored."""
        if self._cmd is not None and cmd.tick < self._cmd.tick:
            return False
        self._cmd = cmd
        self._received = now
        return True

    def step(self, now: float) -> DriverOutput:
        """Advance one period, ending at `now`; call once per period."""
        cmd = self._cmd
        watchdog = cmd is not None and now - self._received >= self._watchdog_s * (1.0 - _SLACK)
        if cmd is None or watchdog:
            self._u = self._approach(np.zeros(3), "none")
            return DriverOutput(self._wheels(self._u), watchdog, -1)
        value = np.asarray(cmd.value, dtype=np.float64)
        if cmd.kind == "velocity":
            target = self._limit(value, self._speed_max, cmd.priority)
        else:
            accel = self._limit(value, self._accel_max, cmd.priority)  # (3.56)
            target = self._limit(self._u + self._period * accel, self._speed_max, "none")
        self._u = self._approach(target, cmd.priority)
        return DriverOutput(self._wheels(self._u), False, cmd.tick)

    def _approach(self, target: np.ndarray, priority: Priority) -> np.ndarray:
        """The set-point one period closer to `target`, within both wheel limits."""
        change = target - self._u
        # (3.56) on the wheel accelerations change / Delta, written per period: the saturation
        # is homogeneous, so limiting change to alpha_MAX Delta gives the same scale factors.
        budget = self._accel_max * self._period
        u = self._u + self._limit(change, budget, priority)
        if priority != "none" and np.max(np.abs(self._wheels(u))) > self._speed_max * (1 + _SLACK):
            u = self._u + self._limit(change, budget, "none")  # a convex mix: within the limits
        return u

    def _limit(self, chassis: np.ndarray, limit: float, priority: Priority) -> np.ndarray:
        """A chassis velocity or acceleration scaled so that no wheel exceeds `limit`."""
        phi_v = self._j[:, :2] @ chassis[:2] / self._r  # (3.49)
        phi_omega = self._j[:, 2] * chassis[2] / self._r  # (3.50)
        sat = saturate(phi_v, phi_omega, limit, priority)
        return chassis * np.array([sat.k_linear, sat.k_linear, sat.k_angular])

    def _wheels(self, chassis: np.ndarray) -> np.ndarray:
        return self._j @ chassis / self._r  # (A1.7)
