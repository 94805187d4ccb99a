"""How fast the time-optimal interception re-solves warm, as a receding horizon would.

From Table 4's start it solves `primitives.intercept_optimal.InterceptionOCP` cold, then, every
navigation period, moves the robot along the last solution (its state one period in), rolls the
ball on by the model of 4.1 and solves again from the last solution (primal and dual). It prints
each solve's wall time, IPOPT iterations and t*, with the meeting time it predicts (elapsed + t*,
steady if the plan holds), and the wall times' median, p90 and maximum against the period.

    .venv/bin/python benchmarks/intercept_ocp_warm.py [--intervals 20] [--steps 25]
        [--ahead 0.5 --closing 0.35]

With --ahead and --closing the meeting is the start of mode planned's closing law instead: the
ball that far ahead of the robot's centre (m), the robot closing on it at that speed (m/s).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from mermaid_lite.chassis import chassis_of
from mermaid_lite.experiments import SCENARIOS
from mermaid_lite.scenario import load_scenario
from primitives.intercept_optimal import InterceptionOCP, Optimum
from primitives.interception import InterceptionParams, predict_ball
from primitives.limits import WheelLimits


def _state_at(opt: Optimum, t: float) -> tuple[np.ndarray, float, np.ndarray, float]:
    """The solution's position (m), heading (rad), velocity (m/s) and yaw rate (rad/s) at t (s),
    interpolated."""
    p = np.array([np.interp(t, opt.times, opt.positions[:, i]) for i in range(2)])
    v = np.array([np.interp(t, opt.times, opt.velocities[:, i]) for i in range(2)])
    return (p, float(np.interp(t, opt.times, opt.headings)), v,
            float(np.interp(t, opt.times, opt.yaw_rates)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--intervals", type=int, default=20, help="shooting intervals N")
    ap.add_argument("--steps", type=int, default=25, help="warm re-solves, one per period")
    ap.add_argument("--ahead", type=float, help="the ball this far ahead at the meeting (m; "
                    "default d_i)")
    ap.add_argument("--closing", type=float, default=0.0,
                    help="closing on the ball at this speed at the meeting (m/s)")
    args = ap.parse_args()
    setup = load_scenario(SCENARIOS / "intercept_table4.toml")
    start = setup.scenario
    assert start.ball is not None
    params = InterceptionParams.from_config(setup.robot, setup.ball)
    if args.ahead is not None:
        params = dataclasses.replace(params, d_i_m=args.ahead)
    period = setup.timing.navigation_period_s
    ocp = InterceptionOCP(WheelLimits.from_robot(setup.robot), chassis_of(setup.robot), params,
                          args.intervals, closing_m_s=args.closing)
    x, y, theta = start.robot.pose
    p, v = np.array([x, y]), np.array(start.robot.velocity_world)
    p_b, v_b = np.array(start.ball.position), np.array(start.ball.velocity)
    omega, walls, elapsed = start.robot.velocity[2], [], 0.0
    for step in range(args.steps + 1):
        t0 = time.perf_counter()
        opt = ocp.solve(p, theta, v, p_b, v_b, t_guess=2.0, warm=step > 0, omega=omega)
        wall = time.perf_counter() - t0
        print(f"{'cold' if step == 0 else 'warm'} {1e3 * wall:6.0f} ms  {opt.iterations:3d} it"
              f"  t* {opt.t_s:.3f} s  meets at {elapsed + opt.t_s:.3f} s")
        if step > 0:
            walls.append(wall)
        if not np.isfinite(opt.t_s) or opt.t_s <= period:
            break
        p, theta, v, omega = _state_at(opt, period)
        path, speed = predict_ball(p_b, v_b, np.array([period]), params.ball)
        p_b, v_b, elapsed = path[0], speed[0], elapsed + period
    if walls:
        w = 1e3 * np.array(walls)
        print(f"warm: median {np.median(w):.0f} ms, p90 {np.percentile(w, 90):.0f} ms,"
              f" max {w.max():.0f} ms (period {1e3 * period:.0f} ms)")


if __name__ == "__main__":
    main()
