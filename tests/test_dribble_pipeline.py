"""Table 5 (section 7.5) through real processes: the ball pushed to the goal and never lost."""

from __future__ import annotations

import csv
import math

import pytest

from conftest import SCENARIOS, metrics, run_ok

pytestmark = pytest.mark.process

WHEEL_SPEED_LIMIT = 30.0  # rad/s, at the wheel (ERRATA 9)
WHEEL_ACCEL_LIMIT = 22.0  # rad/s², the driver's soft limit
TOLERANCE = 1.05  # the wheel servos track the driver's ramps within a few percent
THESIS_TIME_S = 20.0  # figure 39: the ball reaches the goal after roughly 20 s
R_F = 0.30  # m, chassis apothem 0.19 + ball radius 0.11
HELD_M = 0.02  # m: |‖p_r - p_b‖ - R_f| once the robot has turned round the ball and pushes


def test_table5_pushes_the_ball_to_the_goal_without_losing_it(tmp_path):
    run_ok("scenario", "run", str(SCENARIOS / "dribble_table5.toml"), "--out", str(tmp_path))
    m = metrics(tmp_path)
    assert m["success"], m
    assert m["time_s"] < THESIS_TIME_S, m
    assert not m["ball_lost"], m
    assert m["collisions"] == 0, m
    assert m["wheel_speed_max_rad_s"] <= WHEEL_SPEED_LIMIT * TOLERANCE, m
    assert m["wheel_accel_max_rad_s2"] <= WHEEL_ACCEL_LIMIT * TOLERANCE, m

    # While it pushes (from when the ball has left its start until it arrives) the ball stays
    # at R_f on the robot's x axis: ||q_R - q_B|| = 0.3 m and theta_B = 0 (figure 39).
    with open(tmp_path / "trajectory.csv", newline="") as f:
        rows = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    start = (rows[0]["ball_x_m"], rows[0]["ball_y_m"])
    pushing = [r for r in rows if r["t_s"] <= m["time_s"]
               and math.dist((r["ball_x_m"], r["ball_y_m"]), start) > 0.1]
    assert pushing, "the ball never left its start"
    for r in pushing:
        dx, dy = r["ball_x_m"] - r["x_m"], r["ball_y_m"] - r["y_m"]
        theta_b = math.remainder(math.atan2(dy, dx) - r["theta_rad"], math.tau)
        assert abs(math.hypot(dx, dy) - R_F) <= HELD_M, r
        assert abs(theta_b) <= 0.05, r


def test_a_ball_away_from_the_robot_is_intercepted_then_dribbled_to_the_goal(tmp_path):
    scenario = SCENARIOS / "dribble_recover.toml"
    run_ok("scenario", "run", str(scenario), "--out", str(tmp_path))
    m = metrics(tmp_path)
    assert m["success"], m
    assert m["collisions"] == 0, m
    modes = [s["to"] for s in m["mode_switches"]]
    assert "closing" in modes and "pushing" in modes, m
    assert modes.index("closing") < modes.index("pushing"), m

    # The scenario needs the recovery: the thesis' dribbling alone does not get the ball from
    # beside the robot to the goal.
    run_ok("scenario", "run", str(scenario), "--out", str(tmp_path / "alone"),
           "--set", "dribble.recover=false")
    alone = metrics(tmp_path / "alone")
    assert not alone["success"], alone
    assert not any(s["to"] == "closing" for s in alone["mode_switches"]), alone
