"""What each of mode optimal's meeting conditions costs, over the minimum-time bound.

For every `--every`-th case of the interception batch (`mermaid_lite.batch.intercept_cases`,
seed 1) without a bounce, it solves `RecedingApproach`'s problem cold from the case's true
start (no perception, no execution: the plan's own promise) with the robot's defaults
(`RecedingParams.for_interception`) and with one condition relaxed at a time, and prints the
distribution of the time to the closing law's start over the case's bound. A relaxation that
brings the median down is a condition worth questioning; the batch itself says whether the
capture still works without it.

    .venv/bin/python benchmarks/intercept_relaxations.py [--every 5] [--ball-handler-speed 1.0]
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np
from tqdm import tqdm

from mermaid_lite.batch import intercept_cases
from mermaid_lite.chassis import chassis_of
from mermaid_lite.experiments import SCENARIOS
from mermaid_lite.scenario import load_scenario
from primitives.intercept_optimal import RecedingApproach, RecedingParams
from primitives.interception import BallState, InterceptionParams, RobotState
from primitives.limits import WheelLimits

RELAXED = {  # name: RecedingParams fields
    "as is": {},
    "all of the wheels (wheel_share 1)": {"wheel_share": 1.0},
    "side window 60°": {"side_max_rad": math.pi / 3},
    "side window 90°": {"side_max_rad": math.pi / 2},
    "no clearance from the ball": {"clearance_m": None},
    "turning at up to 2 rad/s": {"yaw_rate_tol_rad_s": 2.0},
    "closing at the whole curve's speed": {"closing_share": 1.0},
    "met 0.45 m ahead (clearance 0.42)": {"ahead_m": 0.45, "clearance_m": 0.42},
    "all of these (90°)": {"wheel_share": 1.0, "side_max_rad": math.pi / 2,
                           "clearance_m": None, "yaw_rate_tol_rad_s": 2.0,
                           "closing_share": 1.0},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--every", type=int, default=5, help="every k-th of the 200 cases")
    ap.add_argument("--ball-handler-speed", type=float, default=0.0,
                    help="the robot's ball_handler_speed_m_s (m/s; 0: passive flippers)")
    args = ap.parse_args()
    ratios: dict[str, list[float]] = {name: [] for name in RELAXED}
    cases = [c for c in intercept_cases(200, 1, "optimal")[::args.every]
             if not c.facts["bounce"]]
    for case in tqdm(cases, desc="cases", unit="case"):
        setup = load_scenario(SCENARIOS / "intercept_table4.toml", [
            *case.overrides, f"tune.robot.ball_handler_speed_m_s={args.ball_handler_speed}"])
        start = setup.scenario
        assert start.ball is not None
        params = InterceptionParams.from_config(setup.robot, setup.ball)
        x, y, theta = start.robot.pose
        robot = RobotState(p=np.array([x, y]), theta=theta,
                           v=np.array(start.robot.velocity_world), omega=start.robot.velocity[2])
        ball = BallState(p=np.array(start.ball.position), v=np.array(start.ball.velocity))
        base = RecedingParams.for_interception(params)
        for name, fields in RELAXED.items():
            approach = RecedingApproach(WheelLimits.from_robot(setup.robot),
                                        chassis_of(setup.robot), params,
                                        dataclasses.replace(base, **fields))
            step = approach.step(robot, ball, setup.timing.navigation_period_s)
            ratios[name].append(math.nan if step is None else step.t_meet / case.facts["bound_s"])
    print(f"{len(cases)} cases without a bounce; the plan's time to the closing law's start over "
          "the bound")
    print(f"{'':36s} {'p10':>5s} {'p50':>5s} {'p90':>5s}")
    for name, values in ratios.items():
        p10, p50, p90 = np.nanpercentile(values, [10, 50, 90])
        print(f"{name:36s} {p10:5.2f} {p50:5.2f} {p90:5.2f}")


if __name__ == "__main__":
    main()
