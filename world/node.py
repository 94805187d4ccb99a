"""World process: the MuJoCo world as the clock, sensor source and router of a run.

Each tick k it publishes every robot's due sensor messages, the ground truth and then `clock`
k; it applies the latest wheel set-points of each robot and advances one tick. In lockstep it
advances only once every robot process has acknowledged k; in real time it paces the physics to
the wall clock. It serves the run information on `info` and ends the run with `end`.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, field

import numpy as np

from mermaid_lite.messages import Ack, Clock, Command, End, RosterEntry, RunInfo, Wheels
from mermaid_lite.process import Process, log
from mermaid_lite.scenario import Setup
from mermaid_lite.transport import ROBOT_NODES, RunAddress, robot_node_id
from world.sim import RobotEntry, World

STARTUP_TIMEOUT_S = 60.0
LIVENESS_CHECK_S = 2.0
DEPARTURE_TIMEOUT_S = 20.0


def run_info(setup: Setup, run_id: str, clock: str, seed: int) -> RunInfo:
    scenario = setup.scenario
    task_robot = RosterEntry(
        team=scenario.robot.team, id=scenario.robot.id, task=scenario.task,
        goal=scenario.goal,
        target_start=scenario.target.position if scenario.target else None,
        stabilize=scenario.stabilize, track=scenario.track, intercept=scenario.intercept,
        dribble=scenario.dribble, avoidance=scenario.avoidance,
    )
    return RunInfo(
        run_id=run_id, scenario=scenario.name, task=scenario.task, clock=clock, seed=seed,
        duration_s=scenario.duration_s, end_after_success_s=scenario.end_after_success_s,
        timing=setup.timing, field=setup.field,
        robot=setup.robot, ball=setup.ball, noise=setup.noise, robots=[task_robot],
    )


def build_world(setup: Setup, seed: int) -> World:
    scenario = setup.scenario
    return World(
        field=setup.field, ball=setup.ball,
        robots=[RobotEntry(team=scenario.robot.team, id=scenario.robot.id,
                           config=setup.robot, start=scenario.robot)],
        ball_start=scenario.ball, obstacles=setup.bodies,
        noise=setup.noise, timing=setup.timing, seed=seed,
    )


@dataclass
class _Latency:
    """Wall time from publishing a tick's sensors to the first wheel command built on them."""

    published: dict[int, float] = field(default_factory=dict)
    last_command: dict[str, int] = field(default_factory=dict)
    samples: list[float] = field(default_factory=list)

    def sensors_out(self, tick: int) -> None:
        self.published[tick] = time.perf_counter()
        self.published.pop(tick - 1000, None)

    def wheels_in(self, robot: str, command_tick: int) -> None:
        if command_tick < 0 or self.last_command.get(robot) == command_tick:
            return
        self.last_command[robot] = command_tick
        sent = self.published.get(command_tick)
        if sent is not None:
            self.samples.append(time.perf_counter() - sent)

    def figures(self) -> dict[str, float]:
        if not self.samples:
            return {}
        ordered = sorted(self.samples)
        return {
            "latency_median_ms": 1e3 * statistics.median(ordered),
            "latency_p99_ms": 1e3 * ordered[min(len(ordered) - 1, int(0.99 * len(ordered)))],
            "latency_samples": float(len(ordered)),
        }


class _WorldShell:
    def __init__(self, world: World, info: RunInfo, process: Process) -> None:
        self.world = world
        self.info = info
        self.process = process
        self.robots = [(entry.team, entry.id) for entry in info.robots]
        self.n_wheels = info.robot.n_wheels
        self.setpoints: dict[tuple[str, int], np.ndarray] = {}
        self.acked: dict[str, int] = {}
        self.latency = _Latency()
        self.wall_s = 0.0
        self.succeeded_at: float | None = None  # when the task robot's action first succeeded
        timing = info.timing
        self.every = {
            "odometry": timing.ticks(timing.odometry_period_s),
            "fix": timing.ticks(timing.fix_period_s),
            "camera": timing.ticks(timing.camera_period_s),
        }

    def expected_nodes(self) -> set[str]:
        return {robot_node_id(team, rid, node) for team, rid in self.robots for node in ROBOT_NODES}

    def publish_tick(self) -> None:
        world, keys, tick = self.world, self.process.keys, self.world.tick
        for team, rid in self.robots:
            # Odometry last: in real time it triggers localisation, which then has the fix too.
            sensors = {"fix": world.fix, "camera": world.camera, "odometry": world.odometry}
            for name, read in sensors.items():
                if tick % self.every[name] == 0:
                    self.process.publish(keys.robot(team, rid, f"sensors/{name}"), read(team, rid))
        self.process.publish(keys.truth, world.truth())
        self.latency.sensors_out(tick)
        self.process.publish(keys.clock, Clock(tick=tick, t=world.t))

    def handle(self, key: str, message: object) -> None:
        if isinstance(message, Command):
            task = self.info.robots[0]
            if (message.status == "success" and self.succeeded_at is None
                    and key == self.process.keys.robot(task.team, task.id, "command")):
                self.succeeded_at = message.t
        elif isinstance(message, Ack):
            node_id = self.process.keys.relative(key).removeprefix("robot/").replace("/ack/", "/")
            self.acked[node_id] = max(self.acked.get(node_id, -1), message.tick)
        elif isinstance(message, Wheels):
            _, team, rid, _ = self.process.keys.relative(key).split("/")
            robot = (team, int(rid))
            if robot not in self.robots:
                return
            if len(message.speeds_rad_s) != self.n_wheels:
                self.process.count_invalid(key, f"{len(message.speeds_rad_s)} wheel speeds, "
                                                f"the robot has {self.n_wheels}")
                return
            self.setpoints[robot] = np.array(message.speeds_rad_s)
            self.latency.wheels_in(f"{team}/{rid}", message.command_tick)

    def apply_and_advance(self) -> None:
        for (team, rid), speeds in self.setpoints.items():
            self.world.set_wheel_setpoints(team, rid, speeds)
        self.world.advance()

    def wait_for_acks(self, expected: set[str]) -> str | None:
        """Lockstep barrier; returns a reason to stop, or None once every node acked."""
        tick = self.world.tick
        next_check = time.monotonic() + LIVENESS_CHECK_S
        while any(self.acked.get(node, -1) < tick for node in expected):
            received = self.process.poll(0.5)
            if received is not None:
                self.handle(received.key, received.message)
            if self.process.should_stop():
                return "stopped"
            if time.monotonic() > next_check:
                gone = expected - self.process.alive_nodes()
                if gone:
                    return "lost " + ", ".join(sorted(gone))
                next_check = time.monotonic() + LIVENESS_CHECK_S
        return None

    def run(self, expected: set[str]) -> str:
        last_tick = round(self.info.duration_s / self.info.timing.tick_s)
        lockstep = self.info.clock == "lockstep"
        start = time.monotonic()
        while self.world.tick < last_tick and not self._linger_over():
            self.publish_tick()
            if lockstep:
                reason = self.wait_for_acks(expected)
                if reason is not None:
                    return reason
            else:
                deadline = start + (self.world.tick + 1) * self.info.timing.tick_s
                while (remaining := deadline - time.monotonic()) > 0.0:
                    received = self.process.poll(remaining)
                    if received is not None:
                        self.handle(received.key, received.message)
                if self.process.should_stop():
                    return "stopped"
            self.apply_and_advance()
        self.process.publish(self.process.keys.truth, self.world.truth())
        self.wall_s = time.monotonic() - start
        return "task achieved" if self._linger_over() else "duration reached"

    def _linger_over(self) -> bool:
        linger = self.info.end_after_success_s
        return (linger is not None and self.succeeded_at is not None
                and self.world.t >= self.succeeded_at + linger - 1e-9)

    def figures(self) -> dict[str, float]:
        wall = self.wall_s
        rtf = self.world.t / wall if wall > 0 else 0.0
        return {"wall_s": wall, "real_time_factor": rtf} | self.latency.figures()


def run_world(
    setup: Setup,
    address: RunAddress,
    *,
    clock: str,
    seed: int,
    expect: tuple[str, ...] = (),
    cfg: tuple[str, ...] = (),
) -> int:
    """Run the world of a scenario until its duration; returns the exit code."""
    info = run_info(setup, address.run_id, clock, seed)
    world = build_world(setup, seed)
    with Process("world", address, listen=True, cfg=cfg) as process:
        shell = _WorldShell(world, info, process)
        process.serve(process.keys.info, info)
        process.subscribe(process.keys.run("robot/*/*/wheels"), Wheels)
        process.subscribe(process.keys.run("robot/*/*/ack/*"), Ack)
        process.subscribe(process.keys.run("robot/*/*/command"), Command)
        process.announce()
        log("world", f"run {address.run_id} on {address.endpoint}: waiting for robot processes")
        expected = shell.expected_nodes()
        missing = process.wait_for_nodes(expected | set(expect), STARTUP_TIMEOUT_S)
        if process.stopping:
            reason, code = "stopped", 0
        elif missing:
            reason, code = "missing " + ", ".join(sorted(missing)), 1
        else:
            reason = shell.run(expected)
            code = 0 if reason in ("duration reached", "task achieved", "stopped") else 1
        process.publish(process.keys.end, End(tick=world.tick, t=world.t, reason=reason))
        process.publish_status(world.t, final=True, figures=shell.figures())
        log("world", f"end at t = {world.t:.2f} s: {reason}")
        # The world routes the run: stay up until the others have said goodbye.
        process.wait_for_departure(expected | set(expect), DEPARTURE_TIMEOUT_S)
    return code
