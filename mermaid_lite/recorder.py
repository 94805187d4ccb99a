"""Recorder process: turns a run's published state into a rerun recording and metrics.

It subscribes to ground truth and to what the robots publish, feeds the rerun sink and the
metrics, and after `end` waits for every process' final status (their invalid-message counts
and wall-clock figures) before it writes `metrics.json` (simulated-time figures only),
`trajectory.csv` (the task robot's ground truth per tick) and `timing.json` (wall-clock
figures).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import rerun as rr

from mermaid_lite.messages import Command, End, Percept, Pose, RunInfo, Status, Truth, Wheels
from mermaid_lite.metrics import RunMetrics
from mermaid_lite.process import Process, log
from mermaid_lite.transport import ROBOT_NODES, RunAddress, robot_node_id
from mermaid_lite.viz import RerunSink

NODE_ID = "recorder"
INFO_TIMEOUT_S = 60.0
FINAL_STATUS_TIMEOUT_S = 15.0  # after the world's End, for each node's last status
STOPPED_STATUS_TIMEOUT_S = 2.0  # when stopped: the launcher SIGKILLs after STOP_GRACE_S


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def live_viewer() -> rr.GrpcSink | None:
    """Spawn a native rerun viewer and return a sink to it, or None without a display."""
    if not has_display():
        log(NODE_ID, "--viewer: no display here; recording to the file only "
                     "(open it later with `rerun recording.rrd`)")
        return None
    rr.spawn(port=9876, connect=False)
    return rr.GrpcSink(url="rerun+http://127.0.0.1:9876/proxy")


class _Recorder:
    def __init__(self, info: RunInfo, process: Process, sink: RerunSink) -> None:
        self.info = info
        self.process = process
        self.sink = sink
        self.metrics = RunMetrics(info)
        self.finals: dict[str, Status] = {}
        self.expected = {"world"} | {
            robot_node_id(r.team, r.id, node) for r in info.robots for node in ROBOT_NODES
        }

    def handle(self, key: str, message: Any) -> bool:
        """Take one message; True once the run has ended."""
        if isinstance(message, Truth):
            self.metrics.truth(message)
            self.sink.truth(message)
        elif isinstance(message, Status):
            if message.final:
                self.finals[message.node] = message
        elif isinstance(message, End):
            return True
        else:
            _, team, rid, _ = self.process.keys.relative(key).split("/", 3)
            robot_id = int(rid)
            if isinstance(message, Command):
                self.metrics.command(team, robot_id, message)
                self.sink.command(team, robot_id, message)
            elif isinstance(message, Wheels):
                self.sink.wheels(team, robot_id, message)
            elif isinstance(message, Pose):
                self.sink.pose(team, robot_id, message)
            elif isinstance(message, Percept):
                self.sink.percept(team, robot_id, message)
        return False

    def run(self) -> str:
        ended = False
        while not ended and not self.process.should_stop():
            received = self.process.poll(1.0)
            if received is not None:
                ended = self.handle(received.key, received.message)
        wait = STOPPED_STATUS_TIMEOUT_S if self.process.should_stop() else FINAL_STATUS_TIMEOUT_S
        deadline = time.monotonic() + wait
        while not self.expected <= self.finals.keys() and time.monotonic() < deadline:
            received = self.process.poll(0.2)
            if received is not None:
                self.handle(received.key, received.message)
        missing = self.expected - self.finals.keys()
        return "ended" if ended and not missing else f"incomplete: no final status from {sorted(missing)}"

    def write(self, out_dir: Path) -> dict[str, Any]:
        invalid = {node: dict(status.invalid) for node, status in self.finals.items()}
        invalid[NODE_ID] = dict(self.process.invalid)
        metrics = self.metrics.result(invalid)
        (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        (out_dir / "trajectory.csv").write_text(self.metrics.trajectory_csv())
        timing = {node: status.figures for node, status in sorted(self.finals.items())
                  if status.figures}
        (out_dir / "timing.json").write_text(json.dumps(timing, indent=2) + "\n")
        return metrics


def run_recorder(address: RunAddress, out_dir: Path, *, viewer: bool = False,
                 cfg: tuple[str, ...] = ()) -> int:
    """Record one run into out_dir; returns the exit code."""
    out_dir.mkdir(parents=True, exist_ok=True)
    with Process(NODE_ID, address, cfg=cfg) as process:
        info = process.query(process.keys.info, RunInfo, INFO_TIMEOUT_S)
        if info is None:
            log(NODE_ID, f"no answer from the world on {process.keys.info}")
            return 0 if process.stopping else 1
        sink = RerunSink(info, out_dir / "recording.rrd", live_viewer() if viewer else None)
        recorder = _Recorder(info, process, sink)
        keys = process.keys
        process.subscribe(keys.truth, Truth)
        process.subscribe(keys.end, End)
        process.subscribe(keys.run("status/**"), Status)
        for name, kind in (("command", Command), ("wheels", Wheels), ("pose", Pose),
                           ("percept", Percept)):
            process.subscribe(keys.run(f"robot/*/*/{name}"), kind)
        process.announce()
        log(NODE_ID, f"recording run {address.run_id} into {out_dir}")
        outcome = recorder.run()
        recorder.write(out_dir)
        sink.close()
        log(NODE_ID, f"wrote {out_dir}/metrics.json and recording.rrd ({outcome})")
    return 0 if outcome == "ended" else 1
