"""Settling time and overshoot as Table 2 defines them (5 % of the initial error)."""

import numpy as np
import pytest

from mermaid_lite.metrics import heading_error, overshoot, premature_touches, settling_time
from primitives.kinematics import wrap_angle


def test_settling_time_of_a_first_order_decay_matches_the_analytic_value():
    t = np.arange(0.0, 10.0, 0.001)
    error = -2.0 * np.exp(-1.4 * t)  # pole at -1.4 rad/s from x = -2, as Table 1
    expected = np.log(1 / 0.05) / 1.4  # 2.14 s
    assert settling_time(t, error, 0.05) == pytest.approx(expected, abs=2e-3)
    assert overshoot(error) == 0.0


def test_settling_time_is_the_last_entry_into_the_band():
    t = np.arange(0.0, 6.0, 0.01)
    error = np.where(t < 3.0, np.exp(-3 * t), 0.0)
    error[(t > 4.0) & (t < 4.5)] = 0.2  # leaves the band again
    assert settling_time(t, error, 0.05) == pytest.approx(4.5, abs=0.011)


def test_never_settled_when_outside_at_the_end():
    t = np.linspace(0.0, 1.0, 11)
    assert settling_time(t, np.ones(11), 0.05) is None


def test_overshoot_is_the_excursion_past_the_goal_as_a_fraction():
    t = np.linspace(0.0, 10.0, 2001)
    error = 1.5 * np.exp(-t) * np.cos(2 * t)
    expected = -error.min() / 1.5
    assert overshoot(error) == pytest.approx(expected)
    assert overshoot(-error) == pytest.approx(expected)
    assert 0.2 < expected < 0.3


def test_heading_error_follows_the_way_the_robot_actually_turned():
    t = np.linspace(0.0, 5.0, 501)
    # From just under +pi, the robot turns the "long" way (positive) and ends at 2 pi = 0.
    turn_positive = np.array([wrap_angle(3.14 + (2 * np.pi - 3.14) * (1 - np.exp(-3 * s))) for s in t])
    error = heading_error(turn_positive)
    assert error[0] == pytest.approx(3.14 - 2 * np.pi) and abs(error[-1]) < 1e-5
    assert overshoot(error) == 0.0
    turn_negative = np.array([3.14 * np.exp(-3 * s) for s in t])
    assert heading_error(turn_negative) == pytest.approx(turn_negative)


def test_premature_touches_are_onsets_outside_the_channel_before_possession():
    t = np.arange(10) * 0.1
    contact = np.array([0, 1, 1, 0, 1, 0, 1, 1, 0, 1], dtype=bool)
    channel = np.array([0, 0, 0, 0, 1, 1, 0, 0, 0, 0], dtype=bool)
    # onsets at 0.1 (outside), 0.4 (in the channel: the capture), 0.6 and 0.9 (outside)
    assert premature_touches(t, contact, channel, None) == 3
    assert premature_touches(t, contact, channel, 0.5) == 1
    assert premature_touches(t, contact, np.ones(10, dtype=bool), None) == 0
