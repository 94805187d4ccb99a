"""Obstacle avoidance (chapter 5): the formulas, clusters, and closed loops of section 7.2.

Closed loops run a point robot with a velocity servo (or an acceleration input) limited to
2.2 m/s² and 2.5 m/s (ERRATA 9) at the 25 Hz navigation period, stabilizing to a goal with the
chapter-3 laws wrapped by the avoider. Clearance is measured over each 10 ms substep (robot and
obstacles taken to move linearly over it), from the robot's footprint to each obstacle's
surface. The margin asked is 0.10 m; the avoider plans with 0.05 m of slack on top.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from types import ModuleType

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import ArrayLike

from mermaid_lite.config import RobotConfig
from mermaid_lite.messages import ObstacleEstimate
from primitives import avoidance
from primitives.avoidance import (
    AvoidanceParams,
    AvoidanceResult,
    BallAvoidance,
    Obstacle,
    ObstacleInput,
    acceleration_for_velocity,
    avoid_acceleration,
    avoid_velocity,
    beta,
    clear_orbit,
    cluster_separates,
    detour_angles,
    endpoint,
    endpoint_cost,
    in_capture_funnel,
    entry_distance,
    headings_for_relative_angle,
    is_safe,
    minimal_detour,
    minimum_distance,
    obstacle_clusters,
    predict_velocity,
    with_ball_as_obstacle,
)
from primitives.stabilization import StabilizationParams, discrete_stabilization
from primitives.tracking import PointReference, TrackingParams, continuous_tracking

T = 0.04  # s: navigation period (configs/timing.toml)
SUBSTEPS = 4  # 10 ms integration and clearance steps
ROBOT = RobotConfig()
PARAMS = AvoidanceParams.for_robot(ROBOT)  # margin 0.10 m, slack 0.05 m
STAB = StabilizationParams()  # s = -1.4 rad/s (section 7.1)
TRACK = TrackingParams(1.5, 1.5)
ARRIVED_M = 0.10
VIOLATION_TOL_M = 0.02  # a violation is a clearance below margin - 2 cm
ORIGIN = np.zeros(2)

# Figure 32 style: sparse static obstacles of radius 0.25 m near the straight path from
# (-3.5, 0) to the origin (the thesis prints no coordinates; this is a layout of that kind).
FIG32 = [Obstacle((-2.7, 0.1)), Obstacle((-1.9, -0.6)), Obstacle((-1.7, 0.75)),
         Obstacle((-1.0, 0.05))]
# Figure 33: the robot starts at (-2.5, 0) inside a U whose bottom lies between it and the
# goal and whose opening faces away from the goal; obstacles 0.5 m apart (merged in
# configuration space, 2 d_safe = 1.24 m).
FIG33 = ([Obstacle((-1.5, y)) for y in (-1.0, -0.5, 0.0, 0.5, 1.0)]
         + [Obstacle((x, s)) for x in (-2.0, -2.5, -3.0) for s in (-1.0, 1.0)])


# ---------------------------------------------------------------------------------------------
# Closed-loop harness


@dataclass(frozen=True)
class Body:
    """The simulated steered body: radius (m), acceleration (m/s²) and speed (m/s) limits."""

    radius_m: float = ROBOT.footprint_radius_m
    a_max: float = 2.2
    v_max: float = 2.5


@dataclass(frozen=True)
class Run:
    positions: np.ndarray  # (N, 2) per navigation tick
    min_clearance: float  # m, body surface to obstacle surface, over the whole run
    final_distance: float  # m to the goal
    final_speed: float  # m/s
    path_length: float  # m
    unreachable: tuple[bool, ...]  # per tick
    max_command_change: float  # largest |u_n - u_{n-1}| (m/s or m/s²), a measure of chatter

    @property
    def arrived(self) -> bool:
        return self.final_distance <= ARRIVED_M


Controller = Callable[[np.ndarray, np.ndarray, np.ndarray, list[ObstacleInput]],
                      tuple[str, np.ndarray, AvoidanceResult]]


def _clip(x: np.ndarray, limit: float) -> np.ndarray:
    n = math.hypot(x[0], x[1])
    return x if n <= limit else x * (limit / n)


def stabilize_velocity(method: ModuleType = avoidance, params: object = PARAMS) -> Controller:
    """(3.12) with θ = ω = 0 (orientation is not considered in 7.2), wrapped, velocity form."""

    def control(p: np.ndarray, v: np.ndarray, g: np.ndarray,
                obs: list[ObstacleInput]) -> tuple[str, np.ndarray, AvoidanceResult]:
        v_d = discrete_stabilization(p, g, 0.0, 0.0, T, STAB)
        res = method.avoid_velocity(p, v_d, obs, params, goal=g, v_world=v, T=T)
        return "velocity", res.command_world, res

    return control


def track_acceleration(method: ModuleType = avoidance, params: object = PARAMS) -> Controller:
    """(3.16) on a still reference at the goal (θ = 0: B = I), wrapped, torque form (5.20)."""

    def control(p: np.ndarray, v: np.ndarray, g: np.ndarray,
                obs: list[ObstacleInput]) -> tuple[str, np.ndarray, AvoidanceResult]:
        a_d = continuous_tracking(p, v, 0.0, 0.0, PointReference(g, ORIGIN, ORIGIN), TRACK)
        res = method.avoid_acceleration(p, v, a_d, obs, params, T, goal=g)
        return "acceleration", res.command_world, res

    return control


def dribble_pd(params: AvoidanceParams, kp: float = 1.0, kd: float = 2.0) -> Controller:
    """A PD object controller (section 4.3.2) steering the ball, wrapped in the torque form."""

    def control(p: np.ndarray, v: np.ndarray, g: np.ndarray,
                obs: list[ObstacleInput]) -> tuple[str, np.ndarray, AvoidanceResult]:
        a_d = -kp * (p - g) - kd * v
        res = avoid_acceleration(p, v, a_d, obs, params, T, goal=g)
        return "acceleration", res.command_world, res

    return control


def closed_loop(
    start: ArrayLike, goal: ArrayLike, obstacles: Sequence[Obstacle],
    controller: Controller, body: Body = Body(), t_max: float = 15.0,
) -> Run:
    """Run the loop; obstacles move at constant velocity from their t = 0 positions.

    Ends at t_max, or once settled at the goal with no moving obstacle able to come near.
    """
    p, v, g = np.array(start, float), np.zeros(2), np.array(goal, float)
    c0 = np.array([o.position for o in obstacles], float).reshape(-1, 2)
    vo = np.array([o.velocity for o in obstacles], float).reshape(-1, 2)
    rad = np.array([o.radius for o in obstacles], float)
    n_obs = len(rad)
    vel = [(float(vo[k, 0]), float(vo[k, 1])) for k in range(n_obs)]
    moving = [k for k in range(n_obs) if vel[k] != (0.0, 0.0)]
    dt = T / SUBSTEPS
    t, max_change = 0.0, 0.0
    positions, path_pts, unreachable = [p.copy()], [p.copy()], []
    u_prev = None
    for n in range(int(round(t_max / T))):
        now = c0 + vo * t
        obs: list[ObstacleInput] = [((now[k, 0], now[k, 1]), vel[k], rad[k])
                                    for k in range(n_obs)]
        kind, u, res = controller(p, v, g, obs)
        unreachable.append(res.unreachable)
        if u_prev is not None:
            max_change = max(max_change, math.hypot(u[0] - u_prev[0], u[1] - u_prev[1]))
        u_prev = u
        for _ in range(SUBSTEPS):
            if kind == "velocity":  # a velocity servo limited in acceleration
                a = _clip((_clip(u, body.v_max) - v) / dt, body.a_max)
            else:
                a = _clip(u, body.a_max)
            v_next = _clip(v + a * dt, body.v_max)
            p = p + 0.5 * (v + v_next) * dt
            v = v_next
            path_pts.append(p)
        t = (n + 1) * T
        positions.append(p.copy())
        if math.hypot(*(p - g)) < 0.5 * ARRIVED_M and math.hypot(*v) < 0.02:
            if not any(_may_come_near(p, now[k] + vo[k] * T, vo[k]) for k in moving):
                break
    pts = np.array(path_pts)
    steps = np.diff(pts, axis=0)
    return Run(np.array(positions), _min_clearance(pts, c0, vo, rad, dt, body.radius_m),
               float(np.hypot(*(p - g))), float(np.hypot(*v)),
               float(np.hypot(steps[:, 0], steps[:, 1]).sum()), tuple(unreachable), max_change)


def _min_clearance(pts: np.ndarray, c0: np.ndarray, vo: np.ndarray, rad: np.ndarray,
                   dt: float, body: float) -> float:
    """Least surface gap over the run; between samples robot and obstacles move linearly."""
    if not len(rad):
        return math.inf
    times = dt * np.arange(len(pts))
    rel = pts[:, None, :] - (c0[None, :, :] + vo[None, :, :] * times[:, None, None])
    q0, d = rel[:-1], rel[1:] - rel[:-1]
    dd = np.einsum("tki,tki->tk", d, d)
    s = np.clip(-np.einsum("tki,tki->tk", q0, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    closest = q0 + s[..., None] * d
    gap = np.hypot(closest[..., 0], closest[..., 1]) - rad[None, :] - body
    return float(gap.min())


def _may_come_near(p: np.ndarray, centre: np.ndarray, velocity: np.ndarray) -> bool:
    """Could this moving obstacle still come within 3 m of p? (ends a settled run early)."""
    rel = p - centre
    return bool(rel @ velocity > 0.0 or np.hypot(*rel) < 3.0)


def _crossing(x_cross: float, speed: float, robot_time_s: float, lead_s: float,
              direction: int = 1, radius: float = 0.25) -> Obstacle:
    """An obstacle moving along ±y that crosses the x axis at x_cross at robot_time + lead."""
    t_c = robot_time_s + lead_s
    return Obstacle((x_cross, -direction * speed * t_c), (0.0, direction * speed), radius)


# ---------------------------------------------------------------------------------------------
# The formulas


def test_safety_condition_and_beta() -> None:
    """(5.1)-(5.2): the ray misses iff |α_obs| >= β = asin(d_safe/d_obs); β = π/2 inside."""
    d, ds = 2.0, 1.0
    b = beta(d, ds)
    assert b == pytest.approx(math.pi / 6)
    assert minimum_distance(d, b) == pytest.approx(ds)
    assert is_safe(d, b + 1e-6, ds) and not is_safe(d, b - 1e-6, ds)
    assert not is_safe(d, -b + 1e-6, ds) and is_safe(d, -b - 1e-6, ds)
    assert is_safe(d, math.pi - 0.1, ds)  # obstacle behind
    assert is_safe(d, 0.0, ds, d_goal=0.9) and not is_safe(d, 0.0, ds, d_goal=1.1)  # beyond goal
    assert beta(0.5, ds) == math.pi / 2  # inside: (5.2)'s second case
    assert is_safe(0.5, math.pi / 2 + 0.01, ds) and not is_safe(0.5, math.pi / 2 - 0.01, ds)
    assert entry_distance(d, 0.0, ds) == pytest.approx(1.0)


@given(alpha=st.floats(-1.5, 1.5), d=st.floats(0.7, 8.0), ds=st.floats(0.3, 0.69))
def test_detours_reach_the_tangents(alpha: float, d: float, ds: float) -> None:
    """(5.3)-(5.6): both detours give |α_obs + γ| = β, the endpoint lies on the disc."""
    b = beta(d, ds)
    for g in detour_angles(alpha, b):
        assert abs(alpha + g) == pytest.approx(b)
        # Velocity at angle 0 in this frame; the obstacle at bearing -α (α = velocity - bearing).
        P = endpoint(d, b, 0.0, g)
        c = d * np.array([math.cos(-alpha), math.sin(-alpha)])
        assert np.hypot(*(P - c)) == pytest.approx(ds, abs=1e-9)  # tangent point
        assert minimum_distance(d, alpha + g) == pytest.approx(ds, abs=1e-9)
    g_min = minimal_detour(alpha, b)
    assert abs(g_min) == pytest.approx(min(abs(x) for x in detour_angles(alpha, b)))
    assert abs(g_min) <= b + abs(alpha) + 1e-12


def test_endpoint_cost_prefers_shorter_and_straighter() -> None:
    """(5.8): values in [0, 1]; at equal lengths the smaller turn wins."""
    c = endpoint_cost(2.0, 2.0, 0.3, 0.5, 0.5)
    assert 0.0 <= c <= 1.0
    assert endpoint_cost(2.0, 2.0, 0.3, 0.5, 0.5) < endpoint_cost(2.0, 2.0, 0.4, 0.5, 0.5)
    assert endpoint_cost(1.5, 2.0, 0.4, 0.5, 0.5) < endpoint_cost(2.0, 2.0, 0.4, 0.5, 0.5)


@settings(max_examples=300)
@given(xi=st.floats(-4.0, 4.0), vox=st.floats(-2.0, 2.0), voy=st.floats(-2.0, 2.0),
       V=st.floats(0.05, 3.0))
def test_proposition_5_2_headings(xi: float, vox: float, voy: float, V: float) -> None:
    """(5.11)-(5.14): every returned α'_R has |v'_R| = V and v'_R - v_O along +e(ξ')."""
    for a in headings_for_relative_angle(xi, (vox, voy), V):
        w = np.array([V * math.cos(a) - vox, V * math.sin(a) - voy])
        if np.hypot(*w) < 1e-6:
            continue
        assert math.remainder(math.atan2(w[1], w[0]) - xi, 2 * math.pi) == pytest.approx(
            0.0, abs=1e-6)


def test_printed_minus_asin_solution_is_not_a_solution() -> None:
    """(5.19)'s ξ' - asin(.) fails (5.15) in general: ξ' = 0, v_O = (0, 1), V = 2."""
    xi, vo, V = 0.0, (0.0, 1.0), 2.0
    a_printed = -math.asin(vo[1] / V) + xi
    assert (V * math.sin(a_printed) - vo[1]) != pytest.approx(0.0)  # relative y != 0
    assert headings_for_relative_angle(xi, vo, V) == pytest.approx((math.pi / 6,))


def test_torque_form_round_trip() -> None:
    """(5.20)-(5.21): the acceleration reaching the predicted velocity is the one given."""
    v, a = np.array([1.0, -0.5]), np.array([0.3, 2.0])
    assert acceleration_for_velocity(predict_velocity(v, a, T), v, T) == pytest.approx(a)


# ---------------------------------------------------------------------------------------------
# Clusters and reachability


def _ring(n: int, radius: float, centre: tuple[float, float] = (0.0, 0.0),
          phase: float = 0.3) -> list[Obstacle]:
    return [Obstacle((centre[0] + radius * math.cos(phase + 2 * math.pi * k / n),
                      centre[1] + radius * math.sin(phase + 2 * math.pi * k / n)))
            for k in range(n)]


def test_clusters_merge_overlapping_safety_regions() -> None:
    """Obstacles closer than the sum of their d_safe form one cluster (5.3)."""
    centres = [(0.0, 0.0), (1.0, 0.0), (3.0, 0.0), (3.0, 1.1)]
    assert obstacle_clusters(centres, [0.6] * 4) == [(0, 1), (2, 3)]
    assert obstacle_clusters(centres, [0.45] * 4) == [(0,), (1,), (2,), (3,)]


def test_cluster_separation_by_winding() -> None:
    """A ring separates its inside from its outside; both points inside are not separated."""
    ring = _ring(6, 1.0)
    centres = [o.position for o in ring]
    radii = [0.62] * 6
    members = list(range(6))
    assert cluster_separates(centres, radii, members, (0.0, 0.0), (-3.0, 0.2))
    assert not cluster_separates(centres, radii, members, (-3.0, 0.2), (4.0, -1.0))
    assert not cluster_separates(centres, radii, members, (0.1, 0.0), (-0.1, 0.05))
    # A gap in the ring: still one cluster (five discs), but no longer a loop.
    open_ring = members[:5]
    assert not cluster_separates(centres, radii, open_ring, (0.0, 0.0), (-3.0, 0.2))


# ---------------------------------------------------------------------------------------------
# One call


def test_no_obstacle_in_the_way_leaves_the_command_alone() -> None:
    p, v_d = np.array([-2.0, 0.0]), np.array([1.5, 0.0])
    off_path = [Obstacle((-1.0, 1.5)), Obstacle((1.2, 0.2))]  # beside, and beyond the goal
    for obs in ([], off_path):
        res = avoid_velocity(p, v_d, obs, PARAMS, goal=ORIGIN)
        assert not res.active and not res.unreachable and res.blocking == ()
        assert res.command_world == pytest.approx(v_d)
    a_d = np.array([0.5, 0.1])
    res = avoid_acceleration(p, np.array([1.0, 0.0]), a_d, off_path, PARAMS, T, goal=ORIGIN)
    assert not res.active and res.command_world == pytest.approx(a_d)


@given(y=st.floats(-0.5, 0.5).filter(lambda y: abs(y) > 1e-9), x=st.floats(-4.0, -1.2))
def test_single_obstacle_minimal_detour(y: float, x: float) -> None:
    """Velocity form: the command is turned by exactly the minimal detour (5.5), speed kept.
    (An obstacle exactly on the path leaves both sides equal: no side is the minimal one.)"""
    p, v_d = np.array([x, 0.0]), np.array([1.5, 0.0])
    obs = [Obstacle((0.0, y))]
    res = avoid_velocity(p, v_d, obs, PARAMS, goal=np.array([1.5, 0.0]))
    d_safe = 0.25 + PARAMS.body_radius_m + PARAMS.safety_margin_m + PARAMS.slack_m
    d = math.hypot(x, y)
    alpha_obs = 0.0 - math.atan2(y, -x)  # velocity angle minus obstacle bearing
    b = beta(d, d_safe)
    assert res.active and res.blocking == (0,)
    assert np.hypot(*res.command_world) == pytest.approx(1.5)  # (5.12)
    heading = math.atan2(res.command_world[1], res.command_world[0])
    assert abs(heading - minimal_detour(alpha_obs, b)) < 1e-6
    # The result satisfies the safety condition (5.1) with d_min = d_safe.
    assert minimum_distance(d, heading - math.atan2(y, -x)) == pytest.approx(d_safe, abs=1e-6)


def test_cost_weighs_path_length_against_turning() -> None:
    """(5.8): the upper endpoint needs more turning (31.6° vs 16.7°) but lies nearer the goal;
    with c1 = c2 = 0.5 it wins (turning alone would pick the lower one)."""
    p, v_d, goal = np.zeros(2), np.array([1.5, 0.0]), np.array([3.0, 2.5])
    res = avoid_velocity(p, v_d, [Obstacle((1.5, 0.2))], PARAMS, goal=goal)
    assert res.diagnostics.side == +1
    c_pos, c_neg = res.diagnostics.costs
    assert c_pos < c_neg
    turning_only = AvoidanceParams.for_robot(ROBOT, c1=0.01)
    assert avoid_velocity(p, v_d, [Obstacle((1.5, 0.2))], turning_only,
                          goal=goal).diagnostics.side == -1


def test_goal_within_the_slack_is_reached() -> None:
    """A goal that keeps the margin but lies inside the planning slack: the slack gives way.
    With a 0.3 m slack and the goal 0.75 m from the centre (margin kept beyond 0.57 m,
    planning disc 0.87 m) the robot would otherwise stop 0.12 m short."""
    wide = AvoidanceParams.for_robot(ROBOT, slack_m=0.3)
    obs = [Obstacle((0.75, 0.0))]
    for controller in (stabilize_velocity(avoidance, wide), track_acceleration(avoidance, wide)):
        run = closed_loop((-3.0, 0.4), ORIGIN, obs, controller)
        assert run.arrived and not any(run.unreachable)
        assert run.min_clearance >= wide.safety_margin_m - 1e-9


def test_shadowed_far_cluster_does_not_block_the_endpoint() -> None:
    """Figure 24: the way to A's endpoint stays free when B, farther along that direction, is
    not connected to A (centres more than 2 d_safe apart); the robot heads for A's tangent."""
    p, v_d, goal = np.zeros(2), np.array([2.0, 0.3]), np.array([6.0, 0.9])
    d_safe = 0.25 + PARAMS.body_radius_m + PARAMS.safety_margin_m + PARAMS.slack_m
    tangent_a = math.atan2(0.0, 1.5) + math.asin(d_safe / 1.5)
    b = 3.5 * np.array([math.cos(tangent_a + 0.03), math.sin(tangent_a + 0.03)])
    assert np.hypot(*(b - [1.5, 0.0])) > 2 * d_safe  # separate clusters
    res = avoid_velocity(p, v_d, [Obstacle((1.5, 0.0)), Obstacle((b[0], b[1]))], PARAMS,
                         goal=goal)
    heading = math.atan2(res.command_world[1], res.command_world[0])
    assert res.diagnostics.edge_obstacle == 0
    assert heading == pytest.approx(tangent_a, abs=1e-6)


def test_moving_obstacle_relative_velocity_is_tangent() -> None:
    """(5.9)-(5.14): the new relative velocity runs along the cone's edge, |v'_R| = |v_R|."""
    p, v_d = np.array([-2.0, 0.0]), np.array([1.5, 0.0])
    o = Obstacle((0.0, -1.0), (0.0, 1.0))  # coming up to cross the path
    res = avoid_velocity(p, v_d, [o], PARAMS, goal=np.array([3.0, 0.0]))
    u = res.command_world
    assert res.active and np.hypot(*u) == pytest.approx(1.5)
    w = u - np.array(o.velocity)
    rel = np.array(o.position) - p
    d_safe = 0.25 + PARAMS.body_radius_m + PARAMS.safety_margin_m + PARAMS.slack_m
    angle = math.atan2(rel[0] * w[1] - rel[1] * w[0], rel @ w)
    assert abs(angle) == pytest.approx(math.asin(d_safe / np.hypot(*rel)), abs=1e-6)


def test_acceleration_form_makes_the_next_velocity_safe() -> None:
    """(5.20)-(5.21): v + a' T passes the obstacle with d_min >= d_safe."""
    p, v = np.array([-2.0, 0.0]), np.array([1.0, 0.0])
    a_d = np.array([1.0, 0.0])
    obs = [Obstacle((0.0, 0.1))]
    res = avoid_acceleration(p, v, a_d, obs, PARAMS, T, goal=np.array([2.0, 0.0]))
    v_next = v + res.command_world * T
    d_safe = 0.25 + PARAMS.body_radius_m + PARAMS.safety_margin_m + PARAMS.slack_m
    rel = np.array(obs[0].position) - p
    alpha = math.atan2(v_next[1], v_next[0]) - math.atan2(rel[1], rel[0])
    assert res.active
    assert minimum_distance(float(np.hypot(*rel)), alpha) >= d_safe - 1e-9
    assert np.hypot(*v_next) == pytest.approx(np.hypot(*(v + a_d * T)))  # (5.12)


def test_no_swing_through_the_cone_at_speed() -> None:
    """Passing just under an obstacle at 2 m/s with the goal beyond it: the thesis' velocity
    form (no v) may pick the upper endpoint; knowing v, the avoider keeps to the lower side or
    slows down first, since swinging over would cut through the obstacle."""
    p, v = np.array([-1.5, 0.0]), np.array([2.0, 0.0])
    obs = [Obstacle((0.0, 0.7))]
    goal = np.array([1.5, 1.5])
    v_d = _clip(discrete_stabilization(p, goal, 0.0, 0.0, T, STAB), 2.5)
    res = avoid_velocity(p, v_d, obs, PARAMS, goal=goal, v_world=v, T=T)
    u = res.command_world
    bearing = math.atan2(0.7, 1.5)
    heading = math.atan2(u[1], u[0])
    assert res.active
    assert heading < bearing or np.hypot(*u) < 0.5 * np.hypot(*v)
    run = closed_loop(p, goal, obs, stabilize_velocity())
    assert run.arrived and run.min_clearance >= PARAMS.safety_margin_m - 1e-9


def test_estimates_and_tuples_are_accepted() -> None:
    p, v_d = np.array([-2.0, 0.0]), np.array([1.5, 0.0])
    as_obstacle = avoid_velocity(p, v_d, [Obstacle((0.0, 0.1))], PARAMS, goal=ORIGIN + 1.0)
    est = ObstacleEstimate(position=(0.0, 0.1), velocity=(0.0, 0.0), radius=0.25)
    as_estimate = avoid_velocity(p, v_d, [est], PARAMS, goal=ORIGIN + 1.0)
    as_tuple = avoid_velocity(p, v_d, [((0.0, 0.1), (0.0, 0.0), 0.25)], PARAMS,
                              goal=ORIGIN + 1.0)
    assert as_estimate.command_world == pytest.approx(as_obstacle.command_world)
    assert as_tuple.command_world == pytest.approx(as_obstacle.command_world)


def test_capture_funnel_is_ahead_of_the_ball_facing_it() -> None:
    d = (1.0, 0.0)  # the ball rolls along +x
    assert in_capture_funnel((0.6, 0.1), d, 0.1, 0.3, 0.5, 0.35)
    assert not in_capture_funnel((0.6, 0.1), d, 0.6, 0.3, 0.5, 0.35)  # not facing it
    assert not in_capture_funnel((0.3, 0.4), d, 0.0, 0.3, 0.5, 0.35)  # beside it
    assert not in_capture_funnel((-0.6, 0.0), d, 0.0, 0.3, 0.5, 0.35)  # behind it


class _State:
    def __init__(self, p, v, theta=0.0) -> None:
        self.p, self.v, self.theta = np.array(p, float), np.array(v, float), theta


def test_ball_avoidance_keeps_off_the_ball_until_capture_is_ready() -> None:
    """Beside a rolling ball, heading into it: the command is turned away; ahead of it in the
    funnel, facing it: the ball is no obstacle and the command passes unchanged."""
    params = AvoidanceParams.for_robot(ROBOT, safety_margin_m=0.05)
    clearance = ROBOT.body_radius_m + ROBOT.ball_radius_m + 0.05
    reach = ROBOT.ball_holding_distance_m + ROBOT.flipper_length_m
    block = BallAvoidance(params, clearance, ROBOT.ball_holding_distance_m, reach)
    ball = _State((0.0, 0.0), (1.0, 0.0))
    beside = _State((0.2, 0.6), (0.0, -1.0), theta=-math.pi / 2)  # closing on it sideways
    a_in = np.array([0.0, -2.0])
    a_out = block(beside, ball, a_in, 0.04, (1.0, 0.0))
    assert not block.ready and a_out[1] > a_in[1] + 0.5
    ahead = _State((0.7, 0.0), (0.5, 0.0), theta=math.pi)  # in front, facing it
    a_out = block(ahead, ball, a_in, 0.04, (1.0, 0.0))
    assert block.ready
    np.testing.assert_allclose(a_out, a_in)
    # Ahead of it but turned away by 1.5 rad: ready far out (it can still turn before contact,
    # 2.2 m at a closing speed of 1 m/s), not 0.7 m out.
    for x, ready in ((2.5, True), (0.7, False)):
        block.ready = False
        block(_State((x, 0.0), (0.0, 0.0), theta=math.pi - 1.5), ball, a_in, 0.04, (1.0, 0.0))
        assert block.ready is ready, x
    # Just outside the flipper tips' reach, turned 0.3 rad away (the ball would hit a tip):
    # not ready; facing it within a few centimetres of its axis: ready.
    for off, ready in ((0.3, False), (0.05, True)):
        block.ready = False
        block(_State((reach + 0.05, 0.0), (0.0, 0.0), theta=math.pi - off), ball, a_in, 0.04,
              (1.0, 0.0))
        assert block.ready is ready, off
    with pytest.raises(ValueError, match="clearance_m"):
        BallAvoidance(params, 0.3, ROBOT.ball_holding_distance_m, reach)


def test_ball_avoidance_steps_in_only_for_a_contact_within_its_horizon() -> None:
    """A robot at 1.5 m/s 1.7 m behind a ball rolling at (0.5, 0.5) m/s: its relative velocity
    points into the ball's cone of (5.9), which bends the command by 8 m/s², but held it keeps
    the clearance for the horizon (0.8 s), so it passes unchanged; 0.3 m nearer, it would not,
    and the command is bent."""
    params = AvoidanceParams.for_robot(ROBOT, safety_margin_m=0.05)
    clearance = ROBOT.body_radius_m + ROBOT.ball_radius_m + 0.05
    reach = ROBOT.ball_holding_distance_m + ROBOT.flipper_length_m
    block = BallAvoidance(params, clearance, ROBOT.ball_holding_distance_m, reach)
    ball = _State((0.0, 0.0), (0.5, 0.5))
    a_in = np.array([1.0, 0.0])
    cone = with_ball_as_obstacle([], ball.p, ball.v, clearance - params.body_radius_m
                                 - params.safety_margin_m, False)
    far = _State((-1.6, 0.6), (1.5, 0.0))
    bent = avoid_acceleration(far.p, far.v, a_in, cone, params, 0.04).command_world
    assert np.hypot(*(bent - a_in)) > 5.0  # the cone alone
    np.testing.assert_allclose(block(far, ball, a_in, 0.04, (0.0, 1.0)), a_in)
    near = _State((-1.3, 0.6), (1.5, 0.0))
    assert np.hypot(*(block(near, ball, a_in, 0.04, (0.0, 1.0)) - a_in)) > 5.0
    with pytest.raises(ValueError, match="horizon_s"):
        BallAvoidance(params, clearance, ROBOT.ball_holding_distance_m, reach, horizon_s=0.0)


def test_dribbling_and_interception_forms() -> None:
    """(5.5): the dribbling body is the disc the robot's body (chassis and flippers) sweeps
    about the ball; the ball is an obstacle until capture is ready."""
    drib = AvoidanceParams.for_dribbling(ROBOT)
    assert drib.body_radius_m == pytest.approx(
        ROBOT.ball_holding_distance_m + ROBOT.body_radius_m)
    assert PARAMS.dribbling(ROBOT).body_radius_m == pytest.approx(drib.body_radius_m)
    ball = ((1.0, 0.0), (-1.0, 0.0), 0.11)
    assert len(with_ball_as_obstacle([], *ball, capture_ready=False)) == 1
    assert with_ball_as_obstacle([], *ball, capture_ready=True) == []
    # Heading for the ball's path: it is avoided until capture is ready.
    p, v = np.array([-1.0, 0.0]), np.array([1.0, 0.0])
    obs = with_ball_as_obstacle([], *ball, capture_ready=False)
    res = avoid_acceleration(p, v, np.array([1.0, 0.0]), obs, PARAMS, T)
    assert res.active and res.blocking == (0,)


# ---------------------------------------------------------------------------------------------
# Closed loops (section 7.2)


@pytest.mark.parametrize("controller", [stabilize_velocity(), track_acceleration()],
                         ids=["velocity(3.12)", "acceleration(3.16)"])
def test_figure_32_sparse_static_obstacles(controller: Controller) -> None:
    run = closed_loop((-3.5, 0.0), ORIGIN, FIG32, controller)
    assert run.arrived, f"stopped {run.final_distance:.2f} m from the goal"
    assert run.min_clearance >= PARAMS.safety_margin_m - 1e-9
    assert not any(run.unreachable)
    straight = closed_loop((-3.5, 0.0), ORIGIN, [], controller)
    assert straight.path_length == pytest.approx(3.5, abs=0.06)  # settles within 5 cm


@pytest.mark.parametrize("controller", [stabilize_velocity(), track_acceleration()],
                         ids=["velocity(3.12)", "acceleration(3.16)"])
def test_figure_33_escapes_the_u(controller: Controller) -> None:
    run = closed_loop((-2.5, 0.0), ORIGIN, FIG33, controller, t_max=25.0)
    assert run.arrived, f"stopped {run.final_distance:.2f} m from the goal"
    assert run.min_clearance >= PARAMS.safety_margin_m - 1e-9
    assert not any(run.unreachable)
    assert run.positions[:, 0].min() < -3.0 - 0.25  # it went out through the opening


@pytest.mark.parametrize("controller", [stabilize_velocity(), track_acceleration()],
                         ids=["velocity(3.12)", "acceleration(3.16)"])
def test_goal_inside_a_cluster_is_unreachable_and_the_robot_stops_short(
    controller: Controller,
) -> None:
    ring = _ring(6, 1.0)  # 1 m apart: merged (2 d_safe = 1.24 m); the goal at its centre
    run = closed_loop((-3.5, 0.3), ORIGIN, ring, controller, t_max=10.0)
    assert all(run.unreachable)
    assert run.final_speed < 0.05 and run.final_distance > 1.0  # stopped outside the ring
    assert run.min_clearance >= PARAMS.safety_margin_m - 1e-9
    # The goal inside one obstacle's safety region: unreachable too.
    run = closed_loop((-3.5, 0.0), ORIGIN, [Obstacle((-0.2, 0.1))], controller, t_max=10.0)
    assert all(run.unreachable) and run.final_speed < 0.05
    assert run.min_clearance >= PARAMS.safety_margin_m - 1e-9
    # And the robot enclosed by the ring, the goal outside.
    run = closed_loop((0.0, 0.0), (-3.5, 0.3), ring, controller, t_max=5.0)
    assert all(run.unreachable)
    assert run.min_clearance >= PARAMS.safety_margin_m - 1e-9


def test_reachable_goal_between_separate_obstacles_is_not_flagged() -> None:
    """The same ring with one obstacle removed has a way in: reachable, and reached."""
    ring = _ring(6, 1.3)[1:]
    run = closed_loop((-3.5, 0.3), ORIGIN, ring, stabilize_velocity(), t_max=20.0)
    assert not any(run.unreachable)
    assert run.arrived and run.min_clearance >= PARAMS.safety_margin_m - 1e-9


@pytest.mark.parametrize("speed", [0.5, 1.0, 2.0])
@pytest.mark.parametrize("name,controller", [("velocity(3.12)", stabilize_velocity()),
                                             ("acceleration(3.16)", track_acceleration())])
def test_moving_obstacles_crossing_the_path(speed: float, name: str,
                                            controller: Controller) -> None:
    """Obstacles crossing at 0.5, 1 and 2 m/s, timed to meet the robot, from both sides."""
    free = closed_loop((-3.5, 0.0), ORIGIN, [], controller)
    worst = math.inf
    for x_cross in (-2.5, -1.75, -1.0):
        robot_time = T * int(np.argmax(free.positions[:, 0] >= x_cross))
        for lead in (-0.3, 0.0, 0.3):
            for direction in (1, -1):
                o = _crossing(x_cross, speed, robot_time, lead, direction)
                run = closed_loop((-3.5, 0.0), ORIGIN, [o], controller, t_max=15.0)
                assert run.arrived, (x_cross, lead, direction, run.final_distance)
                worst = min(worst, run.min_clearance)
    assert worst >= PARAMS.safety_margin_m - 1e-9, worst


def test_dribbling_refuses_a_gap_the_robot_alone_fits_through() -> None:
    """A 1.5 m gap between centres: the robot alone needs 2 d_safe = 1.49 m, the ball with the
    robot turning about it needs 2 (0.25 + R_f + body radius + margin + slack) = 2.09 m."""
    gap = [Obstacle((-1.5, 0.75)), Obstacle((-1.5, -0.75))]
    start, goal = (-3.5, 0.05), ORIGIN
    alone = closed_loop(start, goal, gap, stabilize_velocity())
    assert alone.arrived and alone.min_clearance >= PARAMS.safety_margin_m - 1e-9
    y_alone = np.interp(-1.5, alone.positions[:, 0], alone.positions[:, 1])
    assert abs(y_alone) < 0.75  # through the gap

    drib = AvoidanceParams.for_dribbling(ROBOT, max_accel_m_s2=1.0, max_speed_m_s=1.5)
    ball_body = Body(radius_m=drib.body_radius_m, a_max=1.0, v_max=1.5)
    run = closed_loop(start, goal, gap, dribble_pd(drib), ball_body, t_max=25.0)
    assert run.arrived
    assert run.min_clearance >= drib.safety_margin_m - 1e-9  # the swept disc keeps the margin
    crossing = np.flatnonzero(np.diff(np.sign(run.positions[:, 0] + 1.5)))
    assert len(crossing) >= 1
    assert all(abs(run.positions[i, 1]) > 0.75 for i in crossing)  # around, not through
    # Without the dribbling radius the ball point would have taken the gap.
    thin = replace(drib, body_radius_m=PARAMS.body_radius_m)
    run_thin = closed_loop(start, goal, gap, dribble_pd(thin), Body(a_max=1.0, v_max=1.5),
                           t_max=25.0)
    crossing = np.flatnonzero(np.diff(np.sign(run_thin.positions[:, 0] + 1.5)))
    assert any(abs(run_thin.positions[i, 1]) < 0.75 for i in crossing)


# ---------------------------------------------------------------------------------------------
# Random batch


@dataclass(frozen=True)
class Layout:
    start: np.ndarray
    goal: np.ndarray
    obstacles: tuple[Obstacle, ...]
    reachable: bool  # by a grid flood fill in configuration space (static obstacles)


def _flood_reachable(start: np.ndarray, goal: np.ndarray, static: Sequence[Obstacle],
                     inflate: float, res: float = 0.04) -> bool:
    """Independent oracle: is there a grid path from start to goal clear of every disc?"""
    pts = np.array([start, goal] + [o.position for o in static])
    lo, hi = pts.min(axis=0) - 2.5, pts.max(axis=0) + 2.5
    xs, ys = np.arange(lo[0], hi[0], res), np.arange(lo[1], hi[1], res)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    free = np.ones_like(X, dtype=bool)
    for o in static:
        free &= np.hypot(X - o.position[0], Y - o.position[1]) > o.radius + inflate
    idx = lambda q: (int(round((q[0] - lo[0]) / res)), int(round((q[1] - lo[1]) / res)))
    reach = np.zeros_like(free)
    reach[idx(start)] = True
    while True:
        grown = reach.copy()
        grown[1:] |= reach[:-1]
        grown[:-1] |= reach[1:]
        grown[:, 1:] |= reach[:, :-1]
        grown[:, :-1] |= reach[:, 1:]
        grown &= free
        if (grown == reach).all():
            return bool(reach[idx(goal)])
        reach = grown


def random_layout(rng: np.random.Generator) -> Layout:
    """1-10 obstacles of radius 0.2-0.3 m near a 3-6 m path; 40 % moving at 0.5-2 m/s, each
    timed to cross the path near when the robot gets there. One layout in eight also rings
    the goal with 6-7 obstacles, some with a way in, some without. Start and goal keep clear
    of the planning discs; static pairs whose gap is within 5 cm of passable are redrawn
    (there the answer would hang on the grid of the oracle)."""
    r_plan_extra = PARAMS.body_radius_m + PARAMS.safety_margin_m + PARAMS.slack_m
    while True:
        length, psi = rng.uniform(3.0, 6.0), rng.uniform(-math.pi, math.pi)
        e = np.array([math.cos(psi), math.sin(psi)])
        nrm = np.array([-e[1], e[0]])
        start, goal = np.zeros(2), length * e
        obstacles: list[Obstacle] = []
        if rng.random() < 0.125:
            n_ring, phase = int(rng.integers(6, 8)), rng.uniform(0, 2 * math.pi)
            skip = int(rng.integers(0, n_ring)) if rng.random() < 0.5 else -1
            for k in range(n_ring):
                if k != skip:
                    a = phase + 2 * math.pi * k / n_ring
                    c = goal + 1.05 * np.array([math.cos(a), math.sin(a)])
                    obstacles.append(Obstacle((c[0], c[1]), (0.0, 0.0), 0.25))
        for _ in range(int(rng.integers(1, 11))):
            r = rng.uniform(0.2, 0.3)
            if rng.random() < 0.4:
                speed = rng.uniform(0.5, 2.0)
                s = rng.uniform(0.2, 0.9) * length
                cross = rng.uniform(math.radians(30), math.radians(150)) * rng.choice([-1, 1])
                direction = math.cos(cross) * e + math.sin(cross) * nrm
                t_c = s / 1.8 + rng.uniform(-0.7, 0.7)
                c = s * e - speed * t_c * direction
                if np.hypot(*c) < 1.5 + r_plan_extra + r:
                    continue  # no obstacle starts on top of the robot
                obstacles.append(Obstacle((c[0], c[1]), tuple(speed * direction), r))
            else:
                c = rng.uniform(0.15, 0.9) * length * e + rng.normal(0.0, 0.4) * nrm
                if min(np.hypot(*(c - start)), np.hypot(*(c - goal))) < r + r_plan_extra + 0.05:
                    continue
                obstacles.append(Obstacle((c[0], c[1]), (0.0, 0.0), r))
        static = [o for o in obstacles if o.velocity == (0.0, 0.0)]
        ambiguous = any(
            abs(np.hypot(*(np.subtract(a.position, b.position)))
                - (a.radius + b.radius + 2 * r_plan_extra)) < 0.05
            for i, a in enumerate(static) for b in static[i + 1:])
        if obstacles and not ambiguous:
            reachable = _flood_reachable(start, goal, static, r_plan_extra)
            return Layout(start, goal, tuple(obstacles), reachable)


@pytest.fixture(scope="module")
def random_batch() -> list[tuple[Layout, Run]]:
    rng = np.random.default_rng(20080707)
    out = []
    for _ in range(200):
        layout = random_layout(rng)
        run = closed_loop(layout.start, layout.goal, layout.obstacles, stabilize_velocity(),
                          t_max=20.0)
        out.append((layout, run))
    return out


def test_random_batch(random_batch: list[tuple[Layout, Run]]) -> None:
    reachable = [(lay, run) for lay, run in random_batch if lay.reachable]
    arrived = [(lay, run) for lay, run in reachable if run.arrived]
    clearances = [run.min_clearance for _, run in random_batch]
    rate = len(arrived) / len(reachable)
    ratio = np.median([run.path_length / np.hypot(*(lay.goal - lay.start))
                       for lay, run in arrived])
    n_moving = sum(o.velocity != (0.0, 0.0) for lay, _ in random_batch for o in lay.obstacles)
    print(f"\nrandom batch: {len(random_batch)} layouts ({n_moving} moving obstacles), "
          f"{len(reachable)} reachable, arrival {rate:.1%}, min clearance "
          f"{min(clearances):.3f} m (margin {PARAMS.safety_margin_m} m), median path / "
          f"straight line {ratio:.2f}")
    violations = [c for c in clearances if c < PARAMS.safety_margin_m - VIOLATION_TOL_M]
    assert not violations, violations
    assert rate >= 0.95
    assert len(reachable) >= 100
    # Unreachable goals: reported from the first tick, and the robot stops outside.
    for lay, run in random_batch:
        if not lay.reachable:
            assert all(run.unreachable) and run.final_speed < 0.05


def test_random_batch_reachability_agrees_with_the_oracle(
    random_batch: list[tuple[Layout, Run]],
) -> None:
    """At t = 0 the avoider's unreachable flag matches the flood fill (static obstacles)."""
    for lay, run in random_batch:
        assert run.unreachable[0] == (not lay.reachable)


# ---------------------------------------------------------------------------------------------
# The guard: the robot's own body and limits, short range (dribbling's dodge)


GUARD = AvoidanceParams.for_robot(ROBOT, slack_m=0.0, horizon_s=1.0, lookahead_m=0.6,
                                  static_speed_m_s=0.25)


def _guarded_run(obstacle_v: tuple[float, float], guarded: bool) -> float:
    """A robot creeping along +x at 0.3 m/s (what a dribbler asks for: hold the speed), an
    obstacle of radius 0.3 m coming at it from 1.4 m ahead and 0.3 m aside; min clearance (m)."""
    p, v = np.array([0.0, 0.0]), np.array([0.3, 0.0])
    start = np.array([1.4, 0.3])
    clearance = math.inf
    for k in range(100):
        o = start + np.array(obstacle_v) * k * T
        a = np.zeros(2)
        if guarded:
            a = avoid_acceleration(p, v, a, [Obstacle(tuple(o), obstacle_v, 0.3)], GUARD,
                                   T).command_world
        a = _clip(np.asarray(a), GUARD.max_accel_m_s2)
        for _ in range(SUBSTEPS):
            v = _clip(v + a * T / SUBSTEPS, GUARD.max_speed_m_s)
            p = p + v * T / SUBSTEPS
        clearance = min(clearance, float(np.linalg.norm(p - o)) - 0.3 - ROBOT.body_radius_m)
    return clearance


def test_guard_gets_out_of_the_way_of_an_obstacle_headed_at_the_robot() -> None:
    assert _guarded_run((-1.8, 0.0), guarded=False) < 0.0  # held to its course: a collision
    assert _guarded_run((-1.8, 0.0), guarded=True) >= GUARD.safety_margin_m - VIOLATION_TOL_M


def test_guard_acts_only_on_what_is_close_in_time_or_distance() -> None:
    p, v, a = np.zeros(2), np.array([0.3, 0.0]), np.array([0.1, 0.0])
    for far in ([Obstacle((1.8, 0.1), (0.0, 0.0), 0.3)],    # static, 0.8 m beyond its reach
                [Obstacle((1.0, 6.0), (0.0, -1.0), 0.3)]):  # crossing the path after 6 s
        result = avoid_acceleration(p, v, a, far, GUARD, T)
        assert not result.active and np.array_equal(result.command_world, a)
    for near in ([Obstacle((1.05, 0.1), (0.0, 0.0), 0.3)],   # its margin 0.4 m ahead
                 [Obstacle((1.0, 0.1), (-1.5, 0.0), 0.3)]):  # headed at it
        assert avoid_acceleration(p, v, a, near, GUARD, T).active


def test_clear_orbit_stands_the_robot_off_obstacles_and_goes_round_the_free_side() -> None:
    """A ball at the origin, an obstacle of radius 0.25 m 0.9 m to its east: pushing the ball
    west needs the robot east of it, inside the margin; the nearest push direction that keeps
    it out is taken. With the obstacle 0.9 m south, from heading 0 (robot west of the ball) to
    a push west-north-west (robot east of it) the shorter way passes south, by the obstacle:
    the robot goes round the north instead."""
    params = AvoidanceParams.for_robot(ROBOT)  # margin 0.10, slack 0.05
    r_f = ROBOT.ball_holding_distance_m

    def gaps(headings: np.ndarray, centre: tuple[float, float]) -> np.ndarray:
        poses = -r_f * np.stack([np.cos(headings), np.sin(headings)], axis=-1)
        return np.linalg.norm(poses - centre, axis=-1) - 0.25 - ROBOT.body_radius_m

    east = [Obstacle((0.9, 0.0), (0.0, 0.0), 0.25)]
    theta, _ = clear_orbit(ORIGIN, 0.0, math.pi, r_f, east, params)
    assert gaps(np.array(theta), (0.9, 0.0)) >= params.safety_margin_m + params.slack_m
    assert 0.5 < abs(theta) < math.pi - 0.5  # the nearest: pushing across, not towards it
    assert clear_orbit(ORIGIN, 0.0, 1.0, r_f, [], params) == (1.0, 1.0)
    south = [Obstacle((0.0, -0.9), (0.0, 0.0), 0.25)]
    target, turn = clear_orbit(ORIGIN, 0.0, math.pi - 0.2, r_f, south, params)
    assert target == pytest.approx(math.pi - 0.2)
    assert turn == pytest.approx(-math.pi - 0.2)  # the long way, through the north
    assert np.all(gaps(np.linspace(0.0, turn, 60), (0.0, -0.9)) >= params.safety_margin_m)
    assert np.any(gaps(np.linspace(0.0, math.pi - 0.2, 60), (0.0, -0.9))
                  < params.safety_margin_m)  # the shorter way would not have kept it
