"""Artificial potential fields (Khatib [41]): the baseline the thesis replaces (section 5.1).

State: none.
Inputs (world frame): the steered point p (m) and its velocity v (m/s); the wrapped
primitive's command, a velocity v_d (m/s) or an acceleration a_d (m/s²) with the period T (s);
obstacles as circles (centre (m), velocity (m/s), radius (m)); the goal (m), unused (accepted
so that the two methods are called alike).
Output: `AvoidanceResult` of `primitives.avoidance`, so an experiment swaps methods by swapping
the module: `avoid_velocity` and `avoid_acceleration` have the same signatures in both.
Parameters: `PotentialFieldParams`: body radius and margin (m), the repulsive gain k_rep
(m³/s), the influence distance ρ0 (m), the gain turning the field into an acceleration (1/s),
the speed limit (m/s).

The attractive part is the wrapped primitive's own command (the goal-seeking law, as in the
team's earlier modified fields [2]); the repulsive part is Khatib's FIRAS term, as a velocity:

    v_rep = Σ_k k_rep (1/ρ_k - 1/ρ0) / ρ_k² n_k   for ρ_k < ρ0,

with ρ_k the gap from the body's surface to obstacle k's surface less the margin (clamped at
`min_gap_m`) and n_k the unit vector from the obstacle to p. The command is v_d + v_rep
(velocity form) or a_d + gain · v_rep (acceleration form).

Known failures, which the tests show (section 5.1): local minima where attraction and
repulsion cancel (a U-shaped pocket between the robot and its goal traps it for good),
oscillation in narrow corridors, no account of the robot's deceleration (nothing bounds the
speed at which it meets a repulsive wall), and moving obstacles are treated as static.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from primitives.avoidance import (
    AvoidanceDiagnostics,
    AvoidanceResult,
    ObstacleInput,
    unpack_obstacle,
)
from primitives.kinematics import Vector, check_period


@dataclass(frozen=True)
class PotentialFieldParams:
    """Parameters of the potential-field baseline (SI units).

    body_radius_m, safety_margin_m: as in `AvoidanceParams`; the field is singular at the margin.
    k_rep_m3_s: FIRAS gain k_rep; at a gap ρ the repulsion is k_rep (1/ρ - 1/ρ0)/ρ² (m/s).
    influence_m: ρ0, the gap beyond which an obstacle has no effect.
    min_gap_m: ρ is clamped here so the field stays finite past the margin.
    accel_gain_1_s: acceleration form: a = a_d + accel_gain_1_s · v_rep.
    max_speed_m_s: velocity-form commands are capped at this speed.
    """

    body_radius_m: float = 0.219
    safety_margin_m: float = 0.10
    k_rep_m3_s: float = 0.1
    influence_m: float = 0.4
    min_gap_m: float = 0.01
    accel_gain_1_s: float = 2.0
    max_speed_m_s: float = 2.5

    def __post_init__(self) -> None:
        for name in ("body_radius_m", "k_rep_m3_s", "influence_m", "min_gap_m",
                     "accel_gain_1_s", "max_speed_m_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if not (math.isfinite(self.safety_margin_m) and self.safety_margin_m >= 0.0):
            raise ValueError(f"safety_margin_m must be >= 0, got {self.safety_margin_m!r}")


def repulsive_velocity(
    p: Vector, obstacles: Sequence[ObstacleInput], params: PotentialFieldParams
) -> tuple[Vector, tuple[int, ...]]:
    """v_rep (m/s, world) of the FIRAS field at p, and the obstacles within ρ0."""
    px, py = float(p[0]), float(p[1])
    rx = ry = 0.0
    near: list[int] = []
    inflate = params.body_radius_m + params.safety_margin_m
    rho0 = params.influence_m
    for k, item in enumerate(obstacles):
        cx, cy, _, _, rad = unpack_obstacle(item)  # the classic field ignores obstacle velocities
        dx, dy = px - cx, py - cy
        d = math.hypot(dx, dy)
        gap = max(d - rad - inflate, params.min_gap_m)
        if gap >= rho0 or d == 0.0:
            continue
        mag = params.k_rep_m3_s * (1.0 / gap - 1.0 / rho0) / (gap * gap)
        rx += mag * dx / d
        ry += mag * dy / d
        near.append(k)
    return np.array([rx, ry]), tuple(near)


def avoid_velocity(
    p: Vector,
    v_desired_world: Vector,
    obstacles: Sequence[ObstacleInput],
    params: PotentialFieldParams,
    *,
    goal: Vector | None = None,
    v_world: Vector | None = None,
    T: float | None = None,
    heading_rad: float | None = None,
) -> AvoidanceResult:
    """Velocity form: v_d + v_rep, capped at max_speed_m_s (goal, v_world, T, heading unused)."""
    del goal, v_world, T, heading_rad  # same call as primitives.avoidance; the field needs none
    v_rep, near = repulsive_velocity(p, obstacles, params)
    u = np.asarray(v_desired_world, dtype=np.float64) + v_rep
    speed = float(np.hypot(u[0], u[1]))
    if speed > params.max_speed_m_s:
        u = u * (params.max_speed_m_s / speed)
    return AvoidanceResult(u, bool(near), near, False, AvoidanceDiagnostics())


def avoid_acceleration(
    p: Vector,
    v: Vector,
    a_desired_world: Vector,
    obstacles: Sequence[ObstacleInput],
    params: PotentialFieldParams,
    T: float,
    *,
    goal: Vector | None = None,
) -> AvoidanceResult:
    """Acceleration form: a_d + accel_gain_1_s · v_rep (v, goal unused; T only checked)."""
    del v, goal
    check_period(T)
    v_rep, near = repulsive_velocity(p, obstacles, params)
    a = np.asarray(a_desired_world, dtype=np.float64) + params.accel_gain_1_s * v_rep
    return AvoidanceResult(a, bool(near), near, False, AvoidanceDiagnostics())
