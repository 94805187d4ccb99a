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
from primitives.avoidance import AvoidanceParams
from primitives.intercept_planning import segment_distance
from primitives.interception import (BallState, InterceptionParams, RobotState,
                                     min_intercept_time, predict_ball)
from primitives.kinematics import B
from primitives.limits import WheelLimits

FIELD_HALF = (8.5, 5.5)  # m: cases are drawn inside the lines, with a margin
VISIBLE_M = 4.5  # the camera sees 5 m: the ball's path must come this close to the robot
VIOLATION_SLACK_M = 0.02  # a clearance below margin - this counts as a violation
ARRIVE_BAND_M = 0.10  # the avoid task ends its path this close to the goal
REACTION_S = 1.0  # a crossing obstacle keeps clear of the start for this long (s)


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
        overrides += [f"duration_s={min(20.0, round(3.0 * bound + 6.0, 1))}",
                      "end_after_success_s=1.0"]
        cases.append(Case(tuple(overrides), {"bound_s": bound, "bounce": bounce,
                                             "ball_speed_m_s": speed, "distance_m": distance}))
    return cases


def _unit(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


def shortest_path_length(start: np.ndarray, goal: np.ndarray, discs: list[tuple[np.ndarray, float]],
                         resolution: float = 0.05) -> float:
    """Length of the shortest path from start to goal avoiding discs (centre, radius), in the
    plane: Dijkstra on a grid (8-connected) around them, then shortened by cutting corners
    along free lines of sight. inf if there is none."""
    import heapq

    lo = np.minimum(start, goal) - 3.0
    hi = np.maximum(start, goal) + 3.0
    shape = tuple(np.ceil((hi - lo) / resolution).astype(int) + 1)
    xs = lo[0] + resolution * np.arange(shape[0])
    ys = lo[1] + resolution * np.arange(shape[1])
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    free = np.ones(shape, dtype=bool)
    for centre, radius in discs:
        free &= (gx - centre[0]) ** 2 + (gy - centre[1]) ** 2 > radius ** 2
    cell = lambda p: tuple(np.round((p - lo) / resolution).astype(int))  # noqa: E731
    source, target = cell(start), cell(goal)
    if not (free[source] and free[target]):
        return math.inf
    steps = [(dx, dy, math.hypot(dx, dy)) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy]
    dist, previous = {source: 0.0}, {}
    heap = [(0.0, source)]
    while heap:
        d, (i, j) = heapq.heappop(heap)
        if (i, j) == target:
            break
        if d > dist[(i, j)]:
            continue
        for dx, dy, w in steps:
            n = (i + dx, j + dy)
            if 0 <= n[0] < shape[0] and 0 <= n[1] < shape[1] and free[n]:
                nd = d + w * resolution
                if nd < dist.get(n, math.inf):
                    dist[n], previous[n] = nd, (i, j)
                    heapq.heappush(heap, (nd, n))
    if target not in dist:
        return math.inf
    path = [target]
    while path[-1] != source:
        path.append(previous[path[-1]])
    points = [lo + resolution * np.array(c) for c in reversed(path)]

    def clear(a: np.ndarray, b: np.ndarray) -> bool:
        samples = np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(b - a) / resolution) + 1))
        line = a + samples[:, None] * (b - a)
        return all(np.all(np.linalg.norm(line - c, axis=1) > r) for c, r in discs)

    length, i = 0.0, 0
    while i < len(points) - 1:
        j = len(points) - 1
        while j > i + 1 and not clear(points[i], points[j]):
            j -= 1
        length += float(np.linalg.norm(points[j] - points[i]))
        i = j
    return length


def _obstacles_toml(obstacles: list[tuple[np.ndarray, np.ndarray, float]]) -> str:
    items = [f"{{position={_toml(p)}, velocity={_toml(v)}, radius={r:.3f}}}"
             for p, v, r in obstacles]
    return f"obstacles=[{', '.join(items)}]"


def _layout(rng: np.random.Generator, start: np.ndarray, goal: np.ndarray, keep_clear: float,
            moving_share: float) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """1-10 obstacles near the straight line from start to goal, some crossing it, each starting
    on the field and `keep_clear` (plus its radius) from the start and the goal; a crossing
    one stays that far from the start for its first REACTION_S too (one that would fall on a
    robot at rest before it has seen it move tests the sensing delay, not the avoider)."""
    along, length = (goal - start) / np.linalg.norm(goal - start), float(np.linalg.norm(goal - start))
    normal = np.array([-along[1], along[0]])
    obstacles = []
    for _ in range(int(rng.integers(1, 11))):
        radius = float(rng.uniform(0.2, 0.35))
        centre = start + rng.uniform(0.2, 0.9) * length * along + rng.uniform(-1.5, 1.5) * normal
        velocity = np.zeros(2)
        if rng.uniform() < moving_share:  # crossing the path, timed to meet it
            speed = rng.uniform(0.3, 2.0)
            side = 1.0 if rng.uniform() < 0.5 else -1.0
            velocity = -side * speed * normal
            centre = centre + side * speed * rng.uniform(1.0, 2.5) * normal
        if (min(float(segment_distance(start, centre, centre + REACTION_S * velocity)),
                np.linalg.norm(centre - goal)) < keep_clear + radius
                or np.any(np.abs(centre) > FIELD_HALF)):  # scenarios start obstacles on the field
            continue
        obstacles.append((centre, velocity, radius))
    return obstacles


def avoid_cases(n: int, seed: int, method: str) -> list[Case]:
    """Start and goal 3-8 m apart, 1-10 obstacles of radius 0.2-0.35 m near the straight path,
    30 % of them crossing it at 0.3-2 m/s. The reference path is the shortest one around the
    static obstacles (inflated by the robot's size and the margin)."""
    rng = np.random.default_rng(seed)
    robot = RobotConfig()
    margin = 0.10
    cases = []
    while len(cases) < n:
        start = rng.uniform(-1, 1, 2) * np.array(FIELD_HALF) * 0.8
        goal = start + rng.uniform(3.0, 8.0) * _unit(rng.uniform(-math.pi, math.pi))
        if np.any(np.abs(goal) > FIELD_HALF):
            continue
        obstacles = _layout(rng, start, goal, robot.body_radius_m + margin + 0.2, 0.3)
        static = [(p, r + robot.body_radius_m + margin) for p, v, r in obstacles if not v.any()]
        shortest = shortest_path_length(start, goal, static)
        straight = float(np.linalg.norm(goal - start))
        overrides = (f"robot.pose={_toml([*start, rng.uniform(-math.pi, math.pi)])}",
                     f"goal.position={_toml(goal)}", _obstacles_toml(obstacles),
                     f"avoidance.method={method}", f"avoidance.safety_margin_m={margin}",
                     f"duration_s={round(3.0 * straight + 8.0, 1)}", "end_after_success_s=0.5")
        cases.append(Case(overrides, {"obstacles": len(obstacles),
                                      "moving": sum(bool(v.any()) for _, v, _ in obstacles),
                                      "reachable": math.isfinite(shortest),
                                      "shortest_m": shortest, "straight_m": straight}))
    return cases


def _percentiles(values: list[float]) -> str:
    values = [v for v in values if v is not None and math.isfinite(v)]
    if not values:
        return "-"
    p = np.percentile(values, [10, 50, 90])
    return f"{p[0]:.2f} / {p[1]:.2f} / {p[2]:.2f}"


def _median(values: list[float]) -> str:
    return f"{np.median(values):.2f}" if values else "-"


def _rate(part: int, whole: int) -> str:
    return "-" if whole == 0 else f"{100 * part / whole:.1f} % ({part}/{whole})"


def intercept_row(m: dict[str, Any], case: Case) -> dict[str, Any]:
    time_s, bound = m.get("time_s"), case.facts["bound_s"]
    return {"time_s": time_s, "ratio": time_s / bound if time_s else None,
            "premature_touches": m.get("premature_touches"), "collisions": m.get("collisions")}


Rows = list[dict[str, Any]]
Column = tuple[str, Callable[[Rows], str]]  # header, and the cell from one variant's rows


def _table(rows: Rows, columns: list[Column]) -> list[str]:
    """A markdown table: one line per variant, a cell per column."""
    lines = ["| variant | " + " | ".join(h for h, _ in columns) + " |",
             "|---|" + "---|" * len(columns)]
    for variant, mine in _by_variant(rows):
        lines.append(f"| {variant} | " + " | ".join(cell(mine) for _, cell in columns) + " |")
    return lines


def _ok(mine: Rows) -> Rows:
    return [r for r in mine if r["success"]]


def _reached(mine: Rows) -> str:
    """Success over the reachable cases."""
    reachable = [r for r in mine if r["reachable"]]
    return _rate(sum(r["success"] for r in reachable), len(reachable))


def _path_ratio(header: str) -> Column:
    return header, lambda mine: _percentiles([r["ratio"] for r in mine])


# Columns of the avoid and dribble tables (their rows from `_clearance_row`).
_VIOLATIONS: Column = ("clearance violations", lambda mine: str(sum(r["violation"] for r in mine)))
_COLLISIONS: Column = ("collisions (runs)",
                       lambda mine: str(sum(1 for r in mine if r["collisions"])))
_TIME_P50: Column = ("time (s) p50", lambda mine: _median([r["time_s"] for r in _ok(mine)]))


def intercept_summary(rows: list[dict[str, Any]]) -> list[str]:
    def bounced(mine: Rows) -> str:
        hit = [r for r in mine if r["bounce"]]
        return _rate(sum(r["success"] for r in hit), len(hit))

    return _table(rows, [
        ("success", lambda mine: _rate(len(_ok(mine)), len(mine))),
        ("time (s) p10/p50/p90", lambda mine: _percentiles([r["time_s"] for r in _ok(mine)])),
        ("time / bound p10/p50/p90",
         lambda mine: _percentiles([r["ratio"] for r in _ok(mine) if not r["bounce"]])),
        ("success with a bounce", bounced),
        ("runs with premature touches",
         lambda mine: str(sum(1 for r in mine if r["premature_touches"]))),
    ]) + ["", "Time: to possession. Ratios are over runs without a bounce (the bound "
              "assumes the ball's free path)."]


def _clearance_row(m: dict[str, Any], path: float | None, shortest: float) -> dict[str, Any]:
    """Time, clearance and whether it violates the margin, path over the shortest, collisions."""
    clearance, margin = m.get("min_clearance_m"), m.get("safety_margin_m", 0.10)
    return {"time_s": m.get("time_s"), "min_clearance_m": clearance,
            "violation": clearance is not None and clearance < margin - VIOLATION_SLACK_M,
            "ratio": (path / shortest if m.get("success") and path is not None
                      and math.isfinite(shortest) else None),
            "collisions": m.get("collisions")}


def avoid_row(m: dict[str, Any], case: Case) -> dict[str, Any]:
    return _clearance_row(m, m.get("path_length_m"), case.facts["shortest_m"] - ARRIVE_BAND_M)


def avoid_summary(rows: list[dict[str, Any]]) -> list[str]:
    return _table(rows, [
        ("arrived (reachable)", _reached), _VIOLATIONS, _COLLISIONS,
        ("min clearance p10/p50/p90 (m)",
         lambda mine: _percentiles([r["min_clearance_m"] for r in mine])),
        _path_ratio("path / shortest p10/p50/p90"), _TIME_P50,
    ]) + ["", f"A violation: min clearance below the margin minus "
              f"{100 * VIOLATION_SLACK_M:.0f} cm. Shortest: around the static obstacles "
              "(moving ones ignored), inflated by the robot's size and the margin."]


def dribble_cases(n: int, seed: int, method: str) -> list[Case]:
    """The ball between the flippers of a robot with any heading, its goal 3-6 m away in any
    direction, 1-10 obstacles near the ball's straight path, 30 % of them crossing it."""
    rng = np.random.default_rng(seed)
    robot = RobotConfig()
    margin = 0.10
    cases = []
    while len(cases) < n:
        theta = rng.uniform(-math.pi, math.pi)
        ball = rng.uniform(-1, 1, 2) * np.array(FIELD_HALF) * 0.7
        start = ball - robot.ball_holding_distance_m * _unit(theta)
        goal = ball + rng.uniform(3.0, 6.0) * _unit(rng.uniform(-math.pi, math.pi))
        if np.any(np.abs(goal) > FIELD_HALF):
            continue
        sweep = AvoidanceParams.for_dribbling(robot).body_radius_m + margin  # (5.5)
        obstacles = _layout(rng, ball, goal, sweep + 0.2, 0.3)
        static = [(p, r + sweep) for p, v, r in obstacles if not v.any()]
        shortest = shortest_path_length(ball, goal, static)
        overrides = (f"robot.pose={_toml([*start, theta])}", f"ball.position={_toml(ball)}",
                     f"goal.position={_toml(goal)}", _obstacles_toml(obstacles),
                     f"avoidance.method={method}", f"avoidance.safety_margin_m={margin}",
                     f"duration_s={round(6.0 * float(np.linalg.norm(goal - ball)) + 10.0, 1)}",
                     "end_after_success_s=0.5")
        cases.append(Case(overrides, {"obstacles": len(obstacles),
                                      "moving": sum(bool(v.any()) for _, v, _ in obstacles),
                                      "reachable": math.isfinite(shortest),
                                      "shortest_m": shortest,
                                      "straight_m": float(np.linalg.norm(goal - ball))}))
    return cases


def dribble_row(m: dict[str, Any], case: Case) -> dict[str, Any]:
    return {"ball_lost": m.get("ball_lost"),
            **_clearance_row(m, m.get("ball_path_length_m"), case.facts["shortest_m"])}


def dribble_summary(rows: list[dict[str, Any]]) -> list[str]:
    return _table(rows, [
        ("ball at goal (reachable)", _reached),
        ("ball lost", lambda mine: _rate(sum(bool(r["ball_lost"]) for r in mine), len(mine))),
        _VIOLATIONS, _COLLISIONS, _path_ratio("ball path / shortest p10/p50/p90"), _TIME_P50,
    ]) + ["", f"Clearance counts the robot's and the ball's surfaces; a violation is "
              f"below the margin minus {100 * VIOLATION_SLACK_M:.0f} cm. Shortest: the "
              "ball's, around the static obstacles inflated by the disc the robot "
              "sweeps about it and the margin."]


def _by_variant(rows: list[dict[str, Any]]) -> list[tuple[str, list[dict[str, Any]]]]:
    return [(v, [r for r in rows if r["variant"] == v])
            for v in dict.fromkeys(r["variant"] for r in rows)]


@dataclass(frozen=True)
class BatchKind:
    scenario: str
    cases: Callable[[int, int, str], list[Case]]
    variants: tuple[str, ...]  # passed to `cases` (e.g. the interception mode)
    row: Callable[[dict[str, Any], Case], dict[str, Any]]  # metrics -> results.csv columns
    summary: Callable[[list[dict[str, Any]]], list[str]]  # rows -> a markdown table
    ratio_label: str  # what `ratio` is, for the plot


BATCHES = {
    "intercept": BatchKind("intercept_table4.toml", intercept_cases,
                           ("planned", "optimal", "ipng", "tracking"),
                           intercept_row, intercept_summary,
                           "time to possession / minimum-time bound"),
    "avoid": BatchKind("avoid_figure32.toml", avoid_cases, ("thesis", "potential"),
                       avoid_row, avoid_summary, "path length / shortest collision-free path"),
    "dribble": BatchKind("dribble_table5.toml", dribble_cases, ("thesis", "potential"),
                         dribble_row, dribble_summary,
                         "ball path length / shortest collision-free path"),
}


def run_case(scenario: Path, case: Case, out: Path, extra: tuple[str, ...] = ()
             ) -> dict[str, Any]:
    """Run one case (then the `extra` overrides) through real processes; its metrics."""
    args = [sys.executable, "-m", "mermaid_lite.cli", "scenario", "run", str(scenario),
            "--out", str(out), "--clock", "lockstep",
            *[f"--set={o}" for o in (*case.overrides, *extra)]]
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode != 0:
        return {"success": False, "error": done.stderr.strip().splitlines()[-1:]}
    return json.loads((out / "metrics.json").read_text())


def run_batch(kind: str, runs: int, out_dir: Path, seed: int, variants: tuple[str, ...] = (),
              only: tuple[int, ...] = (), extra: tuple[str, ...] = ()) -> str:
    """Run the batch (`only`: just these case indices of the `runs` drawn; `extra`: scenario
    overrides for every run) and summarise it."""
    batch = BATCHES[kind]
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    chosen = variants or batch.variants
    picked = [i for i in range(runs) if not only or i in only]
    with tqdm(total=len(picked) * len(chosen), desc=kind, unit="run") as progress:
        for variant in chosen:
            cases = batch.cases(runs, seed, variant)
            for i in picked:
                case = cases[i]
                m = run_case(SCENARIOS / batch.scenario, case, out_dir / variant / f"{i:04d}",
                             extra)
                rows.append({"variant": variant, "run": i, **case.facts,
                             "success": bool(m.get("success")), **batch.row(m, case)})
                progress.update()
    with (out_dir / "results.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    drawn = f"{runs} runs" if not only else f"runs {', '.join(map(str, picked))} of {runs}"
    changed = f", with {' '.join(extra)}" if extra else ""
    text = "\n".join([f"## Batch: {kind}, {drawn} per variant (seed {seed}{changed})", "",
                      *batch.summary(rows)]) + "\n"
    (out_dir / "summary.md").write_text(text)
    plot(rows, batch.ratio_label, out_dir / "batch.png")
    return text


def plot(rows: list[dict[str, Any]], ratio_label: str, path: Path) -> None:
    """Histogram of each variant's ratio (to the bound or the shortest path)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for variant, mine in _by_variant(rows):
        ratios = [r["ratio"] for r in mine if r["ratio"] is not None]
        ax.hist(ratios, bins=30, alpha=0.5, label=f"{variant} ({len(ratios)} runs)")
    ax.set_xlabel(ratio_label)
    ax.set_ylabel("runs")
    ax.legend()
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
