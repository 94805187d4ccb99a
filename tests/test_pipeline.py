"""The whole pipeline as real processes over Zenoh with the MuJoCo world (lockstep)."""

from __future__ import annotations

import json
import math
import signal
from pathlib import Path

import msgpack
import psutil
import pytest
import zenoh

from conftest import (SCENARIOS, metrics, processes_of_run, run_ok, start_mermaid, wait_for)
from mermaid_lite.transport import Keys, session_config

pytestmark = pytest.mark.process

TABLE1_SETTLING_S = {"x": 4.77, "y": 5.01, "theta": 4.89}  # Table 2, simulation
WHEEL_SPEED_LIMIT = 30.0
WHEEL_ACCEL_LIMIT = 22.0
TOLERANCE = 1.05  # the motors' velocity servo tracks the driver's ramp within a few percent


def test_table1_converges_within_the_thesis_settling_times_and_wheel_limits(table1_run):
    m = metrics(table1_run)
    assert m["success"], m
    for axis, bound in TABLE1_SETTLING_S.items():
        assert m["settling_time_s"][axis] is not None and m["settling_time_s"][axis] <= bound, m
    assert m["wheel_speed_max_rad_s"] <= WHEEL_SPEED_LIMIT * TOLERANCE
    assert m["wheel_accel_max_rad_s2"] <= WHEEL_ACCEL_LIMIT * TOLERANCE
    assert m["wheel_accel_max_rad_s2"] > 0.5 * WHEEL_ACCEL_LIMIT  # it really drove
    assert m["collisions"] == 0 and m["invalid_messages"] == 0
    assert m["control_period_ms"]["mean"] == pytest.approx(40.0)
    assert abs(m["final_error"]["x"]) < 0.05 and abs(m["final_error"]["y"]) < 0.05


def test_a_run_writes_a_recording_with_the_robot_and_plots(table1_run):
    paths = _entity_paths(table1_run / "recording.rrd")
    for expected in ("/field/lines", "/world/robots/blue_1", "/world/trails/blue_1",
                     "/estimate/blue_1/pose", "/plots/blue_1/wheels/applied",
                     "/plots/blue_1/wheels/setpoint", "/plots/blue_1/command/velocity",
                     "/plots/blue_1/period/T", "/plots/blue_1/mode",
                     "/estimate/blue_1/markers"):
        assert expected in paths, sorted(paths)


def _entity_paths(rrd: Path) -> set[str]:
    from rerun.chunk import RrdReader

    return {str(chunk.entity_path) for chunk in RrdReader(str(rrd)).stream().to_chunks()}


def test_lockstep_is_deterministic(table1_run, tmp_path):
    again = tmp_path / "again"
    run_ok("scenario", "run", str(SCENARIOS / "stabilize_table1.toml"), "--out", str(again),
           "--clock", "lockstep")
    assert (again / "metrics.json").read_bytes() == (table1_run / "metrics.json").read_bytes()
    other_seed = tmp_path / "seed2"
    run_ok("scenario", "run", str(SCENARIOS / "stabilize_table1.toml"), "--out", str(other_seed),
           "--clock", "lockstep", "--seed", "2")
    assert (other_seed / "metrics.json").read_bytes() != (again / "metrics.json").read_bytes()


def test_no_process_survives_a_run(table1_run):
    run_id = json.loads((table1_run / "run.json").read_text())["run_id"]
    assert processes_of_run(run_id) == []


# Every key a process subscribes to, and the processes that receive it.
RECEIVERS = {
    "clock": ["blue/1/localisation", "blue/1/perception", "blue/1/navigation", "blue/1/actuator"],
    "end": ["blue/1/localisation", "blue/1/perception", "blue/1/navigation", "blue/1/actuator",
            "recorder"],
    "truth": ["recorder"],
    "robot/blue/1/sensors/odometry": ["blue/1/localisation", "blue/1/actuator"],
    "robot/blue/1/sensors/fix": ["blue/1/localisation"],
    "robot/blue/1/sensors/camera": ["blue/1/perception"],
    "robot/blue/1/pose": ["blue/1/perception", "blue/1/navigation", "recorder"],
    "robot/blue/1/percept": ["blue/1/navigation", "recorder"],
    "robot/blue/1/command": ["blue/1/actuator", "world", "recorder"],
    "robot/blue/1/wheels": ["world", "recorder"],
    "robot/blue/1/ack/localisation": ["blue/1/perception", "blue/1/navigation", "world"],
    "robot/blue/1/ack/navigation": ["blue/1/actuator", "world"],
    "status/blue/1/navigation": ["recorder"],
}
BAD_PAYLOADS = [
    b"\xc1 not msgpack",
    msgpack.packb([1, 2, 3]),
    msgpack.packb({"v": 1}),
    msgpack.packb({"v": 99, "tick": 1, "t": 0.0}),
    msgpack.packb({"v": 1, "tick": 1, "t": math.nan, "pose": [0.0, 0.0, math.inf]}),
]


def test_bad_messages_on_every_key_are_dropped_and_counted(tmp_path):
    out = tmp_path / "bad"
    launcher = start_mermaid("scenario", "run", str(SCENARIOS / "stabilize_table1.toml"),
                             "--out", str(out), "--clock", "lockstep")
    try:
        run = wait_for(lambda: _read_json(out / "run.json"), 60, "run.json")
        keys = Keys(run["run_id"])
        config = session_config(connect=run["endpoint"])
        with zenoh.open(config) as session:
            seen = []
            sub = session.declare_subscriber(keys.truth, lambda sample: seen.append(1))
            wait_for(lambda: len(seen) > 50, 120, "the run to be under way")
            for key in RECEIVERS:
                for payload in BAD_PAYLOADS:
                    session.put(keys.run(key), payload,
                                congestion_control=zenoh.CongestionControl.BLOCK)
            sub.undeclare()
        output, _ = launcher.communicate(timeout=600)
    finally:
        if launcher.poll() is None:
            launcher.kill()
    assert launcher.returncode == 0, output
    m = metrics(out)
    assert m["success"], m
    by_node = m["invalid_messages_by_node"]
    for key, receivers in RECEIVERS.items():
        for node in receivers:
            assert by_node.get(node, {}).get(key) == len(BAD_PAYLOADS), (key, node, by_node)
    expected_total = sum(len(r) for r in RECEIVERS.values()) * len(BAD_PAYLOADS)
    assert m["invalid_messages"] == expected_total


def _read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


@pytest.mark.parametrize("how", ["SIGTERM", "SIGKILL"])
def test_no_process_survives_when_the_launcher_is_stopped(tmp_path, how):
    out = tmp_path / how
    launcher = start_mermaid("scenario", "run", str(SCENARIOS / "stabilize_table1.toml"),
                             "--out", str(out), "--clock", "realtime")
    try:
        run = wait_for(lambda: _read_json(out / "run.json"), 60, "run.json")
        children = wait_for(lambda: len(processes_of_run(run["run_id"])) >= 6 and
                            processes_of_run(run["run_id"]), 60, "all six processes")
        wait_for(lambda: (out / "logs" / "world.log").exists() and
                 "waiting for robot" in (out / "logs" / "world.log").read_text(), 60,
                 "the world to be up")
        wait_for(lambda: "recording run" in (out / "logs" / "recorder.log").read_text(), 60,
                 "the recorder to record")
        launcher.send_signal(getattr(signal, how))
        launcher.wait(timeout=60)
    finally:
        if launcher.poll() is None:
            launcher.kill()
    if how == "SIGTERM":
        assert launcher.returncode == 130
        assert _read_json(out / "metrics.json") is not None  # the run so far is kept
    _, alive = psutil.wait_procs(children, timeout=30)
    running = [p for p in alive if _running(p)]  # an unreaped zombie has exited
    assert running == [], [p.cmdline() for p in running]


def _running(process: psutil.Process) -> bool:
    try:
        return process.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def test_the_driver_brakes_when_navigation_freezes_and_resumes_after(tmp_path):
    """Realtime: SIGSTOP navigation mid-drive; the actuator's watchdog brakes within the limits."""
    out = tmp_path / "watchdog"
    launcher = start_mermaid("scenario", "run", str(SCENARIOS / "stabilize_table1.toml"),
                             "--out", str(out), "--clock", "realtime", "--set", "duration_s=30.0")
    wheels: list[tuple[bool, list[float]]] = []
    try:
        run = wait_for(lambda: _read_json(out / "run.json"), 60, "run.json")
        keys = Keys(run["run_id"])
        with zenoh.open(session_config(connect=run["endpoint"])) as session:
            def take(sample):
                message = msgpack.unpackb(sample.payload.to_bytes())
                wheels.append((message["watchdog"], message["speeds_rad_s"]))

            sub = session.declare_subscriber(keys.robot("blue", 1, "wheels"), take)
            wait_for(lambda: wheels and max(map(abs, wheels[-1][1])) > 5.0, 120, "the robot driving")
            navigation = next(p for p in processes_of_run(run["run_id"])
                              if "navigation" in p.cmdline())
            navigation.suspend()
            frozen_at = len(wheels)
            wait_for(lambda: any(w for w, _ in wheels[frozen_at:]), 5, "the watchdog")
            wait_for(lambda: wheels[-1][0] and max(map(abs, wheels[-1][1])) < 1e-6, 5, "a stop")
            braking = [s for w, s in wheels[frozen_at:] if w]
            navigation.resume()
            resumed_at = len(wheels)
            wait_for(lambda: any(not w for w, _ in wheels[resumed_at:]), 10, "commands again")
            sub.undeclare()
        launcher.send_signal(signal.SIGTERM)
        launcher.wait(timeout=60)
    finally:
        if launcher.poll() is None:
            launcher.kill()
    assert len(braking) > 5
    step_limit = 22.0 * 0.01 * (1 + 1e-6)  # rad/s per 10 ms driver period
    for before, after in zip(braking, braking[1:]):
        assert max(abs(a - b) for a, b in zip(before, after)) <= step_limit
        assert all(abs(a) <= abs(b) + 1e-9 for a, b in zip(after, before))  # monotonic
