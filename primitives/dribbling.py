"""Dribbling (object transport): object controller and hybrid position/force control, section 4.3.

State (`Dribbler`): the object controller's pole λ (rad/s), the orbit reference (θ_ref in rad,
ω_ref in rad/s) that the orientation law follows, the torque law's e_{n-1}
(`TorqueOrientationState`), the force direction θ_f (rad, world) with its variance
(`DirectionFilter`; kept while the required force is too small to have one), whether the gate
(4.50) was open and whether the ball has arrived.
Inputs per step: the robot's pose (x, y, θ) (m, m, rad, world) and velocity (ẋ, ẏ, ω) (m/s
world, rad/s); the ball's position p_b (m) and velocity v_b (m/s), world, from perception; the
ball's goal p_g (m, world); the measured sample period T (s).
Output: `DribbleCommand`: the chassis acceleration a_C = (a_x, a_y, α) (m/s², m/s², rad/s²)
in the ROBOT frame, the derivative of the robot-frame twist that an acceleration-type command
carries, already inside the wheel limits; diagnostics: the required force f (N, world), whether
pushing is enabled, the constraint errors, the parts before limiting and their scale factors.
Parameters: `DribbleParams` (units in each field), `RobotConfig` (r, L, γ_i, ω^a_MAX, α^a_MAX,
R_f = apothem + ball radius) and `BallConfig` (m_b, C_rr).

Thesis: 4.1 (ball model (4.1)-(4.3)); 4.3.2 (object controller (4.24)-(4.28)); 4.3.3 (robot
controller (4.29)-(4.52)); 4.3.4 (actuator limits (4.53)-(4.56)); 3.3.2 (torque orientation law,
used for θ̈_r); 3.4 (wheel-space limits).

Object controller. u = -K x - f̂_r (4.25), K of (4.26), on x = (p_b - p_g, v_b) gives
ë = -k_p e - k_d ė (4.27); k_p = λ², k_d = 2λ puts a double pole at s = -λ: critically damped
(4.28). u (N, world) is the force to apply: the friction f̂_r of (4.2) is compensated, against
the ball's velocity while it rolls and against the push when it is at rest (`friction_estimate`).

Admissible ball speed and force (`admissible_ball_motion`). While dribbling the ball sits at R_f
on the robot's x axis, p_r = p_b - R_f (cos θ, sin θ), and the robot orbits the ball at ω = θ̇.
Its robot-frame twist is v^R = Bᵀ(θ) v_b + (0, -R_f ω) with ω, so wheel i's rim moves at
    r φ̇_i = Bᵀ v_b · (-sin γ_i, cos γ_i) + ω (L - R_f cos γ_i)                    (A1.6)
whose worst case over the ball's heading is |v_b| + |ω| h, h = max_i |L - R_f cos γ_i| (0.50 m
on the OmniSocRob: the rear wheel). The acceleration command a = d(v^R)/dt is
    a = Bᵀ (v̇_b - ω J₂ v_b) + (0, -R_f ω̇),   J₂ = [[0, -1], [1, 0]]
(the orbit's centripetal R_f ω² is absorbed by the rotating frame: orbiting a ball at rest takes
constant wheel speeds, though the wheels must still push the chassis round: `traction_rate`),
so r |φ̈_i| ≤ |v̇_b| + ω |v_b| + |ω̇| h. Requiring the robot to turn around
the ball at ω_turn, with ω̇ up to α_turn, while the ball moves at v_max and accelerates at a_max,
within a fraction μ of the wheel limits:
    v_max = min(μ r ω^a_MAX - ω_turn h,  (μ r α^a_MAX - α_turn h - a_max) / ω_turn),
    F_max = m_b (a_max + C_rr g)          (the push includes the friction compensation).
Defaults (ω_turn = 1 rad/s, α_turn = 1 rad/s², a_max = 0.4 m/s², μ = 0.8): v_max = 0.86 m/s
(acceleration-bound; the speed bound is 1.9 m/s), F_max = 0.246 N.

Pole placement (`object_pole`, `place_pole`), every step: λ is the largest value ≤ λ_max for
which the critically damped response predicted from the ball's current state keeps |ė| ≤ v_max,
|ë| ≤ a_max and needs a force that never turns back (`predicted_pull`): the robot only pushes,
from one side, so the ball's own friction must do all the braking a plan asks for; a plan that
brakes harder sends the robot round the ball (the loops of section 7.5). A plan uses 90% of each
limit and is kept while within all of it, so that disturbances do not push it off the boundary
at every step. From rest at distance d: λ = min(e 0.9 v_max/d, sqrt(0.9 a_max/d), λ_max), and
the push condition λ ≤ e sqrt(0.9 C_rr g/d) then follows when a_max ≤ e² C_rr g = 1.09 m/s².
Along a plan the bounds only loosen, so λ rises towards λ_max as the ball nears the goal, and a
raised λ still does not overshoot (λ ≥ -ė/e holds, cf. (3.29)).

Robot controller, in the ball-centred frame q = (x, y, θ) = (p_r - p_b, θ_r):
- constraints c_1: x² + y² = R_f² (4.29), c_2: atan2(-y, -x) = θ (4.30); Jacobian E_F (4.32)
  with α = sqrt(x² + y²), β = sqrt((1 + α²)/α²) (ERRATA 5), complement E_P (4.34);
- a_PN, constraint keeping: centripetal term a_rF = [(ẋ² + ẏ²)/α, 0]ᵀ (4.40, ERRATA 6), the
  ball's acceleration q̈_b and the rotating-frame term (4.44), (4.53);
- a_S, recovery (4.51): critically damped PDs, a_rS on α - R_f and α_θS on c_2; while the ball
  coasts (gate closed, ball rolling) a_rS holds a small gap instead (`coast_standoff`);
- a_PD, the orbit (4.54): θ̈_r along E_P from the torque law (3.43) following a reference that
  turns towards θ_f within the orbit rate and acceleration the wheels leave free (`orbit_step`,
  `orbit_limits`);
- a_F, the push (4.47)-(4.48), f_F = [-F, 0]ᵀ, gated by T_f (4.50, ERRATA 7: τ_F is f_F): only
  while the heading and the robot's bearing to the ball are both within T_f of θ_f (the robot is
  behind the ball w.r.t. f) and the distance is within the possession tolerance, with
  hysteresis (`push_enabled`).
Actuator limits (4.53)-(4.56): a_N = a_PN + a_S is applied whole; a_PD and then a_F get the
largest factors in [0, 1] that keep every wheel within a share of α^a_MAX and, over the coming
T, within ω^a_MAX. So only the push is scaled unless the orbit itself does not fit.

Measured inputs. In the pipeline the robot's pose and the ball come from estimators whose noise
(`MeasurementNoise`, measured there) the printed design does not meet; where it did harm:
- θ_f = atan2(f) of a small f is noise (tenths of a radian at 25 Hz near the goal): a scalar
  Kalman filter on θ_f weighs each f by its size against the force's noise, and an f below two
  of its σ sets neither a direction nor a push (`DirectionFilter`, DIRECTION_SIGNIFICANCE);
- the gate flickered about its thresholds: hysteresis of a few σ (`push_enabled`);
- the front face can only push, so a robot held at R_f by a noisy PD pushes the ball on at
  every excursion and lets it go at the others: the coasting ball decelerated at 0.11 m/s², not
  C_rr g, and overshot the push-only plans (`coast_standoff`);
- the wheel servos lag under the orbit's centripetal load and overshoot saturated ramps
  (`traction_rate`, `wheel_accel_share`);
- a ball rolling in to stop within the goal tolerance has arrived (`rest_point`): the PD would
  otherwise ask to brake it, which takes going round it.

Deviations from the printed text (reasons at the code): E_P q̈ = αβ θ̈_r, not (1/αβ) θ̈_r,
in (4.41)-(4.44); E_F's second row uses α² where (4.32) prints R_f²; F of (4.47) is the part of
f along the push direction (never a pull) rather than ‖f‖; (4.55)-(4.56) give one K_τ to
a_PD + a_F, here a_PD has priority; the torque law follows a profiled reference, not θ_f itself;
λ is placed every step; no force is asked for within the goal tolerance; θ_f is filtered; (4.50)
has hysteresis; (4.51) keeps a gap to a coasting ball; the orbit also respects traction.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from mermaid_lite.config import BallConfig, RobotConfig
from primitives.kinematics import B, B_dot, Matrix, Vector, check_period, wheel_jacobian, wrap_angle
from primitives.orientation import (
    OrientationReference,
    TorqueOrientationParams,
    TorqueOrientationState,
    orientation_torque,
)

G = 9.81  # m/s², as in (4.2)
PLAN_SHARE = 0.9  # a new pole plan uses this share of each limit (`place_pole`)
_PLAN_GRID = np.linspace(0.0, 12.0, 97)  # samples of λt for `predicted_pull`
_PULL_TOL = 0.01  # a planned force may turn back by 1% of the friction deceleration (rounding)
_LAMBDA_FLOOR = 1e-3  # `object_pole` searches λ down to this share of λ_max
_NEGLIGIBLE_RAD_S2 = 1e-12  # a wheel acceleration this small does not bound a scale factor
# f measures a direction only when ‖f‖ exceeds this many σ_f: below it atan2(f) is spread over
# more than ±0.5 rad, no longer a Gaussian measurement of the direction (`filter_direction`).
DIRECTION_SIGNIFICANCE = 2.0
STANDOFF_SIGMAS = 2.0  # gap to the ball while not pushing, in σ of the distance (`coast_standoff`)


# ---------------------------------------------------------------------------------------------
# Parameters and inputs


def _check_positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")


@dataclass(frozen=True)
class DribbleDesign:
    """What the robot must be able to do while dribbling; it sets the admissible ball motion.

    turn_rate_rad_s: ω_turn, the orbit rate around the ball kept available while the ball moves
    at the admissible speed; turn_accel_rad_s2: α_turn, the orbit acceleration kept available;
    ball_accel_m_s2: a_max, the largest ball acceleration the object controller may ask for;
    wheel_margin: μ in (0, 1], the share of the wheel limits the design may use (the rest is left
    to the recovery term and to discretisation).
    """

    turn_rate_rad_s: float = 1.0
    turn_accel_rad_s2: float = 1.0
    ball_accel_m_s2: float = 0.4
    wheel_margin: float = 0.8

    def __post_init__(self) -> None:
        for name in ("turn_rate_rad_s", "turn_accel_rad_s2", "ball_accel_m_s2"):
            _check_positive(name, getattr(self, name))
        if not 0.0 < self.wheel_margin <= 1.0:
            raise ValueError(f"wheel_margin must be in (0, 1], got {self.wheel_margin!r}")


@dataclass(frozen=True)
class DribbleLimits:
    """Admissible ball motion while dribbling (derivation in the module docstring)."""

    v_max_m_s: float  # largest ball speed the robot can accompany
    a_max_m_s2: float  # largest ball acceleration the object controller may ask for
    f_max_n: float  # largest pushing force, m_b (a_max + C_rr g)
    brake_m_s2: float  # C_rr g: the deceleration the ball's own friction gives
    rim_lever_m: float  # h = max_i |L - R_f cos γ_i|: rim speed per rad/s of orbit


@dataclass(frozen=True)
class MeasurementNoise:
    """Standard deviations (per axis) of what the dribbler is fed, from perception/localisation.

    ball_position_m, ball_velocity_m_s: the ball's estimate (m, m/s, world); distance_m,
    bearing_rad: the constraint errors of (4.29)-(4.30) computed from it and the robot's pose
    (m, rad). All zero: exact measurements (`EXACT`). The defaults were measured in the MuJoCo
    pipeline (Table 5, six seeds, estimate minus truth while dribbling): the ball's position
    about 1 cm (the localisation's error), its velocity 0.016-0.024 m/s, the distance 4-6 mm,
    the bearing 0.022-0.025 rad; all correlated over 2-3 frames.
    """

    ball_position_m: float = 0.01
    ball_velocity_m_s: float = 0.02
    distance_m: float = 0.005
    bearing_rad: float = 0.022

    def __post_init__(self) -> None:
        for name in ("ball_position_m", "ball_velocity_m_s", "distance_m", "bearing_rad"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")


EXACT = MeasurementNoise(0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class DribbleParams:
    """Dribbling controller parameters.

    design: the admissible ball motion (`DribbleDesign`).
    lambda_max_rad_s: the object controller's fastest pole (rad/s).
    force_threshold_rad: T_f of (4.50) (rad).
    possession_tolerance_m: pushing also needs |‖p_r - p_b‖ - R_f| within this (m): 2 σ of
    the distance's measurement noise, so that the push starts with the ball against the face
    (at 5 cm it started with the robot still 2 cm short of the ball after the orbit).
    recovery_distance_rad_s, recovery_bearing_rad_s: double poles (rad/s) of the recovery PDs on
    ‖p_r - p_b‖ - R_f and on c_2 (4.51); recovery_accel_max_m_s2 bounds |a_rS| (m/s²). With the
    pipeline's noise (`MeasurementNoise`) the PDs at 4 rad/s turn it into 0.13 m/s² and
    0.6 rad/s² RMS; poles chosen to keep that within C_rr g / 2 (1.7 and 2.1 rad/s) let the
    robot drift up to 7.5 cm from the ball while orbiting it (its wheels slip and its servos lag
    under the centripetal load) and lost the ball in 4 runs of 6. The noise is dealt with where
    it does harm instead: the gap kept while coasting, the gate's hysteresis, θ_f's filter.
    noise: `MeasurementNoise` of the inputs: how much a force of a given size says about its
    direction (`DirectionFilter`), the coasting gap (`coast_standoff`), the gate's hysteresis.
    orbit_pole_rad_s: the double pole (rad/s) of the orbit reference's approach to θ_f for small
    errors (`orbit_step`); its rate and acceleration limits come from the wheel budget.
    orientation: the torque law (3.43) giving θ̈_r (z-plane poles, section 3.3.2), with α_r
    feed-forward of the orbit reference.
    friction_speed_m_s: v_eps (m/s): below this ball speed friction loses the direction of the
    ball's velocity (Coulomb friction at rest opposes the push) and the push must overcome it
    before the ball moves (`friction_estimate`); about C_rr g T, or the velocity noise if larger.
    goal_tolerance_m: once the ball comes to rest within this distance of the goal (m), by
    itself on its friction (`rest_point`), it has arrived and no force is asked for, until that
    is twice as far again: there the PD force is far below the rolling resistance it has to
    overcome, and its direction is set by noise; and a ball rolling in to stop there needs no
    braking the robot could only give by going round it (it did, and lost the ball).
    direction_force_n: f sets the direction θ_f only when ‖f‖ exceeds this (N); a smaller f
    (a ball coasting on its friction as planned) keeps the robot where it is, behind the ball.
    Above it, θ_f is filtered (`DirectionFilter`): a small f's direction is mostly noise.
    wheel_accel_share: the share of α^a_MAX the command may use (4.53)-(4.56). The orbit's start
    holds the rear wheel at the limit for ~0.2 s; each time the command leaves it, the wheel
    servos overshoot the driver's ramp (measured up to 23.3 rad/s² applied on 22 commanded):
    0.9 leaves them that.
    """

    design: DribbleDesign = DribbleDesign()
    lambda_max_rad_s: float = 1.0
    force_threshold_rad: float = math.radians(15.0)
    possession_tolerance_m: float = 0.01
    recovery_distance_rad_s: float = 4.0
    recovery_bearing_rad_s: float = 4.0
    recovery_accel_max_m_s2: float = 1.0
    noise: MeasurementNoise = MeasurementNoise()
    orbit_pole_rad_s: float = 4.0
    orientation: TorqueOrientationParams = field(
        default_factory=lambda: TorqueOrientationParams(feed_forward=True)
    )
    friction_speed_m_s: float = 0.01
    goal_tolerance_m: float = 0.05
    direction_force_n: float = 0.01
    wheel_accel_share: float = 0.9

    def __post_init__(self) -> None:
        for name in ("lambda_max_rad_s", "force_threshold_rad", "possession_tolerance_m",
                     "recovery_distance_rad_s", "recovery_bearing_rad_s",
                     "recovery_accel_max_m_s2", "orbit_pole_rad_s", "friction_speed_m_s",
                     "goal_tolerance_m", "direction_force_n"):
            _check_positive(name, getattr(self, name))
        if self.force_threshold_rad >= math.pi:
            raise ValueError("force_threshold_rad must be below pi")
        if not 0.0 < self.wheel_accel_share <= 1.0:
            raise ValueError(f"wheel_accel_share must be in (0, 1], got {self.wheel_accel_share!r}")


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
# Admissible ball motion


def _rim_budget(robot: RobotConfig, design: DribbleDesign) -> tuple[float, float]:
    """μ r ω^a_MAX (m/s) and μ r α^a_MAX (m/s²): the wheel rim's share for dribbling."""
    mu_r = design.wheel_margin * robot.wheel_radius_m
    return mu_r * robot.max_wheel_speed_rad_s, mu_r * robot.max_wheel_accel_rad_s2


def admissible_ball_motion(
    robot: RobotConfig, ball: BallConfig, design: DribbleDesign = DribbleDesign()
) -> DribbleLimits:
    """v_max, a_max and F_max from the wheel limits and the geometry (module docstring)."""
    R_f = robot.ball_holding_distance_m
    gamma = np.asarray(robot.wheel_angles_rad, dtype=np.float64)
    h = float(np.max(np.abs(robot.wheel_distance_m - R_f * np.cos(gamma))))
    rim_speed, rim_accel = _rim_budget(robot, design)
    v_by_speed = rim_speed - design.turn_rate_rad_s * h
    v_by_accel = (rim_accel - design.turn_accel_rad_s2 * h - design.ball_accel_m_s2) / (
        design.turn_rate_rad_s)
    v_max = min(v_by_speed, v_by_accel)
    if not v_max > 0.0:
        raise ValueError(f"{design} leaves no admissible ball speed (v_max = {v_max:.3g} m/s)")
    brake = ball.rolling_resistance * G
    f_max = ball.mass_kg * (design.ball_accel_m_s2 + brake)
    limits = DribbleLimits(v_max, design.ball_accel_m_s2, f_max, brake, h)
    if traction_rate(limits, design, robot) < design.turn_rate_rad_s:
        raise ValueError(f"{design}: the wheels' traction cannot orbit at ω_turn")
    return limits


def traction_rate(limits: DribbleLimits, design: DribbleDesign, robot: RobotConfig) -> float:
    """The fastest orbit (rad/s) whose chassis acceleration fits the rim acceleration budget.

    Orbiting the ball at ω, with ω̇ up to α_turn, while it accelerates at a_max, the chassis
    accelerates (world frame) by up to a_max + R_f α_turn + R_f ω²; the wheels' traction must
    give that force, as for a rim acceleration of the same size, within μ r α^a_MAX:
    ω ≤ sqrt((μ r α^a_MAX - a_max - R_f α_turn) / R_f) (1.9 rad/s by default). Kinematics alone
    (the wheel speeds are constant on a steady orbit) allowed 4.8 rad/s at rest; in the MuJoCo
    world the robot then orbited at 2.6 rad/s, its wheel servos lagged their set-points by
    0.2-0.4 rad/s under the centripetal load and the robot drifted 1-3 cm away from the ball.
    """
    R_f = robot.ball_holding_distance_m
    _, rim_accel = _rim_budget(robot, design)
    spare = rim_accel - limits.a_max_m_s2 - R_f * design.turn_accel_rad_s2
    return math.sqrt(max(spare, 0.0) / R_f)


def orbit_limits(
    limits: DribbleLimits, design: DribbleDesign, robot: RobotConfig, ball_speed: float
) -> tuple[float, float]:
    """(ω_lim, α_lim): the orbit rate (rad/s) and acceleration (rad/s²) the wheels leave free.

    The budget of `admissible_ball_motion` at the ball's current speed v: rim speed
    v + ω h ≤ μ r ω^a_MAX, rim acceleration a_max + ω v + |ω̇| h ≤ μ r α^a_MAX, keeping α_turn for
    ω̇; and traction (`traction_rate`): the orbit's centripetal acceleration R_f ω² is no
    wheel acceleration (the wheel speeds stay constant) but the wheels must push the chassis
    round with that force all the same. At v ≤ v_max all are at least (ω_turn, α_turn) by
    construction; a slower ball leaves more (a ball at rest: 1.9 rad/s, traction-bound (the
    rim speed alone would allow 4.8), and 2.7 rad/s² by default).
    """
    h, v = limits.rim_lever_m, max(ball_speed, 0.0)
    rim_speed, rim_accel = _rim_budget(robot, design)
    omega_lim = min((rim_speed - v) / h, traction_rate(limits, design, robot))
    if v > 0.0:
        omega_lim = min(omega_lim, (rim_accel - limits.a_max_m_s2
                                    - design.turn_accel_rad_s2 * h) / v)
    # Beyond the admissible speed nothing is left: keep a tenth of the design so the reference
    # still moves (the wheel limits below still hold).
    omega_lim = max(omega_lim, 0.1 * design.turn_rate_rad_s)
    alpha_lim = max((rim_accel - limits.a_max_m_s2 - omega_lim * v) / h,
                    0.1 * design.turn_accel_rad_s2)
    return omega_lim, alpha_lim


# ---------------------------------------------------------------------------------------------
# Object controller (4.24)-(4.28)


def object_gains(lam: float) -> tuple[float, float]:
    """(k_p, k_d) = (λ², 2λ): the double pole s = -λ of (4.28), critically damped."""
    return lam * lam, 2.0 * lam


def _peak_norm(P: Vector, Q: Vector, lam: float) -> float:
    """max over t ≥ 0 of |(P + Q t) e^{-λt}|: at t = 0 or where d/dt |.|² = 0 (a quadratic)."""
    pp, pq, qq = float(P @ P), float(P @ Q), float(Q @ Q)
    # d/dt [(pp + 2 pq t + qq t²) e^{-2λt}] = 0  <=>  λ qq t² + (2 λ pq - qq) t + (λ pp - pq) = 0
    a, b, c = lam * qq, 2.0 * lam * pq - qq, lam * pp - pq
    if a > 0.0:
        disc = b * b - 4.0 * a * c
        roots = [] if disc < 0.0 else [(-b - math.sqrt(disc)) / (2.0 * a),
                                       (-b + math.sqrt(disc)) / (2.0 * a)]
    else:  # Q = 0: |P| e^{-λt} decays from t = 0
        roots = []
    best = pp
    for t in roots:
        if t > 0.0:
            best = max(best, (pp + 2.0 * pq * t + qq * t * t) * math.exp(-2.0 * lam * t))
    return math.sqrt(max(best, 0.0))


def predicted_peaks(e0: Vector, v0: Vector, lam: float) -> tuple[float, float]:
    """(max |ė|, max |ë|) over t ≥ 0 of the critically damped response (4.27) from (e0, v0).

    e(t) = (e0 + c t) e^{-λt}, c = v0 + λ e0, so ė = (v0 - λ c t) e^{-λt} and
    ë = (-λ (v0 + c) + λ² c t) e^{-λt}.
    """
    c = v0 + lam * e0
    return _peak_norm(v0, -lam * c, lam), _peak_norm(-lam * (v0 + c), lam * lam * c, lam)


def predicted_pull(e0: Vector, v0: Vector, lam: float, brake: float) -> float:
    """How far the planned force reverses: max over t ≥ 0 of -u(t)·û(0)/m_b (m/s²), on a grid.

    u(t)/m_b = ë(t) + brake ė/|ė| is the force the response needs (4.25) with the ball's
    friction deceleration `brake` (C_rr g) compensated, û(0) its initial direction. The robot
    can only push, from one side: a plan whose force turns back (> 0 here) would send it round
    the ball, so the ball's own friction must do all the braking the plan asks for. ≤ 0 when the
    force never reverses; 0 if no force is needed.
    """
    t = _PLAN_GRID[:, None] / lam
    c = v0 + lam * e0
    decay = np.exp(-lam * t)
    v = (v0 - lam * c * t) * decay
    a = (-lam * (v0 + c) + lam * lam * c * t) * decay
    speed = np.linalg.norm(v, axis=1, keepdims=True)
    # Friction has no direction on a ball at rest (static friction opposes the push).
    u = a + brake * np.divide(v, speed, out=np.zeros_like(v), where=speed > 1e-6)
    n0 = float(np.linalg.norm(u[0]))
    if n0 == 0.0:
        return 0.0
    return float(np.max(-(u @ u[0]) / n0))


def plan_fits(
    e0: Vector, v0: Vector, lam: float, limits: DribbleLimits, share: float = 1.0,
    push_only: bool = True,
) -> bool:
    """Does the response from (e0, v0) with pole λ keep within share x (v_max, a_max), pushing?

    Pushing: the force does not reverse (`predicted_pull` within 1% of C_rr g) with only
    share x C_rr g of friction to brake.
    """
    v_peak, a_peak = predicted_peaks(e0, v0, lam)
    # A ball already faster than v_max cannot be helped at t = 0; the plan must not speed it up.
    v_allowed = max(share * limits.v_max_m_s, float(np.linalg.norm(v0)))
    if not (v_peak <= v_allowed and a_peak <= share * limits.a_max_m_s2):
        return False
    brake = share * limits.brake_m_s2
    return not push_only or predicted_pull(e0, v0, lam, brake) <= _PULL_TOL * brake


def object_pole(
    e0: Vector, v0: Vector, limits: DribbleLimits, lambda_max: float, share: float = 1.0
) -> tuple[float, bool]:
    """(λ, pushes): the largest λ ≤ λ_max (rad/s) whose response from (e0, v0) fits `plan_fits`.

    The λ that fit need not form one interval (a fast ball closing in fits a small λ that will
    overshoot and a larger one that brakes in time), so λ is scanned down from λ_max in steps
    of 10% to the first that fits, and bisection refines it to 0.1%. A small λ keeps within the
    speed and acceleration (their peaks tend to |v0| and 0). If none down to λ_max/1000 also
    pushes only (the ball is too fast to stop on its friction as a critically damped response
    would), the λ whose force turns back least is returned with pushes = False: the robot then
    coasts behind the ball for a while rather than going round it.
    """
    e0_, v0_ = np.asarray(e0, dtype=np.float64), np.asarray(v0, dtype=np.float64)
    brake = share * limits.brake_m_s2
    least: tuple[float, float] | None = None  # (pull, λ) of the motion-fitting λ pulling least
    hi = lam = lambda_max
    while lam >= _LAMBDA_FLOOR * lambda_max:
        if plan_fits(e0_, v0_, lam, limits, share, push_only=False):
            pull = predicted_pull(e0_, v0_, lam, brake)
            if pull <= _PULL_TOL * brake:
                lo = lam
                while hi - lo > 1e-3 * lo:
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if plan_fits(e0_, v0_, mid, limits, share) else (lo, mid)
                return lo, True
            if least is None or pull < least[0]:
                least = (pull, lam)
        hi, lam = lam, 0.9 * lam
    return (lam if least is None else least[1]), False


def place_pole(
    lam_prev: float | None, e: Vector, v_b: Vector, limits: DribbleLimits, lambda_max: float
) -> float:
    """λ (rad/s) for this step, given last step's (None at the start).

    Always taking the largest λ that fits would keep the ball on the limits' boundary, where
    any disturbance (a closed gate, the zero-order hold) crosses it. So a plan uses
    PLAN_SHARE of each limit; λ is raised when such a plan allows a larger one, kept while it
    still fits the whole limits, and placed again (within the share, else the whole limits)
    when it does not.
    """
    planned, pushes = object_pole(e, v_b, limits, lambda_max, PLAN_SHARE)
    if lam_prev is not None and not (pushes and planned > lam_prev):
        if plan_fits(e, v_b, lam_prev, limits):
            return lam_prev
        if not pushes:
            planned, _ = object_pole(e, v_b, limits, lambda_max)
    return planned


def rolling_weight(v_b: Vector, v_eps: float) -> float:
    """w = min(1, |v_b|/v_eps): how much the ball's friction follows its own velocity."""
    return min(1.0, float(np.linalg.norm(v_b)) / v_eps)


def friction_estimate(v_b: Vector, push_dir: Vector, ball: BallConfig, v_eps: float) -> Vector:
    """f̂_r (N, world) of (4.2), compensated by (4.25): -C_rr m_b g (w v̂_b + (1 - w) push_dir).

    A rolling ball (|v_b| ≥ v_eps, w = 1) meets friction against its velocity. On a ball at rest
    friction opposes the motion the push starts (push_dir, a unit vector), so the compensation
    also overcomes it from rest and the linear model (4.27) holds. In between the two blend:
    a slow ball braked by the push stops within a moment and meets less friction on average.
    """
    speed = float(np.linalg.norm(v_b))
    w = rolling_weight(v_b, v_eps)
    v_hat = v_b / speed if speed > 0.0 else np.zeros(2)
    return np.asarray(-ball.rolling_resistance * ball.mass_kg * G
                      * (w * v_hat + (1.0 - w) * push_dir))


def rest_point(p_b: Vector, v_b: Vector, brake: float) -> Vector:
    """Where the ball comes to rest (m, world) rolling on its friction (brake = C_rr g, m/s²).

    p_b + v_b |v_b| / (2 C_rr g): (4.1)-(4.2) with f = 0 integrated until the ball stops.
    """
    return np.asarray(p_b + v_b * float(np.linalg.norm(v_b)) / (2.0 * brake))


def between_flippers(pose: ArrayLike, ball_p: ArrayLike, robot: RobotConfig,
                     margin_m: float) -> np.ndarray:
    """Whether the ball is held: its centre within R_f + margin_m of the robot's and inside the
    flippers' angle, atan2(gap / 2, R_f) off the robot's x axis (possession, sections 4.2-4.3).

    pose (..., 3): x, y (m, world), θ (rad); ball_p (..., 2) (m, world); broadcast together.
    """
    pose, ball = np.asarray(pose, dtype=np.float64), np.asarray(ball_p, dtype=np.float64)
    dx, dy = ball[..., 0] - pose[..., 0], ball[..., 1] - pose[..., 1]
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    ahead, across = c * dx + s * dy, c * dy - s * dx  # the ball in the robot's frame
    r_f = robot.ball_holding_distance_m
    half_angle = math.atan2(robot.flipper_gap_m / 2.0, r_f)
    return np.asarray((np.hypot(dx, dy) <= r_f + margin_m)
                      & (np.abs(np.arctan2(across, ahead)) <= half_angle))


def ball_acceleration_estimate(v_b: Vector, ball: BallConfig, T: float) -> Vector:
    """p̈_b (m/s², world) of the ball left alone over the coming period T: friction (4.2).

    -C_rr g v_b/|v_b|, except that a ball slower than C_rr g T stops within the period, whose
    mean is then -v_b/T (the finite-difference form section 4.3.3 asks for: the full value
    would make the robot chatter around a ball at rest).
    """
    speed = float(np.linalg.norm(v_b))
    if speed == 0.0:
        return np.zeros(2)
    return np.asarray(-min(ball.rolling_resistance * G, speed / T) * v_b / speed)


def object_force(
    p_b: Vector, v_b: Vector, p_g: Vector, lam: float, ball: BallConfig, v_eps: float
) -> Vector:
    """u = -K x - f̂_r (4.25)-(4.26) with x = (p_b - p_g, v_b): the force to apply (N, world)."""
    k_p, k_d = object_gains(lam)
    u_pd = -ball.mass_kg * (k_p * (p_b - p_g) + k_d * v_b)  # -K x (4.26)
    n = float(np.linalg.norm(u_pd))
    push_dir = u_pd / n if n > 0.0 else np.zeros(2)
    return np.asarray(u_pd - friction_estimate(v_b, push_dir, ball, v_eps))  # (4.25)


def velocity_reference(p_b: Vector, p_g: Vector, lam: float) -> Vector:
    """v_r = -(k_p/k_d)(p_b - p_g) = -(λ/2) e (m/s, world): the ball velocity (4.26) steers to.

    -K x = -m_b (k_p e + k_d v_b) = m_b k_d (v_r - v_b): the PD of (4.25)-(4.26) is a velocity
    loop of gain k_d = 2λ on this reference. Obstacle avoidance acts on it (`steered_force`).
    """
    k_p, k_d = object_gains(lam)
    return np.asarray(-(k_p / k_d) * (np.asarray(p_b) - np.asarray(p_g)))


def steered_force(
    v_r: Vector, v_b: Vector, k_v: float, limits: DribbleLimits, ball: BallConfig, v_eps: float
) -> Vector:
    """u = m_b sat(k_v (v'_r - v_b)) - f̂_r (N, world): the object controller's velocity loop
    (`velocity_reference`) on a reference v'_r that obstacle avoidance changed (section 5.5).

    With k_v = k_d and nothing saturated this is `object_force`. A changed reference has no
    pole plan behind it, so the two limits the plan guarantees are imposed directly on the
    ball's acceleration a = k_v (v'_r - v_b): push only, a · v̂_b ≥ -w C_rr g (the ball brakes
    on its own friction alone; a force against its motion would send the robot round to the
    front of a rolling ball, so the part along -v̂_b beyond that is dropped), then
    |a| ≤ a_max (`admissible_ball_motion`). The gain k_v (1/s) is the loop's, chosen by the
    caller (`Dribbler`: the object controller's fastest k_d = 2 λ_max).
    """
    a = k_v * (np.asarray(v_r, dtype=np.float64) - v_b)
    speed = float(np.linalg.norm(v_b))
    if speed > 0.0:
        v_hat = v_b / speed
        floor = -rolling_weight(v_b, v_eps) * limits.brake_m_s2
        along = float(a @ v_hat)
        if along < floor:
            a = a + (floor - along) * v_hat
    n = float(np.linalg.norm(a))
    if n > limits.a_max_m_s2:
        a = a * (limits.a_max_m_s2 / n)
    u_pd = ball.mass_kg * a
    n = float(np.linalg.norm(u_pd))
    push_dir = u_pd / n if n > 0.0 else np.zeros(2)
    return np.asarray(u_pd - friction_estimate(v_b, push_dir, ball, v_eps))  # (4.25)


@dataclass(frozen=True)
class DirectionFilter:
    """θ_f (rad, world) and its variance P (rad²): a scalar Kalman filter on f's direction.

    The object controller's f carries the ball estimate's noise, m_b sqrt((λ² σ_p)² +
    (2λ σ_v)²) per axis (`force_noise`); across f that turns its direction by that over ‖f‖,
    which near the goal (‖f‖ of a few 10 mN) is tenths of a radian at 25 Hz: the orbit would
    chase it and the gate (4.50) flicker. The direction a plan asks for turns at most at the
    design's orbit rate ω_turn, so θ_f is a random walk of (ω_turn T)² per step, measured by
    atan2(f) with variance (σ_f / ‖f‖)². A large f is followed within a step or two (gain 0.75
    at 0.2 N), a small one barely moves θ_f. With exact measurements θ_f = atan2(f).
    """

    theta: float
    P: float


def force_noise(lam: float, m_b: float, noise: MeasurementNoise) -> float:
    """σ_f (N, per axis) of u = -K x (4.25)-(4.26) fed the ball's estimate with `noise`."""
    k_p, k_d = object_gains(lam)
    return m_b * math.hypot(k_p * noise.ball_position_m, k_d * noise.ball_velocity_m_s)


def filter_direction(
    prev: DirectionFilter | None, f: Vector, sigma_f: float, turn_rate: float, T: float,
    min_force: float, theta: float,
) -> DirectionFilter:
    """One step of `DirectionFilter`: predict over T, update with atan2(f) if ‖f‖ exceeds both
    min_force and DIRECTION_SIGNIFICANCE σ_f (a force that small is coasting, or noise).

    With no filter yet, θ_f starts at atan2(f) (at the heading θ if f has no direction).
    """
    F = float(np.linalg.norm(f))
    r = (sigma_f / F) ** 2 if F > 0.0 else math.inf
    min_force = max(min_force, DIRECTION_SIGNIFICANCE * sigma_f)
    if prev is None:  # the first direction: f's if it has one, else the heading, unknown
        if F > min_force:
            return DirectionFilter(math.atan2(f[1], f[0]), min(r, math.pi**2))
        return DirectionFilter(theta, math.pi**2)
    P = prev.P + (turn_rate * T) ** 2
    if not F > min_force:
        return DirectionFilter(prev.theta, min(P, math.pi**2))
    K = P / (P + r)
    innovation = wrap_angle(math.atan2(f[1], f[0]) - prev.theta)
    return DirectionFilter(wrap_angle(prev.theta + K * innovation), (1.0 - K) * P)


# ---------------------------------------------------------------------------------------------
# Robot controller: constraint geometry (4.29)-(4.35)


def constraint_jacobian(q: Vector) -> tuple[Matrix, Vector]:
    """(E_F (2 x 3), E_P (3,)) at q = (x, y, θ), ball-centred frame (4.32)-(4.34).

    ERRATA 5: α = sqrt(x² + y²) (= R_f on the constraint), β = sqrt((1 + α²)/α²). The second
    row of E_F is the gradient of θ - atan2(-y, -x), (y/α², -x/α², 1)/β; (4.32) prints R_f² for
    α², equal on the constraint, and α² keeps E = [E_P; E_F] orthonormal off it too.
    """
    x, y = float(q[0]), float(q[1])
    alpha = math.hypot(x, y)
    if alpha == 0.0:
        raise ValueError("the robot's centre is at the ball's: the constraints are undefined")
    beta = math.sqrt((1.0 + alpha * alpha) / (alpha * alpha))  # (4.33)
    E_F = np.array([[x / alpha, y / alpha, 0.0],
                    [y / (alpha**2 * beta), -x / (alpha**2 * beta), 1.0 / beta]])  # (4.32)
    E_P = np.array([-y, x, 1.0]) / (alpha * beta)  # (4.34)
    return E_F, E_P


@dataclass(frozen=True)
class ConstraintErrors:
    """c_1 as ‖p_r - p_b‖ - R_f (m), c_2 = wrap(θ - atan2(-y, -x)) (rad), and their rates."""

    distance_m: float
    bearing_rad: float
    distance_rate_m_s: float
    bearing_rate_rad_s: float


def constraint_errors(q: Vector, q_dot: Vector, R_f: float) -> ConstraintErrors:
    """Errors of (4.29)-(4.30) at q = (x, y, θ) with q̇ = (ẋ, ẏ, θ̇), ball-centred frame."""
    x, y = float(q[0]), float(q[1])
    xd, yd, wd = float(q_dot[0]), float(q_dot[1]), float(q_dot[2])
    a2 = x * x + y * y
    alpha = math.sqrt(a2)
    return ConstraintErrors(
        distance_m=alpha - R_f,
        bearing_rad=wrap_angle(float(q[2]) - math.atan2(-y, -x)),
        distance_rate_m_s=(x * xd + y * yd) / alpha,
        bearing_rate_rad_s=wd - (x * yd - y * xd) / a2,  # θ̇ - d/dt atan2(-y, -x)
    )


# ---------------------------------------------------------------------------------------------
# Robot controller: the acceleration parts (4.36)-(4.54)


@dataclass(frozen=True, eq=False)
class ControlParts:
    """Robot-frame accelerations (a_x, a_y, α) of (4.53)-(4.54), before the wheel limits.

    a_N = a_PN + a_S keeps the constraints; a_PD turns the robot round the ball; a_F pushes.
    """

    a_PN: Vector
    a_S: Vector
    a_PD: Vector
    a_F: Vector

    @property
    def a_N(self) -> Vector:
        return np.asarray(self.a_PN + self.a_S)


@dataclass(frozen=True, eq=False)
class ControlInputs:
    """What `control_parts` needs besides the parameters.

    q, q_dot: (x, y, θ) and its rate in the ball-centred frame; v_r: the robot's velocity (m/s,
    world); a_b: the ball's acceleration q̈_b (m/s², world) when left alone or pushed by f;
    theta_ddot_r: θ̈_r (rad/s²) from the orientation law; push_n: the magnitude of f_F (N), 0
    with the gate of (4.50) closed; standoff_m: how far beyond R_f the recovery holds the robot
    (m): 0 while pushing, `coast_standoff` otherwise.
    """

    q: Vector
    q_dot: Vector
    v_r: Vector
    a_b: Vector
    theta_ddot_r: float
    push_n: float
    standoff_m: float = 0.0


def _to_robot_frame(theta: float, q_ddot: Vector) -> Vector:
    """R⁻¹(θ) of (4.37) applied to a ball-frame (world-aligned) acceleration (x, y, θ)."""
    out = np.empty(3)
    out[:2] = B(theta).T @ q_ddot[:2]
    out[2] = q_ddot[2]
    return out


def control_parts(
    inputs: ControlInputs, R_f: float, m_b: float, params: DribbleParams
) -> ControlParts:
    """The parts of a_C = a_P + a_F + a_S (4.52), robot frame."""
    q, q_dot = inputs.q, inputs.q_dot
    theta, omega = float(q[2]), float(q_dot[2])
    E_F, E_P = constraint_jacobian(q)
    alpha = math.hypot(float(q[0]), float(q[1]))
    beta = math.sqrt((1.0 + alpha * alpha) / (alpha * alpha))

    # (4.40), ERRATA 6: a_rF = Ė_F q̇ = [(ẋ² + ẏ²)/α, 0]ᵀ (exact where (4.38) holds).
    a_rF = np.array([(q_dot[0] ** 2 + q_dot[1] ** 2) / alpha, 0.0])
    # (4.53): a_PN = R⁻¹(E⁻¹ [0; -a_rF] - Ṙ(...)) + q̈_b. E is orthonormal, E⁻¹ = Eᵀ. The
    # command is d(v^R)/dt = Bᵀ(p̈_r - Ḃ v^R) with p̈_r = q̈ + q̈_b (4.36)-(4.37): the Ṙ term
    # of (4.44) written with the robot's own velocity v^R.
    v_R = B(theta).T @ inputs.v_r
    a_PN = _to_robot_frame(theta, E_F.T @ (-a_rF))
    a_PN[:2] += B(theta).T @ (inputs.a_b - B_dot(theta, omega) @ v_R)

    # (4.51): R⁻¹ E⁻¹ [0, a_rS, 0]ᵀ lies along the first row of E_F; α_θS acts on θ alone.
    err = constraint_errors(q, q_dot, R_f)
    lam_r, lam_t = params.recovery_distance_rad_s, params.recovery_bearing_rad_s
    a_rS = -(lam_r**2 * (err.distance_m - inputs.standoff_m) + 2.0 * lam_r * err.distance_rate_m_s)
    a_rS = float(np.clip(a_rS, -params.recovery_accel_max_m_s2, params.recovery_accel_max_m_s2))
    alpha_tS = -(lam_t**2 * err.bearing_rad + 2.0 * lam_t * err.bearing_rate_rad_s)
    a_S = _to_robot_frame(theta, E_F[0] * a_rS)
    a_S[2] += alpha_tS

    # (4.54): R⁻¹ E⁻¹ [E_P q̈; 0]. On the constraint q̇ = θ̇ (-y, x, 1) = αβ θ̇ E_Pᵀ, so
    # E_P q̈ = αβ θ̈_r: the printed 1/(αβ) of (4.41)-(4.42) does not follow from (4.34).
    a_PD = _to_robot_frame(theta, E_P * (alpha * beta * inputs.theta_ddot_r))

    # (4.47)-(4.48): f_F = [-F, 0]ᵀ, along the normal of (4.29), towards the ball (ERRATA 7).
    a_F = _to_robot_frame(theta, E_F.T @ np.array([-inputs.push_n, 0.0]) / m_b)
    return ControlParts(a_PN, a_S, a_PD, a_F)


def coast_standoff(params: DribbleParams, v_b: Vector) -> float:
    """The gap (m) the recovery keeps to a coasting ball: STANDOFF_SIGMAS σ_distance.

    (4.29) holds the robot at R_f, but the face can only push: held at the contact with a
    noisy distance, every time the robot is measured too far it closes in and pushes the ball
    on, every time too close it backs off and the ball rolls free. The noise is rectified into a
    push: in the pipeline a coasting ball decelerated at 0.11-0.12 m/s² instead of its C_rr g =
    0.147 m/s², so the push-only plans overshot the goal and the robot went round the ball to
    brake it. Holding a gap of a few σ while the gate is closed lets the ball coast as planned.
    A ball at rest (slower than DIRECTION_SIGNIFICANCE σ_v) is not coasting: none is kept (the
    orbit round it keeps the ball between the flippers, with margin).
    """
    rolling = float(np.linalg.norm(v_b)) > DIRECTION_SIGNIFICANCE * params.noise.ball_velocity_m_s
    return STANDOFF_SIGMAS * params.noise.distance_m if rolling else 0.0


def push_enabled(
    theta: float, bearing: float, theta_f: float, distance_error: float, params: DribbleParams,
    was_open: bool = False,
) -> bool:
    """(4.50): push only from behind the ball w.r.t. f: heading and bearing within T_f of θ_f.

    The bearing is the robot's direction to the ball, atan2(-y, -x); (4.50) checks θ_r only,
    which equals it while (4.30) holds. The ball must also be held (distance within tolerance).
    Hysteresis (`was_open`: the gate was open last step): an open gate closes only beyond
    T_f + 3 σ of the bearing's noise and twice the distance tolerance, so that measurement noise
    about the thresholds does not switch the push on and off at 25 Hz (it did, 10 to 30 times a
    run).
    """
    T_f, tol = params.force_threshold_rad, params.possession_tolerance_m
    if was_open:
        T_f, tol = T_f + 3.0 * params.noise.bearing_rad, 2.0 * tol
    return (abs(wrap_angle(theta - theta_f)) <= T_f and abs(wrap_angle(bearing - theta_f)) <= T_f
            and abs(distance_error) <= tol)


# ---------------------------------------------------------------------------------------------
# Orbit reference for the torque orientation law (section 3.3.2)


@dataclass(frozen=True)
class OrbitReference:
    """The orientation reference θ_ref (rad, unwrapped) and ω_ref (rad/s) the torque law follows."""

    theta: float
    omega: float


def orbit_step(
    ref: OrbitReference, theta_f: float, T: float, omega_lim: float, alpha_lim: float,
    pole: float, turn_rad: float | None = None,
) -> tuple[OrbitReference, float]:
    """(next reference, α_ref (rad/s²)): θ_ref turns towards θ_f with |ω| ≤ ω_lim, |ω̇| ≤ α_lim.

    With e = wrap(θ_f - θ_ref) (or `turn_rad`, the signed angle to turn through when not the
    shorter way: it differs from e by a multiple of 2π): α_ref = clip(2a (ω* - ω_ref), ±α_lim)
    towards the rate ω* = sign(e) min(ω_lim, sqrt(2 · 0.8 α_lim |e|), (a/2) |e|): for a small e
    a linear loop with the double pole s = -a, for a large one the rate from which 80% of α_lim
    still stops in time (the rest lets the rate loop catch up); update ω' = ω + α_ref T,
    θ' = θ + ω' T.
    The torque law (3.43) saturates on a large step of its reference (π when the robot starts on
    the wrong side) and then overshoots; following this profile with α_ref feed-forward it only
    corrects a small tracking error.
    """
    e = wrap_angle(theta_f - ref.theta) if turn_rad is None else turn_rad
    omega_want = math.copysign(
        min(omega_lim, math.sqrt(1.6 * alpha_lim * abs(e)), 0.5 * pole * abs(e)), e)
    alpha_ref = float(np.clip(2.0 * pole * (omega_want - ref.omega), -alpha_lim, alpha_lim))
    omega = ref.omega + alpha_ref * T
    return OrbitReference(ref.theta + omega * T, omega), alpha_ref


# ---------------------------------------------------------------------------------------------
# Actuator limits (4.53)-(4.56)


@dataclass(frozen=True, eq=False)
class LimitedCommand:
    """a_C = k_N a_N + k_PD a_PD + k_F a_F (robot frame) and its wheel accelerations (rad/s²)."""

    a_C: Vector
    wheel_accels: Vector
    k_N: float  # 1 unless the constraint-keeping part alone does not fit
    k_PD: float
    k_F: float


def wheel_bounds(
    phi_dot: Vector, T: float, accel_max: float, speed_max: float
) -> tuple[Vector, Vector]:
    """Per-wheel bounds (lo, hi) on φ̈ (rad/s²): |φ̈| ≤ α^a_MAX and |φ̇ + φ̈ T| ≤ ω^a_MAX (3.44)."""
    phi_dot_ = np.clip(phi_dot, -speed_max, speed_max)  # keeps φ̈ = 0 admissible
    lo = np.maximum(-accel_max, (-speed_max - phi_dot_) / T)
    hi = np.minimum(accel_max, (speed_max - phi_dot_) / T)
    return lo, hi


def fit_interval(
    base: Vector, part: Vector, lo: Vector, hi: Vector
) -> tuple[float, float] | None:
    """The k in [0, 1] with lo ≤ base + k part ≤ hi on every wheel, as (k_lo, k_hi), or None.

    A wheel with part_i > 0 allows k in [(lo_i - base_i)/part_i, (hi_i - base_i)/part_i], one
    with part_i < 0 the same bounds swapped (both bounds, as ERRATA 4 reads (4.20), here for
    (4.55)); one with part_i ≈ 0 needs base_i inside already.
    """
    k_lo, k_hi = 0.0, 1.0
    for b_i, p_i, lo_i, hi_i in zip(base, part, lo, hi, strict=True):
        if abs(p_i) <= _NEGLIGIBLE_RAD_S2:
            if not lo_i - _NEGLIGIBLE_RAD_S2 <= b_i <= hi_i + _NEGLIGIBLE_RAD_S2:
                return None
            continue
        a, b = (lo_i - b_i) / p_i, (hi_i - b_i) / p_i
        k_lo, k_hi = max(k_lo, min(a, b)), min(k_hi, max(a, b))
    return (k_lo, k_hi) if k_lo <= k_hi else None


def limit_to_wheels(
    parts: ControlParts, J: Matrix, r: float, lo: Vector, hi: Vector
) -> LimitedCommand:
    """(4.53)-(4.56): a_N whole, then a_PD, then a_F, each with the largest factor that fits.

    (4.55) gives one K_τ to a_D = a_PD + a_F; giving a_PD priority keeps the robot turning
    towards θ_f (a constraint-compliant motion) and scales only the push unless the orbit itself
    does not fit. a_N is kept whole whenever some share of a_PD makes it fit (a wheel at its
    speed limit allows one sign of acceleration only, so a_N alone may not fit where a_N plus
    part of the orbit does). Otherwise (the ball is beyond the admissible motion) a_N is scaled
    too, and k_N < 1 reports that the constraints will be violated.
    """
    w_N, w_PD, w_F = (J @ a / r for a in (parts.a_N, parts.a_PD, parts.a_F))  # (4.17)
    with_orbit = fit_interval(w_N, w_PD, lo, hi)
    if with_orbit is not None:
        k_N, k_PD = 1.0, with_orbit[1]
    else:
        alone = fit_interval(np.zeros_like(w_N), w_N, lo, hi)  # 0 is always inside
        k_N = alone[1] if alone is not None else 0.0
        orbit = fit_interval(k_N * w_N, w_PD, lo, hi)
        k_PD = orbit[1] if orbit is not None else 0.0
    base = k_N * w_N + k_PD * w_PD
    push = fit_interval(base, w_F, lo, hi)
    k_F = push[1] if push is not None else 0.0
    wheels = np.clip(base + k_F * w_F, lo, hi)  # the clip removes last-bit rounding only
    a_C = k_N * parts.a_N + k_PD * parts.a_PD + k_F * parts.a_F  # (4.56)
    return LimitedCommand(np.asarray(a_C), wheels, k_N, k_PD, k_F)


# ---------------------------------------------------------------------------------------------
# The state object


@dataclass(frozen=True, eq=False)
class DribbleCommand:
    """One step's output: the robot-frame acceleration command and diagnostics."""

    acceleration: Vector  # a_C = (a_x, a_y, α): m/s², m/s², rad/s², robot frame
    force: Vector  # f (N, world) required by the object controller
    theta_f: float  # its direction (rad, world)
    pushing: bool  # the gate of (4.50) is open and a force is required
    arrived: bool  # the ball is within the goal tolerance: no force is required
    errors: ConstraintErrors  # of (4.29)-(4.30)
    heading_error_rad: float  # wrap(θ - θ_f)
    pole_rad_s: float  # the object controller's λ this step
    parts: ControlParts  # before the wheel limits
    k_N: float
    k_PD: float
    k_F: float
    wheel_accels: Vector  # rad/s², one per wheel, within the limits
    steered: bool = False  # obstacle avoidance changed the object controller's reference (5.5)


Steering = Callable[[Vector, Vector, Vector, float], Vector]
"""Obstacle avoidance on the ball's motion (section 5.5): (p_b, v_b, v_r, T) -> v'_r, the
object controller's velocity reference (`velocity_reference`) made safe, m and m/s, world."""

Standing = Callable[[Vector, float, float], tuple[float, float]]
"""Where the robot may stand behind the ball: (p_b, θ_ref, θ_f) -> (θ'_f, turn), the push
direction to use instead of θ_f and the signed turn from θ_ref to it (rad, world), e.g.
`primitives.avoidance.clear_orbit`."""


class Dribbler:
    """Drives the ball to a goal by pushing it (section 4.3): configure once, `step` per tick."""

    def __init__(
        self, robot: RobotConfig, ball: BallConfig, params: DribbleParams = DribbleParams(),
        steer: Steering | None = None, standing: Standing | None = None,
    ) -> None:
        """`steer`, if given, is obstacle avoidance acting on the ball's motion (section 5.5):
        it gets the object controller's velocity reference v_r and returns a safe one
        (`Steering`), which the object controller then follows (`steered_force`).
        `standing`, if given, moves the push direction θ_f to where the robot may stand and
        picks the way round the ball (`Standing`); without it the robot turns the shorter way."""
        self._robot, self._ball, self._params = robot, ball, params
        self._steer, self._standing = steer, standing
        self.limits = admissible_ball_motion(robot, ball, params.design)
        self._J = wheel_jacobian(robot.wheel_angles_rad, robot.wheel_distance_m)
        self._R_f = robot.ball_holding_distance_m
        self.reset()

    def reset(self) -> None:
        """Forget the pole, the orbit reference, the orientation loop's memory, θ_f, the gate,
        arrival."""
        self._orbit: OrbitReference | None = None
        self._orientation = TorqueOrientationState()
        self._direction: DirectionFilter | None = None
        self._pushing = False  # the gate (4.50) was open last step
        self._arrived = False
        self._lam: float | None = None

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

        # Object controller (4.25)-(4.28), silent once the ball has arrived (with hysteresis).
        lam = self._lam = place_pole(self._lam, p_b - p_g, v_b, self.limits,
                                     p.lambda_max_rad_s)
        to_goal = float(np.linalg.norm(rest_point(p_b, v_b, self.limits.brake_m_s2) - p_g))
        self._arrived = to_goal <= (2.0 if self._arrived else 1.0) * p.goal_tolerance_m
        f = (np.zeros(2) if self._arrived
             else object_force(p_b, v_b, p_g, lam, ball, p.friction_speed_m_s))
        steered = False
        if self._steer is not None and not self._arrived:  # (5.5): avoid with the ball's motion
            v_r = velocity_reference(p_b, p_g, lam)
            v_safe = np.asarray(self._steer(p_b, v_b, v_r, T), dtype=np.float64)
            steered = not np.array_equal(v_safe, v_r)
            if steered:
                f = steered_force(v_safe, v_b, object_gains(p.lambda_max_rad_s)[1],
                                  self.limits, ball, p.friction_speed_m_s)
        sigma_f = force_noise(lam, ball.mass_kg, p.noise)
        self._direction = filter_direction(self._direction, f, sigma_f,
                                           p.design.turn_rate_rad_s, T, p.direction_force_n, theta)
        theta_f = self._direction.theta
        if self._orbit is None:
            self._orbit = OrbitReference(theta, omega)
        turn = None
        if self._standing is not None:
            theta_f, turn = self._standing(p_b, self._orbit.theta, theta_f)

        # Ball-centred frame (section 4.3.3) and the gate (4.50).
        q = np.array([pose[0] - p_b[0], pose[1] - p_b[1], theta])
        q_dot = np.array([vel[0] - v_b[0], vel[1] - v_b[1], omega])
        err = constraint_errors(q, q_dot, self._R_f)
        bearing = math.atan2(-q[1], -q[0])
        # (4.47) pushes with F = ‖f‖; the robot can give only the part of f along its push
        # direction (to the ball): ‖f‖ cos δ, δ ≤ T_f, once the gate is open, and no pull when
        # f points back at it (a coasting ball asking for a little more braking than friction).
        # A push below DIRECTION_SIGNIFICANCE σ_f is noise about a coasting plan: none is
        # started (one under way goes on while f still pushes: hysteresis, as for the gate).
        F_push = max(0.0, float(f @ (-q[:2])) / math.hypot(q[0], q[1]))
        was_open = self._pushing
        push = self._pushing = (
            F_push > (0.0 if was_open else DIRECTION_SIGNIFICANCE * sigma_f)
            and push_enabled(theta, bearing, theta_f, err.distance_m, p, was_open))

        # θ̈_r: the torque law (3.43) following the orbit reference towards θ_f.
        omega_lim, alpha_lim = orbit_limits(self.limits, p.design, rob, float(np.linalg.norm(v_b)))
        orbit = self._orbit
        self._orbit, alpha_ref = orbit_step(orbit, theta_f, T, omega_lim, alpha_lim,
                                            p.orbit_pole_rad_s, turn)
        theta_ddot, self._orientation = orientation_torque(
            self._orientation, theta, OrientationReference(orbit.theta, orbit.omega, alpha_ref),
            T, p.orientation,
        )

        # q̈_b of (4.44) and F of (4.47). Pushed, the ball meets the friction the object
        # controller compensates; below v_eps that friction is static and the ball moves only
        # once the push overcomes it, so that share goes with the push (a push scaled by the
        # limits must not make the robot back away from a ball at rest). Left alone: (4.2).
        if push:
            w = rolling_weight(v_b, p.friction_speed_m_s)
            rolling = friction_estimate(v_b, np.zeros(2), ball, p.friction_speed_m_s)
            a_b = rolling / ball.mass_kg  # -C_rr g w v̂_b
            push_n = max(F_push - (1.0 - w) * ball.rolling_resistance * ball.mass_kg * G, 0.0)
        else:
            a_b, push_n = ball_acceleration_estimate(v_b, ball, T), 0.0
        standoff = 0.0 if push else coast_standoff(p, v_b)
        parts = control_parts(ControlInputs(q, q_dot, vel[:2], a_b, theta_ddot, push_n, standoff),
                              self._R_f, ball.mass_kg, p)

        # Actuator limits (4.53)-(4.56).
        v_R = B(theta).T @ vel[:2]
        phi_dot = self._J @ np.array([v_R[0], v_R[1], omega]) / rob.wheel_radius_m
        lo, hi = wheel_bounds(phi_dot, T, p.wheel_accel_share * rob.max_wheel_accel_rad_s2,
                              rob.max_wheel_speed_rad_s)
        limited = limit_to_wheels(parts, self._J, rob.wheel_radius_m, lo, hi)
        return DribbleCommand(
            acceleration=limited.a_C, force=f, theta_f=theta_f, pushing=push,
            arrived=self._arrived, errors=err, heading_error_rad=wrap_angle(theta - theta_f),
            pole_rad_s=lam, parts=parts, k_N=limited.k_N, k_PD=limited.k_PD, k_F=limited.k_F,
            wheel_accels=limited.wheel_accels, steered=steered,
        )
