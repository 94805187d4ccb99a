"""Physics real-time factor of the World: 1 robot + ball, and 10 robots + ball.

Each robot drives a circle through its wheel set-points (so every wheel contact slides along its
axle and every motor works), the ball rolls; the factor is simulated time over the wall time of
`World.advance()` alone (no sensors, no truth). Prints the figures; no pass/fail.

    .venv/bin/python benchmarks/physics.py [--seconds 10]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from mermaid_lite.config import BallConfig, FieldConfig, NoiseConfig, RobotConfig, TimingConfig
from mermaid_lite.scenario import BallStart, RobotStart
from primitives.kinematics import inverse_kinematics, wheel_jacobian
from world.sim import RobotEntry, World

DEFAULT_SIMULATED_S = 10.0
CIRCLE_TWIST = np.array([1.0, 0.0, 1.0])  # vx (m/s), vy (m/s), omega (rad/s): a 1 m circle
ROBOT_SPACING_M = 3.0
BALL_START = BallStart(position=(0.0, -5.0), velocity=(2.0, 0.5))


def robots(n: int, config: RobotConfig) -> list[RobotEntry]:
    """n robots on a grid, two teams, each already on its circle."""
    entries = []
    for k in range(n):
        x = (k % 5 - 2) * ROBOT_SPACING_M
        y = (k // 5) * ROBOT_SPACING_M
        team = "blue" if k % 2 == 0 else "yellow"
        start = RobotStart(team=team, id=k + 1, pose=(x, y, 0.0), velocity=tuple(CIRCLE_TWIST))
        entries.append(RobotEntry(team, k + 1, config, start))
    return entries


def real_time_factor(n_robots: int, simulated_s: float) -> float:
    config, timing = RobotConfig(), TimingConfig()
    entries = robots(n_robots, config)
    world = World(FieldConfig(), BallConfig(), entries, BALL_START, [], NoiseConfig(), timing,
                  seed=0)
    speeds = inverse_kinematics(
        wheel_jacobian(config.wheel_angles_rad, config.wheel_distance_m),
        config.wheel_radius_m, CIRCLE_TWIST)
    ticks = math.ceil(simulated_s / timing.tick_s)
    start = time.perf_counter()
    for _ in range(ticks):
        for entry in entries:
            world.set_wheel_setpoints(entry.team, entry.id, speeds)
        world.advance()
    return world.t / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=DEFAULT_SIMULATED_S,
                        help="simulated time per case (s)")
    args = parser.parse_args()
    for n in (1, 10):
        rtf = real_time_factor(n, args.seconds)
        print(f"{n:2d} robot(s) + ball: {rtf:6.1f} x real time")


if __name__ == "__main__":
    main()
