"""Chapter 3 in the real pipeline: goal postures reached from a grid of starts (lockstep)."""

import math

import pytest

from conftest import SCENARIOS, metrics, run_ok

pytestmark = pytest.mark.process

SETTLING_BOUND_S = 5.01  # Table 2 (simulation), for starts up to 2.5 m and half a turn away
GRID = [  # start pose, goal pose
    ((2.5, 0.0, 0.0), (0.0, 0.0, 0.0)),
    ((0.0, -2.0, math.pi / 2), (0.0, 0.0, -math.pi / 2)),        # half a turn
    ((-1.5, -1.5, -3.1), (0.0, 0.0, 0.0)),                        # half a turn the other way
    ((1.0, 2.0, 3.0), (-0.5, 0.5, -1.0)),
    ((3.0, 3.0, -1.0), (1.5, 1.0, 2.0)),
]


@pytest.mark.parametrize("law", ["discrete", "continuous"])
@pytest.mark.parametrize("start,goal", GRID, ids=[f"start{i}" for i in range(len(GRID))])
def test_goal_posture_reached_inside_the_settling_bound(tmp_path, law, start, goal):
    run_ok("scenario", "run", str(SCENARIOS / "stabilize_table1.toml"), "--out", str(tmp_path),
           "--set", "duration_s=8.0", "--set", f"robot.pose={list(start)}",
           "--set", f"goal.pose={list(goal)}", "--set", f"stabilize.law={law}")
    m = metrics(tmp_path)
    assert m["success"] and m["time_s"] <= SETTLING_BOUND_S, m
    assert max(m["overshoot"].values()) < 0.05, m
    assert m["wheel_speed_max_rad_s"] <= 30.0 * 1.05 and m["wheel_accel_max_rad_s2"] <= 22.0 * 1.05
    assert all(abs(e) < 0.05 for e in m["final_error"].values()), m
