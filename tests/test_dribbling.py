"""Dribbling (section 4.3): object controller, constraint geometry, gate, limits, Table 5.

The closed-loop tests run a small planar contact world (`ContactWorld`): the robot is a double
integrator in wheel space whose accelerations are limited with `saturate`, the ball a point
mass with rolling friction C_rr g, and the contact unilateral: the front face (R_f from the
centre along the heading, ±flipper gap/2 laterally) can only push the ball, the flippers keep it
from leaving sideways, and the rest of the chassis is a disc of radius R_f the ball cannot enter.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from actuators.saturation import saturate
from mermaid_lite.config import BallConfig, RobotConfig
from primitives.dribbling import (
    DIRECTION_SIGNIFICANCE,
    EXACT,
    PLAN_SHARE,
    BallState,
    ControlInputs,
    ControlParts,
    DribbleCommand,
    Dribbler,
    DribbleParams,
    RobotState,
    admissible_ball_motion,
    between_flippers,
    coast_standoff,
    constraint_errors,
    constraint_jacobian,
    control_parts,
    filter_direction,
    force_noise,
    limit_to_wheels,
    object_force,
    object_pole,
    orbit_limits,
    place_pole,
    plan_fits,
    push_enabled,
    traction_rate,
    wheel_bounds,
)
from primitives.kinematics import B, wheel_jacobian, wrap_angle

ROBOT, BALL = RobotConfig(), BallConfig()
PARAMS = DribbleParams()
LIMITS = admissible_ball_motion(ROBOT, BALL, PARAMS.design)
R_F = ROBOT.ball_holding_distance_m
J = wheel_jacobian(ROBOT.wheel_angles_rad, ROBOT.wheel_distance_m)
RW = ROBOT.wheel_radius_m
ACC_MAX, SPEED_MAX = ROBOT.max_wheel_accel_rad_s2, ROBOT.max_wheel_speed_rad_s
MU = BALL.rolling_resistance * 9.81  # rolling friction deceleration (m/s²)
T_NAV = 0.04  # navigation period (s), configs/timing.toml
DT = 0.002  # physics step (s)
J2 = np.array([[0.0, -1.0], [1.0, 0.0]])
T_F = PARAMS.force_threshold_rad


def u(theta: float) -> np.ndarray:
    return np.array([math.cos(theta), math.sin(theta)])


# ---------------------------------------------------------------------------------------------
# Models


def ball_step(p: np.ndarray, v: np.ndarray, f: np.ndarray, dt: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """The ball (4.1)-(4.2) under force f (N) for dt: Coulomb rolling friction, sticking at rest."""
    speed = float(np.linalg.norm(v))
    a_f = f / BALL.mass_kg
    if speed < 1e-12:
        n = float(np.linalg.norm(a_f))
        if n <= MU:
            return p, np.zeros(2)
        a = a_f - MU * a_f / n
    else:
        a = a_f - MU * v / speed
    v_new = v + a * dt
    if speed > 0.0 and float(v_new @ v) < 0.0 and float(np.linalg.norm(a_f)) <= MU:
        v_new = np.zeros(2)  # friction stopped it within the step
    return p + 0.5 * (v + v_new) * dt, v_new


@dataclass
class ContactWorld:
    """Robot (pose, robot-frame twist) and ball (position, velocity) with unilateral contact."""

    p: np.ndarray
    theta: float
    v_R: np.ndarray
    omega: float
    p_b: np.ndarray
    v_b: np.ndarray
    peak_wheel_speed: float = 0.0

    @classmethod
    def at(cls, pose: tuple[float, float, float], ball: tuple[float, float]) -> ContactWorld:
        return cls(np.array(pose[:2], dtype=float), float(pose[2]), np.zeros(2), 0.0,
                   np.array(ball, dtype=float), np.zeros(2))

    def robot_state(self) -> RobotState:
        v = B(self.theta) @ self.v_R
        return RobotState(np.array([*self.p, self.theta]), np.array([*v, self.omega]))

    def ball_state(self) -> BallState:
        return BallState(self.p_b.copy(), self.v_b.copy())

    def step(self, a: np.ndarray, T: float) -> None:
        """Hold the robot-frame acceleration command a for T, in physics steps of DT."""
        n = round(T / DT)
        assert abs(n * DT - T) < 1e-9, "the control period must be a whole number of steps"
        sat = saturate(J[:, :2] @ a[:2] / RW, J[:, 2] * a[2] / RW, ACC_MAX, "none")
        a_eff = np.linalg.solve(J, RW * sat.wheels)
        for _ in range(n):
            self.v_R = self.v_R + a_eff[:2] * DT
            self.omega += a_eff[2] * DT
            wheels = J @ np.array([*self.v_R, self.omega]) / RW
            self.peak_wheel_speed = max(self.peak_wheel_speed, float(np.max(np.abs(wheels))))
            self.p = self.p + B(self.theta + 0.5 * self.omega * DT) @ self.v_R * DT
            self.theta += self.omega * DT
            self.p_b, self.v_b = ball_step(self.p_b, self.v_b, np.zeros(2), DT)
            self._contact()

    def _contact(self) -> None:
        """Resolve the ball against the front face, the flippers and the chassis (robot ≫ ball)."""
        Bt = B(self.theta)
        half_gap = ROBOT.flipper_gap_m / 2.0
        slack = max(0.0, half_gap - BALL.radius_m)  # lateral play between the flippers
        flipper_end = ROBOT.chassis_apothem_m + ROBOT.flipper_length_m
        rel = self.p_b - self.p
        d = Bt.T @ rel
        v_point = Bt @ self.v_R + self.omega * (J2 @ rel)  # chassis velocity at the ball centre
        if 0.0 < d[0] < R_F and abs(d[1]) <= half_gap:  # front face: push out along x
            n = Bt[:, 0]
            self.p_b = self.p_b + n * (R_F - d[0])
            closing = float((self.v_b - v_point) @ n)
            if closing < 0.0:
                self.v_b = self.v_b - closing * n
        d = Bt.T @ (self.p_b - self.p)
        if ROBOT.chassis_apothem_m <= d[0] <= flipper_end and slack < abs(d[1]) <= half_gap:
            side = Bt[:, 1]  # flippers: back into the channel, no outward relative velocity
            self.p_b = self.p_b - side * (d[1] - math.copysign(slack, d[1]))
            outward = float((self.v_b - v_point) @ side)
            if slack == 0.0 or outward * d[1] > 0.0:
                self.v_b = self.v_b - outward * side
        rel = self.p_b - self.p
        dist = float(np.linalg.norm(rel))
        d = Bt.T @ rel
        in_channel = d[0] > 0.0 and abs(d[1]) <= half_gap
        if dist < R_F and not in_channel:  # the rest of the chassis
            n = rel / dist
            self.p_b = self.p + n * R_F
            closing = float((self.v_b - v_point) @ n)
            if closing < 0.0:
                self.v_b = self.v_b - closing * n


@dataclass
class Run:
    t: np.ndarray
    ball: np.ndarray  # (n, 2) m
    ball_speed: np.ndarray
    distance: np.ndarray  # ‖p_r - p_b‖ in the world (m)
    bearing: np.ndarray  # wrap(θ - direction robot->ball) in the world (rad)
    pushing: np.ndarray
    commands: list[DribbleCommand]
    peak_wheel_accel: float  # commanded, rad/s²
    peak_wheel_speed: float  # reached, rad/s


def dribble(pose: tuple[float, float, float], ball: tuple[float, float],
            goal: tuple[float, float], t_end: float, T: float = T_NAV,
            noise_seed: int | None = None) -> Run:
    """The dribbler in the contact world; with `noise_seed`, fed the ball with white noise of
    PARAMS.noise (the distance's σ on the position, the velocity's on the velocity)."""
    world = ContactWorld.at(pose, ball)
    dribbler = Dribbler(ROBOT, BALL, PARAMS)
    rng = None if noise_seed is None else np.random.default_rng(noise_seed)
    rows, commands, peak_acc = [], [], 0.0
    for n in range(round(t_end / T)):
        seen = world.ball_state()
        if rng is not None:
            seen = BallState(seen.position + rng.normal(0.0, PARAMS.noise.distance_m, 2),
                             seen.velocity + rng.normal(0.0, PARAMS.noise.ball_velocity_m_s, 2))
        cmd = dribbler.step(world.robot_state(), seen, np.array(goal), T)
        peak_acc = max(peak_acc, float(np.max(np.abs(J @ cmd.acceleration / RW))))
        commands.append(cmd)
        world.step(cmd.acceleration, T)
        rel = world.p_b - world.p
        rows.append(((n + 1) * T, *world.p_b, float(np.linalg.norm(world.v_b)),
                     float(np.linalg.norm(rel)),
                     wrap_angle(world.theta - math.atan2(rel[1], rel[0])), cmd.pushing))
    a = np.array(rows)
    return Run(a[:, 0], a[:, 1:3], a[:, 3], a[:, 4], a[:, 5], a[:, 6] > 0.5, commands,
               peak_acc, world.peak_wheel_speed)


def longest_true_s(mask: np.ndarray, T: float) -> float:
    longest = count = 0
    for m in mask:
        count = count + 1 if m else 0
        longest = max(longest, count)
    return longest * T


# ---------------------------------------------------------------------------------------------
# Admissible ball motion


def test_admissible_motion_of_the_omnisocrob() -> None:
    """v_max = (0.8·2.2 - 1·0.5 - 0.4)/1 = 0.86 m/s (acceleration-bound), F_max = 0.246 N."""
    assert LIMITS.rim_lever_m == pytest.approx(0.5)
    assert LIMITS.v_max_m_s == pytest.approx(0.86)
    assert LIMITS.f_max_n == pytest.approx(0.45 * (0.4 + 0.015 * 9.81))
    print(f"\nadmissible ball speed {LIMITS.v_max_m_s:.3f} m/s, acceleration "
          f"{LIMITS.a_max_m_s2:.2f} m/s², pushing force {LIMITS.f_max_n:.3f} N")


def _wheels_while_dribbling(psi: float, chi: float, omega: float, omega_dot: float,
                            theta: float = 0.3, h: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
    """Wheel speeds and accelerations (rad/s, rad/s²) from p_r = p_b - R_f u(θ), by differences.

    The ball moves at v_max along ψ and accelerates at a_max along χ; the robot orbits it at ω
    with ω̇. Independent of the derivation in the module: only kinematics and d(v^R)/dt.
    """
    v_b, a_b = LIMITS.v_max_m_s * u(psi), LIMITS.a_max_m_s2 * u(chi)

    def twist(t: float) -> np.ndarray:
        th = theta + omega * t + 0.5 * omega_dot * t * t
        w = omega + omega_dot * t
        p_dot = (v_b + a_b * t) + R_F * w * np.array([math.sin(th), -math.cos(th)])
        return np.array([*(B(th).T @ p_dot), w])

    return J @ twist(0.0) / RW, J @ ((twist(h) - twist(-h)) / (2 * h)) / RW


def test_admissible_motion_keeps_the_wheels_within_the_margin_and_is_tight() -> None:
    """At v_max, orbiting at ω_turn with ω̇ = α_turn, ball accelerating at a_max: all fit."""
    design = PARAMS.design
    angles = np.linspace(-math.pi, math.pi, 24, endpoint=False)
    peak_speed = peak_accel = 0.0
    for psi in angles:
        for chi in angles:
            for sw in (-1.0, 1.0):
                for sa in (-1.0, 1.0):
                    speeds, accels = _wheels_while_dribbling(
                        psi, chi, sw * design.turn_rate_rad_s, sa * design.turn_accel_rad_s2)
                    peak_speed = max(peak_speed, float(np.max(np.abs(speeds))))
                    peak_accel = max(peak_accel, float(np.max(np.abs(accels))))
    speed_budget = design.wheel_margin * SPEED_MAX
    accel_budget = design.wheel_margin * ACC_MAX
    assert peak_accel <= accel_budget * (1 + 1e-6)
    assert peak_speed <= speed_budget * (1 + 1e-6)
    assert peak_accel >= 0.98 * accel_budget  # the binding bound is reached: v_max is not lax


def test_orbit_round_a_ball_at_rest_is_traction_bound() -> None:
    """At rest the wheel speeds would allow 4.8 rad/s; the chassis' acceleration a_max +
    R_f α_turn + R_f ω² must fit the rim budget like any other: 1.88 rad/s. At v_max the
    design's (ω_turn, α_turn) is still left."""
    design = PARAMS.design
    rim_accel = design.wheel_margin * RW * ACC_MAX
    omega, alpha = orbit_limits(LIMITS, design, ROBOT, 0.0)
    assert omega == pytest.approx(traction_rate(LIMITS, design, ROBOT))
    assert omega == pytest.approx(1.88, abs=0.005)
    assert LIMITS.a_max_m_s2 + R_F * design.turn_accel_rad_s2 + R_F * omega**2 == pytest.approx(
        rim_accel)
    assert alpha == pytest.approx((rim_accel - LIMITS.a_max_m_s2) / LIMITS.rim_lever_m)
    omega_v, alpha_v = orbit_limits(LIMITS, design, ROBOT, LIMITS.v_max_m_s)
    assert omega_v >= design.turn_rate_rad_s - 1e-9
    assert alpha_v >= design.turn_accel_rad_s2 - 1e-9


# ---------------------------------------------------------------------------------------------
# Object controller (4.24)-(4.28), on the ball model alone


def object_only(e0: np.ndarray, t_end: float, T: float, v0: np.ndarray | None = None,
                lambda_max: float = PARAMS.lambda_max_rad_s) -> dict[str, np.ndarray]:
    """The ball driven by u of (4.25) (any direction: no robot), λ placed every period."""
    goal = np.array([1.0, -2.0])
    p, v = goal + e0, np.zeros(2) if v0 is None else v0.copy()
    lam: float | None = None
    ts, es, vs, fs, lams = [], [], [], [], []
    for n in range(round(t_end / T)):
        lam = place_pole(lam, p - goal, v, LIMITS, lambda_max)
        f = object_force(p, v, goal, lam, BALL, PARAMS.friction_speed_m_s)
        ts.append(n * T), es.append(p - goal), vs.append(v.copy()), fs.append(f), lams.append(lam)
        if np.linalg.norm(p - goal) < 1e-3 and np.linalg.norm(v) < 1e-3:
            break  # settled (the rest is friction noise at the micrometre scale)
        sub = max(1, round(T / 0.001))
        for _ in range(sub):
            p, v = ball_step(p, v, f, T / sub)
    return {k: np.array(x) for k, x in
            dict(t=ts, e=es, v=vs, f=fs, lam=lams).items()}


@pytest.mark.parametrize("direction", [0.0, 2.0, -2.5])
def test_short_step_is_the_critically_damped_response(direction: float) -> None:
    """Within the limits λ = λ_max throughout, and e(t) = e0 (1 + λt) e^{-λt} (4.28)."""
    e0 = 0.3 * u(direction)
    run = object_only(e0, t_end=8.0, T=0.002)
    lam = PARAMS.lambda_max_rad_s
    assert np.all(run["lam"] == lam)
    t = run["t"][:, None]
    expected = e0 * (1.0 + lam * t) * np.exp(-lam * t)
    # Until the ball slows below v_eps, where friction loses its direction (and the dribbler
    # has long declared the ball arrived).
    rolling = np.linalg.norm(run["v"], axis=1) >= PARAMS.friction_speed_m_s
    rolling[0] = True
    last = int(np.flatnonzero(rolling)[-1])
    assert np.max(np.abs(run["e"][: last + 1] - expected[: last + 1])) < 3e-4
    assert np.linalg.norm(run["e"][last]) < PARAMS.goal_tolerance_m
    assert np.linalg.norm(run["e"][-1]) < 0.01


@pytest.mark.parametrize("distance", [0.3, 4.3, 12.0])
@pytest.mark.parametrize("direction", [0.0, 2.2])
def test_step_never_overshoots_exceeds_the_limits_or_pulls(distance: float, direction: float
                                                          ) -> None:
    e0 = distance * u(direction)
    run = object_only(e0, t_end=40.0, T=T_NAV)
    along = run["e"] @ u(direction)
    # The dribbler's regime: until the ball is within the goal tolerance.
    far = np.linalg.norm(run["e"], axis=1) > PARAMS.goal_tolerance_m
    assert np.min(along) > -1e-3  # never crosses the goal
    assert np.all(np.diff(np.linalg.norm(run["e"], axis=1)[far]) <= 1e-9)  # monotone approach
    assert np.linalg.norm(run["e"][-1]) < 0.01
    assert np.max(np.linalg.norm(run["v"], axis=1)) <= LIMITS.v_max_m_s
    assert np.max(np.linalg.norm(run["f"], axis=1)) <= LIMITS.f_max_n * (1 + 1e-9)
    # The force always pushes the ball towards the goal: the robot never has to change sides.
    assert np.min(run["f"][far] @ -u(direction)) >= 0.0


@settings(max_examples=60, deadline=None)
@given(st.floats(0.05, 15.0), st.floats(-math.pi, math.pi), st.floats(0.0, 1.0),
       st.floats(-math.pi, math.pi))
def test_placed_pole_plans_within_the_limits(d: float, a: float, s: float, b: float) -> None:
    e0, v0 = d * u(a), s * LIMITS.v_max_m_s * u(b)
    lam, pushes = object_pole(e0, v0, LIMITS, PARAMS.lambda_max_rad_s, PLAN_SHARE)
    assert 0.0 < lam <= PARAMS.lambda_max_rad_s
    assert plan_fits(e0, v0, lam, LIMITS, PLAN_SHARE, push_only=pushes)
    if pushes and lam < PARAMS.lambda_max_rad_s:  # the largest: 1% more no longer fits
        assert not plan_fits(e0, v0, 1.01 * lam, LIMITS, PLAN_SHARE)


# ---------------------------------------------------------------------------------------------
# Constraint geometry (4.29)-(4.43)


@given(st.floats(0.1, 2.0), st.floats(-math.pi, math.pi), st.floats(-10.0, 10.0))
def test_constraint_frame_is_orthonormal_and_normal_to_the_constraints(
    rho: float, phi: float, theta: float
) -> None:
    q = np.array([rho * math.cos(phi), rho * math.sin(phi), theta])
    E_F, E_P = constraint_jacobian(q)
    E = np.vstack([E_P, E_F])
    np.testing.assert_allclose(E @ E.T, np.eye(3), atol=1e-12)  # (4.34)-(4.35)

    def c(qq: np.ndarray) -> np.ndarray:  # c_1 as a distance, c_2 = θ - atan2(-y, -x)
        return np.array([math.hypot(qq[0], qq[1]), qq[2] - math.atan2(-qq[1], -qq[0])])

    def dc(k: np.ndarray, h: float = 1e-6) -> np.ndarray:
        d = c(q + h * k) - c(q - h * k)
        return np.array([d[0], wrap_angle(d[1])]) / (2 * h)  # c_2 is an angle

    grad = np.column_stack([dc(k) for k in np.eye(3)])
    normals = grad / np.linalg.norm(grad, axis=1, keepdims=True)
    np.testing.assert_allclose(E_F, normals, atol=1e-6)  # each row normal to one surface


@given(st.floats(-math.pi, math.pi), st.floats(-3.0, 3.0), st.floats(-1.0, 1.0),
       st.floats(-1.0, 1.0))
def test_tangent_motion_and_the_centripetal_term(theta: float, theta_dot: float, bx: float,
                                                 by: float) -> None:
    """On the constraints q̇ = θ̇ (-y, x, 1): E_F q̇ = 0 (4.38), E_P q̇ = αβ θ̇, Ė_F q̇ = a_rF."""
    q = np.array([-R_F * math.cos(theta), -R_F * math.sin(theta), theta])
    q_dot = theta_dot * np.array([-q[1], q[0], 1.0])
    E_F, E_P = constraint_jacobian(q)
    alpha = R_F
    beta = math.sqrt((1 + alpha**2) / alpha**2)
    np.testing.assert_allclose(E_F @ q_dot, 0.0, atol=1e-12)
    assert E_P @ q_dot == pytest.approx(alpha * beta * theta_dot, abs=1e-12)
    h = 1e-6
    E_F_dot = (constraint_jacobian(q + h * q_dot)[0] - constraint_jacobian(q - h * q_dot)[0]) / (
        2 * h)
    a_rF = np.array([(q_dot[0] ** 2 + q_dot[1] ** 2) / alpha, 0.0])  # (4.40), ERRATA 6
    np.testing.assert_allclose(E_F_dot @ q_dot, a_rF, atol=1e-6)


def _theta_ddot_r(t: float) -> float:
    return 1.5 * math.sin(1.3 * t) + 0.4


def _closed_loop(x0: np.ndarray, vb: np.ndarray, theta_ddot_r: Callable[[float], float],
                 with_recovery: bool, seconds: float, dt: float = 0.005, standoff: float = 0.0
                 ) -> tuple[np.ndarray, list[np.ndarray]]:
    """Continuous closed loop of a_PN + a_PD (+ a_S) on the double integrator, classical RK4.

    x = (p, θ, v^R, ω); the ball starts at (1, 2) and moves at the constant velocity vb; the
    recovery holds `standoff` beyond R_f. Returns the final state and the constraint errors
    (distance, bearing) after each step.
    """
    def ball(t: float) -> np.ndarray:
        return np.array([1.0, 2.0]) + vb * t

    def deriv(t: float, x: np.ndarray) -> np.ndarray:
        p, th, v_R, w = x[:2], x[2], x[3:5], x[5]
        v = B(th) @ v_R
        q = np.array([*(p - ball(t)), th])
        q_dot = np.array([*(v - vb), w])
        parts = control_parts(ControlInputs(q, q_dot, v, np.zeros(2), theta_ddot_r(t), 0.0,
                                            standoff), R_F, BALL.mass_kg, PARAMS)
        a = parts.a_PN + parts.a_PD + (parts.a_S if with_recovery else 0.0)
        return np.array([*v, w, *a[:2], a[2]])

    x, errors = x0.copy(), []
    for n in range(round(seconds / dt)):
        t = n * dt
        k1 = deriv(t, x)
        k2 = deriv(t + dt / 2, x + dt / 2 * k1)
        k3 = deriv(t + dt / 2, x + dt / 2 * k2)
        k4 = deriv(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        err = constraint_errors(np.array([*(x[:2] - ball(t + dt)), x[2]]), np.zeros(3), R_F)
        errors.append(np.array([err.distance_m, err.bearing_rad]))
    return x, errors


def _start(vb: np.ndarray, theta0: float, omega0: float, distance: float = R_F,
           bearing_error: float = 0.0) -> np.ndarray:
    """Robot at `distance` from the ball at (1, 2), heading θ0 + bearing error, orbiting at ω0."""
    phi = theta0  # the robot's bearing to the ball
    p0 = np.array([1.0, 2.0]) - distance * u(phi)
    v0 = vb + distance * omega0 * np.array([math.sin(phi), -math.cos(phi)])
    th = theta0 + bearing_error
    return np.array([*p0, th, *(B(th).T @ v0), omega0])


@pytest.mark.parametrize("v_b", [(0.0, 0.0), (0.5, 0.3), (-0.8, 0.1)])
def test_position_part_alone_keeps_the_constraints(v_b: tuple[float, float]) -> None:
    """a_PN + a_PD on the continuous double integrator, ball at constant velocity, no recovery.

    The constraints hold to integration accuracy, and θ follows the commanded θ̈_r (which a
    wrong E_P scale, the printed 1/(αβ), would not give).
    """
    vb, theta0, omega0, dt = np.array(v_b), 0.7, -0.5, 0.005
    x, errors = _closed_loop(_start(vb, theta0, omega0), vb, _theta_ddot_r, False, 5.0, dt)
    th_expected, w_expected = theta0, omega0
    for n in range(round(5.0 / dt)):  # θ by the same RK4 rule from θ̈_r alone
        t = n * dt
        k1, k2, k4 = _theta_ddot_r(t), _theta_ddot_r(t + dt / 2), _theta_ddot_r(t + dt)
        th_expected += dt * w_expected + dt * dt / 6 * (k1 + 2 * k2)
        w_expected += dt / 6 * (k1 + 4 * k2 + k4)
    assert np.max(np.abs(errors)) < 1e-7
    assert x[2] == pytest.approx(th_expected, abs=1e-6)


@pytest.mark.parametrize(("distance_error", "bearing_error"), [(0.03, 0.0), (0.02, 0.15),
                                                               (0.0, -0.2)])
def test_recovery_restores_the_constraints_without_overshoot(distance_error: float,
                                                             bearing_error: float) -> None:
    """a_S (4.51): from off the constraints, critically damped back to them, never into the ball."""
    vb = np.array([0.4, -0.2])
    x0 = _start(vb, 0.3, 0.0, R_F + distance_error, bearing_error)
    _, errors = _closed_loop(x0, vb, lambda t: 0.0, True, 3.0)
    e = np.array(errors)
    assert np.all(np.abs(e[-1]) < 1e-3)
    assert np.min(e[:, 0]) > -1e-4  # the distance never closes past R_f
    assert np.all(e[:, 1] * bearing_error >= -1e-4)  # nor the bearing past zero


def test_coasting_gap_is_held_without_touching_the_ball() -> None:
    """While the gate is closed and the ball rolls, a_S holds 2 σ of the distance's noise beyond
    R_f (`coast_standoff`), approached critically damped: the face never reaches the ball."""
    vb = np.array([0.5, 0.1])
    gap = coast_standoff(PARAMS, vb)
    assert gap == pytest.approx(2.0 * PARAMS.noise.distance_m)
    assert coast_standoff(PARAMS, np.array([0.01, 0.0])) == 0.0  # a ball at rest: no gap
    assert coast_standoff(dataclasses.replace(PARAMS, noise=EXACT), vb) == 0.0  # (4.29) exactly
    _, errors = _closed_loop(_start(vb, 0.3, 0.0), vb, lambda t: 0.0, True, 3.0, standoff=gap)
    e = np.array(errors)
    assert e[-1, 0] == pytest.approx(gap, abs=1e-4)
    assert np.min(e[:, 0]) > -1e-6  # from the face outwards, not into the ball
    assert np.max(e[:, 0]) < gap + 1e-4  # no overshoot


# ---------------------------------------------------------------------------------------------
# Force gating (4.50) and the orbit to the pushing side


def _held(heading_offset: float, bearing_offset: float = 0.0, goal: tuple[float, float] = (3.0, 0.0)
          ) -> DribbleCommand:
    """One step with the ball at the origin held at R_f, the force towards +x (θ_f = 0)."""
    theta = heading_offset
    p = -R_F * u(theta + bearing_offset)
    robot = RobotState(np.array([*p, theta]), np.zeros(3))
    return Dribbler(ROBOT, BALL, PARAMS).step(robot, BallState(np.zeros(2), np.zeros(2)),
                                              np.array(goal), T_NAV)


@pytest.mark.parametrize("offset_deg", [0.0, 10.0, -14.0])
def test_pushes_from_behind_the_ball(offset_deg: float) -> None:
    cmd = _held(math.radians(offset_deg))
    assert cmd.theta_f == pytest.approx(0.0, abs=1e-9)
    assert cmd.pushing
    assert cmd.parts.a_F[0] > 0.0  # along the robot's x axis, towards the ball
    np.testing.assert_allclose(cmd.parts.a_F[1:], 0.0, atol=1e-12)


@pytest.mark.parametrize("offset_deg", [16.0, -30.0, 90.0, 180.0])
def test_no_push_beyond_the_threshold(offset_deg: float) -> None:
    cmd = _held(math.radians(offset_deg))
    assert np.linalg.norm(cmd.force) > 0.1  # a force is required ...
    assert not cmd.pushing  # ... but not applied from there
    np.testing.assert_array_equal(cmd.parts.a_F, 0.0)


def test_no_push_when_facing_right_but_standing_on_the_wrong_side() -> None:
    """Heading within T_f of θ_f, but the robot beside the ball (c_2 violated by 40°)."""
    cmd = _held(0.0, bearing_offset=math.radians(40.0))
    assert not cmd.pushing
    np.testing.assert_array_equal(cmd.parts.a_F, 0.0)


@pytest.mark.parametrize("offset_deg", [60.0, -120.0, 180.0])
def test_wrong_side_orbits_round_the_ball_without_pushing(offset_deg: float) -> None:
    """The orbit term a_PD moves the robot along E_P towards θ_f; the ball stays until the gate."""
    theta0 = math.radians(offset_deg)
    cmd = _held(theta0)
    q = np.array([*(-R_F * u(theta0)), theta0])
    _, E_P = constraint_jacobian(q)
    a_world = np.array([*(B(theta0) @ cmd.parts.a_PD[:2]), cmd.parts.a_PD[2]])
    np.testing.assert_allclose(np.cross(a_world, E_P), 0.0, atol=1e-9)  # along E_P only
    assert a_world[2] * wrap_angle(0.0 - theta0) > 0.0  # turning towards θ_f = 0
    world = ContactWorld.at((*(-R_F * u(theta0)), theta0), (0.0, 0.0))
    dribbler = Dribbler(ROBOT, BALL, PARAMS)
    for _ in range(round(4.0 / T_NAV)):
        c = dribbler.step(world.robot_state(), world.ball_state(), np.array([3.0, 0.0]), T_NAV)
        if c.pushing:
            break
        world.step(c.acceleration, T_NAV)
    assert c.pushing, "the robot never reached the pushing side"
    assert abs(c.heading_error_rad) <= T_F
    assert np.linalg.norm(world.p_b) < 0.01  # the ball was not dragged round
    assert abs(wrap_angle(math.atan2(-world.p[1], -world.p[0]))) <= T_F  # behind the ball


def test_gate_hysteresis_outlasts_the_noise() -> None:
    """Just past T_f or the distance tolerance a closed gate stays closed and an open one stays
    open; beyond T_f + 3 σ_bearing or twice the tolerance it closes."""
    T_f, tol = PARAMS.force_threshold_rad, PARAMS.possession_tolerance_m
    just = T_f + 1.5 * PARAMS.noise.bearing_rad
    beyond = T_f + 3.5 * PARAMS.noise.bearing_rad
    assert push_enabled(T_f - 0.01, 0.0, 0.0, 0.0, PARAMS)
    assert not push_enabled(just, just, 0.0, 0.0, PARAMS)
    assert push_enabled(just, just, 0.0, 0.0, PARAMS, was_open=True)
    assert not push_enabled(beyond, 0.0, 0.0, 0.0, PARAMS, was_open=True)
    assert not push_enabled(0.0, beyond, 0.0, 0.0, PARAMS, was_open=True)
    assert not push_enabled(0.0, 0.0, 0.0, 1.5 * tol, PARAMS)
    assert push_enabled(0.0, 0.0, 0.0, 1.5 * tol, PARAMS, was_open=True)
    assert not push_enabled(0.0, 0.0, 0.0, 2.5 * tol, PARAMS, was_open=True)


def _directions(forces: list[np.ndarray], sigma_f: float) -> np.ndarray:
    state, out = None, []
    for f in forces:
        state = filter_direction(state, f, sigma_f, PARAMS.design.turn_rate_rad_s, T_NAV,
                                 PARAMS.direction_force_n, 0.0)
        out.append(state.theta)
    return np.array(out)


def test_force_direction_is_weighed_by_its_size() -> None:
    """θ_f (`DirectionFilter`): exact with exact measurements; the direction of a small noisy
    f is smoothed, a large f is followed within a few steps, and an f below 2 σ_f (coasting,
    or noise) leaves θ_f where it was."""
    rng = np.random.default_rng(7)
    exact = [0.3 * u(a) for a in np.linspace(-1.0, 2.0, 20)]
    np.testing.assert_allclose(_directions(exact, 0.0), np.linspace(-1.0, 2.0, 20), atol=1e-12)

    sigma_f = force_noise(1.0, BALL.mass_kg, PARAMS.noise)  # near the goal, λ = λ_max
    small = [0.04 * u(0.5) + rng.normal(0.0, sigma_f, 2) for _ in range(300)]
    raw = np.array([math.atan2(f[1], f[0]) for f in small])
    smoothed = _directions(small, sigma_f)
    assert np.std(smoothed[50:]) < 0.3 * np.std(raw[50:])
    assert abs(np.mean(smoothed[50:]) - 0.5) < 0.1

    sigma_f = force_noise(0.3, BALL.mass_kg, PARAMS.noise)  # a plan from rest
    turned = [0.2 * u(0.0)] * 30 + [0.2 * u(0.5)] * 10
    assert abs(_directions(turned, sigma_f)[33] - 0.5) < 0.05

    faint = [0.2 * u(0.0)] * 5 + [0.9 * DIRECTION_SIGNIFICANCE * sigma_f * u(2.0)] * 20
    assert np.all(np.abs(_directions(faint, sigma_f)) < 1e-9)


def test_ball_rolling_in_to_stop_at_the_goal_has_arrived() -> None:
    """A ball that stops on its friction within the goal tolerance needs no force: braking it
    would take going round it. One that would stop beyond is still driven."""
    mu = BALL.rolling_resistance * 9.81
    robot = RobotState(np.array([-0.3 - R_F, 0.0, 0.0]), np.array([0.17, 0.0, 0.0]))
    for stops_short_by, arrived in ((0.0, True), (-0.08, False)):
        speed = math.sqrt(2.0 * mu * (0.3 - stops_short_by))
        cmd = Dribbler(ROBOT, BALL, PARAMS).step(
            robot, BallState(np.array([-0.3, 0.0]), np.array([speed, 0.0])), np.zeros(2), T_NAV)
        assert cmd.arrived is arrived
        assert bool(np.linalg.norm(cmd.force) == 0.0) is arrived


# ---------------------------------------------------------------------------------------------
# Actuator limits (4.53)-(4.56)


vec3 = st.tuples(*[st.floats(-5.0, 5.0)] * 3).map(np.array)


@settings(max_examples=200)
@given(st.tuples(*[st.floats(-0.5, 0.5)] * 3).map(np.array), vec3, vec3,
       st.tuples(*[st.floats(-SPEED_MAX, SPEED_MAX)] * 3).map(np.array), st.floats(0.01, 0.1))
def test_limits_scale_only_the_push_and_keep_every_wheel_within(
    a_N: np.ndarray, a_PD: np.ndarray, a_F: np.ndarray, phi_dot: np.ndarray, T: float
) -> None:
    parts = ControlParts(a_N, np.zeros(3), a_PD, a_F)
    lo, hi = wheel_bounds(phi_dot, T, ACC_MAX, SPEED_MAX)
    out = limit_to_wheels(parts, J, RW, lo, hi)
    w_N, w_PD = J @ a_N / RW, J @ a_PD / RW

    def inside(w: np.ndarray) -> bool:
        return bool(np.all((lo - 1e-9 <= w) & (w <= hi + 1e-9)))

    fits_N, fits_NP = inside(w_N), inside(w_N + w_PD)
    some_orbit_fits = any(inside(w_N + k * w_PD) for k in np.linspace(0.0, 1.0, 201))
    assert out.k_N == 1.0 or not some_orbit_fits  # a_N whole whenever it can be
    assert out.k_PD == 1.0 or not (fits_N and fits_NP)  # the orbit whole if both fit
    assert 0.0 <= min(out.k_N, out.k_PD, out.k_F) and max(out.k_N, out.k_PD, out.k_F) <= 1.0
    np.testing.assert_allclose(out.a_C, out.k_N * a_N + out.k_PD * a_PD + out.k_F * a_F)
    if fits_N and fits_NP:  # then only the push is touched: a_C - a_N - a_PD is a scaled a_F
        np.testing.assert_allclose(out.a_C - a_N - a_PD, out.k_F * a_F, atol=1e-12)
    wheels = J @ out.a_C / RW
    assert np.all(np.abs(wheels) <= ACC_MAX * (1 + 1e-9))
    assert np.all(np.abs(np.clip(phi_dot, -SPEED_MAX, SPEED_MAX) + wheels * T)
                  <= SPEED_MAX * (1 + 1e-9))
    if out.k_F < 1.0 and np.any(a_F != 0.0):  # scaled no more than needed: a wheel is at its bound
        assert np.min(np.minimum(hi - wheels, wheels - lo)) < 1e-6 * ACC_MAX


@settings(max_examples=100, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-0.4, 0.4), st.floats(-0.02, 0.05),
       st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)), st.floats(-3.0, 3.0),
       st.tuples(st.floats(-0.8, 0.8), st.floats(-0.8, 0.8)),
       st.tuples(st.floats(-6.0, 6.0), st.floats(-6.0, 6.0)), st.floats(0.01, 0.1))
def test_dribbler_commands_stay_within_the_wheel_limits(
    bearing: float, heading_err: float, dist_err: float, v_rel: tuple[float, float],
    omega: float, v_b: tuple[float, float], goal: tuple[float, float], T: float
) -> None:
    theta = bearing + heading_err
    p = -(R_F + dist_err) * u(bearing)
    v = np.array(v_b) + np.array(v_rel)
    phi_dot = J @ np.array([*(B(theta).T @ v), omega]) / RW
    if np.max(np.abs(phi_dot)) > SPEED_MAX:
        v, omega = v * 0.5 * SPEED_MAX / np.max(np.abs(phi_dot)), omega * 0.5 * SPEED_MAX / (
            np.max(np.abs(phi_dot)))
        phi_dot = J @ np.array([*(B(theta).T @ v), omega]) / RW
    cmd = Dribbler(ROBOT, BALL, PARAMS).step(
        RobotState(np.array([*p, theta]), np.array([*v, omega])),
        BallState(np.zeros(2), np.array(v_b)), np.array(goal), T)
    wheels = J @ cmd.acceleration / RW
    np.testing.assert_allclose(wheels, cmd.wheel_accels, atol=1e-9)
    assert np.all(np.abs(wheels) <= ACC_MAX * (1 + 1e-9))
    assert np.all(np.abs(phi_dot + wheels * T) <= SPEED_MAX * (1 + 1e-9))
    parts = cmd.parts
    np.testing.assert_allclose(
        cmd.acceleration, cmd.k_N * parts.a_N + cmd.k_PD * parts.a_PD + cmd.k_F * parts.a_F,
        atol=1e-12)


# ---------------------------------------------------------------------------------------------
# Closed loop: Table 5 and a grid of starts


def _check_run(run: Run, goal: tuple[float, float], label: str) -> float:
    to_goal = np.linalg.norm(run.ball - np.array(goal), axis=1)
    arrived = np.flatnonzero(to_goal < 0.20)
    assert arrived.size, f"{label}: the ball never came within 0.20 m of the goal"
    t_arrive = float(run.t[arrived[0]])
    assert to_goal[-1] < 0.10
    assert longest_true_s(run.distance > R_F + 0.03, T_NAV) <= 0.5, "ball lost"
    assert np.max(run.ball_speed) <= LIMITS.v_max_m_s
    assert run.peak_wheel_accel <= ACC_MAX * (1 + 1e-9)
    assert run.peak_wheel_speed <= SPEED_MAX
    return t_arrive


def test_table5_unobstructed_transport() -> None:
    """Robot (-4, 0, π), ball (-4.3, 0) in contact, ball to (0, 0) (section 7.5, Table 5).

    The robot faces away from the goal: it first turns round the ball, then pushes it.
    """
    goal = (0.0, 0.0)
    run = dribble((-4.0, 0.0, math.pi), (-4.3, 0.0), goal, t_end=20.0)
    t_arrive = _check_run(run, goal, "Table 5")
    first_push = int(np.argmax(run.pushing))
    assert run.t[first_push] > 1.0  # it had to go round first
    assert np.linalg.norm(run.ball[first_push] - np.array([-4.3, 0.0])) < 0.01
    pushing = run.pushing
    deviation = float(np.max(np.abs(run.distance[pushing] - R_F)))
    bearing = float(np.max(np.abs(run.bearing[pushing])))
    heading = max(abs(c.heading_error_rad) for c in run.commands if c.pushing)
    assert deviation < 0.005  # ‖q_R - q_B‖ = 0.3 m while pushing
    assert bearing < 0.01  # θ_B = 0: the ball stays on the robot's axis
    assert heading <= T_F
    assert np.max(np.abs(run.ball[:, 1])) < 0.05  # an almost straight path (Figure 41)
    print(f"\nTable 5: ball within 0.20 m of the goal after {t_arrive:.2f} s (first push at "
          f"{run.t[first_push]:.2f} s); while pushing max |‖p_r - p_b‖ - R_f| = "
          f"{deviation * 1000:.3f} mm, max |θ_B| = {bearing:.2e} rad, max |θ - θ_f| = "
          f"{heading:.3f} rad; peak ball speed {np.max(run.ball_speed):.3f} m/s; final distance "
          f"to goal {np.linalg.norm(run.ball[-1]):.3f} m")


@pytest.mark.parametrize(("heading", "goal"), [
    (0.0, (3.0, 2.0)),
    (math.pi / 2, (-2.0, 1.0)),
    (-2.5, (0.0, -4.0)),
    (math.pi, (1.0, 0.0)),
])
def test_grid_of_starts_and_goals(heading: float, goal: tuple[float, float]) -> None:
    pose = (*(-R_F * u(heading)), heading)
    run = dribble(pose, (0.0, 0.0), goal, t_end=14.0)
    _check_run(run, goal, f"heading {heading:.2f}, goal {goal}")
    deviation = float(np.max(np.abs(run.distance[run.pushing] - R_F)))
    assert deviation < 0.005


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_table5_with_measurement_noise(seed: int) -> None:
    """Table 5 fed a noisy ball (the pipeline's σ, white): still there, never lost, and no
    overshoot the robot would have to go round the ball for."""
    goal = (0.0, 0.0)
    run = dribble((-4.0, 0.0, math.pi), (-4.3, 0.0), goal, t_end=16.0, noise_seed=seed)
    to_goal = np.linalg.norm(run.ball - np.array(goal), axis=1)
    assert np.any(to_goal < 0.20)
    assert to_goal[-1] < 0.10
    assert longest_true_s(run.distance > R_F + 0.03, T_NAV) <= 0.5, "ball lost"
    assert np.max(run.ball[:, 0]) < 0.10  # it does not roll past the goal
    assert run.peak_wheel_accel <= ACC_MAX * (1 + 1e-9)
    assert run.peak_wheel_speed <= SPEED_MAX


def test_a_ball_is_held_only_at_the_face_and_inside_the_flippers_angle():
    robot = RobotConfig()  # R_f 0.30 m, flippers 0.22 m apart: half angle atan(0.11 / 0.30)
    half = math.atan2(0.11, 0.30)
    facing_north = (1.0, 2.0, math.pi / 2)

    def at(r, bearing):
        return (1.0 + r * math.cos(math.pi / 2 + bearing), 2.0 + r * math.sin(math.pi / 2 + bearing))
    assert between_flippers(facing_north, at(0.30, 0.0), robot, 0.03)
    assert between_flippers(facing_north, at(0.329, -half + 0.01), robot, 0.03)
    assert not between_flippers(facing_north, at(0.34, 0.0), robot, 0.03)  # beyond the margin
    assert not between_flippers(facing_north, at(0.30, half + 0.01), robot, 0.03)
    assert not between_flippers(facing_north, at(0.30, math.pi), robot, 0.03)  # behind it
    poses = np.array([facing_north, (0.0, 0.0, 0.0)])
    balls = np.array([at(0.30, 0.0), (0.0, 0.30)])  # held; beside the second robot
    assert between_flippers(poses, balls, robot, 0.03).tolist() == [True, False]
