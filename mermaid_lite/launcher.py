"""Launcher: starts a run's processes and supervises them; leaves no orphans.

Every child is started with `python -m mermaid_lite.cli ...`, its output going to
`<logs>/<name>.log`. Children die with the launcher (they ask Linux for SIGTERM on parent
death, and check their parent id); the launcher forwards SIGINT/SIGTERM, and if any child fails
it stops the others. `run_scenario` is what `mermaid-lite scenario run` does.
"""

from __future__ import annotations

import json
import secrets
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType

from mermaid_lite.process import die_with_parent
from mermaid_lite.scenario import Setup
from mermaid_lite.transport import ROBOT_NODES, RunAddress, free_endpoint

STOP_GRACE_S = 10.0


@dataclass
class Child:
    name: str
    popen: subprocess.Popen[bytes]
    log_path: Path


@dataclass
class Supervisor:
    """A set of child processes that live and die together."""

    log_dir: Path
    children: list[Child] = field(default_factory=list)
    stopping: bool = False

    def __post_init__(self) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, self._on_signal)
        die_with_parent()

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        self.stopping = True

    def start(self, name: str, args: list[str]) -> Child:
        log_path = self.log_dir / f"{name.replace('/', '_')}.log"
        with log_path.open("wb") as out:
            popen = subprocess.Popen([sys.executable, "-m", "mermaid_lite.cli", *args],
                                     stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        child = Child(name, popen, log_path)
        self.children.append(child)
        return child

    def failed(self) -> list[Child]:
        return [c for c in self.children if c.popen.poll() not in (None, 0)]

    def wait(self, children: list[Child]) -> bool:
        """Wait until `children` have exited, a child failed, or a stop was requested."""
        while any(c.popen.poll() is None for c in children):
            if self.stopping or self.failed():
                return False
            time.sleep(0.05)  # polling child exit codes
        return not self.failed()

    def stop_all(self) -> None:
        """SIGTERM every child still running, then SIGKILL what is left after the grace time."""
        for child in self.children:
            if child.popen.poll() is None:
                child.popen.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + STOP_GRACE_S
        for child in self.children:
            try:
                child.popen.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                child.popen.kill()
                child.popen.wait()

    def report(self) -> str:
        lines = []
        for child in self.failed():
            tail = child.log_path.read_text(errors="replace").splitlines()[-8:]
            lines.append(f"{child.name} exited with {child.popen.returncode}; last lines of "
                         f"{child.log_path}:")
            lines += [f"    {line}" for line in tail]
        return "\n".join(lines)


def robot_args(team: str, robot_id: int, address: RunAddress, robot_config: Path | None,
               cfg: tuple[str, ...]) -> list[tuple[str, list[str]]]:
    """Command lines of one robot's four processes (default robot: the world's model)."""
    common = ["--team", team, "--id", str(robot_id), "--connect", address.endpoint,
              "--run-id", address.run_id,
              *(["--robot-config", str(robot_config)] if robot_config else []),
              *[f"--cfg={item}" for item in cfg]]
    return [(f"{team}/{robot_id}/{node}", ["node", node, *common]) for node in ROBOT_NODES]


def new_run_id(name: str) -> str:
    stem = "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in name)[:40]
    return f"{stem}-{secrets.token_hex(3)}"


def run_scenario(setup: Setup, out_dir: Path, *, clock: str, seed: int, viewer: bool,
                 cfg: tuple[str, ...] = ()) -> int:
    """Run a scenario through real processes; returns the exit code."""
    out_dir.mkdir(parents=True, exist_ok=True)
    address = RunAddress(new_run_id(setup.scenario.name), free_endpoint())
    (out_dir / "run.json").write_text(json.dumps(
        {"run_id": address.run_id, "endpoint": address.endpoint, "scenario": setup.source,
         "overrides": list(setup.overrides), "clock": clock, "seed": seed}, indent=2) + "\n")
    supervisor = Supervisor(out_dir / "logs")
    extra = [f"--cfg={item}" for item in cfg]
    try:
        world = supervisor.start("world", [
            "world", setup.source, "--listen", address.endpoint, "--run-id", address.run_id,
            "--clock", clock, "--seed", str(seed), "--expect", "recorder", *extra,
            *[f"--set={item}" for item in setup.overrides]])
        recorder = supervisor.start("recorder", [
            "record", "--out", str(out_dir), "--connect", address.endpoint,
            "--run-id", address.run_id, *(["--viewer"] if viewer else []), *extra])
        robot = setup.scenario.robot
        robots = [supervisor.start(name, args)
                  for name, args in robot_args(robot.team, robot.id, address, None, cfg)]
        ok = supervisor.wait([world, recorder, *robots])
    finally:
        supervisor.stop_all()
    if supervisor.stopping:
        print("interrupted", file=sys.stderr)
        return 130
    if not ok:
        print(supervisor.report(), file=sys.stderr)
        return 1
    return 0


def run_robot(team: str, robot_id: int, address: RunAddress, robot_config: Path | None,
              cfg: tuple[str, ...], log_dir: Path) -> int:
    """Start one robot's four processes and supervise them until they end."""
    supervisor = Supervisor(log_dir)
    try:
        children = [supervisor.start(name, args)
                    for name, args in robot_args(team, robot_id, address, robot_config, cfg)]
        ok = supervisor.wait(children)
    finally:
        supervisor.stop_all()
    if not ok and not supervisor.stopping:
        print(supervisor.report(), file=sys.stderr)
        return 1
    return 0
