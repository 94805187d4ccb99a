"""The batch's interceptions against their time-optimal solutions.

For the cases of `mermaid-lite batch intercept` without a bounce (same --runs and --seed, so
the same cases) it solves the time-optimal interception (`primitives.intercept_optimal`: the rigid
chassis with its wheels' torque, acceleration and speed limits, turning included) and prints
the optimum, free and with the flippers' funnel, over the batch's minimum-time bound and, given
the batch's results.csv (one or more), each successful run's time to possession over both.
With --csv, one row per case. About 10 s per case and solver process.

    .venv/bin/python benchmarks/intercept_optimum.py [--runs 200] [--results out/b/results.csv]
        [--plot out/optimum.png]
"""

from __future__ import annotations

import argparse
import csv
import math
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from tqdm import tqdm

from mermaid_lite.batch import BATCHES, Case, intercept_cases
from mermaid_lite.chassis import chassis_of
from mermaid_lite.config import BallConfig, RobotConfig
from mermaid_lite.experiments import SCENARIOS
from mermaid_lite.scenario import load_scenario
from primitives.intercept_optimal import Chassis, time_optimal_interception
from primitives.interception import InterceptionParams
from primitives.limits import WheelLimits

SCENARIO = SCENARIOS / BATCHES["intercept"].scenario


def _times(paths: list[Path]) -> dict[int, float]:
    """Run index -> time to possession (s) of the successful runs in results.csv files."""
    out: dict[int, float] = {}
    for path in paths:
        with path.open() as fh:
            for row in csv.DictReader(fh):
                if row.get("success") == "True" and row.get("time_s"):
                    out[int(row["run"])] = float(row["time_s"])
    return out


FUNNEL_TOL_M = 0.025  # a ball farther off the axis at the flipper tips hits one


def _solve(job: tuple[int, Case, Chassis]) -> tuple[int, float, float, float]:
    """(run, bound, optimum, optimum with the flippers) of one case (s)."""
    i, case, chassis = job
    robot, ball = RobotConfig(), BallConfig()
    limits = WheelLimits.from_robot(robot)
    params = InterceptionParams.from_config(robot, ball)
    start = load_scenario(SCENARIO, case.overrides).scenario
    assert start.ball is not None
    pose, v_robot = np.array(start.robot.pose), np.array(start.robot.velocity_world)
    p_b, v_b = np.array(start.ball.position), np.array(start.ball.velocity)
    bound = case.facts["bound_s"]
    args = (pose[:2], float(pose[2]), v_robot, p_b, v_b, limits, chassis, params,
            1.5 * bound + 0.5)
    free = time_optimal_interception(*args)
    funnel = time_optimal_interception(*args, funnel_tol_m=FUNNEL_TOL_M)
    return i, bound, free.t_s, funnel.t_s


def _print_ratios(label: str, values: list[float]) -> None:
    v = np.array(values)
    print(f"{label:34s} p10 {np.percentile(v, 10):.2f}  p50 {np.median(v):.2f}"
          f"  p90 {np.percentile(v, 90):.2f}  min {v.min():.2f}  ({v.size})")


def plot(series: dict[str, list[float]], path: Path) -> None:
    """The ratios' cumulative distributions, one line each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, values in series.items():
        v = np.sort(values)
        ax.step(v, np.arange(1, v.size + 1) / v.size, where="post", label=f"{label} ({v.size})")
    ax.axvline(1.5, color="grey", linestyle=":", label="target 1.5")
    ax.set_xlabel("ratio")
    ax.set_ylabel("share of cases")
    ax.set_xlim(0.8, 6.0)
    ax.legend(loc="lower right")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=200, help="cases drawn (as the batch's --runs)")
    ap.add_argument("--seed", type=int, default=1, help="case generator seed (the batch's)")
    ap.add_argument("--results", type=Path, action="append", default=[],
                    help="a batch's results.csv (repeatable), for time / optimum")
    ap.add_argument("--csv", type=Path, help="write one row per case here")
    ap.add_argument("--plot", type=Path, help="draw the ratios' distributions here (PNG)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="solver processes")
    args = ap.parse_args()
    achieved = _times(args.results)
    chassis = chassis_of(load_scenario(SCENARIO).robot)
    jobs = [(i, c, chassis) for i, c in enumerate(intercept_cases(args.runs, args.seed, "planned"))
            if not c.facts["bounce"]]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = sorted(tqdm(pool.map(_solve, jobs), total=len(jobs), unit="case"))
    if args.csv is not None:
        with args.csv.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(["run", "bound_s", "optimum_s", "optimum_flippers_s", "time_s"])
            writer.writerows((*row, achieved.get(row[0], "")) for row in rows)
    print(f"{len(rows)} cases without a bounce (seed {args.seed})")
    found = [r for r in rows if math.isfinite(r[2]) and math.isfinite(r[3])]
    series = {"optimum / bound": [o / b for _, b, o, _ in found],
              "optimum with flippers / bound": [f / b for _, b, _, f in found]}
    done = [(achieved[i], b, f) for i, b, _, f in found if i in achieved]
    if done:
        series["time / bound"] = [a / b for a, b, _ in done]
        series["time / optimum with flippers"] = [a / f for a, _, f in done]
    for label, values in series.items():
        _print_ratios(label, values)
    if args.plot is not None:
        plot(series, args.plot)


if __name__ == "__main__":
    main()
