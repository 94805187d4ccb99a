"""Command shaping: the bounds it promises, and what it buys behind the real driver."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mermaid_lite.metrics import heading_error, overshoot, settling_time
from mermaid_lite.navigation.actions import GoToPosture
from mermaid_lite.scenario import Goal, StabilizeParams
from plant import ROBOT, drive
from primitives.shaping import braking_speed, motion_budget, shape_velocity

BUDGET = motion_budget(ROBOT.wheel_radius_m, ROBOT.wheel_distance_m, ROBOT.max_wheel_accel_rad_s2)


def test_budget_splits_the_rim_acceleration():
    assert BUDGET.linear_m_s2 == pytest.approx(0.4 * 2.2)
    assert BUDGET.angular_rad_s2 == pytest.approx(0.3 * 2.2 / 0.2)
    assert BUDGET.coupling_m_s2 == pytest.approx(0.3 * 2.2)
    with pytest.raises(ValueError):
        motion_budget(0.1, 0.2, 22.0, (0.5, 0.5, 0.5))


@given(st.floats(0.0, 10.0), st.floats(0.1, 5.0), st.floats(0.005, 0.1))
def test_braking_speed_stops_exactly_within_the_distance(distance, decel, T):
    u = braking_speed(distance, decel, T)
    assert u >= 0.0
    assert u * T + u * u / (2 * decel) == pytest.approx(distance, abs=1e-9)


@given(st.floats(-4, 4), st.floats(-4, 4), st.floats(-15, 15), st.floats(0, 5), st.floats(-3.2, 3.2))
def test_shaped_commands_respect_every_bound_and_keep_directions(vx, vy, omega, distance, angle):
    v, w = shape_velocity(np.array([vx, vy]), omega, distance, angle, BUDGET, 0.04)
    speed = float(np.linalg.norm(v))
    assert speed <= braking_speed(distance, BUDGET.linear_m_s2, 0.04) + 1e-9
    assert abs(w) <= braking_speed(abs(angle), BUDGET.angular_rad_s2, 0.04) + 1e-9
    assert speed * abs(w) <= BUDGET.coupling_m_s2 + 1e-9
    assert speed <= math.hypot(vx, vy) + 1e-12 and abs(w) <= abs(omega)
    if speed > 1e-9:
        assert np.allclose(v / speed, np.array([vx, vy]) / math.hypot(vx, vy))
    assert w == 0.0 or math.copysign(1, w) == math.copysign(1, omega)


def test_small_commands_near_the_goal_are_untouched():
    v, w = shape_velocity(np.array([0.05, -0.02]), 0.1, 0.05, 0.05, BUDGET, 0.04)
    assert np.array_equal(v, [0.05, -0.02]) and w == 0.1


def _table1(profile: str, law: str) -> tuple[dict, dict]:
    action = GoToPosture(Goal(pose=(0.0, 0.0, 0.0)), StabilizeParams(law=law, profile=profile),
                         ROBOT)
    times, poses = drive(action, (-2.0, 1.5, 3.14159), 10.0)
    error = poses.copy()
    error[:, 2] = heading_error(error[:, 2])
    axes = ("x", "y", "theta")
    return ({a: settling_time(times, error[:, i], 0.05) for i, a in enumerate(axes)},
            {a: overshoot(error[:, i]) for i, a in enumerate(axes)})


@pytest.mark.parametrize("law", ["discrete", "continuous"])
def test_shaping_removes_the_overshoot_the_wheel_limits_cause_and_settles_faster(law):
    _, thesis_overshoot = _table1("thesis", law)
    settling, shaped_overshoot = _table1("shaped", law)
    assert thesis_overshoot["theta"] > 0.3  # the printed laws behind the 22 rad/s^2 limit
    assert max(shaped_overshoot.values()) < 0.05
    thesis_simulation = {"x": 4.77, "y": 5.01, "theta": 4.89}  # Table 2
    for axis, bound in thesis_simulation.items():
        assert settling[axis] is not None and settling[axis] < bound
