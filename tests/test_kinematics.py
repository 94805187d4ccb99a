"""Kinematics of annex A1 and the discrete position model (3.8)-(3.11)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from primitives.kinematics import (
    B,
    B_dot,
    P,
    R,
    check_period,
    discrete_position_step,
    forward_kinematics,
    inverse_kinematics,
    sinc_half,
    velocity_for_displacement,
    wheel_jacobian,
    wrap_angle,
)

THESIS_WHEELS = (math.pi, math.pi / 3.0, -math.pi / 3.0)
FOUR_WHEELS = (math.pi / 4.0, 3.0 * math.pi / 4.0, -3.0 * math.pi / 4.0, -math.pi / 4.0)
L, RADIUS = 0.2, 0.1
S3 = math.sqrt(3.0) / 2.0

angles = st.floats(-10.0, 10.0)
speeds = st.floats(-3.0, 3.0)
periods = st.floats(0.01, 0.1)
vec2 = st.tuples(speeds, speeds).map(np.array)
twists = st.tuples(speeds, speeds, st.floats(-15.0, 15.0)).map(np.array)


def test_jacobian_rows_are_a1_7_for_the_thesis_wheels() -> None:
    J = wheel_jacobian(THESIS_WHEELS, L)
    a1_7 = np.array([[0.0, -1.0, L], [-S3, 0.5, L], [S3, 0.5, L]])
    np.testing.assert_allclose(J, a1_7, atol=1e-12)
    # ERRATA 1: the second row as printed in (3.45) is not what the geometry gives.
    assert not np.allclose(J[1], [S3, 0.5, L])


def test_jacobian_for_four_wheels() -> None:
    J = wheel_jacobian(FOUR_WHEELS, L)
    assert J.shape == (4, 3)
    for row, g in zip(J, FOUR_WHEELS, strict=True):
        np.testing.assert_allclose(row, [-math.sin(g), math.cos(g), L], atol=1e-15)
    assert np.linalg.matrix_rank(J) == 3
    # A pure rotation turns every wheel at L ω / r.
    np.testing.assert_allclose(inverse_kinematics(J, RADIUS, np.array([0, 0, 2.0])), 4.0)


@pytest.mark.parametrize("wheels", [THESIS_WHEELS, FOUR_WHEELS])
@given(twist=twists)
def test_forward_of_inverse_is_identity(wheels: tuple[float, ...], twist: np.ndarray) -> None:
    J = wheel_jacobian(wheels, L)
    phi_dot = inverse_kinematics(J, RADIUS, twist)
    np.testing.assert_allclose(RADIUS * phi_dot, J @ twist, atol=1e-12)  # r φ̇ = J v
    np.testing.assert_allclose(forward_kinematics(J, RADIUS, phi_dot), twist, atol=1e-9)


@given(theta=angles, omega=st.floats(-15.0, 15.0))
def test_B_is_orthonormal_and_R_block_diagonal(theta: float, omega: float) -> None:
    b = B(theta)
    np.testing.assert_allclose(b @ b.T, np.eye(2), atol=1e-12)
    assert np.linalg.det(b) == pytest.approx(1.0)
    r = R(theta)
    np.testing.assert_array_equal(r[:2, :2], b)
    np.testing.assert_array_equal(r[2], [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(r[:2, 2], [0.0, 0.0])
    # Robot x axis seen in the world frame points along θ.
    np.testing.assert_allclose(b @ [1.0, 0.0], [math.cos(theta), math.sin(theta)])
    h = 1e-6
    fd = (B(theta + omega * h) - B(theta - omega * h)) / (2 * h)
    np.testing.assert_allclose(B_dot(theta, omega), fd, atol=1e-6)


@pytest.mark.parametrize(
    ("angle", "wrapped"),
    [
        (0.0, 0.0),
        (math.pi, math.pi),
        (-math.pi, math.pi),
        (3 * math.pi, math.pi),
        (-3 * math.pi / 2, math.pi / 2),
        (7.0, 7.0 - 2 * math.pi),
        (-1e-17, -1e-17),
    ],
)
def test_wrap_angle_examples(angle: float, wrapped: float) -> None:
    assert wrap_angle(angle) == pytest.approx(wrapped, abs=1e-15)


@given(angle=st.floats(-1e3, 1e3), k=st.integers(-5, 5))
def test_wrap_angle_range_and_period(angle: float, k: int) -> None:
    w = wrap_angle(angle)
    assert -math.pi < w <= math.pi
    assert math.cos(w) == pytest.approx(math.cos(angle), abs=1e-9)
    assert math.sin(w) == pytest.approx(math.sin(angle), abs=1e-9)
    assert abs(wrap_angle(wrap_angle(w + 2 * math.pi * k) - w)) < 1e-9


def test_sinc_half() -> None:
    assert sinc_half(0.0) == 1.0
    assert sinc_half(1.3) == pytest.approx(math.sin(0.65) / 0.65, rel=1e-15)
    assert sinc_half(-1.3) == sinc_half(1.3)
    assert abs(sinc_half(2 * math.pi)) < 1e-15


def _integrated_step(
    p: np.ndarray, theta0: float, v: np.ndarray, omega: float, T: float, n: int = 400
) -> np.ndarray:
    """p + ∫_0^T B(θ0 + ω t) v dt by composite Simpson's rule (error ~1e-15 here)."""
    t = np.linspace(0.0, T, n + 1)
    th = theta0 + omega * t
    f = np.stack([np.cos(th) * v[0] - np.sin(th) * v[1], np.sin(th) * v[0] + np.cos(th) * v[1]])
    w = np.ones(n + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    return p + (f @ w) * T / (3.0 * n)


@settings(max_examples=200)
@given(p=vec2, theta=angles, v=vec2, omega=st.floats(-40.0, 40.0), T=periods)
def test_discrete_position_step_is_exact(
    p: np.ndarray, theta: float, v: np.ndarray, omega: float, T: float
) -> None:
    np.testing.assert_allclose(
        discrete_position_step(p, theta, v, omega, T),
        _integrated_step(p, theta, v, omega, T),
        atol=1e-9,
    )


def test_discrete_position_step_properties() -> None:
    p, v, theta, T = np.array([1.0, -2.0]), np.array([0.7, 0.4]), 0.8, 0.04
    # Property 3.1: ω -> 0 gives p + B(θ) v T.
    np.testing.assert_allclose(discrete_position_step(p, theta, v, 0.0, T), p + B(theta) @ v * T)
    np.testing.assert_allclose(
        discrete_position_step(p, theta, v, 1e-9, T), p + B(theta) @ v * T, atol=1e-12
    )
    # Property 3.2: a whole revolution per step leaves the position where it was.
    np.testing.assert_allclose(discrete_position_step(p, theta, v, 2 * math.pi / T, T), p)
    # P is the rotation to the mid-step orientation.
    np.testing.assert_array_equal(P(theta, 3.0, T), B(theta + 1.5 * T))


@given(dp=vec2, theta=angles, frac=st.floats(-0.95, 0.95), T=periods)
def test_velocity_for_displacement_inverts_the_model(
    dp: np.ndarray, theta: float, frac: float, T: float
) -> None:
    omega = frac * 2 * math.pi / T
    v = velocity_for_displacement(dp, theta, omega, T)
    moved = discrete_position_step(np.zeros(2), theta, v, omega, T)
    np.testing.assert_allclose(moved, dp, atol=1e-9)


@pytest.mark.parametrize("omega_T", [2 * math.pi, -2 * math.pi, 7.0])
def test_velocity_for_displacement_refuses_the_singularity(omega_T: float) -> None:
    with pytest.raises(ValueError, match="singularity"):
        velocity_for_displacement(np.ones(2), 0.0, omega_T / 0.04, 0.04)


@pytest.mark.parametrize("T", [0.0, -0.04, math.nan, math.inf])
def test_bad_periods_are_refused(T: float) -> None:
    with pytest.raises(ValueError):
        check_period(T)
    with pytest.raises(ValueError):
        velocity_for_displacement(np.ones(2), 0.0, 0.0, T)


@given(st.floats(-np.pi, np.pi), st.floats(-10, 10),
       st.tuples(st.floats(-3, 3), st.floats(-3, 3)), st.tuples(st.floats(-3, 3), st.floats(-3, 3)))
def test_world_and_robot_accelerations_are_inverse_and_match_differentiation(theta, omega, a, v):
    from primitives.kinematics import robot_acceleration, world_acceleration

    a, v = np.array(a), np.array(v)
    a_w = world_acceleration(a, theta, omega, v)
    assert np.allclose(robot_acceleration(a_w, theta, omega, v), a, atol=1e-9)
    h = 1e-5  # d/dt of B(theta(t)) v(t), theta' = omega, v' = a, by central differences
    numeric = (B(theta + omega * h) @ (v + a * h) - B(theta - omega * h) @ (v - a * h)) / (2 * h)
    assert np.allclose(a_w, numeric, atol=1e-5)
