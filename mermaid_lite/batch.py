"""Batches of randomised scenario runs through the real pipeline, with a progress bar.

`mermaid-lite batch intercept --runs 200 --out DIR` draws that many initial conditions from a
seeded generator, runs each one as a scenario (real processes, lockstep), and writes
DIR/results.csv (one row per run), DIR/summary.md (rates and distributions, also printed) and
DIR/batch.png. The per-run directories keep each run's metrics, trajectory and recording.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from mermaid_lite.config import BallConfig, RobotConfig
from mermaid_lite.experiments import SCENARIOS
from primitives.interception import (BallState, InterceptionParams, RobotState,
                                     min_intercept_time, predict_ball)
from primitives.kinematics import B
from primitives.limits import WheelLimits

FIELD_HALF = (8.5, 5.5)  # m: cases are drawn inside the lines, with a margin
VISIBLE_M = 4.5  # the camera sees 5 m: the ball's path must come this close to the robot


@dataclass(frozen=True)
class Case:
    """One run: the scenario overrides and what the generator knows about it."""

    overrides: tuple[str, ...]
    facts: dict[str, Any] = field(default_factory=dict)


def _toml(values: Any) -> str:
    return json.dumps([round(float(v), 4) for v in values])


def intercept_cases(n: int, seed: int, mode: str) -> list[Case]:
    """Ball 0.3-3 m/s in any direction, robot within 6 m with any heading and up to 1 m/s,
    a quarter of the cases with an obstacle on the ball's path (a bounce).

    A case is drawn again when the robot cannot see the ball on its free path (it passes
    farther than the camera's range from the robot's start), or when even the minimum-time
    bound meets it outside the field (the ball would be out first).
    """
    rng = np.random.default_rng(seed)
    robot, ball_config = RobotConfig(), BallConfig()
    limits = WheelLimits.from_robot(robot)
    params = InterceptionParams.from_config(robot, ball_config)
    cases = []
    while len(cases) < n:
        ball_p = rng.uniform(-1, 1, 2) * np.array(FIELD_HALF) * 0.7
        speed, heading = rng.uniform(0.3, 3.0), rng.uniform(-math.pi, math.pi)
        ball_v = speed * np.array([math.cos(heading), math.sin(heading)])
        distance, bearing = rng.uniform(1.0, 6.0), rng.uniform(-math.pi, math.pi)
        robot_p = ball_p + distance * np.array([math.cos(bearing), math.sin(bearing)])
        theta = rng.uniform(-math.pi, math.pi)
        robot_v = rng.uniform(0.0, 1.0) * _unit(rng.uniform(-math.pi, math.pi))
        if np.any(np.abs(robot_p) > FIELD_HALF):
            continue
        overrides = [f"robot.pose={_toml([*robot_p, theta])}",
                     f"robot.velocity={_toml([*robot_v, 0.0])}",
                     f"ball.position={_toml(ball_p)}", f"ball.velocity={_toml(ball_v)}",
                     f"intercept.mode={mode}", "tune.ball.rolling_resistance=0.015"]
        bounce = rng.uniform() < 0.25
        if bounce:
            ahead = ball_p + rng.uniform(1.0, 3.0) * ball_v / speed + rng.normal(0, 0.15, 2)
            if np.any(np.abs(ahead) > FIELD_HALF):
                continue
            overrides.append(f"obstacles=[{{position={_toml(ahead)}, radius=0.25}}]")
        v_world = B(theta) @ robot_v
        bound = min_intercept_time(RobotState(p=robot_p, theta=theta, v=v_world, omega=0.0),
                                   BallState(p=ball_p, v=ball_v), limits, params)
        if not math.isfinite(bound):
            continue
        path, _ = predict_ball(ball_p, ball_v, np.linspace(0.0, bound, 50), params.ball)
        if (np.min(np.linalg.norm(path - robot_p, axis=1)) > VISIBLE_M
                or np.any(np.abs(path[-1]) > FIELD_HALF)):
            continue
        overrides.append(f"duration_s={min(20.0, round(3.0 * bound + 6.0, 1))}")
        cases.append(Case(tuple(overrides), {"bound_s": bound, "bounce": bounce,
                                             "ball_speed_m_s": speed, "distance_m": distance}))
    return cases


def _unit(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


@dataclass(frozen=True)
class BatchKind:
    scenario: str
    cases: Callable[[int, int, str], list[Case]]
    variants: tuple[str, ...]  # passed to `cases` (e.g. the interception mode)


BATCHES = {
    "intercept": BatchKind("intercept_table4.toml", intercept_cases, ("ipng", "tracking")),
}


def run_case(scenario: Path, case: Case, out: Path) -> dict[str, Any]:
    args = [sys.executable, "-m", "mermaid_lite.cli", "scenario", "run", str(scenario),
            "--out", str(out), "--clock", "lockstep", *[f"--set={o}" for o in case.overrides]]
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode != 0:
        return {"success": False, "time_s": None, "error": done.stderr.strip().splitlines()[-1:]}
    return json.loads((out / "metrics.json").read_text())


def run_batch(kind: str, runs: int, out_dir: Path, seed: int, variants: tuple[str, ...] = ()
              ) -> str:
    batch = BATCHES[kind]
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    chosen = variants or batch.variants
    total = runs * len(chosen)
    with tqdm(total=total, desc=kind, unit="run") as progress:
        for variant in chosen:
            for i, case in enumerate(batch.cases(runs, seed, variant)):
                m = run_case(SCENARIOS / batch.scenario, case, out_dir / variant / f"{i:04d}")
                time_s = m.get("time_s")
                bound = case.facts.get("bound_s")
                rows.append({"variant": variant, "run": i, **case.facts,
                             "success": bool(m.get("success")), "time_s": time_s,
                             "ratio": time_s / bound if time_s and bound else None,
                             "premature_touches": m.get("premature_touches"),
                             "collisions": m.get("collisions")})
                progress.update()
    with (out_dir / "results.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    text = summary(kind, rows, seed)
    (out_dir / "summary.md").write_text(text)
    plot(rows, out_dir / "batch.png")
    return text


def _percentiles(values: list[float]) -> str:
    if not values:
        return "-"
    p = np.percentile(values, [10, 50, 90])
    return f"{p[0]:.2f} / {p[1]:.2f} / {p[2]:.2f}"


def summary(kind: str, rows: list[dict[str, Any]], seed: int) -> str:
    lines = [f"## Batch: {kind} (seed {seed})", "",
             "| variant | runs | success | time (s) p10/p50/p90 | time / bound p10/p50/p90 "
             "| success with a bounce | premature touches (runs) |",
             "|---|---|---|---|---|---|---|"]
    for variant in dict.fromkeys(r["variant"] for r in rows):
        mine = [r for r in rows if r["variant"] == variant]
        ok = [r for r in mine if r["success"]]
        bounced = [r for r in mine if r.get("bounce")]
        lines.append(
            f"| {variant} | {len(mine)} | {100 * len(ok) / len(mine):.1f} % | "
            f"{_percentiles([r['time_s'] for r in ok])} | "
            f"{_percentiles([r['ratio'] for r in ok if not r.get('bounce')])} | "
            f"{sum(r['success'] for r in bounced)}/{len(bounced)} | "
            f"{sum(1 for r in mine if r['premature_touches'])} |")
    lines += ["", "Ratios are over runs without a bounce (the bound assumes the ball's free path)."]
    return "\n".join(lines) + "\n"


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.5))
    for variant in dict.fromkeys(r["variant"] for r in rows):
        ok = [r for r in rows if r["variant"] == variant and r["success"] and r["ratio"]]
        left.hist([r["ratio"] for r in ok], bins=30, alpha=0.5, label=variant)
        right.scatter([r["bound_s"] for r in ok], [r["time_s"] for r in ok], s=8, label=variant)
    top = max([r["bound_s"] for r in rows] + [1.0])
    right.plot([0, top], [0, top], "k--", linewidth=0.8, label="bound")
    left.set_xlabel("time to possession / minimum-time bound")
    left.set_ylabel("runs")
    right.set_xlabel("minimum-time bound (s)")
    right.set_ylabel("time to possession (s)")
    for ax in (left, right):
        ax.legend()
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
