"""The `mermaid-lite` command line.

    mermaid-lite scenario run FILE.toml --out DIR     run a scenario through real processes
    mermaid-lite scenario check FILE.toml             validate a scenario file
    mermaid-lite world CONFIG                          the MuJoCo world alone (router of a run)
    mermaid-lite robot --team blue --id 1              one robot's four processes
    mermaid-lite node NAME --team blue --id 1          a single robot process
    mermaid-lite record --out DIR                      record a run (rerun + metrics)
    mermaid-lite experiment stabilize --out DIR        a thesis experiment beside its numbers

Exit codes: 0 the command ran (whether the task succeeded is in metrics.json), 1 a process
failed, 2 bad command line, configuration or scenario.
"""

from __future__ import annotations

import argparse
import importlib
import json
import re
import sys
from pathlib import Path

from mermaid_lite.config import ConfigError, RobotConfig, load
from mermaid_lite.scenario import TEAM_PATTERN
from mermaid_lite.transport import DEFAULT_ENDPOINT, ROBOT_NODES, RunAddress

NODE_CLASSES = {
    "localisation": "localisation.node:LocalisationNode",
    "perception": "perception.node:PerceptionNode",
    "navigation": "mermaid_lite.navigation.node:NavigationNode",
    "actuator": "actuators.node:ActuatorNode",
}
DEFAULT_RUN_ID = "local"


def _session_options(parser: argparse.ArgumentParser, *, connect: bool = True) -> None:
    if connect:
        parser.add_argument("--connect", default=DEFAULT_ENDPOINT, metavar="ENDPOINT",
                            help="Zenoh endpoint of the world (default: %(default)s)")
    parser.add_argument("--run-id", default=DEFAULT_RUN_ID,
                        help="run id: every key lives under mermaid/<run-id>/ "
                             "(default: %(default)s)")
    parser.add_argument("--cfg", action="append", default=[], metavar="KEY:VALUE",
                        help="override a Zenoh session setting, JSON5 value, e.g. "
                             "'transport/link/tx/lease:20000' (repeatable; use the same on every "
                             "process of a run)")


def _set_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        dest="overrides",
                        help="change a scenario field before it is validated, TOML value, e.g. "
                             "stabilize.law=continuous or tune.timing.navigation_jitter_s=0.013 "
                             "(repeatable)")


def _team(text: str) -> str:
    if not re.fullmatch(TEAM_PATTERN, text):
        raise argparse.ArgumentTypeError(f"{text!r}: lower-case letters, digits and '_'")
    return text


def _robot_id(text: str) -> int:
    value = int(text)
    if not 1 <= value <= 99:
        raise argparse.ArgumentTypeError(f"{value}: robot ids go from 1 to 99")
    return value


def _robot_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--team", type=_team, default="blue",
                        help="team name (default: %(default)s)")
    parser.add_argument("--id", type=_robot_id, default=1, dest="robot_id",
                        help="robot number within the team, 1-99 (default: %(default)s)")
    parser.add_argument("--robot-config", type=Path, default=None, metavar="FILE",
                        help="robot TOML (default: the robot the world simulates)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mermaid-lite",
        description="Motion control for teams of omnidirectional soccer robots: a MuJoCo world "
                    "and per-robot perception, localisation, navigation and actuator processes "
                    "talking over Zenoh.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Start with: mermaid-lite scenario run scenarios/stabilize_table1.toml --out out/",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    scenario = commands.add_parser("scenario", help="run or check a scenario file",
                                   description="Scenario files are described in docs/scenarios.md.")
    scenario_commands = scenario.add_subparsers(dest="action", required=True, metavar="ACTION")
    run = scenario_commands.add_parser(
        "run", help="run a scenario through real processes",
        description="Start the world, a recorder and every robot process as separate OS "
                    "processes talking over Zenoh on loopback, run the scenario, and write "
                    "DIR/metrics.json (simulated-time figures), DIR/timing.json (wall-clock "
                    "figures), DIR/recording.rrd (rerun) and DIR/logs/.")
    run.add_argument("file", type=Path, help="scenario TOML file")
    run.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    run.add_argument("--clock", choices=("lockstep", "realtime"), default=None,
                     help="lockstep: simulated time advances when every robot process has "
                          "answered (deterministic); realtime: physics paced to the wall clock "
                          "(default: the scenario's `clock`, else lockstep)")
    run.add_argument("--seed", type=int, default=None,
                     help="noise seed (default: the scenario's `seed`)")
    run.add_argument("--viewer", action="store_true",
                     help="also open a live rerun viewer (needs a display; without one the "
                          "recording is still written)")
    _set_option(run)
    run.add_argument("--cfg", action="append", default=[], metavar="KEY:VALUE",
                     help="Zenoh session override for every process (repeatable)")
    check = scenario_commands.add_parser("check", help="validate a scenario file and exit")
    check.add_argument("file", type=Path, help="scenario TOML file")
    _set_option(check)

    world = commands.add_parser(
        "world", help="run the MuJoCo world of a scenario on its own",
        description="Run the world alone, listening for robot processes (possibly on other "
                    "hosts: give --listen tcp/0.0.0.0:PORT). It waits until every robot "
                    "process of the scenario is up, then runs it.")
    world.add_argument("config", type=Path, help="scenario TOML file")
    world.add_argument("--listen", default=DEFAULT_ENDPOINT, metavar="ENDPOINT",
                       help="Zenoh endpoint to listen on (default: %(default)s)")
    world.add_argument("--clock", choices=("lockstep", "realtime"), default=None,
                       help="override the scenario's clock")
    world.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    world.add_argument("--expect", action="append", default=[], metavar="NODE",
                       help="also wait for this process before starting, e.g. 'recorder'")
    _set_option(world)
    _session_options(world, connect=False)

    robot = commands.add_parser(
        "robot", help="run one robot's four processes",
        description="Start perception, localisation, navigation and the actuator driver of one "
                    "robot, connected to a world; they stop when the run ends.")
    _robot_options(robot)
    robot.add_argument("--logs", type=Path, default=Path("logs"), metavar="DIR",
                       help="where each process' output goes (default: %(default)s)")
    _session_options(robot)

    node = commands.add_parser("node", help="run a single robot process",
                               description="Run one robot process in the foreground.")
    node.add_argument("name", choices=ROBOT_NODES, help="which process")
    _robot_options(node)
    _session_options(node)

    experiment = commands.add_parser(
        "experiment", help="rerun a thesis experiment beside its numbers",
        description="Run every variant of a thesis experiment (laws, clocks, thesis or shaped "
                    "commands) through real processes, print the thesis' figures and ours side "
                    "by side (also DIR/results.md) and plot the responses (DIR/NAME.png).")
    experiment.add_argument("name", choices=("stabilize", "track", "avoid", "intercept", "dribble"),
                            help="stabilize: 7.1, Tables 1-2; track: 7.3, Table 3; avoid: 7.2, "
                                 "figures 32-33 and moving obstacles; intercept: 7.4, Table 4; "
                                 "dribble: 7.5, Table 5")
    experiment.add_argument("--out", type=Path, required=True, metavar="DIR",
                            help="output directory (one sub-directory per run)")
    experiment.add_argument("--seed", type=int, default=None,
                            help="noise seed (default: the scenario's)")

    batch = commands.add_parser(
        "batch", help="run many randomised scenarios and summarise them",
        description="Draw random initial conditions (seeded), run each as a scenario through "
                    "real processes in lockstep, and write DIR/results.csv, DIR/summary.md "
                    "(also printed) and DIR/batch.png.")
    batch.add_argument("kind", choices=("intercept", "avoid", "dribble"),
                       help="intercept: ball 0.3-3 m/s any direction, robot within 6 m, any "
                            "heading and speed up to 1 m/s, a quarter with a bounce; avoid: "
                            "1-10 obstacles near the path, 30 %% crossing it at up to 2 m/s; "
                            "dribble: the same around the ball's path to a goal 3-6 m away")
    batch.add_argument("--runs", type=int, default=200, help="runs per variant (default: %(default)s)")
    batch.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    batch.add_argument("--seed", type=int, default=1, help="case generator seed (default: %(default)s)")
    batch.add_argument("--variant", action="append", default=[], metavar="NAME",
                       help="only these variants (intercept: planned, optimal, ipng, tracking; "
                            "avoid and dribble: thesis, potential); default: all")
    batch.add_argument("--case", action="append", type=int, default=[], metavar="I",
                       help="only run I of the --runs drawn (repeatable), e.g. to look again at "
                            "the failures listed in results.csv: same seed, same cases")
    batch.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="extra",
                       help="change a scenario field of every run (repeatable), as for "
                            "`scenario run`, e.g. tune.robot.ball_handler_speed_m_s=1.0")

    record = commands.add_parser(
        "record", help="record a run to rerun and metrics",
        description="Subscribe to a run, write DIR/recording.rrd, and DIR/metrics.json and "
                    "DIR/timing.json when it ends.")
    record.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    record.add_argument("--viewer", action="store_true", help="also stream to a live viewer")
    _session_options(record)
    return parser


def _robot_config(path: Path | None) -> RobotConfig | None:
    return None if path is None else load(path, RobotConfig)


def _summary(out_dir: Path) -> str:
    metrics = json.loads((out_dir / "metrics.json").read_text())
    lines = [f"{metrics['scenario']} ({metrics['task']}, {metrics['clock']}, seed {metrics['seed']}): "
             f"{'success' if metrics['success'] else 'FAILED'}"
             + (f" at t = {metrics['time_s']:.2f} s" if metrics["time_s"] is not None else "")]
    if "settling_time_s" in metrics:
        settle = metrics["settling_time_s"]
        over = metrics["overshoot"]
        lines.append("  settling (s)  " + "  ".join(
            f"{axis} {'-' if settle[axis] is None else f'{settle[axis]:.2f}'}" for axis in settle))
        lines.append("  overshoot     " + "  ".join(f"{axis} {100 * over[axis]:.1f} %" for axis in over))
    period = metrics["control_period_ms"]
    lines.append(f"  control period {period['mean']:.1f} +- {period['std']:.1f} ms; wheels max "
                 f"{metrics['wheel_speed_max_rad_s']:.1f} rad/s, {metrics['wheel_accel_max_rad_s2']:.1f} "
                 f"rad/s^2; collisions {metrics['collisions']}; invalid messages "
                 f"{metrics['invalid_messages']}")
    lines.append(f"  wrote {out_dir}/metrics.json, timing.json, recording.rrd")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return _dispatch(args)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


def _dispatch(args: argparse.Namespace) -> int:
    from mermaid_lite.scenario import load_scenario

    cfg = tuple(args.cfg) if hasattr(args, "cfg") else ()
    if args.command == "scenario":
        setup = load_scenario(args.file, args.overrides)
        if args.action == "check":
            print(f"{args.file}: ok ({setup.scenario.task}, {setup.scenario.duration_s} s)")
            return 0
        from mermaid_lite.launcher import run_scenario

        code = run_scenario(setup, args.out, clock=args.clock or setup.scenario.clock,
                            seed=setup.scenario.seed if args.seed is None else args.seed,
                            viewer=args.viewer, cfg=cfg)
        if code == 0:
            print(_summary(args.out))
        return code
    if args.command == "world":
        from world.node import run_world

        setup = load_scenario(args.config, args.overrides)
        return run_world(setup, RunAddress(args.run_id, args.listen),
                         clock=args.clock or setup.scenario.clock,
                         seed=setup.scenario.seed if args.seed is None else args.seed,
                         expect=tuple(args.expect), cfg=cfg)
    if args.command == "batch":
        from mermaid_lite.batch import run_batch

        print(run_batch(args.kind, args.runs, args.out, args.seed, tuple(args.variant),
                        tuple(args.case), tuple(args.extra)))
        return 0
    if args.command == "experiment":
        from mermaid_lite.experiments import run_experiment

        print(run_experiment(args.name, args.out, args.seed))
        return 0
    address = RunAddress(args.run_id, args.connect)
    if args.command == "robot":
        from mermaid_lite.launcher import run_robot

        _robot_config(args.robot_config)  # fail early, with exit 2, on a bad file
        return run_robot(args.team, args.robot_id, address, args.robot_config, cfg, args.logs)
    if args.command == "node":
        from mermaid_lite.node import run_robot_node

        module, _, name = NODE_CLASSES[args.name].partition(":")
        kind = getattr(importlib.import_module(module), name)
        return run_robot_node(kind, args.team, args.robot_id, address,
                              _robot_config(args.robot_config), cfg)
    from mermaid_lite.recorder import run_recorder

    return run_recorder(address, args.out, viewer=args.viewer, cfg=cfg)


if __name__ == "__main__":
    sys.exit(main())
