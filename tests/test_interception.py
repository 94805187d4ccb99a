"""Moving-ball interception (section 4.2): ball model, IPNG, conditioning, λ search, switching,
and mode "planned" (time-optimal planning, `primitives.intercept_planning`).

The closed loop runs on a double-integrator chassis: the command (a, α) is saturated in wheel
space with `saturate` at α^a_MAX = 22 rad/s², wheel speeds at ω^a_MAX = 30 rad/s, integrated in
substeps of the navigation period; the ball follows the model of 4.1 (an independent copy here)
and, once it touches the robot's front (distance R_f), is held there (`simulate`).
`simulate_possession` is stricter, for the possession batch: perception-like noise on what the
interceptor sees, obstacles the ball bounces off, a ball that is caught only if it passes the
flipper tips within TIP_SLACK_M of the robot's axis (else it is knocked off a tip) and meets
the front face between the flippers below δ_v (else it bounces off the robot), then is pushed
by the face (it rolls off if the robot backs away), and possession as the product defines it.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from actuators.saturation import saturate
from mermaid_lite.chassis import chassis_of
from mermaid_lite.config import BallConfig, FieldConfig, RobotConfig, TimingConfig
from primitives.avoidance import AvoidanceParams, avoid_acceleration, with_ball_as_obstacle
from primitives.intercept_planning import (
    KeepOut,
    PlanningParams,
    axis_wheel_coefficients,
    bang_bang_1d,
    box_load,
    closing_acceleration,
    closing_speed,
    closing_time,
    contact_speed,
    earliest_rendezvous,
    plan_approach,
    profile_position,
    seat_acceleration,
    turn_time,
)
from primitives.intercept_optimal import RecedingApproach
from primitives.interception import (
    BallModel,
    BallState,
    InterceptionCommand,
    InterceptionMode,
    InterceptionParams,
    Interceptor,
    BearingShaperState,
    RobotState,
    SHAPER_MAX_LAG_RAD,
    ball_acceleration,
    ball_time_to_stop,
    braking_acceleration,
    chassis_acceleration,
    interception_point,
    ipng_acceleration,
    line_of_sight,
    los_conditioning,
    min_intercept_time,
    overshoot_depth,
    overshoot_free_lambda_min,
    Walls,
    ball_heading,
    predict_ball,
    shape_bearing,
    track_interception_point,
)
from primitives.orientation import OrientationReference
from primitives.kinematics import B, B_dot, wrap_angle
from primitives.limits import WheelLimits, admissible_gain
from primitives.tracking import error_response, overshoots

ROBOT = RobotConfig()
LIM = WheelLimits.from_robot(ROBOT)
T = TimingConfig().navigation_period_s  # 0.04 s
R_F = ROBOT.ball_holding_distance_m  # 0.30 m
FLIPPER_HALF_ANGLE = math.asin(ROBOT.flipper_gap_m / 2.0 / R_F)  # ball centre between flippers
DELTA_V = 0.3  # m/s: largest relative speed at contact accepted as a capture
# Section 7.4: a_B = (-0.025, -0.025) m/s² against v_B = (0.7, 0.7) m/s, i.e. C_rr g = 0.0354.
THESIS_BALL = BallModel(c_rr=0.025 * math.sqrt(2.0) / 9.81)
PARAMS = InterceptionParams.from_config(ROBOT, BallConfig(), ball=THESIS_BALL)
THESIS_TIMES = {"ipng": 8.50, "tracking": 9.16}
THESIS_SWITCHES = (1.59, 4.58, 6.87)
U45 = np.array([1.0, 1.0]) / math.sqrt(2.0)


# ------------------------------------------------------------------------------------------
# Closed-loop simulation
# ------------------------------------------------------------------------------------------


@dataclass
class Run:
    modes: list[tuple[InterceptionMode, float]] = field(default_factory=list)
    steps: list[tuple[float, InterceptionCommand, RobotState]] = field(default_factory=list)
    contact: tuple[float, float, float, InterceptionMode] | None = None  # t, |Δv|, bearing, mode
    t_done: float | None = None
    min_gap_before_braking: float = math.inf
    peak_wheel_ratio: float = 0.0  # max |φ̈_i| / α_MAX of the commands as sent

    def first(self, mode: InterceptionMode) -> float | None:
        return next((t for m, t in self.modes if m is mode), None)


def _ball_step(p: np.ndarray, v: np.ndarray, c: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The ball of 4.1 over dt: deceleration c along -v̂ until it stops (independent copy)."""
    speed = math.hypot(*v)
    if speed == 0.0:
        return p, v
    tau = min(dt, speed / c) if c > 0.0 else dt
    u = v / speed
    return p + u * (speed * tau - 0.5 * c * tau * tau), u * (speed - c * tau)


def _wheel_ratio(cmd: InterceptionCommand) -> float:
    """The command's largest wheel acceleration over the limit."""
    wheels = LIM.wheel_accelerations(cmd.a, cmd.alpha)
    return float(np.max(np.abs(wheels))) / LIM.alpha_max_rad_s2


def _applied(cmd: InterceptionCommand) -> tuple[np.ndarray, float]:
    """What the actuator driver applies of the command: saturated, no priority (3.4)."""
    sat = saturate(LIM.linear_wheels(cmd.a), LIM.angular_wheels(cmd.alpha),
                   LIM.alpha_max_rad_s2, "none")
    return sat.k_linear * cmd.a, sat.k_angular * cmd.alpha


def _plant_step(p: np.ndarray, th: float, v: np.ndarray, om: float, a: np.ndarray, al: float,
                dt: float) -> tuple[np.ndarray, float, np.ndarray, float]:
    """The chassis over dt: accelerate (robot frame), scale into the wheel speed limits, move."""
    v, om = v + a * dt, om + al * dt
    spd = saturate(LIM.linear_wheels(v), LIM.angular_wheels(om), LIM.omega_max_rad_s, "none")
    v, om = spd.k_linear * v, spd.k_angular * om
    return p + B(th + 0.5 * om * dt) @ v * dt, th + om * dt, v, om


def simulate(ic: Interceptor, robot0: tuple[float, ...], ball_p: np.ndarray, ball_v: np.ndarray,
             c: float, t_max: float = 15.0, ghost: bool = False, substeps: int = 4,
             stop_at: InterceptionMode = InterceptionMode.DONE, discs=()) -> Run:
    """Closed loop from robot0 = (x, y, θ, v_x, v_y, ω) (world) until `stop_at` or t_max;
    `discs` are handed to the interceptor as static obstacles (nothing here collides)."""
    p = np.array(robot0[:2], dtype=float)
    th = float(robot0[2])
    v = B(th).T @ np.array(robot0[3:5], dtype=float)  # chassis velocity, robot frame
    om = float(robot0[5])
    bp, bv = np.array(ball_p, dtype=float), np.array(ball_v, dtype=float)
    held: np.ndarray | None = None  # ball offset in the robot frame once captured
    run, t, dt = Run(), 0.0, T / substeps
    while t < t_max:
        speed = math.hypot(*bv)
        ba = -c * bv / speed if speed > 0.0 and held is None else np.zeros(2)
        robot = RobotState(p=p, theta=th, v=B(th) @ v, omega=om)
        cmd = ic.step(robot, BallState(p=bp, v=bv, a=ba), T, discs)
        run.steps.append((t, cmd, robot))
        if not run.modes or run.modes[-1][0] is not cmd.mode:
            run.modes.append((cmd.mode, t))
        if cmd.mode is InterceptionMode.DONE and run.t_done is None:
            run.t_done = t
        if cmd.mode is stop_at:
            break
        run.peak_wheel_ratio = max(run.peak_wheel_ratio, _wheel_ratio(cmd))
        a, al = _applied(cmd)
        for _ in range(substeps):
            p, th, v, om = _plant_step(p, th, v, om, a, al, dt)
            t += dt
            if held is not None:
                bp, bv = p + B(th) @ held, B(th) @ v
                continue
            bp, bv = _ball_step(bp, bv, c, dt)
            gap = math.hypot(*(bp - p))
            if cmd.mode is not InterceptionMode.BRAKING:
                run.min_gap_before_braking = min(run.min_gap_before_braking, gap)
            if gap <= R_F and not ghost and run.contact is None:
                rel = math.hypot(*(B(th) @ v - bv))
                bearing = wrap_angle(math.atan2(bp[1] - p[1], bp[0] - p[0]) - th)
                run.contact = (t, rel, bearing, cmd.mode)
                held = B(th).T @ (bp - p)
        t = round(t, 9)
    return run


def table4(mode: str, params: InterceptionParams = PARAMS,
           approach: RecedingApproach | None = None, **kw: object) -> Run:
    """Table 4: robot (-2, -2, 0) at rest; I starts at (-1, -3); v_B = (0.7, 0.7) m/s."""
    ball_p = np.array([-1.0, -3.0]) - params.d_i_m * U45  # ERRATA 8
    ic = Interceptor(params, LIM, mode, approach=approach)  # type: ignore[arg-type]
    return simulate(ic, (-2.0, -2.0, 0.0, 0.0, 0.0, 0.0), ball_p, np.array([0.7, 0.7]),
                    params.ball.deceleration_m_s2, **kw)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def table4_runs() -> dict[str, Run]:
    return {mode: table4(mode) for mode in ("ipng", "tracking")}


# ------------------------------------------------------------------------------------------
# 4.1 Ball model, 4.2.2 interception trajectory
# ------------------------------------------------------------------------------------------


def test_ball_decelerates_at_crr_g_along_its_path_and_stops() -> None:
    model = BallModel(c_rr=0.015)
    c = 0.015 * 9.81
    p0, v0 = np.array([1.0, -2.0]), np.array([0.6, 0.8])  # 1 m/s
    np.testing.assert_allclose(ball_acceleration(v0, model), -c * v0)
    assert ball_time_to_stop(v0, model) == pytest.approx(1.0 / c)
    tau = np.array([0.0, 1.0, 3.0, 1.0 / c, 20.0])
    p, v = predict_ball(p0, v0, tau, model)
    s = np.minimum(tau, 1.0 / c)
    np.testing.assert_allclose(p, p0 + (s - 0.5 * c * s**2)[:, None] * v0)
    np.testing.assert_allclose(v, (1.0 - c * s)[:, None] * v0, atol=1e-12)
    np.testing.assert_allclose(p[-1], p0 + v0 / (2.0 * c))  # stopping distance v²/(2 C_rr g)
    np.testing.assert_array_equal(ball_acceleration([0.0, 0.0], model), [0.0, 0.0])
    p_rest, v_rest = predict_ball(p0, [0.0, 0.0], 5.0, model)
    np.testing.assert_array_equal(p_rest, p0)
    np.testing.assert_array_equal(v_rest, [0.0, 0.0])


WALLS = Walls(10.0, 7.0)  # the default field's: 18 m x 12 m and 1 m of run-off


def test_walls_come_from_the_field_at_the_run_off_edge() -> None:
    assert Walls.from_config(FieldConfig()) == WALLS
    assert Walls.from_config(FieldConfig(walls=False)) is None
    model = BallModel.from_config(BallConfig(), FieldConfig())
    assert model.walls == WALLS and model.radius_m == BallConfig().radius_m
    assert BallModel.from_config(BallConfig()).walls is None
    with pytest.raises(ValueError, match="restitution"):
        BallModel(restitution=1.5)


def test_ball_bounces_off_a_wall_keeping_restitution_across_and_tangential_along() -> None:
    c = 0.015 * 9.81
    walled, open_plane = BallModel(c_rr=0.015, walls=WALLS), BallModel(c_rr=0.015)
    p0, v0 = np.array([8.0, 0.0]), np.array([2.0, 1.0])
    speed = float(np.hypot(*v0))
    s_hit = (WALLS.half_x_m - walled.radius_m - p0[0]) * speed / v0[0]  # along the path
    t_hit = (speed - math.sqrt(speed**2 - 2.0 * c * s_hit)) / c
    tau = np.linspace(0.0, 12.0, 1201)
    p, v = predict_ball(p0, v0, tau, walled)
    p_open, v_open = predict_ball(p0, v0, tau, open_plane)
    before = tau < t_hit
    np.testing.assert_allclose(p[before], p_open[before])
    assert np.all(np.abs(p) <= WALLS.box(walled.radius_m) + 1e-9)
    _, v_in = predict_ball(p0, v0, t_hit, open_plane)
    p_out, v_out = predict_ball(p0, v0, t_hit + 1e-9, walled)
    np.testing.assert_allclose(v_out, [-walled.restitution * v_in[0],
                                       walled.tangential * v_in[1]], atol=1e-6)
    assert p_out[0] == pytest.approx(WALLS.half_x_m - walled.radius_m)
    np.testing.assert_allclose(v[-1], [0.0, 0.0], atol=1e-12)  # then it rolls to rest
    # Into a corner: off both walls, never out of the box.
    p, v = predict_ball([9.5, 6.5], [1.0, 1.2], tau, walled)
    assert np.all(np.abs(p) <= WALLS.box(walled.radius_m) + 1e-9)
    moving = np.hypot(*v.T) > 0.05
    assert np.all(v[moving][-1] < 0.0)  # coming back out in both axes


def test_goal_nets_come_from_the_field_and_the_ball_bounces_off_them() -> None:
    field = FieldConfig()
    model = BallModel.from_config(BallConfig(), field)
    assert len(model.nets) == 6 and BallModel.from_config(BallConfig()).nets == ()
    back = field.length_m / 2.0 + field.goal_depth_m
    # Into the goal mouth: off the back net, and out again slowly.
    tau = np.linspace(0.0, 6.0, 601)
    p, v = predict_ball([7.0, 0.5], [3.0, 0.0], tau, model)
    assert back - model.radius_m - 0.03 < p[:, 0].max() <= back - model.radius_m + 1e-9
    assert v[-1, 0] == 0.0 and p[-1, 0] < back - 0.5
    k = int(np.argmax(p[:, 0]))
    assert v[k + 1, 0] < 0.0 and abs(v[k + 1, 0]) < model.restitution * 3.0
    # Down onto a side net from outside the goal: off its face, never through it.
    p, v = predict_ball([9.3, 3.0], [0.0, -2.0], tau, model)
    lowest = field.goal_width_m / 2.0 + model.radius_m
    assert lowest - 1e-9 <= p[:, 1].min() < lowest + 0.02
    # Past the goal's corner post (the net's end) without touching: a straight roll.
    np.testing.assert_allclose(predict_ball([9.8, 1.5], [-1.0, 0.0], 1.0, model)[0][1], 1.5)


def test_ball_bounces_off_a_static_disc_and_passes_one_it_misses() -> None:
    model = BallModel(c_rr=0.015)
    centre, radius = np.array([1.5, 0.1]), 0.25
    R = radius + model.radius_m
    tau = np.linspace(0.0, 10.0, 2001)
    p, v = predict_ball([0.0, 0.0], [1.0, 0.0], tau, model, [(centre, radius)])
    gaps = np.hypot(*(p - centre).T)
    assert np.all(gaps >= R - 1e-9)
    c = model.deceleration_m_s2
    s_hit = 1.5 - math.sqrt(R**2 - 0.1**2)  # along x, to the first touch
    t_hit = (1.0 - math.sqrt(1.0 - 2.0 * c * s_hit)) / c
    p_in, v_in = predict_ball([0.0, 0.0], [1.0, 0.0], t_hit, model)
    normal = (p_in - centre) / R
    _, v_out = predict_ball([0.0, 0.0], [1.0, 0.0], t_hit + 1e-9, model, [(centre, radius)])
    across = (v_in @ normal) * normal
    np.testing.assert_allclose(v_out, model.tangential * (v_in - across)
                               - model.restitution * across, atol=1e-6)
    h = ball_heading([0.0, 0.0], [1.0, 0.0], [0.0, tau[-1]], model, [(centre, radius)])
    np.testing.assert_allclose(h[1], v_out / np.hypot(*v_out), atol=1e-6)
    missed, _ = predict_ball([0.0, 0.0], [1.0, 0.0], tau, model, [(centre + [0, 0.4], radius)])
    np.testing.assert_allclose(missed, predict_ball([0.0, 0.0], [1.0, 0.0], tau, model)[0])


def test_a_ball_at_rest_with_no_free_side_is_met_from_the_one_that_intrudes_least() -> None:
    """Batch run 89: a ball at rest 3 cm from an obstacle. Even the side opposite the obstacle
    has its contact pose a few millimetres inside the obstacle's margin; the robot, south of
    the ball, closed from where it was and was held off the ball by the obstacle avoider. The
    side is now the one that goes least far in."""
    ic = Interceptor(PARAMS_PRODUCT, LIM, mode="planned")
    centre, radius = np.array([-0.39, 0.0]), 0.25
    ic._discs = ((centre, radius),)
    keep_out = ic._keep_out()
    u = np.array([R_F, *PARAMS_PRODUCT.planning.line_targets_m])

    def intrusion(e: np.ndarray) -> float:
        return float(np.max(keep_out.excess(u[:, None] * e)))

    south = np.array([0.0, -1.0])
    assert intrusion(np.array([1.0, 0.0])) > 0.0  # none is free
    side = ic._free_side(np.zeros(2), south)
    assert side[0] > math.cos(math.pi / 12) - 1e-9 and intrusion(side) < intrusion(south)


def test_a_robot_inside_the_goal_leaves_through_the_mouth_for_a_ball_outside() -> None:
    """Batch run 6: the robot followed the ball into the blue goal, the ball rolled out past the
    side net. Every plan to it from inside crosses that net; the robot leaves through the mouth
    instead (nothing here stops it going through the net), then closes on the ball."""
    field = FieldConfig()
    params = InterceptionParams.from_config(ROBOT, BallConfig(), field)
    goal = next(g for g in params.goals if g.x_line_m < 0.0)
    assert goal.contains([-9.41, 0.78]) and not goal.contains([-8.5, 1.94])
    run = simulate(Interceptor(params, LIM, mode="planned"), (-9.41, 0.78, -1.08, 0, 0, 0),
                   np.array([-8.5, 1.94]), np.array([0.14, 0.53]),
                   params.ball.deceleration_m_s2, t_max=10.0)
    inside = [r.p for _, _, r in run.steps if goal.contains(r.p)]
    assert inside and max(p[1] for p in inside) <= 0.78 + 1e-3  # not towards the side net
    assert len(inside) < len(run.steps) and run.contact is not None


def test_keep_out_measures_how_far_a_place_is_beyond_the_walls_in_a_disc_or_at_a_net() -> None:
    net = (np.array([9.0, 1.0]), np.array([9.6, 1.0]), 0.35)
    keep_out = KeepOut(np.array([9.75, 6.75]), ((np.array([1.0, 0.0]), 0.6),), (net,))
    where = np.array([[0.0, 0.0], [9.8, 0.0], [1.2, 0.0], [0.0, -7.0], [9.3, 0.8], [8.8, 1.0],
                      [9.3, 0.5]])
    np.testing.assert_allclose(keep_out.excess(where), [0.0, 0.05, 0.4, 0.25, 0.15, 0.15, 0.0],
                               atol=1e-12)
    assert KeepOut().excess(where).tolist() == [0.0] * 7


def test_a_ball_at_rest_against_an_obstacle_is_met_from_a_free_side() -> None:
    """The ball lies 0.14 m from an obstacle between it and the robot: the robot meets it
    from a side where its body keeps the margin (the obstacle grown to 0.6 m), not through
    it (nothing here stops the robot from driving through)."""
    centre, radius = np.array([0.5, 0.0]), 0.25
    params = PARAMS_PRODUCT
    run = simulate(Interceptor(params, LIM, mode="planned"), (2.0, 0.3, math.pi, 0, 0, 0),
                   np.zeros(2), np.zeros(2), params.ball.deceleration_m_s2, t_max=10.0,
                   discs=[(centre, radius)])
    assert run.contact is not None and run.t_done is not None
    t_contact = run.contact[0]
    robot = next(r for t, _, r in run.steps if t >= t_contact - 1e-9)
    grown = radius + ROBOT.body_radius_m + params.planning.obstacle_margin_m
    assert float(np.hypot(*(robot.p - centre))) >= grown - 0.05


def _wall_plan(p_b: list[float], v_b: list[float], model: BallModel, walls: bool):
    """plan_approach from (0, -4) at rest, facing the wall, for a ball heading south; with
    `walls`, the field's bounds and the ball's heading along its bouncing path."""
    pl = PlanningParams()
    cap_a = LIM.r_m * LIM.alpha_max_rad_s2 * (pl.accel_margin - pl.angular_reserve)
    cap_v = LIM.r_m * LIM.omega_max_rad_s * pl.speed_margin

    def path(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return predict_ball(p_b, v_b, tau, model)

    def heading(tau: np.ndarray) -> np.ndarray:
        return ball_heading(p_b, v_b, tau, model)

    plan = plan_approach([0.0, -4.0], [0.0, 0.0], np.array([-math.pi / 2, math.pi / 2]), path,
                         np.array([0.0, -1.0]), LIM, cap_a, cap_v, R_F, 0.2, T, pl,
                         keep_out=KeepOut(WALLS.box(ROBOT.body_radius_m)) if walls else None,
                         ball_heading=heading if walls else None)
    return plan, path(np.array([plan.t_meet]))[0][0]


def test_planned_approach_meets_a_ball_after_its_wall_bounce_not_beyond_the_wall() -> None:
    """A ball rolling at 2 m/s at the wall 0.9 m away, the robot 2 m behind it: every meeting
    ahead of it before the bounce is beyond the robot's reach, the one after it (the targets
    turned with the ball's path) comes within 2 s; on an open plane the plan goes round the
    ball and meets it 13 m down the field, through the wall."""
    t_bounce = (WALLS.half_y_m - 0.11 - 6.0) / 2.0  # about; C_rr g t is 1 % of the speed
    walled, ball_at = _wall_plan([0.0, -6.0], [0.0, -2.0], BallModel(walls=WALLS), True)
    assert walled.found and walled.target.startswith("path")
    assert t_bounce < walled.t_meet < 2.0
    assert abs(ball_at[1]) <= WALLS.half_y_m - 0.11
    np.testing.assert_allclose(walled.side, [0.0, 1.0], atol=1e-6)  # met from the north then
    beyond, ball_there = _wall_plan([0.0, -6.0], [0.0, -2.0], BallModel(), False)
    assert beyond.t_total > walled.t_total + 2.0 and ball_there[1] < -WALLS.half_y_m


def test_planned_approach_leaves_room_before_the_wall() -> None:
    """A ball rolling south at 1 m/s, 2.4 m from the wall, the robot beside its path near the
    wall: the soonest meeting ahead of it has the robot 0.7 m from the wall with the ball at
    0.8 m/s, where robot and ball cannot stop (0.5 m at K beyond the last 0.45 m of closing),
    so given that run for the hold the plan meets the ball after its bounce instead."""
    pl = PlanningParams()
    cap_a = LIM.r_m * LIM.alpha_max_rad_s2 * (pl.accel_margin - pl.angular_reserve)
    cap_v = LIM.r_m * LIM.omega_max_rad_s * pl.speed_margin
    model = BallModel(walls=WALLS)
    p_b, v_b = [0.0, -4.5], [0.0, -1.0]
    K = PARAMS_PRODUCT.braking_decel
    plans = {}
    for room in (False, True):
        plan = plan_approach([1.0, -6.0], [0.0, 0.0], np.array([math.pi / 2, math.pi / 2]),
                             lambda tau: predict_ball(p_b, v_b, tau, model), np.array([0.0, -1.0]),
                             LIM, cap_a, cap_v, R_F, 0.2, T, pl,
                             keep_out=KeepOut(WALLS.box(ROBOT.body_radius_m)),
                             ball_heading=lambda tau: ball_heading(p_b, v_b, tau, model),
                             hold_run=(lambda s: s * s / (2.0 * K)) if room else None)
        assert plan.found and plan.target.startswith("path")
        plans[room] = (plan, *(x[0] for x in predict_ball(p_b, v_b, np.array([plan.t_meet]),
                                                          model)))
    (hurried, at, v_at), (roomy, _, v_later) = plans[False], plans[True]
    assert v_at[1] < -0.5  # met still rolling at the wall ...
    stop_y = at[1] - 0.45 - v_at[1] ** 2 / (2.0 * K)  # ... and the robot, ahead, stops beyond
    assert stop_y < -(WALLS.half_y_m - ROBOT.body_radius_m)
    assert v_later[1] > 0.0 and roomy.t_meet > hurried.t_meet  # after the bounce


def test_the_robot_turns_to_face_a_ball_met_after_its_bounce_from_where_it_comes_back() -> None:
    """The ball of the wall-bounce test, met after its bounce: from the north, so the robot,
    facing it from the north already, is to keep facing south, not turn to face the ball's
    roll before the bounce (north) as a meeting ahead of it would need."""
    params = InterceptionParams.from_config(ROBOT, BallConfig(), FieldConfig())
    ic = Interceptor(params, LIM, mode="planned")
    robot = RobotState(p=[0.0, -4.0], theta=-math.pi / 2, v=[0.0, 0.0], omega=0.0)
    ball = BallState(p=[0.0, -6.0], v=[0.0, -2.0], a=[0.0, params.ball.deceleration_m_s2])
    for _ in range(3):
        cmd = ic.step(robot, ball, T)
    assert cmd.mode is InterceptionMode.PLANNED and cmd.diagnostics.facing is not None
    assert abs(wrap_angle(cmd.diagnostics.facing + math.pi / 2)) <= math.pi / 4 + 1e-6
    dg = cmd.diagnostics  # contact after the meeting: the closing (and turn) come on top
    assert dg.t_meet is not None and dg.t_contact is not None and dg.t_contact > dg.t_meet


def test_an_oblique_meeting_leaves_room_beside_the_ball_before_an_obstacle() -> None:
    """Table 4 with the obstacle, met from 45° beside the ball's path: the soonest meeting on
    that side before the bounce has robot and ball run on together into the obstacle (the
    robot, off the ball's path, is clear of it only where the target is, 0.65 m out from the
    ball), so no meeting on the path before the bounce is planned."""
    p_b, v_b = np.array([-1.2475, -3.2475]), np.array([0.7, 0.7])
    disc = (np.array([1.0, -1.0]), 0.25)
    model = BallModel(c_rr=0.0036)
    t_bounce = (math.hypot(*(disc[0] - p_b)) - 0.25 - 0.11) / math.hypot(*v_b)  # about
    pl = PlanningParams()
    cap_a = LIM.r_m * LIM.alpha_max_rad_s2 * (pl.accel_margin - pl.angular_reserve)
    cap_v = LIM.r_m * LIM.omega_max_rad_s * pl.speed_margin
    grow = ROBOT.body_radius_m + pl.obstacle_margin_m
    c = model.deceleration_m_s2

    def room(speed: np.ndarray) -> np.ndarray:
        t = np.minimum(pl.hold_gentle_s, speed / (c + pl.hold_extra_decel_m_s2))
        return speed * t - 0.5 * (c + pl.hold_extra_decel_m_s2) * t * t

    d = B(math.pi / 4) @ (v_b / math.hypot(*v_b))
    plan = plan_approach([-2.0, -2.0], [0.0, 0.0], np.array([0.0, -math.pi / 2]),
                         lambda tau: predict_ball(p_b, v_b, tau, model, (disc,)), d, LIM, cap_a,
                         cap_v, R_F, 0.2, T, pl,
                         keep_out=KeepOut(None, ((disc[0], disc[1] + grow),)),
                         ball_heading=lambda tau: ball_heading(p_b, v_b, tau, model, (disc,)),
                         hold_run=room)
    assert plan.found
    assert not (plan.target.startswith("path") and plan.t_meet < t_bounce), plan.target


def test_a_ball_come_to_rest_at_the_wall_is_met_from_the_field_side() -> None:
    """Slow into the wall, the ball stops against it: the targets ahead of its first roll are
    beyond the wall, those of its last (the bounce back) are on the field."""
    model = BallModel(walls=WALLS)
    plan, ball_at = _wall_plan([1.0, -6.6], [0.0, -0.4], model, True)
    assert plan.found and plan.target.startswith("path") and plan.t_meet < 2.5
    assert ball_at[1] == pytest.approx(-(WALLS.half_y_m - 0.11), abs=0.02)
    np.testing.assert_allclose(ball_heading([1.0, -6.6], [0.0, -0.4], [0.0, 3.0], model),
                               [[0.0, -1.0], [0.0, 1.0]])


def test_interception_point_is_d_i_ahead_or_on_the_robot_side_at_rest() -> None:
    ip = interception_point([1.0, 1.0], [0.0, -0.5], [0.0, 0.1], 0.35, [5.0, 5.0], 0.05)
    np.testing.assert_allclose(ip.p_i, [1.0, 0.65])  # (4.4)
    np.testing.assert_allclose(ip.v_i, [0.0, -0.5])  # (4.5)
    np.testing.assert_allclose(ip.a_i, [0.0, 0.1])  # (4.6)
    assert not ip.ball_at_rest
    rest = interception_point([1.0, 1.0], [0.01, 0.0], [0.0, 0.0], 0.35, [1.0, 3.0], 0.05)
    assert rest.ball_at_rest
    np.testing.assert_allclose(rest.p_i, [1.0, 1.35])  # towards the robot


def test_parameters_follow_errata_8_and_n_above_2() -> None:
    with pytest.raises(ValueError, match="exceed R_f"):
        InterceptionParams(d_i_m=0.30, holding_distance_m=0.30)
    with pytest.raises(ValueError, match="N must be > 2"):
        InterceptionParams(navigation_constant=2.0)
    assert PARAMS.holding_distance_m == R_F and PARAMS.d_i_m > R_F
    # K meets the ball at v_c from I: √(2 (K - C_rr g)(d_i - R_f)) = contact_speed_m_s.
    gap = PARAMS.d_i_m - R_F
    v_c = math.sqrt(2.0 * (PARAMS.braking_decel - THESIS_BALL.deceleration_m_s2) * gap)
    assert v_c == pytest.approx(PARAMS.contact_speed_m_s)


# ------------------------------------------------------------------------------------------
# 4.2.4 IPNG
# ------------------------------------------------------------------------------------------


@given(st.tuples(*[st.floats(-3.0, 3.0)] * 8), st.floats(2.5, 5.0))
def test_ipng_is_n_rdot_cross_los_rate_orthogonal_to_the_relative_velocity(xs, N) -> None:
    pr, vr, pt, vt = (np.array(xs[i:i + 2]) for i in range(0, 8, 2))
    d = pt - pr
    if np.hypot(*d) < 0.1:
        return
    los = line_of_sight(pr, vr, pt, vt)
    r_dot_vec = vt - vr
    # (4.14)-(4.15) against the direct kinematics of r = p_t - p_r.
    assert los.range_rate == pytest.approx(d @ r_dot_vec / np.hypot(*d), abs=1e-9)
    cross = d[0] * r_dot_vec[1] - d[1] * r_dot_vec[0]
    assert los.los_rate == pytest.approx(cross / (d @ d), abs=1e-9)
    a = ipng_acceleration(los, N)
    expected = N * np.cross(np.append(r_dot_vec, 0.0), [0.0, 0.0, los.los_rate])[:2]  # (4.11)
    np.testing.assert_allclose(a, expected, atol=1e-9)
    assert abs(a @ r_dot_vec) <= 1e-9 * (1.0 + np.hypot(*a) * np.hypot(*r_dot_vec))


@pytest.mark.parametrize("N", [3.0, 4.0])
def test_ipng_nulls_the_los_rate_and_closes_in_on_a_constant_velocity_target(N) -> None:
    """Classic PN: θ̇_LOS = θ̇_0 (r/r_0)^(N-2) -> 0, r decreasing, |ṙ| kept (IPNG, no limits)."""
    pr, vr = np.array([0.0, 0.0]), np.array([1.5, 0.0])
    pt, vt = np.array([4.0, 3.0]), np.array([0.7, 0.7])
    dt = 1e-3
    los0 = line_of_sight(pr, vr, pt, vt)
    rel_speed0 = np.hypot(*(vt - vr))
    ranges, rates = [los0.range_m], [los0.los_rate]
    while ranges[-1] > 0.2 and len(ranges) < 20000:
        a = ipng_acceleration(line_of_sight(pr, vr, pt, vt), N)
        a_mid = ipng_acceleration(line_of_sight(pr + 0.5 * dt * vr, vr + 0.5 * dt * a,
                                                pt + 0.5 * dt * vt, vt), N)  # midpoint rule
        pr, vr, pt = pr + dt * (vr + 0.5 * dt * a), vr + dt * a_mid, pt + dt * vt
        los = line_of_sight(pr, vr, pt, vt)
        ranges.append(los.range_m)
        rates.append(los.los_rate)
    r, w = np.array(ranges), np.array(rates)
    assert r[-1] <= 0.2 and np.all(np.diff(r) < 0.0)  # intercepts, range always decreasing
    assert abs(w[-1]) < 0.1 * abs(w[0])  # LOS rate nulled
    np.testing.assert_allclose(w / w[0], (r / r[0]) ** (N - 2.0), atol=2e-3)
    assert np.hypot(*(vt - vr)) == pytest.approx(rel_speed0, rel=1e-3)  # a ⟂ ṙ


# ------------------------------------------------------------------------------------------
# 4.2.5 Signal conditioning
# ------------------------------------------------------------------------------------------

angles = st.floats(-math.pi, math.pi)


@settings(max_examples=300)
@given(angles, angles, *[st.floats(-x, x, allow_subnormal=False) for x in (4.0, 4.0, 6.0)],
       st.floats(0.0, 1.0))
def test_conditioning_fills_the_wheel_budget_without_exceeding_it(th_r, th_los, ax, ay, alpha,
                                                                  use) -> None:
    base = LIM.wheel_accelerations([ax, ay], alpha)
    peak = float(np.max(np.abs(base)))
    if peak > 1e-6:  # scale the base to use a share of the budget, from none to all
        base = base * (use * LIM.alpha_max_rad_s2 / peak)
    a_b = los_conditioning(base, th_r, th_los, LIM)
    unit = LIM.direction_wheels(th_r, (math.cos(th_los), math.sin(th_los)))
    out = base + a_b * unit  # (4.19)
    assert a_b >= 0.0
    assert float(np.max(np.abs(out))) <= LIM.alpha_max_rad_s2 * (1.0 + 1e-9)
    assert float(np.max(np.abs(out))) >= LIM.alpha_max_rad_s2 * (1.0 - 1e-9)  # the largest a_b


@given(st.lists(st.floats(-60.0, 60.0), min_size=3, max_size=3), angles, angles)
def test_conditioning_is_never_negative_and_never_worsens_a_wheel(base, th_r, th_los) -> None:
    base = np.array(base)
    a_b = los_conditioning(base, th_r, th_los, LIM)
    unit = LIM.direction_wheels(th_r, (math.cos(th_los), math.sin(th_los)))
    lim = LIM.alpha_max_rad_s2
    assert a_b >= 0.0
    assert np.all(np.abs(base + a_b * unit) <= np.maximum(np.abs(base), lim) * (1.0 + 1e-9))


def test_errata_4_the_negative_bound_binds_wheels_driven_negative() -> None:
    # Printed (4.20) gives (22 - (-20))/(-1) = -42 for the first wheel; ERRATA 4: (-22 + 20)/(-1).
    assert admissible_gain([-20.0, 0.0, 0.0], [-1.0, 0.5, 0.5], 22.0) == pytest.approx(2.0)
    assert admissible_gain([-23.0, 0.0, 0.0], [-1.0, 0.5, 0.5], 22.0) == 0.0  # never negative


def test_conditioning_also_keeps_the_next_wheel_speeds_within_omega_max() -> None:
    base = np.zeros(3)
    speeds = np.array([29.5, -10.0, -10.0])
    unit = LIM.direction_wheels(0.0, (0.0, -1.0))  # wheel 1 ([0, -1, L] row) speeds up
    a_b = los_conditioning(base, 0.0, -math.pi / 2, LIM, speeds, T)
    assert np.max(np.abs(speeds + T * a_b * unit)) == pytest.approx(LIM.omega_max_rad_s)
    assert a_b < los_conditioning(base, 0.0, -math.pi / 2, LIM)


# ------------------------------------------------------------------------------------------
# 4.2.6 λ search
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("e0,e_dot0,lam", [(1.0, -2.0, 0.8), (-0.5, 1.5, 1.0), (0.2, -3.0, 2.0),
                                           (1.0, -1.2, 1.0), (-2.0, 0.5, 0.1)])
def test_overshoot_depth_is_the_crossing_of_the_response(e0, e_dot0, lam) -> None:
    t = np.linspace(0.0, 40.0 / lam, 40001)
    e = np.array([error_response(e0, e_dot0, lam, lam, ti) for ti in t])
    expected = max(0.0, float(np.max(-np.sign(e0) * e)))
    assert overshoot_depth(e0, e_dot0, lam)[0] == pytest.approx(expected, abs=1e-6)
    assert (expected > 0.0) == bool(overshoots(e0, e_dot0, lam))


@pytest.mark.parametrize("tol", [0.0, 0.005, 0.02])
def test_lambda_min_keeps_each_crossing_within_the_tolerance(tol) -> None:
    e, e_dot = np.array([0.8, -0.3, 0.05]), np.array([-1.5, 0.9, -0.4])
    lam = overshoot_free_lambda_min(e, e_dot, tol)
    assert np.all(overshoot_depth(e, e_dot, lam) <= tol + 1e-9)
    assert np.any(overshoot_depth(e, e_dot, 0.99 * lam) > tol)
    if tol == 0.0:
        assert lam == pytest.approx(np.max(-e_dot / e))  # (3.29)-(3.30) as corrected


LAMBDA_MAX = PARAMS.lambda_max(T)  # 1/(10 T) = 2.5 rad/s


def _lambda_grid() -> list[tuple]:
    es = [(-1.0, 1.0), (0.3, -0.2), (0.05, 0.8), (1.5, 1.0), (-0.4, -0.1)]
    e_dots = [(0.0, 0.0), (-0.8, 0.3), (0.5, 0.5), (-1.5, -1.2), (1.2, 0.2)]
    return list(itertools.product(es, e_dots, [0.0, 1.0], [0.0, 1.5], [0.0, 2.0]))


def test_lambda_search_is_within_limits_and_overshoot_free_whenever_possible() -> None:
    counts = {"desired": 0, "moved": 0, "impossible": 0}
    for e, e_dot, theta, omega, alpha in _lambda_grid():
        p_i, v_i, a_i = np.array([1.0, 2.0]), np.array([0.7, 0.7]), np.array([-0.025, -0.025])
        robot = RobotState(p=p_i + e, theta=theta, v=v_i + np.array(e_dot), omega=omega)
        ip = interception_point(p_i - 0.35 * U45, v_i, a_i, 0.35, robot.p, 0.05)
        ch = track_interception_point(robot, ip, alpha, LIM, 1.5, LAMBDA_MAX, 0.0)

        def law(lam: float) -> np.ndarray:  # (4.21)
            rhs = (-B_dot(theta, omega) @ (B(theta).T @ robot.v) + a_i
                   - 2.0 * lam * np.array(e_dot) - lam**2 * np.array(e))
            return B(theta).T @ rhs

        assert LIM.fits(ch.a, alpha)  # always sent within the limits
        if ch.feasible:
            assert 0.0 < ch.lam <= LAMBDA_MAX
            np.testing.assert_allclose(ch.a, law(ch.lam), atol=1e-9)
            assert not np.any(overshoots(e, e_dot, ch.lam))
            counts["desired" if ch.lam == 1.5 else "moved"] += 1
            if LIM.fits(law(1.5), alpha) and not np.any(overshoots(e, e_dot, 1.5)):
                assert ch.lam == 1.5
        else:  # nothing on a fine grid of [λ_min, λ_max] is admissible either
            counts["impossible"] += 1
            lo = ch.lambda_min
            assert lo == pytest.approx(overshoot_free_lambda_min(e, e_dot))
            assert lo > LAMBDA_MAX or ch.overshoot_free
            for lam in np.linspace(lo, LAMBDA_MAX, 2001)[1:] if lo < LAMBDA_MAX else []:
                assert not LIM.fits(law(lam), alpha, rel_slack=-1e-6)
    assert all(n > 10 for n in counts.values()), counts  # every branch exercised


# ------------------------------------------------------------------------------------------
# 4.2.7 Braking
# ------------------------------------------------------------------------------------------


def test_braking_is_k_against_the_world_velocity_within_limits() -> None:
    robot = RobotState(p=[0.0, 0.0], theta=0.7, v=[1.0, -0.5], omega=0.8)
    a = braking_acceleration(robot, 1.0, 0.5, LIM, T)
    a_world = B(0.7) @ a + B_dot(0.7, 0.8) @ robot.v_robot  # (3.15)
    np.testing.assert_allclose(a_world, -0.5 * robot.v / np.hypot(*robot.v), atol=1e-12)
    assert LIM.fits(a, 1.0)
    slow = RobotState(p=[0.0, 0.0], theta=0.7, v=[0.01, 0.0], omega=0.0)
    np.testing.assert_allclose(B(0.7) @ braking_acceleration(slow, 0.0, 0.5, LIM, T),
                               [-0.01 / T, 0.0], atol=1e-12)


def test_braking_stops_on_a_straight_line_in_v_over_k() -> None:
    prm = dataclasses.replace(PARAMS, braking_decel_m_s2=0.6)
    ic = Interceptor(prm, LIM)
    ic._mode = InterceptionMode.BRAKING  # scripted: start in braking
    v0 = np.array([0.9, -0.6])
    run = simulate(ic, (0.0, 0.0, 0.3, *v0, 0.4), np.array([-3.0, 5.0]), np.zeros(2), 0.0,
                   t_max=5.0, ghost=True)
    assert [m for m, _ in run.modes] == [InterceptionMode.BRAKING, InterceptionMode.DONE]
    assert np.hypot(*v0) / 0.6 <= run.t_done <= np.hypot(*v0) / 0.6 + 4 * T  # + last steps
    u = v0 / np.hypot(*v0)
    track = np.array([r.p for _, _, r in run.steps])
    # (4.23) opposes the current velocity; holding the robot-frame command over T while turning
    # (ω up to 1.7 rad/s here, facing the ball) bends the path by a centimetre at most.
    assert np.max(np.abs(track @ np.array([-u[1], u[0]]))) < 0.015
    speeds = np.array([np.hypot(*r.v) for _, _, r in run.steps])
    assert np.all(np.diff(speeds) <= 1e-12) and speeds[-1] <= prm.stop_speed_m_s
    assert run.peak_wheel_ratio <= 1.0 + 1e-9


# ------------------------------------------------------------------------------------------
# Section 7.4, Table 4: the whole interception
# ------------------------------------------------------------------------------------------


def test_table4_interception_succeeds_faster_than_the_thesis(table4_runs, capsys) -> None:
    with capsys.disabled():
        print()
        for mode, run in table4_runs.items():
            c = run.contact
            print(f"Table 4, {mode:8s}: done {run.t_done:.2f} s (thesis {THESIS_TIMES[mode]} s),"
                  f" contact at {c[0]:.2f} s, |Δv| {c[1]:.2f} m/s, bearing {c[2]:+.3f} rad,"
                  f" closest before braking {run.min_gap_before_braking:.3f} m"
                  if c and run.t_done else f"Table 4, {mode}: failed {run.modes}")
    for mode, run in table4_runs.items():
        assert run.contact is not None and run.t_done is not None, mode
        t, rel_speed, bearing, mode_at_contact = run.contact
        assert mode_at_contact is InterceptionMode.BRAKING  # the ball is not touched before I
        assert rel_speed < DELTA_V and abs(bearing) < FLIPPER_HALF_ANGLE
        assert run.t_done < THESIS_TIMES[mode]
        assert run.peak_wheel_ratio <= 1.0 + 1e-9  # every command achievable as sent
    assert table4_runs["ipng"].t_done < table4_runs["tracking"].t_done


def test_table4_switches_tracking_ipng_tracking_braking(table4_runs, capsys) -> None:
    run = table4_runs["ipng"]
    seq = [m for m, _ in run.modes]
    assert seq == [InterceptionMode.TRACKING, InterceptionMode.IPNG, InterceptionMode.TRACKING,
                   InterceptionMode.BRAKING, InterceptionMode.DONE]
    ours = (run.modes[1][1], run.modes[2][1], run.modes[3][1])
    with capsys.disabled():
        print("\nswitching (s)   t_S1   t_S2   t_S3")
        print("thesis        " + "".join(f"{x:7.2f}" for x in THESIS_SWITCHES))
        print("ours          " + "".join(f"{x:7.2f}" for x in ours))
    assert ours[0] < ours[1] < ours[2]
    tracking_only = table4_runs["tracking"]
    assert [m for m, _ in tracking_only.modes] == [
        InterceptionMode.TRACKING, InterceptionMode.BRAKING, InterceptionMode.DONE]
    # IPNG only while V_R ≥ V_B (less the hysteresis once in it), with a_b ≥ 0 added.
    for k, (t, cmd, robot) in enumerate(run.steps):
        if cmd.mode is InterceptionMode.IPNG:
            v_ball = float(np.hypot(*_ball_at(run, k)[1]))
            assert np.hypot(*robot.v) >= v_ball - PARAMS.speed_hysteresis_m_s
            assert cmd.diagnostics.a_b is not None and cmd.diagnostics.a_b >= 0.0
    # t_S2 came while tracking could still take over: the first tracking steps are admissible.
    after = [cmd for t, cmd, _ in run.steps if ours[1] <= t < ours[1] + 5 * T]
    assert after and not any(cmd.diagnostics.overshoot_inevitable for cmd in after)
    # ... and at the last moment: the state IPNG reached at t_S2 is the one its last step
    # predicted, on which tracking (with the margin) was still admissible.
    k = next(i for i, (t, _, _) in enumerate(run.steps) if t >= ours[1])
    (_, last_ipng, _), (_, _, robot_k) = run.steps[k - 1], run.steps[k]
    assert last_ipng.mode is InterceptionMode.IPNG
    ball_k = interception_point(*_ball_at(run, k), PARAMS.d_i_m, robot_k.p, PARAMS.rest_speed_m_s)
    assert track_interception_point(robot_k, ball_k, last_ipng.alpha, LIM,
                                    PARAMS.lambda_desired_rad_s, PARAMS.lambda_max(T),
                                    PARAMS.overshoot_tol_m, 1.0 - PARAMS.switch_margin).feasible


class _OneStepLater(Interceptor):
    """Ignores the first 'switch now' of the t_S2 check: IPNG for one step more."""

    delayed = False

    def _tracking_feasible_next(self, *args: object) -> bool:  # type: ignore[override]
        ok = super()._tracking_feasible_next(*args)  # type: ignore[arg-type]
        if not ok and self.mode is InterceptionMode.IPNG and not self.delayed:
            self.delayed = True
            return True
        return ok


def test_t_s2_is_the_last_step_tracking_can_take_over() -> None:
    ball_p = np.array([-1.0, -3.0]) - PARAMS.d_i_m * U45
    run = simulate(_OneStepLater(PARAMS, LIM), (-2.0, -2.0, 0.0, 0.0, 0.0, 0.0), ball_p,
                   np.array([0.7, 0.7]), THESIS_BALL.deceleration_m_s2, t_max=2.0, ghost=True)
    k = next(i for i, (_, cmd, _) in enumerate(run.steps)
             if cmd.mode is InterceptionMode.TRACKING and i > 0
             and run.steps[i - 1][1].mode is InterceptionMode.IPNG)
    (_, last_ipng, _), (_, _, robot_k) = run.steps[k - 1], run.steps[k]
    ball_k = interception_point(*_ball_at(run, k), PARAMS.d_i_m, robot_k.p, PARAMS.rest_speed_m_s)
    # One step later than ours, tracking no longer finds an admissible λ.
    assert not track_interception_point(robot_k, ball_k, last_ipng.alpha, LIM,
                                        PARAMS.lambda_desired_rad_s, PARAMS.lambda_max(T),
                                        PARAMS.overshoot_tol_m, 1.0 - PARAMS.switch_margin).feasible


def _ball_at(run: Run, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ball (p, v, a) the k-th step saw (Table 4 ball: straight, thesis deceleration)."""
    t = run.steps[k][0]
    p0 = np.array([-1.0, -3.0]) - PARAMS.d_i_m * U45
    p, v = predict_ball(p0, [0.7, 0.7], t, THESIS_BALL)
    return p, v, ball_acceleration(v, THESIS_BALL)


# ------------------------------------------------------------------------------------------
# Other behaviour of the Interceptor
# ------------------------------------------------------------------------------------------


def test_tracking_mode_never_uses_ipng_and_ball_at_rest_ends_at_i_facing_it() -> None:
    ic = Interceptor(PARAMS, LIM, mode="tracking")
    run = simulate(ic, (-1.0, 0.5, 2.0, 0.0, 0.0, 0.0), np.array([1.0, 0.0]), np.zeros(2), 0.15,
                   t_max=12.0, ghost=True)
    assert InterceptionMode.IPNG not in [m for m, _ in run.modes]
    assert run.t_done is not None
    _, cmd, robot = run.steps[-1]
    gap = np.hypot(*(robot.p - np.array([1.0, 0.0])))
    assert gap == pytest.approx(PARAMS.d_i_m, abs=0.05)
    assert abs(wrap_angle(cmd.diagnostics.bearing - robot.theta)) < PARAMS.heading_tol_rad


def test_avoidance_hook_shapes_tracking_and_ipng_but_not_braking() -> None:
    calls: list[InterceptionMode] = []

    def hold_still(robot: RobotState, ball: BallState, a: np.ndarray, T_: float,
                   approach: np.ndarray) -> np.ndarray:
        calls.append(ic.mode)
        return np.zeros(2)

    ic = Interceptor(PARAMS, LIM, avoid=hold_still)
    robot = RobotState(p=[0.0, 0.0], theta=0.3, v=[0.4, 0.1], omega=0.5)
    cmd = ic.step(robot, BallState(p=[3.0, 1.0], v=[0.0, 0.5]), T)
    assert cmd.mode is InterceptionMode.TRACKING and calls
    np.testing.assert_allclose(cmd.a, chassis_acceleration([0.0, 0.0], 0.3, 0.5, robot.v))
    calls.clear()
    ic.initialise()
    ic._mode = InterceptionMode.BRAKING
    ic.step(robot, BallState(p=[3.0, 1.0], v=[0.0, 0.5]), T)
    assert not calls


def test_shaped_bearing_waits_for_a_robot_that_cannot_turn() -> None:
    """A robot starved of angular acceleration (held at θ = 2.9 rad, ω = 0.4 rad/s): the shaped
    reference stays within its lag of the robot and turns the robot's short way, instead of
    running off to the target on its own (after which the robot would follow the long way)."""
    state = BearingShaperState()
    target = OrientationReference(theta_r=-0.36)  # the short way from 2.9 rad is positive
    for _ in range(100):
        ref, state = shape_bearing(state, 2.9, 0.4, target, 2.0, 3.0, 4.0, T)
        assert abs(wrap_angle(state.theta - 2.9)) <= SHAPER_MAX_LAG_RAD + 3.0 * T
    assert ref.omega_r > 0.0
    free = BearingShaperState()  # a robot that follows: the reference reaches the target
    for _ in range(200):
        _, free = shape_bearing(free, free.theta or 0.0, free.omega, target, 2.0, 3.0, 4.0, T)
    assert wrap_angle(free.theta - target.theta_r) == pytest.approx(0.0, abs=0.01)


def test_planned_hold_closes_in_again_on_a_ball_at_rest_short_of_the_face() -> None:
    """The ball bounced off the face and came to rest 6 cm ahead: the hold gives it up for the
    closing law, which brings it in; a ball at the face stays held."""
    robot = RobotState(p=[0.0, 0.0], theta=0.0, v=[0.0, 0.0], omega=0.0)
    for gap, held in ((PARAMS.holding_distance_m + 0.06, False),
                      (PARAMS.holding_distance_m + 0.005, True)):
        ic = Interceptor(PARAMS, LIM, mode="planned")
        ic._mode = InterceptionMode.DONE
        modes = [ic.step(robot, BallState(p=[gap, 0.0], v=[0.0, 0.0]), T).mode
                 for _ in range(5)]
        assert (modes[-1] is InterceptionMode.DONE) is held, gap
        if not held:
            assert modes[-1] in (InterceptionMode.PLANNED, InterceptionMode.CLOSING)
            assert ic.step(robot, BallState(p=[gap, 0.0], v=[0.0, 0.0]), T).a[0] > 0.0


def test_command_carries_robot_frame_acceleration_for_a_command_message() -> None:
    ic = Interceptor(PARAMS, LIM)
    robot = RobotState(p=[0.0, 0.0], theta=math.pi / 2, v=[0.0, 0.0], omega=0.0)
    cmd = ic.step(robot, BallState(p=[2.0, 0.0], v=[0.0, 0.0]), T)
    ax, ay, alpha = cmd.value
    # I is 0.35 m before the ball at rest, on the robot's side: +x (world) is -y (robot frame).
    assert ay < 0.0 and abs(ax) < 1e-9 and alpha < 0.0
    assert LIM.fits(cmd.a, cmd.alpha)


# ------------------------------------------------------------------------------------------
# Minimum-time bound
# ------------------------------------------------------------------------------------------

EXACT = dataclasses.replace(PARAMS, position_tol_m=1e-9, velocity_tol_m_s=1e-9)


def test_bound_for_a_ball_at_rest_is_bang_bang_at_the_best_acceleration() -> None:
    robot = RobotState(p=[-2.0, -2.0], theta=0.0, v=[0.0, 0.0], omega=0.0)
    ball = BallState(p=[0.0, 0.0], v=[0.0, 0.0])
    d = math.hypot(2.0, 2.0) - EXACT.d_i_m
    a_max = LIM.best_linear_accel()
    assert a_max == pytest.approx(2.2 * 4.0 / 3.0, rel=1e-3)  # 2 r α_MAX / 1.5 (spinning chassis)
    assert min_intercept_time(robot, ball, LIM, EXACT) == pytest.approx(2.0 * math.sqrt(d / a_max),
                                                                      abs=1e-3)


def test_bound_is_zero_at_i_with_the_ball_velocity_and_cheap() -> None:
    ball = BallState(p=[0.0, 0.0], v=[0.7, 0.7], a=-THESIS_BALL.deceleration_m_s2 * U45)
    at_i = RobotState(p=PARAMS.d_i_m * U45, theta=0.0, v=[0.7, 0.7], omega=0.0)
    assert min_intercept_time(at_i, ball, LIM, PARAMS) == 0.0
    robot = RobotState(p=[-2.0, -2.0], theta=0.0, v=[0.0, 0.0], omega=0.0)
    times = []
    for _ in range(30):
        t0 = time.perf_counter()
        min_intercept_time(robot, BallState(p=[-1.25, -3.25], v=[0.7, 0.7]), LIM, PARAMS)
        times.append(time.perf_counter() - t0)
    assert float(np.median(times)) < 2e-3


def _random_case(rng: np.random.Generator) -> tuple[tuple[float, ...], np.ndarray, np.ndarray]:
    p_r = rng.uniform(-3.0, 3.0, 2)
    v_r = rng.uniform(-0.4, 0.4, 2)
    bearing, dist = rng.uniform(-math.pi, math.pi), rng.uniform(1.5, 4.0)
    p_b = p_r + dist * np.array([math.cos(bearing), math.sin(bearing)])
    heading, speed = rng.uniform(-math.pi, math.pi), rng.uniform(0.3, 1.2)
    return ((*p_r, rng.uniform(-math.pi, math.pi), *v_r, rng.uniform(-0.5, 0.5)), p_b,
            speed * np.array([math.cos(heading), math.sin(heading)]))


def test_bound_never_exceeds_the_achieved_time_to_i(capsys) -> None:
    rng = np.random.default_rng(4)
    c = THESIS_BALL.deceleration_m_s2
    ratios: dict[str, list[float]] = {"ipng": [], "tracking": []}
    for _ in range(50):
        robot0, p_b, v_b = _random_case(rng)
        robot = RobotState(p=robot0[:2], theta=robot0[2], v=robot0[3:5], omega=robot0[5])
        bound = min_intercept_time(robot, BallState(p=p_b, v=v_b, a=ball_acceleration(
            v_b, THESIS_BALL)), LIM, PARAMS)
        assert 0.0 < bound < math.inf
        for mode in ratios:
            run = simulate(Interceptor(PARAMS, LIM, mode), robot0, p_b, v_b, c,  # type: ignore
                           t_max=15.0, ghost=True, stop_at=InterceptionMode.BRAKING)
            t_s3 = run.first(InterceptionMode.BRAKING)
            if t_s3 is not None:
                assert bound <= t_s3 + 1e-9
                ratios[mode].append(t_s3 / bound)
    with capsys.disabled():
        for mode, r in ratios.items():
            print(f"\nachieved t_S3 / bound, {mode:8s}: median {np.median(r):.2f}, "
                  f"range {min(r):.2f}-{max(r):.2f}, {len(r)}/50 reached I")
    for mode, r in ratios.items():
        assert len(r) >= 45, mode
        assert 1.0 <= float(np.median(r)) < 4.0, mode


# ------------------------------------------------------------------------------------------
# Mode "planned": the pieces (primitives.intercept_planning)
# ------------------------------------------------------------------------------------------


def test_bang_bang_meets_its_target_in_time_with_the_least_acceleration() -> None:
    rng = np.random.default_rng(7)
    checked = capped = 0
    for _ in range(300):
        X, v0, v1 = rng.uniform(-3.0, 3.0), rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)
        T_, V = rng.uniform(0.2, 4.0), rng.uniform(2.0, 4.0)
        bb = bang_bang_1d(X, v0, v1, T_, V)
        if not bb.feasible:
            continue
        checked += 1
        capped += bool(bb.capped)
        tau = np.linspace(0.0, T_, 2001)
        x = profile_position(v0, bb.v_peak, bb.s, bb.A, bb.capped, T_, v1, tau)
        assert x[0] == pytest.approx(0.0, abs=1e-12) and x[-1] == pytest.approx(X, abs=1e-9)
        h = tau[1]  # second-order one-sided differences: exact on each quadratic phase
        assert (-3.0 * x[0] + 4.0 * x[1] - x[2]) / (2.0 * h) == pytest.approx(v0, abs=1e-6)
        assert (3.0 * x[-1] - 4.0 * x[-2] + x[-3]) / (2.0 * h) == pytest.approx(v1, abs=1e-6)
        assert np.max(np.abs(np.diff(x) / h)) <= max(V, abs(v0), abs(v1)) + 1e-6
        if not bb.capped:  # least A: with 2 % less, bang-bang cannot reach X (mirrored)
            s_ = float(bb.s)
            A = 0.98 * float(bb.A)
            if A * T_ >= abs(v1 - v0):
                vp = 0.5 * (A * T_ + s_ * v0 + s_ * v1)
                assert (2.0 * vp**2 - v0**2 - v1**2) / (2.0 * A) < s_ * X
    assert checked > 200 and capped > 20


def test_rest_to_rest_along_an_axis_is_classic_bang_bang() -> None:
    e1, e2 = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    c1, c2 = axis_wheel_coefficients(LIM, 0.0, e1, e2)  # robot x axis: a hexagon vertex
    cap = 2.0

    def targets(T_: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        X = np.broadcast_to(np.array([1.5, 0.0]), T_.shape + (2,))
        return X, np.zeros(T_.shape + (2,))

    rv = earliest_rendezvous(targets, 1, np.zeros(2), c1, c2, cap, 10.0)
    a_max = cap / float(np.max(c1))  # 2 / (√3/2) = 2.31 m/s² along the robot's x axis
    assert a_max == pytest.approx(2.0 / math.sqrt(0.75))
    assert rv.found[0] and rv.t[0] == pytest.approx(2.0 * math.sqrt(1.5 / a_max), abs=2e-3)
    np.testing.assert_allclose(rv.first_acceleration()[0], [a_max, 0.0], rtol=2e-3, atol=1e-9)
    late = earliest_rendezvous(targets, 1, np.zeros(2), c1, c2, cap, 10.0,
                               allowed=lambda T_: T_ >= 2.5)  # e.g. beyond a wall before that
    assert late.found[0] and late.t[0] == pytest.approx(2.5, abs=0.03)


@pytest.mark.parametrize("theta", [0.0, 0.3, 1.1])
def test_a_box_at_the_wheel_capacity_fits_and_no_more(theta) -> None:
    e1 = np.array([math.cos(0.4), math.sin(0.4)])
    e2 = np.array([-e1[1], e1[0]])
    c1, c2 = axis_wheel_coefficients(LIM, [theta, theta + 0.7], e1, e2)
    rim = LIM.r_m * LIM.alpha_max_rad_s2
    for A1, A2 in [(1.0, 0.0), (0.4, 1.0), (1.0, 1.0)]:
        k = rim / float(box_load(c1, c2, A1, A2))
        for s1, s2 in itertools.product((-1.0, 1.0), repeat=2):
            for th in (theta, theta + 0.7):
                a_w = k * (s1 * A1 * e1 + s2 * A2 * e2)
                assert LIM.fits(B(th).T @ a_w, 0.0)  # every corner, at both orientations
        worst = max(float(np.max(np.abs(LIM.linear_wheels(B(th).T @ (1.01 * k * (
            s1 * A1 * e1 + s2 * A2 * e2)))))) for th in (theta, theta + 0.7)
            for s1, s2 in itertools.product((-1.0, 1.0), repeat=2))
        assert worst > LIM.alpha_max_rad_s2  # 1 % more overloads some wheel


@pytest.mark.parametrize("u0,s0", [(0.6, 0.0), (0.6, 0.5), (0.45, 0.59), (0.35, 0.0), (0.32, 0.1)])
def test_closing_law_meets_the_ball_at_v_c_in_about_the_planned_time(u0, s0) -> None:
    """The closing law on the relative (1-D) state, integrated finely: it reaches R_f at v_c (a
    little less when it starts at rest, the speed loop lagging), in `closing_time` (the
    planner's model of it) give or take that lag."""
    pl, v_c, dt = PlanningParams(), 0.2, 1e-3
    u, du, t = u0, -s0, 0.0
    while u > R_F and t < 3.0:
        ddu, _ = closing_acceleration(u, 0.0, du, 0.0, R_F, v_c, pl)
        du += ddu * dt
        u += du * dt
        t += dt
    expected = float(closing_time(u0, R_F, v_c, pl.closing_decel_m_s2, s0,
                                  pl.closing_accel_m_s2, pl.closing_flat_m))
    assert v_c - 0.05 <= -du <= v_c + 0.02  # the speed loop's lag only ever slows it
    assert t == pytest.approx(expected, rel=0.2, abs=0.04)
    v_curve = closing_speed(u0, R_F, v_c, pl.closing_decel_m_s2, pl.closing_flat_m)
    assert float(v_curve) >= s0  # the targets start on or below the curve


def test_closing_law_stops_short_of_the_flipper_tips_when_asked() -> None:
    """With stop_at the relative motion comes to rest there, from the closing curve's speed,
    without passing it."""
    pl, v_c, dt = PlanningParams(), 0.2, 1e-3
    stop_at = PARAMS_PRODUCT.flipper_reach_m + pl.align_margin_m
    u, du, closest = 0.7, -float(closing_speed(0.7, R_F, v_c, pl.closing_decel_m_s2,
                                               pl.closing_flat_m)), math.inf
    for _ in range(3000):
        ddu, _ = closing_acceleration(u, 0.0, du, 0.0, R_F, v_c, pl, stop_at)
        du += ddu * dt
        u += du * dt
        closest = min(closest, u)
    assert stop_at - 0.01 <= closest and u == pytest.approx(stop_at, abs=0.01)
    assert abs(du) < 0.02


def test_closing_waits_before_the_flipper_tips_until_the_ball_is_on_the_axis() -> None:
    """The flippers are the ball's width apart: a ball met off the robot's axis hits a tip.
    The robot enters CLOSING turning towards the ball and sliding sideways (within the
    tolerances of entry); it reaches the tips' reach with the ball on its axis, within the
    alignment tolerance, and later than it would without the wait, which arrives off it. The
    ball at rest is met at v_c here (soft contact off): slower, the robot would have the time
    to align anyway."""
    params = dataclasses.replace(PARAMS_PRODUCT, planning=dataclasses.replace(
        PARAMS_PRODUCT.planning, soft_contact_m_s=PARAMS_PRODUCT.contact_speed_m_s))
    loose = dataclasses.replace(params, planning=dataclasses.replace(
        params.planning, align_lateral_tol_m=10.0, align_lateral_speed_m_s=10.0))

    def at_reach(p: InterceptionParams) -> tuple[float, float]:
        run = simulate(Interceptor(p, LIM, mode="planned"),
                       (0.68, 0.0, math.pi + 0.14, -0.8, 0.14, 0.5), np.zeros(2), np.zeros(2),
                       p.ball.deceleration_m_s2, t_max=6.0)
        assert run.contact is not None and run.modes[0][0] is InterceptionMode.CLOSING
        t, r = next((t, r) for t, _, r in run.steps
                    if math.hypot(*r.p) <= params.flipper_reach_m)
        return t, float((B(r.theta).T @ -r.p)[1])

    t_wait, offset_wait = at_reach(params)
    t_loose, offset_loose = at_reach(loose)
    assert abs(offset_wait) <= params.planning.align_lateral_tol_m
    assert abs(offset_loose) > params.planning.align_lateral_tol_m
    assert t_wait > t_loose


def test_a_slow_ball_is_met_at_a_speed_the_hold_can_stop_from() -> None:
    """contact_speed: v_c for a ball rolling at the robot fast, or for any ball where the hold,
    pushing at 0.8 C_rr g, stops robot and ball from v_c within 2 push_stop_s (the batch's
    ball). Else a slow one is met at its speed less the margin, so the robot moves with its
    roll at contact; a ball the robot pushes, no faster than the hold stops the two from
    within push_stop_s. Closed
    loop, Table 4's ball (C_rr 0.0036) at rest: met at that speed, not at v_c (0.2 m/s, which
    the hold would need 7 s to stop from), and the robot stops with it."""
    pl, v_c = PlanningParams(), 0.2
    push = 0.8 * 0.0036 * 9.81
    assert contact_speed(v_c, 1.0, push, pl) == v_c
    assert contact_speed(v_c, 0.15, push, pl) == pytest.approx(0.15 - pl.receive_margin_m_s)
    assert contact_speed(v_c, 0.0, push, pl) == pytest.approx(push * pl.push_stop_s)
    assert contact_speed(v_c, 0.0, 0.0, pl) == pl.soft_contact_m_s
    assert contact_speed(v_c, 0.0, 0.8 * 0.015 * 9.81, pl) == v_c  # stopped within 1.7 s
    params = dataclasses.replace(PARAMS_PRODUCT, ball=BallModel(c_rr=0.0036))
    run = simulate(Interceptor(params, LIM, mode="planned"), (1.2, 0.0, math.pi, 0, 0, 0),
                   np.zeros(2), np.zeros(2), 0.0, t_max=10.0)
    assert run.contact is not None and run.t_done is not None
    _, rel_speed, bearing, mode_at_contact = run.contact
    assert mode_at_contact is InterceptionMode.BRAKING
    assert rel_speed <= push * pl.push_stop_s + 0.01 and abs(bearing) < FLIPPER_HALF_ANGLE


def test_closing_closes_on_a_ball_already_within_the_flipper_tips() -> None:
    """A ball that rolled past the tips' reach 2.5 cm off the axis (beyond the alignment
    tolerance, so never "aligned") is closed on, not held at the wait's stop behind the tips."""
    params = PARAMS_PRODUCT
    assert 0.025 > params.planning.align_lateral_tol_m
    ic = Interceptor(params, LIM, mode="planned")
    ic._mode = InterceptionMode.CLOSING
    robot = RobotState(p=[0.0, 0.0], theta=0.0, v=[0.0, 0.0], omega=0.0)
    ball = BallState(p=[params.flipper_reach_m - 0.05, 0.025], v=[0.0, 0.0])
    cmd = ic.step(robot, ball, T)
    assert cmd.mode is InterceptionMode.CLOSING
    assert cmd.a[0] > 0.5  # m/s², towards the ball


def test_seat_law_brings_a_ball_ahead_of_the_face_onto_it_gently() -> None:
    """In the hold, a ball between the flippers 7 cm short of the face (it bounced off it) is
    brought onto the face, never faster than seat_speed_m_s relative to it, within 1 s."""
    pl, dt = PlanningParams(), 1e-3
    gap, rate, fastest, t = R_F + 0.07, 0.0, 0.0, 0.0
    while gap > R_F + 1e-3 and t < 2.0:
        rate += seat_acceleration(gap, rate, R_F, pl.seat_speed_m_s, pl) * dt
        gap += rate * dt
        fastest, t = max(fastest, -rate), t + dt
    assert t < 1.0
    assert fastest <= pl.seat_speed_m_s + 1e-6
    assert seat_acceleration(R_F, 0.0, R_F, pl.seat_speed_m_s, pl) == 0.0  # on the face: nothing to close


def test_planned_hold_seats_a_rolling_ball_short_of_the_face() -> None:
    """Robot and ball rolling together, the ball 7 cm short of the face: the hold speeds the
    robot up towards the ball (relative to it) instead of braking; a ball at the face is braked
    with."""
    for gap, seats in ((R_F + 0.07, True), (R_F + 0.005, False)):
        ic = Interceptor(PARAMS_PRODUCT, LIM, mode="planned")
        ic._mode = InterceptionMode.BRAKING
        robot = RobotState(p=[0.0, 0.0], theta=0.0, v=[0.5, 0.0], omega=0.0)
        ball = BallState(p=[gap, 0.0], v=[0.5, 0.0],
                         a=ball_acceleration([0.5, 0.0], PARAMS_PRODUCT.ball))
        cmd = ic.step(robot, ball, T)
        assert bool(cmd.a[0] > ball.a[0] + 0.5) is seats, gap  # m/s² relative, towards it


def test_the_hold_brakes_hard_pushing_the_ball_only_with_a_ball_handler() -> None:
    """Robot and ball rolling together, the ball on the face: passive flippers let it roll off
    under more than C_rr g of braking, so the hold pushes it at 0.8 C_rr g; the handler's
    rollers keep it, so a robot with one brakes at K from the start."""
    handled = InterceptionParams.from_config(RobotConfig(ball_handler_speed_m_s=1.0),
                                             BallConfig())
    assert handled.ball_handler and not PARAMS_PRODUCT.ball_handler
    for params in (PARAMS_PRODUCT, handled):
        ic = Interceptor(params, LIM, mode="planned")
        ic._mode = InterceptionMode.BRAKING
        robot = RobotState(p=[0.0, 0.0], theta=0.0, v=[0.5, 0.0], omega=0.0)
        ball = BallState(p=[R_F + 0.005, 0.0], v=[0.5, 0.0],
                         a=ball_acceleration([0.5, 0.0], params.ball))
        decel = -float(ic.step(robot, ball, T).a[0])
        if params.ball_handler:
            assert decel == pytest.approx(params.braking_decel, rel=0.05)
        else:
            assert decel <= params.ball.deceleration_m_s2


def test_planned_hold_stops_seating_a_ball_that_goes_with_the_robot() -> None:
    """The seat's state held for several ticks: the ball 5 cm short of the face keeps the
    robot's speed however it is pushed (wedged between the flippers, or on the face with the
    estimate short of it). Seating it would push the two on; after closing_exit_ticks the hold
    brakes instead."""
    ic = Interceptor(PARAMS_PRODUCT, LIM, mode="planned")
    ic._mode = InterceptionMode.BRAKING
    robot = RobotState(p=[0.0, 0.0], theta=0.0, v=[0.3, 0.0], omega=0.0)
    ball = BallState(p=[R_F + 0.05, 0.0], v=[0.3, 0.0],
                     a=ball_acceleration([0.3, 0.0], PARAMS_PRODUCT.ball))
    pushes = [float(ic.step(robot, ball, T).a[0]) > 0.0
              for _ in range(PARAMS_PRODUCT.planning.closing_exit_ticks + 2)]
    assert pushes[0] and not pushes[-1]


@pytest.mark.parametrize("delta, omega", [(math.pi, 0.0), (1.0, 2.0), (0.2, 3.0), (1.0, -2.0),
                                          (-2.0, 1.0), (3.0, 0.5)])
def test_turn_time_is_the_bang_bang_of_the_heading(delta, omega) -> None:
    """The time-optimal feedback of a double integrator (full α against the switching curve,
    α = 2.2 rad/s², |ω| ≤ 2.5 rad/s) brings the heading to rest on the target in turn_time."""
    alpha, omega_max, dt = 2.2, 2.5, 1e-4
    x, w, t = 0.0, omega, 0.0
    while abs(x - delta) > 2e-3 or abs(w) > 0.02:
        switch = (x - delta) + w * abs(w) / (2.0 * alpha)
        w = float(np.clip(w - math.copysign(alpha, switch) * dt, -omega_max, omega_max))
        x, t = x + w * dt, t + dt
        assert t < 10.0
    assert t == pytest.approx(turn_time(delta, omega, alpha, omega_max), rel=0.02, abs=0.01)


def test_bound_along_a_given_ball_path() -> None:
    robot = RobotState(p=[-2.0, -2.0], theta=0.0, v=[0.3, 0.0], omega=0.0)
    p_b, v_b = np.array([-1.25, -3.25]), np.array([0.7, 0.7])
    ball = BallState(p=p_b, v=v_b, a=ball_acceleration(v_b, THESIS_BALL))
    straight = min_intercept_time(robot, ball, LIM, PARAMS)
    on_path = min_intercept_time(robot, ball, LIM, PARAMS,
                                 ball_path=lambda t: predict_ball(p_b, v_b, t, THESIS_BALL))
    assert on_path == pytest.approx(straight, abs=0.011)  # the same ball, a 10 ms grid
    # A ball rolling away from the robot, bounced straight back at 0.5 s: it comes to the
    # robot, which the straight-line bound does not foresee.
    p_b, v_b = np.array([1.0, 0.0]), np.array([1.5, 0.0])
    robot = RobotState(p=[0.0, 0.0], theta=0.0, v=[0.0, 0.0], omega=0.0)
    ball = BallState(p=p_b, v=v_b, a=ball_acceleration(v_b, THESIS_BALL))

    def bounced(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p0, v0 = predict_ball(p_b, v_b, 0.5, THESIS_BALL)
        p1, v1 = predict_ball(p_b, v_b, np.minimum(t, 0.5), THESIS_BALL)
        p2, v2 = predict_ball(p0, -v0, np.maximum(t - 0.5, 0.0), THESIS_BALL)
        after = (t > 0.5)[:, None]
        return np.where(after, p2, p1), np.where(after, v2, v1)

    straight = min_intercept_time(robot, ball, LIM, PARAMS)
    assert min_intercept_time(robot, ball, LIM, PARAMS, ball_path=bounced) < 0.7 * straight


def test_planned_mode_is_accepted_and_validated() -> None:
    with pytest.raises(ValueError, match="'planned'"):
        Interceptor(PARAMS, LIM, mode="fastest")  # type: ignore[arg-type]
    ic = Interceptor(PARAMS, LIM, mode="planned")
    assert ic.mode is InterceptionMode.PLANNED
    robot = RobotState(p=[-2.0, -2.0], theta=0.0, v=[0.0, 0.0], omega=0.0)
    cmd = ic.step(robot, BallState(p=[-1.25, -3.25], v=[0.7, 0.7]), T)
    assert cmd.mode is InterceptionMode.PLANNED and LIM.fits(cmd.a, cmd.alpha)
    assert cmd.diagnostics.t_meet is not None and cmd.diagnostics.t_meet > 0.5
    assert cmd.diagnostics.target is not None
    with pytest.raises(ValueError, match="clearance_m"):
        PlanningParams(closing_entry_m=0.4)


def test_planned_mode_avoids_through_the_hook_while_planning_only() -> None:
    calls: list[InterceptionMode] = []

    def hold_still(robot: RobotState, ball: BallState, a: np.ndarray, T_: float,
                   approach: np.ndarray) -> np.ndarray:
        calls.append(ic.mode)
        return np.zeros(2)

    ic = Interceptor(PARAMS, LIM, mode="planned", avoid=hold_still)
    robot = RobotState(p=[0.0, 0.0], theta=0.3, v=[0.4, 0.1], omega=0.5)
    cmd = ic.step(robot, BallState(p=[3.0, 1.0], v=[0.0, 0.5]), T)
    assert cmd.mode is InterceptionMode.PLANNED and calls
    np.testing.assert_allclose(cmd.a, chassis_acceleration([0.0, 0.0], 0.3, 0.5, robot.v))
    calls.clear()
    # On the ball's path 0.5 m ahead of it, facing it, closing slower than the curve: CLOSING,
    # where the ball must come in: no avoidance.
    ic = Interceptor(PARAMS, LIM, mode="planned", avoid=hold_still)
    ball = BallState(p=[0.0, 0.0], v=[1.0, 0.0], a=[-PARAMS.ball.deceleration_m_s2, 0.0])
    robot = RobotState(p=[0.5, 0.0], theta=math.pi, v=[0.8, 0.0], omega=0.0)
    cmd = ic.step(robot, ball, T)
    assert cmd.mode is InterceptionMode.CLOSING and not calls


# ------------------------------------------------------------------------------------------
# Mode "planned": closed loops
# ------------------------------------------------------------------------------------------

R_BODY = ROBOT.footprint_radius_m + ROBOT.ball_radius_m  # a ball touching the hexagon's corner
# The flippers are the ball's width apart: the ball passes their tips (its centre
# flipper_reach_m from the robot's) only this close to the robot's axis. In the world's
# compliant flippers (docs/experiments.md 7.4) a ball within 2 cm there was held in 83-90 % of
# the closings, at 2-3 cm in half.
TIP_SLACK_M = 0.025
TIP_SPAN_M = ROBOT.flipper_gap_m / 2.0 + ROBOT.flipper_thickness_m + ROBOT.ball_radius_m
POSSESSION_MARGIN_M, POSSESSION_HOLD_S = 0.03, 0.5  # scenario.InterceptParams' defaults
BALL_RESTITUTION_ON_ROBOT = 0.5
# Perception-like errors (σ): ball position 1 cm + 1 cm/m of range up to 3 cm (the camera's
# σ0 + per_m, section 6.1's 2-3 cm at the usual ranges), ball velocity 0.04 m/s (section 7.4),
# robot position 1.5 cm, velocity 0.02 m/s, heading 3 mrad and ω 0.01 rad/s (gyro-fused).
# "estimator": first-order Gauss-Markov errors (correlation time 0.2 s; robot pose 0.5 s), like
# a Kalman filter's output; "white": drawn anew every period (harsher).
NOISE_SIGMA = {"ball_p": 0.03, "ball_v": 0.04, "robot_p": 0.015, "robot_v": 0.02}
NOISE_TAU_S = {"ball_p": 0.2, "ball_v": 0.2, "robot_p": 0.5, "robot_v": 0.2}


@dataclass
class Possession:
    t: float | None = None  # start of the first possession held for POSSESSION_HOLD_S
    # t, where ("pocket", "tip" or "body"), |Δv|, the mode
    first_touch: tuple[float, str, float, InterceptionMode] | None = None
    bad_touches: int = 0  # touches outside the flippers or at |Δv| ≥ δ_v (the ball bounced)
    peak_wheel_ratio: float = 0.0
    modes: list[InterceptionMode] = field(default_factory=list)


class _Noise:
    """The errors of what the interceptor sees (NOISE_SIGMA, NOISE_TAU_S)."""

    def __init__(self, kind: str, seed: int) -> None:
        self.kind, self.rng = kind, np.random.default_rng(seed)
        self.err = {k: self.rng.normal(0.0, s_, 2) for k, s_ in NOISE_SIGMA.items()}

    def see(self, p, th, v, om, bp, bv) -> tuple[RobotState, BallState]:
        if self.kind == "none":
            e = dict.fromkeys(self.err, np.zeros(2))
            e_th = e_om = 0.0
        else:
            for k, s_ in NOISE_SIGMA.items():
                fresh = self.rng.normal(0.0, s_, 2)
                rho = 0.0 if self.kind == "white" else math.exp(-T / NOISE_TAU_S[k])
                self.err[k] = rho * self.err[k] + math.sqrt(1.0 - rho * rho) * fresh
            e = self.err
            e_th, e_om = self.rng.normal(0.0, 0.003), self.rng.normal(0.0, 0.01)
        sigma_p = min(NOISE_SIGMA["ball_p"], 0.01 + 0.01 * math.hypot(*(bp - p)))
        seen_bv = bv + e["ball_v"]
        robot = RobotState(p=p + e["robot_p"], theta=th + e_th, v=v + e["robot_v"],
                           omega=om + e_om)
        return robot, BallState(p=bp + sigma_p / NOISE_SIGMA["ball_p"] * e["ball_p"], v=seen_bv,
                                a=ball_acceleration(seen_bv, PARAMS_PRODUCT.ball))


def _bounce(bp, bv, obstacles) -> tuple[np.ndarray, np.ndarray]:
    """The ball off circular obstacles (centre, radius, restitution), pushed out of them."""
    for centre, radius, e in obstacles:
        d = bp - centre
        dist = math.hypot(*d)
        if 0.0 < dist <= radius + ROBOT.ball_radius_m:
            m = d / dist
            if bv @ m < 0.0:
                bv = bv - (1.0 + e) * (bv @ m) * m
            bp = centre + m * (radius + ROBOT.ball_radius_m)
    return bp, bv


def simulate_possession(ic: Interceptor, robot0: tuple[float, ...], ball_p: np.ndarray,
                        ball_v: np.ndarray, c: float, obstacles=(), noise: str = "estimator",
                        seed: int = 0, t_max: float = 20.0, substeps: int = 4) -> Possession:
    """Closed loop until possession is held (or t_max); the plant and ball as in the module
    docstring, the contact checked every substep."""
    p, th = np.array(robot0[:2], dtype=float), float(robot0[2])
    v, om = B(th).T @ np.array(robot0[3:5], dtype=float), float(robot0[5])
    bp, bv = np.array(ball_p, dtype=float), np.array(ball_v, dtype=float)
    pressed, since, t, dt = False, None, 0.0, T / substeps
    out, seen = Possession(), _Noise(noise, seed)
    while t < t_max:
        cmd = ic.step(*seen.see(p, th, B(th) @ v, om, bp, bv), T)
        if not out.modes or out.modes[-1] is not cmd.mode:
            out.modes.append(cmd.mode)
        out.peak_wheel_ratio = max(out.peak_wheel_ratio, _wheel_ratio(cmd))
        a, al = _applied(cmd)
        for _ in range(substeps):
            p, th, v, om = _plant_step(p, th, v, om, a, al, dt)
            t += dt
            vw, head = B(th) @ v, np.array([math.cos(th), math.sin(th)])
            if pressed:  # pushed by the face; it rolls off if the face backs away
                v_face = vw + om * R_F * np.array([-head[1], head[0]])
                _, bv_free = _ball_step(bp, bv, c, dt)
                if (bv_free - v_face) @ head > 1e-9:
                    pressed, bp, bv = False, bp + bv_free * dt, bv_free
                else:
                    bp, bv = p + R_F * head, v_face
            else:
                bp, bv = _bounce(*_ball_step(bp, bv, c, dt), obstacles)
                rel = bp - p
                dist = math.hypot(*rel)
                q = B(th).T @ rel
                in_pocket = abs(math.atan2(q[1], q[0])) <= FLIPPER_HALF_ANGLE
                at_tip = (q[0] > 0.0 and TIP_SLACK_M < abs(q[1]) <= TIP_SPAN_M
                          and dist <= PARAMS_PRODUCT.flipper_reach_m)
                if at_tip or dist <= (R_F if in_pocket else R_BODY):
                    in_pocket = in_pocket and not at_tip
                    v_rel = bv - (vw + om * np.array([-rel[1], rel[0]]))
                    m = rel / dist
                    if out.first_touch is None:
                        where = "tip" if at_tip else "pocket" if in_pocket else "body"
                        out.first_touch = (t, where, float(np.hypot(*v_rel)), cmd.mode)
                    if in_pocket and math.hypot(*v_rel) < DELTA_V:  # caught
                        pressed = True
                        bp, bv = p + R_F * head, vw + om * R_F * np.array([-head[1], head[0]])
                    else:  # bounced off the robot
                        out.bad_touches += 1
                        if v_rel @ m < 0.0:
                            bv = bv - (1.0 + BALL_RESTITUTION_ON_ROBOT) * (v_rel @ m) * m
                        out_to = (PARAMS_PRODUCT.flipper_reach_m if at_tip
                                  else R_F if in_pocket else R_BODY)
                        bp = p + m * out_to * 1.001
            rel = bp - p
            q = B(th).T @ rel
            v_rel = bv - (vw + om * np.array([-rel[1], rel[0]]))
            holding = (math.hypot(*rel) <= R_F + POSSESSION_MARGIN_M
                       and abs(math.atan2(q[1], q[0])) <= FLIPPER_HALF_ANGLE
                       and math.hypot(*v_rel) < DELTA_V)
            if not holding:
                since = None
            elif since is None:
                since = t
            elif t - since >= POSSESSION_HOLD_S - 1e-9:
                out.t = since
                return out
        t = round(t, 9)
    return out


PARAMS_PRODUCT = InterceptionParams.from_config(ROBOT, BallConfig())  # C_rr = 0.015


def _possession_case(rng: np.random.Generator, bounce_share: float = 0.25
                     ) -> tuple[tuple[float, ...], np.ndarray, np.ndarray, tuple]:
    """The product's cases: a ball at 0.3-3 m/s in any direction, the robot anywhere within 6 m
    (uniform over the disc, beyond 0.6 m) with any heading and up to 1 m/s; a quarter of the
    balls (those rolling farther than 1 m) meet a robot-sized obstacle 0.5-2.5 m down their
    path, within 0.2 m of it, and bounce off it (restitution 0.6)."""
    speed, heading = rng.uniform(0.3, 3.0), rng.uniform(-math.pi, math.pi)
    ball_v = speed * np.array([math.cos(heading), math.sin(heading)])
    ball_p = rng.uniform(-2.0, 2.0, 2)
    r, phi = math.sqrt(rng.uniform(0.6**2, 6.0**2)), rng.uniform(-math.pi, math.pi)
    p_r = ball_p + r * np.array([math.cos(phi), math.sin(phi)])
    s_r, d_r = rng.uniform(0.0, 1.0), rng.uniform(-math.pi, math.pi)
    robot0 = (*p_r, rng.uniform(-math.pi, math.pi),
              *(s_r * np.array([math.cos(d_r), math.sin(d_r)])), 0.0)
    obstacles: tuple = ()
    stop = speed**2 / (2.0 * PARAMS_PRODUCT.ball.deceleration_m_s2)
    if rng.uniform() < bounce_share and stop > 1.0:
        s_o, lat = rng.uniform(0.5, min(2.5, 0.8 * stop)), rng.uniform(-0.2, 0.2)
        u = ball_v / speed
        obstacles = ((ball_p + s_o * u + lat * np.array([-u[1], u[0]]), 0.25, 0.6),)
    return robot0, ball_p, ball_v, obstacles


def _free_ball_path(ball_p, ball_v, c, obstacles, t_max: float = 25.0):
    """The ball's own path (friction and bounces, no robot) as `min_intercept_time`'s ball_path:
    the simulator's ball steps, linearly interpolated."""
    dt = T / 4
    n = int(round(t_max / dt)) + 1
    ps, vs = np.empty((n, 2)), np.empty((n, 2))
    bp, bv = np.array(ball_p, dtype=float), np.array(ball_v, dtype=float)
    for k in range(n):
        ps[k], vs[k] = bp, bv
        bp, bv = _bounce(*_ball_step(bp, bv, c, dt), obstacles)
    grid = np.arange(n) * dt

    def path(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        return (np.stack([np.interp(t, grid, ps[:, i]) for i in (0, 1)], axis=-1),
                np.stack([np.interp(t, grid, vs[:, i]) for i in (0, 1)], axis=-1))

    return path


def _possession_batch(mode: str, n: int, seed: int = 11, noise: str = "estimator"
                      ) -> list[tuple[float, Possession, bool]]:
    """(bound, outcome, bounced) per case; the bound on the ball's actual path."""
    rng = np.random.default_rng(seed)
    c = PARAMS_PRODUCT.ball.deceleration_m_s2
    out = []
    for i in range(n):
        robot0, ball_p, ball_v, obstacles = _possession_case(rng)
        robot = RobotState(p=robot0[:2], theta=robot0[2], v=robot0[3:5], omega=robot0[5])
        bound = min_intercept_time(
            robot, BallState(p=ball_p, v=ball_v, a=ball_acceleration(ball_v, PARAMS_PRODUCT.ball)),
            LIM, PARAMS_PRODUCT, ball_path=_free_ball_path(ball_p, ball_v, c, obstacles))
        ic = Interceptor(PARAMS_PRODUCT, LIM, mode)  # type: ignore[arg-type]
        run = simulate_possession(ic, robot0, ball_p, ball_v, c, obstacles, noise, seed + 1000 + i)
        out.append((bound, run, bool(obstacles)))
    return out


def _figures(batch: list[tuple[float, Possession, bool]]) -> tuple[float, np.ndarray]:
    ratios = np.array([run.t / bound for bound, run, _ in batch if run.t is not None])
    return len(ratios) / len(batch), ratios


@pytest.fixture(scope="module")
def table4_planned() -> Run:
    return table4("planned")


def test_table4_planned_is_faster_than_ipng_and_tracking(table4_runs, table4_planned,
                                                         capsys) -> None:
    run = table4_planned
    assert run.contact is not None and run.t_done is not None
    t, rel_speed, bearing, mode_at_contact = run.contact
    with capsys.disabled():
        print(f"\nTable 4, planned : done {run.t_done:.2f} s, contact at {t:.2f} s,"
              f" |Δv| {rel_speed:.2f} m/s, bearing {bearing:+.3f} rad")
    assert mode_at_contact is InterceptionMode.BRAKING  # the closing law brought it in
    assert rel_speed < DELTA_V and abs(bearing) < FLIPPER_HALF_ANGLE
    assert run.peak_wheel_ratio <= 1.0 + 1e-9
    for other in ("ipng", "tracking"):
        assert t < table4_runs[other].contact[0] - 0.5, other
        assert run.t_done < table4_runs[other].t_done, other
    seq = [m for m, _ in run.modes]
    assert seq == [InterceptionMode.PLANNED, InterceptionMode.CLOSING, InterceptionMode.BRAKING,
                   InterceptionMode.DONE]


@pytest.fixture(scope="module")
def receding() -> RecedingApproach:
    return RecedingApproach(LIM, chassis_of(ROBOT), PARAMS)


def test_table4_optimal_closes_in_sooner_than_planned(table4_planned, receding, capsys) -> None:
    """Mode "optimal": the time-optimal approach takes the robot to the closing law's start,
    which then brings the ball in as in mode "planned", within the wheels, sooner."""
    run = table4("optimal", approach=receding)
    assert run.contact is not None and run.t_done is not None
    t, rel_speed, bearing, mode_at_contact = run.contact
    with capsys.disabled():
        print(f"\nTable 4, optimal : done {run.t_done:.2f} s, contact at {t:.2f} s"
              f" (planned {table4_planned.contact[0]:.2f} s), closing from"
              f" {run.first(InterceptionMode.CLOSING):.2f} s")
    assert mode_at_contact is InterceptionMode.BRAKING
    assert rel_speed < DELTA_V and abs(bearing) < FLIPPER_HALF_ANGLE
    assert run.peak_wheel_ratio <= 1.0 + 1e-9
    assert t < table4_planned.contact[0] - 0.3
    assert [m for m, _ in run.modes] == [InterceptionMode.PLANNED, InterceptionMode.CLOSING,
                                         InterceptionMode.BRAKING, InterceptionMode.DONE]


def test_optimal_mode_needs_its_approach_and_hands_a_bounce_to_the_planner(receding) -> None:
    """The receding approach's ball rolls freely: a ball that bounces off a disc before the
    meeting is planned for by mode "planned"'s planner, which predicts the bounce."""
    with pytest.raises(ValueError, match="approach"):
        Interceptor(PARAMS, LIM, mode="optimal")
    with pytest.raises(ValueError, match="approach"):
        Interceptor(PARAMS, LIM, mode="planned", approach=receding)
    robot = RobotState(p=[-2.0, -2.0], theta=0.0, v=[0.0, 0.0], omega=0.0)
    ball = BallState(p=[-1.25, -3.25], v=[0.7, 0.7])
    free = Interceptor(PARAMS, LIM, "optimal", approach=receding).step(robot, ball, T)
    assert free.diagnostics.target == "optimal" and LIM.fits(free.a, free.alpha, 1e-3)
    meeting = free.diagnostics.meeting  # the closing law's start: 0.5 m from the ball then
    ball_then, _ = predict_ball(ball.p, ball.v, free.diagnostics.t_meet, PARAMS.ball)
    assert meeting is not None and np.hypot(*(meeting - ball_then)) == pytest.approx(0.5, abs=0.03)
    disc = (np.array([-1.25, -3.25]) + 0.8 * U45, 0.25)
    bounced = Interceptor(PARAMS, LIM, "optimal", approach=receding).step(robot, ball, T, [disc])
    assert bounced.diagnostics.target not in (None, "optimal")
    assert bounced.diagnostics.meeting is None


def test_optimal_mode_avoids_the_ball_only_where_the_planner_plans(receding) -> None:
    """The receding approach keeps its own clearance from the ball: the avoidance hook is not
    asked while its step is the command; it is inside that clearance, and once mode
    "planned"'s planner takes a tick."""
    calls: list[str | None] = []

    def hold_still(robot: RobotState, ball: BallState, a: np.ndarray, T_: float,
                   approach: np.ndarray) -> np.ndarray:
        calls.append("asked")
        return np.zeros(2)

    robot = RobotState(p=[-2.0, -2.0], theta=0.0, v=[0.0, 0.0], omega=0.0)
    ball = BallState(p=[-1.25, -3.25], v=[0.7, 0.7])
    cmd = Interceptor(PARAMS, LIM, "optimal", avoid=hold_still, approach=receding).step(
        robot, ball, T)
    assert cmd.diagnostics.target == "optimal" and not calls
    assert np.hypot(*cmd.a) > 1.0  # the approach's own first step, not held still
    beside = RobotState(p=ball.p + [0.0, 0.45], theta=-0.75 * math.pi, v=ball.v, omega=0.0)
    cmd = Interceptor(PARAMS, LIM, "optimal", avoid=hold_still, approach=receding).step(
        beside, ball, T)
    # 0.45 m off, inside the 0.47 m: a cold solve from there that cannot keep the meeting
    # exactly hands the tick to the planner, which is avoided
    assert cmd.diagnostics.target != "optimal" and calls
    calls.clear()
    disc = (np.array([-1.25, -3.25]) + 0.8 * U45, 0.25)  # a bounce: the planner plans
    cmd = Interceptor(PARAMS, LIM, "optimal", avoid=hold_still, approach=receding).step(
        robot, ball, T, [disc])
    assert cmd.diagnostics.target != "optimal" and calls
    np.testing.assert_allclose(cmd.a, chassis_acceleration([0.0, 0.0], 0.0, 0.0, robot.v))


def test_table4_planned_with_the_ball_avoided_until_it_is_ahead() -> None:
    """The avoidance hook of figure 12 in mode "planned": the ball is an obstacle
    (`with_ball_as_obstacle`) until the robot is in front of it (capture ready)."""
    avoidance = AvoidanceParams.for_robot(ROBOT)

    def avoid(robot: RobotState, ball: BallState, a: np.ndarray, T_: float,
              d: np.ndarray) -> np.ndarray:
        r = robot.p - ball.p
        ready = r @ d > 0.3 and abs(r @ np.array([-d[1], d[0]])) < r @ d
        obstacles = with_ball_as_obstacle([], ball.p, ball.v, ROBOT.ball_radius_m, ready)
        return avoid_acceleration(robot.p, robot.v, a, obstacles, avoidance, T_).command_world

    ball_p = np.array([-1.0, -3.0]) - PARAMS.d_i_m * U45
    run = simulate(Interceptor(PARAMS, LIM, "planned", avoid=avoid),
                   (-2.0, -2.0, 0.0, 0.0, 0.0, 0.0), ball_p, np.array([0.7, 0.7]),
                   PARAMS.ball.deceleration_m_s2)
    assert run.contact is not None and run.t_done is not None
    _, rel_speed, bearing, mode_at_contact = run.contact
    assert mode_at_contact is InterceptionMode.BRAKING
    assert rel_speed < DELTA_V and abs(bearing) < FLIPPER_HALF_ANGLE
    assert run.peak_wheel_ratio <= 1.0 + 1e-9


@pytest.fixture(scope="module")
def possession_batches() -> dict[str, list[tuple[float, Possession, bool]]]:
    return {mode: _possession_batch(mode, 30) for mode in ("planned", "ipng")}


def test_planned_mode_gains_possession_near_the_bound(possession_batches, capsys) -> None:
    """30 seeded product cases (8 with a bounce), perception-like noise ("estimator"): success
    and time to possession over the bound, planned vs IPNG. The bound is computed on the ball's
    actual path (bounces included), so it is a true lower bound: no ratio below 1."""
    figures = {mode: _figures(batch) for mode, batch in possession_batches.items()}
    with capsys.disabled():
        for mode, (success, r) in figures.items():
            print(f"\npossession / bound, {mode:8s}: success {success:.0%}, median"
                  f" {np.median(r):.2f}, p10 {np.percentile(r, 10):.2f}, p90"
                  f" {np.percentile(r, 90):.2f}, range {r.min():.2f}-{r.max():.2f}")
    planned = possession_batches["planned"]
    success, ratios = figures["planned"]
    assert success >= 0.95
    assert float(ratios.min()) >= 1.0
    # 2.03 when the model let any ball between the flippers' angle in (no tips): the wait for
    # the axis before the tips (CLOSING) costs about 0.5 s per capture and saves the ball.
    # 2.46 before the side choice counted the turn and the hold seated the ball; 2.35 now.
    assert float(np.median(ratios)) < 2.42
    assert float(np.median(ratios)) < float(np.median(figures["ipng"][1])) - 0.1
    assert figures["planned"][0] >= figures["ipng"][0]
    assert all(run.peak_wheel_ratio <= 1.0 + 1e-9 for _, run, _ in planned)  # within limits
    first = [run.first_touch[1] for _, run, _ in planned if run.first_touch is not None]
    with capsys.disabled():
        print(f"first touches, planned: {first.count('pocket')} between the flippers,"
              f" {first.count('tip')} on a tip, {first.count('body')} on the body")
    assert first.count("body") <= 1  # the ball meets the front, through I
    assert sum(b for _, _, b in planned) >= 5  # bounces are in the set


def test_planned_catches_up_a_slow_ball_rolling_away_from_behind() -> None:
    """A ball 0.8 m ahead of a robot at rest, rolling away at 0.4 m/s (at rest in 2.7 s): the
    robot closes on it from behind and has it in 1.3 s, never passing it; met ahead (the side
    choice off) the robot goes round it, knocks it with its side and needs three times longer."""
    outcome = {}
    for chase_rest_s in (PARAMS_PRODUCT.planning.chase_rest_s, 0.0):
        params = dataclasses.replace(PARAMS_PRODUCT, planning=dataclasses.replace(
            PARAMS_PRODUCT.planning, chase_rest_s=chase_rest_s))
        ahead = []

        class Spy(Interceptor):
            def step(self, robot: RobotState, ball: BallState, T_: float) -> InterceptionCommand:
                ahead.append(float(robot.p[0] - ball.p[0]))  # the ball rolls along +x
                return super().step(robot, ball, T_)

        run = simulate_possession(Spy(params, LIM, "planned"), (0.0,) * 6, np.array([0.8, 0.0]),
                                  np.array([0.4, 0.0]), params.ball.deceleration_m_s2, seed=3)
        outcome[chase_rest_s > 0.0] = (run, max(ahead))
    (chased, farthest), (met_ahead, _) = outcome[True], outcome[False]
    assert chased.t is not None and chased.t < 2.0 and chased.bad_touches == 0
    assert farthest < -ROBOT.ball_holding_distance_m + 0.05  # always behind the ball
    assert met_ahead.t is None or met_ahead.t > 2.0 * chased.t
