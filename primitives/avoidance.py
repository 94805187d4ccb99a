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
(m/s²) limits, the braking fraction, the horizon for moving obstacles (s), the look-ahead
without a goal (m), the static-speed threshold (m/s), the cost of slowing down (5.8 units).

Thesis: 5.3 (5.1)-(5.8) and the cluster steps 1-4, 5.4 (5.9)-(5.19), 5.5 (5.20)-(5.21).

Method, per call, on a velocity u_d of speed V and direction θ_d (velocity form: v_d; torque
form: the next velocity v + a_d T (5.20); velocity form with v and T: see step 0):
0. Velocity form with the present velocity v and T (the robot's acceleration is limited, so
   what it will really do next is v + a T with |a| <= max_accel_m_s2 towards v_d): v_d is
   kept if it is safe (steps 1-3) and the robot can swing to it keeping the margin (see
   "swing" below), or kept in direction but slowed (V/2, V/4, stop) if that makes the swing
   safe; otherwise steps 1-6 run on the one-step prediction v + a T, and a detour takes the
   speed nearest |v_d| reachable this step.
1. Configuration space (5.3): each obstacle grows to the hard radius radius + body radius +
   margin, and to the planning radius d_safe = hard + slack for choosing directions (the slack
   absorbs what acceleration lag does to a tangent path; it shrinks for a goal that lies
   within it but keeps the margin).
2. Clusters (5.3): static obstacles whose planning discs overlap ("closer than 2 d_safe") are
   one cluster; the robot never tries to pass between them. The goal is unreachable if it lies
   inside a hard disc, or if a loop of a cluster separates it from the robot
   (`cluster_separates`); that cluster is then not detoured round: the robot heads for the
   goal and brakes to a stop at the cluster's edge.
3. Blocked headings: a static obstacle blocks θ if the ray along θ enters its disc before
   d_goal, the safety condition (5.1), an interval φ ± β (5.2) (narrower when the disc is
   entered only beyond the goal). A moving one blocks θ if the relative velocity V e(θ) - v_O
   points into its cone (5.9)-(5.11); the ends of those arcs of |v| = V solve (5.14).
4. Steps 1-4 of 5.3: if θ_d is blocked, sweep both ways to the cluster's free edge, stepping
   from blocker to blocker (a farther obstacle that is not connected to the current edge
   obstacle and is entered only beyond its endpoint does not block, figure 24): the cluster's
   endpoints (5.4)-(5.6). The cheaper side by (5.8) wins; with a moving obstacle on an edge,
   the least deviation from the primitive's direction (5.4). With v known, each side is
   taken at the largest speed of the ladder (V, V/2, V/4, stop) from which the swing to it is
   safe, a side that cannot be swung to at all is dropped if the other can, and slowing down
   adds `slowdown_cost` (not in the thesis, whose robot has its commanded velocity at once).
5. Escape (not in the thesis, which keeps |v'| = |v| (5.12)): if no heading is free at speed V
   - a moving obstacle bearing down on a slow or stopped robot - the safe velocity nearest u_d
   on the edges of the velocity obstacles is taken, up to max_speed_m_s. If only static
   obstacles block every heading, the robot is enclosed: it stops, unreachable.
6. Speed caps (not in the thesis; section 5.1 faults potential fields for ignoring the robot's
   deceleration): braking, sqrt(2 a_b D), D the distance to the hard disc along the command and
   along the present velocity, a_b = braking_fraction * max_accel_m_s2; cornering, so that the
   robot can wrap round the edge obstacle towards the goal at its endpoint.
Swing: the velocity changes from v at max_accel_m_s2 along the chord to the new one; the
parabola the robot then follows relative to each obstacle, and the safety condition of the new
relative velocity from where it ends, must keep the hard radius (`_swing_keeps_margin`).

Deviations from the printed text, with reasons (also at the code):
- (5.1): d_min = d_obs |sin α_obs|, for obstacles ahead (cos α_obs > 0); an obstacle counts if
  the ray enters its disc within d_goal (the printed d_obs <= d_goal would ignore one whose
  centre lies beyond the goal but whose disc covers the path).
- (5.6): printed with angle γ_i + α_obs, which is ±β (the endpoint's bearing from the line of
  sight, by (5.3)); in the robot frame the endpoint lies along the detoured velocity, at angle
  α_R + γ_i, which is what is used.
- (5.14)/(5.19): sin(α'_R - ξ') = (v_Oy cos ξ' - v_Ox sin ξ')/V_R (5.18) has the solutions
  ξ' + asin(.) and ξ' + π - asin(.), not ξ' ± asin(.) (the printed -asin solves the equation
  of the opposite ray); those with v'_R - v_O along +e(ξ') (atan2, (5.11)) are kept. The sine
  form also avoids tan ξ' at ξ' = ±π/2.
- (5.8): for static edges the turning term is measured from the present velocity when the
  steered point moves (the "turning effort"; the thesis' velocity-controlled robot has its
  commanded velocity), which breaks ties between equal endpoints without memory; L_sp is
  normalised by the larger of the two sides' endpoints (the sides may end on different
  obstacles of a cluster); both sides are swept to the cluster's edge before comparing.
- Step 4's "|γ| > π: unreachable" is replaced by "no free heading either way" plus the
  cluster test of step 2: a robot deep in a pocket may have its only exit behind it
  (|γ| > π) and still reach the goal. It is kept as `diagnostics.gamma_exceeds_pi`.
- Steps 0, 5, 6, the swing check and the planning slack: the thesis' robot follows its
  command at once; this one has a 2.2 m/s² limit, and moving obstacles at 2 m/s punish lag.

Limitations: reactive and incomplete, as the thesis says of its simplification (5.3): a pocket
whose mouth can only be seen from close by, at a sharp turn, can be missed at speed; the robot
then circles the cluster (safely). A moving obstacle is assumed to keep its velocity.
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
_MOVING_EPS = 0.05  # m/s: slower than this the steered point has no heading of its own
_SPEED_LADDER = (1.0, 0.5, 0.25, 0.0)  # speed factors tried for a swing (steps 4 and 6)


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


def unpack_obstacle(o: ObstacleInput) -> tuple[float, float, float, float, float]:
    """(c_x, c_y, v_x, v_y, radius) of an obstacle given as an object or a tuple."""
    if isinstance(o, tuple):
        pos, vel, rad = o
    else:
        pos, vel, rad = o.position, o.velocity, o.radius
    return float(pos[0]), float(pos[1]), float(vel[0]), float(vel[1]), float(rad)


@dataclass(frozen=True)
class AvoidanceParams:
    """Parameters of the avoider (SI units).

    body_radius_m: radius of the steered body: the robot's footprint (0.219 m on OmniSocRob;
        `for_robot`: with the flippers, 0.345 m); when dribbling, the disc the robot sweeps
        while turning about the ball (`for_dribbling`).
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
    slowdown_cost: added to the cost (5.8) of a side the robot can only swing to safely after
        slowing down, times the fraction of speed given up (1 for braking to a stop).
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
    slowdown_cost: float = 0.25

    def __post_init__(self) -> None:
        for name in ("body_radius_m", "max_speed_m_s", "max_accel_m_s2", "horizon_s",
                     "lookahead_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        for name in ("safety_margin_m", "slack_m", "static_speed_m_s", "slowdown_cost"):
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
        """The robot alone: body radius = its chassis with the flippers (`body_radius_m`)."""
        overrides.setdefault("body_radius_m", robot.body_radius_m)
        return cls(**overrides)

    @classmethod
    def for_dribbling(cls, robot: RobotConfig, **overrides: float) -> AvoidanceParams:
        """Dribbling (5.5): the avoider steers the ball, and the robot turns about it.

        The robot's centre stays at R_f from the ball's, so its body, the disc of radius
        `body_radius_m` (chassis and flippers, as for the robot alone) about that centre, sweeps
        a disc of radius R_f + body_radius_m about the ball as the robot turns round it: "the
        radius of the ball and the diameter of the robot" (section 5.3). That is the body
        radius here; the margin is kept from that disc. (R_f + footprint, the chassis alone,
        left the robot's body 0.126 m short wherever the robot stood between the ball and an
        obstacle: pushing the ball away from it, it came within 4 cm of the obstacle.)

        Obstacles slower than `static_speed_m_s` = 0.25 m/s are static here (the robot alone:
        0.05 m/s). The tracker's speed estimates of static obstacles, in the pipeline: median
        0.05, 90th percentile 0.11, up to 0.3 m/s while a track settles and 0.27 m/s after; a
        ball at up to 0.86 m/s turns them into relative-velocity errors of 10-20 degrees, and
        an obstacle read as moving leaves its cluster (5.3): the detour flipped between the
        two sides of the formation of figure 42 from one cycle to the next. A steered ball's
        limits (speed, acceleration) come from the dribbler (`Dribbler.limits`), by overrides.
        """
        overrides.setdefault(
            "body_radius_m", robot.ball_holding_distance_m + robot.body_radius_m)
        overrides.setdefault("static_speed_m_s", 0.25)
        return cls(**overrides)

    def dribbling(self, robot: RobotConfig) -> AvoidanceParams:
        """These parameters with the dribbling body radius of `for_dribbling` (nothing else)."""
        return replace(
            self, body_radius_m=robot.ball_holding_distance_m + robot.body_radius_m)


@dataclass(frozen=True)
class AvoidanceDiagnostics:
    """What the avoider saw and decided (for recording and replay; no effect on the command)."""

    gamma_rad: float = 0.0  # detour applied to θ_d (wrapped), 0 if none
    side: int = 0  # +1 positive detour, -1 negative, 0 none
    edge_obstacle: int = -1  # obstacle whose edge the chosen direction is tangent to
    costs: tuple[float, float] = (math.nan, math.nan)  # C of the + and - sides (5.8)
    speed_factor: float = 1.0  # share of the speed kept to swing safely (ladder 1, ½, ¼, 0)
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
    heading_rad: float | None = None,
) -> AvoidanceResult:
    """Velocity form (5.3)-(5.4): a safe velocity (m/s, world) near the primitive's v_d.

    `goal` is the primitive's target (stabilization: p_g). Without `v_world` and `T` this is
    the thesis' velocity form: the robot is taken to move as commanded and v_d itself is made
    safe. With the present velocity v (m/s) and the period T (s) the acceleration limit is
    honoured (step 0 of the module docstring): v_d is kept if the robot can swing to it
    keeping the margin (or kept in direction, slowed); else the velocity the robot will have
    after this step, v + a T with |a| <= max_accel_m_s2 towards v_d ((5.20)'s prediction), is
    made safe and commanded. Moving obstacles need this: the relative velocity that matters is
    the one the robot will have, not the one it was asked for.
    `heading_rad` (world), if given, is what the turning term of (5.8) is measured from instead
    of the present velocity: dribbling, the direction the robot pushes the ball in (its
    heading), since turning the ball means orbiting it (section 5.5).
    """
    ux_d, uy_d = float(v_desired_world[0]), float(v_desired_world[1])
    if v_world is None or T is None:
        vx_, vy_ = (None, None) if v_world is None else (float(v_world[0]), float(v_world[1]))
        ux, uy, plan = _plan(float(p[0]), float(p[1]), ux_d, uy_d, vx_, vy_, obstacles, params,
                             goal, heading=heading_rad)
    else:
        vx, vy = float(v_world[0]), float(v_world[1])
        step = params.max_accel_m_s2 * check_period(T)
        dx, dy = ux_d - vx, uy_d - vy
        dv = math.hypot(dx, dy)
        k = min(1.0, step / dv) if dv > 0.0 else 1.0  # (5.20), the largest a towards v_d
        reach = (step, min(math.hypot(ux_d, uy_d), params.max_speed_m_s))
        ux, uy, plan = _plan(float(p[0]), float(p[1]), vx + k * dx, vy + k * dy, vx, vy,
                             obstacles, params, goal, reach, (ux_d, uy_d), heading_rad)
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
    ux, uy, plan = _plan(float(p[0]), float(p[1]), nx, ny, vx, vy, obstacles, params, goal)
    if plan.active:
        a = np.array([(ux - vx) / T, (uy - vy) / T])  # (5.21)
    else:
        a = np.array([float(a_desired_world[0]), float(a_desired_world[1])])
    return AvoidanceResult(a, plan.active, plan.blocking, plan.unreachable, plan.diagnostics)


def clear_orbit(
    p_b: Vector,
    theta_from: float,
    theta_to: float,
    holding_distance_m: float,
    obstacles: Sequence[ObstacleInput],
    params: AvoidanceParams,
    step_rad: float = 0.05,
) -> tuple[float, float]:
    """Where a robot turning about a ball may stand (not in the thesis): (θ', turn), rad.

    Dribbling, the robot's centre is at R_f = `holding_distance_m` behind the ball along its
    heading, p_b - R_f (cos θ, sin θ) (4.29)-(4.30), so pushing the ball along θ needs that
    pose. θ' is the heading nearest θ_to (world) whose pose keeps the robot's body (params'
    body_radius_m: the robot alone's) the margin plus slack off every obstacle (at its present
    position); `turn` is the signed angle from θ_from to θ' along the way round whose poses keep
    the margin: the shorter one, else the other, else the shorter. The 5.5 avoider keeps the
    ball's swept disc clear while the ball moves; a ball come to rest near an obstacle, or
    steered away from one, would otherwise be pushed from inside the margin.
    """
    obs = np.array([unpack_obstacle(o) for o in obstacles], dtype=float).reshape(-1, 5)
    centre = np.asarray(p_b, dtype=float)

    def gaps(phi: np.ndarray) -> np.ndarray:
        """Least surface gap (m) of the robot's body over the obstacles, at each heading."""
        pose = centre - holding_distance_m * np.stack([np.cos(phi), np.sin(phi)], axis=-1)
        d = np.hypot(pose[:, None, 0] - obs[None, :, 0], pose[:, None, 1] - obs[None, :, 1])
        return np.min(d - obs[None, :, 4], axis=1) - params.body_radius_m

    if not len(obs):
        return theta_to, wrap_angle(theta_to - theta_from)
    k = np.arange(int(math.pi / step_rad) + 1)
    offsets = np.stack([k, -k], axis=1).ravel() * step_rad  # 0, +s, -s, +2s, ...
    free = gaps(theta_to + offsets) >= params.safety_margin_m + params.slack_m
    theta = wrap_angle(theta_to + float(offsets[int(np.argmax(free))])) if free.any() else theta_to
    short = wrap_angle(theta - theta_from)

    def clear(turn: float) -> bool:
        phi = theta_from + np.linspace(0.0, turn, max(2, int(abs(turn) / step_rad) + 1))[1:]
        return bool(np.all(gaps(phi) >= params.safety_margin_m))

    if clear(short):
        return theta, short
    other = short - math.copysign(_TWO_PI, short)
    return theta, (other if clear(other) else short)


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


def in_capture_funnel(r: Vector, d: Vector, heading_error: float, r_f: float,
                      half_angle: float, heading_tol: float) -> bool:
    """Is the robot where the ball, coming along d, can only meet its front channel?

    r: robot centre minus ball centre (m, world); d: the ball's direction of approach (unit:
    its motion, or towards the robot for a ball at rest); heading_error: the robot's heading
    minus the ball's bearing (rad). Ahead of the ball (u = r·d > R_f), within half_angle of its
    path seen from the ball (|w| ≤ tan(half_angle) u), and facing it: condition 4 of 4.2.2.
    """
    u = float(r[0] * d[0] + r[1] * d[1])
    w = float(r[0] * d[1] - r[1] * d[0])
    return (u > r_f and abs(w) <= math.tan(min(half_angle, 1.5)) * u
            and abs(heading_error) <= heading_tol)


_CONTACT_SAMPLES = 17  # points of BallAvoidance's look ahead


class _Moving(Protocol):
    """A body's position p (m) and velocity v (m/s), world frame (e.g. interception's states)."""

    p: Vector
    v: Vector


class _Heading(_Moving, Protocol):
    theta: float  # rad, world


@dataclass
class BallAvoidance:
    """The ball-avoidance block of figure 12 for interception (5.5), as a small state object:
    the ball is a moving obstacle (`with_ball_as_obstacle`) until capture is ready, and the
    interceptor's world acceleration goes through the torque form (5.20)-(5.21).

    Capture is ready while the robot is in the capture funnel (`in_capture_funnel`), facing
    the ball within heading_tol_rad, and within the angle that puts the ball lateral_tol_m
    off its axis (the flippers are the ball's width apart: a ball met off the axis hits a
    tip), plus the angle it can still turn through before the ball reaches the flipper tips
    (½ turn_accel_rad_s2 t², t the gap to reach_m over the closing speed, at least
    min_closing_m_s): far ahead of the ball the robot may still be turning. Once ready, the
    funnel's angles widen by `hysteresis` so that noise does not toggle it. The ball's disc
    gets the radius that keeps its centre `clearance_m` from the robot's centre (params' body
    radius and margin included). Call it as the interceptor's `avoid` hook.

    The avoider steps in only where the command, held, would bring the robot within
    clearance_m of the ball within horizon_s (not in the thesis): its velocity cones reach to
    any range, so they bent every approach that aimed near the ball's path from over a metre
    out, which the interceptor's plans already keep clear of the ball.
    """

    params: AvoidanceParams
    clearance_m: float
    holding_distance_m: float
    reach_m: float  # the ball's centre from the robot's when it reaches the flipper tips
    half_angle_rad: float = 0.5
    heading_tol_rad: float = 0.35
    lateral_tol_m: float = 0.04
    turn_accel_rad_s2: float = 2.0
    min_closing_m_s: float = 0.3
    hysteresis: float = 1.5
    horizon_s: float = 0.8
    ready: bool = False

    def __post_init__(self) -> None:
        if not self.clearance_m > self.params.body_radius_m + self.params.safety_margin_m:
            raise ValueError("clearance_m must exceed the body radius plus the safety margin")
        if not (math.isfinite(self.horizon_s) and self.horizon_s > 0.0):
            raise ValueError(f"horizon_s must be finite and > 0, got {self.horizon_s!r}")

    def __call__(self, robot: _Heading, ball: _Moving, a_world: Vector, T: float,
                 approach: Vector) -> Vector:
        """The safe world acceleration (m/s²) near the interceptor's a_world; `approach`: the
        unit vector from the ball to the side the robot meets it from (world)."""
        p, v, theta, b, bv = robot.p, robot.v, robot.theta, ball.p, ball.v
        r = np.asarray(p, dtype=float) - np.asarray(b, dtype=float)
        gap = float(np.hypot(*r))
        d = np.asarray(approach, dtype=float)
        bearing = math.atan2(-r[1], -r[0])
        rel = np.asarray(v, dtype=float) - np.asarray(bv, dtype=float)
        closing = -float(rel @ r) / max(gap, 1e-9)  # m/s, towards the ball
        t_tips = max(gap - self.reach_m, 0.0) / max(closing, self.min_closing_m_s)
        turnable = 0.5 * self.turn_accel_rad_s2 * t_tips ** 2
        facing = min(self.heading_tol_rad, math.asin(min(1.0, self.lateral_tol_m / max(gap, 1e-9))))
        scale = self.hysteresis if self.ready else 1.0
        self.ready = in_capture_funnel(r, d, wrap_angle(theta - bearing), self.holding_distance_m,
                                       scale * self.half_angle_rad, scale * facing + turnable)
        if self.ready or not self._contact_ahead(r, rel, a_world):
            return np.asarray(a_world, dtype=float)
        radius = self.clearance_m - self.params.body_radius_m - self.params.safety_margin_m
        seen = with_ball_as_obstacle([], b, bv, radius, self.ready)
        return np.asarray(avoid_acceleration(p, v, a_world, seen, self.params, T).command_world)

    def _contact_ahead(self, r: Vector, rel: Vector, a_world: Vector) -> bool:
        """Would the robot come within clearance_m of the ball within horizon_s, moving
        relative to it at `rel` and accelerating at a_world (the ball's deceleration left out)?"""
        tau = np.linspace(0.0, self.horizon_s, _CONTACT_SAMPLES)[:, None]
        q = r + rel * tau + 0.5 * np.asarray(a_world, dtype=float) * tau * tau
        return bool(np.min(np.hypot(q[:, 0], q[:, 1])) < self.clearance_m)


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
                 "beta", "half", "ell", "arcs", "stop_short", "nbrs", "goal_inside")

    def __init__(self, k: int, cx: float, cy: float, vx: float, vy: float, moving: bool,
                 r_hard: float, r_plan: float) -> None:
        self.k, self.cx, self.cy, self.vx, self.vy = k, cx, cy, vx, vy
        self.moving, self.r_hard, self.r_plan = moving, r_hard, r_plan
        self.d = self.phi = self.beta = self.half = self.ell = 0.0
        self.arcs: list[tuple[float, float]] = []  # moving: blocked (start, width) on |v| = V
        self.stop_short = False
        self.nbrs: frozenset[int] = frozenset()  # static obstacles overlapping this one
        self.goal_inside = False  # the goal lies inside the hard disc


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
    reach: tuple[float, float] | None = None, desired: tuple[float, float] | None = None,
    heading: float | None = None,
) -> tuple[float, float, _Plan]:
    """The whole method on the velocity u_d = (udx, udy); see the module docstring.

    v = (vx, vy): the present velocity, if known (turning cost, swing checks, braking).
    desired, reach: velocity form under an acceleration limit, where u_d is the one-step
    prediction of the primitive's v_d = desired; reach = (a_max T, V_target). v_d is kept if
    it is safe and can be swung to (`_keep_desired`); a detour keeps its direction but takes
    the speed nearest V_target reachable this step, if that is safe too.
    heading: the direction the turning term of (5.8) is measured from, if not v's.
    """
    vmax = params.max_speed_m_s
    V = math.hypot(udx, udy)
    if V > vmax:  # the moving-obstacle geometry depends on the speed the robot will really have
        udx, udy, V = udx * vmax / V, udy * vmax / V, vmax
    theta_d = math.atan2(udy, udx)
    theta_ref = math.atan2(desired[1], desired[0]) if desired is not None else theta_d
    vel = (vx, vy) if vx is not None and vy is not None else None
    theta_v = (math.atan2(vel[1], vel[0])
               if vel is not None and math.hypot(*vel) > _MOVING_EPS else None)
    if goal is not None:
        gx, gy = float(goal[0]), float(goal[1])
        L = math.hypot(gx - px, gy - py)  # d_goal: the horizon of the safety condition
        tx, ty = gx - px, gy - py  # the target T of (5.7), relative to p
        goal_xy: tuple[float, float] | None = (gx, gy)
    else:
        L = params.lookahead_m
        tx, ty = L * math.cos(theta_d), L * math.sin(theta_d)
        goal_xy = None

    obs = _see(px, py, obstacles, params, goal_xy)
    clusters, separating = _clusters(obs, (px, py), goal_xy)
    active_obs, relevant = _blocked_sets(obs, V, L, params)

    if desired is not None and vel is not None and not separating:
        kept = _keep_desired(desired, vel, obs, relevant, params, (tx, ty))
        if kept is not None:
            ux, uy, k = kept
            diag = AvoidanceDiagnostics(speed_factor=k, clusters=clusters)
            return ux, uy, _Plan(k < 1.0, (), False, diag)

    theta_turn = theta_v if heading is None else heading
    d = _detour(udx, udy, V, theta_d, theta_turn, theta_ref, tx, ty, L, vel, obs, active_obs,
                relevant, params, reach)
    ux, uy = d.u
    ux, uy, cap, braking = _brake(ux, uy, theta_v, tx, ty, obs, d, params)

    # With `desired`, u_d is the one-step prediction, not v_d: commanding it is a change too.
    active = desired is not None or d.side != 0 or d.escaped or d.enclosed or bool(braking)
    blocking = tuple(sorted(set(d.swept) | set(braking) | set(separating)))
    unreachable = bool(separating) or (d.enclosed and not d.escaped)
    diag = AvoidanceDiagnostics(
        gamma_rad=wrap_angle(d.gamma), side=d.side, edge_obstacle=d.edge_k, costs=d.costs,
        speed_factor=d.k, speed_cap_m_s=cap, clusters=clusters, separating_cluster=separating,
        enclosed=d.enclosed, escaped=d.escaped, gamma_exceeds_pi=abs(d.gamma) > math.pi)
    return ux, uy, _Plan(active, blocking, unreachable, diag)


def _see(px: float, py: float, obstacles: Sequence[ObstacleInput], params: AvoidanceParams,
         goal: tuple[float, float] | None) -> list[_Obs]:
    """Each obstacle in configuration space (5.3), seen from p: d_obs, bearing, β (5.2)."""
    inflate = params.body_radius_m + params.safety_margin_m
    obs: list[_Obs] = []
    for k, item in enumerate(obstacles):
        cx, cy, ovx, ovy, rad = unpack_obstacle(item)
        moving = math.hypot(ovx, ovy) > params.static_speed_m_s
        if not moving:
            ovx = ovy = 0.0
        r_hard = rad + inflate
        r_plan = r_hard + params.slack_m
        o = _Obs(k, cx, cy, ovx, ovy, moving, r_hard, r_plan)
        if goal is not None and not moving:
            dg = math.hypot(goal[0] - cx, goal[1] - cy)
            o.goal_inside = dg < r_hard
            if r_hard <= dg < r_plan:  # the slack never shuts out a goal that keeps the margin
                o.r_plan = max(r_hard, dg - _SHRINK_EPS)
        dx, dy = cx - px, cy - py
        o.d = math.hypot(dx, dy)
        o.phi = math.atan2(dy, dx)
        o.beta = beta(o.d, o.r_plan) if o.d > 0.0 else _HALF_PI  # (5.2)
        obs.append(o)
    return obs


def _clusters(obs: list[_Obs], p: tuple[float, float], goal: tuple[float, float] | None
              ) -> tuple[tuple[tuple[int, ...], ...], tuple[int, ...]]:
    """Clusters of static obstacles (5.3) and the one(s) that make the goal unreachable.

    Members of a separating cluster are marked `stop_short`.
    """
    static = [o for o in obs if not o.moving]
    if not static:
        return (), ()
    centres = [(o.cx, o.cy) for o in static]
    radii = [o.r_plan for o in static]
    adj = overlap_graph(centres, radii)
    for i, o in enumerate(static):
        o.nbrs = frozenset(static[j].k for j in adj[i])
    groups = obstacle_clusters(centres, radii, adj)
    clusters = tuple(tuple(static[i].k for i in g) for g in groups)
    separating: tuple[int, ...] = ()
    if goal is not None:
        for g, ks in zip(groups, clusters):
            if any(obs[k].goal_inside for k in ks) or cluster_separates(
                    centres, radii, g, goal, p, adj):
                separating = separating + ks
    for k in separating:
        obs[k].stop_short = True
    return clusters, separating


def _blocked_sets(obs: list[_Obs], V: float, L: float, params: AvoidanceParams
                  ) -> tuple[list[_Obs], list[_Obs]]:
    """Steps 1-2: the blocked interval (static) or arcs at speed V (moving) of each obstacle.

    Returns (those that block some heading at speed V, those that block some velocity up to
    max_speed_m_s). Static: the ray along θ enters the disc before d_goal = L (5.1)-(5.2).
    Moving: considered within horizon_s; the arcs are cut by the solutions of (5.14).
    """
    active: list[_Obs] = []
    relevant: list[_Obs] = []
    for o in obs:
        if o.stop_short:
            continue
        if o.moving:
            speed_o = math.hypot(o.vx, o.vy)
            if o.d - o.r_plan > (params.max_speed_m_s + speed_o) * params.horizon_s:
                continue
            relevant.append(o)
            o.arcs = _moving_arcs(V, o)
            if o.arcs:
                active.append(o)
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
        active.append(o)
        relevant.append(o)
    return active, relevant


def _keep_desired(
    desired: tuple[float, float], vel: tuple[float, float], obs: list[_Obs],
    relevant: list[_Obs], params: AvoidanceParams, target: tuple[float, float],
) -> tuple[float, float, float] | None:
    """(u, k): v_d itself (k = 1), if it is safe and the robot can swing to it keeping the
    margin, or slowed along its direction by the first k of the ladder that makes the swing
    safe (a sharp turn into a gap needs a slower robot); None: a detour is needed."""
    wx, wy = desired
    W = min(math.hypot(wx, wy), params.max_speed_m_s)
    if W <= _SPEED_EPS:
        return None
    tw = math.atan2(wy, wx)
    cw, sw = math.cos(tw), math.sin(tw)
    for k in _SPEED_LADDER:
        if _velocity_blocked(k * W * cw, k * W * sw, relevant):
            if k == 1.0:
                return None  # v_d is unsafe: detour (steps 3-4)
            continue
        if _swing_keeps_margin(vel[0], vel[1], k * W, tw, obs, params.max_accel_m_s2, target,
                               params.horizon_s):
            return (wx, wy, 1.0) if k == 1.0 else (k * W * cw, k * W * sw, k)
    return None


@dataclass
class _Detour:
    u: tuple[float, float]
    side: int = 0
    gamma: float = 0.0
    edge_k: int = -1
    k: float = 1.0
    costs: tuple[float, float] = (math.nan, math.nan)
    swept: tuple[int, ...] = ()
    enclosed: bool = False
    escaped: bool = False


def _detour(
    udx: float, udy: float, V: float, theta_d: float, theta_v: float | None, theta_ref: float,
    tx: float, ty: float, L: float, vel: tuple[float, float] | None, obs: list[_Obs],
    active_obs: list[_Obs], relevant: list[_Obs], params: AvoidanceParams,
    reach: tuple[float, float] | None,
) -> _Detour:
    """Steps 3-4 (sweep both ways, cheaper side) and step 5 (escape) on u_d."""
    out = _Detour(u=(udx, udy))
    if V <= _SPEED_EPS:
        blocked = _velocity_blocked(0.0, 0.0, relevant)
    else:
        g_pos, e_pos, s_pos = _sweep(theta_d, +1, active_obs, L)
        blocked = g_pos != 0.0
    if blocked and V > _SPEED_EPS:
        g_neg, e_neg, s_neg = _sweep(theta_d, -1, active_obs, L)
        out.swept = tuple(sorted(set(s_pos) | set(s_neg)))
        ok_pos, ok_neg = abs(g_pos) < _TWO_PI, abs(g_neg) < _TWO_PI
        k_pos = 1.0 if ok_pos else -1.0
        k_neg = 1.0 if ok_neg else -1.0
        if vel is not None:
            # Not in the thesis, whose robot has its commanded velocity at once: each side is
            # taken at the largest speed of the ladder from which the robot can swing to it
            # keeping the margin; a side it cannot swing to at all is dropped if the other
            # can be; slowing down costs `slowdown_cost` per unit of speed given up.
            if ok_pos:
                k_pos = _swing_speed_factor(vel, V, theta_d + g_pos, obs, relevant, params,
                                            (tx, ty), _endpoint_distance(e_pos, L))
            if ok_neg:
                k_neg = _swing_speed_factor(vel, V, theta_d + g_neg, obs, relevant, params,
                                            (tx, ty), _endpoint_distance(e_neg, L))
            if ok_pos and ok_neg and (k_pos >= 0.0) != (k_neg >= 0.0):
                ok_pos, ok_neg = k_pos >= 0.0, k_neg >= 0.0
        if ok_pos or ok_neg:
            c_pos = c_neg = math.inf
            if ok_pos:
                c_pos = (_side_cost(g_pos, e_pos, theta_d, theta_v, theta_ref, tx, ty, g_neg,
                                    e_neg, params)
                         + params.slowdown_cost * (1.0 - max(k_pos, 0.0)))
            if ok_neg:
                c_neg = (_side_cost(g_neg, e_neg, theta_d, theta_v, theta_ref, tx, ty, g_pos,
                                    e_pos, params)
                         + params.slowdown_cost * (1.0 - max(k_neg, 0.0)))
            out.costs = (c_pos, c_neg)
            if c_pos <= c_neg:
                out.side, out.gamma, edge, k = +1, g_pos, e_pos, k_pos
            else:
                out.side, out.gamma, edge, k = -1, g_neg, e_neg, k_neg
            out.edge_k = edge.k if edge is not None else -1
            out.k = k if k >= 0.0 else 1.0  # no safe swing either way: the thesis' choice
            ex, ey = math.cos(theta_d + out.gamma), math.sin(theta_d + out.gamma)
            out.u = (V * out.k * ex, V * out.k * ey)  # (5.12): the speed is kept if k = 1
            if out.k == 1.0 and reach is not None and vel is not None:
                s = _reachable_speed(vel[0], vel[1], ex, ey, *reach)
                if not _velocity_blocked(s * ex, s * ey, relevant):
                    out.u = (s * ex, s * ey)
            return out
        out.enclosed = True
    if blocked:
        if any(o.moving for o in relevant):  # step 5: a new speed as well
            out.u = _escape(udx, udy, relevant, params.max_speed_m_s)
            out.escaped = True
            out.swept = tuple(sorted(set(out.swept) | {o.k for o in relevant if o.moving}))
        else:  # enclosed by static obstacles: stopping is safe, no direction is
            out.u = (0.0, 0.0)
            out.enclosed = True
    return out


def _brake(
    ux: float, uy: float, theta_v: float | None, tx: float, ty: float, obs: list[_Obs],
    d: _Detour, params: AvoidanceParams,
) -> tuple[float, float, float, list[int]]:
    """Step 6: cap the speed so the robot can stop before the margin, and round corners.

    Braking: sqrt(2 a_b D), D the distance to the hard disc along the command and along the
    present velocity (for a cluster that makes the goal unreachable, to its planning disc: the
    robot stops short). Cornering: at the endpoint P the path bends by φ towards T; wrapping
    round the disc at radius d_safe needs v² sin²(φ/2) <= a_b d_safe, and the robot must be
    able to slow to that over the ℓ metres to P. Returns (u, cap, obstacles that bound it).
    """
    a_b = params.braking_fraction * params.max_accel_m_s2
    speed = math.hypot(ux, uy)
    cap = math.inf
    braking: list[int] = []
    if speed <= _SPEED_EPS:
        return ux, uy, cap, braking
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
    if d.side != 0 and d.edge_k >= 0 and not obs[d.edge_k].moving:
        e = obs[d.edge_k]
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
    return ux, uy, cap, braking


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


def _swing_keeps_margin(
    vx: float, vy: float, V: float, theta: float, obs: list[_Obs], a_max: float,
    target: tuple[float, float], horizon_s: float, ell: float = math.inf,
) -> bool:
    """Can the robot swing from v to V e(θ) and go on without entering any hard disc?

    The velocity changes at a_max along the chord, taking t = |V e(θ) - v| / a_max; relative
    to each obstacle the robot follows q(τ) = q_0 + w_0 τ + (w_1 - w_0) τ² / (2t) meanwhile
    (w = v - v_O), checked on four chords of that parabola. Then the safety condition (5.1)
    of w_1 from where the swing ends: for static obstacles within the distance left from there
    to the target T (relative to p) and to the endpoint ℓ the direction heads for (farther
    obstacles are for the next cycles, figure 24); for moving ones within horizon_s.
    """
    ux, uy = V * math.cos(theta), V * math.sin(theta)
    t = math.hypot(ux - vx, uy - vy) / a_max
    mx, my = 0.5 * (vx + ux) * t, 0.5 * (vy + uy) * t  # the robot's own displacement
    L_end = min(math.hypot(target[0] - mx, target[1] - my),
                max(ell - math.hypot(mx, my), 0.0))
    for o in obs:
        if o.stop_short:
            continue
        r = o.r_hard
        qx, qy = -o.d * math.cos(o.phi), -o.d * math.sin(o.phi)  # robot relative to obstacle
        w0x, w0y = vx - o.vx, vy - o.vy
        w1x, w1y = ux - o.vx, uy - o.vy
        ex, ey = qx + 0.5 * (w0x + w1x) * t, qy + 0.5 * (w0y + w1y) * t  # where the swing ends
        if t > 0.0 and o.d - r < max(math.hypot(w0x, w0y), math.hypot(w1x, w1y)) * t:
            ax, ay = (w1x - w0x) / t, (w1y - w0y) / t
            px_, py_ = qx, qy
            for f in (0.25, 0.5, 0.75):
                tau = f * t
                nx_ = qx + w0x * tau + 0.5 * ax * tau * tau
                ny_ = qy + w0y * tau + 0.5 * ay * tau * tau
                if _segment_distance(px_, py_, nx_, ny_) < r:
                    return False
                px_, py_ = nx_, ny_
            if _segment_distance(px_, py_, ex, ey) < r:
                return False
        w1 = math.hypot(w1x, w1y)
        d1 = math.hypot(ex, ey)
        if d1 < r:
            return False
        if w1 > _SPEED_EPS:
            alpha = math.atan2(w1y, w1x) - math.atan2(-ey, -ex)
            reach = L_end if not o.moving else w1 * horizon_s
            if entry_distance(d1, alpha, r) <= reach:
                return False
    return True


def _endpoint_distance(edge: _Obs | None, L: float) -> float:
    """ℓ: how far the chosen direction is followed before re-planning matters (5.6)."""
    return L if edge is None or edge.moving else edge.ell


def _swing_speed_factor(
    vel: tuple[float, float], V: float, theta: float, obs: list[_Obs], relevant: list[_Obs],
    params: AvoidanceParams, target: tuple[float, float], ell: float = math.inf,
) -> float:
    """Largest k of the ladder with k V e(θ) safe and reachable from v keeping the margin
    (`_swing_keeps_margin`, up to the endpoint ℓ); -1 if none."""
    c, s = math.cos(theta), math.sin(theta)
    for k in _SPEED_LADDER:
        if k < 1.0 and _velocity_blocked(k * V * c, k * V * s, relevant):
            continue
        if _swing_keeps_margin(vel[0], vel[1], k * V, theta, obs, params.max_accel_m_s2, target,
                               params.horizon_s, ell):
            return k
    return -1.0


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
