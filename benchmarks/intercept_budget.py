"""Where a batch's interception time goes, phase by phase, over the minimum-time bound.

For every successful run without a bounce in the output directories of `mermaid-lite batch
intercept --out DIR` (mode "planned"), it prints the distribution over the runs of:
- promise: the time to contact that mode "planned" plans at its first tick from the run's true
  start (no perception): what its approach, closing curve and turn would take if all went to
  plan. Over the bound, this is what the planner's structure costs before any execution;
- first closing: when the closing law first took over (the run's mode switches);
- possession: the metric's time_s;
each over the run's bound, and the seconds from the first closing to possession.

    .venv/bin/python benchmarks/intercept_budget.py out/batch [out/batch-odd ...]
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from mermaid_lite.scenario import load_scenario
from primitives.interception import (BallState, InterceptionParams, Interceptor, RobotState,
                                     ball_acceleration)
from primitives.limits import WheelLimits


def promise(run_dir: Path) -> float:
    """The time to contact (s) mode "planned" plans at its first tick from the run's start."""
    run = json.loads((run_dir / "run.json").read_text())
    setup = load_scenario(run["scenario"], run["overrides"])
    start = setup.scenario
    assert start.ball is not None
    params = InterceptionParams.from_config(setup.robot, setup.ball, setup.field)
    x, y, theta = start.robot.pose
    robot = RobotState(p=[x, y], theta=theta, v=start.robot.velocity_world,
                       omega=start.robot.velocity[2])
    v_b = np.array(start.ball.velocity)
    ball = BallState(p=start.ball.position, v=v_b, a=ball_acceleration(v_b, params.ball))
    interceptor = Interceptor(params, WheelLimits.from_robot(setup.robot), mode="planned")
    first = interceptor.step(robot, ball, setup.timing.navigation_period_s)
    t_contact = first.diagnostics.t_contact
    return float("nan") if t_contact is None else t_contact


def budget(out_dir: Path) -> list[tuple[float, float, float, float]]:
    """(promise, first closing, possession) over the bound and closing to possession (s), per
    successful run without a bounce."""
    rows = []
    with (out_dir / "results.csv").open() as fh:
        for row in csv.DictReader(fh):
            if row["variant"] != "planned" or row["success"] != "True" or row["bounce"] == "True":
                continue
            run_dir = out_dir / "planned" / f"{int(row['run']):04d}"
            metrics = json.loads((run_dir / "metrics.json").read_text())
            closing = next((s["t"] for s in metrics["mode_switches"] if s["to"] == "closing"),
                           float("nan"))
            bound, time_s = float(row["bound_s"]), float(row["time_s"])
            rows.append((promise(run_dir) / bound, closing / bound, time_s / bound,
                         time_s - closing))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path, nargs="+", help="a batch's --out directory (repeatable)")
    args = ap.parse_args()
    rows = np.array([r for d in args.out for r in budget(d)])
    if rows.size == 0:
        raise SystemExit("no successful run without a bounce in mode planned")
    print(f"{len(rows)} successful runs without a bounce")
    labels = ("promise / bound", "first closing / bound", "possession / bound",
              "first closing to possession (s)")
    for label, column in zip(labels, rows.T):
        v = column[np.isfinite(column)]
        print(f"{label:34s} p10 {np.percentile(v, 10):.2f}  p50 {np.median(v):.2f}"
              f"  p90 {np.percentile(v, 90):.2f}")


if __name__ == "__main__":
    main()
