"""Kinematics of an omnidirectional robot: annex A1 and the discrete position model of 3.1.

State: position p = [x, y] (m, world frame) and orientation θ (rad, world frame).
Inputs: chassis velocity v = [v_x, v_y] (m/s, robot frame) and angular velocity ω (rad/s), both
held constant over the measured sample period T (s); wheel speeds φ̇_i (rad/s).
Outputs: B(θ) and R(θ) (robot frame -> world frame), the wheel Jacobian J, wheel speeds, the
chassis twist [v_x, v_y, ω], the next position p_{n+1} of (3.11) and the inverse of (3.11).
Parameters: wheel angles γ_i (rad, robot frame), wheel distance L (m), wheel radius r (m).

Thesis: annex A1 (A1.1)-(A1.8); section 3.1 (3.8)-(3.11) and Property 3.2.
ERRATA 1: a wheel at angle γ_i contributes the row [-sin γ_i, cos γ_i, L] (A1.6); the printed
second row of (3.45) has a sign error. The same code serves three or four wheels.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

_TWO_PI = 2.0 * math.pi


def check_period(T: float) -> float:
    """Return the measured sample period T (s) if it is finite and positive, else ValueError."""
    if not (math.isfinite(T) and T > 0.0):
        raise ValueError(f"sample period T must be finite and > 0 s, got {T!r}")
    return T


def wrap_angle(angle: float) -> float:
    """The angle (rad) wrapped to (-π, π]."""
    r = math.remainder(angle, _TWO_PI)  # exact, in [-π, π]
    return math.pi if r <= -math.pi else r


def B(theta: float) -> Matrix:
    """Rotation of planar vectors from the robot frame to the world frame (A1.4)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def B_dot(theta: float, omega: float) -> Matrix:
    """Time derivative of B(θ) when θ̇ = ω (rad/s), as used by (3.15)-(3.16)."""
    c, s = math.cos(theta), math.sin(theta)
    return omega * np.array([[-s, -c], [c, -s]])


def R(theta: float) -> Matrix:
    """Posture rotation (A1.1): [v_x, v_y, ω] (robot frame) -> q̇ = [ẋ, ẏ, θ̇] (world frame)."""
    out = np.eye(3)
    out[:2, :2] = B(theta)
    return out


def wheel_jacobian(gamma_rad: Sequence[float], L_m: float) -> Matrix:
    """J (n x 3), rows [-sin γ_i, cos γ_i, L] (A1.6)-(A1.7), ERRATA 1: r φ̇ = J [v_x, v_y, ω]."""
    gamma = np.asarray(gamma_rad, dtype=np.float64)
    return np.column_stack([-np.sin(gamma), np.cos(gamma), np.full(gamma.shape, L_m)])


def inverse_kinematics(J: Matrix, r_m: float, twist: Vector) -> Vector:
    """Wheel speeds φ̇ (rad/s) for a chassis twist [v_x, v_y, ω] (A1.7).

    The same map takes chassis accelerations [a_x, a_y, α] to wheel accelerations (A1.8).
    """
    return np.asarray(J @ twist / r_m, dtype=np.float64)


def forward_kinematics(J: Matrix, r_m: float, phi_dot: Vector) -> Vector:
    """Chassis twist [v_x, v_y, ω] from wheel speeds φ̇ (rad/s): least squares J⁺ r φ̇ (A1.7).

    Exact for three wheels; with more wheels it is the twist that best explains the speeds.
    """
    return np.asarray(np.linalg.pinv(J) @ (r_m * np.asarray(phi_dot)), dtype=np.float64)


def sinc_half(omega_T: float) -> float:
    """sinc(ωT/2) = sin(ωT/2) / (ωT/2) of (3.10), equal to 1 at ωT = 0."""
    return float(np.sinc(omega_T / _TWO_PI))  # np.sinc(u) = sin(πu) / (πu)


def P(theta: float, omega: float, T: float) -> Matrix:
    """P(θ_n, ω_n) of (3.10): the rotation B(θ_n + ω_n T / 2) to the mid-step orientation."""
    return B(theta + 0.5 * omega * T)


def discrete_position_step(
    p: Vector, theta: float, v_robot: Vector, omega: float, T: float
) -> Vector:
    """p_{n+1} (m, world) after holding v (robot frame) and ω for T seconds from θ_n (3.11)."""
    return np.asarray(
        p + sinc_half(omega * T) * P(theta, omega, T) @ v_robot * T, dtype=np.float64
    )


def velocity_for_displacement(dp_world: Vector, theta: float, omega: float, T: float) -> Vector:
    """The v (m/s, robot frame) that moves the robot by dp (m, world) in T under (3.11).

    v = (1/T) sinc(ωT/2)⁻¹ P⁻¹(θ, ω) dp, the common core of (3.12) and (3.20). Raises
    ValueError at or beyond the first singularity |ωT| = 2π (Property 3.2), where the position
    is not controllable; the thesis assumes it unreachable (ω_MAX T ≈ 0.6 on its robot).
    """
    check_period(T)
    if not abs(omega * T) < _TWO_PI:
        raise ValueError(f"|omega*T| = {abs(omega * T):.3f} reaches the singularity 2*pi")
    # P is a rotation: P⁻¹ = Pᵀ.
    return np.asarray(
        P(theta, omega, T).T @ dp_world / (sinc_half(omega * T) * T), dtype=np.float64
    )


def world_acceleration(a_robot: Vector, theta: float, omega: float, v_robot: Vector) -> Vector:
    """p̈ = B(θ) a + Ḃ(θ, ω) v (3.15): the world acceleration of a robot-frame command a."""
    return np.asarray(B(theta) @ a_robot + B_dot(theta, omega) @ v_robot, dtype=np.float64)


def robot_acceleration(a_world: Vector, theta: float, omega: float, v_robot: Vector) -> Vector:
    """a = B⁻¹(θ)(p̈ - Ḃ(θ, ω) v) (3.15): the robot-frame command giving world acceleration p̈."""
    return np.asarray(B(theta).T @ (a_world - B_dot(theta, omega) @ v_robot), dtype=np.float64)
