"""How fast mode optimal's receding-horizon approach solves, tick after tick.

From Table 4's start it steps `primitives.intercept_optimal.RecedingApproach` (cold at the
first tick, then warm from the last solution, primal and dual), moving the robot along its own
solution by one navigation period each time and rolling the ball on by the model of 4.1. It
prints each solve's wall time, IPOPT iterations and t* (to the closing law's start), with the
meeting time it predicts (elapsed + t*, steady if the plan holds), and the warm wall times'
median, p90 and maximum against the period.

    .venv/bin/python benchmarks/intercept_ocp_warm.py [--intervals 12] [--steps 25]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mermaid_lite.chassis import chassis_of
from mermaid_lite.experiments import SCENARIOS
from mermaid_lite.scenario import load_scenario
from primitives.intercept_optimal import Optimum, RecedingApproach, RecedingParams
from primitives.interception import BallState, InterceptionParams, RobotState, predict_ball
from primitives.limits import WheelLimits


def _state_at(opt: Optimum, t: float) -> RobotState:
    """The solution's state at t (s), interpolated."""
    p = np.array([np.interp(t, opt.times, opt.positions[:, i]) for i in range(2)])
    v = np.array([np.interp(t, opt.times, opt.velocities[:, i]) for i in range(2)])
    return RobotState(p=p, theta=float(np.interp(t, opt.times, opt.headings)), v=v,
                      omega=float(np.interp(t, opt.times, opt.yaw_rates)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--intervals", type=int, default=RecedingParams.intervals,
                    help="shooting intervals N")
    ap.add_argument("--steps", type=int, default=25, help="warm solves, one per period")
    args = ap.parse_args()
    setup = load_scenario(SCENARIOS / "intercept_table4.toml")
    start = setup.scenario
    assert start.ball is not None
    params = InterceptionParams.from_config(setup.robot, setup.ball)
    period = setup.timing.navigation_period_s
    approach = RecedingApproach(WheelLimits.from_robot(setup.robot), chassis_of(setup.robot),
                                params, RecedingParams(intervals=args.intervals))
    x, y, theta = start.robot.pose
    robot = RobotState(p=np.array([x, y]), theta=theta, v=np.array(start.robot.velocity_world),
                       omega=start.robot.velocity[2])
    ball = BallState(p=np.array(start.ball.position), v=np.array(start.ball.velocity))
    walls, elapsed = [], 0.0
    for step in range(args.steps + 1):
        t0 = time.perf_counter()
        out = approach.step(robot, ball, period)
        wall = time.perf_counter() - t0
        if out is None:
            print("no solution")
            break
        print(f"{'cold' if step == 0 else 'warm'} {1e3 * wall:6.0f} ms"
              f"  {out.path.iterations:3d} it  t* {out.t_meet:.3f} s"
              f"  meets at {elapsed + out.t_meet:.3f} s")
        if step > 0:
            walls.append(wall)
        if out.t_meet <= period:
            break
        robot = _state_at(out.path, period)
        path, speed = predict_ball(ball.p, ball.v, np.array([period]), params.ball)
        ball, elapsed = BallState(p=path[0], v=speed[0]), elapsed + period
    if walls:
        w = 1e3 * np.array(walls)
        print(f"warm: median {np.median(w):.0f} ms, p90 {np.percentile(w, 90):.0f} ms,"
              f" max {w.max():.0f} ms (period {1e3 * period:.0f} ms)")


if __name__ == "__main__":
    main()
