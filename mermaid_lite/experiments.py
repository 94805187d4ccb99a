"""The thesis' experiments, rerun through the real pipeline and printed beside its numbers.

`mermaid-lite experiment NAME --out DIR` runs every variant of an experiment (law, clock,
profile) as a scenario run in DIR/<variant>/, prints a table with the thesis' figures and ours
side by side (also written to DIR/results.md), and plots the responses to DIR/<name>.png.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"  # of the source checkout
# Section 7.1: T = 45 +- 13 ms on the real robot (MeRMaID's soft rate).
THESIS_JITTER = ("tune.timing.navigation_period_s=0.045", "tune.timing.navigation_jitter_s=0.013")


@dataclass(frozen=True)
class Variant:
    label: str
    clock: str
    overrides: tuple[str, ...] = ()


@dataclass(frozen=True)
class Column:
    header: str
    value: Callable[[dict[str, Any]], str]


@dataclass(frozen=True)
class Experiment:
    title: str
    scenario: str
    variants: tuple[Variant, ...]
    columns: tuple[Column, ...]
    thesis: tuple[tuple[str, tuple[str, ...]], ...]  # (row label, one cell per column)
    plots: tuple[tuple[str, str], ...]  # (csv column, axis label)
    note: str


def _fmt(value: float | None, digits: int = 2, scale: float = 1.0, unit: str = "") -> str:
    return "-" if value is None else f"{scale * value:.{digits}f}{unit}"


def _settle(axis: str) -> Column:
    return Column(f"t_s {axis} (s)", lambda m: _fmt(m.get("settling_time_s", {}).get(axis)))


def _over(axis: str) -> Column:
    return Column(f"overshoot {axis}", lambda m: _fmt(m.get("overshoot", {}).get(axis), 1, 100, " %"))


def _stat(key: str, stat: str, header: str, scale: float = 1.0, digits: int = 3) -> Column:
    return Column(header, lambda m: _fmt((m.get(key) or {}).get(stat), digits, scale))


# The thesis' figures 31 and 34: position and robot-frame velocity against time.
POSE_AND_VELOCITY = (("x_m", "x (m)"), ("y_m", "y (m)"), ("theta_rad", "theta (rad)"),
                     ("vx_robot_m_s", "vx robot frame (m/s)"),
                     ("vy_robot_m_s", "vy robot frame (m/s)"), ("omega_rad_s", "omega (rad/s)"))


def _period(digits: int) -> Column:
    return Column("T (ms)", lambda m: f"{m['control_period_ms']['mean']:.0f} +- "
                                      f"{m['control_period_ms']['std']:.{digits}f}")


STABILIZE_VARIANTS = tuple(
    Variant(f"{profile} {law}, {clock}", clock,
            (f"stabilize.profile={profile}", f"stabilize.law={law}",
             *(THESIS_JITTER if clock == "realtime" else ())))
    for profile in ("thesis", "shaped") for law in ("discrete", "continuous")
    for clock in ("lockstep", "realtime")
)

EXPERIMENTS: dict[str, Experiment] = {
    "stabilize": Experiment(
        title="7.1 Posture stabilization (Tables 1-2)",
        scenario="stabilize_table1.toml",
        variants=STABILIZE_VARIANTS,
        columns=(_settle("x"), _settle("y"), _settle("theta"), _over("x"), _over("y"),
                 _over("theta"),
                 _period(0),
                 Column("max wheel accel (rad/s^2)", lambda m: _fmt(m["wheel_accel_max_rad_s2"], 1))),
        thesis=(
            ("thesis: Webots, discrete (3.12)", ("4.77", "5.01", "4.89", "-", "-", "-", "45 +- 13", "22")),
            ("thesis: real robot, discrete (3.12)", ("5.80", "6.67", "3.33", "-", "~30 %", "-", "45 +- 13", "22")),
            ("thesis: real robot, continuous (3.2)", ("9.07", "8.94", "4.28", "-", "-", "-", "45 +- 13", "22")),
        ),
        plots=POSE_AND_VELOCITY,
        note="Start (-2, 1.5, pi) at rest, goal 0; position poles -1.4 rad/s, orientation pole "
             "z = 0.89; wheel limits 30 rad/s, 22 rad/s^2. Settling: 5 % of the initial error. "
             "'thesis' runs the printed laws; 'shaped' bounds them by what the wheels can follow "
             "(primitives/shaping.py). Lockstep: T = 40 ms; realtime: T = 45 +- 13 ms as measured "
             "in the thesis.",
    ),
    "track": Experiment(
        title="7.3 Posture tracking (Table 3)",
        scenario="track_table3.toml",
        variants=tuple(Variant(f"{law}, {clock}", clock, (f"track.law={law}",))
                       for law in ("continuous", "discrete") for clock in ("lockstep", "realtime")),
        columns=(Column("converged (s)", lambda m: _fmt(m.get("converged_s"))),
                 _stat("tracking_error_m", "mean", "tracking error mean (m)"),
                 _stat("tracking_error_m", "max", "tracking error max (m)"),
                 _stat("relative_angle_rad", "mean", "theta_o mean abs (rad)"),
                 _stat("relative_angle_rad", "max", "theta_o max abs (rad)"),
                 Column("collisions", lambda m: str(m["collisions"])),
                 _period(1)),
        thesis=(
            ("thesis: Webots, continuous (3.16)", ("~5", "small", "-", "~0", "-", "-", "40 +- 1.5")),
            ("thesis: Webots, discrete (3.20)", ("oscillates", "-", "-", "-", "-", "-", "40 +- 1.5")),
        ),
        plots=POSE_AND_VELOCITY,
        note="Keep 1 m behind an object starting at (1, -1) with velocity (1, 1) m/s and "
             "acceleration (-0.025, -0.025) m/s^2, facing it, from (0, 3, 0) at rest; "
             "lambda1 = lambda2 = 1. The object is a kinematic cylinder that the robot perceives "
             "through its camera and obstacle tracker. Errors are measured against the true "
             "reference point after the error first stays under 0.10 m.",
    ),
}


def run_variant(experiment: Experiment, variant: Variant, out: Path, seed: int | None) -> dict:
    args = [sys.executable, "-m", "mermaid_lite.cli", "scenario", "run",
            str(SCENARIOS / experiment.scenario), "--out", str(out), "--clock", variant.clock,
            *[f"--set={item}" for item in variant.overrides],
            *(["--seed", str(seed)] if seed is not None else [])]
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{variant.label}: exit {done.returncode}\n{done.stderr}")
    return json.loads((out / "metrics.json").read_text())


def table(experiment: Experiment, results: list[tuple[str, dict]]) -> str:
    headers = ["run", *[c.header for c in experiment.columns]]
    rows = [[label, *cells] for label, cells in experiment.thesis]
    rows += [[f"ours: {label}", *[c.value(m) for c in experiment.columns]] for label, m in results]
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def plot(experiment: Experiment, runs: list[tuple[str, Path]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(15, 7), sharex=True)
    for label, out in runs:
        with (out / "trajectory.csv").open() as f:
            rows = list(csv.DictReader(f))
        t = [float(r["t_s"]) for r in rows]
        for ax, (column, name) in zip(axes.flat, experiment.plots):
            ax.plot(t, [float(r[column]) for r in rows], label=label, linewidth=1.2)
            ax.set_ylabel(name)
            ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(experiment.title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_experiment(name: str, out_dir: Path, seed: int | None = None) -> str:
    """Run every variant, write DIR/results.md and DIR/<name>.png, return the table."""
    experiment = EXPERIMENTS[name]
    out_dir.mkdir(parents=True, exist_ok=True)
    results, runs = [], []
    for variant in tqdm(experiment.variants, desc=name, unit="run"):
        out = out_dir / variant.label.replace(", ", "-").replace(" ", "-")
        results.append((variant.label, run_variant(experiment, variant, out, seed)))
        runs.append((variant.label, out))
    text = f"## {experiment.title}\n\n{experiment.note}\n\n{table(experiment, results)}\n"
    (out_dir / "results.md").write_text(text)
    plot(experiment, runs, out_dir / f"{name}.png")
    return text
