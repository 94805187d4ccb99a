"""Wheel-space saturation (3.44)-(3.56): limits, direction, priorities, exact pass-through."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from actuators.saturation import saturate

R = 0.10
L = 0.20
S3 = math.sqrt(3.0) / 2.0
A17 = np.array([[0.0, -1.0, L], [-S3, 0.5, L], [S3, 0.5, L]])  # (A1.7), ERRATA 1 applied

values = st.floats(-100.0, 100.0, allow_subnormal=False)
limits = st.floats(0.1, 50.0)
priorities = st.sampled_from(["none", "linear", "angular"])


@st.composite
def parts(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    """(phi_v, phi_omega) for 3 to 6 wheels; general vectors, not only a robot's image."""
    wheels = arrays(np.float64, draw(st.integers(3, 6)), elements=values)
    return draw(wheels), draw(wheels)


def peak(x: np.ndarray) -> float:
    return float(np.max(np.abs(x)))


@given(parts(), limits, priorities)
def test_no_wheel_exceeds_the_limit_and_the_result_is_the_scaled_parts(p, limit, priority):
    phi_v, phi_w = p
    sat = saturate(phi_v, phi_w, limit, priority)
    assert peak(sat.wheels) <= limit
    assert 0.0 <= sat.k_linear <= 1.0 and 0.0 <= sat.k_angular <= 1.0
    expected = sat.k_linear * phi_v + sat.k_angular * phi_w
    np.testing.assert_allclose(sat.wheels, expected, rtol=0, atol=1e-12 * (1.0 + limit))


@given(parts(), st.floats(1.0, 10.0), priorities)
def test_unsaturated_output_equals_input_exactly(p, margin, priority):
    phi_v, phi_w = p
    limit = max(peak(phi_v + phi_w), 1e-3) * margin  # margin 1.0: a wheel exactly at the limit
    sat = saturate(phi_v, phi_w, limit, priority)
    assert np.array_equal(sat.wheels, phi_v + phi_w)
    assert (sat.k_linear, sat.k_angular) == (1.0, 1.0)


@given(parts(), limits)
def test_no_priority_scales_both_parts_alike_with_a_wheel_at_the_limit(p, limit):
    phi_v, phi_w = p
    assume(peak(phi_v + phi_w) > limit)
    sat = saturate(phi_v, phi_w, limit, "none")
    assert sat.k_linear == sat.k_angular == pytest.approx(limit / peak(phi_v + phi_w))  # (3.47)
    assert peak(sat.wheels) == pytest.approx(limit, rel=1e-12)


@given(arrays(np.float64, 3, elements=st.floats(-5.0, 5.0)), limits)
def test_no_priority_keeps_the_direction_of_the_chassis_vector(u, limit):
    phi_v = A17[:, :2] @ u[:2] / R  # (3.49)
    phi_w = A17[:, 2] * u[2] / R  # (3.50)
    sat = saturate(phi_v, phi_w, limit, "none")
    chassis = np.linalg.solve(A17 / R, sat.wheels)
    np.testing.assert_allclose(chassis, sat.k_linear * u, rtol=1e-9, atol=1e-9)


def split(p: tuple[np.ndarray, np.ndarray], mode: str) -> tuple[np.ndarray, np.ndarray]:
    """(prioritised part, other part) for `mode`."""
    return p if mode == "linear" else (p[1], p[0])


def scales(sat, mode: str) -> tuple[float, float]:
    """(factor of the prioritised part, factor of the other part)."""
    return (sat.k_linear, sat.k_angular) if mode == "linear" else (sat.k_angular, sat.k_linear)


def assert_no_effort_left(wheels: np.ndarray, other: np.ndarray, limit: float) -> None:
    """Saturated, and the other part could not grow: a wheel at the limit it pushes outwards."""
    assert peak(wheels) == pytest.approx(limit, rel=1e-12)
    pinned = (np.abs(wheels) >= limit * (1 - 1e-9)) & (np.sign(wheels) == np.sign(other))
    assert pinned.any()


@pytest.mark.parametrize("mode", ["linear", "angular"])
@given(p=parts(), fraction=st.floats(0.01, 0.99))
def test_priority_part_that_fits_is_untouched_and_the_other_gets_the_rest(mode, p, fraction):
    first, second = split(p, mode)
    assume(peak(first + second) > 1.01 * peak(first))
    limit = peak(first) + fraction * (peak(first + second) - peak(first))  # first fits, sum not
    sat = saturate(p[0], p[1], limit, mode)
    k_first, k_second = scales(sat, mode)
    assert k_first == 1.0
    assert 0.0 <= k_second < 1.0
    np.testing.assert_allclose(sat.wheels, first + k_second * second, rtol=0, atol=1e-12 * limit)
    assert_no_effort_left(sat.wheels, second, limit)  # (3.52)/(3.54)


@pytest.mark.parametrize("mode", ["linear", "angular"])
@given(p=parts(), fraction=st.floats(0.01, 1.0))
def test_priority_part_that_saturates_alone_takes_all_the_effort(mode, p, fraction):
    first, second = split(p, mode)
    limit = peak(first) * fraction  # first alone reaches or exceeds the limit
    assume(limit > 0.0 and peak(first + second) > limit)
    sat = saturate(p[0], p[1], limit, mode)
    k_first, k_second = scales(sat, mode)
    assert k_second == 0.0
    assert k_first == pytest.approx(fraction)  # limit / |first|_MAX
    np.testing.assert_allclose(sat.wheels, k_first * first, rtol=0, atol=1e-12 * limit)
    assert peak(sat.wheels) == pytest.approx(limit, rel=1e-12)


def test_priority_gives_more_than_the_printed_ratio_when_the_peak_wheel_changes():
    # A 3-wheel robot's translation (zero-sum) plus a rotation. The printed (3.52) gives
    # K = (2 - 1) / (2.5 - 1) = 2/3 and wheels [1.83, 0.33, 1.83]: effort left unused.
    sat = saturate([0.5, -1.0, 0.5], [2.0, 2.0, 2.0], 2.0, "linear")
    assert sat.k_angular == 0.75
    assert np.array_equal(sat.wheels, [2.0, 0.5, 2.0])


@pytest.mark.parametrize("mode", ["none", "linear", "angular"])
def test_zero_vectors_pass_through(mode):
    sat = saturate(np.zeros(3), np.zeros(3), 1.0, mode)
    assert np.array_equal(sat.wheels, np.zeros(3))
    assert (sat.k_linear, sat.k_angular) == (1.0, 1.0)


@pytest.mark.parametrize("mode", ["linear", "angular"])
def test_part_alone_exactly_at_the_limit_drops_the_other(mode):
    # The thesis' rule, although half of the other part would still fit (wheel 1 moves inwards).
    first, other = np.array([2.0, -0.5, -1.5]), np.array([-1.0, -1.0, -1.0])
    phi_v, phi_w = (first, other) if mode == "linear" else (other, first)
    sat = saturate(phi_v, phi_w, 2.0, mode)
    assert scales(sat, mode) == (1.0, 0.0)
    assert np.array_equal(sat.wheels, first)


@pytest.mark.parametrize("mode", ["linear", "angular"])
def test_empty_priority_part_leaves_all_the_effort_to_the_other(mode):
    first, other = np.zeros(3), np.array([3.0, -1.5, 1.5])
    phi_v, phi_w = (first, other) if mode == "linear" else (other, first)
    sat = saturate(phi_v, phi_w, 2.0, mode)
    assert scales(sat, mode) == (1.0, pytest.approx(2.0 / 3.0))
    np.testing.assert_allclose(sat.wheels, [2.0, -1.0, 1.0])


@pytest.mark.parametrize(
    ("phi_v", "phi_w", "limit", "priority"),
    [
        ([1.0, 1.0, 1.0], [1.0, 1.0, 1.0], 0.0, "none"),
        ([1.0, 1.0, 1.0], [1.0, 1.0], 1.0, "none"),
        ([1.0, 1.0, 1.0], [1.0, 1.0, 1.0], 5.0, "both"),  # even when nothing saturates
    ],
)
def test_invalid_arguments_are_rejected(phi_v, phi_w, limit, priority):
    with pytest.raises(ValueError):
        saturate(phi_v, phi_w, limit, priority)
