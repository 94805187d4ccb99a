"""Moving-ball interception (section 4.2): ball model, IPNG, conditioning, λ search, switching.

The closed loop runs on a double-integrator chassis: the command (a, α) is saturated in wheel
space with `saturate` at α^a_MAX = 22 rad/s², wheel speeds at ω^a_MAX = 30 rad/s, integrated in
substeps of the navigation period; the ball follows the model of 4.1 (an independent copy here)
and, once it touches the robot's front (distance R_f), is held there.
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
from mermaid_lite.config import BallConfig, RobotConfig, TimingConfig
from primitives.interception import (
    BallModel,
    BallState,
    InterceptionCommand,
    InterceptionMode,
    InterceptionParams,
    Interceptor,
    RobotState,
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
    predict_ball,
    track_interception_point,
)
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


def simulate(ic: Interceptor, robot0: tuple[float, ...], ball_p: np.ndarray, ball_v: np.ndarray,
             c: float, t_max: float = 15.0, ghost: bool = False, substeps: int = 4,
             stop_at: InterceptionMode = InterceptionMode.DONE) -> Run:
    """Closed loop from robot0 = (x, y, θ, v_x, v_y, ω) (world) until `stop_at` or t_max."""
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
        cmd = ic.step(robot, BallState(p=bp, v=bv, a=ba), T)
        run.steps.append((t, cmd, robot))
        if not run.modes or run.modes[-1][0] is not cmd.mode:
            run.modes.append((cmd.mode, t))
        if cmd.mode is InterceptionMode.DONE and run.t_done is None:
            run.t_done = t
        if cmd.mode is stop_at:
            break
        wheels = LIM.wheel_accelerations(cmd.a, cmd.alpha)
        run.peak_wheel_ratio = max(run.peak_wheel_ratio,
                                   float(np.max(np.abs(wheels))) / LIM.alpha_max_rad_s2)
        sat = saturate(LIM.linear_wheels(cmd.a), LIM.angular_wheels(cmd.alpha),
                       LIM.alpha_max_rad_s2, "none")
        a, al = sat.k_linear * cmd.a, sat.k_angular * cmd.alpha
        for _ in range(substeps):
            v, om = v + a * dt, om + al * dt
            spd = saturate(LIM.linear_wheels(v), LIM.angular_wheels(om), LIM.omega_max_rad_s,
                           "none")
            v, om = spd.k_linear * v, spd.k_angular * om
            p = p + B(th + 0.5 * om * dt) @ v * dt
            th += om * dt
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


def table4(mode: str, params: InterceptionParams = PARAMS, **kw: object) -> Run:
    """Table 4: robot (-2, -2, 0) at rest; I starts at (-1, -3); v_B = (0.7, 0.7) m/s."""
    ball_p = np.array([-1.0, -3.0]) - params.d_i_m * U45  # ERRATA 8
    ic = Interceptor(params, LIM, mode)  # type: ignore[arg-type]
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

    def hold_still(robot: RobotState, ball: BallState, a: np.ndarray, T_: float) -> np.ndarray:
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
