"""Dribbling (object transport): object controller and hybrid position/force control, section 4.3.

State (`Dribbler`): the object controller's pole λ (rad/s) and the goal it was placed for, the
torque orientation loop's e_{n-1} (`TorqueOrientationState`) and the last force direction θ_f
(rad, world), kept while the required force vanishes.
Inputs per step: the robot's pose q_r = (x, y, θ) (m, m, rad, world) and velocity
(ẋ, ẏ, ω) (m/s world, rad/s); the ball's position p_b (m) and velocity v_b (m/s), world frame,
from perception; the ball's goal p_g (m, world); the measured sample period T (s).
Output: `DribbleCommand`, the chassis acceleration a_C = (a_x, a_y, α) (m/s², m/s², rad/s²)
in the ROBOT frame, the derivative of the robot-frame twist that an acceleration-type command
carries, already inside the wheel limits; with diagnostics: the required force f (N, world),
whether pushing is enabled, the constraint errors, the parts before limiting and their factors.
Parameters: `DribbleParams` (units in each field) with `RobotConfig` (r, L, γ_i, ω^a_MAX,
α^a_MAX, R_f) and `BallConfig` (m_b, C_rr).

Thesis: 4.1 (ball model (4.1)-(4.3)), 4.3.2 (object controller (4.24)-(4.28)), 4.3.3 (robot
controller (4.29)-(4.52)), 4.3.4 (actuator limits (4.53)-(4.56)), 3.3.2 (torque orientation
control, used for θ̈_r), 3.4 (wheel-space saturation).

Object controller. u = -K x - f̂_r (4.25) with K of (4.26), on the goal error e = p_b - p_g, gives
ë = -k_p e - k_d ė (4.27); k_p = λ², k_d = 2λ places a double pole at s = -λ (critically damped,
(4.28)). The force applied is u (N, world): the friction f̂_r of (4.2) is compensated.

Admissible ball speed and force (`admissible_ball_motion`). While dribbling, the robot holds
the ball at R_f on its x axis, so p_r = p_b - R_f u(θ), u(θ) = (cos θ, sin θ), and the robot
orbits the ball at ω = θ̇. Its robot-frame twist is then v^R = Bᵀ(θ) v_b + (0, -R_f ω), ω, and
wheel i's rim moves at
    r φ̇_i = Bᵀ v_b · (-sin γ_i, cos γ_i) + ω (L - R_f cos γ_i)          (A1.6)
whose worst case over the ball's direction is |v_b| + |ω| h, h = max_i |L - R_f cos γ_i|
(0.50 m on the OmniSocRob: the rear wheel). The acceleration command a = d(v^R)/dt is
    a = Bᵀ (v̇_b - ω J₂ v_b) + (0, -R_f ω̇),   J₂ = [[0, -1], [1, 0]],
(the centripetal acceleration R_f ω² of the orbit is absorbed by the rotating frame: orbiting a
ball at rest takes constant wheel speeds), so r |φ̈_i| ≤ |v̇_b| + ω |v_b| + |ω̇| h. Asking the
robot to turn around the ball at ω_turn with ω̇ up to α_turn while the ball moves at v_max and
accelerates at a_max, within a fraction μ of the wheel limits, gives
    v_max = min(μ r ω^a_MAX - ω_turn h,  (μ r α^a_MAX - α_turn h - a_max) / ω_turn),
    F_max = m_b (a_max + C_rr g)        (the push includes the friction compensation).
The poles are then placed against these limits (`object_pole`): λ is the largest value, at most
λ_max, for which the critically damped response from the current ball state keeps |ė| ≤ v_max
and |ë| ≤ a_max for all t ≥ 0 (from rest and e_0 far: λ = min(e v_max/|e_0|, sqrt(a_max/|e_0|))).
It is placed when the goal changes, and lowered if the ball's state ever makes the plan exceed
the limits; between those events the loop is linear and critically damped.

Robot controller, in the ball-centred frame q = (x, y, θ) = (p_r - p_b, θ_r):
- constraints c_1: x² + y² = R_f² (4.29), c_2: atan2(-y, -x) = θ (4.30), Jacobian E_F (4.32)
  with α = sqrt(x² + y²), β = sqrt((1 + α²)/α²) (ERRATA 5) and the complement E_P (4.34);
- a_PN, the constraint-keeping (centripetal, ball acceleration and rotating-frame) part with
  a_rF = [(ẋ² + ẏ²)/α, 0]ᵀ (4.40, ERRATA 6), (4.53);
- a_S, the recovery (4.51): critically damped PDs a_rS on α - R_f and α_θS on c_2;
- a_PD, the orbit: θ̈_r from the torque orientation law (3.43) towards θ_f along E_P (4.54);
- a_F, the push (4.48) with f_F = [-F, 0]ᵀ (4.47), gated by T_f (4.50, ERRATA 7: τ_F is f_F):
  enabled only while both the heading θ and the robot's bearing to the ball are within T_f of θ_f
  (the robot is behind the ball w.r.t. f) and the distance is within the possession tolerance.
Actuator limits (4.53)-(4.56): a_N = a_PN + a_S is applied whole, then a_PD and a_F get the
largest factors k_PD, k_F in [0, 1] that keep every wheel within α^a_MAX and, over the coming T,
within ω^a_MAX (a_PD first, so only the push is scaled unless even the orbit does not fit).

Deviations from the printed text (reasons in the code comments): E_P q̈ = αβ θ̈_r, not
(1/αβ) θ̈_r, in (4.41)-(4.44); E_F's second row uses α² where (4.32) prints R_f² (equal on the
constraint, orthonormal off it); (4.55)-(4.56) share K_τ between a_PD and a_F, here a_PD has
priority and the factors are the largest that fit (ERRATA 4's reasoning, both bounds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mermaid_lite.config import BallConfig, RobotConfig
from primitives.kinematics import B, B_dot, Matrix, Vector, check_period, wheel_jacobian, wrap_angle
from primitives.orientation import (
    OrientationReference,
    TorqueOrientationParams,
    TorqueOrientationState,
    orientation_torque,
)

G = 9.81  # m/s², as in (4.2)
_GOAL_MOVED_M = 1e-3  # a goal that moves by more than this (m) is a new goal: λ is placed again
_REPLAN_SLACK = 1.01  # the plan may exceed a limit by 1% (rounding, friction) before λ is lowered
_F_EPS_N = 1e-9  # below this required force (N), θ_f keeps its last value


# ---------------------------------------------------------------------------------------------
# Parameters and inputs


@dataclass(frozen=True)
class DribbleDesign:
    """What the robot must be able to do while dribbling; sets the admissible ball motion.

    turn_rate_rad_s: ω_turn, the orbit rate around the ball the robot must keep available while
    the ball moves at the admissible speed; turn_accel_rad_s2: α_turn, the orbit acceleration kept
    available; ball_accel_m_s2: a_max, the largest acceleration the object controller may ask of
    the ball; wheel_margin: μ in (0, 1], the fraction of the wheel limits the design may use (the
    rest is left to the recovery term and to discretisation).
    """

    turn_rate_rad_s: float = 1.0
    turn_accel_rad_s2: float = 1.0
    ball_accel_m_s2: float = 0.4
    wheel_margin: float = 0.8

    def __post_init__(self) -> None:
        for name in ("turn_rate_rad_s", "turn_accel_rad_s2", "ball_accel_m_s2"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if not 0.0 < self.wheel_margin <= 1.0:
            raise ValueError(f"wheel_margin must be in (0, 1], got {self.wheel_margin!r}")


@dataclass(frozen=True)
class DribbleLimits:
    """Admissible ball motion while dribbling (see the module docstring for the derivation)."""

    v_max_m_s: float  # largest ball speed the robot can accompany
    a_max_m_s2: float  # largest ball acceleration the object controller may ask for
    f_max_n: float  # largest pushing force, m_b (a_max + C_rr g)
    rim_lever_m: float  # h = max_i |L - R_f cos γ_i|: wheel rim speed per rad/s of orbit


@dataclass(frozen=True)
class DribbleParams:
    """Dribbling controller parameters.

    design: the admissible ball motion (`DribbleDesign`).
    lambda_max_rad_s: the object controller's fastest pole (rad/s); λ is placed at or below it.
    force_threshold_rad: T_f of (4.50) (rad).
    possession_tolerance_m: pushing also needs |‖p_r - p_b‖ - R_f| within this (m).
    recovery_distance_rad_s, recovery_bearing_rad_s: double poles (rad/s) of the recovery PDs on
    ‖p_r - p_b‖ - R_f and on c_2 (4.51); recovery_accel_max_m_s2 bounds |a_rS| (m/s²).
    orientation: the torque orientation law (3.43) that gives θ̈_r (z-plane poles, section 3.3.2).
    friction_speed_m_s: below this ball speed (m/s) the friction estimate ramps to zero
    (Coulomb friction has no direction at rest); the compensation then opposes the push instead.
    """

    design: DribbleDesign = DribbleDesign()
    lambda_max_rad_s: float = 1.0
    force_threshold_rad: float = math.radians(15.0)
    possession_tolerance_m: float = 0.05
    recovery_distance_rad_s: float = 4.0
    recovery_bearing_rad_s: float = 4.0
    recovery_accel_max_m_s2: float = 1.0
    orientation: TorqueOrientationParams = field(default_factory=TorqueOrientationParams)
    friction_speed_m_s: float = 0.05

    def __post_init__(self) -> None:
        for name in ("lambda_max_rad_s", "force_threshold_rad", "possession_tolerance_m",
                     "recovery_distance_rad_s", "recovery_bearing_rad_s",
                     "recovery_accel_max_m_s2", "friction_speed_m_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if self.force_threshold_rad >= math.pi:
            raise ValueError("force_threshold_rad must be below pi")


@dataclass(frozen=True, eq=False)
class RobotState:
    """Pose (x, y in m, θ in rad, world) and velocity (ẋ, ẏ in m/s world, ω in rad/s)."""

    pose: Vector
    velocity: Vector


@dataclass(frozen=True, eq=False)
class BallState:
    """Ball position (m) and velocity (m/s), world frame, from perception."""

    position: Vector
    velocity: Vector


# ---------------------------------------------------------------------------------------------
# Admissible ball motion and the object controller (4.24)-(4.28)


def admissible_ball_motion(
    robot: RobotConfig, ball: BallConfig, design: DribbleDesign = DribbleDesign()
) -> DribbleLimits:
    """v_max, a_max and F_max from the wheel limits and the geometry (module docstring)."""
    R_f = robot.ball_holding_distance_m
    gamma = np.asarray(robot.wheel_angles_rad)
    h = float(np.max(np.abs(robot.wheel_distance_m - R_f * np.cos(gamma))))
    rim_speed = design.wheel_margin * robot.wheel_radius_m * robot.max_wheel_speed_rad_s
    rim_accel = design.wheel_margin * robot.wheel_radius_m * robot.max_wheel_accel_rad_s2
    v_by_speed = rim_speed - design.turn_rate_rad_s * h
    v_by_accel = (rim_accel - design.turn_accel_rad_s2 * h - design.ball_accel_m_s2) / (
        design.turn_rate_rad_s
    )
    v_max = min(v_by_speed, v_by_accel)
    if not v_max > 0.0:
        raise ValueError(f"design {design} leaves no admissible ball speed (v_max = {v_max:.3g})")
    f_max = ball.mass_kg * (design.ball_accel_m_s2 + ball.rolling_resistance * G)
    return DribbleLimits(v_max, design.ball_accel_m_s2, f_max, h)


def object_gains(lam: float) -> tuple[float, float]:
    """(k_p, k_d) = (λ², 2λ): the double pole s = -λ of (4.28), critically damped."""
    return lam * lam, 2.0 * lam


def _peak_norm(P: Vector, Q: Vector, lam: float) -> float:
    """max over t ≥ 0 of |(P + Q t) e^{-λt}|: at t = 0 or where d/dt |.|² = 0 (a quadratic)."""
    pp, pq, qq = float(P @ P), float(P @ Q), float(Q @ Q)
    best = pp
    # d/dt [(pp + 2 pq t + qq t²) e^{-2λt}] = 0  <=>  λ qq t² + (2 λ pq - qq) t + (λ pp - pq) = 0
    for t in np.roots([lam * qq, 2.0 * lam * pq - qq, lam * pp - pq]):
        if abs(t.imag) < 1e-12 and t.real > 0.0:
            tr = float(t.real)
            best = max(best, (pp + 2.0 * pq * tr + qq * tr * tr) * math.exp(-2.0 * lam * tr))
    return math.sqrt(max(best, 0.0))


def predicted_peaks(e0: Vector, v0: Vector, lam: float) -> tuple[float, float]:
    """(max |ė|, max |ë|) over t ≥ 0 of the critically damped response (4.27) from (e0, ė0 = v0).

    e(t) = (e0 + c t) e^{-λt} with c = v0 + λ e0, so ė = (v0 - λ c t) e^{-λt} and
    ë = (-λ (v0 + c) + λ² c t) e^{-λt}.
    """
    c = v0 + lam * e0
    return (_peak_norm(v0, -lam * c, lam), _peak_norm(-lam * (v0 + c), lam * lam * c, lam))


def _plan_fits(e0: Vector, v0: Vector, lam: float, limits: DribbleLimits, slack: float) -> bool:
    v_peak, a_peak = predicted_peaks(e0, v0, lam)
    # A ball already faster than v_max cannot be helped at t = 0; the plan must not speed it up.
    v_allowed = max(limits.v_max_m_s, float(np.linalg.norm(v0)))
    return v_peak <= slack * v_allowed and a_peak <= slack * limits.a_max_m_s2


def object_pole(e0: Vector, v0: Vector, limits: DribbleLimits, lambda_max: float) -> float:
    """The largest λ ≤ λ_max (rad/s) whose response from (e0, v0) keeps |ė| ≤ v_max, |ë| ≤ a_max.

    Small λ always fits (the peaks tend to |v0| and 0), so a geometric scan down from λ_max finds
    a fitting λ, and bisection refines the boundary to 0.1%.
    """
    e0_, v0_ = np.asarray(e0, dtype=np.float64), np.asarray(v0, dtype=np.float64)
    if _plan_fits(e0_, v0_, lambda_max, limits, 1.0):
        return lambda_max
    hi = lambda_max
    lo = hi
    while not _plan_fits(e0_, v0_, lo, limits, 1.0):
        hi, lo = lo, lo * 0.5
        if lo < 1e-9:
            return lo
    while hi - lo > 1e-3 * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _plan_fits(e0_, v0_, mid, limits, 1.0) else (lo, mid)
    return lo


def friction_estimate(v_b: Vector, push_dir: Vector, ball: BallConfig, v_eps: float) -> Vector:
    """f̂_r (N, world) of (4.2) for the object controller's compensation (4.25).

    -C_rr m_b g v_b/|v_b| while the ball rolls (|v_b| ≥ v_eps); below, the direction of v_b is
    blended towards push_dir (the motion the push is about to start), so that the compensation
    also overcomes rolling resistance from rest and the linear model (4.27) holds.
    """
    speed = float(np.linalg.norm(v_b))
    direction = v_b + max(0.0, v_eps - speed) * push_dir
    n = float(np.linalg.norm(direction))
    if n == 0.0:
        return np.zeros(2)
    return np.asarray(-ball.rolling_resistance * ball.mass_kg * G * direction / n)


def ball_acceleration_estimate(v_b: Vector, ball: BallConfig, v_eps: float) -> Vector:
    """p̈_b (m/s², world) of the ball left alone: friction (4.2), ramped to 0 below v_eps.

    Used for q̈_b of (4.44)/(4.53): a ball at rest does not accelerate unless pushed.
    """
    return np.asarray(-ball.rolling_resistance * G * v_b / max(float(np.linalg.norm(v_b)), v_eps))


def object_force(
    p_b: Vector, v_b: Vector, p_g: Vector, lam: float, ball: BallConfig, v_eps: float
) -> Vector:
    """u = -K x - f̂_r (4.25)-(4.26) on the error x = (p_b - p_g, v_b): the force (N, world)."""
    k_p, k_d = object_gains(lam)
    u_pd = -ball.mass_kg * (k_p * (p_b - p_g) + k_d * v_b)  # -K x (4.26)
    n = float(np.linalg.norm(u_pd))
    push_dir = u_pd / n if n > 0.0 else np.zeros(2)
    return np.asarray(u_pd - friction_estimate(v_b, push_dir, ball, v_eps))  # (4.25)


# ---------------------------------------------------------------------------------------------
# Robot controller: constraint geometry (4.29)-(4.35)


def constraint_jacobian(q: Vector) -> tuple[Matrix, Vector]:
    """(E_F (2 x 3), E_P (3,)) at q = (x, y, θ), ball-centred frame (4.32)-(4.34).

    ERRATA 5: α = sqrt(x² + y²) (= R_f on the constraint), β = sqrt((1 + α²)/α²). The second row
    of E_F is the gradient of θ - atan2(-y, -x), (y/α², -x/α², 1)/β; (4.32) prints R_f² for α²,
    equal on the constraint, and α² keeps E = [E_P; E_F] orthonormal off it too.
    """
    x, y = float(q[0]), float(q[1])
    alpha = math.hypot(x, y)
    if alpha == 0.0:
        raise ValueError("the robot's centre is at the ball's: constraints undefined")
    beta = math.sqrt((1.0 + alpha * alpha) / (alpha * alpha))
    E_F = np.array([[x / alpha, y / alpha, 0.0],
                    [y / (alpha**2 * beta), -x / (alpha**2 * beta), 1.0 / beta]])  # (4.32)
    E_P = np.array([-y, x, 1.0]) / (alpha * beta)  # (4.34)
    return E_F, E_P


@dataclass(frozen=True)
class ConstraintErrors:
    """c_1 as ‖p_r - p_b‖ - R_f (m) and c_2 = wrap(θ - atan2(-y, -x)) (rad), with their rates."""

    distance_m: float
    bearing_rad: float
    distance_rate_m_s: float
    bearing_rate_rad_s: float


def constraint_errors(q: Vector, q_dot: Vector, R_f: float) -> ConstraintErrors:
    """Errors of (4.29)-(4.30) at q = (x, y, θ) with rates q̇ = (ẋ, ẏ, θ̇), ball-centred frame."""
    x, y = float(q[0]), float(q[1])
    xd, yd, wd = float(q_dot[0]), float(q_dot[1]), float(q_dot[2])
    a2 = x * x + y * y
    alpha = math.sqrt(a2)
    phi = math.atan2(-y, -x)  # the robot's bearing to the ball
    phi_dot = (x * yd - y * xd) / a2
    return ConstraintErrors(
        distance_m=alpha - R_f,
        bearing_rad=wrap_angle(float(q[2]) - phi),
        distance_rate_m_s=(x * xd + y * yd) / alpha,
        bearing_rate_rad_s=wd - phi_dot,
    )


# ---------------------------------------------------------------------------------------------
# Robot controller: the acceleration parts (4.36)-(4.54)


@dataclass(frozen=True, eq=False)
class ControlParts:
    """Robot-frame accelerations (a_x, a_y, α) of (4.53)-(4.54), before the wheel limits.

    a_PN + a_S = a_N is the constraint-keeping part, a_PD the orbit towards θ_f, a_F the push.
    """

    a_PN: Vector
    a_S: Vector
    a_PD: Vector
    a_F: Vector

    @property
    def a_N(self) -> Vector:
        return np.asarray(self.a_PN + self.a_S)


def _to_robot_frame(theta: float, q_ddot: Vector) -> Vector:
    """R⁻¹(θ) applied to a ball-frame (= world-oriented) acceleration (x, y, θ)."""
    out = np.empty(3)
    out[:2] = B(theta).T @ q_ddot[:2]
    out[2] = q_ddot[2]
    return out


def control_parts(
    q: Vector,
    q_dot: Vector,
    v_r: Vector,
    a_b: Vector,
    theta_ddot_r: float,
    force_n: float,
    push: bool,
    R_f: float,
    m_b: float,
    params: DribbleParams,
) -> ControlParts:
    """The parts of a_C = a_P + a_F + a_S (4.52), robot frame.

    q = (x, y, θ) and q̇ in the ball-centred frame; v_r: the robot's velocity (m/s, world); a_b:
    the ball's acceleration estimate q̈_b (m/s², world); θ̈_r (rad/s²) from the orientation law;
    force_n: F = ‖f‖ (N); push: the gate of (4.50).
    """
    theta, omega = float(q[2]), float(q_dot[2])
    E_F, E_P = constraint_jacobian(q)
    alpha = math.hypot(float(q[0]), float(q[1]))
    beta = math.sqrt((1.0 + alpha * alpha) / (alpha * alpha))

    # (4.40), ERRATA 6: a_rF = Ė_F q̇ = [(ẋ² + ẏ²)/α, 0]ᵀ (exact where (4.38) holds).
    a_rF = np.array([(q_dot[0] ** 2 + q_dot[1] ** 2) / alpha, 0.0])
    # (4.37) with q̈_r^W = q̈ + q̈_b: the command is d(v^R)/dt = Bᵀ(p̈_r - Ḃ v^R); -Ḃ v^R is the
    # -Ṙ(q̇_r^R - q̇_b^R) term of (4.44) written with the robot's own velocity.
    v_R = B(theta).T @ v_r
    q_ddot_N = E_F.T @ (-a_rF)  # E⁻¹ [0; -a_rF] of (4.53): E is orthonormal, E⁻¹ = Eᵀ
    a_PN = _to_robot_frame(theta, q_ddot_N)
    a_PN[:2] += B(theta).T @ (a_b - B_dot(theta, omega) @ v_R)

    # (4.51): R⁻¹ E⁻¹ [0, a_rS, 0]ᵀ along the first row of E_F, plus the torque α_θS.
    err = constraint_errors(q, q_dot, R_f)
    lam_r, lam_t = params.recovery_distance_rad_s, params.recovery_bearing_rad_s
    a_rS = -(lam_r**2 * err.distance_m + 2.0 * lam_r * err.distance_rate_m_s)
    a_rS = float(np.clip(a_rS, -params.recovery_accel_max_m_s2, params.recovery_accel_max_m_s2))
    alpha_tS = -(lam_t**2 * err.bearing_rad + 2.0 * lam_t * err.bearing_rate_rad_s)
    a_S = _to_robot_frame(theta, E_F[0] * a_rS)
    a_S[2] += alpha_tS

    # (4.54): R⁻¹ E⁻¹ [E_P q̈; 0]. On the constraint q̇ = θ̇ (-y, x, 1) = αβ θ̇ E_Pᵀ, so
    # E_P q̈ = αβ θ̈_r (the printed 1/(αβ) of (4.41)-(4.42) does not follow from (4.34)).
    a_PD = _to_robot_frame(theta, E_P * (alpha * beta * theta_ddot_r))

    # (4.47)-(4.48), gated by (4.50): f_F = [-F, 0]ᵀ along the normal of (4.29), ERRATA 7.
    a_F = np.zeros(3)
    if push:
        a_F = _to_robot_frame(theta, E_F.T @ np.array([-force_n, 0.0]) / m_b)
    return ControlParts(a_PN, a_S, a_PD, a_F)


def push_enabled(
    theta: float, bearing: float, theta_f: float, distance_error: float, params: DribbleParams
) -> bool:
    """(4.50): push only from behind the ball w.r.t. f, i.e. heading and bearing within T_f."""
    T_f = params.force_threshold_rad
    return (abs(wrap_angle(theta - theta_f)) <= T_f and abs(wrap_angle(bearing - theta_f)) <= T_f
            and abs(distance_error) <= params.possession_tolerance_m)


# ---------------------------------------------------------------------------------------------
# Actuator limits (4.53)-(4.56)


@dataclass(frozen=True, eq=False)
class LimitedCommand:
    """a_C = k_N a_N + k_PD a_PD + k_F a_F (robot frame) and its wheel accelerations (rad/s²)."""

    a_C: Vector
    wheel_accels: Vector
    k_N: float  # 1 unless the constraint-keeping part alone does not fit (then it is distorted)
    k_PD: float
    k_F: float


def wheel_bounds(
    phi_dot: Vector, T: float, accel_max: float, speed_max: float
) -> tuple[Vector, Vector]:
    """Per-wheel bounds on φ̈ (rad/s²): |φ̈| ≤ α^a_MAX and |φ̇ + φ̈ T| ≤ ω^a_MAX (3.44)."""
    phi_dot_ = np.clip(phi_dot, -speed_max, speed_max)  # 0 must stay admissible
    lo = np.maximum(-accel_max, (-speed_max - phi_dot_) / T)
    hi = np.minimum(accel_max, (speed_max - phi_dot_) / T)
    return lo, hi


def _largest_fit(base: Vector, part: Vector, lo: Vector, hi: Vector) -> float:
    """Largest k in [0, 1] with lo ≤ base + k part ≤ hi on every wheel; base must be inside.

    For part_i > 0 the bound is (hi_i - base_i)/part_i, for part_i < 0 (lo_i - base_i)/part_i
    (ERRATA 4's two-sided reading of (4.20), here of (4.55)); never negative.
    """
    k = 1.0
    for b_i, p_i, lo_i, hi_i in zip(base, part, lo, hi, strict=True):
        if p_i > 0.0:
            k = min(k, (hi_i - b_i) / p_i)
        elif p_i < 0.0:
            k = min(k, (lo_i - b_i) / p_i)
    return max(0.0, k)


def limit_to_wheels(
    parts: ControlParts, J: Matrix, r: float, lo: Vector, hi: Vector
) -> LimitedCommand:
    """(4.53)-(4.56): a_N whole, then a_PD, then a_F, each with the largest factor that fits.

    (4.55) gives one K_τ to a_D = a_PD + a_F; giving a_PD priority keeps the robot turning towards
    θ_f (a constraint-compliant motion) and scales only the push unless the orbit itself does not
    fit. If even a_N does not fit (the ball is faster than admissible) it is scaled, and k_N < 1
    reports it.
    """
    w_N, w_PD, w_F = (J @ p / r for p in (parts.a_N, parts.a_PD, parts.a_F))  # (4.17)
    zero = np.zeros_like(w_N)
    k_N = _largest_fit(zero, w_N, lo, hi)
    base = k_N * w_N
    k_PD = _largest_fit(base, w_PD, lo, hi)
    base = base + k_PD * w_PD
    k_F = _largest_fit(base, w_F, lo, hi)
    wheels = np.clip(base + k_F * w_F, lo, hi)  # the clip only removes last-bit rounding
    a_C = k_N * parts.a_N + k_PD * parts.a_PD + k_F * parts.a_F  # (4.56)
    return LimitedCommand(np.asarray(a_C), wheels, k_N, k_PD, k_F)


# ---------------------------------------------------------------------------------------------
# The state object


@dataclass(frozen=True, eq=False)
class DribbleCommand:
    """One step's output: a robot-frame acceleration command and diagnostics."""

    acceleration: Vector  # (a_x, a_y, α): m/s², m/s², rad/s², robot frame
    force: Vector  # f (N, world) required by the object controller
    theta_f: float  # its direction (rad, world)
    pushing: bool  # the gate of (4.50)
    errors: ConstraintErrors  # of (4.29)-(4.30)
    heading_error_rad: float  # wrap(θ - θ_f)
    pole_rad_s: float  # the object controller's λ in use
    parts: ControlParts  # before the wheel limits
    k_N: float
    k_PD: float
    k_F: float
    wheel_accels: Vector  # rad/s², one per wheel


class Dribbler:
    """Drives the ball to a goal by pushing it (section 4.3). Configure once, `step` per tick."""

    def __init__(
        self, robot: RobotConfig, ball: BallConfig, params: DribbleParams = DribbleParams()
    ) -> None:
        self._robot, self._ball, self._params = robot, ball, params
        self.limits = admissible_ball_motion(robot, ball, params.design)
        self._J = wheel_jacobian(robot.wheel_angles_rad, robot.wheel_distance_m)
        self._R_f = robot.ball_holding_distance_m
        self.reset()

    def reset(self) -> None:
        """Forget the goal, the pole and the orientation loop's memory."""
        self._goal: Vector | None = None
        self._lam = self._params.lambda_max_rad_s
        self._orientation = TorqueOrientationState()
        self._theta_f: float | None = None

    def _place_pole(self, e: Vector, v_b: Vector, goal: Vector) -> float:
        p = self._params
        moved = self._goal is None or float(np.linalg.norm(goal - self._goal)) > _GOAL_MOVED_M
        if moved:
            self._goal = goal.copy()
            self._lam = object_pole(e, v_b, self.limits, p.lambda_max_rad_s)
        elif not _plan_fits(e, v_b, self._lam, self.limits, _REPLAN_SLACK):
            self._lam = object_pole(e, v_b, self.limits, self._lam)  # only ever lowered
        return self._lam

    def step(
        self, robot_state: RobotState, ball_state: BallState, goal: Vector, T: float
    ) -> DribbleCommand:
        """One control step over the measured period T (s)."""
        check_period(T)
        p, rob, ball = self._params, self._robot, self._ball
        pose = np.asarray(robot_state.pose, dtype=np.float64)
        vel = np.asarray(robot_state.velocity, dtype=np.float64)
        p_b = np.asarray(ball_state.position, dtype=np.float64)
        v_b = np.asarray(ball_state.velocity, dtype=np.float64)
        p_g = np.asarray(goal, dtype=np.float64)
        theta, omega = float(pose[2]), float(vel[2])

        # Object controller (4.25)-(4.28).
        lam = self._place_pole(p_b - p_g, v_b, p_g)
        f = object_force(p_b, v_b, p_g, lam, ball, p.friction_speed_m_s)
        F = float(np.linalg.norm(f))
        if F > _F_EPS_N or self._theta_f is None:
            self._theta_f = math.atan2(f[1], f[0]) if F > _F_EPS_N else theta
        theta_f = self._theta_f

        # Ball-centred frame (section 4.3.3).
        q = np.array([pose[0] - p_b[0], pose[1] - p_b[1], theta])
        q_dot = np.array([vel[0] - v_b[0], vel[1] - v_b[1], omega])
        err = constraint_errors(q, q_dot, self._R_f)
        bearing = math.atan2(-q[1], -q[0])
        push = push_enabled(theta, bearing, theta_f, err.distance_m, p)

        # θ̈_r: the torque orientation law (3.43) towards θ_f (section 3.3.2).
        theta_ddot, self._orientation = orientation_torque(
            self._orientation, theta, OrientationReference(theta_f), T, p.orientation
        )
        # q̈_b of (4.44): the friction the object controller compensates while pushing, else
        # the friction of the ball left alone.
        a_b = (friction_estimate(v_b, f / F if F > _F_EPS_N else np.zeros(2), ball,
                                 p.friction_speed_m_s) if push
               else friction_estimate(v_b, np.zeros(2), ball, p.friction_speed_m_s)) / ball.mass_kg
        parts = control_parts(q, q_dot, vel[:2], a_b, theta_ddot, F, push, self._R_f,
                              ball.mass_kg, p)

        # Actuator limits (4.53)-(4.56).
        v_R = B(theta).T @ vel[:2]
        phi_dot = self._J @ np.array([v_R[0], v_R[1], omega]) / rob.wheel_radius_m
        lo, hi = wheel_bounds(phi_dot, T, rob.max_wheel_accel_rad_s2, rob.max_wheel_speed_rad_s)
        limited = limit_to_wheels(parts, self._J, rob.wheel_radius_m, lo, hi)
        return DribbleCommand(
            acceleration=limited.a_C,
            force=f,
            theta_f=theta_f,
            pushing=push,
            errors=err,
            heading_error_rad=wrap_angle(theta - theta_f),
            pole_rad_s=lam,
            parts=parts,
            k_N=limited.k_N,
            k_PD=limited.k_PD,
            k_F=limited.k_F,
            wheel_accels=limited.wheel_accels,
        )
