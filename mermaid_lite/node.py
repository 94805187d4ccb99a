"""Robot processes: a pure core behind a scheduler that runs it in lockstep or in real time.

A `RobotNode` declares its inputs (keys relative to its robot), the robot processes it waits
for in lockstep (`upstream`), and when it runs: on the arrival of a `trigger` input, or every
`period_s` (possibly varied per cycle by `next_period_s`). `run_robot_node` is the thin shell
around it:

- lockstep: on `clock` tick k, once every upstream process has acknowledged k (their outputs
  of k, published before the ack, have then arrived: Zenoh keeps order per link), the node
  steps if it is due, publishes its outputs, then publishes `ack/<name>` for k. The world
  advances only when every robot process has acknowledged k.
- realtime: triggered nodes step on each trigger input; periodic nodes on a wall-clock timer,
  so the period they measure varies as on the real robot.
"""

from __future__ import annotations

import abc
import time
from typing import Any, ClassVar

import msgspec

from mermaid_lite.config import RobotConfig
from mermaid_lite.messages import Ack, Clock, End, InvalidMessage, RunInfo
from mermaid_lite.process import Process, log
from mermaid_lite.transport import RunAddress, robot_node_id

INFO_TIMEOUT_S = 60.0
Output = tuple[str, msgspec.Struct]


class RobotNode(abc.ABC):
    """A robot process' core: inputs in, outputs (robot-relative key, message) out."""

    name: ClassVar[str]
    upstream: ClassVar[tuple[str, ...]] = ()
    trigger: ClassVar[str | None] = None  # input whose arrival triggers a step; None: periodic

    def __init__(self, team: str, robot_id: int, info: RunInfo, robot: RobotConfig) -> None:
        self.team = team
        self.robot_id = robot_id
        self.info = info
        self.robot = robot

    @property
    @abc.abstractmethod
    def inputs(self) -> dict[str, type[msgspec.Struct]]:
        """Robot-relative key -> message type."""

    @property
    def period_s(self) -> float:
        """Nominal period of a periodic node (ignored when it has a trigger)."""
        return self.info.timing.tick_s

    def next_period_s(self) -> float:
        """Time until the next step after this one (a node may vary it, e.g. to add jitter)."""
        return self.period_s

    @abc.abstractmethod
    def on_input(self, name: str, message: Any) -> None:
        """Take one validated input; raise InvalidMessage if it is well-formed but unusable."""

    @abc.abstractmethod
    def step(self, now: float, tick: int) -> list[Output]:
        """Compute at `now` (simulated time in lockstep, wall time in real time)."""

    def figures(self) -> dict[str, float]:
        """Wall-clock figures for the final status (never part of metrics.json)."""
        return {}


class _Shell:
    """Runs one RobotNode inside a Process."""

    def __init__(self, node: RobotNode, process: Process) -> None:
        self.node = node
        self.process = process
        keys = process.keys
        self._names = {keys.robot(node.team, node.robot_id, name): name for name in node.inputs}
        self._latest_tick = 0
        self._triggered = False

    def publish(self, outputs: list[Output]) -> None:
        keys, node = self.process.keys, self.node
        for name, message in outputs:
            self.process.publish(keys.robot(node.team, node.robot_id, name), message)

    def take(self, key: str, message: Any) -> None:
        name = self._names[key]
        try:
            self.node.on_input(name, message)
        except InvalidMessage as err:
            self.process.count_invalid(key, str(err))
            return
        self._latest_tick = max(self._latest_tick, getattr(message, "tick", 0))
        self._triggered |= name == self.node.trigger

    def run_lockstep(self) -> None:
        node, process = self.node, self.process
        ack_key = process.keys.robot(node.team, node.robot_id, f"ack/{node.name}")
        acked = {name: -1 for name in node.upstream}
        tick_s = node.info.timing.tick_s
        clock: Clock | None = None
        next_due = 0.0  # simulated time; a node is due at the first tick at or after it
        while not process.should_stop():
            received = process.poll(1.0)
            if received is None:
                continue
            message = received.message
            if isinstance(message, End):
                return
            if isinstance(message, Clock):
                clock = message
            elif isinstance(message, Ack):
                acked[message.node] = max(acked.get(message.node, -1), message.tick)
            else:
                self.take(received.key, message)
            if clock is None or any(acked[name] < clock.tick for name in node.upstream):
                continue
            due = self._triggered if node.trigger else clock.t >= next_due - 1e-9
            if due:
                self.publish(node.step(clock.t, clock.tick))
                self._triggered = False
                next_due = max(next_due + node.next_period_s(), clock.t + 0.5 * tick_s)
            process.publish(ack_key, Ack(tick=clock.tick, node=node.name))
            clock = None

    def run_realtime(self) -> None:
        node, process = self.node, self.process
        start = time.monotonic()
        next_due = start + node.period_s
        while not process.should_stop():
            now = time.monotonic()
            wait = 0.5 if node.trigger else max(0.0, next_due - now)
            received = process.poll(wait)
            if received is not None:
                if isinstance(received.message, End):
                    return
                self.take(received.key, received.message)
            now = time.monotonic()
            if node.trigger and self._triggered:
                self._triggered = False
                self.publish(node.step(now - start, self._latest_tick))
            elif not node.trigger and now >= next_due:
                next_due = max(next_due + node.next_period_s(), now)
                self.publish(node.step(now - start, self._latest_tick))


def run_robot_node(
    kind: type[RobotNode],
    team: str,
    robot_id: int,
    address: RunAddress,
    robot: RobotConfig | None = None,
    cfg: tuple[str, ...] = (),
) -> int:
    """Run one robot process until the run ends or it is stopped. Returns the exit code.

    `robot` is the robot's own configuration; by default the one the world simulates.
    """
    node_id = robot_node_id(team, robot_id, kind.name)
    with Process(node_id, address, cfg=cfg) as process:
        info = process.query(process.keys.info, RunInfo, INFO_TIMEOUT_S)
        if info is None:
            if process.stopping:
                return 0
            log(node_id, f"no answer from the world on {process.keys.info} within {INFO_TIMEOUT_S:.0f} s")
            return 1
        node = kind(team, robot_id, info, robot or info.robot)
        shell = _Shell(node, process)
        keys = process.keys
        for name, message_type in node.inputs.items():
            process.subscribe(keys.robot(team, robot_id, name), message_type)
        process.subscribe(keys.end, End)
        if info.clock == "lockstep":
            process.subscribe(keys.clock, Clock)
            for name in node.upstream:
                process.subscribe(keys.robot(team, robot_id, f"ack/{name}"), Ack)
        process.announce()
        if info.clock == "lockstep":
            shell.run_lockstep()
        else:
            shell.run_realtime()
        process.publish_status(0.0, final=True, figures=node.figures())
    return 0
