"""The time-optimal interception (`primitives.intercept_optimal`) against closed forms and the bound,
and its receding-horizon approach."""

from __future__ import annotations

import dataclasses
import math

import msgspec
import numpy as np
import pytest

from mermaid_lite.config import BallConfig, RobotConfig
from mermaid_lite.experiments import SCENARIOS
from mermaid_lite.chassis import chassis_of
from primitives.intercept_planning import KeepOut
from primitives.intercept_optimal import (Chassis, InterceptionOCP, Optimum, RecedingApproach,
                                          RecedingParams, time_optimal_interception)
from mermaid_lite.scenario import load_scenario
from primitives.interception import (BallState, InterceptionParams, RobotState, min_intercept_time,
                                     predict_ball)
from primitives.kinematics import B
from primitives.limits import WheelLimits

ROBOT = RobotConfig()
LIM = WheelLimits.from_robot(ROBOT)
PARAMS = InterceptionParams.from_config(ROBOT, BallConfig())
BALL_AHEAD = np.array([2.0, 0.0])  # at rest, 2 m ahead of a robot at the origin


@pytest.fixture(scope="module")
def chassis() -> Chassis:
    return chassis_of(load_scenario(SCENARIOS / "intercept_table4.toml").robot)


def _to_ball_at_rest(theta: float, chassis: Chassis) -> Optimum:
    return time_optimal_interception(np.zeros(2), theta, np.zeros(2), BALL_AHEAD, np.zeros(2),
                                     LIM, chassis, PARAMS, t_guess=2.0)


def test_the_chassis_is_the_worlds(chassis) -> None:
    assert chassis.mass_kg == pytest.approx(ROBOT.mass_kg)
    assert 0.1 < chassis.yaw_inertia_kg_m2 < 2.0  # 22.8 kg within the 0.25 m body
    assert chassis.torque_nm == ROBOT.max_wheel_torque_nm


def test_a_ball_ahead_is_met_no_later_than_bang_bang_along_the_axis_nor_before_the_bound(
        chassis) -> None:
    """Facing a ball at rest: accelerating and braking along the robot's x axis at the wheels'
    limit there (r α^a_MAX / max |J_i1|, 2.54 m/s²; the torque allows 2.98) is feasible, so the
    optimum is no later; the bound (best case in every direction) is no later than it."""
    opt = _to_ball_at_rest(0.0, chassis)
    a_x = LIM.r_m * LIM.alpha_max_rad_s2 / float(np.max(np.abs(LIM.J[:, 0])))
    along_axis = 2.0 * math.sqrt((BALL_AHEAD[0] - PARAMS.d_i_m) / a_x)
    bound = min_intercept_time(RobotState(p=np.zeros(2), theta=0.0, v=np.zeros(2), omega=0.0),
                               BallState(p=BALL_AHEAD, v=np.zeros(2)), LIM, PARAMS)
    assert bound - 0.02 <= opt.t_s <= along_axis + 0.01
    head = np.array([math.cos(opt.headings[-1]), math.sin(opt.headings[-1])])
    assert np.hypot(*(opt.positions[-1] + PARAMS.d_i_m * head - BALL_AHEAD)) <= 0.031
    assert np.hypot(*opt.velocities[-1]) <= 0.101


def test_turning_to_face_the_ball_costs_time(chassis) -> None:
    """Facing away, the robot must turn through π on the way: later than facing the ball, but
    no later than turning first, in place at the wheels' acceleration limit (r α^a_MAX / L),
    and going after."""
    facing, away = _to_ball_at_rest(0.0, chassis), _to_ball_at_rest(math.pi, chassis)
    alpha = LIM.r_m * LIM.alpha_max_rad_s2 / float(LIM.J[0, 2])
    assert facing.t_s + 0.05 < away.t_s <= facing.t_s + 2.0 * math.sqrt(math.pi / alpha)
    to_ball = BALL_AHEAD - away.positions[-1]
    off = math.remainder(away.headings[-1] - math.atan2(to_ball[1], to_ball[0]), 2 * math.pi)
    assert abs(off) <= math.asin(PARAMS.position_tol_m / PARAMS.d_i_m) + 1e-3


def test_the_motor_torque_limits_the_acceleration(chassis) -> None:
    """A quarter of the torque: the force binds, not the wheels' acceleration limit; with every
    wheel's rim force τ / r in the same direction (more than three wheels 120° apart can give)
    |a| ≤ 3 τ / (r m), and the time is no less than bang-bang at that."""
    weak = dataclasses.replace(chassis, torque_nm=chassis.torque_nm / 4)
    opt = _to_ball_at_rest(0.0, weak)
    a_force = 3.0 * weak.torque_nm / LIM.r_m / chassis.mass_kg  # best direction, all 3 wheels
    gap = BALL_AHEAD[0] - PARAMS.d_i_m - PARAMS.position_tol_m
    assert opt.t_s >= 2.0 * math.sqrt(gap / a_force) - 0.01
    assert opt.t_s > _to_ball_at_rest(0.0, chassis).t_s * 1.5


def test_a_warm_solve_from_one_period_along_the_solution_keeps_the_meeting(chassis) -> None:
    """Table 4's start: moved one 40 ms period along its own solution (and the ball rolled on),
    the problem built once solves again warm in a few iterations, to the same meeting time."""
    ocp = InterceptionOCP(LIM, chassis, PARAMS, intervals=20)
    p_b, v_b = np.array([-1.2475, -3.2475]), np.array([0.7, 0.7])
    cold = ocp.solve(np.array([-2.0, -2.0]), 0.0, np.zeros(2), p_b, v_b, t_guess=2.0)
    h = 0.04
    at = [np.interp(h, cold.times, cold.positions[:, i]) for i in range(2)]
    v = [np.interp(h, cold.times, cold.velocities[:, i]) for i in range(2)]
    path, speed = predict_ball(p_b, v_b, np.array([h]), PARAMS.ball)
    warm = ocp.solve(np.array(at), float(np.interp(h, cold.times, cold.headings)), np.array(v),
                     path[0], speed[0], t_guess=2.0, warm=True,
                     omega=float(np.interp(h, cold.times, cold.yaw_rates)))
    assert warm.t_s + h == pytest.approx(cold.t_s, abs=0.02)
    assert warm.iterations < cold.iterations / 3


def test_a_meeting_with_a_closing_speed_ends_moving_at_the_ball_along_the_axis(chassis) -> None:
    """The start of a closing law: the ball at rest 0.5 m ahead of the robot's centre at the
    end, the robot closing on it at 0.35 m/s along its axis (within velocity_tol_m_s)."""
    params = dataclasses.replace(PARAMS, d_i_m=0.5)
    opt = InterceptionOCP(LIM, chassis, params, intervals=20, closing_m_s=0.35).solve(
        np.zeros(2), 0.0, np.zeros(2), BALL_AHEAD, np.zeros(2), t_guess=2.0)
    head = np.array([math.cos(opt.headings[-1]), math.sin(opt.headings[-1])])
    assert np.hypot(*(opt.positions[-1] + 0.5 * head - BALL_AHEAD)) <= PARAMS.position_tol_m + 1e-3
    assert np.hypot(*(opt.velocities[-1] - 0.35 * head)) <= PARAMS.velocity_tol_m_s + 1e-3
    assert opt.velocities[-1] @ head > 0.2  # moving on towards the ball


def test_the_receding_approach_fits_the_wheels_keeps_its_meeting_and_meets_without_turning(
        chassis) -> None:
    """Table 4's start, ten periods along its own solution: every command (the first
    interval's a_R and α) fits the wheels, the meeting time predicted holds whichever turn the
    heading is given in, warm solves are a few iterations, and the closing law's start is met facing the ball, closing at the share
    of the closing curve asked for, turning slower than the tolerance."""
    receding = RecedingParams()
    approach = RecedingApproach(LIM, chassis, PARAMS, receding)
    p, theta, v, omega = np.array([-2.0, -2.0]), 0.0, np.zeros(2), 0.0
    p_b, v_b = np.array([-1.2475, -3.2475]), np.array([0.7, 0.7])
    meetings, h = [], 0.04
    for k in range(10):
        # The heading as localisation gives it, wrapped: here a turn more at every tick.
        step = approach.step(RobotState(p=p, theta=theta + 2.0 * math.pi * k, v=v, omega=omega),
                             BallState(p=p_b, v=v_b), h)
        assert step is not None
        assert LIM.fits(step.a_robot, step.alpha, rel_slack=1e-3)
        if k > 0:
            assert step.path.iterations <= 20
        meetings.append(k * h + step.t_meet)
        opt, seen = step.path, (p_b, v_b)
        p = np.array([np.interp(h, opt.times, opt.positions[:, i]) for i in range(2)])
        v = np.array([np.interp(h, opt.times, opt.velocities[:, i]) for i in range(2)])
        theta = float(np.interp(h, opt.times, opt.headings))
        omega = float(np.interp(h, opt.times, opt.yaw_rates))
        path, speed = predict_ball(p_b, v_b, np.array([h]), PARAMS.ball)
        p_b, v_b = path[0], speed[0]
    assert max(meetings) - min(meetings) < 0.03
    head = np.array([math.cos(opt.headings[-1]), math.sin(opt.headings[-1])])
    ball_end, ball_v = predict_ball(*seen, np.array([opt.t_s]), PARAMS.ball)
    assert np.hypot(*(opt.positions[-1] + receding.ahead_m * head - ball_end[0])) <= (
        receding.position_tol_m + 1e-3)
    assert (opt.velocities[-1] - ball_v[0]) @ head == pytest.approx(approach.closing_m_s,
                                                                    abs=0.1)
    assert abs(opt.yaw_rates[-1]) <= receding.yaw_rate_tol_rad_s + 1e-3
    np.testing.assert_allclose(step.side, -head)


def test_a_rolling_ball_is_met_from_the_side_it_rolls_to_and_a_slow_one_from_any(chassis) -> None:
    """A ball rolling away from the robot faster than side_speed_m_s is met from within
    side_max_rad of the side it rolls towards (the robot goes round it). A slower one, almost
    at rest, is met from the robot's own side, behind it, at once: held to the side it rolls
    to, the robot would wait there until the ball stops."""
    receding = RecedingParams()
    approach = RecedingApproach(LIM, chassis, PARAMS, receding)
    robot = RobotState(p=[-1.5, 0.0], theta=0.0, v=[0.0, 0.0], omega=0.0)
    step = approach.step(robot, BallState(p=[0.0, 0.0], v=[0.5, 0.0]), 0.04)
    assert step is not None  # step.side: from the ball to the robot at the meeting
    assert step.side[0] >= math.cos(receding.side_max_rad) - 1e-2
    slow = 0.14
    assert slow < receding.side_speed_m_s
    approach = RecedingApproach(LIM, chassis, PARAMS, receding)
    robot = RobotState(p=[-0.8, 0.0], theta=0.0, v=[0.0, 0.0], omega=0.0)
    step = approach.step(robot, BallState(p=[0.0, 0.0], v=[slow, 0.0]), 0.04)
    assert step is not None and step.side[0] <= -0.9
    assert step.t_meet < slow / PARAMS.ball.deceleration_m_s2 - 0.2


def test_the_receding_approach_goes_round_an_obstacle_in_its_way_and_stays_in_the_field(
        chassis) -> None:
    """A ball at rest 9 cm beyond an obstacle that lies between it and the robot (batch run
    89): the problem keeps the robot's centre out of the obstacle grown by the robot's radius
    and a margin at every node, so its path is the command (mode "planned"'s planner would
    take a path into it and spin the robot); near a wall it keeps the robot inside it. Without
    the keep-out the shortest path runs through the obstacle. A rolling ball, held to its
    side, is met regardless (its way to an obstacle is a bounce, mode "planned"'s planner's)."""
    ball = BallState(p=[0.0, 0.0], v=[0.0, 0.0])
    robot = RobotState(p=[-1.6, 0.0], theta=0.0, v=[0.0, 0.0], omega=0.0)
    keep_out = KeepOut(np.array([3.0, 3.0]), ((np.array([-0.45, 0.0]), 0.57),))
    free = RecedingApproach(LIM, chassis, PARAMS, RecedingParams(keep_out_discs=0)).step(
        robot, ball, 0.04)
    assert free is not None and float(np.max(keep_out.excess(free.path.positions))) > 0.3
    step = RecedingApproach(LIM, chassis, PARAMS).step(robot, ball, 0.04, keep_out)
    assert step is not None
    assert float(np.max(keep_out.excess(step.path.positions[1:]))) < 1e-3
    assert step.t_meet > free.t_meet  # going round costs time
    robot = RobotState(p=[0.0, 0.0], theta=0.0, v=[1.2, 0.0], omega=0.0)  # towards a wall
    ball = BallState(p=[0.0, -1.0], v=[0.0, 0.0])
    free = RecedingApproach(LIM, chassis, PARAMS, RecedingParams(keep_out_discs=0)).step(
        robot, ball, 0.04)
    walled = RecedingApproach(LIM, chassis, PARAMS).step(robot, ball, 0.04,
                                                         KeepOut(np.array([0.35, 3.0])))
    assert free is not None and float(np.max(free.path.positions[:, 0])) > 0.5
    assert walled is not None and float(np.max(walled.path.positions[:, 0])) <= 0.35 + 1e-3
    robot = RobotState(p=[-1.5, 0.0], theta=0.0, v=[0.0, 0.0], omega=0.0)
    blocked = KeepOut(None, ((np.zeros(2), 0.6),))  # no meeting outside it
    at_rest = BallState(p=[0.0, 0.0], v=[0.0, 0.0])
    rolling = BallState(p=[0.0, 0.0], v=[0.6, 0.0])
    assert RecedingApproach(LIM, chassis, PARAMS).step(robot, at_rest, 0.04, blocked) is None
    assert RecedingApproach(LIM, chassis, PARAMS).step(robot, rolling, 0.04, blocked) is not None
    # Warm, a slow ball's meeting must be kept too: blocked, the last plan goes on (stale),
    # no fresh one that misses it.
    approach = RecedingApproach(LIM, chassis, PARAMS)
    first = approach.step(robot, at_rest, 0.04)
    assert first is not None
    then = approach.step(robot, at_rest, 0.04, blocked)
    assert then is not None and then.path is first.path


def test_a_receding_solve_keeps_the_hard_meeting_where_it_can(chassis) -> None:
    """The receding problem's soft meeting is an exact penalty: from Table 4's start, where
    the meeting can be kept, it finds the hard problem's time and misses nothing."""
    params = dataclasses.replace(PARAMS, d_i_m=0.5)
    kwargs = dict(intervals=12, closing_m_s=0.35, clearance_m=0.47, yaw_rate_tol_rad_s=0.3,
                  side_max_rad=math.pi / 4)
    start = (np.array([-2.0, -2.0]), 0.0, np.zeros(2), np.array([-1.2475, -3.2475]),
             np.array([0.7, 0.7]))
    hard = InterceptionOCP(LIM, chassis, params, **kwargs).solve(*start, t_guess=2.0)
    soft = InterceptionOCP(LIM, chassis, params, receding=True, **kwargs).solve(*start,
                                                                               t_guess=2.0)
    assert soft.t_s == pytest.approx(hard.t_s, abs=0.02)
    assert float(np.max(soft.miss)) < 1e-3 and not np.any(hard.miss)


def test_a_chassis_that_lags_its_commands_gets_a_fresh_plan_every_tick(chassis) -> None:
    """Batch run 81: the robot faces away from a ball crossing at 2.9 m/s and must turn
    round at 3 rad/s on the way. A chassis that follows the commands 50 ms late falls behind
    the plan; with a hard meeting the warm solve then found the problem infeasible at 21 of the
    ticks and the robot went on along a stale plan. Every tick now plans afresh from where the
    robot is, and it reaches the meeting's distance (the closing law's start) in time."""
    params = InterceptionParams.from_config(ROBOT, BallConfig(rolling_resistance=0.015))
    approach = RecedingApproach(LIM, chassis, params)
    theta, omega = -0.8127, 0.0
    p, v = np.array([5.3345, -0.3014]), B(theta) @ np.array([-0.09, 0.0975])
    p_b, v_b = np.array([1.098, 2.5711]), np.array([2.3418, -1.6722])
    v_set, omega_set, h, tau = v.copy(), omega, 0.04, 0.05
    first = None
    for k in range(80):
        if np.hypot(*(p - p_b)) <= approach.meeting_m:
            break
        step = approach.step(RobotState(p=p, theta=theta, v=v, omega=omega),
                             BallState(p=p_b, v=v_b), h)
        assert step is not None and step.t_meet == pytest.approx(step.path.t_s)  # fresh
        first = first if first is not None else step.t_meet
        a_world = B(theta) @ step.a_robot + omega * np.array([-v[1], v[0]])
        for _ in range(4):  # 10 ms: the set-point takes the command, the chassis lags it
            v_set, omega_set = v_set + 0.01 * a_world, omega_set + 0.01 * step.alpha
            v, omega = v + 0.01 / tau * (v_set - v), omega + 0.01 / tau * (omega_set - omega)
            p, theta = p + 0.01 * v, theta + 0.01 * omega
        path, speed = predict_ball(p_b, v_b, np.array([h]), params.ball)
        p_b, v_b = path[0], speed[0]
    assert np.hypot(*(p - p_b)) <= approach.meeting_m
    assert k * h <= first + 0.25


def test_a_robot_with_a_ball_handler_meets_a_rolling_ball_from_farther_round() -> None:
    handler = msgspec.structs.replace(ROBOT, ball_handler_speed_m_s=1.0)
    with_handler = InterceptionParams.from_config(handler, BallConfig())
    assert RecedingParams.for_interception(PARAMS) == RecedingParams()
    assert RecedingParams.for_interception(with_handler).side_max_rad == pytest.approx(
        math.pi / 2)


@pytest.mark.parametrize("field, value", [("keep_out_discs", -1), ("side_speed_m_s", 0.0),
                                          ("wheel_share", 1.5), ("miss_budget_s", 0.0)])
def test_receding_params_name_the_bad_field(field, value) -> None:
    with pytest.raises(ValueError, match=field):
        RecedingParams(**{field: value})
