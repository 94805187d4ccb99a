"""Velocity commands shaped to what the wheels can follow (improving on section 7.1).

The stabilization laws (3.2), (3.12) and (3.37) command velocities proportional to the error.
Behind a driver that limits wheel accelerations (3.44), two things break their promise:

- braking: once the error closes quickly the robot cannot slow down as fast as the law asks,
  and it overshoots;
- turning while moving: the driver holds velocities in the robot frame, so keeping a world
  velocity v while turning at omega needs the robot-frame velocity to rotate, at a rate |v||omega|
  that the wheels pay for (the thesis' real robot overshot 30 % in y "having to account for
  both linear and angular velocity").

A wheel's acceleration is (d_i . u_dot + L alpha) / r with |d_i| = 1 (A1.8), and the robot-frame
velocity u = B(theta)^T v_world changes at u_dot = B^T a_world - omega J2 u (J2: a quarter turn),
so |phi_ddot_i| <= (|a_world| + |omega| |u| + L |alpha|) / r. Splitting r alpha_MAX between the
three terms keeps every wheel within its limit whatever they do together. The shaping then:

- bounds the speed and the turn rate by their braking curves (the fastest speed from which,
  one period late, the robot still stops within the remaining distance or angle);
- bounds the turn rate by the coupling budget |u||omega| <= a_c.

Near the goal the bounds are loose and the law, with its poles, is unchanged.

State: none. Inputs: the law's command (vx, vy robot frame m/s; omega rad/s), the remaining
distance (m) and angle (rad), the measured period T (s). Output: the shaped command.
Parameters: `MotionBudget` (m/s^2, rad/s^2, m/s^2) from the wheel limits and the shares.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from primitives.kinematics import Vector, check_period

DEFAULT_SHARES = (0.4, 0.3, 0.3)  # linear braking, angular braking, turning while moving


@dataclass(frozen=True)
class MotionBudget:
    linear_m_s2: float  # deceleration of the translation
    angular_rad_s2: float  # deceleration of the rotation
    coupling_m_s2: float  # bound on |u| |omega|


def motion_budget(
    wheel_radius_m: float, wheel_distance_m: float, max_wheel_accel_rad_s2: float,
    shares: tuple[float, float, float] = DEFAULT_SHARES,
) -> MotionBudget:
    """Split the rim acceleration r alpha_MAX between the three terms (shares sum to <= 1)."""
    if min(shares) <= 0.0 or sum(shares) > 1.0 + 1e-9:
        raise ValueError("shares must be positive and sum to at most 1")
    rim = wheel_radius_m * max_wheel_accel_rad_s2
    linear, angular, coupling = shares
    return MotionBudget(linear * rim, angular * rim / wheel_distance_m, coupling * rim)


def braking_speed(distance: float, decel: float, T: float) -> float:
    """Largest speed u with which, after one period T at u, braking at `decel` stops within
    `distance`: u T + u^2 / (2 decel) = distance."""
    T = check_period(T)
    d = max(0.0, distance)
    return decel * (math.sqrt(T * T + 2.0 * d / decel) - T)


def shape_velocity(
    v: Vector, omega: float, distance: float, angle: float, budget: MotionBudget, T: float
) -> tuple[Vector, float]:
    """The command (v, omega) bounded by the braking curves and the coupling budget."""
    v = np.asarray(v, dtype=np.float64)
    speed = float(np.linalg.norm(v))
    speed_bound = braking_speed(distance, budget.linear_m_s2, T)
    if speed > speed_bound:
        v, speed = v * (speed_bound / speed), speed_bound
    turn_bound = braking_speed(abs(angle), budget.angular_rad_s2, T)
    if speed > 0.0:
        turn_bound = min(turn_bound, budget.coupling_m_s2 / speed)
    return v, math.copysign(min(abs(omega), turn_bound), omega)
