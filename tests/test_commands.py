"""The world, a robot and the recorder started on their own, as on separate hosts; --help."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from conftest import ROOT, metrics
from mermaid_lite.cli import build_parser
from mermaid_lite.transport import free_endpoint

SHORT = """
name = "short"
task = "stabilize"
duration_s = 3.0
seed = 4
[robot]
pose = [0.5, -0.4, 0.3]
[goal]
pose = [0.0, 0.0, 0.0]
"""


@pytest.mark.process
def test_world_robot_and_recorder_started_separately_complete_a_run(tmp_path):
    scenario = tmp_path / "short.toml"
    scenario.write_text(SHORT)
    endpoint, run_id = free_endpoint(), "standalone-test"
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}

    def start(*args):
        return subprocess.Popen([sys.executable, "-m", "mermaid_lite.cli", *args], cwd=ROOT,
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

    common = ["--run-id", run_id]
    robot = start("robot", "--team", "blue", "--id", "1", "--connect", endpoint,
                  "--logs", str(tmp_path / "logs"), *common)  # before the world: it waits
    world = start("world", str(scenario), "--listen", endpoint, "--expect", "recorder", *common)
    recorder = start("record", "--out", str(tmp_path / "out"), "--connect", endpoint,
                     "--viewer", *common)  # no display: records to the file, nothing waits
    outputs = {}
    try:
        for name, proc in (("world", world), ("recorder", recorder), ("robot", robot)):
            outputs[name] = proc.communicate(timeout=180)[0]
    finally:
        for proc in (world, recorder, robot):
            if proc.poll() is None:
                proc.kill()
    assert (world.returncode, recorder.returncode, robot.returncode) == (0, 0, 0), outputs
    assert "no display" in outputs["recorder"]
    m = metrics(tmp_path / "out")
    assert m["success"] and m["invalid_messages"] == 0, m
    assert (tmp_path / "out" / "recording.rrd").stat().st_size > 10_000


@pytest.mark.parametrize("command", [[], ["scenario"], ["scenario", "run"], ["scenario", "check"],
                                     ["world"], ["robot"], ["node"], ["record"]])
def test_every_command_has_help_that_names_its_defaults(command, capsys):
    with pytest.raises(SystemExit) as done:
        build_parser().parse_args([*command, "--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    assert "usage: mermaid-lite" in text
    if command in (["world"], ["robot"], ["node"], ["record"]):
        assert "default: " in text and "--run-id" in text
