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
    clock: str = "lockstep"
    overrides: tuple[str, ...] = ()
    scenario: str | None = None  # instead of the experiment's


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
    plots: tuple[tuple[str, str], ...]  # (csv column, axis label); empty: x-y trajectories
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

def _switch(to: str, which: int = 0, source: str | None = None) -> Callable[[dict], str]:
    """Time of a mode switch into `to` (from `source`), the first (0) or the last (-1)."""
    def value(m: dict[str, Any]) -> str:
        times = [s["t"] for s in m.get("mode_switches", [])
                 if s["to"] == to and (source is None or s["from"] == source)]
        return _fmt(times[which]) if times else "-"
    return value


AVOID_COLUMNS = (
    Column("arrived (s)", lambda m: _fmt(m.get("time_s"))),
    Column("min clearance (m)", lambda m: _fmt(m.get("min_clearance_m"), 3)),
    Column("margin (m)", lambda m: _fmt(m.get("safety_margin_m"), 2)),
    Column("path (m)", lambda m: _fmt(m.get("path_length_m"))),
    Column("collisions", lambda m: str(m["collisions"])),
)


def _avoid_variants(scenario: str) -> tuple[Variant, ...]:
    name = scenario.removesuffix(".toml").replace("_", " ")
    return tuple(Variant(f"{name}, {method}", overrides=(f"avoidance.method={method}",),
                         scenario=scenario) for method in ("thesis", "potential"))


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
    "avoid": Experiment(
        title="7.2 Obstacle avoidance (figures 32-33) and moving obstacles",
        scenario="avoid_figure32.toml",
        variants=(*_avoid_variants("avoid_figure32.toml"), *_avoid_variants("avoid_figure33.toml"),
                  *_avoid_variants("avoid_crossing.toml")),
        columns=AVOID_COLUMNS,
        thesis=(("thesis: figure 32 (real and Webots)", ("reaches the goal", "kept", "-", "-", "0")),
                ("thesis: figure 33 U formation", ("escapes, arrives", "kept", "-", "-", "0"))),
        plots=(),
        note="To the goal position through static obstacles (figure 32: sparse; figure 33: a "
             "U formation, a local minimum) and obstacles crossing the path at up to 2 m/s, "
             "with the thesis' avoider (chapter 5) and a potential-fields baseline (section "
             "5.1), both wrapped around the same shaped stabilization. Clearance: robot "
             "surface (chassis with flippers) to obstacle surface, from the ground truth. The "
             "thesis prints no obstacle coordinates: the layouts follow its descriptions.",
    ),
    "intercept": Experiment(
        title="7.4 Moving ball interception (Table 4)",
        scenario="intercept_table4.toml",
        variants=tuple(Variant(f"{scenario.removesuffix('.toml').replace('_', ' ')}, {mode}",
                               overrides=(f"intercept.mode={mode}",), scenario=scenario)
                       for scenario in ("intercept_table4.toml", "intercept_table4_obstacle.toml")
                       for mode in ("planned", "optimal", "ipng", "tracking")),
        columns=(Column("possession (s)", lambda m: _fmt(m.get("time_s"))),
                 Column("stopped with ball (s)", lambda m: _fmt(m.get("stopped_s"))),
                 Column("t_S1 (s)", _switch("ipng")),
                 Column("t_S2 (s)", _switch("tracking", -1, "ipng")),
                 Column("t_S3 (s)", _switch("braking")),
                 Column("premature touches", lambda m: str(m.get("premature_touches", "-"))),
                 Column("collisions", lambda m: str(m["collisions"]))),
        thesis=(("thesis: unobstructed, IPNG", ("-", "8.50", "1.59", "4.58", "6.87", "-", "-")),
                ("thesis: unobstructed, tracking only", ("-", "9.16", "-", "-", "-", "-", "-")),
                ("thesis: ball bounces, IPNG", ("-", "6.87", "1.69", "3.78", "5.53", "-", "-")),
                ("thesis: ball bounces, tracking only", ("-", "10.3", "-", "-", "-", "-", "-"))),
        plots=(),
        note="Robot (-2, -2, 0) at rest; the interception point starts at (-1, -3), d_i = "
             "0.35 m ahead of the ball, which rolls at (0.7, 0.7) m/s decelerating at "
             "(-0.025, -0.025) m/s^2 as in the thesis (C_rr tuned to 0.0036); second case: an "
             "obstacle at (1, -1) on the ball's path. Possession: ball centre within R_f + 3 cm, "
             "between the flippers, relative speed under 0.3 m/s, held 0.5 s. The thesis' "
             "total time is until the robot stopped with the ball (our 'stopped with ball').",
    ),
    "dribble": Experiment(
        title="7.5 Object transport (Table 5, figures 41-42)",
        scenario="dribble_table5.toml",
        variants=(Variant("table 5, unobstructed", scenario="dribble_table5.toml"),
                  *_avoid_variants("dribble_table5_formation.toml")),
        columns=(Column("ball at goal (s)", lambda m: _fmt(m.get("time_s"))),
                 Column("ball lost", lambda m: str(m.get("ball_lost", "-"))),
                 Column("longest without ball (s)", lambda m: _fmt(m.get("ball_out_of_possession_s"))),
                 Column("min clearance (m)", lambda m: _fmt(m.get("min_clearance_m"), 3)),
                 Column("robot path (m)", lambda m: _fmt(m.get("path_length_m"))),
                 Column("collisions", lambda m: str(m["collisions"]))),
        thesis=(("thesis: unobstructed (Webots)", ("~20", "no", "-", "-", "-", "-")),
                ("thesis: through a formation", ("reaches", "no (ball may stop)", "-", "kept", "-", "-"))),
        plots=(),
        note="Robot (-4, 0, pi), ball (-4.3, 0) between its flippers, ball to (0, 0): the robot "
             "must first turn around the ball. The formation leaves a gap the robot alone "
             "passes but the robot with the ball does not (section 5.5: the larger safety "
             "radius while dribbling). Clearance counts the ball's surface too.",
    ),
}


def scenario_of(experiment: Experiment, variant: Variant) -> Path:
    return SCENARIOS / (variant.scenario or experiment.scenario)


def run_variant(experiment: Experiment, variant: Variant, out: Path, seed: int | None) -> dict:
    args = [sys.executable, "-m", "mermaid_lite.cli", "scenario", "run",
            str(scenario_of(experiment, variant)), "--out", str(out), "--clock", variant.clock,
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


def plot(experiment: Experiment, runs: list[tuple[Variant, Path]], path: Path) -> None:
    """Responses against time (`experiment.plots`), or the x-y trajectories per scenario."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if experiment.plots:
        fig, axes = plt.subplots(2, 3, figsize=(15, 7), sharex=True)
        for variant, out in runs:
            rows = _rows(out)
            t = [float(r["t_s"]) for r in rows]
            for ax, (column, name) in zip(axes.flat, experiment.plots):
                ax.plot(t, [float(r[column]) for r in rows], label=variant.label, linewidth=1.2)
                ax.set_ylabel(name)
                ax.grid(True, alpha=0.3)
        for ax in axes[-1]:
            ax.set_xlabel("t (s)")
        axes.flat[0].legend(fontsize=7)
    else:
        scenarios = list(dict.fromkeys(scenario_of(experiment, v) for v, _ in runs))
        fig, axes = plt.subplots(1, len(scenarios), figsize=(6.5 * len(scenarios), 6),
                                 squeeze=False)
        for ax, scenario in zip(axes[0], scenarios):
            _trajectories(ax, scenario, [(v, o) for v, o in runs
                                          if scenario_of(experiment, v) == scenario])
    fig.suptitle(experiment.title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "trajectory.csv").open() as f:
        return list(csv.DictReader(f))


def _trajectories(ax: Any, scenario: Path, runs: list[tuple[Variant, Path]]) -> None:
    """Obstacles (with the safety margin), and each run's robot and ball paths, as figure 32."""
    from matplotlib.patches import Circle

    from mermaid_lite.scenario import load_scenario

    setup = load_scenario(scenario, runs[0][0].overrides)
    margin = setup.scenario.avoidance.safety_margin_m
    for body in setup.bodies:
        ax.add_patch(Circle(body.position, body.radius, color="black"))
        ax.add_patch(Circle(body.position, body.radius + margin + setup.robot.body_radius_m,
                            fill=False, color="green", linewidth=0.8))
        if body.velocity != (0.0, 0.0):
            ax.arrow(*body.position, *body.velocity, width=0.02, color="grey")
    for variant, out in runs:
        rows = _rows(out)
        line, = ax.plot([float(r["x_m"]) for r in rows], [float(r["y_m"]) for r in rows],
                        label=f"robot, {variant.label}", linewidth=1.4)
        if "ball_x_m" in rows[0]:
            ax.plot([float(r["ball_x_m"]) for r in rows], [float(r["ball_y_m"]) for r in rows],
                    "--", color=line.get_color(), label=f"ball, {variant.label}", linewidth=1.0)
    if setup.scenario.goal is not None:
        ax.plot(*setup.scenario.goal.xy, "r*", markersize=12, label="goal")
    ax.set_title(setup.scenario.name)
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def run_experiment(name: str, out_dir: Path, seed: int | None = None) -> str:
    """Run every variant, write DIR/results.md and DIR/<name>.png, return the table."""
    experiment = EXPERIMENTS[name]
    out_dir.mkdir(parents=True, exist_ok=True)
    results, runs = [], []
    for variant in tqdm(experiment.variants, desc=name, unit="run"):
        out = out_dir / variant.label.replace(", ", "-").replace(" ", "-").replace("/", "-")
        results.append((variant.label, run_variant(experiment, variant, out, seed)))
        runs.append((variant, out))
    text = f"## {experiment.title}\n\n{experiment.note}\n\n{table(experiment, results)}\n"
    (out_dir / "results.md").write_text(text)
    plot(experiment, runs, out_dir / f"{name}.png")
    return text
