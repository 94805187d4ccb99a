"""An ideal kinematic robot behind the real actuator driver, for closed-loop unit tests.

Navigation runs every 4 driver periods (40 ms); the wheels do exactly what the driver sets,
so the only limits are the driver's (30 rad/s, 22 rad/s^2 per wheel).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from actuators.driver import ActuatorDriver
from mermaid_lite.config import RobotConfig
from mermaid_lite.messages import Command, ObstacleEstimate
from mermaid_lite.navigation.actions import PrimitiveAction
from mermaid_lite.navigation.beliefs import Beliefs
from primitives.kinematics import B, forward_kinematics, wheel_jacobian

ROBOT = RobotConfig()
DRIVER_PERIOD_S = 0.01
NAVIGATION_EVERY = 4


def drive(action: PrimitiveAction, pose: tuple[float, float, float], duration_s: float, *,
          obstacles: Callable[[float], tuple[ObstacleEstimate, ...]] = lambda t: (),
          pose_noise_m: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Run `action` in closed loop; returns times (s) and true poses (x, y, theta) per period."""
    rng = np.random.default_rng(seed)
    J = wheel_jacobian(ROBOT.wheel_angles_rad, ROBOT.wheel_distance_m)
    driver = ActuatorDriver(ROBOT, DRIVER_PERIOD_S, 0.12)
    q, u = np.array(pose, dtype=float), np.zeros(3)
    period = NAVIGATION_EVERY * DRIVER_PERIOD_S
    times, poses = [], []
    for tick in range(round(duration_s / DRIVER_PERIOD_S)):
        t = tick * DRIVER_PERIOD_S
        if tick % NAVIGATION_EVERY == 0:
            seen = q + rng.normal(0.0, pose_noise_m, 3) * (1.0, 1.0, 0.1)
            velocity = np.array([*(B(q[2]) @ u[:2]), u[2]])
            c = action.step(Beliefs(t=t, pose=seen, velocity=velocity, obstacles=obstacles(t)),
                            period)
            driver.command(Command(tick=tick, t=t, kind=c.kind, value=tuple(c.value),
                                   priority=c.priority, period_s=period, action="",
                                   behaviour=""), t)
        u = forward_kinematics(J, ROBOT.wheel_radius_m, driver.step(t).speeds_rad_s)
        for _ in range(10):
            q = q + 0.1 * DRIVER_PERIOD_S * np.array([*(B(q[2]) @ u[:2]), u[2]])
        times.append(t + DRIVER_PERIOD_S)
        poses.append(q)
    return np.array(times), np.array(poses)
