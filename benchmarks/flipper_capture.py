"""Capturing a ball at rest with the flippers: where does it end up?

The robot drives straight at a ball at rest (velocity commands through the actuator driver),
the ball a few centimetres off the robot's x axis. One second after the ball is first touched
the robot brakes to rest at the driver's limit. Printed per approach speed and offset, as robot
centre to ball centre along the robot's x axis (R_f = 0.30 m is the front face):
- where the ball was first touched, and where it is while carried;
- whether it is held by the possession measure (within R_f + 3 cm), and how long after the
  first touch it first was;
- where it is and how fast it rolls 2 s after the robot has stopped.

The flippers are the ball's width apart. A ball a little off the axis first meets a flipper
tip, the contact's normal almost across the axis; where the flippers' friction takes the push
(a self-locking wedge: at the default 0.5, a ball up to 1.5-2 cm off), the ball jams between
the tips and the robot pushes it along without it coming in. At 0.2 it slides to the axis.
Pushed in, the ball only stops with the robot at C_rr g, because harder braking lets it roll
off. An active ball handler (--ball-handler-speed, not the thesis' robot) turns that friction
into a pull: its rollers bring in the balls that wedge, and hold the ball as the robot brakes.
World only (MuJoCo, truth): no processes and no pass/fail.

    .venv/bin/python benchmarks/flipper_capture.py [--rolling-resistance 0.0036] \
        [--flipper-gap 0.22] [--flipper-friction 0.5] [--flipper-tip-length 0.006] \
        [--flipper-tip-friction 0.2] [--ball-handler-speed 1.0] [--speeds 0.05 0.5 1 2]
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import msgspec
import numpy as np

from actuators.driver import ActuatorDriver
from mermaid_lite.config import BallConfig, FieldConfig, NoiseConfig, RobotConfig, TimingConfig
from mermaid_lite.messages import Command, Truth
from mermaid_lite.scenario import BallStart, InterceptParams, RobotStart
from primitives.kinematics import B
from world.sim import RobotEntry, World

SPEEDS_M_S = (0.05, 0.1, 0.2, 0.3, 0.5)
OFFSETS_M = (0.0, 0.005, 0.01, 0.015, 0.02, 0.04)
BALL_AHEAD_M = 0.6  # ball centre ahead of the robot's centre at the start
CARRY_S = 1.0  # pushing on after the first touch
SETTLE_S = 2.0  # after the robot has stopped
REST_M_S = 1e-3  # the robot has stopped


@dataclass(frozen=True)
class Capture:
    """Ball centre along the robot's x axis (m) at the first touch, while carried and at the
    end; whether it was held while carried, and how long after the first touch it first was
    (s); its speed at the end (m/s)."""

    touched_m: float
    carried_m: float
    held: bool
    held_after_s: float | None
    final_m: float
    rolling_m_s: float


def ball_in_robot_frame(truth: Truth) -> np.ndarray:
    """(x, y) of the ball's centre in the robot's frame (m)."""
    robot, ball = truth.robots[0], truth.ball
    assert ball is not None
    x, y, theta = robot.pose
    return np.asarray(B(theta).T @ (np.array(ball.position) - np.array([x, y])))


def capture(speed_m_s: float, offset_m: float, ball: BallConfig, robot: RobotConfig
            ) -> Capture | None:
    """One approach; None if the robot never touched the ball."""
    timing = TimingConfig()
    world = World(FieldConfig(), ball, [RobotEntry("blue", 1, robot, RobotStart(pose=(0, 0, 0)))],
                  BallStart(position=(BALL_AHEAD_M, offset_m)), [], NoiseConfig(), timing, seed=0)
    driver = ActuatorDriver(robot, timing.actuator_period_s, watchdog_s=math.inf)
    approach_s = 2.0 * BALL_AHEAD_M / speed_m_s + 1.0  # ample: the ball is touched well before
    touched = carried = stopped_at = held_at = None
    held_within = robot.ball_holding_distance_m + InterceptParams().possession_margin_m
    while stopped_at is None or world.t < stopped_at + SETTLE_S:
        truth = world.truth()
        q = ball_in_robot_frame(truth)
        if touched is None and truth.robots[0].ball_contact:
            touched = (world.t, q)
        if touched is not None and held_at is None and carried is None and q[0] <= held_within:
            held_at = world.t - touched[0]
        if touched is None and world.t > approach_s:
            return None
        pushing = touched is None or world.t < touched[0] + CARRY_S
        if carried is None and not pushing:
            carried = q
        if (carried is not None and stopped_at is None
                and math.hypot(*truth.robots[0].velocity[:2]) < REST_M_S):
            stopped_at = world.t
        value = (speed_m_s, 0.0, 0.0) if pushing else (0.0, 0.0, 0.0)
        driver.command(Command(tick=world.tick, t=world.t, kind="velocity", value=value,
                               period_s=timing.tick_s, action="capture", behaviour="benchmark"),
                       world.t)
        world.set_wheel_setpoints("blue", 1, driver.step(world.t).speeds_rad_s)
        world.advance()
    assert touched is not None and carried is not None and truth.ball is not None
    return Capture(float(touched[1][0]), float(carried[0]),
                   bool(carried[0] <= held_within), held_at, float(q[0]),
                   math.hypot(*truth.ball.velocity))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rolling-resistance", type=float, default=0.0036,
                        help="the ball's C_rr (default: section 7.4's ball, 0.0036)")
    parser.add_argument("--flipper-friction", type=float, default=RobotConfig().flipper_friction,
                        help="the flippers' sliding friction on the ball (default: the "
                             "robot's, %(default)s)")
    parser.add_argument("--flipper-gap", type=float, default=RobotConfig().flipper_gap_m,
                        help="between the flippers' inner faces (m; default: the robot's, "
                             "%(default)s, the ball's diameter)")
    parser.add_argument("--flipper-tip-length", type=float,
                        default=RobotConfig().flipper_tip_length_m,
                        help="length (m) of the flippers' smooth tips, 0 for none (default: "
                             "the robot's, %(default)s)")
    parser.add_argument("--flipper-tip-friction", type=float,
                        default=RobotConfig().flipper_tip_friction,
                        help="the smooth tips' sliding friction (default: %(default)s)")
    parser.add_argument("--ball-handler-speed", type=float,
                        default=RobotConfig().ball_handler_speed_m_s,
                        help="the active ball handler's roller speed (m/s), 0 for passive "
                             "flippers (default: the robot's, %(default)s)")
    parser.add_argument("--speeds", type=float, nargs="+", default=SPEEDS_M_S, metavar="V",
                        help="approach speeds (m/s; default: %(default)s)")
    args = parser.parse_args()
    ball = msgspec.structs.replace(BallConfig(), rolling_resistance=args.rolling_resistance)
    robot = RobotConfig(flipper_gap_m=args.flipper_gap, flipper_friction=args.flipper_friction,
                        flipper_tip_length_m=args.flipper_tip_length,
                        flipper_tip_friction=args.flipper_tip_friction,
                        ball_handler_speed_m_s=args.ball_handler_speed)
    print(f"ball C_rr {ball.rolling_resistance}, flippers {robot.flipper_gap_m} m apart, "
          f"friction {robot.flipper_friction}, "
          f"tips {robot.flipper_tip_length_m} m at {robot.flipper_tip_friction}, "
          f"ball handler {robot.ball_handler_speed_m_s} m/s; "
          f"x: robot centre to ball centre (m), R_f {robot.ball_holding_distance_m} m")
    print("speed m/s  offset cm  touched x  carried x  held  after s  end x  rolling m/s")
    for speed in args.speeds:
        for offset in OFFSETS_M:
            c = capture(speed, offset, ball, robot)
            if c is None:
                print(f"{speed:9.2f}  {100 * offset:9.1f}  never touched")
                continue
            after = "-" if c.held_after_s is None else f"{c.held_after_s:.2f}"
            print(f"{speed:9.2f}  {100 * offset:9.1f}  {c.touched_m:9.3f}  {c.carried_m:9.3f}  "
                  f"{'yes' if c.held else 'no':>4}  {after:>7}  {c.final_m:5.3f}  "
                  f"{c.rolling_m_s:11.3f}")


if __name__ == "__main__":
    main()
