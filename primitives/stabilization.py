"""Point stabilization by feedback linearization: section 3.1 of the thesis.

State: position p = [x, y] (m, world frame), orientation θ_n (rad, world frame).
Inputs: goal p_g (m, world frame); for the discrete law also the angular velocity ω_n (rad/s)
the robot will hold during the coming step (the orientation command of this tick) and the
measured sample period T (s).
Output: chassis velocity v = [v_x, v_y] (m/s, robot frame).
Parameters: the continuous-time closed-loop poles, the diagonal of a Hurwitz A (rad/s, < 0).

With the error p_e = p - p_g, the continuous law (3.2) gives ṗ_e = A p_e (3.4); the discrete law
(3.12) gives p_e(n+1) = e^{AT} p_e(n) (3.5) exactly on the discrete model (3.11), emulating the
same continuous A for whatever T was measured this call. ERRATA 2: (3.12) is printed on p_n;
it acts on the error p_n - p_g.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from primitives.kinematics import B, Matrix, Vector, velocity_for_displacement


@dataclass(frozen=True)
class StabilizationParams:
    """Continuous-time closed-loop poles of x and y (rad/s, negative); section 7.1 uses -1.4."""

    poles_rad_s: tuple[float, float] = (-1.4, -1.4)

    def __post_init__(self) -> None:
        if not all(math.isfinite(s) and s < 0.0 for s in self.poles_rad_s):
            raise ValueError(f"poles must be finite and < 0 rad/s (A Hurwitz): {self.poles_rad_s}")

    @property
    def A(self) -> Matrix:
        """The diagonal Hurwitz matrix A of (3.2) (rad/s)."""
        return np.diag(self.poles_rad_s)

    def e_AT(self, T: float) -> Matrix:
        """e^{AT} of (3.5) for a sample period T (s)."""
        return np.diag(np.exp(np.asarray(self.poles_rad_s) * T))


def continuous_stabilization(
    p: Vector, p_g: Vector, theta: float, params: StabilizationParams
) -> Vector:
    """v = B⁻¹(θ) A (p - p_g) (3.2); B is a rotation, so B⁻¹ = Bᵀ."""
    return np.asarray(B(theta).T @ params.A @ (p - p_g), dtype=np.float64)


def discrete_stabilization(
    p: Vector, p_g: Vector, theta: float, omega: float, T: float, params: StabilizationParams
) -> Vector:
    """v_n = (1/T) sinc(ω_n T/2)⁻¹ P⁻¹(θ_n, ω_n) (e^{AT} - I)(p_n - p_g) (3.12), ERRATA 2."""
    dp = (params.e_AT(T) - np.eye(2)) @ (p - p_g)
    return velocity_for_displacement(dp, theta, omega, T)
