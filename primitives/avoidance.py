"""Obstacle avoidance by minimal detours to tangent endpoints: chapter 5 of the thesis.

A wrapper, not a controller: it takes the command a chapter-3/4 primitive wants to give and
changes it only as much as safety needs (section 5.2), so it can wrap any primitive.

State: none. The method is reactive (section 5.2): no boundary-following mode, no obstacle
tracking; every call decides from the present snapshot alone.
Inputs (world frame; angles are relative, so the thesis' robot-frame formulas hold unchanged):
- the steered point p (m) and its velocity v (m/s): the robot's centre, or the ball's centre
  when dribbling (5.5);
- the wrapped primitive's command: a velocity v_d (m/s; stabilization (3.2)/(3.12)) for
  `avoid_velocity`, or an acceleration a_d (m/s²; tracking (3.16), IPNG, the object controller
  of 4.3.2 divided by the ball's mass) with the measured period T (s) for `avoid_acceleration`;
- the primitive's goal T (m), optional: the target of (5.7) and the horizon d_goal of the
  safety condition; without it a virtual target `lookahead_m` ahead along the command is used
  and no unreachability analysis is made (interception: the goal moves with the ball);
- obstacles: circles with centre (m), velocity (m/s) and radius (m), as `ObstacleEstimate`,
  `Obstacle` or plain (position, velocity, radius) tuples.
Output: `AvoidanceResult`: the command of the same kind (m/s or m/s², world frame), whether it
was changed, which obstacles shaped it, whether the goal is unreachable, and diagnostics.
Parameters: `AvoidanceParams`: radius of the steered body and the margin kept between surfaces
(m), a planning slack (m), the cost weights c1, c2 of (5.8), the speed (m/s) and acceleration
(m/s²) limits, the braking fraction, the horizon for moving obstacles (s).

Thesis: 5.3 (5.1)-(5.8) and the cluster steps 1-4, 5.4 (5.9)-(5.19), 5.5 (5.20)-(5.21).

Method, per call (speed V = |v_d|, direction θ_d):
1. Each obstacle is inflated to d_safe = radius + body radius + margin (+ slack for planning):
   configuration space, section 5.3.
2. Clusters: static obstacles whose inflated discs overlap (centres closer than the sum of
   their d_safe, "2 d_safe" in the text) are one cluster: the robot never tries to pass between
   them. The goal is unreachable when it lies inside an inflated disc, or when a loop of the
   cluster separates it from the robot (see `cluster_separates`). Then the cluster is not
   detoured around: the robot heads for the goal and brakes to a stop at the cluster's edge.
3. Blocked directions: an obstacle blocks θ if the ray from p along θ enters its disc before
   d_goal: the safety condition (5.1), widened by (5.2) to the interval φ ± β. A moving obstacle
   blocks θ if the relative velocity V e(θ) - v_o points into its cone (5.9)-(5.11); the edges
   of that set on the circle |v| = V are the solutions (5.14) of Proposition 5.2.
4. Steps 1-4 of 5.3: if θ_d is blocked, sweep both ways from θ_d to the first free edge,
   stepping from obstacle to obstacle of the cluster: the endpoints (5.4)-(5.6) of the cluster.
   The side of least cost (5.8) wins (moving obstacles: least turning, section 5.4). If both
   sweeps go all the way round, no direction is free: the robot is enclosed (the thesis'
   |γ| > π), static obstacles make it stop, moving ones make it change speed as well (step 5).
5. Escape (not in the thesis, which keeps |v'| = |v| (5.12)): when no direction is free at speed
   V (a moving obstacle bearing down on a slow or stopped robot), the safe velocity closest to
   v_d on the edges of the velocity obstacles is taken, up to `max_speed_m_s`.
6. Braking (not in the thesis; section 5.1 blames potential fields for ignoring the robot's
   deceleration): the speed is capped at sqrt(2 a_b D), D the distance along the command (and
   along the present velocity) to the hard disc, a_b = braking_fraction * max_accel_m_s2: the
   robot can always stop before it would break the margin, whatever lag its acceleration limit
   puts between command and motion.

Deviations from the printed text, with reasons (also at the code):
- (5.1): d_min = d_obs |sin α_obs|, and only for obstacles ahead (cos α_obs > 0); the condition
  is checked for obstacles whose disc the ray enters within d_goal (the printed d_obs <= d_goal
  would ignore an obstacle whose centre is beyond the goal but whose disc covers the path).
- (5.6): printed with angle γ_i + α_obs, which equals ±β (the bearing of the endpoint from the
  line of sight, (5.3)); the endpoint in the robot frame lies along the detoured velocity,
  angle α_R + γ_i, which is what is used.
- (5.14)/(5.19): the two solutions of sin(α'_R - ξ') = (v_Oy cos ξ' - v_Ox sin ξ')/V_R (5.18) are
  ξ' + asin(.) and ξ' + π - asin(.), not ξ' ± asin(.) (the printed -asin solves the equation for
  the opposite ray); of them, those with the relative velocity along +e(ξ') (atan2, (5.11)) are
  kept. The sine form also avoids tan ξ' at ξ' = ±π/2.
- (5.8): γ_i in the turning term is measured from the steered point's present velocity when it
  moves (the "turning effort" the text means; under velocity control the thesis assumes the
  robot has its commanded velocity), from θ_d otherwise: this breaks the tie between equal
  endpoints reactively, without memory. Both sides are swept to the cluster's edge before they
  are compared, and L_sp is normalised by the larger of the two sides' endpoints.
- Step 4's |γ| > π test is replaced by "no free direction either way": a robot deep in a pocket
  may have its only exit behind it (|γ| > π) and still reach the goal. It is kept as
  `diagnostics.gamma_exceeds_pi`.
- Steps 5 and 6 above, and the planning slack.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol, Union

import numpy as np

from mermaid_lite.config import RobotConfig
from primitives.kinematics import Vector, check_period, wrap_angle

_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi
_ANGLE_EPS = 1e-9  # rad: how far past an edge a chosen direction is placed
_SPEED_EPS = 1e-9  # m/s: below this a velocity has no direction
_SHRINK_EPS = 1e-6  # m: a goal on the slack ring stays just outside its planning disc
_CORNER = True


# ---------------------------------------------------------------------------------------------
# Obstacles, parameters, result


@dataclass(frozen=True)
class Obstacle:
    """A circular obstacle, world frame: centre (m), velocity (m/s), radius (m)."""

    position: tuple[float, float]
    velocity: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.25


class ObstacleLike(Protocol):
    """Anything with `position`, `velocity` (world frame) and `radius`: `ObstacleEstimate` too."""

    @property
    def position(self) -> Sequence[float]: ...

    @property
    def velocity(self) -> Sequence[float]: ...

    @property
    def radius(self) -> float: ...


ObstacleTuple = tuple[Sequence[float], Sequence[float], float]
ObstacleInput = Union[ObstacleLike, ObstacleTuple]


@dataclass(frozen=True)
class AvoidanceParams:
    """Parameters of the avoider (SI units).

    body_radius_m: radius of the steered body: the robot's footprint (0.219 m on OmniSocRob);
        when dribbling, the disc the robot sweeps while turning about the ball (`for_dribbling`).
    safety_margin_m: gap kept between the body's surface and every obstacle's surface.
    slack_m: planning-only extra radius: directions are chosen tangent to discs this much wider
        than the margin needs, so that acceleration lag does not eat the margin.
    c1: weight of the path-length term of (5.8); c2 = 1 - c1 weighs the turning term.
    max_speed_m_s, max_accel_m_s2: limits of the steered body (speed is capped to the first).
    braking_fraction: share of max_accel_m_s2 the braking cap of step 6 may count on (the rest
        is left for turning).
    horizon_s: a moving obstacle is considered if its disc can be reached within this time.
    lookahead_m: horizon and virtual-target distance when no goal is given.
    static_speed_m_s: obstacles slower than this are static (their velocity is ignored).
    """

    body_radius_m: float = 0.219
    safety_margin_m: float = 0.10
    slack_m: float = 0.05
    c1: float = 0.5
    max_speed_m_s: float = 2.5
    max_accel_m_s2: float = 2.2
    braking_fraction: float = 0.5
    horizon_s: float = 2.0
    lookahead_m: float = 5.0
    static_speed_m_s: float = 0.05

    def __post_init__(self) -> None:
        for name in ("body_radius_m", "max_speed_m_s", "max_accel_m_s2", "horizon_s",
                     "lookahead_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        for name in ("safety_margin_m", "slack_m", "static_speed_m_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        if not 0.0 < self.c1 < 1.0:
            raise ValueError(f"c1 must be in (0, 1) so that c1, c2 > 0 (5.8), got {self.c1!r}")
        if not 0.0 < self.braking_fraction <= 1.0:
            raise ValueError(f"braking_fraction must be in (0, 1], got {self.braking_fraction!r}")

    @property
    def c2(self) -> float:
        """Weight of the turning term of (5.8): c1 + c2 = 1."""
        return 1.0 - self.c1

    @classmethod
    def for_robot(cls, robot: RobotConfig, **overrides: float) -> AvoidanceParams:
        """The robot alone: body radius = its footprint (circumradius of the chassis)."""
        overrides.setdefault("body_radius_m", robot.footprint_radius_m)
        return cls(**overrides)

    @classmethod
    def for_dribbling(cls, robot: RobotConfig, **overrides: float) -> AvoidanceParams:
        """Dribbling (5.5): the avoider steers the ball, and the robot turns about it.

        The robot's centre stays at R_f from the ball's, so the robot sweeps a disc of radius
        R_f + footprint about the ball: "the radius of the ball and the diameter of the robot"
        (section 5.3). That is the body radius here; the margin is kept from that disc.
        """
        overrides.setdefault(
            "body_radius_m", robot.ball_holding_distance_m + robot.footprint_radius_m)
        return cls(**overrides)

    def dribbling(self, robot: RobotConfig) -> AvoidanceParams:
        """These parameters with the dribbling body radius of `for_dribbling`."""
        return replace(
            self, body_radius_m=robot.ball_holding_distance_m + robot.footprint_radius_m)


@dataclass(frozen=True)
class AvoidanceDiagnostics:
    """What the avoider saw and decided (for recording and replay; no effect on the command)."""

    gamma_rad: float = 0.0  # detour applied to θ_d (wrapped), 0 if none
    side: int = 0  # +1 positive detour, -1 negative, 0 none
    edge_obstacle: int = -1  # obstacle whose edge the chosen direction is tangent to
    costs: tuple[float, float] = (math.nan, math.nan)  # C of the + and - sides (5.8)
    speed_cap_m_s: float = math.inf  # braking cap of step 6
    clusters: tuple[tuple[int, ...], ...] = ()  # static obstacles merged in config. space
    separating_cluster: tuple[int, ...] = ()  # the cluster that makes the goal unreachable
    enclosed: bool = False  # no free direction at any heading
    escaped: bool = False  # step 5 chose a new speed too
    gamma_exceeds_pi: bool = False  # the thesis' unreachability test of step 4


@dataclass(frozen=True, eq=False)
class AvoidanceResult:
    """The (possibly) modified command and why.

    command_world: velocity (m/s) or acceleration (m/s²), world frame, as the wrapped command.
    active: the command was changed.
    blocking: indices of the obstacles that shaped it (the cluster swept, the braking limit).
    unreachable: the goal cannot be reached (inside a disc, separated by a cluster, or the
        robot enclosed); the robot then brakes to a stop instead of detouring.
    """

    command_world: Vector
    active: bool
    blocking: tuple[int, ...]
    unreachable: bool
    diagnostics: AvoidanceDiagnostics = field(default_factory=AvoidanceDiagnostics)


# ---------------------------------------------------------------------------------------------
# The thesis' formulas, one small function each


def minimum_distance(d_obs: float, alpha_obs: float) -> float:
    """d_min = d_obs |sin α_obs| (5.1): miss distance of the line along v from the centre."""
    return d_obs * abs(math.sin(alpha_obs))


def is_safe(d_obs: float, alpha_obs: float, d_safe: float, d_goal: float = math.inf) -> bool:
    """Safety condition of 5.3 for one obstacle and a constant velocity (5.1).

    α_obs is the velocity's angle from the obstacle's bearing. Safe if the ray along v does not
    enter the disc of radius d_safe before d_goal: the obstacle is behind, the line misses it
    (d_min >= d_safe), or the entry point lies beyond the goal. Inside the disc, only moving
    away (cos α_obs <= 0) is safe.
    """
    c = math.cos(alpha_obs)
    if d_obs < d_safe:
        return c <= 0.0
    if c <= 0.0 or minimum_distance(d_obs, alpha_obs) >= d_safe:
        return True
    return entry_distance(d_obs, alpha_obs, d_safe) > d_goal


def entry_distance(d_obs: float, alpha_obs: float, d_safe: float) -> float:
    """Distance along the ray at α_obs from the bearing to where it enters the disc (inf: never).

    From inside the disc: 0 if the ray closes in (cos α_obs > 0), inf if it leaves.
    """
    c = math.cos(alpha_obs)
    if d_obs <= d_safe:
        return 0.0 if c > 0.0 else math.inf
    s2 = d_safe * d_safe - (d_obs * math.sin(alpha_obs)) ** 2
    if c <= 0.0 or s2 <= 0.0:
        return math.inf
    return d_obs * c - math.sqrt(s2)


def beta(d_obs: float, d_safe: float) -> float:
    """β = asin(d_safe / d_obs), or π/2 inside the disc (5.2): half-angle of the blocked cone."""
    return math.asin(d_safe / d_obs) if d_obs >= d_safe else _HALF_PI


def detour_angles(alpha_obs: float, beta_: float) -> tuple[float, float]:
    """γ_1,2 = -α_obs ± β (5.4): the two detours that make |α_obs + γ| = β (5.3)."""
    return -alpha_obs + beta_, -alpha_obs - beta_


def minimal_detour(alpha_obs: float, beta_: float) -> float:
    """γ_min: the detour of (5.4) with the least magnitude (5.5)."""
    g1, g2 = detour_angles(alpha_obs, beta_)
    return g1 if abs(g1) <= abs(g2) else g2


def endpoint(d_obs: float, beta_: float, alpha_r: float, gamma: float) -> Vector:
    """P = d_obs cos β [cos(α_R + γ), sin(α_R + γ)] (5.6), in the frame α_R is measured in.

    The printed angle γ_i + α_obs is the endpoint's bearing from the obstacle's line of sight
    (±β by (5.3)); along the detoured velocity, frame-wise, it is α_R + γ_i.
    """
    r = d_obs * math.cos(beta_)
    return np.array([r * math.cos(alpha_r + gamma), r * math.sin(alpha_r + gamma)])


def path_length(P: Vector, T: Vector) -> float:
    """L_sp(P, T) = ||P - T|| (5.7): expected remaining path through an endpoint."""
    return float(math.hypot(P[0] - T[0], P[1] - T[1]))


def endpoint_cost(L_i: float, L_max: float, gamma_i: float, c1: float, c2: float) -> float:
    """C(P_i) = c1 L_sp(P_i, T) / max L_sp + c2 |γ_i| / π (5.8)."""
    return c1 * (L_i / L_max if L_max > 0.0 else 0.0) + c2 * abs(gamma_i) / math.pi


def relative_velocity(v_r: Vector, v_o: Vector) -> Vector:
    """v_REL = v_R - v_O (5.9)."""
    return np.asarray(v_r - v_o, dtype=np.float64)


def headings_for_relative_angle(
    xi_prime: float, v_o: Sequence[float], V_R: float
) -> tuple[float, ...]:
    """Angles α'_R with |v'_R| = V_R (5.12) whose relative velocity has angle ξ' (5.11), (5.14).

    Solves sin(α'_R - ξ') = (v_Oy cos ξ' - v_Ox sin ξ') / V_R (5.18). Its two solutions are
    ξ' + asin(.) and ξ' + π - asin(.) (the printed ξ' - asin(.) of (5.19) solves the equation
    of the opposite ray); only those with v'_R - v_O along +e(ξ') are returned: none, one or
    two (two when |v_O| > V_R: the robot cannot outrun the obstacle).
    """
    if V_R <= _SPEED_EPS:
        return ()
    ex, ey = math.cos(xi_prime), math.sin(xi_prime)
    vox, voy = float(v_o[0]), float(v_o[1])
    q = (ex * voy - ey * vox) / V_R  # (5.18)
    if abs(q) > 1.0:
        return ()
    a = math.asin(q)
    along = vox * ex + voy * ey
    out = []
    for alpha in (xi_prime + a, xi_prime + math.pi - a):
        if V_R * math.cos(alpha - xi_prime) - along > 0.0:  # the relative speed along e(ξ')
            out.append(wrap_angle(alpha))
    return tuple(out)


def predict_velocity(v: Vector, a: Vector, T: float) -> Vector:
    """v_{n+1} = v_n + a_n T (5.20)."""
    return np.asarray(v + a * T, dtype=np.float64)


def acceleration_for_velocity(v_next: Vector, v: Vector, T: float) -> Vector:
    """a'_n = (v'_{n+1} - v_n) / T (5.21)."""
    return np.asarray((v_next - v) / T, dtype=np.float64)


def braking_speed(distance_m: float, decel_m_s2: float) -> float:
    """Largest speed from which decel_m_s2 stops within distance_m: sqrt(2 a D)."""
    return math.sqrt(2.0 * decel_m_s2 * max(distance_m, 0.0))


# ---------------------------------------------------------------------------------------------
# Clusters (5.3) and unreachable goals


def overlap_graph(
    centres: Sequence[tuple[float, float]], d_safe: Sequence[float]
) -> list[list[int]]:
    """Adjacency lists of the discs that overlap: |c_i - c_j| < d_safe_i + d_safe_j (5.3)."""
    n = len(centres)
    adj: list[list[int]] = [[] for _ in range(n)]
    for i in range(n):
        xi, yi = centres[i]
        ri = d_safe[i]
        for j in range(i + 1, n):
            xj, yj = centres[j]
            if math.hypot(xi - xj, yi - yj) < ri + d_safe[j]:
                adj[i].append(j)
                adj[j].append(i)
    return adj


def obstacle_clusters(
    centres: Sequence[tuple[float, float]], d_safe: Sequence[float],
    adjacency: Sequence[Sequence[int]] | None = None,
) -> list[tuple[int, ...]]:
    """Groups of discs connected by overlaps (the clusters of 5.3), sorted."""
    adj = overlap_graph(centres, d_safe) if adjacency is None else adjacency
    seen = [False] * len(centres)
    groups = []
    for root in range(len(centres)):
        if seen[root]:
            continue
        seen[root] = True
        group = [root]
        for i in group:
            for j in adj[i]:
                if not seen[j]:
                    seen[j] = True
                    group.append(j)
        groups.append(tuple(sorted(group)))
    return sorted(groups)


def cluster_separates(
    centres: Sequence[tuple[float, float]],
    d_safe: Sequence[float],
    members: Sequence[int],
    a: tuple[float, float],
    b: tuple[float, float],
    adjacency: Sequence[Sequence[int]] | None = None,
) -> bool:
    """Does a loop in the union of the cluster's discs separate points a and b?

    Neither point may lie inside a disc. Any loop in a union of discs can be deformed, inside
    the union, into a polygon through the centres of overlapping discs (each piece of the loop
    in one disc is pulled straight to its centre; discs are convex). So a and b are separated
    iff some cycle of the overlap graph winds a different number of times around them. The
    winding numbers of fundamental cycles (one per non-tree edge of a BFS tree) generate all of
    them; each is read off as a 2π mismatch of the bearings unwrapped along the tree. O(n²).
    """
    m = list(members)
    if len(m) < 3:
        return False
    inside = set(m)
    full = overlap_graph(centres, d_safe) if adjacency is None else adjacency
    adj = {i: [j for j in full[i] if j in inside] for i in m}
    if sum(len(v) for v in adj.values()) // 2 < len(m):  # connected, no cycle: a tree
        return False
    bear_a = {i: math.atan2(centres[i][1] - a[1], centres[i][0] - a[0]) for i in m}
    bear_b = {i: math.atan2(centres[i][1] - b[1], centres[i][0] - b[0]) for i in m}
    root = m[0]
    pot_a, pot_b = {root: bear_a[root]}, {root: bear_b[root]}
    tree_parent = {root: root}
    queue = [root]
    for i in queue:
        for j in adj[i]:
            step_a = wrap_angle(bear_a[j] - bear_a[i])
            step_b = wrap_angle(bear_b[j] - bear_b[i])
            if j not in pot_a:
                pot_a[j], pot_b[j] = pot_a[i] + step_a, pot_b[i] + step_b
                tree_parent[j] = i
                queue.append(j)
            elif tree_parent[j] != i and tree_parent[i] != j:
                wind_a = round((pot_a[i] + step_a - pot_a[j]) / _TWO_PI)
                wind_b = round((pot_b[i] + step_b - pot_b[j]) / _TWO_PI)
                if wind_a != wind_b:
                    return True
    return False


# ---------------------------------------------------------------------------------------------
# The wrapper API


def avoid_velocity(
    p: Vector,
    v_desired_world: Vector,
    obstacles: Sequence[ObstacleInput],
    params: AvoidanceParams,
    *,
    goal: Vector | None = None,
    v_world: Vector | None = None,
    T: float | None = None,
) -> AvoidanceResult:
    """Velocity form (5.3)-(5.4): a safe velocity (m/s, world) near the primitive's v_d.

    `goal` is the primitive's target (stabilization: p_g). Without `v_world` and `T` this is
    the thesis' velocity form: the robot is taken to move as commanded, and v_d itself is made
    safe. With the present velocity v (m/s) and the period T (s), the acceleration limit is
    honoured: what is made safe is the velocity the robot will really have after this step,
    v + a T with |a| <= max_accel_m_s2 towards v_d (the torque form's (5.20) prediction), and
    if it needs changing, that reachable safe velocity is the command. Moving obstacles need
    this: the relative velocity that matters is the robot's, not the one it was asked for.
    """
    ux_d, uy_d = float(v_desired_world[0]), float(v_desired_world[1])
    if v_world is None:
        vx = vy = None
        nx, ny = ux_d, uy_d
    else:
        vx, vy = float(v_world[0]), float(v_world[1])
        nx, ny = ux_d, uy_d
        if T is not None:
            step = params.max_accel_m_s2 * check_period(T)
            dx, dy = ux_d - vx, uy_d - vy
            dv = math.hypot(dx, dy)
            if dv > step:  # (5.20) with the largest acceleration towards v_d
                nx, ny = vx + dx * step / dv, vy + dy * step / dv
    reach = None
    if vx is not None and T is not None:
        reach = (params.max_accel_m_s2 * T, min(math.hypot(ux_d, uy_d), params.max_speed_m_s))
    ux, uy, plan = _plan(float(p[0]), float(p[1]), nx, ny, vx, vy, obstacles, params, goal,
                         reach, math.atan2(uy_d, ux_d) if (ux_d or uy_d) else None,
                         (ux_d, uy_d) if reach is not None else None)
    command = np.array([ux, uy]) if plan.active else np.array([ux_d, uy_d])
    return AvoidanceResult(command, plan.active, plan.blocking, plan.unreachable,
                           plan.diagnostics)


def avoid_acceleration(
    p: Vector,
    v: Vector,
    a_desired_world: Vector,
    obstacles: Sequence[ObstacleInput],
    params: AvoidanceParams,
    T: float,
    *,
    goal: Vector | None = None,
) -> AvoidanceResult:
    """Torque form (5.20)-(5.21): a safe acceleration (m/s², world) near the primitive's a_d.

    The velocity after this step, v + a_d T (5.20), is made safe as in `avoid_velocity`, and
    the acceleration reaching it, (v' - v) / T (5.21), is returned. It may exceed the
    actuators' limits; saturation is the driver's (section 3.4).
    Dribbling (5.5): p, v are the ball's, a_d the object controller's f / m_ball, params from
    `AvoidanceParams.for_dribbling`. Interception: see `with_ball_as_obstacle`.
    """
    T = check_period(T)
    vx, vy = float(v[0]), float(v[1])
    nx = vx + float(a_desired_world[0]) * T  # (5.20)
    ny = vy + float(a_desired_world[1]) * T
    ux, uy, plan = _plan(float(p[0]), float(p[1]), nx, ny, vx, vy, obstacles, params, goal,
                         None)
    if plan.active:
        a = np.array([(ux - vx) / T, (uy - vy) / T])  # (5.21)
    else:
        a = np.array([float(a_desired_world[0]), float(a_desired_world[1])])
    return AvoidanceResult(a, plan.active, plan.blocking, plan.unreachable, plan.diagnostics)


def with_ball_as_obstacle(
    obstacles: Sequence[ObstacleInput],
    ball_position: Sequence[float],
    ball_velocity: Sequence[float],
    ball_radius_m: float,
    capture_ready: bool,
) -> list[ObstacleInput]:
    """Interception form (5.5): the ball is one more (moving) obstacle until capture is ready.

    `capture_ready` is the interception primitive's verdict that the robot meets the task's
    physical restrictions (chapter 4), so the ball can no longer escape at contact. Call
    `avoid_acceleration` without a goal (the interception point moves with the ball).
    """
    out = list(obstacles)
    if not capture_ready:
        out.append(Obstacle((float(ball_position[0]), float(ball_position[1])),
                            (float(ball_velocity[0]), float(ball_velocity[1])),
                            float(ball_radius_m)))
    return out


def obstacles_from_estimates(estimates: Sequence[ObstacleLike]) -> list[Obstacle]:
    """`Obstacle`s from anything shaped like `ObstacleEstimate` (e.g. a `Percept`'s list)."""
    return [Obstacle((float(e.position[0]), float(e.position[1])),
                     (float(e.velocity[0]), float(e.velocity[1])), float(e.radius))
            for e in estimates]


# ---------------------------------------------------------------------------------------------
# The core


@dataclass(frozen=True)
class _Plan:
    active: bool
    blocking: tuple[int, ...]
    unreachable: bool
    diagnostics: AvoidanceDiagnostics


class _Obs:
    """One obstacle seen from p, precomputed once per call (plain floats: this runs at 25 Hz)."""

    __slots__ = ("k", "cx", "cy", "vx", "vy", "moving", "r_hard", "r_plan", "d", "phi",
                 "beta", "half", "ell", "arcs", "stop_short", "nbrs")

    def __init__(self, k: int, cx: float, cy: float, vx: float, vy: float, moving: bool,
                 r_hard: float, r_plan: float) -> None:
        self.k, self.cx, self.cy, self.vx, self.vy = k, cx, cy, vx, vy
        self.moving, self.r_hard, self.r_plan = moving, r_hard, r_plan
        self.d = self.phi = self.beta = self.half = self.ell = 0.0
        self.arcs: list[tuple[float, float]] = []  # moving: blocked (start, width) on |v| = V
        self.stop_short = False
        self.nbrs: frozenset[int] = frozenset()  # static obstacles overlapping this one


def unpack_obstacle(o: ObstacleInput) -> tuple[float, float, float, float, float]:
    """(c_x, c_y, v_x, v_y, radius) of an obstacle given as an object or a tuple."""
    if isinstance(o, tuple):
        pos, vel, rad = o
    else:
        pos, vel, rad = o.position, o.velocity, o.radius
    return float(pos[0]), float(pos[1]), float(vel[0]), float(vel[1]), float(rad)


def _moving_arcs(V: float, o: _Obs) -> list[tuple[float, float]]:
    """Blocked arcs (start, width) of the circle |v| = V for a moving obstacle (5.9)-(5.19)."""
    if V <= _SPEED_EPS:  # the circle is the single point v = 0: all of it or nothing
        return [(0.0, _TWO_PI)] if _in_cone(-o.vx, -o.vy, o) else []
    bounds: list[float] = []
    for xi in (o.phi + o.beta, o.phi - o.beta):  # the cone's edges ξ' (5.10)
        bounds.extend(headings_for_relative_angle(xi, (o.vx, o.vy), V))  # (5.14)
    if not bounds:
        return [(0.0, _TWO_PI)] if _in_cone(V - o.vx, -o.vy, o) else []
    bounds.sort()
    arcs = []
    for i, lo in enumerate(bounds):
        hi = bounds[i + 1] if i + 1 < len(bounds) else bounds[0] + _TWO_PI
        width = hi - lo
        if width <= 0.0:
            continue
        mid = lo + 0.5 * width
        if _in_cone(V * math.cos(mid) - o.vx, V * math.sin(mid) - o.vy, o):
            arcs.append((lo, width))
    return arcs


def _in_cone(wx: float, wy: float, o: _Obs) -> bool:
    """Does the relative velocity w point into the obstacle's cone φ ± β? (5.9)-(5.11)."""
    if abs(wx) + abs(wy) <= _SPEED_EPS:
        return False  # no relative motion: the distance stays as it is
    return abs(wrap_angle(math.atan2(wy, wx) - o.phi)) < o.beta


def _moving_contains(o: _Obs, theta: float) -> float:
    """Angle (>0) from θ to the upper end of the arc of `o` containing it, or -1 (free)."""
    for lo, width in o.arcs:
        off = (theta - lo) % _TWO_PI
        if off < width - 1e-12:
            return width - off
    return -1.0


def _moving_contains_neg(o: _Obs, theta: float) -> float:
    """Angle (>0) from θ back to the lower end of the arc of `o` containing it, or -1."""
    for lo, width in o.arcs:
        off = (lo + width - theta) % _TWO_PI
        if off < width - 1e-12:
            return width - off
    return -1.0


def _sweep(
    theta_d: float, sign: int, active_obs: list[_Obs], L: float
) -> tuple[float, _Obs | None, list[int]]:
    """Steps 1-4 of 5.3 on one side: from θ_d to the first free edge of the cluster.

    At angle θ with the current edge obstacle i (endpoint at distance ℓ_i), obstacle j blocks
    if its cone contains θ and, for static j, it is connected to i in configuration space or
    the ray enters it before ℓ_i: a farther, unconnected cluster leaves the way to the endpoint
    free (figure 24). The sweep jumps to the farthest edge among the blockers, overwriting the
    side's entry of Γ (step 4). Returns (γ, edge obstacle, swept obstacles); |γ| >= 2π: none free.
    """
    g = 0.0
    edge: _Obs | None = None
    ell = L
    swept: list[int] = []
    for _ in range(2 * len(active_obs) + 2):
        theta = theta_d + g
        best_adv, best = 0.0, None
        for o in active_obs:
            if o.moving:
                adv = (_moving_contains(o, theta) if sign > 0
                       else _moving_contains_neg(o, theta))
                if adv < 0.0:
                    continue
            else:
                alpha = wrap_angle(theta - o.phi)
                if abs(alpha) >= o.half - 1e-12:
                    continue
                if edge is not None and not edge.moving and o is not edge:
                    if o.k not in edge.nbrs and entry_distance(o.d, alpha, o.r_plan) >= ell:
                        continue  # not connected, and entered only beyond the endpoint
                adv = o.half - sign * alpha
            if adv > best_adv:
                best_adv, best = adv, o
        if best is None:
            return g, edge, swept
        g += sign * (best_adv + _ANGLE_EPS)
        edge = best
        ell = L if best.moving else best.ell
        if best.k not in swept:
            swept.append(best.k)
        if abs(g) >= _TWO_PI:
            break
    return sign * _TWO_PI, edge, swept


def _velocity_blocked(ux: float, uy: float, active_obs: list[_Obs]) -> bool:
    """Is the velocity u inside any obstacle's blocked set (static interval or moving cone)?"""
    speed = math.hypot(ux, uy)
    heading = math.atan2(uy, ux)
    for o in active_obs:
        if o.moving:
            if _in_cone(ux - o.vx, uy - o.vy, o):
                return True
        elif speed > _SPEED_EPS and abs(wrap_angle(heading - o.phi)) < o.half - 1e-12:
            return True
    return False


def _time_to_entry(ux: float, uy: float, o: _Obs) -> float:
    """Time until the relative motion at u enters the obstacle's hard disc (inf: never)."""
    wx, wy = ux - o.vx, uy - o.vy
    w = math.hypot(wx, wy)
    if w <= _SPEED_EPS:
        return 0.0 if o.d <= o.r_hard else math.inf
    return entry_distance(o.d, math.atan2(wy, wx) - o.phi, o.r_hard) / w


def _escape(
    udx: float, udy: float, active_obs: list[_Obs], vmax: float
) -> tuple[float, float]:
    """Step 5: the safe velocity nearest v_d on the edges of the velocity obstacles (|v| <= vmax)."""
    cands: list[tuple[float, float]] = [(0.0, 0.0)]
    for o in active_obs:
        half = o.beta if o.moving else o.half
        apex_x, apex_y = (o.vx, o.vy) if o.moving else (0.0, 0.0)
        for sgn in (1.0, -1.0):
            xi = o.phi + sgn * (half + 1e-6)  # just outside the edge
            ex, ey = math.cos(xi), math.sin(xi)
            s = max(0.0, (udx - apex_x) * ex + (udy - apex_y) * ey)
            for scale in (s, s + 0.5, s + 1.0):  # nearest point, and faster along the edge
                cx, cy = apex_x + scale * ex, apex_y + scale * ey
                sp = math.hypot(cx, cy)
                if sp > vmax:
                    cx, cy = cx * vmax / sp, cy * vmax / sp
                cands.append((cx, cy))
    best, best_d = None, math.inf
    for cx, cy in cands:
        dd = math.hypot(cx - udx, cy - udy)
        if dd < best_d and not _velocity_blocked(cx, cy, active_obs):
            best, best_d = (cx, cy), dd
    if best is not None:
        return best
    # Nothing is safe: the candidate that puts off the first entry the longest.
    return max(cands, key=lambda c: min((_time_to_entry(c[0], c[1], o) for o in active_obs),
                                        default=math.inf))


def _plan(
    px: float, py: float, udx: float, udy: float, vx: float | None, vy: float | None,
    obstacles: Sequence[ObstacleInput], params: AvoidanceParams, goal: Vector | None,
    reach: tuple[float, float] | None, theta_ref: float | None = None,
    wanted: tuple[float, float] | None = None,
) -> tuple[float, float, _Plan]:
    """The whole method on the velocity u_d = (udx, udy); see the module docstring.

    reach = (a_max T, V_target): velocity form under an acceleration limit. The detour keeps
    its direction but its speed becomes the one closest to V_target that the robot can reach
    this step, if that velocity is safe too (else the speed of u_d is kept, (5.12)).
    theta_ref: direction the primitive asked for (velocity form: of v_d, when u_d is the
    one-step prediction); "the original direction" of 5.4's moving-obstacle criterion.
    wanted: v_d itself when u_d is its one-step prediction: if v_d is safe and the robot can
    swing to it without breaking the margin, it is kept as it is.
    """
    vmax = params.max_speed_m_s
    V = math.hypot(udx, udy)
    if V > vmax:  # the moving-obstacle geometry depends on the speed the robot will really have
        udx, udy, V = udx * vmax / V, udy * vmax / V, vmax
    theta_d = math.atan2(udy, udx)
    if theta_ref is None:
        theta_ref = theta_d
    moving_now = vx is not None and vy is not None and math.hypot(vx, vy) > 0.05
    theta_v = math.atan2(vy, vx) if moving_now and vx is not None and vy is not None else None
    if goal is not None:
        gx, gy = float(goal[0]), float(goal[1])
        L = math.hypot(gx - px, gy - py)
        tx, ty = gx - px, gy - py  # the target T of (5.7), relative to p
    else:
        L = params.lookahead_m
        tx, ty = L * math.cos(theta_d), L * math.sin(theta_d)
    inflate = params.body_radius_m + params.safety_margin_m

    obs: list[_Obs] = []
    goal_inside: list[int] = []
    for k, item in enumerate(obstacles):
        cx, cy, ovx, ovy, rad = unpack_obstacle(item)
        moving = math.hypot(ovx, ovy) > params.static_speed_m_s
        if not moving:
            ovx = ovy = 0.0
        r_hard = rad + inflate
        r_plan = r_hard + params.slack_m
        if goal is not None and not moving:
            dg = math.hypot(gx - cx, gy - cy)
            if dg < r_hard:
                goal_inside.append(k)
            elif dg < r_plan:  # the slack never excludes a goal that keeps the margin
                r_plan = max(r_hard, dg - _SHRINK_EPS)
        o = _Obs(k, cx, cy, ovx, ovy, moving, r_hard, r_plan)
        dx, dy = cx - px, cy - py
        o.d = math.hypot(dx, dy)
        o.phi = math.atan2(dy, dx)
        o.beta = beta(o.d, r_plan) if o.d > 0.0 else _HALF_PI  # (5.2)
        obs.append(o)

    # Clusters and unreachability (static obstacles, 5.3).
    static = [o for o in obs if not o.moving]
    separating: tuple[int, ...] = ()
    clusters: tuple[tuple[int, ...], ...] = ()
    if static:
        centres = [(o.cx, o.cy) for o in static]
        radii = [o.r_plan for o in static]
        adj = overlap_graph(centres, radii)
        for i, o in enumerate(static):
            o.nbrs = frozenset(static[j].k for j in adj[i])
        groups = obstacle_clusters(centres, radii, adj)
        clusters = tuple(tuple(static[i].k for i in g) for g in groups)
        if goal is not None:
            for g, ks in zip(groups, clusters):
                if any(k in goal_inside for k in ks) or cluster_separates(
                        centres, radii, g, (gx, gy), (px, py), adj):
                    separating = separating + ks
    for k in separating:
        obs[k].stop_short = True

    # Blocked directions (steps 1-2).
    active_obs: list[_Obs] = []  # what can block a heading at speed V
    relevant: list[_Obs] = []  # what can block some velocity (moving: at any speed <= vmax)
    for o in obs:
        if o.stop_short:
            continue
        if o.moving:
            if o.d - o.r_plan > (vmax + math.hypot(o.vx, o.vy)) * params.horizon_s:
                continue
            relevant.append(o)
            o.arcs = _moving_arcs(V, o)
            if o.arcs:
                active_obs.append(o)
            continue
        if o.d <= o.r_plan:
            o.half, o.ell = _HALF_PI, L  # inside: only leaving is safe (5.2)
        elif o.d - o.r_plan >= L:
            continue  # the disc starts beyond the goal
        else:
            tangent = math.sqrt(o.d * o.d - o.r_plan * o.r_plan)
            if L >= tangent:
                o.half, o.ell = o.beta, tangent  # (5.2); ℓ = d cos β of (5.6)
            else:  # the disc is entered only beyond the goal outside this narrower cone
                o.half = math.acos((o.d * o.d + L * L - o.r_plan * o.r_plan) / (2.0 * o.d * L))
                o.ell = L
        active_obs.append(o)
        relevant.append(o)

    if wanted is not None and vx is not None and vy is not None and not separating:
        wx, wy = wanted
        W = min(math.hypot(wx, wy), vmax)
        if W > _SPEED_EPS:
            tw = math.atan2(wy, wx)
            cw, sw = math.cos(tw), math.sin(tw)
            # Swing to v_d at its speed, or else slower (down to braking to a stop) if that is
            # what keeps the margin: a sharp turn into a gap needs a slower robot.
            for k in (1.0, 0.5, 0.25, 0.0):
                if _velocity_blocked(k * W * cw, k * W * sw, relevant):
                    if k == 1.0:
                        break  # v_d itself is unsafe: detour (steps 3-4)
                    continue
                if _transition_clearance(vx, vy, k * W, tw, obs, params.max_accel_m_s2, L,
                                         params.horizon_s) < 0.0:
                    continue
                if k == 1.0:
                    return wx, wy, _Plan(False, (), False, AvoidanceDiagnostics(clusters=clusters))
                diag = AvoidanceDiagnostics(speed_cap_m_s=k * W, clusters=clusters)
                return k * W * cw, k * W * sw, _Plan(True, (), False, diag)

    # Steps 3-4: sweep both ways, pick the cheaper side.
    side, edge_k, gamma = 0, -1, 0.0
    costs = (math.nan, math.nan)
    swept: list[int] = []
    enclosed = escaped = gamma_over_pi = False
    ux, uy = udx, udy
    blocked = _velocity_blocked(udx, udy, active_obs) if V <= _SPEED_EPS else False
    if V > _SPEED_EPS:
        g_pos, e_pos, s_pos = _sweep(theta_d, +1, active_obs, L)
        if g_pos != 0.0:
            blocked = True
            g_neg, e_neg, s_neg = _sweep(theta_d, -1, active_obs, L)
            swept = sorted(set(s_pos) | set(s_neg))
            ok_pos, ok_neg = abs(g_pos) < _TWO_PI, abs(g_neg) < _TWO_PI
            if ok_pos and ok_neg and vx is not None and vy is not None:
                # Not in the thesis, whose robot has its commanded velocity at once: a side
                # the robot cannot swing to without breaking the margin on the way (e.g. to
                # the far side of the cone, at speed) is dropped if the other side can.
                a_max = params.max_accel_m_s2
                m_pos = _transition_clearance(vx, vy, V, theta_d + g_pos, obs, a_max, L,
                                              params.horizon_s)
                m_neg = _transition_clearance(vx, vy, V, theta_d + g_neg, obs, a_max, L,
                                              params.horizon_s)
                if (m_pos >= 0.0) != (m_neg >= 0.0):
                    ok_pos, ok_neg = m_pos >= 0.0, m_neg >= 0.0
            if ok_pos or ok_neg:
                c_pos = _side_cost(g_pos, e_pos, theta_d, theta_v, theta_ref, tx, ty, g_neg,
                                   e_neg, params)
                c_neg = _side_cost(g_neg, e_neg, theta_d, theta_v, theta_ref, tx, ty, g_pos,
                                   e_pos, params)
                costs = (c_pos if ok_pos else math.inf, c_neg if ok_neg else math.inf)
                if costs[0] <= costs[1]:
                    side, gamma, edge = +1, g_pos, e_pos
                else:
                    side, gamma, edge = -1, g_neg, e_neg
                edge_k = edge.k if edge is not None else -1
                gamma_over_pi = abs(gamma) > math.pi
                ex, ey = math.cos(theta_d + gamma), math.sin(theta_d + gamma)
                ux, uy = V * ex, V * ey  # (5.12): the speed is kept
                if reach is not None and vx is not None and vy is not None:
                    s = _reachable_speed(vx, vy, ex, ey, *reach)
                    if not _velocity_blocked(s * ex, s * ey, active_obs):
                        ux, uy = s * ex, s * ey
            else:
                enclosed = True
    if blocked and side == 0:
        if any(o.moving for o in active_obs):  # step 5: a new speed as well
            ux, uy = _escape(udx, udy, relevant, vmax)
            escaped = True
            swept = sorted(set(swept) | {o.k for o in active_obs if o.arcs})
        else:  # enclosed by static obstacles: stopping is safe, no direction is
            ux, uy = 0.0, 0.0
            enclosed = True

    # Step 6: braking cap along the command and along the present velocity.
    a_b = params.braking_fraction * params.max_accel_m_s2
    speed = math.hypot(ux, uy)
    cap = math.inf
    braking: list[int] = []
    if speed > _SPEED_EPS:
        heading = math.atan2(uy, ux)
        for o in obs:
            if o.moving:
                continue
            r = o.r_plan if o.stop_short else o.r_hard
            D = entry_distance(o.d, heading - o.phi, r)
            if theta_v is not None and not o.stop_short:
                D = min(D, entry_distance(o.d, theta_v - o.phi, r))
            if D < math.inf:
                c = braking_speed(D, a_b)
                if c < speed:
                    braking.append(o.k)
                cap = min(cap, c)
        if side != 0 and edge_k >= 0 and not obs[edge_k].moving and _CORNER:
            # Cornering: at the endpoint P the path bends by φ towards T; wrapping round the
            # disc at radius d_safe needs v² sin²(φ/2) <= a_b d_safe, and the robot must be
            # able to slow to that speed over the ℓ metres to P.
            e = obs[edge_k]
            Px, Py = e.ell * math.cos(heading), e.ell * math.sin(heading)
            bend = abs(wrap_angle(math.atan2(ty - Py, tx - Px) - heading))
            sh = math.sin(0.5 * bend)
            if sh > 1e-6:
                c = math.sqrt(a_b * e.r_plan / (sh * sh) + 2.0 * a_b * e.ell)
                if c < speed:
                    braking.append(e.k)
                cap = min(cap, c)
        if cap < speed:
            ux, uy = ux * cap / speed, uy * cap / speed

    active = (side != 0 or escaped or enclosed or bool(braking))
    blocking = tuple(sorted(set(swept) | set(braking) | set(separating)))
    unreachable = bool(separating) or (enclosed and not escaped)
    diag = AvoidanceDiagnostics(
        gamma_rad=wrap_angle(gamma), side=side, edge_obstacle=edge_k, costs=costs,
        speed_cap_m_s=cap, clusters=clusters, separating_cluster=separating, enclosed=enclosed,
        escaped=escaped, gamma_exceeds_pi=gamma_over_pi)
    return ux, uy, _Plan(active, blocking, unreachable, diag)


def _reachable_speed(vx: float, vy: float, ex: float, ey: float, step: float,
                     target: float) -> float:
    """Speed s >= 0 along e closest to target with |s e - v| <= step, if the ray is in reach.

    Out of reach (a sharper turn than one step allows), the speed of v along e.
    """
    along = vx * ex + vy * ey
    perp = abs(vx * ey - vy * ex)
    if perp > step:
        return max(0.0, along)
    h = math.sqrt(step * step - perp * perp)
    return max(0.0, min(max(target, along - h), along + h))


def _transition_clearance(
    vx: float, vy: float, V: float, theta: float, obs: list[_Obs], a_max: float, L: float,
    horizon_s: float,
) -> float:
    """Least margin (m, < 0: broken) to the hard discs while swinging from v to V e(θ).

    The velocity changes at a_max along the chord, taking t = |V e(θ) - v| / a_max; relative
    to each obstacle the robot follows q(τ) = q_0 + w_0 τ + (w_1 - w_0) τ² / (2t) meanwhile
    (w = v - v_O), checked on four chords of that parabola. Then the safety condition (5.1)
    of w_1 from where the swing ends (within d_goal for static, horizon_s for moving).
    """
    ux, uy = V * math.cos(theta), V * math.sin(theta)
    t = math.hypot(ux - vx, uy - vy) / a_max
    worst = math.inf
    for o in obs:
        if o.stop_short:
            continue
        qx, qy = o.d * -math.cos(o.phi), o.d * -math.sin(o.phi)  # robot relative to obstacle
        w0x, w0y = vx - o.vx, vy - o.vy
        w1x, w1y = ux - o.vx, uy - o.vy
        closest = o.d
        ex, ey = qx + 0.5 * (w0x + w1x) * t, qy + 0.5 * (w0y + w1y) * t  # where the swing ends
        if t > 0.0 and o.d - o.r_hard < max(math.hypot(w0x, w0y), math.hypot(w1x, w1y)) * t:
            ax, ay = (w1x - w0x) / t, (w1y - w0y) / t
            px_, py_ = qx, qy
            for f in (0.25, 0.5, 0.75):
                tau = f * t
                nx_ = qx + w0x * tau + 0.5 * ax * tau * tau
                ny_ = qy + w0y * tau + 0.5 * ay * tau * tau
                closest = min(closest, _segment_distance(px_, py_, nx_, ny_))
                px_, py_ = nx_, ny_
            closest = min(closest, _segment_distance(px_, py_, ex, ey))
        margin = closest - o.r_hard
        w1 = math.hypot(w1x, w1y)
        d1 = math.hypot(ex, ey)
        if w1 > _SPEED_EPS and d1 > o.r_hard:
            alpha = math.atan2(w1y, w1x) - math.atan2(-ey, -ex)
            entry = entry_distance(d1, alpha, o.r_hard)
            reach = L if not o.moving else w1 * horizon_s
            if entry <= reach:
                margin = min(margin, d1 * abs(math.sin(alpha)) - o.r_hard)
        worst = min(worst, margin)
    return worst


def _segment_distance(ax: float, ay: float, bx: float, by: float) -> float:
    """Distance from the origin to the segment from a to b."""
    dx, dy = bx - ax, by - ay
    dd = dx * dx + dy * dy
    s = 0.0 if dd == 0.0 else min(1.0, max(0.0, -(ax * dx + ay * dy) / dd))
    return math.hypot(ax + s * dx, ay + s * dy)


def _side_cost(
    g: float, e: _Obs | None, theta_d: float, theta_v: float | None, theta_ref: float,
    tx: float, ty: float, g_other: float, e_other: _Obs | None, params: AvoidanceParams,
) -> float:
    """C of one side (5.8); with a moving obstacle on either edge, the deviation from the
    primitive's direction alone (5.4)."""
    if e is None or e.moving or e_other is None or e_other.moving:
        return abs(wrap_angle(theta_d + g - theta_ref)) / math.pi
    turn = abs(g) if theta_v is None else abs(wrap_angle(theta_d + g - theta_v))
    lengths = []
    for gi, ei in ((g, e), (g_other, e_other)):
        r = ei.ell  # (5.6) along the detoured direction
        P = (r * math.cos(theta_d + gi), r * math.sin(theta_d + gi))
        lengths.append(math.hypot(P[0] - tx, P[1] - ty))  # (5.7)
    return endpoint_cost(lengths[0], max(lengths), turn, params.c1, params.c2)  # (5.8)
