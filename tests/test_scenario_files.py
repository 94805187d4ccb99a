"""Scenario and configuration files: bad ones exit 2 naming the file and the field."""

import subprocess
import sys
from pathlib import Path

import pytest

from mermaid_lite.cli import main
from mermaid_lite.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
TABLE1 = ROOT / "scenarios" / "stabilize_table1.toml"


def test_shipped_scenario_matches_table_1():
    setup = load_scenario(TABLE1)
    s = setup.scenario
    assert s.robot.pose == pytest.approx((-2.0, 1.5, 3.14159))
    assert s.goal is not None and s.goal.pose == (0.0, 0.0, 0.0)
    assert s.stabilize.position_pole_rad_s == -1.4 and s.stabilize.orientation_pole_z == 0.89
    assert setup.robot.wheel_radius_m == 0.10 and setup.robot.wheel_distance_m == 0.20


TOP = {"name": '"t"', "task": '"stabilize"', "duration_s": "1.0", "clock": '"lockstep"'}
TABLES = {"robot": "pose = [0.0, 0.0, 0.0]", "goal": "pose = [1.0, 0.0, 0.0]"}

BAD = {  # case: (top-level or table overrides, what the message must name)
    "wrong type": ({"duration_s": '"long"'}, "field duration_s"),
    "negative duration": ({"duration_s": "-1.0"}, "field duration_s"),
    "unknown task": ({"task": '"fly"'}, "field task"),
    "bad clock": ({"clock": '"fast"'}, "field clock"),
    "short pose": ({"[robot]": "pose = [1.0, 2.0]"}, "field robot.pose"),
    "unknown key": ({"[robot]": "pose = [0.0, 0.0, 0.0]\nspeed = 3"}, "unknown field `speed`"),
    "outside the field": ({"[robot]": "pose = [30.0, 0.0, 0.0]"}, "field robot.pose"),
    "positive pole": ({"[stabilize]": "position_pole_rad_s = 1.4"},
                      "field stabilize.position_pole_rad_s"),
}


def _scenario(tmp_path: Path, overrides: dict[str, str]) -> Path:
    top = TOP | {k: v for k, v in overrides.items() if not k.startswith("[")}
    tables = TABLES | {k.strip("[]"): v for k, v in overrides.items() if k.startswith("[")}
    lines = [f"{k} = {v}" for k, v in top.items()]
    lines += [f"[{k}]\n{v}" for k, v in tables.items()]
    path = tmp_path / "bad.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenario_exits_2_naming_file_and_field(case, tmp_path, capsys):
    overrides, field = BAD[case]
    path = _scenario(tmp_path, overrides)
    assert main(["scenario", "check", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and field in err, err


def test_bad_config_file_referenced_by_a_scenario_is_named(tmp_path, capsys):
    (tmp_path / "robot.toml").write_text("wheel_radius_m = -0.1\n")
    path = _scenario(tmp_path, {"[configs]": 'robot = "robot.toml"'})
    assert main(["scenario", "check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "robot.toml" in err and "field wheel_radius_m" in err, err


def test_missing_file_and_broken_toml_exit_2(tmp_path, capsys):
    assert main(["scenario", "check", str(tmp_path / "nope.toml")]) == 2
    broken = tmp_path / "broken.toml"
    broken.write_text("[robot\npose = 1\n")
    assert main(["scenario", "run", str(broken), "--out", str(tmp_path / "o")]) == 2
    assert "not valid TOML" in capsys.readouterr().err


def test_the_installed_command_exits_2_on_a_bad_scenario(tmp_path):
    path = _scenario(tmp_path, {"duration_s": '"long"'})
    done = subprocess.run([sys.executable, "-m", "mermaid_lite.cli", "scenario", "run", str(path),
                           "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "field duration_s" in done.stderr and str(path) in done.stderr
