"""Point tracking by feedback linearization: section 3.2 of the thesis.

State: position p (m, world frame), chassis velocity v (m/s, robot frame), orientation θ (rad)
and angular velocity ω (rad/s, held during the coming step). The discrete law also keeps
`DiscreteTrackingState`: p_e(n-1) (m, world) and v(n-1) (m/s, robot frame).
Inputs: reference p_g, ṗ_g, p̈_g (m, m/s, m/s², world frame); the measured sample period T (s).
Output: chassis acceleration a = [a_x, a_y] (m/s², robot frame).
Parameters: closed-loop poles s = -λ1, -λ2 (λ in rad/s, > 0); section 7.3 uses λ1 = λ2 = 1.

The continuous law (3.16) gives p̈_e + (λ1+λ2) ṗ_e + λ1 λ2 p_e = 0 (3.19). The discrete law
(3.20) gives p_e(n+1) = (e^{-λ1 T} + e^{-λ2 T}) p_e(n) - e^{-(λ1+λ2) T} p_e(n-1) (3.26) exactly on
the discrete model (3.22)-(3.23), given the exact p_g(n+1). Overshoot: (3.28)-(3.30).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from primitives.kinematics import B, B_dot, Vector, velocity_for_displacement


@dataclass(frozen=True)
class TrackingParams:
    """λ1, λ2 (rad/s, > 0): closed-loop poles at s = -λ1, -λ2 (3.17)-(3.19)."""

    lambda1_rad_s: float = 1.0
    lambda2_rad_s: float = 1.0

    def __post_init__(self) -> None:
        for lam in (self.lambda1_rad_s, self.lambda2_rad_s):
            if not (math.isfinite(lam) and lam > 0.0):
                raise ValueError(f"lambda must be finite and > 0 rad/s, got {lam!r}")


@dataclass(frozen=True, eq=False)
class PointReference:
    """A moving reference point, world frame: p_g (m), ṗ_g (m/s), p̈_g (m/s²)."""

    p_g: Vector
    p_g_dot: Vector
    p_g_ddot: Vector

    def ahead(self, T: float) -> Vector:
        """p_g(n+1) after T seconds at the current velocity and acceleration (exact if p̈_g is)."""
        return np.asarray(self.p_g + self.p_g_dot * T + 0.5 * self.p_g_ddot * T**2)


@dataclass(frozen=True, eq=False)
class DiscreteTrackingState:
    """Memory of (3.20): v(n-1) (m/s, robot frame) and p_e(n-1) (m, world; None at start)."""

    v_prev: Vector
    p_e_prev: Vector | None = None


def continuous_tracking(
    p: Vector, v: Vector, theta: float, omega: float, ref: PointReference, params: TrackingParams
) -> Vector:
    """a = B⁻¹(θ)(-Ḃ(θ) v + p̈_g - (Λ1+Λ2) ṗ_e - Λ1 Λ2 p_e) (3.16), with ṗ_e = B(θ) v - ṗ_g."""
    lam1, lam2 = params.lambda1_rad_s, params.lambda2_rad_s
    p_e = p - ref.p_g
    p_e_dot = B(theta) @ v - ref.p_g_dot
    rhs = -B_dot(theta, omega) @ v + ref.p_g_ddot - (lam1 + lam2) * p_e_dot - lam1 * lam2 * p_e
    return np.asarray(B(theta).T @ rhs, dtype=np.float64)


def discrete_tracking(
    state: DiscreteTrackingState,
    p: Vector,
    theta: float,
    omega: float,
    ref: PointReference,
    T: float,
    params: TrackingParams,
) -> tuple[Vector, DiscreteTrackingState]:
    """(a_n, next state) of (3.20); p_g(n+1) is `ref.ahead(T)`, and v_n = v_{n-1} + a_n T (3.23).

    On the first call p_e(n-1) is taken as e(-T) on the continuous response (3.19) through
    p_e(n) and ṗ_e(n) = B(θ_n) v_{n-1} - ṗ_g, so that at a constant T the samples follow (3.19)
    exactly and the overshoot analysis (3.28)-(3.30) applies to the discrete law as well.
    """
    lam1, lam2 = params.lambda1_rad_s, params.lambda2_rad_s
    p_e = p - ref.p_g
    p_e_prev = state.p_e_prev
    if p_e_prev is None:
        p_e_prev = error_response(p_e, B(theta) @ state.v_prev - ref.p_g_dot, lam1, lam2, -T)
    z1, z2 = math.exp(-lam1 * T), math.exp(-lam2 * T)
    # (3.26) solved for the displacement the step must make, then (3.27) solved for a_n.
    dp = -p + ref.ahead(T) + (z1 + z2) * p_e - z1 * z2 * p_e_prev
    a = (velocity_for_displacement(dp, theta, omega, T) - state.v_prev) / T  # (3.20)
    return a, DiscreteTrackingState(v_prev=state.v_prev + a * T, p_e_prev=p_e)  # (3.23)


def error_response(
    e0: ArrayLike, e_dot0: ArrayLike, lambda1: float, lambda2: float, t: float
) -> Vector:
    """e(t) solving (3.19) from e(0), ė(0), per component (t may be negative).

    e(t) = e0 e^{-λ1 t} + (ė0 + λ1 e0) (e^{-λ1 t} - e^{-λ2 t}) / (λ2 - λ1), written so that
    λ1 = λ2 gives the critically damped (e0 + (ė0 + λ e0) t) e^{-λ t} without cancellation.
    """
    x = (lambda2 - lambda1) * t
    divided_difference = t * (-math.expm1(-x) / x if x != 0.0 else 1.0)
    e0_, e_dot0_ = np.asarray(e0, dtype=np.float64), np.asarray(e_dot0, dtype=np.float64)
    return np.asarray(
        math.exp(-lambda1 * t) * (e0_ + (e_dot0_ + lambda1 * e0_) * divided_difference)
    )


def overshoots(e0: ArrayLike, e_dot0: ArrayLike, lam: float) -> NDArray[np.bool_]:
    """Per component: does (3.28) with λ1 = λ2 = λ from e(0), ė(0) cross e = 0 at some t > 0?

    It does iff λ < -ė(0)/e(0), for either sign of e(0): that is (3.29) and, multiplied out,
    λ e(0) > -ė(0) for e(0) < 0. The printed (3.30) flips the inequality a second time when
    dividing by e(0) < 0; we follow the math. e(0) = 0 never crosses again.
    """
    e0_, e_dot0_ = np.asarray(e0, dtype=np.float64), np.asarray(e_dot0, dtype=np.float64)
    return np.asarray(e0_ * (e_dot0_ + lam * e0_) < 0.0)


def overshoot_free_lambda(
    e0: ArrayLike, e_dot0: ArrayLike, lambda_desired: float, lambda_max: float = math.inf
) -> float:
    """The λ (rad/s) closest to λ_desired, at most λ_max, for which no component overshoots.

    Overshoot is avoided by λ ≥ -ė(0)/e(0) for every component closing in (ė(0) e(0) < 0); other
    components allow any λ > 0. Where it cannot be avoided:
    - when -ė(0)/e(0) > λ_max (the actuators' limit, section 4.2.6, or λ < 1/(10 T̄) for the
      continuous law, section 3.2): λ_max is returned and overshoots, as `overshoots` reports;
    - e(0) = 0 with ė(0) ≠ 0: no crossing, but an excursion (peak ė(0) / (λ exp(1)) at t = 1/λ) that
      no λ removes;
    - whenever (3.19) does not hold exactly: λ1 ≠ λ2, actuator saturation (section 3.4), or for
      the discrete law a varying T or an inexact p_g(n+1).
    """
    if not lambda_desired > 0.0:
        raise ValueError(f"lambda_desired must be > 0 rad/s, got {lambda_desired!r}")
    e0_, e_dot0_ = np.asarray(e0, dtype=np.float64), np.asarray(e_dot0, dtype=np.float64)
    closing = e0_ * e_dot0_ < 0.0
    lam = float(np.max(-e_dot0_[closing] / e0_[closing], initial=lambda_desired))
    return min(lam, lambda_max)
