"""Wheel limits of a chassis command: sections 3.4 and 4.2.5 of the thesis.

Stateless helpers shared by the primitives that must keep a chassis acceleration achievable.

Inputs: a chassis acceleration (a_x, a_y) (m/s², robot frame) and α (rad/s²); the robot
orientation θ_r (rad, world); directions in the world frame (unit vectors).
Outputs: wheel accelerations φ̈_i (rad/s²) (3.56) = (4.17); the largest admissible gain along a
direction given the other components (4.20); the largest scale of one part that still fits;
best-case and guaranteed chassis accelerations and speeds (m/s², m/s).
Parameters (`WheelLimits`): the wheel Jacobian J (n x 3, rows [-sin γ_i, cos γ_i, L]), the wheel
radius r (m), the wheel limits α^a_MAX (rad/s², the soft limit) and ω^a_MAX (rad/s).

ERRATA 1: J's rows are [-sin γ_i, cos γ_i, L] (from `primitives.kinematics.wheel_jacobian`).
ERRATA 4: (4.20) is printed with the +α_MAX bound only; a wheel whose φ̈_i^b is negative is
bounded by -α_MAX: the gain is min over wheels of (±α_MAX - φ̈_i)/φ̈_i^b, never negative.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from mermaid_lite.config import RobotConfig
from primitives.kinematics import B, Matrix, Vector, wheel_jacobian

# Directions sampled over [0, π) to find the most favourable one (the spread is π-periodic).
_DIRECTION_SAMPLES = 3600


@dataclass(frozen=True, eq=False)
class WheelLimits:
    """J (n x 3), r (m), α^a_MAX (rad/s², per wheel) and ω^a_MAX (rad/s, per wheel)."""

    J: Matrix
    r_m: float
    alpha_max_rad_s2: float
    omega_max_rad_s: float
    best_gain: float = field(init=False, repr=False)  # see `_best_gain`, computed once

    def __post_init__(self) -> None:
        J = np.asarray(self.J, dtype=np.float64)
        if J.ndim != 2 or J.shape[1] != 3 or J.shape[0] < 3:
            raise ValueError(f"J must be n x 3 with n >= 3, got shape {J.shape}")
        for name in ("r_m", "alpha_max_rad_s2", "omega_max_rad_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        object.__setattr__(self, "J", J)
        object.__setattr__(self, "best_gain", _best_gain(J))

    @classmethod
    def from_robot(cls, robot: RobotConfig) -> WheelLimits:
        """The limits of a configured robot (section 6.1 defaults: 22 rad/s², 30 rad/s)."""
        return cls(
            J=wheel_jacobian(robot.wheel_angles_rad, robot.wheel_distance_m),
            r_m=robot.wheel_radius_m,
            alpha_max_rad_s2=robot.max_wheel_accel_rad_s2,
            omega_max_rad_s=robot.max_wheel_speed_rad_s,
        )

    # --- wheel images -----------------------------------------------------------------------

    def linear_wheels(self, a_robot: ArrayLike) -> Vector:
        """φ̈^v = J_v a / r (rad/s²) of a chassis linear acceleration a (m/s², robot frame)."""
        return np.asarray(self.J[:, :2] @ np.asarray(a_robot, dtype=np.float64) / self.r_m)

    def angular_wheels(self, alpha: float) -> Vector:
        """φ̈^ω = J_ω α / r (rad/s²) of a chassis angular acceleration α (rad/s²)."""
        return np.asarray(self.J[:, 2] * alpha / self.r_m)

    def wheel_accelerations(self, a_robot: ArrayLike, alpha: float) -> Vector:
        """φ̈ = J [a_x, a_y, α]ᵀ / r (3.56), (4.17)."""
        return self.linear_wheels(a_robot) + self.angular_wheels(alpha)

    def direction_wheels(self, theta_r: float, direction_world: ArrayLike) -> Vector:
        """φ̈^b of (4.18)-(4.19): wheel image of a unit acceleration along a world direction.

        (4.18) writes J R⁻¹(θ_r) [B(θ_LOS) 0; 0 1] [1, 0, 0]ᵀ / r: the LOS unit vector
        B(θ_LOS) e_x, taken to the robot frame by B⁻¹(θ_r) = Bᵀ(θ_r), then to the wheels.
        """
        u = np.asarray(direction_world, dtype=np.float64)
        return self.linear_wheels(B(theta_r).T @ u)

    def fits(self, a_robot: ArrayLike, alpha: float, rel_slack: float = 1e-9) -> bool:
        """Whether every |φ̈_i| ≤ α^a_MAX (3.44), with a relative slack for rounding."""
        peak = float(np.max(np.abs(self.wheel_accelerations(a_robot, alpha))))
        return peak <= self.alpha_max_rad_s2 * (1.0 + rel_slack)

    # --- chassis capacities -----------------------------------------------------------------

    def angular_accel_for_share(self, share: float) -> float:
        """The largest |α| (rad/s²) whose wheel image uses at most `share` of α^a_MAX."""
        if not 0.0 <= share <= 1.0:
            raise ValueError(f"share must be in [0, 1], got {share!r}")
        return share * self.alpha_max_rad_s2 * self.r_m / float(np.max(np.abs(self.J[:, 2])))

    def guaranteed_linear_accel(self, share: float = 0.0) -> float:
        """A linear acceleration (m/s²) achievable in every direction beside any α of `share`.

        Wheel i takes |J_v,i a| ≤ ‖J_v,i‖ |a|; a lower bound of the worst-direction capacity.
        """
        rows = float(np.max(np.linalg.norm(self.J[:, :2], axis=1)))
        return (1.0 - share) * self.alpha_max_rad_s2 * self.r_m / rows

    def best_linear_accel(self) -> float:
        """Upper bound a_max (m/s²) of |a| over all directions and all α (see `_best_gain`)."""
        return self.alpha_max_rad_s2 * self.r_m * self.best_gain

    def best_linear_speed(self) -> float:
        """Upper bound v_max (m/s) of |v| over all directions and all ω (see `_best_gain`)."""
        return self.omega_max_rad_s * self.r_m * self.best_gain


def _best_gain(J: Matrix) -> float:
    """max over directions ψ and over α of |a| / (r α^a_MAX) with every |J [a; α]| ≤ r α^a_MAX.

    Along ψ wheel i sees s_i(ψ) |a| + L α, s_i = [-sin γ_i, cos γ_i]·[cos ψ, sin ψ] (equal L on
    every wheel). The best α centres the wheel values, so |a| ≤ 2 / (max_i s_i - min_i s_i): the
    gain is 2 over the smallest spread. With α = 0 this would be 1 / max_i |s_i| (3.46 m/s and
    2.54 m/s² for OmniSocRob's most favourable direction); a spinning chassis does better
    (4.0 m/s, 2.93 m/s²). The spread is 2-Lipschitz in ψ, so subtracting the grid step from the
    sampled minimum keeps the result an upper bound.
    """
    L = J[:, 2]
    if not np.allclose(L, L[0]):
        raise ValueError("best-case capacities assume the same wheel distance L on every wheel")
    h = math.pi / _DIRECTION_SAMPLES
    psi = np.arange(_DIRECTION_SAMPLES) * h
    s = J[:, :2] @ np.vstack([np.cos(psi), np.sin(psi)])  # (n, samples)
    spread = float(np.min(s.max(axis=0) - s.min(axis=0))) - h
    return 2.0 / spread


def admissible_gain(base_wheels: ArrayLike, unit_wheels: ArrayLike, limit: float) -> float:
    """Largest a_b ≥ 0 with every |base_i + a_b unit_i| ≤ limit: (4.20) with ERRATA 4.

    For unit_i > 0 the bound is (limit - base_i)/unit_i, for unit_i < 0 it is
    (-limit - base_i)/unit_i; the minimum over wheels, clamped at 0 (a wheel already beyond the
    limit in the direction of its unit_i admits no gain). Wheels with unit_i = 0 do not bound
    a_b; if none does, the result is inf.
    """
    base = np.asarray(base_wheels, dtype=np.float64)
    unit = np.asarray(unit_wheels, dtype=np.float64)
    moving = unit != 0.0
    bounds = (np.copysign(limit, unit[moving]) - base[moving]) / unit[moving]  # ERRATA 4
    return max(0.0, float(np.min(bounds, initial=math.inf)))


def largest_fit(base_wheels: ArrayLike, part_wheels: ArrayLike, limit: float) -> float:
    """Largest k in [0, 1] with every |base_i + k part_i| ≤ limit (3.52)-(3.55) for one part.

    Needs |base_i| ≤ limit on every wheel (then k = 0 fits); ValueError otherwise.
    """
    base = np.asarray(base_wheels, dtype=np.float64)
    part = np.asarray(part_wheels, dtype=np.float64)
    if float(np.max(np.abs(base))) > limit * (1.0 + 1e-12):
        raise ValueError("the base alone exceeds the limit: no scale of the part fits")
    return min(1.0, admissible_gain(base, part, limit))
