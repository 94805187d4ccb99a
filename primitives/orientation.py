"""Orientation control, velocity and torque forms, and bearing references: section 3.3.

State: orientation θ_n (rad, world frame); the torque form also keeps `TorqueOrientationState`,
the previous error e_{n-1} (rad).
Inputs: an `OrientationReference` θ_r (rad), ω_r (rad/s), α_r (rad/s²); the measured sample
period T (s).
Outputs: angular velocity ω_n (rad/s) for the velocity form (3.37); angular acceleration α_n
(rad/s²) for the torque form (3.43).
Parameters: the velocity form's closed-loop pole z = α (3.36); the torque form's lead zero b
and closed-loop poles (z-plane), from which η = K T² (3.41) is computed.

The error e_n = θ_r - θ_n is wrapped to (-π, π] so the robot turns the short way.

Feed-forward (optional, off by default as in the thesis): the velocity form adds ω_r, which
removes its steady error ω_r T / (1 - α) to a ramp (the error then obeys e_{n+1} = α e_n for
any reference of constant velocity); the torque form adds α_r, which removes its constant error
α_r T² / (η (1 - b)) to a parabola. The torque loop has two integrators, so without
feed-forward a ramp is already followed with zero steady-state error.

ERRATA 3: η = 0.661 of (3.41) does not place the stated poles; η is computed here from b and
the desired poles. The loop G_a(z) D_a(z) of (3.39)-(3.40) closes on
z³ + (η/2 - 2) z² + (1 + η (1-b)/2) z - η b/2 = 0, whose roots depend on η and b only, so K = η/T²
places them for every T.

`face_point` gives the bearing from p to a (moving) point q, with its rates for feed-forward:
an orientation reference independent of the position reference.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import permutations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from primitives.kinematics import Vector, check_period, wrap_angle

# Section 3.3.2: the lead zero and the closed-loop poles the thesis designs for.
THESIS_LEAD_ZERO = 0.86
THESIS_TORQUE_POLES: tuple[complex, ...] = (0.533, 0.533, 0.703)
# How far (in z) the poles may land from the wanted ones: the printed three-digit poles land
# within 4e-3 (a double pole splits by the square root of any error in η).
_POLE_TOL = 1e-2


@dataclass(frozen=True)
class OrientationReference:
    """θ_r (rad, world frame), ω_r (rad/s) and α_r (rad/s²) of the reference orientation."""

    theta_r: float
    omega_r: float = 0.0
    alpha_r: float = 0.0


def face_point(
    p: Vector, q: Vector, d_dot: ArrayLike = (0.0, 0.0), d_ddot: ArrayLike = (0.0, 0.0)
) -> OrientationReference:
    """The orientation facing q from p (m, world), with ω_r and α_r if q moves relative to p.

    d = q - p; d_dot = q̇ - ṗ (m/s) and d_ddot = q̈ - p̈ (m/s²), world frame. θ_r = atan2(d_y, d_x),
    ω_r = (d × ḋ)/|d|², α_r = (d × d̈)/|d|² - 2 (d·ḋ)(d × ḋ)/|d|⁴. ValueError if q = p.
    """
    d = np.asarray(q, dtype=np.float64) - np.asarray(p, dtype=np.float64)
    dd, ddd = np.asarray(d_dot, dtype=np.float64), np.asarray(d_ddot, dtype=np.float64)
    r2 = float(d @ d)
    if r2 == 0.0:
        raise ValueError("the bearing to a point at the robot's own position is undefined")
    cross_v = float(d[0] * dd[1] - d[1] * dd[0])
    cross_a = float(d[0] * ddd[1] - d[1] * ddd[0])
    return OrientationReference(
        theta_r=math.atan2(d[1], d[0]),
        omega_r=cross_v / r2,
        alpha_r=cross_a / r2 - 2.0 * float(d @ dd) * cross_v / r2**2,
    )


@dataclass(frozen=True)
class VelocityOrientationParams:
    """Closed-loop pole z = α (0 ≤ α < 1; 0.89 on the ISocRob robots) and ω_r feed-forward."""

    alpha: float = 0.89
    feed_forward: bool = False

    def __post_init__(self) -> None:
        if not 0.0 <= self.alpha < 1.0:
            raise ValueError(f"alpha must be in [0, 1), got {self.alpha!r}")


def orientation_velocity(
    theta: float, ref: OrientationReference, T: float, params: VelocityOrientationParams
) -> float:
    """ω_n = (1 - α)/T e_n (3.36)-(3.37), plus ω_r with feed-forward."""
    omega = (1.0 - params.alpha) / check_period(T) * wrap_angle(ref.theta_r - theta)
    return omega + ref.omega_r if params.feed_forward else omega


def lead_char_poly(eta: float, b: float) -> NDArray[np.float64]:
    """Coefficients, highest first, of z(z-1)² + (η/2)(z-b)(z+1): 1 + G_a D_a = 0 (3.39)-(3.40)."""
    return np.array([1.0, eta / 2.0 - 2.0, 1.0 + eta * (1.0 - b) / 2.0, -eta * b / 2.0])


def lead_eta(b: float, poles: Sequence[complex], tol: float = _POLE_TOL) -> float:
    """η = K T² (3.41) placing the closed-loop poles at `poles` (z-plane) with the lead zero b.

    With b fixed the loop has one free parameter, so three poles over-determine it. The
    characteristic polynomial is affine in η, c(z) = z(z-1)² + η (z-b)(z+1)/2, so η is fitted by
    least squares on c(z_i) = 0 over the wanted poles. ValueError if the poles it then gives
    miss the wanted ones by more than tol (they are not on the root locus of this b).
    """
    z = np.asarray(poles, dtype=np.complex128)
    if z.shape != (3,):
        raise ValueError(f"need three poles, got {poles!r}")
    n, m = z * (z - 1.0) ** 2, (z - b) * (z + 1.0) / 2.0
    eta = float(-np.real(np.vdot(m, n)) / np.real(np.vdot(m, m)))
    got = np.roots(lead_char_poly(eta, b))
    miss = min(float(np.max(np.abs(got[list(k)] - z))) for k in permutations(range(3)))
    if miss > tol:
        raise ValueError(f"poles {poles!r} not reachable with b={b}: nearest miss by {miss:.2g}")
    return eta


def lead_double_pole(z_double: float) -> tuple[float, float, float]:
    """(b, η, third pole) giving a double closed-loop pole at z_double: what a double pole fixes.

    Solves char(z) = char'(z) = 0 at z_double, linear in η/2 and η b/2; the third pole follows
    from the sum of the roots, 2 - η/2.
    """
    z = z_double
    m = np.array([[z * z + z, -(z + 1.0)], [2.0 * z + 1.0, -1.0]])
    rhs = -np.array([z * (z - 1.0) ** 2, (z - 1.0) * (3.0 * z - 1.0)])
    half_eta, half_eta_b = np.linalg.solve(m, rhs)
    return float(half_eta_b / half_eta), float(2.0 * half_eta), float(2.0 - half_eta - 2.0 * z)


def torque_closed_loop_poles(K: float, b: float, T: float) -> NDArray[np.complex128]:
    """Roots of the closed-loop characteristic polynomial for gain K (1/s²), zero b, period T."""
    return np.roots(lead_char_poly(K * T**2, b)).astype(np.complex128)


@dataclass(frozen=True)
class TorqueOrientationParams:
    """Lead zero b and desired closed-loop poles (z-plane) of section 3.3.2; α_r feed-forward.

    `eta` (= K T², dimensionless) is computed from them (ERRATA 3): 0.4638 for the defaults.
    """

    b: float = THESIS_LEAD_ZERO
    poles: tuple[complex, ...] = THESIS_TORQUE_POLES
    feed_forward: bool = False
    eta: float = field(init=False)

    def __post_init__(self) -> None:
        eta = lead_eta(self.b, self.poles)
        if not np.all(np.abs(np.roots(lead_char_poly(eta, self.b))) < 1.0):
            raise ValueError(f"b={self.b}, poles={self.poles!r} give an unstable loop")
        object.__setattr__(self, "eta", eta)


def torque_gain(params: TorqueOrientationParams, T: float) -> float:
    """K = η / T² (1/s²) for the measured period T (3.41)."""
    return params.eta / check_period(T) ** 2


@dataclass(frozen=True)
class TorqueOrientationState:
    """e_{n-1} (rad) of (3.43); None before the first step (then e_{n-1} = e_n: no kick)."""

    e_prev: float | None = None


def orientation_torque(
    state: TorqueOrientationState,
    theta: float,
    ref: OrientationReference,
    T: float,
    params: TorqueOrientationParams,
) -> tuple[float, TorqueOrientationState]:
    """(α_n, next state): α_n = K (e_n - b e_{n-1}) (3.43), plus α_r with feed-forward.

    Written K ((1-b) e_n + b wrap(e_n - e_{n-1})), equal to (3.43) unless e crosses ±π between
    steps, where the wrapped increment avoids a 2π jump.
    """
    e = wrap_angle(ref.theta_r - theta)
    e_prev = e if state.e_prev is None else state.e_prev
    b = params.b
    alpha = torque_gain(params, T) * ((1.0 - b) * e + b * wrap_angle(e - e_prev))
    if params.feed_forward:
        alpha += ref.alpha_r
    return alpha, TorqueOrientationState(e_prev=e)
