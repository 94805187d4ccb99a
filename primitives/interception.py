"""Moving-ball interception: IPNG, point tracking and braking, section 4.2 of the thesis; and
mode "planned", the active prediction-planning-execution the section cites [15], [16].

State (`Interceptor`): the active `InterceptionMode`, whether the final switch to point tracking
(t_S2) has happened, the shaped bearing (θ_s rad, ω_s rad/s), the torque orientation
controller's e_{n-1} (rad) and the last commanded world acceleration (m/s²). Everything else is
a pure function.
Inputs: `RobotState` — position p_r (m), orientation θ_r (rad), velocity ṗ_r (m/s) and angular
velocity ω (rad/s), world frame; `BallState` — position p_b (m), velocity ṗ_b (m/s) and
acceleration p̈_b (m/s²), world frame, from perception; the measured sample period T (s).
Output: `InterceptionCommand` — the chassis linear acceleration a = [a_x, a_y] (m/s², ROBOT
frame) and angular acceleration α (rad/s²) an acceleration-type `Command` carries, always within
the wheel limit α^a_MAX as sent; the mode; diagnostics (interception point, LOS, λ, a_b).
Parameters (`InterceptionParams`): R_f and d_i (m), the navigation constant N, the tracking
pole λ (rad/s), the braking deceleration K (m/s²), the tolerances of the conditions at I, the
ball model's C_rr, the orientation controller; the wheel limits come as `WheelLimits`.

Thesis: ball model 4.1 (4.1)-(4.3); interception trajectory 4.2.2 (4.4)-(4.6); IPNG 4.2.4
(4.7)-(4.16); signal conditioning 4.2.5 (4.17)-(4.20), ERRATA 4; point tracking onto p_i with an
overshoot-free λ 4.2.6 (4.21) with 3.2 (3.28)-(3.30); the switching of 4.2.7 / figure 16 and
braking (4.23); orientation by the torque controller of 3.3.2 facing the ball (condition 4);
saturation 3.4.

Choices (the thesis leaves them open):
- d_i = R_f + 0.05 m = 0.35 m (ERRATA 8: d_i > R_f, as small as possible).
- K = C_rr g + v_c² / (2 (d_i - R_f)) with v_c = 0.2 m/s: braking from I then meets the ball at
  v_c, inside δ_v = 0.3 m/s. 0.44 m/s² for the ball of section 7.4 (0.55 m/s² for C_rr = 0.015),
  close to the ≈ 0.46 m/s² the thesis' t_S3 = 6.87 s -> t_total = 8.50 s implies.
- N = 3 (> 2 for guaranteed interception [31]; the classical choice: the LOS rate falls as
  θ̇ ∝ r^(N-2), linearly with the range, without the large early commands of N ≥ 4).
- λ_desired = 1.5 rad/s; λ_max = 1/(10 T) (section 3.2, the validity of the continuous law).
- t_S2: in IPNG, robot and ball are predicted one step ahead (robot: the IPNG command held for T;
  ball: the model of 4.1) and the λ search is run there with `switch_margin` (10 %) of the wheel
  budget kept in reserve; if no λ is both overshoot-free and within those limits, tracking
  takes over now, the last step at which it still can. IPNG is entered (t_S1) only if tracking
  could still take over after one IPNG step, and left again if V_R < V_B - 0.05 m/s.
- Overshoot (3.28)-(3.30) is judged per world component as in the thesis, with a tolerance:
  λ must keep each component's crossing of zero below `overshoot_tol_m` = 1 cm (0 m gives the
  condition λ ≥ -ė(0)/e(0), with the sign misprint of (3.30) corrected as in
  `primitives.tracking.overshoots`).
- The angular acceleration is clipped to 25 % of the wheel budget before the linear part is
  computed, so (4.18)-(4.20) and (4.21) see the α actually sent, and the driver's saturation
  never has to distort a command.
- Condition 4: the bearing λ(t) is shaped (`shape_bearing`) to 80 % of that angular budget and
  to |ω| ≤ min(4 rad/s, 0.5 m/s² / |ṗ_r|) before the torque controller (with α feed-forward)
  follows it: clipped, the lead law of (3.43) (K = η/T²) overshoots and can keep the robot
  spinning, and turning at ω while moving at |v| costs ω|v| of linear acceleration (the Ḃ v of
  (3.15)), which would take tracking out of its limits.
- Besides (4.20), a_b also keeps the wheel speeds after one step within ω^a_MAX (an extension:
  accelerating a wheel beyond its speed limit only misleads the one-step prediction).
- A ball slower than `rest_speed_m_s` has no direction of motion: I is then placed on the
  robot's side, p_i = p_b + d_i (p_r - p_b)/|p_r - p_b|; braking there only stops the robot (the
  final approach to a ball at rest is left to the caller).
- (4.5)-(4.6) are used as printed (straight path): the term d_i dv̂_b/dt, zero for a ball
  slowed by rolling friction only, is neglected.
- The ball is not avoided here: figure 12 and section 5.5 put a ball-avoidance block after the
  control selection; `Interceptor(avoid=...)` takes it (world acceleration in and out).

Mode "planned" (not in the thesis; `primitives.intercept_planning` does the work, its
docstring has the method): every tick the ball is predicted (4.1) and the earliest time t* at
which the robot can be on the ball's path ahead of it, at I with the ball's velocity or closer
and already closing, is found for a time-optimal per-axis bang-bang profile in the ball's path
frame whose box of accelerations fits the wheels (3.56) at the present heading and at the
heading of contact, with `PlanningParams.accel_margin - angular_reserve` of α^a_MAX; the first
step of the fastest safe profile (clear of the ball unless on its path) is commanded, through
the avoidance. Re-planning every tick absorbs prediction errors and bounces. On the path, within
closing_entry_m and facing the ball, the closing law brings the ball in at v_c (the thesis'
(I-F) segment, with the speed shaped instead of a constant K), then the hold brakes. Choices:
- PLANNED faces ∠(-d) (d: the ball's filtered direction of motion, turned by the side and with
  the ball's predicted path where it bounces before the meeting), the bearing λ(t) will have
  at contact, so the turn is made early and at the speed-dependent rate limit
  turn_coupling_m_s2 / |ṗ_r| (1 m/s² of ω|v|), with α first (its share of the wheels, which
  the plan leaves out): with linear priority (3.4) the plan took the wheels and the heading,
  shaped for an α it did not get, overshot the bearing by up to 1.2 rad at the end of the turn.
  CLOSING and the hold face λ(t), low-pass filtered, with α first.
- The hold brakes at C_rr g + 0.1 m/s² for 0.5 s (an early contact estimate must not speed up
  the meeting), then at K; pushing a ball (moving towards it) it brakes at 0.8 C_rr g at most,
  or the ball would roll off the face. A ball estimated R_f + release_m away again is lost:
  back to PLANNED.
- A rolling ball may also be met ahead and 45° to either side (d turned), whichever side's
  plan or turn ends sooner: braking then presses the ball into the face and a flipper. A slow
  ball rolling away from a robot close behind it (a ball the face knocked ahead, most often)
  may be caught up from behind (d reversed): going round it to meet it ahead took seconds and
  often knocked it again (`Interceptor._choose_side`).
- The flippers are the ball's width apart: CLOSING stops short of their tips until the ball
  is on the robot's axis and the robot slow across the ball's path; the approach line d is
  kept from CLOSING on (a ball at rest: the robot's own bearing).
- The prediction bounces the ball off the field's walls, the goals' nets and the static
  obstacles of the tick (`predict_ball` with `BallModel.walls`, `BallModel.nets` and discs),
  the targets turn with it (`ball_heading`), and no target may put the robot beyond the
  walls, at a net or in an obstacle (`KeepOut`), nor where the hold would carry robot and
  ball into one before it has the ball; a ball at rest is met from the free side nearest the
  robot's (`Interceptor._free_side`).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike

from mermaid_lite.config import BallConfig, FieldConfig, RobotConfig
from primitives.intercept_planning import (
    ApproachPlan,
    KeepOut,
    PlanningParams,
    closing_acceleration,
    closing_time,
    contact_speed,
    on_closing_curve,
    plan_approach,
    seat_acceleration,
    turn_time,
)
from primitives.kinematics import B, B_dot, Vector, check_period, wrap_angle
from primitives.limits import WheelLimits, admissible_gain, largest_fit
from primitives.orientation import (
    OrientationReference,
    TorqueOrientationParams,
    TorqueOrientationState,
    face_point,
    orientation_torque,
)

if TYPE_CHECKING:
    from primitives.intercept_optimal import ApproachStep, RecedingApproach

G_M_S2 = 9.81  # g of (4.2)
_TINY = 1e-12
# Samples of λ when no λ fits the wheels: the one with the smallest peak wheel value is used.
_FALLBACK_SAMPLES = 33
# Directions of the 1-D projections in `min_intercept_time` (over [0, π)) and its time grids.
_BOUND_DIRECTIONS = 24
_BOUND_GRID = 96
_BOUND_REFINE = 48
_PATH_GRID_S = 0.01  # grid of `min_intercept_time` along a given ball path (s)
# Part of the angular budget the shaped bearing may use: the rest corrects tracking errors.
_SHAPER_SHARE = 0.8
# A ball at rest is met from the free side nearest the robot's, among 2 * this many (`_free_side`).
_FREE_SIDE_STEPS = 12
# Of C_rr g, the most the hold brakes at while it pushes the ball (harder, the ball rolls off).
_PUSHING_SHARE = 0.8
# Mode "optimal": the ball predicted with its bounces this far from its free roll (m) leaves
# the problem's path, which planned's planner then takes over from.
_FREE_ROLL_TOL_M = 0.01


def _vec(x: ArrayLike) -> Vector:
    return np.asarray(x, dtype=np.float64).reshape(2)


# ------------------------------------------------------------------------------------------
# 4.1 Ball model
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Walls:
    """A rectangular barrier centred on the world origin (not in the thesis): the half sizes (m)
    of its inner faces."""

    half_x_m: float
    half_y_m: float

    def __post_init__(self) -> None:
        if not (self.half_x_m > 0.0 and self.half_y_m > 0.0):
            raise ValueError(f"wall half sizes must be > 0 m, got {self.half_x_m!r}, "
                             f"{self.half_y_m!r}")

    @classmethod
    def from_config(cls, field: FieldConfig) -> Walls | None:
        """The field's walls at the outer edge of the run-off area, or None without walls."""
        if not field.walls:
            return None
        return cls(field.length_m / 2.0 + field.margin_m, field.width_m / 2.0 + field.margin_m)

    def box(self, radius_m: float) -> Vector:
        """Half sizes (m) of the box a disc of radius_m keeps its centre in."""
        return np.array([self.half_x_m - radius_m, self.half_y_m - radius_m])


Disc = tuple[Vector, float]
"""A static round obstacle: centre (m, world) and radius (m)."""

Segment = tuple[Vector, Vector]
"""A thin static barrier, a goal's net: its end points (m, world)."""


@dataclass(frozen=True)
class Goal:
    """A goal's inside (not in the thesis): the x of its goal line and of its back net (m,
    world) and the half width between its side nets (m)."""

    x_line_m: float
    x_back_m: float
    half_width_m: float

    def nets(self) -> tuple[Segment, ...]:
        """The side nets and the back net, their inner faces (the posts at the mouth's ends):
        the mouth stays open."""
        x_line, x_back, w = self.x_line_m, self.x_back_m, self.half_width_m
        return ((np.array([x_line, w]), np.array([x_back, w])),
                (np.array([x_line, -w]), np.array([x_back, -w])),
                (np.array([x_back, -w]), np.array([x_back, w])))

    def contains(self, p: ArrayLike) -> bool:
        """Whether p (m, world) is behind the goal line, within the nets."""
        x, y = (float(c) for c in np.asarray(p, dtype=np.float64))
        lo, hi = sorted((self.x_line_m, self.x_back_m))
        return lo < x < hi and abs(y) < self.half_width_m

    def way_out(self, p: ArrayLike, clearance_m: float) -> Vector:
        """The point clearance_m in front of the goal line, level with p (m, world) but
        clearance_m within the mouth: where a robot inside leaves to."""
        out = math.copysign(1.0, self.x_line_m - self.x_back_m)
        room = max(self.half_width_m - clearance_m, 0.0)
        return np.array([self.x_line_m + out * clearance_m,
                         float(np.clip(np.asarray(p, dtype=np.float64)[1], -room, room))])


def field_goals(field: FieldConfig) -> tuple[Goal, ...]:
    """The field's two goals, at +x (yellow) and -x (blue)."""
    half_l = field.length_m / 2.0
    return tuple(Goal(sign * half_l, sign * (half_l + field.goal_depth_m), field.goal_width_m / 2.0)
                 for sign in (1.0, -1.0))


def goal_nets(field: FieldConfig) -> tuple[Segment, ...]:
    """The nets of the field's goals (`Goal.nets`)."""
    return tuple(net for goal in field_goals(field) for net in goal.nets())


@dataclass(frozen=True)
class BallModel:
    """Rolling resistance C_rr (dimensionless) and g (m/s²) of (4.2): deceleration C_rr g. Not
    in the thesis: the field's walls (None: an open plane), the goals' nets, the ball's radius
    (m), and what a bounce off a wall, a net or an obstacle keeps of the ball's velocity across
    (restitution) and along (tangential) the surface. Measured in the world of `world.model`
    (a rolling ball, 0.4-3 m/s, head-on to 60°, walls and obstacles alike): 0.09-0.47 across,
    rising with the speed, and 0.83-0.92 along."""

    c_rr: float = 0.015
    g_m_s2: float = G_M_S2
    walls: Walls | None = None
    nets: tuple[Segment, ...] = ()
    radius_m: float = 0.11
    restitution: float = 0.2
    tangential: float = 0.9

    def __post_init__(self) -> None:
        if not (math.isfinite(self.c_rr) and self.c_rr >= 0.0):
            raise ValueError(f"c_rr must be finite and >= 0, got {self.c_rr!r}")
        if not (math.isfinite(self.g_m_s2) and self.g_m_s2 > 0.0):
            raise ValueError(f"g must be finite and > 0 m/s^2, got {self.g_m_s2!r}")
        for name in ("restitution", "tangential"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)!r}")

    @classmethod
    def from_config(cls, ball: BallConfig, field: FieldConfig | None = None) -> BallModel:
        """C_rr and the radius from the ball; the walls and the goals' nets from `field` if
        given."""
        if field is None:
            return cls(c_rr=ball.rolling_resistance, radius_m=ball.radius_m)
        return cls(c_rr=ball.rolling_resistance, radius_m=ball.radius_m,
                   walls=Walls.from_config(field), nets=goal_nets(field))

    @property
    def deceleration_m_s2(self) -> float:
        """|f_r| / m_B = C_rr g (m/s²) (4.2)."""
        return self.c_rr * self.g_m_s2


def ball_acceleration(v_b: ArrayLike, model: BallModel) -> Vector:
    """p̈_b = f_r / m_B = -C_rr g v̂_b (4.1)-(4.2) with no external force; 0 at rest."""
    v = _vec(v_b)
    speed = float(np.hypot(*v))
    if speed == 0.0:
        return np.zeros(2)
    return -model.deceleration_m_s2 * v / speed


def ball_time_to_stop(v_b: ArrayLike, model: BallModel) -> float:
    """|ṗ_b| / (C_rr g) (s): when the friction of (4.2) stops the ball (inf if C_rr = 0)."""
    speed = float(np.hypot(*_vec(v_b)))
    if speed == 0.0:
        return 0.0
    c = model.deceleration_m_s2
    return speed / c if c > 0.0 else math.inf


def _rolled(p: Vector, v: Vector, t: np.ndarray, model: BallModel) -> tuple[Vector, Vector]:
    """(4.3) with f = 0 on an open plane: a straight line, decelerating at C_rr g until at
    rest."""
    speed = float(np.hypot(*v))
    if speed == 0.0:
        shape = t.shape + (2,)
        return np.broadcast_to(p, shape).copy(), np.zeros(shape)
    u = v / speed
    c = model.deceleration_m_s2
    t_eff = np.minimum(t, ball_time_to_stop(v, model))
    s = speed * t_eff - 0.5 * c * t_eff**2  # distance travelled
    w = speed - c * t_eff  # speed left
    return p + s[..., None] * u, w[..., None] * u


def _path_time(s: float, speed: float, c: float) -> float:
    """The time (s) the rolling ball takes to cover s m from `speed`."""
    if c == 0.0:
        return s / speed
    return (speed - math.sqrt(max(speed * speed - 2.0 * c * s, 0.0))) / c


def _disc_contact(q: Vector, u: Vector, R: float) -> tuple[float, Vector] | None:
    """(s, outward unit normal) where a point at q from a disc's centre, moving along u, meets
    the disc of radius R; None if it moves away or passes it by."""
    b, gap2 = float(q @ u), float(q @ q) - R * R
    if b >= 0.0 or b * b < gap2:
        return None
    s = max(0.0, -b - math.sqrt(max(b * b - gap2, 0.0)))
    hit = q + s * u
    return s, hit / float(np.hypot(*hit))


def _segment_contact(p: Vector, u: Vector, a: Vector, b: Vector, R: float
                     ) -> tuple[float, Vector] | None:
    """The same for the points within R of the segment a-b: its faces, then its ends."""
    t = (b - a) / float(np.hypot(*(b - a)))
    n = np.array([-t[1], t[0]])
    h, un = float((p - a) @ n), float(u @ n)
    side = 1.0 if h >= 0.0 else -1.0
    if un * side < 0.0:  # moving towards the segment's line
        s = max(0.0, (side * R - h) / un) if abs(h) > R else 0.0
        along = float((p + s * u - a) @ t)
        if 0.0 <= along <= float(np.hypot(*(b - a))):
            return s, side * n
    hits = [hit for end in (a, b) if (hit := _disc_contact(p - end, u, R)) is not None]
    return min(hits, key=lambda hit: hit[0]) if hits else None


def _next_bounce(p: Vector, v: Vector, model: BallModel, discs: Sequence[Disc]
                 ) -> tuple[float, Vector] | None:
    """(s, outward unit normal) of the rolling ball's next contact with a wall, a goal's net or
    a disc, or None if it stops first; 0 s for a ball already touching one it moves into."""
    speed = float(np.hypot(*v))
    if speed == 0.0:
        return None
    c = model.deceleration_m_s2
    reach = speed * speed / (2.0 * c) if c > 0.0 else math.inf  # distance to rest
    u = v / speed
    hits: list[tuple[float, Vector]] = []
    if model.walls is not None:
        box = model.walls.box(model.radius_m)
        for axis in (0, 1):
            if u[axis] != 0.0:
                side = math.copysign(float(box[axis]), float(u[axis]))
                s = max(0.0, (side - float(p[axis])) / float(u[axis]))
                hits.append((s, -np.sign(u[axis]) * (np.arange(2) == axis)))
    hits += [hit for a, b in model.nets
             if (hit := _segment_contact(p, u, a, b, model.radius_m)) is not None]
    hits += [hit for centre, radius in discs
             if (hit := _disc_contact(p - centre, u, radius + model.radius_m)) is not None]
    best = min((hit for hit in hits if hit[0] < reach), key=lambda hit: hit[0], default=None)
    if best is None:
        return None
    return _path_time(best[0], speed, c), best[1]


_MAX_BOUNCES = 4  # bounces the prediction follows (a corner takes two)


def _rolls(p: Vector, v: Vector, model: BallModel, discs: Sequence[Disc]
           ) -> list[tuple[float, Vector, Vector]]:
    """(start s, p, v) of each straight roll of the ball: one on an open plane, one more after
    each bounce off a wall or a disc."""
    rolls, start = [(0.0, p, v)], 0.0
    for _ in range(_MAX_BOUNCES):
        hit = _next_bounce(p, v, model, discs)
        if hit is None:
            break
        dt, normal = hit
        p, v = (x[0] for x in _rolled(p, v, np.array([dt]), model))
        across = float(v @ normal) * normal
        v = model.tangential * (v - across) - model.restitution * across
        start += dt
        rolls.append((start, p, v))
    return rolls


def _check_horizon(tau: ArrayLike) -> np.ndarray:
    t = np.asarray(tau, dtype=np.float64)
    if np.any(t < 0.0):
        raise ValueError("prediction horizon must be >= 0 s")
    return t


def predict_ball(
    p_b: ArrayLike, v_b: ArrayLike, tau: ArrayLike, model: BallModel, discs: Sequence[Disc] = ()
) -> tuple[Vector, Vector]:
    """(p_b(τ), ṗ_b(τ)) (m, m/s, world) after τ ≥ 0 s of (4.3) with f = 0.

    The ball decelerates at C_rr g along -v̂_b on a straight line until it stops, then stays.
    Not in the thesis: it bounces off `model.walls` and the static `discs`, keeping
    `restitution` of its speed across the surface and `tangential` of it along. τ may be an
    array of shape (k,): the results then have shape (k, 2).
    """
    t = _check_horizon(tau)
    rolls = _rolls(_vec(p_b), _vec(v_b), model, discs)
    pos, vel = _rolled(rolls[0][1], rolls[0][2], t, model)
    for start, p, v in rolls[1:]:
        later = t > start
        if np.any(later):
            pos[later], vel[later] = _rolled(p, v, t[later] - start, model)
    return pos, vel


def ball_heading(p_b: ArrayLike, v_b: ArrayLike, tau: ArrayLike, model: BallModel,
                 discs: Sequence[Disc] = ()) -> Vector:
    """The direction (unit, world) of the ball's roll in progress after τ s, or of its last
    roll once at rest ((0, 0) for a ball at rest now): v̂_b on an open plane; it changes at
    each bounce (`predict_ball`)."""
    t = _check_horizon(tau)
    rolls = _rolls(_vec(p_b), _vec(v_b), model, discs)
    out = np.zeros(t.shape + (2,))
    for start, _, v in rolls:
        speed = float(np.hypot(*v))
        if speed > 0.0:
            out[t >= start] = v / speed
    return out


# ------------------------------------------------------------------------------------------
# States, parameters, outputs
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RobotState:
    """p_r (m), θ_r (rad), ṗ_r (m/s) and ω (rad/s), all world frame."""

    p: Vector
    theta: float
    v: Vector
    omega: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "p", _vec(self.p))
        object.__setattr__(self, "v", _vec(self.v))

    @property
    def v_robot(self) -> Vector:
        """The chassis velocity in the robot frame, B⁻¹(θ) ṗ_r (m/s)."""
        return np.asarray(B(self.theta).T @ self.v)


@dataclass(frozen=True, eq=False)
class BallState:
    """p_b (m), ṗ_b (m/s) and p̈_b (m/s²), world frame (perception's estimate)."""

    p: Vector
    v: Vector
    a: Vector = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        for name in ("p", "v", "a"):
            object.__setattr__(self, name, _vec(getattr(self, name)))


# A robot with an active ball handler (`RobotConfig.ball_handler_speed_m_s`, not the thesis'
# robot) takes a ball at its tips up to 4 cm off the axis and at up to 2 m/s relative to it
# (benchmarks/flipper_capture.py): the closing law meets the ball faster, closes harder, aligns
# it within 4 cm and takes over from a robot turning faster.
HANDLER_CONTACT_SPEED_M_S = 0.8
HANDLER_BRAKING_M_S2 = 1.5  # K: within what the wheels guarantee beside α's share (1.65)
HANDLER_CLOSING: dict[str, float] = {
    "closing_decel_m_s2": 2.5, "push_stop_s": 10.0, "align_lateral_tol_m": 0.04,
    "align_soft_tol_m": 0.04, "closing_turn_rate_rad_s": 2.0}


@dataclass(frozen=True)
class InterceptionParams:
    """Parameters of section 4.2; lengths in m, speeds m/s, accelerations m/s², λ in rad/s.

    holding_distance_m: R_f, robot centre to ball centre in possession (4.2.2, condition 1).
    flipper_reach_m: robot centre to ball centre at which a ball off the robot's x axis meets
      the flipper tips (front face, flippers and the ball's radius; > R_f).
    d_i_m: ball centre to I (4.4); ERRATA 8: > R_f.
    robot_radius_m: the chassis' (mode "planned" keeps its targets that far inside the walls
      and, with planning.obstacle_margin_m, off the obstacles).
    navigation_constant: N of (4.11), > 2.
    lambda_desired_rad_s, lambda_max_rad_s: the tracking pole λ1 = λ2 = λ wanted and its upper
      bound (None: 1/(10 T), section 3.2); the search of 4.2.6 moves λ within (0, λ_max].
    overshoot_tol_m: the largest crossing of a component's zero accepted as "no overshoot".
    braking_decel_m_s2: K of (4.23); None derives it from contact_speed_m_s (`braking_decel`).
    contact_speed_m_s: the relative speed at which braking from I should meet the ball.
    position_tol_m, velocity_tol_m_s, accel_tol_m_s2, heading_tol_rad: "≅ 0" of the conditions
      at I (4.2.2, segment S-I, and condition 4 with δ_θ).
    rest_speed_m_s: below it the ball has no direction of motion (see the module docstring).
    stop_speed_m_s: braking ends (mode "done") below this robot speed.
    angular_share: the part of α^a_MAX the angular acceleration may take, in [0, 1).
    switch_margin: the part of α^a_MAX kept in reserve when t_S2 is decided, in [0, 1).
    speed_hysteresis_m_s: IPNG is left when V_R < V_B - this.
    ball: the ball model of 4.1 used for the one-step prediction.
    bearing_rate_limit_rad_s, turn_coupling_m_s2, bearing_gain_rad_s: the shaped bearing turns
      at most at min(rate limit, coupling / |ṗ_r|), and at gain |ε| near the bearing.
    orientation: the torque controller of 3.3.2 (with α feed-forward of the shaped bearing).
    planning: mode "planned" (`primitives.intercept_planning.PlanningParams`).
    goals: the field's goals (mode "planned": a robot inside one, the ball not, leaves it
      through the mouth before it plans to the ball; from the inside every plan crosses a net).
    ball_handler: the robot has an active ball handler (`RobotConfig.ball_handler_speed_m_s`):
      it holds the ball on the face, so the hold brakes at K from the start, pushing or not.
    """

    holding_distance_m: float = 0.30
    flipper_reach_m: float = 0.43
    d_i_m: float = 0.35
    robot_radius_m: float = 0.25
    navigation_constant: float = 3.0
    lambda_desired_rad_s: float = 1.5
    lambda_max_rad_s: float | None = None
    overshoot_tol_m: float = 0.01
    braking_decel_m_s2: float | None = None
    contact_speed_m_s: float = 0.2
    position_tol_m: float = 0.03
    velocity_tol_m_s: float = 0.1
    accel_tol_m_s2: float = 0.5
    heading_tol_rad: float = 0.1
    rest_speed_m_s: float = 0.05
    stop_speed_m_s: float = 0.01
    angular_share: float = 0.25
    switch_margin: float = 0.1
    speed_hysteresis_m_s: float = 0.05
    ball: BallModel = field(default_factory=BallModel)
    bearing_rate_limit_rad_s: float = 4.0
    turn_coupling_m_s2: float = 0.5
    bearing_gain_rad_s: float = 4.0
    orientation: TorqueOrientationParams = field(
        default_factory=lambda: TorqueOrientationParams(feed_forward=True))
    planning: PlanningParams = field(default_factory=PlanningParams)
    goals: tuple[Goal, ...] = ()
    ball_handler: bool = False

    def __post_init__(self) -> None:
        positive = ("holding_distance_m", "navigation_constant", "lambda_desired_rad_s",
                    "bearing_rate_limit_rad_s", "bearing_gain_rad_s", "turn_coupling_m_s2",
                    "contact_speed_m_s", "position_tol_m", "velocity_tol_m_s", "accel_tol_m_s2",
                    "heading_tol_rad", "rest_speed_m_s", "stop_speed_m_s", "robot_radius_m")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if not self.flipper_reach_m > self.holding_distance_m:
            raise ValueError("flipper_reach_m must exceed holding_distance_m")
        if not self.d_i_m > self.holding_distance_m:  # ERRATA 8
            raise ValueError(f"d_i ({self.d_i_m} m) must exceed R_f ({self.holding_distance_m} m)")
        if not self.navigation_constant > 2.0:
            raise ValueError(f"N must be > 2 (4.11), got {self.navigation_constant!r}")
        if self.lambda_max_rad_s is not None and not self.lambda_max_rad_s > 0.0:
            raise ValueError(f"lambda_max must be > 0 rad/s, got {self.lambda_max_rad_s!r}")
        if not (math.isfinite(self.overshoot_tol_m) and self.overshoot_tol_m >= 0.0):
            raise ValueError(f"overshoot_tol_m must be >= 0, got {self.overshoot_tol_m!r}")
        if self.braking_decel_m_s2 is not None and not self.braking_decel_m_s2 > 0.0:
            raise ValueError(f"K must be > 0 m/s^2, got {self.braking_decel_m_s2!r}")
        if not (math.isfinite(self.speed_hysteresis_m_s) and self.speed_hysteresis_m_s >= 0.0):
            raise ValueError(f"speed_hysteresis_m_s must be >= 0: {self.speed_hysteresis_m_s!r}")
        if not 0.0 <= self.switch_margin < 1.0:
            raise ValueError(f"switch_margin must be in [0, 1), got {self.switch_margin!r}")
        if not 0.0 <= self.angular_share < 1.0:
            raise ValueError(f"angular_share must be in [0, 1), got {self.angular_share!r}")

    @classmethod
    def from_config(cls, robot: RobotConfig, ball_config: BallConfig,
                    field: FieldConfig | None = None, **overrides: object
                    ) -> InterceptionParams:
        """R_f, the flippers' reach and the radius from the robot, d_i = R_f + 0.05 m, the ball
        model from the ball and the field's walls and goal nets, and the goals (none without
        `field`); for a robot with a ball handler, the closing of HANDLER_CLOSING; keywords
        override."""
        r_f = robot.ball_holding_distance_m
        values: dict[str, object] = {"holding_distance_m": r_f, "d_i_m": r_f + 0.05,
                                     "flipper_reach_m": r_f + robot.flipper_length_m,
                                     "robot_radius_m": robot.body_radius_m,
                                     "ball": BallModel.from_config(ball_config, field),
                                     "goals": () if field is None else field_goals(field)}
        if robot.has_ball_handler:
            values.update(ball_handler=True, contact_speed_m_s=HANDLER_CONTACT_SPEED_M_S,
                          braking_decel_m_s2=HANDLER_BRAKING_M_S2,
                          planning=PlanningParams(**HANDLER_CLOSING))
        values.update(overrides)
        return cls(**values)  # type: ignore[arg-type]

    @property
    def braking_decel(self) -> float:
        """K (m/s²) of (4.23): the parameter, or C_rr g + v_c² / (2 (d_i - R_f)).

        From I the robot moves with the ball; braking at K the gap d_i - R_f closes at the
        relative deceleration K - C_rr g, so the ball arrives at v_c = √(2 (K - C_rr g)(d_i - R_f)).
        """
        if self.braking_decel_m_s2 is not None:
            return self.braking_decel_m_s2
        gap = self.d_i_m - self.holding_distance_m
        return self.ball.deceleration_m_s2 + self.contact_speed_m_s**2 / (2.0 * gap)

    def lambda_max(self, T: float) -> float:
        """λ_max (rad/s): the parameter, or 1/(10 T) for the measured T (section 3.2)."""
        return self.lambda_max_rad_s if self.lambda_max_rad_s is not None else 0.1 / T


class InterceptionMode(enum.Enum):
    """The motion control in charge (figure 16)."""

    TRACKING = "tracking"
    """Point tracking onto p_i(t) (4.21): while V_R < V_B, and from t_S2 until I is reached."""
    IPNG = "ipng"
    """Ideal Proportional Navigation Guidance with LOS conditioning (4.16)+(4.20)."""
    BRAKING = "braking"
    """Constant deceleration K against the robot's velocity (4.23), from t_S3, once at I."""
    DONE = "done"
    """The robot has stopped after braking; the command holds it still."""
    PLANNED = "planned"
    """Mode "planned": the first step of the time-optimal profile to the closing curve."""
    CLOSING = "closing"
    """Mode "planned": on the closing curve, along the ball's path into contact at v_c."""


@dataclass(frozen=True, eq=False)
class InterceptionPoint:
    """p_i (m), ṗ_i (m/s), p̈_i (m/s²), world frame; `direction`: unit vector from ball to I."""

    p_i: Vector
    v_i: Vector
    a_i: Vector
    direction: Vector
    ball_at_rest: bool


@dataclass(frozen=True)
class LineOfSight:
    """Range r (m), θ_LOS (rad, world), ṙ (m/s) and θ̇_LOS (rad/s) of (4.9)-(4.15)."""

    range_m: float
    theta_los: float
    range_rate: float
    los_rate: float


@dataclass(frozen=True, eq=False)
class TrackingChoice:
    """The outcome of the λ search of 4.2.6.

    lam: the λ used (rad/s); a: the chassis acceleration (m/s², robot frame), (4.21) with that λ,
    scaled into the wheel limits if no λ fits; a_world: the world acceleration it gives;
    lambda_min: the smallest overshoot-free λ; within_limits: (4.21) itself fits the wheels;
    overshoot_free: lambda_min ≤ λ.
    """

    lam: float
    a: Vector
    a_world: Vector
    lambda_min: float
    within_limits: bool
    overshoot_free: bool

    @property
    def feasible(self) -> bool:
        """A λ exists that is both overshoot-free and within the wheel limits."""
        return self.within_limits and self.overshoot_free


@dataclass(frozen=True, eq=False)
class InterceptionDiagnostics:
    """What the step saw and chose. Angles in rad, world frame.

    p_i, v_i: the interception point and its velocity; theta_los, range_m, los_rate: the LOS
    from the robot to I (4.9)-(4.15); bearing: λ(t), the robot-to-ball angle (condition 4);
    lam, lambda_min: tracking's λ and its overshoot-free minimum (None outside tracking);
    a_b: the LOS conditioning (None outside IPNG); overshoot_inevitable: tracking found no λ
    both overshoot-free and within limits; t_meet, target: mode "planned"'s t* (s) and the
    target it plans for (None outside PLANNED); t_contact: its planned time to contact (s: the
    plan's t* and closing, or the turn to face the ball from its side if longer; None outside
    PLANNED); meeting: mode "optimal"'s robot centre at the closing law's start, the end of
    its path (None when planned's planner has the tick, and outside PLANNED); contact: where
    the robot's centre meets the
    ball, R_f from it along d (mode "planned" from CLOSING on; None otherwise); facing: the
    heading mode "planned" turns the robot to (None in the other modes).
    """

    p_i: Vector
    v_i: Vector
    theta_los: float
    range_m: float
    los_rate: float
    bearing: float
    lam: float | None = None
    lambda_min: float | None = None
    a_b: float | None = None
    overshoot_inevitable: bool = False
    t_meet: float | None = None
    target: str | None = None
    t_contact: float | None = None
    meeting: Vector | None = None
    contact: Vector | None = None
    facing: float | None = None


@dataclass(frozen=True, eq=False)
class InterceptionCommand:
    """a = [a_x, a_y] (m/s², robot frame), α (rad/s²), the mode in charge, diagnostics."""

    a: Vector
    alpha: float
    mode: InterceptionMode
    diagnostics: InterceptionDiagnostics

    @property
    def value(self) -> tuple[float, float, float]:
        """(a_x, a_y, α): the value of an acceleration-type `Command`."""
        return float(self.a[0]), float(self.a[1]), float(self.alpha)


# ------------------------------------------------------------------------------------------
# 4.2.2 Interception trajectory
# ------------------------------------------------------------------------------------------


def interception_point(
    p_b: ArrayLike, v_b: ArrayLike, a_b: ArrayLike, d_i: float, p_r: ArrayLike,
    rest_speed: float,
) -> InterceptionPoint:
    """p_i = p_b + d_i v̂_b (4.4), ṗ_i = ṗ_b (4.5), p̈_i = p̈_b (4.6).

    A ball slower than rest_speed (m/s) has no v̂_b: I is then on the robot's side,
    p_b + d_i (p_r - p_b)/|p_r - p_b| (along e_x if the robot is on the ball).
    """
    pb, vb, ab, pr = _vec(p_b), _vec(v_b), _vec(a_b), _vec(p_r)
    speed = float(np.hypot(*vb))
    at_rest = speed < rest_speed
    if not at_rest:
        u = vb / speed  # [cos, sin](atan2(ẏ_b, ẋ_b)) of (4.4)
    else:
        d = pr - pb
        n = float(np.hypot(*d))
        u = d / n if n > 0.0 else np.array([1.0, 0.0])
    return InterceptionPoint(p_i=pb + d_i * u, v_i=vb, a_i=ab, direction=u, ball_at_rest=at_rest)


# ------------------------------------------------------------------------------------------
# 4.2.4 IPNG and 4.2.5 signal conditioning
# ------------------------------------------------------------------------------------------


def line_of_sight(p_r: ArrayLike, v_r: ArrayLike, p_t: ArrayLike, v_t: ArrayLike) -> LineOfSight:
    """The LOS from pursuer (p_r, ṗ_r) to target (p_t, ṗ_t), world frame (4.7)-(4.15)."""
    pr, vr, pt, vt = _vec(p_r), _vec(v_r), _vec(p_t), _vec(v_t)
    d = pt - pr  # r of (4.9)
    r = float(np.hypot(*d))
    V_R, alpha = float(np.hypot(*vr)), math.atan2(vr[1], vr[0])  # (4.7)
    V_B, beta = float(np.hypot(*vt)), math.atan2(vt[1], vt[0])  # (4.8)
    if r < _TINY:  # on the target: the LOS is undefined, report no rotation
        return LineOfSight(r, 0.0, -float(np.hypot(*(vt - vr))), 0.0)
    th = math.atan2(d[1], d[0])  # (4.10)
    r_dot = V_B * math.cos(th - beta) - V_R * math.cos(th - alpha)  # (4.14)
    los_rate = (-V_B * math.sin(th - beta) + V_R * math.sin(th - alpha)) / r  # (4.15)
    return LineOfSight(r, th, r_dot, los_rate)


def ipng_acceleration(los: LineOfSight, N: float) -> Vector:
    """a^W_IPNG = B(θ_LOS)(N ṙ × θ̇_LOS) (m/s², world) (4.11)-(4.16).

    With ṙ = ṙ e_r + r θ̇ e_θ (4.13) and θ̇_LOS = θ̇ e_k: ṙ × θ̇_LOS = θ̇ (r θ̇ e_r - ṙ e_θ).
    """
    th_dot = los.los_rate
    a_los = N * th_dot * np.array([los.range_m * th_dot, -los.range_rate])  # (4.11)-(4.13)
    return np.asarray(B(los.theta_los) @ a_los)  # (4.16)


def los_conditioning(
    base_wheels: ArrayLike, theta_r: float, theta_los: float, limits: WheelLimits,
    wheel_speeds: ArrayLike | None = None, T: float | None = None,
) -> float:
    """a_b ≥ 0 (m/s²): the largest acceleration along the LOS the wheels still admit (4.20).

    base_wheels: φ̈_i (rad/s²) of the command without a_b (4.17), α included; φ̈_i^b is the
    wheel image of the LOS unit vector through R⁻¹(θ_r) and B(θ_LOS) (4.18)-(4.19). ERRATA 4:
    both bounds ±α^a_MAX, minimum over wheels, never negative. If wheel_speeds φ̇_i (rad/s) and
    T are given, also |φ̇_i + T (φ̈_i + a_b φ̈_i^b)| ≤ ω^a_MAX (extension, module docstring).
    """
    unit = limits.direction_wheels(theta_r, (math.cos(theta_los), math.sin(theta_los)))
    base = np.asarray(base_wheels, dtype=np.float64)
    a_b = admissible_gain(base, unit, limits.alpha_max_rad_s2)  # (4.20), ERRATA 4
    if wheel_speeds is not None and T is not None:
        speeds = np.asarray(wheel_speeds, dtype=np.float64) + T * base
        a_b = min(a_b, admissible_gain(speeds, T * unit, limits.omega_max_rad_s))
    return a_b


def chassis_acceleration(a_world: ArrayLike, theta: float, omega: float, v_world: ArrayLike
                         ) -> Vector:
    """a = B⁻¹(θ)(p̈ - Ḃ(θ) v) (m/s², robot frame) giving the world acceleration p̈ (3.15)."""
    v_robot = B(theta).T @ _vec(v_world)
    return np.asarray(B(theta).T @ (_vec(a_world) - B_dot(theta, omega) @ v_robot))


def _world_of(a_robot: Vector, theta: float, omega: float, v_world: Vector) -> Vector:
    """p̈ = B(θ) a + Ḃ(θ) v (3.15), v in the robot frame."""
    return np.asarray(B(theta) @ a_robot + B_dot(theta, omega) @ (B(theta).T @ v_world))


# ------------------------------------------------------------------------------------------
# 4.2.6 Point tracking onto p_i with an overshoot-free λ
# ------------------------------------------------------------------------------------------


def overshoot_depth(e0: ArrayLike, e_dot0: ArrayLike, lam: float) -> Vector:
    """Per component: how far (m) (3.28) from e(0), ė(0) with λ1 = λ2 = λ crosses past zero.

    e(t) = (e0 + u t) e^{-λt}, u = ė0 + λ e0; it crosses iff e0 u < 0 (λ < -ė0/e0, (3.29)-(3.30)
    corrected), and its extreme beyond zero is e(t*) = (u/λ) exp(-ė0/u) at t* = ė0/(λ u).
    e0 = 0 never crosses (its excursion is not an overshoot, as in `tracking.overshoots`).
    """
    e, ed = np.atleast_1d(np.asarray(e0, dtype=np.float64)), np.atleast_1d(
        np.asarray(e_dot0, dtype=np.float64))
    u = ed + lam * e
    crossing = e * u < 0.0
    out = np.zeros_like(e)
    uc = u[crossing]
    out[crossing] = np.abs(uc / lam) * np.exp(-ed[crossing] / uc)
    return out


def _depth(e0: float, e_dot0: float, lam: float) -> float:
    """Scalar `overshoot_depth` (m)."""
    u = e_dot0 + lam * e0
    if not e0 * u < 0.0:
        return 0.0
    return abs(u / lam) * math.exp(-e_dot0 / u)


def overshoot_free_lambda_min(e0: ArrayLike, e_dot0: ArrayLike, tol: float = 0.0) -> float:
    """The smallest λ (rad/s) for which no component crosses zero by more than tol (m).

    tol = 0: max over closing components of -ė(0)/e(0) (3.29)-(3.30), 0 if none closes. For
    tol > 0 each closing component's depth falls from ∞ (λ -> 0) to 0 (λ = -ė0/e0); the λ where
    it equals tol is found by bisection, and the largest over components is returned.
    """
    e = np.atleast_1d(np.asarray(e0, dtype=np.float64))
    ed = np.atleast_1d(np.asarray(e_dot0, dtype=np.float64))
    lam_min = 0.0
    for ek, edk in zip(e.tolist(), ed.tolist()):
        if not ek * edk < 0.0:
            continue
        hi = -edk / ek  # from here on the component does not cross (3.29)-(3.30)
        if tol > 0.0 and hi > lam_min:
            lo = max(lam_min, 1e-9 * hi)
            if _depth(ek, edk, lo) <= tol:
                hi = lo
            else:
                for _ in range(48):
                    mid = 0.5 * (lo + hi)
                    if _depth(ek, edk, mid) > tol:
                        lo = mid
                    else:
                        hi = mid
        lam_min = max(lam_min, hi)
    return lam_min


def _quadratic_roots(c2: float, c1: float, c0: float) -> list[float]:
    """Real roots of c2 λ² + c1 λ + c0 = 0 (a line or a constant if c2 vanishes)."""
    scale = max(abs(c2), abs(c1), abs(c0), _TINY)
    if abs(c2) <= 1e-14 * scale:
        return [-c0 / c1] if abs(c1) > 1e-14 * scale else []
    disc = c1 * c1 - 4.0 * c2 * c0
    if disc < 0.0:
        return []
    q = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))  # stable form
    roots = [q / c2]
    if q != 0.0:
        roots.append(c0 / q)
    return roots


def track_interception_point(
    robot: RobotState,
    ip: InterceptionPoint,
    alpha: float,
    limits: WheelLimits,
    lambda_desired: float,
    lambda_max: float,
    overshoot_tol: float = 0.0,
    headroom: float = 1.0,
) -> TrackingChoice:
    """(4.21) with p_g = p_i and the λ search of 4.2.6.

    a_pT(λ) = B⁻¹(θ_r)(-Ḃ(θ_r) v + p̈_i - 2λ(ṗ_r - ṗ_i) - λ²(p_r - p_i)). Its wheel image with α
    added is quadratic in λ, so the λ where a wheel reaches ±α^a_MAX are the roots of six-odd
    quadratics: the admissible set within [λ_min, λ_max] (λ_min overshoot-free) is a union of
    intervals between those roots. The λ of that set closest to λ_desired is used. If the set is
    empty, overshoot is inevitable: the λ of [λ_min, λ_max] (or λ_max if λ_min > λ_max) with
    the smallest peak wheel value is used and its command is scaled into the limits (3.4).
    """
    th, om = robot.theta, robot.omega
    e = robot.p - ip.p_i
    e_dot = robot.v - ip.v_i
    Bt = B(th).T
    k0 = Bt @ (ip.a_i - B_dot(th, om) @ robot.v_robot)
    k1 = Bt @ (-2.0 * e_dot)
    k2 = Bt @ (-e)
    w_ang = limits.angular_wheels(alpha)
    c0 = limits.linear_wheels(k0) + w_ang
    c1 = limits.linear_wheels(k1)
    c2 = limits.linear_wheels(k2)
    lim = headroom * limits.alpha_max_rad_s2

    def a_of(lam: float) -> Vector:
        return np.asarray(k0 + lam * k1 + lam * lam * k2)

    def peak(lam: float) -> float:
        return float(np.max(np.abs(c0 + lam * c1 + lam * lam * c2)))

    lam_min = overshoot_free_lambda_min(e, e_dot, overshoot_tol)  # world components (3.29)
    lo = max(lam_min, 1e-6 * lambda_max)  # λ > 0
    hi = lambda_max
    best: float | None = None
    if lo <= hi:
        points = [lo, hi]
        for i in range(c0.shape[0]):
            for bound in (lim, -lim):
                points += [x for x in _quadratic_roots(c2[i], c1[i], c0[i] - bound) if lo < x < hi]
        points = sorted(set(points))
        target = min(max(lambda_desired, lo), hi)
        cands: list[float] = []
        for a, b in zip(points[:-1], points[1:]):
            if peak(0.5 * (a + b)) <= lim:
                cands.append(min(max(target, a), b))
        if not cands:  # isolated admissible points (tangency), or a degenerate interval
            cands = [x for x in points if peak(x) <= lim * (1.0 + 1e-9)]
        if cands:
            best = min(cands, key=lambda x: abs(x - target))
    if best is not None:
        a = a_of(best)
        return TrackingChoice(best, a, _world_of(a, th, om, robot.v), lam_min, True, True)
    # Overshoot inevitable: least-violating λ, command scaled into the limits.
    if lo <= hi:
        grid = np.linspace(lo, hi, _FALLBACK_SAMPLES)
        lam = float(min(grid, key=peak))
    else:
        lam = hi
    a = a_of(lam)
    k = largest_fit(w_ang, limits.linear_wheels(a), lim)
    a = k * a
    return TrackingChoice(lam, a, _world_of(a, th, om, robot.v), lam_min, False, lam >= lam_min)


# ------------------------------------------------------------------------------------------
# 4.2.7 Braking
# ------------------------------------------------------------------------------------------


def braking_acceleration(
    robot: RobotState, alpha: float, K: float, limits: WheelLimits, T: float
) -> Vector:
    """a_B = K [cos(α_v + π), sin(α_v + π)] (4.23), α_v the angle of ṗ_r (robot frame out).

    The world deceleration is exactly K against ṗ_r; in the last step (|ṗ_r| ≤ K T) it is
    -ṗ_r / T, which stops the robot instead of reversing it. Scaled into the wheel limits
    beside α if K does not fit (it does for K ≤ `WheelLimits.guaranteed_linear_accel`).
    """
    speed = float(np.hypot(*robot.v))
    if speed == 0.0:
        a_w = np.zeros(2)
    elif speed <= K * T:
        a_w = -robot.v / T
    else:
        ang = math.atan2(robot.v[1], robot.v[0])
        a_w = K * np.array([math.cos(ang + math.pi), math.sin(ang + math.pi)])  # (4.23)
    a = chassis_acceleration(a_w, robot.theta, robot.omega, robot.v)
    k = largest_fit(limits.angular_wheels(alpha), limits.linear_wheels(a), limits.alpha_max_rad_s2)
    return np.asarray(k * a)


# ------------------------------------------------------------------------------------------
# Condition 4: a bearing reference the torque controller can follow
# ------------------------------------------------------------------------------------------


SHAPER_MAX_LAG_RAD = 0.3  # the shaped bearing stays this close to the robot's heading


@dataclass(frozen=True)
class BearingShaperState:
    """The shaped reference θ_s (rad, world, unwrapped) and ω_s (rad/s); None before the start."""

    theta: float | None = None
    omega: float = 0.0


def shape_bearing(
    state: BearingShaperState, theta_r: float, omega_r: float, target: OrientationReference,
    accel_limit: float, rate_limit: float, gain: float, T: float,
) -> tuple[OrientationReference, BearingShaperState]:
    """A reference (θ_s, ω_s, α_s) that reaches λ(t) within |α_s| ≤ accel_limit (rad/s²).

    The torque law (3.43) has K = η/T² (290 s⁻² at T = 0.04 s): clipped to the angular budget
    it overshoots large errors and, with a bearing that moves, can keep the robot spinning.
    Shaping keeps it in its linear range: with ε = wrap(λ - θ_s) the shaped rate is driven,
    within ±accel_limit, towards ω_λ + sign(ε) min(rate_limit, gain |ε|, √(2 accel_limit |ε|))
    (a braking curve, linear near ε = 0); θ_s, ω_s start at the robot's θ_r, ω_r.

    The reference never runs more than SHAPER_MAX_LAG_RAD ahead of (or behind) the robot: when
    the robot cannot follow it (its angular acceleration taken by the linear command, linear
    priority), θ_s is pulled back to that lag and ω_s set to the robot's ω_r, so the braking
    curve is planned from the robot's real motion. A free-running reference would drift away,
    the robot would then turn the long way round after it and overshoot the target at speed.
    """
    if state.theta is None:
        th, om = theta_r, omega_r
    else:
        th, om = state.theta, state.omega
        lag = wrap_angle(th - theta_r)
        if abs(lag) > SHAPER_MAX_LAG_RAD:
            th, om = theta_r + math.copysign(SHAPER_MAX_LAG_RAD, lag), omega_r
    eps = wrap_angle(target.theta_r - th)
    mag = min(rate_limit, gain * abs(eps), math.sqrt(2.0 * accel_limit * abs(eps)))
    alpha = (target.omega_r + math.copysign(mag, eps) - om) / T
    alpha = min(max(alpha, -accel_limit), accel_limit)
    ref = OrientationReference(theta_r=th, omega_r=om, alpha_r=alpha)
    return ref, BearingShaperState(th + om * T + 0.5 * alpha * T * T, om + alpha * T)


# ------------------------------------------------------------------------------------------
# Minimum-time bound
# ------------------------------------------------------------------------------------------


def _reach_max(v0: np.ndarray, v1: np.ndarray, t: np.ndarray, a: float, vmax: np.ndarray
               ) -> np.ndarray:
    """Largest 1-D displacement in time t from speed v0 to v1, |ẍ| ≤ a, |ẋ| ≤ vmax.

    Bang-bang: +a up to v_p = (a t + v0 + v1)/2 (or to vmax, then cruise), then -a down to v1.
    Needs |v1 - v0| ≤ a t. Increasing in v0 and in v1.
    """
    vp = 0.5 * (a * t + v0 + v1)
    free = (2.0 * vp**2 - v0**2 - v1**2) / (2.0 * a)
    capped = ((2.0 * vmax**2 - v0**2 - v1**2) / (2.0 * a)
              + vmax * (t - (2.0 * vmax - v0 - v1) / a))
    return np.where(vp <= vmax, free, capped)


def min_intercept_time(
    robot: RobotState,
    ball: BallState,
    limits: WheelLimits,
    params: InterceptionParams | None = None,
    horizon_s: float = 60.0,
    ball_path: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
) -> float:
    """A lower bound (s) on the time to reach I with the ball's velocity (the conditions at I).

    Derivation. Whatever the controller, the chassis obeys |a| ≤ a_max and |v| ≤ v_max, the
    best case over all directions and all α, ω (`WheelLimits.best_linear_accel/_speed`: the
    wheel values' spread, 2.93 m/s² and 4.0 m/s for OmniSocRob; a non-spinning chassis has 2.54
    and 3.46 m/s at most). The robot's world acceleration is taken as that chassis
    acceleration: the bound does not cover steering the velocity by spinning the chassis
    (the Ḃ v term of (3.15)). The robot meets I at t iff it can be at p_i(t) with ṗ_b(t),
    within params' position_tol_m and velocity_tol_m_s, the ball predicted by the model of 4.1.
    Along any unit vector n that requires a 1-D double integrator (|ẍ| ≤ a_max, |ẋ| ≤ v_max)
    to go from n·p_r, n·ṗ_r to n·p_i(t), n·ṗ_b(t) in t: bang-bang up (to v_max at most) and
    down gives the interval of reachable displacements, whose ends grow with the final speed,
    so the velocity tolerance widens it to [D_min(v_lo), D_max(v_hi)]. Testing 24 directions
    is a necessary condition: the true earliest time is not below the first t passing it.
    Passing is monotone in t (once reachable, I can be followed, the ball decelerating at
    C_rr g ≪ a_max below v_max), so a grid over [0, horizon_s], refined twice around the first
    pass, brackets it; the last failing time is returned (inf if none passes by horizon_s).
    A ball at rest (below rest_speed_m_s): I is anywhere on the circle of radius d_i, reached by
    no less than |p_b - p_r| - d_i of travel, which the robot covers at best along its velocity.

    `ball_path` (τ array (m,) -> p_b(τ), ṗ_b(τ), (m, 2) each, s from now, m and m/s, world)
    replaces the prediction of 4.1 by the ball's actual motion, e.g. with a bounce the model
    does not foresee: without it the bound holds only for a ball that rolls straight, and a ball
    bouncing back towards the robot can be met earlier. I then follows ṗ_b(τ) (4.4), and while
    the ball is at rest it may be anywhere on the circle of radius d_i (each projection spans
    n·p_b ± d_i with velocity 0). Passing is then not monotone in t (I jumps at a bounce), so
    the first pass is searched on a grid of _PATH_GRID_S over [0, horizon_s] and the grid time
    before it returned (a window shorter than one grid step could be missed).
    """
    prm = params if params is not None else InterceptionParams()
    a_max, v_cap = limits.best_linear_accel(), limits.best_linear_speed()
    dp, dv = prm.position_tol_m, prm.velocity_tol_m_s
    ip0 = interception_point(ball.p, ball.v, ball.a, prm.d_i_m, robot.p, prm.rest_speed_m_s)
    psi = np.arange(_BOUND_DIRECTIONS) * (math.pi / _BOUND_DIRECTIONS)
    n = np.stack([np.cos(psi), np.sin(psi)], axis=1)  # (K, 2)
    v0 = n @ robot.v  # (K,)
    s0 = float(np.hypot(*robot.v))

    def passes(t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=np.float64)
        if ip0.ball_at_rest:
            gap = max(0.0, float(np.hypot(*(ball.p - robot.p))) - prm.d_i_m)
            vm = max(v_cap, s0)
            v1 = np.minimum(dv, a_max * t + s0)  # end speed along the best direction
            ok_v = s0 <= a_max * t + dv
            reach = _reach_max(np.full_like(t, s0), v1, t, a_max, np.full_like(t, vm))
            return np.asarray(ok_v & (reach + dp >= gap))
        pb, vb = predict_ball(ball.p, ball.v, t, prm.ball)  # (m, 2)
        x = (pb + prm.d_i_m * ip0.direction - robot.p) @ n.T  # (m, K)
        v1 = vb @ n.T
        tt = t[:, None]
        vm = np.maximum(v_cap, np.maximum(np.abs(v0)[None, :], np.abs(v1)))
        v_hi = np.minimum(np.minimum(v1 + dv, vm), v0 + a_max * tt)
        v_lo = np.maximum(np.maximum(v1 - dv, -vm), v0 - a_max * tt)
        ok_v = v_lo <= v_hi
        d_max = _reach_max(np.broadcast_to(v0, x.shape), v_hi, tt, a_max, vm)
        d_min = -_reach_max(np.broadcast_to(-v0, x.shape), -v_lo, tt, a_max, vm)
        ok = ok_v & (x <= d_max + dp) & (x >= d_min - dp)
        return np.asarray(np.all(ok, axis=1))

    if ball_path is not None:
        return _first_pass_on_path(robot, ball_path, prm, a_max, v_cap, n, horizon_s)
    lo, hi = 0.0, float(horizon_s)
    if bool(passes(np.array([0.0]))[0]):
        return 0.0
    for samples in (_BOUND_GRID, _BOUND_REFINE, _BOUND_REFINE):
        grid = np.linspace(lo, hi, samples + 1)[1:]
        ok = passes(grid)
        if not ok.any():
            return math.inf if lo == 0.0 and hi == horizon_s else lo
        j = int(np.argmax(ok))
        lo, hi = (float(grid[j - 1]) if j > 0 else lo), float(grid[j])
    return lo


def _first_pass_on_path(robot: RobotState,
                        ball_path: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
                        prm: InterceptionParams, a_max: float, v_cap: float, n: np.ndarray,
                        horizon_s: float) -> float:
    """`min_intercept_time` against a given ball path: the grid time before the first pass."""
    dp, dv = prm.position_tol_m, prm.velocity_tol_m_s
    v0 = n @ robot.v  # (K,)
    t = np.arange(0.0, float(horizon_s) + _PATH_GRID_S, _PATH_GRID_S)
    pb, vb = (np.asarray(x, dtype=np.float64) for x in ball_path(t))
    speed = np.hypot(vb[:, 0], vb[:, 1])
    moving = speed >= prm.rest_speed_m_s
    u = np.where(moving[:, None], vb / np.maximum(speed, _TINY)[:, None], 0.0)
    centre = (pb + prm.d_i_m * u - robot.p) @ n.T  # (m, K): I, or the ball at rest
    spread = np.where(moving, 0.0, prm.d_i_m)[:, None]  # the circle of a ball at rest
    v1 = vb @ n.T
    tt = t[:, None]
    vm = np.maximum(v_cap, np.maximum(np.abs(v0)[None, :], np.abs(v1)))
    v_hi = np.minimum(np.minimum(v1 + dv, vm), v0 + a_max * tt)
    v_lo = np.maximum(np.maximum(v1 - dv, -vm), v0 - a_max * tt)
    shape = centre.shape
    d_max = _reach_max(np.broadcast_to(v0, shape), v_hi, tt, a_max, vm)
    d_min = -_reach_max(np.broadcast_to(-v0, shape), -v_lo, tt, a_max, vm)
    ok = ((v_lo <= v_hi) & (centre - spread <= d_max + dp)
          & (centre + spread >= d_min - dp)).all(axis=1)
    if not ok.any():
        return math.inf
    j = int(np.argmax(ok))
    return 0.0 if j == 0 else float(t[j - 1])


# ------------------------------------------------------------------------------------------
# Figure 16: the switching logic
# ------------------------------------------------------------------------------------------


Avoidance = Callable[[RobotState, BallState, Vector, float, Vector], Vector]
"""Ball avoidance of figure 12 / section 5.5: (robot, ball, desired p̈ (m/s², world), T,
approach) -> p̈; approach: the unit vector (world) from the ball towards where the robot will
meet it (its direction of motion, or the robot's side of a ball at rest; mode "planned": the
side it plans for, behind a ball it catches up)."""


class Interceptor:
    """The control selection of figure 16 (section 4.2.7) as a small state object.

    Configure in __init__, reset with `initialise`, decide with `step`, which is fast and does
    the work through the pure functions above. Modes, in order (mode="ipng"):
    - TRACKING while the robot is slower than the ball (V_R < V_B);
    - IPNG (t_S1) while V_R ≥ V_B, back to TRACKING if V_R < V_B again; IPNG is entered only
      if tracking could still take over after one IPNG step;
    - TRACKING for good (t_S2) at the last step at which tracking still finds an overshoot-free
      λ within the wheel limits (less `switch_margin`), checked on the state predicted one step
      ahead with the IPNG command;
    - BRAKING (t_S3) once the conditions of 4.2.2 hold at I, then DONE when stopped.
    mode="tracking" is the thesis' tracking-only baseline: TRACKING, BRAKING, DONE.
    The orientation follows λ(t), the bearing of the ball, throughout (condition 4).
    mode="planned" (module docstring): PLANNED, CLOSING, BRAKING (the hold), DONE, back to
    PLANNED if CLOSING leaves the ball's path or the ball is lost. mode="optimal" is mode
    "planned" with `approach` (`primitives.intercept_optimal.RecedingApproach`) planning the
    way to the closing law's start while PLANNED: the time-optimal path, solved again every
    tick, its first accelerations (a and α) the command; planned's own planner takes over for a
    tick whose path the ball leaves (a bounce) or that runs into the keep-out, or when there is
    no solution; the closing law takes over only within the meeting's distance.

    `avoid`, if given, is the ball-avoidance block of figure 12 (section 5.5, (5.20)-(5.21)):
    it maps the world acceleration of TRACKING, IPNG and PLANNED to a safe one (not in CLOSING
    or BRAKING, where the ball must come in); the result is scaled back into the wheel limits,
    and the one-step prediction of t_S2 uses it. Without it nothing keeps the robot off the ball
    on its way to I in the thesis' modes; PLANNED keeps its plans clear of the ball itself. In
    mode "optimal" a tick that `approach` plans is not avoided: its problem keeps the robot
    `RecedingParams.clearance_m` off the ball, and the avoider, reacting to a ball coming
    fast, turned the time-optimal path aside just before its meeting (docs/experiments.md 7.4);
    it acts there only once the robot is inside that clearance all the same.
    """

    def __init__(self, params: InterceptionParams, limits: WheelLimits,
                 mode: Literal["ipng", "tracking", "planned", "optimal"] = "ipng",
                 avoid: Avoidance | None = None, approach: RecedingApproach | None = None
                 ) -> None:
        if mode not in ("ipng", "tracking", "planned", "optimal"):
            raise ValueError("mode must be 'ipng', 'tracking', 'planned' or 'optimal',"
                             f" got {mode!r}")
        if (mode == "optimal") != (approach is not None):
            raise ValueError("mode 'optimal' needs an approach, and only it takes one")
        if params.braking_decel > limits.guaranteed_linear_accel(params.angular_share):
            raise ValueError("K exceeds the linear acceleration the wheels guarantee")
        self.params = params
        self.limits = limits
        self.use_ipng = mode == "ipng"
        self.planned = mode in ("planned", "optimal")
        self.avoid = avoid
        self.approach = approach
        # The ball of `approach`'s problem: rolling freely, no walls, no nets.
        self._free_ball = dataclasses.replace(params.ball, walls=None, nets=())
        self._alpha_limit = limits.angular_accel_for_share(params.angular_share)
        self._shaped_alpha = _SHAPER_SHARE * self._alpha_limit  # the bearing shaper's |α|
        self.initialise()

    def initialise(self) -> None:
        """Reset to TRACKING, before t_S1 (mode "planned": to PLANNED)."""
        self._mode = InterceptionMode.PLANNED if self.planned else InterceptionMode.TRACKING
        self._final_tracking = False  # t_S2 has passed
        self._orientation = TorqueOrientationState()
        self._bearing = BearingShaperState()
        self._a_world_prev = np.zeros(2)
        self._direction: Vector | None = None  # mode "planned": the approach direction d
        self._direction_moving = False  # d is the direction of the ball's motion
        self._short = 0  # mode "planned": ticks the held ball has lain at rest short of the face
        self._jumps = 0  # ticks in a row the ball's direction has jumped from d
        self._off_curve = 0  # ticks in a row CLOSING's state has been off the closing curve
        self._off_face = 0  # ticks in a row the held ball has been off the robot's front
        self._aligned = False  # mode "planned": CLOSING has been aligned for the flippers
        self._t = 0.0  # time since initialise (s), from the measured periods
        self._hold_since = 0.0  # when the hold (BRAKING) began (s)
        self._carried = 0  # ticks in a row the seat has pushed the ball along with the robot
        self._T = 0.04  # the last measured period (s)
        self._bearing_filtered: float | None = None  # mode "planned": λ(t), low-pass (rad)
        self._target: str | None = None  # mode "planned": the target planned for last
        self._side = 0.0  # mode "planned": the side a rolling ball is met from, d turned by it
        self._discs: tuple[Disc, ...] = ()  # the static obstacles of this tick
        if self.approach is not None:
            self.approach.reset()

    @property
    def mode(self) -> InterceptionMode:
        return self._mode

    def step(self, robot: RobotState, ball: BallState, T: float, discs: Sequence[Disc] = ()
             ) -> InterceptionCommand:
        """One tick: the command for the coming period T (s) and the mode in charge; `discs`,
        the static obstacles, which mode "planned" predicts the ball's bounces off."""
        check_period(T)
        self._discs = tuple(discs)
        if self.planned:
            return self._planned_step(robot, ball, T)
        prm, lim = self.params, self.limits
        ip = interception_point(ball.p, ball.v, ball.a, prm.d_i_m, robot.p, prm.rest_speed_m_s)
        alpha, bearing = self._orient(robot, ball, T)
        lam_max = prm.lambda_max(T)
        los = line_of_sight(robot.p, robot.v, ip.p_i, ip.v_i)
        V_R, V_B = float(np.hypot(*robot.v)), float(np.hypot(*ball.v))
        diag = dict(p_i=ip.p_i, v_i=ip.v_i, theta_los=los.theta_los, range_m=los.range_m,
                    los_rate=los.los_rate, bearing=bearing)

        if self._mode is InterceptionMode.BRAKING and V_R <= prm.stop_speed_m_s:
            self._mode = InterceptionMode.DONE
        if self._mode in (InterceptionMode.BRAKING, InterceptionMode.DONE):
            a = braking_acceleration(robot, alpha, prm.braking_decel, lim, T)
            return self._out(a, alpha, robot, InterceptionDiagnostics(**diag))

        if self._mode is InterceptionMode.IPNG:
            if V_R < V_B - prm.speed_hysteresis_m_s:
                self._mode = InterceptionMode.TRACKING
            else:
                a, a_b = self._ipng(robot, ball, los, alpha, T)
                if self._tracking_feasible_next(robot, ball, a, alpha, T, lam_max):
                    return self._out(a, alpha, robot, InterceptionDiagnostics(**diag, a_b=a_b))
                self._mode, self._final_tracking = InterceptionMode.TRACKING, True  # t_S2

        choice = track_interception_point(robot, ip, alpha, lim, prm.lambda_desired_rad_s,
                                          lam_max, prm.overshoot_tol_m)
        if self._at_interception_point(robot, ip, choice, bearing):  # t_S3
            self._mode = InterceptionMode.BRAKING
            a = braking_acceleration(robot, alpha, prm.braking_decel, lim, T)
            return self._out(a, alpha, robot, InterceptionDiagnostics(**diag))
        if self.use_ipng and not self._final_tracking and V_R >= V_B:  # t_S1
            a, a_b = self._ipng(robot, ball, los, alpha, T)
            if self._tracking_feasible_next(robot, ball, a, alpha, T, lam_max):
                self._mode = InterceptionMode.IPNG
                return self._out(a, alpha, robot, InterceptionDiagnostics(**diag, a_b=a_b))
            # Tracking could not take over after one IPNG step: stay, try again next tick.
        a = self._avoided(robot, ball, choice.a, alpha, T)
        return self._out(a, alpha, robot, InterceptionDiagnostics(
            **diag, lam=choice.lam, lambda_min=choice.lambda_min,
            overshoot_inevitable=not choice.feasible))

    # --- the work, delegated ------------------------------------------------------------------

    def _orient(self, robot: RobotState, ball: BallState, T: float,
                target: OrientationReference | None = None,
                turn_coupling: float | None = None) -> tuple[float, float]:
        """(α, λ(t)): the torque controller (3.43) on the shaped bearing of the ball, clipped.

        `target` replaces the bearing as the reference (mode "planned" while planning), and
        `turn_coupling` the params' ω|v| allowance (m/s²); λ(t) is returned all the same.
        """
        prm = self.params
        try:
            ref = face_point(robot.p, ball.p, ball.v - robot.v, ball.a - self._a_world_prev)
        except ValueError:  # on the ball: hold the heading
            ref = OrientationReference(theta_r=robot.theta)
        bearing = ref.theta_r
        if target is not None:
            ref = target
        # Turning at ω while moving at |v| costs ω|v| of linear acceleration (the Ḃ v of (3.15)).
        speed = float(np.hypot(*robot.v))
        coupling = prm.turn_coupling_m_s2 if turn_coupling is None else turn_coupling
        a_lim = self._alpha_limit
        rate = min(prm.bearing_rate_limit_rad_s, coupling / max(speed, _TINY))
        shaped, self._bearing = shape_bearing(
            self._bearing, robot.theta, robot.omega, ref, self._shaped_alpha,
            rate, prm.bearing_gain_rad_s, T)
        alpha, self._orientation = orientation_torque(
            self._orientation, robot.theta, shaped, T, prm.orientation)
        return float(np.clip(alpha, -a_lim, a_lim)), bearing

    def _ipng(self, robot: RobotState, ball: BallState, los: LineOfSight, alpha: float,
              T: float) -> tuple[Vector, float]:
        """IPNG (4.16) in the robot frame, scaled into the limits, plus a_b along the LOS (4.20)."""
        lim = self.limits
        a_w = ipng_acceleration(los, self.params.navigation_constant)
        a = chassis_acceleration(a_w, robot.theta, robot.omega, robot.v)
        w_ang = lim.angular_wheels(alpha)
        a = largest_fit(w_ang, lim.linear_wheels(a), lim.alpha_max_rad_s2) * a  # (3.4)
        base = lim.wheel_accelerations(a, alpha)  # (4.17)
        speeds = lim.J @ np.array([*robot.v_robot, robot.omega]) / lim.r_m
        a_b = los_conditioning(base, robot.theta, los.theta_los, lim, speeds, T)
        u = np.array([math.cos(los.theta_los), math.sin(los.theta_los)])
        a = a + a_b * (B(robot.theta).T @ u)  # (4.18)-(4.19)
        return self._avoided(robot, ball, a, alpha, T), a_b

    def _avoided(self, robot: RobotState, ball: BallState, a: Vector, alpha: float, T: float
                 ) -> Vector:
        """`a` (robot frame) through the ball avoidance, if any, back into the wheel limits."""
        if self.avoid is None:
            return a
        a_w = self.avoid(robot, ball, _world_of(a, robot.theta, robot.omega, robot.v), T,
                         self._approach(robot, ball))
        a = chassis_acceleration(a_w, robot.theta, robot.omega, robot.v)
        lim = self.limits
        return np.asarray(largest_fit(lim.angular_wheels(alpha), lim.linear_wheels(a),
                                      lim.alpha_max_rad_s2) * a)

    def _tracking_feasible_next(self, robot: RobotState, ball: BallState, a: Vector,
                                alpha: float, T: float, lam_max: float) -> bool:
        """Would tracking find an admissible λ one step ahead, with `a` held for T? (t_S2)"""
        prm = self.params
        a_w = _world_of(a, robot.theta, robot.omega, robot.v)
        nxt = RobotState(p=robot.p + robot.v * T + 0.5 * a_w * T**2, v=robot.v + a_w * T,
                         theta=robot.theta + robot.omega * T + 0.5 * alpha * T**2,
                         omega=robot.omega + alpha * T)
        pb, vb = predict_ball(ball.p, ball.v, T, prm.ball)
        ip = interception_point(pb, vb, ball_acceleration(vb, prm.ball), prm.d_i_m, nxt.p,
                                prm.rest_speed_m_s)
        return track_interception_point(nxt, ip, alpha, self.limits, prm.lambda_desired_rad_s,
                                        lam_max, prm.overshoot_tol_m,
                                        1.0 - prm.switch_margin).feasible

    def _at_interception_point(self, robot: RobotState, ip: InterceptionPoint,
                               choice: TrackingChoice, bearing: float) -> bool:
        """The conditions of 4.2.2 at I: position, velocity, acceleration, heading (δ_θ)."""
        prm = self.params
        return bool(
            np.hypot(*(robot.p - ip.p_i)) <= prm.position_tol_m
            and np.hypot(*(robot.v - ip.v_i)) <= prm.velocity_tol_m_s
            and np.hypot(*(choice.a_world - ip.a_i)) <= prm.accel_tol_m_s2
            and abs(wrap_angle(robot.theta - bearing)) <= prm.heading_tol_rad
        )

    # --- mode "planned" -----------------------------------------------------------------------

    def _planned_step(self, robot: RobotState, ball: BallState, T: float) -> InterceptionCommand:
        """PLANNED -> CLOSING -> BRAKING (the hold) -> DONE, back to PLANNED if the ball is lost.

        PLANNED: `plan_approach` every tick, its first step through the avoidance and into the
        wheel limits beside α; the heading turns early to ∠(-d), the bearing of the ball at
        contact (d turned with the ball's path if it bounces before the meeting), so that no
        turning is left for when the robot moves fast (the ω|v| of (3.15), allowed up to the
        planning's turn_coupling_m_s2); a robot inside a goal, the ball not, leaves through
        the mouth first. CLOSING, once on the ball's path within closing_entry_m and facing
        it (`on_closing_curve`): `closing_acceleration` along and across the path, meeting the
        ball at `contact_speed`, facing λ(t) (filtered), α first, stopping short of the
        flipper tips until aligned for them; back to PLANNED if the state leaves the curve.
        BRAKING at u ≤ R_f + contact_tol_m (nearer for a slow contact, which the hold's
        braking would stop short): first, for seat_time_s at most, the ball is brought onto
        the face (`seat_acceleration`) while it is farther than R_f + seat_tol_m, until it
        goes with the robot; then (4.23) at C_rr g +
        hold_extra_decel for hold_gentle_s, then at K, while the robot moves away from the ball
        (the ball presses on the front face); at no more than 0.8 C_rr g while it pushes the
        ball (a harder braking would let it roll off). From the hold back to PLANNED if the ball
        is lost: farther than R_f + release_m, or off the front (bearing beyond
        hold_bearing_tol_rad for closing_exit_ticks ticks).
        """
        prm, pl, lim = self.params, self.params.planning, self.limits
        r_f, v_c = prm.holding_distance_m, prm.contact_speed_m_s
        self._T = T
        r = robot.p - ball.p
        gap = float(np.hypot(*r))
        d = self._approach_direction(robot, ball, gap)
        plan, optimal = None, None
        if self._mode is InterceptionMode.PLANNED:
            optimal = self._optimal(robot, ball, d)
            plan = optimal[1] if optimal is not None else self._choose_side(robot, ball, d, T)
        elif self.approach is not None:  # back to PLANNED later: from a fresh, cold solve
            self.approach.reset()
        if not self._direction_moving:  # a ball at rest is closed on along the robot's bearing
            self._side = 0.0
        d = B(self._side) @ d
        n = np.array([-d[1], d[0]])
        rel = robot.v - ball.v
        u, w, du, dw = float(r @ d), float(r @ n), float(rel @ d), float(rel @ n)
        p_i = ball.p + prm.d_i_m * d
        los = line_of_sight(robot.p, robot.v, p_i, ball.v)
        M = InterceptionMode
        mode = self._mode
        if mode in (M.BRAKING, M.DONE) and gap > r_f + pl.release_m:
            mode = M.PLANNED
            self._direction, self._direction_moving = None, False
        elif mode is M.BRAKING and float(np.hypot(*robot.v)) <= prm.stop_speed_m_s:
            mode = M.DONE
        # A ball come to rest short of the face (it bounced off it): close in on it again.
        short = (mode in (M.BRAKING, M.DONE) and gap > r_f + pl.reclose_m
                 and float(np.hypot(*ball.v)) < prm.rest_speed_m_s)
        self._short = self._short + 1 if short else 0
        if self._short >= pl.closing_exit_ticks:
            mode, self._short = M.PLANNED, 0

        # While planning, the heading the robot will need at contact, ∠(-side) (λ(t) once on the
        # ball's path ahead of it): turned to early, while slow, it needs no turning at speed.
        # Then λ(t), low-pass filtered.
        if gap > 0.0:
            lam = math.atan2(-r[1], -r[0])
            if self._bearing_filtered is None or mode is M.PLANNED:
                self._bearing_filtered = lam
            else:
                k = 1.0 - math.exp(-T / max(pl.bearing_time_constant_s, _TINY))
                self._bearing_filtered += k * wrap_angle(lam - self._bearing_filtered)
        face = d if plan is None else plan.side  # the side it meets the ball from, then
        target = OrientationReference(math.atan2(-face[1], -face[0]) if mode is M.PLANNED
                                      else (self._bearing_filtered or 0.0))
        alpha, bearing = self._orient(robot, ball, T, target, pl.turn_coupling_m_s2)
        if optimal is not None:  # its α goes with its a
            wheels_alone = lim.angular_accel_for_share(1.0)
            alpha = float(np.clip(optimal[0].alpha, -wheels_alone, wheels_alone))
        heading_error = wrap_angle(robot.theta - bearing)
        if mode in (M.BRAKING, M.DONE):  # a ball beside the face, not between the flippers
            off = abs(heading_error) > pl.hold_bearing_tol_rad
            self._off_face = self._off_face + 1 if off else 0
            if self._off_face >= pl.closing_exit_ticks:
                mode, self._direction, self._direction_moving = M.PLANNED, None, False
        # A slow ball is met slowly (`contact_speed`); the hold, pushing it, then brakes
        # gently: it is handed the ball no farther out than that braking carries the robot.
        push_decel = _PUSHING_SHARE * prm.ball.deceleration_m_s2
        v_meet = contact_speed(v_c, float(ball.v @ d), push_decel, pl)
        reach = v_meet * v_meet / (2.0 * push_decel) if push_decel > 0.0 else math.inf
        if mode is M.CLOSING:
            if u <= r_f + min(pl.contact_tol_m, reach):
                mode, self._hold_since, self._off_face, self._carried = (
                    M.BRAKING, self._t, 0, 0)
            elif not on_closing_curve(u, w, du, dw, heading_error, r_f, v_c, pl, 3.0):
                self._off_curve += 1
                if (self._off_curve >= pl.closing_exit_ticks
                        or not on_closing_curve(u, w, du, dw, heading_error, r_f, v_c, pl, 6.0)):
                    mode = M.PLANNED
            else:
                self._off_curve = 0
        # Mode "optimal" hands over where its meeting is, not on the way there through the
        # closing law's region (turning, and faster than at the meeting).
        due = self.approach is None or u <= self.approach.meeting_m
        if (mode is M.PLANNED and due
                and on_closing_curve(u, w, du, dw, heading_error, r_f, v_c, pl)
                and abs(robot.omega) <= pl.closing_turn_rate_rad_s):
            mode, self._off_curve, self._aligned = M.CLOSING, 0, False
        self._mode = mode
        self._t += T
        diag = dict(p_i=p_i, v_i=ball.v, theta_los=los.theta_los, range_m=los.range_m,
                    los_rate=los.los_rate, bearing=bearing,
                    contact=None if mode is M.PLANNED else ball.p + r_f * d,
                    facing=target.theta_r)

        if mode in (M.BRAKING, M.DONE):
            seating = (gap > r_f + pl.seat_tol_m and self._carried < pl.closing_exit_ticks
                       and self._t - T - self._hold_since < pl.seat_time_s)
            if seating:  # unless the ball has gone with the robot (then for this hold)
                e = r / gap
                gap_rate = float(rel @ e)
                carried = (abs(gap_rate) < pl.carry_speed_m_s
                           and float(robot.v @ e) < -pl.carry_speed_m_s)
                self._carried = self._carried + 1 if carried else 0
                speed = min(pl.seat_speed_m_s, v_meet)
                a_w = ball.a + seat_acceleration(gap, gap_rate, r_f, speed, pl) * e
                a = self._fit(robot, chassis_acceleration(a_w, robot.theta, robot.omega,
                                                          robot.v), alpha, T)
                return self._out(a, alpha, robot, InterceptionDiagnostics(**diag))
            c = prm.ball.deceleration_m_s2
            K = prm.braking_decel
            if self._t - T - self._hold_since < pl.hold_gentle_s and not prm.ball_handler:
                K = min(K, c + pl.hold_extra_decel_m_s2)
            if robot.v @ r < 0.0 and not prm.ball_handler:  # pushing it: it could roll off
                K = min(K, _PUSHING_SHARE * c)
            a = braking_acceleration(robot, alpha, K, lim, T)
            return self._out(a, alpha, robot, InterceptionDiagnostics(**diag))
        if mode is M.CLOSING:
            # Not past the flipper tips' reach before the ball is on the axis and the robot
            # slow across the ball's path (a ball a few cm off would hit a tip), checked within
            # align_margin_m of the stop (aligned farther out, it may still drift off). A ball
            # already within the tips' reach (it rolled in) is closed on.
            offset = gap * math.sin(wrap_angle(math.atan2(-r[1], -r[0]) - robot.theta))
            stop = prm.flipper_reach_m + pl.align_margin_m
            self._aligned = self._aligned or u <= prm.flipper_reach_m or (
                u <= stop + pl.align_margin_m and abs(dw) <= pl.align_lateral_speed_m_s
                and abs(offset) <= max(pl.align_soft_tol_m,
                                       pl.align_lateral_tol_m * v_meet / v_c))
            stop_at = None if self._aligned else stop
            ddu, ddw = closing_acceleration(u, w, du, dw, r_f, v_meet, pl, stop_at)
            a_w = ball.a + ddu * d + ddw * n
            a = self._fit(robot, chassis_acceleration(a_w, robot.theta, robot.omega, robot.v),
                          alpha, T)
            return self._out(a, alpha, robot, InterceptionDiagnostics(**diag))

        if plan is None:  # just back to PLANNED from CLOSING or the hold
            plan = self._plan(robot, ball, d, T)
        self._target = plan.target
        a_w = plan.a_world
        inside = next((g for g in prm.goals if g.contains(robot.p) and not g.contains(ball.p)),
                      None)
        if inside is not None:  # out through the mouth first: point tracking (3.16) to it
            lam = pl.closing_lateral_pole_rad_s
            out = inside.way_out(robot.p, prm.robot_radius_m + pl.obstacle_margin_m)
            a_w = lam * lam * (out - robot.p) - 2.0 * lam * robot.v
        a = chassis_acceleration(a_w, robot.theta, robot.omega, robot.v)
        # The receding approach keeps its own clearance from the ball: the avoider acts on its
        # ticks only once the robot is inside that anyway (the chassis lagged the plan).
        clearance = (self.approach.receding.clearance_m
                     if optimal is not None and self.approach is not None else None)
        if optimal is None or (clearance is not None and gap < clearance):
            a = self._avoided(robot, ball, a, alpha, T)
        a = self._fit(robot, a, alpha, T)
        return self._out(a, alpha, robot, InterceptionDiagnostics(
            **diag, t_meet=plan.t_meet, target=plan.target,
            t_contact=self._side_time(robot, plan),
            meeting=None if optimal is None else optimal[0].path.positions[-1]))

    def _optimal(self, robot: RobotState, ball: BallState, d: Vector
                 ) -> tuple[ApproachStep, ApproachPlan] | None:
        """Mode "optimal": `approach`'s step as an `ApproachPlan` (side set from it), or None
        if there is no approach, the solve failed, the ball leaves the problem's free roll
        (bounces) before contact, or the robot's path goes farther into `_keep_out` than it is."""
        if self.approach is None:
            return None
        keep_out = self._keep_out()
        step = self.approach.step(robot, ball, self._T, keep_out)
        if step is None:
            return None
        prm, pl = self.params, self.params.planning
        t_total = step.t_meet + float(closing_time(
            self.approach.receding.ahead_m, prm.holding_distance_m, prm.contact_speed_m_s,
            pl.closing_decel_m_s2, self.approach.closing_m_s, flat_m=pl.closing_flat_m))
        times = np.append(step.path.times, t_total)
        free, _ = predict_ball(ball.p, ball.v, times, self._free_ball)
        real, _ = predict_ball(ball.p, ball.v, times, prm.ball, self._discs)
        if (float(np.max(np.hypot(*(real - free).T))) > _FREE_ROLL_TOL_M
                or float(np.max(keep_out.excess(step.path.positions[1:])))
                > float(keep_out.excess(robot.p))):
            return None
        if self._direction_moving:
            self._side = wrap_angle(math.atan2(step.side[1], step.side[0])
                                    - math.atan2(d[1], d[0]))
        clearance = float(np.min(np.hypot(*(step.path.positions - free[:-1]).T)))
        a_w = _world_of(step.a_robot, robot.theta, robot.omega, robot.v)
        return step, ApproachPlan(a_w, step.t_meet, t_total, "optimal", clearance, True,
                                  step.side)

    def _approach(self, robot: RobotState, ball: BallState) -> Vector:
        """The side the robot meets the ball from (`Avoidance`'s approach)."""
        if self.planned and self._direction is not None:
            return B(self._side) @ self._direction
        prm = self.params
        return interception_point(ball.p, ball.v, ball.a, prm.d_i_m, robot.p,
                                  prm.rest_speed_m_s).direction

    def _plan(self, robot: RobotState, ball: BallState, d: Vector, T: float,
              previous: str | None = None) -> ApproachPlan:
        """`plan_approach` to the ball's path along d (ahead of the ball, or behind it for
        d = -v̂), within a fixed share of the wheels so that t* stays consistent from tick to
        tick (α keeps its share, angular_reserve, and goes first)."""
        prm, pl, lim = self.params, self.params.planning, self.limits
        cap_a = lim.r_m * lim.alpha_max_rad_s2 * (pl.accel_margin - pl.angular_reserve)
        cap_v = (lim.r_m * lim.omega_max_rad_s * pl.speed_margin
                 - float(np.max(np.abs(lim.J[:, 2]))) * abs(robot.omega))

        def ball_path(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return predict_ball(ball.p, ball.v, tau, prm.ball, self._discs)

        def heading(tau: np.ndarray) -> np.ndarray:
            return ball_heading(ball.p, ball.v, tau, prm.ball, self._discs)

        def room(speed: np.ndarray) -> np.ndarray:
            """How far the hold carries robot and ball from `speed` (m/s) while it gains
            possession (m): braking gently for hold_gentle_s, or pushing at the pushing share
            of C_rr g (from behind)."""
            c = prm.ball.deceleration_m_s2
            decel = (_PUSHING_SHARE * c if float(ball.v @ d) < 0.0  # d against the roll
                     else c + pl.hold_extra_decel_m_s2)
            t = np.minimum(pl.hold_gentle_s, speed / decel)
            return speed * t - 0.5 * decel * t * t

        # The box must fit the wheels at the present heading and at ∠(-d), which the robot
        # turns to on the way: the deceleration planned for is then still there at the end.
        headings = np.array([robot.theta, math.atan2(-d[1], -d[0])])
        return plan_approach(robot.p, robot.v, headings, ball_path, d, lim, cap_a,
                             max(cap_v, 0.1), prm.holding_distance_m, prm.contact_speed_m_s,
                             T, pl, previous, keep_out=self._keep_out(), ball_heading=heading,
                             hold_run=room)

    def _keep_out(self) -> KeepOut:
        """Beyond the walls, at the goals' nets and in this tick's obstacles, grown by the
        robot's radius and PlanningParams.obstacle_margin_m: no place for the robot to meet the
        ball."""
        prm = self.params
        walls, grow = prm.ball.walls, prm.robot_radius_m + prm.planning.obstacle_margin_m
        return KeepOut(walls.box(prm.robot_radius_m) if walls is not None else None,
                       tuple((np.asarray(c, dtype=np.float64), r + grow)
                             for c, r in self._discs),
                       tuple((a, b, grow) for a, b in prm.ball.nets))

    def _choose_side(self, robot: RobotState, ball: BallState, d: Vector, T: float
                     ) -> ApproachPlan:
        """While planning for a rolling ball: the side it is met from, d turned by 0 (ahead of
        it, as in 4.2), by ±oblique_side_rad (ahead and beside it: the robot's braking then
        presses the ball into the face and a flipper, and less turning may be needed) or by π
        (caught up from behind, not in the thesis), whichever is sooner to contact, the plan or
        the turn to face the ball from that side (the present side by side_switch_s); a ball at
        rest is approached from the robot's side. From behind, the face closes on the ball at
        v_c and the hold then pushes it (braking below C_rr g): a ball rolling away is caught
        without going round it and turning to face it there. Robot and ball then stop no sooner
        than the ball would by itself, so only a ball that comes to rest within chase_rest_s,
        rolling away from a robot within chase_range_m of it, is caught up."""
        pl = self.params.planning
        if not self._direction_moving:  # `_planned_step` then resets the side
            return self._plan(robot, ball, d, T, self._target)
        rest_in = float(np.hypot(*ball.v)) / self.params.ball.deceleration_m_s2
        r = robot.p - ball.p
        behind_it = float(r @ d) < 0.0 and float(np.hypot(*r)) <= pl.chase_range_m
        sides = [0.0]
        if pl.oblique_side_rad > 0.0:
            sides += [pl.oblique_side_rad, -pl.oblique_side_rad]
        if rest_in <= pl.chase_rest_s and (behind_it or self._side == math.pi):
            sides.append(math.pi)
        if self._side not in sides:
            self._side = 0.0
        best: tuple[float, float, ApproachPlan] | None = None
        for side in sides:
            e = B(side) @ d
            mine = side == self._side
            plan = self._plan(robot, ball, e, T, self._target if mine else None)
            t = self._side_time(robot, plan) + (0.0 if mine else pl.side_switch_s)
            if best is None or t < best[0]:
                best = (t, side, plan)
        assert best is not None
        self._side = best[1]
        return best[2]

    def _side_time(self, robot: RobotState, plan: ApproachPlan) -> float:
        """The time to contact from the plan's side: the plan's, or the turn to face the ball
        from there, ∠(-side), if that takes longer (the plan leaves the turn out)."""
        d = plan.side
        turn = turn_time(wrap_angle(math.atan2(-d[1], -d[0]) - robot.theta), robot.omega,
                         self._shaped_alpha, self.params.bearing_rate_limit_rad_s)
        return max(plan.t_total, turn)

    def _approach_direction(self, robot: RobotState, ball: BallState, gap: float) -> Vector:
        """d: v̂_b, low-pass filtered, while the ball is faster than direction_speed_m_s, then
        kept while it still rolls, and kept from CLOSING on but for a bounce (the closing law
        frames the motion relative to the ball, which any d does; v̂_b of a slow ball is mostly
        noise, and a d that turns with it moves the path the robot closes along); a ball at rest
        (below the rest speed), or never seen that fast, is approached from the robot's side
        (the free side nearest it, `_free_side`, while planning; its own from CLOSING on),
        straight: d follows the robot (so the robot is always on the ball's "path", and closes
        in on it along its own bearing). The side the ball came from may be blocked, and any
        side will do for a ball at rest."""
        pl = self.params.planning
        speed = float(np.hypot(*ball.v))
        if self._direction_moving and speed < self.params.rest_speed_m_s:
            self._direction, self._direction_moving = None, False  # it has stopped
        if speed >= pl.direction_speed_m_s:
            d = ball.v / speed
            if self._direction is not None and self._direction_moving:
                prev = self._direction
                jump = abs(math.atan2(float(prev[0] * d[1] - prev[1] * d[0]), float(prev @ d)))
                self._jumps = self._jumps + 1 if jump > pl.direction_jump_rad else 0
                if self._jumps < 2 and self._mode is not InterceptionMode.PLANNED:
                    d = prev  # closing in: any d frames the relative motion, a kept one is calm
                elif self._jumps < 2:  # not a bounce: filter
                    k = 1.0 - math.exp(-self._T / max(pl.direction_time_constant_s, _TINY))
                    d = self._direction + k * (d - self._direction)
                    d = d / float(np.hypot(*d))
            self._direction_moving = True
        elif self._direction is not None and self._direction_moving:
            d = self._direction
        else:
            own = (robot.p - ball.p) / gap if gap > 0.0 else np.array([1.0, 0.0])
            planning = self._mode is InterceptionMode.PLANNED
            d = self._free_side(ball.p, own) if planning else own
            self._direction_moving = False
        self._direction = d
        return d

    def _free_side(self, p_b: Vector, d: Vector) -> Vector:
        """The side nearest d (unit, from the ball) from which the robot can close on a ball at
        rest: its poses on that side's path, from contact to the farthest target, clear of
        `_keep_out` (a ball at rest against an obstacle or the wall); if there is none, the
        side whose poses go least far into it (the estimate moves a side that is just free by
        millimetres in and out)."""
        pl = self.params.planning
        keep_out = self._keep_out()
        u = np.array([self.params.holding_distance_m, *pl.line_targets_m])
        base = math.atan2(d[1], d[0])
        least: tuple[float, Vector] = (math.inf, d)
        for k in range(_FREE_SIDE_STEPS + 1):
            for sign in ((1.0,) if k == 0 else (1.0, -1.0)):
                phi = base + sign * k * math.pi / _FREE_SIDE_STEPS
                e = np.array([math.cos(phi), math.sin(phi)])
                excess = float(np.max(keep_out.excess(p_b + u[:, None] * e)))
                if excess <= 0.0:
                    return e
                least = min(least, (excess, e), key=lambda x: x[0])
        return least[1]

    def _fit(self, robot: RobotState, a: Vector, alpha: float, T: float) -> Vector:
        """`a` (robot frame) scaled into α^a_MAX beside α (3.4), and so that the wheel speeds
        after one step stay within ω^a_MAX (as `los_conditioning` does for a_b)."""
        lim = self.limits
        w_ang = lim.angular_wheels(alpha)
        a = largest_fit(w_ang, lim.linear_wheels(a), lim.alpha_max_rad_s2) * np.asarray(a)
        speeds = lim.J @ np.array([*robot.v_robot, robot.omega]) / lim.r_m
        k = admissible_gain(speeds + T * w_ang, T * lim.linear_wheels(a), lim.omega_max_rad_s)
        return np.asarray(min(1.0, k) * a)

    def _out(self, a: Vector, alpha: float, robot: RobotState,
             diagnostics: InterceptionDiagnostics) -> InterceptionCommand:
        self._a_world_prev = _world_of(a, robot.theta, robot.omega, robot.v)
        return InterceptionCommand(np.asarray(a, dtype=np.float64), alpha, self._mode, diagnostics)
