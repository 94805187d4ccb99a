"""Time-optimal rendezvous planning for `Interceptor(mode="planned")`: active PPE (section 4.2).

Section 4.2 cites active prediction-planning-execution (APPE) [15], [16] as near-optimal in time
for targets whose motion can be predicted, and chooses IPNG + point tracking for robustness to
unexpected changes. This module is the APPE alternative: every cycle the ball is predicted with
the model of 4.1, the earliest time t* at which the robot can be on a target state that moves with
the ball is found, and the first step of that time-optimal profile is what the caller commands.
Re-planning every cycle absorbs prediction errors and bounces.

State: none (pure functions; `Interceptor` holds what persists).
Inputs: the robot's position p_r (m), velocity ṗ_r (m/s) and orientation θ (rad), world frame;
the ball's predicted path p_b(τ), ṗ_b(τ) (m, m/s) and its direction of motion d; the measured
period T (s). Lower down: targets as functions of the meeting time, displacement and velocity in
plan axes e_1, e_2 (world unit vectors); relative states along the ball's path (u, w in m, u̇, ẇ
in m/s).
Outputs: `ApproachPlan` (the first step's world acceleration, m/s², t* and the planned time to
contact, s, the target); `Rendezvous` (t* per target, the per-axis bounds A_k, m/s², the first
phase's sign, the peak or cruise speed, m/s); the closing law's relative acceleration (m/s²).
Parameters: `PlanningParams`; the wheel capacities (rim m/s², m/s) the caller derives from
`WheelLimits` with its margins; the grid of candidate meeting times (s).

Method. Along one axis a double integrator that must go from (0, v0) to (X, v1) in exactly T with
the least bound |ẍ| ≤ A moves bang-bang: ±A, then ∓A (`bang_bang_1d`, closed form), or, if that
profile would exceed the speed bound V, ±A to ±V, cruise, ∓A (the least such A, also closed
form). Two axes share the wheels: with D = J_v Bᵀ(θ) (the rim acceleration of each wheel per
m/s² of world acceleration, the Ḃ v of (3.15) aside), a box ±A_1 e_1 ± A_2 e_2 of them needs
max_i |D_i·e_1| A_1 + |D_i·e_2| A_2 ≤ r α (3.56): a hexagon for three wheels, not a disc (2.54
m/s² along the robot's x axis, 2.2 across a wheel's rolling direction). The same holds for the
speeds with ω^a_MAX. t* is the first T of a grid at which both bounds hold, refined on a finer
grid; it is the time-optimal meeting time for that box (per-axis bang-bang with synchronised
axes: both axes end together, each with the least acceleration it needs, so the pair sits on the
boundary of the wheel capacity). Feasibility need not be monotone in T for a moving target
(a ball coming at the robot can be met early, or only much later), so the first feasible grid
time is taken, not a bisection over all T.

The approach (`plan_approach`). The targets are states on the ball's path ahead of it (at I with
the ball's velocity, or nearer or farther and already closing, up to the closing curve's speed),
from which the closing law meets the ball at v_c in `closing_time`, and two side targets beside
and ahead of the ball for going round it; the one with the least t* + time to contact whose
planned path keeps clear of the ball (off its path) is taken. The closing law
(`closing_acceleration`) then brings the ball in along its path: the relative speed follows
v(u) = √(v_c² + 2 a_c (u - R_f - δ)) (v_c over the last δ, where position noise would
otherwise set the speed), the lateral offset is point-tracked (3.16).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from primitives.kinematics import B
from primitives.limits import WheelLimits

Array = NDArray[np.float64]

# Candidate meeting times (s): fine where decisions are made, coarse far out. Feasibility is
# not monotone in T: near the wheel capacity a meeting can be possible at T, impossible a few
# hundredths of a second later and possible again after that; a window missed by the grid
# moves t* late and flips the first phase, so the grid is fine at short horizons.
DEFAULT_TIME_GRID: Array = np.concatenate([
    np.arange(1, 101) * 0.01,           # to 1 s
    1.0 + np.arange(1, 81) * 0.025,     # to 3 s
    3.0 + np.arange(1, 51) * 0.1,       # to 8 s
    8.0 + np.arange(1, 25) * 0.5,       # to 20 s
    20.0 + np.arange(1, 11) * 2.0,      # to 40 s
])
_REFINE = 24  # points between the last infeasible and the first feasible grid time
_CLOSING_AWAY_M_S = 0.3  # the closing law may start with the robot moving this fast away (m/s)
_CURVE_BAND = 0.08  # m/s: slower than the closing curve by more, the closing law speeds up at a_1
_TINY = 1e-12


@dataclass(frozen=True, eq=False)
class BangBang:
    """Per-axis profiles (arrays of one shape): the least bound A (m/s²), the sign s of the first
    phase (+1: accelerate first), the signed peak or cruise speed v_p (m/s), whether the speed
    bound cruises (`capped`) and whether the profile exists at all within that bound."""

    A: Array
    s: Array
    v_peak: Array
    capped: NDArray[np.bool_]
    feasible: NDArray[np.bool_]


def bang_bang_1d(X: ArrayLike, v0: ArrayLike, v1: ArrayLike, T: ArrayLike,
                 V: ArrayLike | Callable[[Array], Array] = math.inf) -> BangBang:
    """The least |ẍ| ≤ A taking (0, v0) to (X, v1) in exactly T > 0 with |ẋ| ≤ V (broadcast).

    Accelerate first (s = +1) iff X > (v0 + v1) T / 2. Mirrored to that case: A solves
    X = (2 v_p² - v0² - v1²) / (2A), v_p = (A T + v0 + v1)/2, i.e.
    T² A² + 2 (T (v0 + v1) - 2X) A - (v1 - v0)² = 0, whose one positive root is
    A = (|q| + √(q² + T² (v1 - v0)²)) / T², q = T (v0 + v1) - 2X. If v_p > V the profile cruises at
    V: X = V T - ((V - v0)² + (V - v1)²) / (2A) gives A, which needs V T > X (else infeasible).
    V must be ≥ |v0| and |v1| (it is raised to them). V may be a function of the uncapped
    profiles' signed peak speeds (the caller's way to share a speed bound between axes).
    """
    X_, a0, a1, T_ = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (X, v0, v1, T)))
    q = T_ * (a0 + a1) - 2.0 * X_
    s = np.where(q <= 0.0, 1.0, -1.0)
    Xm, b0, b1 = s * X_, s * a0, s * a1  # mirrored: accelerate first, q_m = -|q|
    T2 = T_ * T_
    A = (np.abs(q) + np.sqrt(q * q + T2 * (b1 - b0) ** 2)) / T2
    vp = 0.5 * (A * T_ + b0 + b1)
    if callable(V):
        V = V(s * vp)
    Vm = np.maximum(np.asarray(V, dtype=np.float64), np.maximum(np.abs(a0), np.abs(a1)))
    capped = vp > Vm
    room = Vm * T_ - Xm
    with np.errstate(divide="ignore", invalid="ignore"):
        A_cap = ((Vm - b0) ** 2 + (Vm - b1) ** 2) / (2.0 * room)
    feasible = ~capped | (room > 0.0)
    A = np.where(capped, np.where(room > 0.0, A_cap, np.inf), A)
    v_peak = s * np.where(capped, Vm, vp)
    return BangBang(A, s, v_peak, capped, feasible)


def profile_position(v0: ArrayLike, v_peak: ArrayLike, s: ArrayLike, A: ArrayLike,
                     capped: ArrayLike, T: ArrayLike, v1: ArrayLike, tau: ArrayLike) -> Array:
    """x(τ) (m) along the profile of `bang_bang_1d` (its A, s, v_p) at 0 ≤ τ ≤ T (broadcast).

    Phases: s A from v0 to v_p, then (capped) cruise at v_p, then -s A down to v1.
    """
    v0_, vp, s_, A_, cap, T_, v1_, t = np.broadcast_arrays(
        *(np.asarray(x, dtype=np.float64) for x in (v0, v_peak, s, A, capped, T, v1, tau)))
    a = s_ * A_
    safe = np.where(np.abs(a) > _TINY, a, 1.0)
    with np.errstate(invalid="ignore"):  # an infeasible profile (A = inf) gives NaN, unused
        t1 = np.where(np.abs(a) > _TINY, np.clip((vp - v0_) / safe, 0.0, T_), T_)
        t2 = np.where(cap > 0.5, np.clip(T_ - (vp - v1_) / safe, t1, T_), t1)
        ta = np.minimum(t, t1)
        x = v0_ * ta + 0.5 * a * ta * ta
        x1 = v0_ * t1 + 0.5 * a * t1 * t1
        tc = np.clip(t - t1, 0.0, t2 - t1)
        x = np.where(t > t1, x1 + vp * tc, x)
        td = np.clip(t - t2, 0.0, None)
        x2 = x1 + vp * (t2 - t1)
        return np.asarray(np.where(t > t2, x2 + vp * td - 0.5 * a * td * td, x))


# ------------------------------------------------------------------------------------------
# Wheel capacity of a box of world accelerations
# ------------------------------------------------------------------------------------------


def axis_wheel_coefficients(limits: WheelLimits, theta: ArrayLike, e1: ArrayLike,
                            e2: ArrayLike) -> tuple[Array, Array]:
    """(|D_i·e_1|, |D_i·e_2|), D = J_v Bᵀ(θ): the rim acceleration (m/s²) of wheel i per m/s² of
    world acceleration along e_1 and e_2 (the Ḃ v term of (3.15) aside). A box ±A_1 e_1 ± A_2 e_2
    fits iff max_i |D_i·e_1| A_1 + |D_i·e_2| A_2 ≤ r α; the same for speeds with r ω. Several
    orientations θ stack their rows: the box then fits at each of them."""
    rows = [limits.J[:, :2] @ B(float(th)).T for th in np.atleast_1d(theta)]
    D = np.vstack(rows)
    return (np.abs(D @ np.asarray(e1, dtype=np.float64)),
            np.abs(D @ np.asarray(e2, dtype=np.float64)))


def box_load(c1: Array, c2: Array, x1: ArrayLike, x2: ArrayLike) -> Array:
    """max_i c1_i |x1| + c2_i |x2| (broadcast over x1, x2): the largest rim value of the box
    (inf for an infinite side, also on a wheel that does not feel it: 0 · inf is not 0 here)."""
    a1 = np.abs(np.asarray(x1, dtype=np.float64))[..., None]
    a2 = np.abs(np.asarray(x2, dtype=np.float64))[..., None]
    with np.errstate(invalid="ignore"):
        load = (c1 * a1 + c2 * a2).max(axis=-1)
    return np.asarray(np.where(np.isinf(a1[..., 0]) | np.isinf(a2[..., 0]), np.inf, load))


# ------------------------------------------------------------------------------------------
# Earliest rendezvous
# ------------------------------------------------------------------------------------------


Targets = Callable[[Array], tuple[Array, Array]]
Allowed = Callable[[Array], NDArray[np.bool_]]
"""T (K, M) -> whether target k may be met at T[k, m] (K, M): e.g. inside the field's walls."""
"""T (K, M) -> (X (K, M, 2), v_target (K, M, 2)): displacement and velocity in the plan axes."""


@dataclass(frozen=True, eq=False)
class Rendezvous:
    """Per candidate target k: whether a meeting was found within the grid, t* (s; inf if not),
    and the two axes' profiles at t*: A (K, 2) m/s², s (K, 2), v_peak (K, 2) m/s, capped (K, 2),
    the target's velocity at t* (K, 2) m/s and the displacement X(t*) (K, 2) m, plan axes."""

    found: NDArray[np.bool_]
    t: Array
    A: Array
    s: Array
    v_peak: Array
    capped: NDArray[np.bool_]
    v_target: Array
    X: Array

    def first_acceleration(self) -> Array:
        """s A (K, 2): the command of the profile's first phase, plan axes (0 where not found)."""
        return np.where(self.found[:, None], self.s * self.A, 0.0)


def _evaluate(targets: Targets, T: Array, v0: Array, c1: Array, c2: Array, cap_a: float,
              cap_v: float, allowed: Allowed | None
              ) -> tuple[NDArray[np.bool_], BangBang, Array, Array]:
    """Feasibility of meeting each target at each T (K, M) and the profiles (K, M, 2)."""
    X, v1 = targets(T)
    Tb = T[..., None]

    def speed_bound(v_peak: Array) -> Array:
        """The free peaks scaled back onto the wheel-speed box, per axis."""
        load_v = box_load(c1, c2, v_peak[..., 0], v_peak[..., 1])
        k = np.minimum(1.0, cap_v / np.maximum(load_v, _TINY))
        return np.asarray(k[..., None] * np.abs(v_peak) + 1e-9)

    bb = bang_bang_1d(X, v0, v1, Tb, speed_bound)
    load_a = box_load(c1, c2, bb.A[..., 0], bb.A[..., 1])
    ok = np.all(bb.feasible, axis=-1) & (load_a <= cap_a)
    if allowed is not None:
        ok &= allowed(T)
    return ok, bb, X, v1


def earliest_rendezvous(targets: Targets, n_targets: int, v0: ArrayLike, c1: Array, c2: Array,
                        cap_a: float, cap_v: float, grid: Array = DEFAULT_TIME_GRID,
                        allowed: Allowed | None = None) -> Rendezvous:
    """The first T of `grid` (then refined) at which each target can be met (module docstring).

    v0: the robot velocity in the plan axes (m/s); c1, c2: `axis_wheel_coefficients`; cap_a,
    cap_v: the rim acceleration (m/s²) and speed (m/s) the box may use; `allowed`, if given,
    rules meetings out (a target beyond the field's walls).
    """
    v = np.asarray(v0, dtype=np.float64)
    K = n_targets
    Tg = np.broadcast_to(grid, (K, grid.size))
    ok, _, _, _ = _evaluate(targets, Tg, v, c1, c2, cap_a, cap_v, allowed)
    found = ok.any(axis=1)
    j = np.argmax(ok, axis=1)
    hi = np.where(found, grid[j], grid[-1])
    lo = np.where(found & (j > 0), grid[np.maximum(j - 1, 0)], 0.0)
    frac = np.arange(1, _REFINE + 1) / _REFINE
    Tf = lo[:, None] + (hi - lo)[:, None] * frac[None, :]
    okf, bbf, Xf, v1f = _evaluate(targets, Tf, v, c1, c2, cap_a, cap_v, allowed)
    jf = np.argmax(okf, axis=1)  # the last column (hi) is feasible where found
    rows = np.arange(K)
    return Rendezvous(
        found=found, t=np.where(found, Tf[rows, jf], math.inf),
        A=bbf.A[rows, jf], s=bbf.s[rows, jf], v_peak=bbf.v_peak[rows, jf],
        capped=bbf.capped[rows, jf], v_target=v1f[rows, jf], X=Xf[rows, jf])


# ------------------------------------------------------------------------------------------
# The final approach: the closing curve
# ------------------------------------------------------------------------------------------


def closing_speed(u: ArrayLike, r_f: float, v_c: float, a_c: float,
                  flat_m: float = 0.0) -> Array:
    """v(u) = √(v_c² + 2 a_c (u - R_f - δ)) (m/s), v_c within δ = flat_m of contact: the closing
    speed at u m ahead of the ball's centre on its path that decelerates (relative to the ball)
    at a_c to v_c, then meets the ball (u = R_f) at v_c. The flat end keeps position noise near
    contact (where √ is steep) out of the speed reference."""
    gap = np.maximum(np.asarray(u, dtype=np.float64) - r_f - flat_m, 0.0)
    return np.asarray(np.sqrt(v_c * v_c + 2.0 * a_c * gap))


def closing_time(u: ArrayLike, r_f: float, v_c: float, a_c: float,
                 closing: ArrayLike | None = None, a_1: float | None = None,
                 flat_m: float = 0.0) -> Array:
    """Time (s) to contact from u m ahead of the ball on its path, closing at s0 m/s (≥ 0).

    Past the flat end (u ≥ R_f + δ), on the curve (s0 = v(u), the default): (v(u) - v_c)/a_c.
    Slower (s0 < v(u)): the closing speeds up at a_1 (default a_c) until it meets the curve,
    where s0² + 2 a_1 (u - u_m) equals v(u_m)² = v_c² + 2 a_c (u_m - R_f - δ), at s_m = v(u_m);
    then it follows the curve: (s_m - s0)/a_1 + (s_m - v_c)/a_c. Then δ/v_c on the flat end.
    Within it (s0 ≤ v_c): speeding up at a_1 to v_c, then at v_c (or meeting the ball while
    still speeding up). Faster than the curve: inf.
    """
    uu = np.asarray(u, dtype=np.float64)
    v = closing_speed(uu, r_f, v_c, a_c, flat_m)
    flat = flat_m
    s0 = v if closing is None else np.asarray(closing, dtype=np.float64)
    a1 = a_c if a_1 is None else a_1
    beyond = uu - flat  # the curve's u, measured as if the flat end were not there
    u_m = (s0 * s0 - v_c * v_c + 2.0 * a1 * beyond + 2.0 * a_c * r_f) / (2.0 * (a1 + a_c))
    s_m = closing_speed(np.maximum(u_m, r_f), r_f, v_c, a_c)
    t_curve = (s_m - s0) / a1 + (s_m - v_c) / a_c + flat / v_c
    inside = uu < r_f + flat
    gap = np.maximum(uu - r_f, 0.0)
    s_in = np.minimum(s0, v_c)
    ramp = (v_c * v_c - s_in * s_in) / (2.0 * a1)  # distance to reach v_c at a_1
    t_ramp_all = (np.sqrt(s_in * s_in + 2.0 * a1 * gap) - s_in) / a1  # meets it ramping
    t_inside = np.where(gap <= ramp, t_ramp_all, (v_c - s_in) / a1 + (gap - ramp) / v_c)
    t = np.where(inside, t_inside, t_curve)
    return np.asarray(np.where(s0 <= v + 1e-9, t, np.inf))


# ------------------------------------------------------------------------------------------
# The approach: which target to plan for
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PlanningParams:
    """Parameters of mode "planned"; lengths in m, speeds m/s, accelerations m/s², times s.

    accel_margin, speed_margin: the shares of r α^a_MAX (less angular_reserve) and of r ω^a_MAX
      the planned box may load (the rest absorbs prediction errors, noise and the Ḃ v of
      turning, (3.15)).
    angular_reserve: the share of r α^a_MAX kept out of the plan for α, which goes first
      (`InterceptionParams.angular_share` of α^a_MAX at most: the plan's box and α's share
      then add up to the wheels' accel_margin).
    closing_decel_m_s2, closing_accel_m_s2: a_c, the deceleration relative to the ball along
      the closing curve, and a_1, the acceleration towards it of a robot slower than the curve.
    line_targets_m, closing_fractions: the targets on the ball's path: u m ahead of its centre,
      closing at each fraction of the curve's v(u) (0: with the ball's velocity, as I of 4.2.2).
    side_ahead_m, side_offset_m: the two side targets (beside and ahead of the ball, at rest
      relative to it) used when no target on the path can be reached without passing the ball.
    clearance_m: least robot-centre to ball-centre distance of a plan off the ball's path
      (hexagon circumradius 0.22 m + ball 0.11 m + 0.10 m); on it (|w| ≤ line_tol_m, ahead
      of R_f) the robot may come closer: the ball then meets the front face.
    closing_lateral_tol_m, closing_lateral_speed_m_s, closing_speed_tol_m_s,
      closing_heading_tol_rad: how close to the ball's path (and facing the ball) the robot
      must be for the closing law to take over; three times these, for closing_exit_ticks
      ticks in a row (noise alone should not), or six times at once, hand back to planning.
    closing_speed_gain_rad_s, closing_lateral_pole_rad_s: the closing law's speed loop gain and
      the double pole of its lateral point tracking (twice the λ_max = 1/(10 T) of 3.2: the
      closing lasts about 0.5 s, and at λ T = 0.2 the sampled double pole is still well
      damped, e^{-λT} = 0.82).
    align_margin_m, align_lateral_tol_m, align_lateral_speed_m_s: the closing law stops
      (relative to the ball) align_margin_m before the ball would reach the flipper tips
      (`InterceptionParams.flipper_reach_m`) until it is aligned there: the robot moving
      across the ball's path slower than align_lateral_speed_m_s and the ball within
      align_lateral_tol_m of the robot's x axis (times v/v_c, down to align_soft_tol_m, for a
      ball met at v slower than v_c, `contact_speed`: a slow ball does not push past a tip),
      checked within align_margin_m of the stop.
      The flippers are the ball's width apart: a ball met a few cm off the axis hits a tip.
    closing_flat_m: the closing curve meets the ball at v_c over its last closing_flat_m.
    push_stop_s, receive_margin_m_s, soft_contact_m_s: where the hold, pushing the ball (at
      0.8 C_rr g: pushed, robot and ball stop no sooner than the ball would by itself), would
      need more than twice push_stop_s to stop the two from v_c, a slow ball is met more
      gently (`contact_speed`): one rolling towards the robot slower than v_c +
      receive_margin_m_s at its own speed less receive_margin_m_s (at contact the robot moves
      with the ball's roll, and the hold can brake the two), but no slower than the speed the
      hold stops them from within push_stop_s, nor than soft_contact_m_s.
    closing_entry_m: the closing law takes over no farther than this ahead of the ball.
    closing_turn_rate_rad_s: nor while the robot turns faster than this (its flippers, 0.3 m
      from its centre, would sweep the ball aside).
    contact_tol_m: the closing law hands over to the hold once u ≤ R_f + this.
    hold_extra_decel_m_s2, hold_gentle_s: the hold first brakes at C_rr g + this for
      hold_gentle_s (the ball, pressed on the front face, is not yet caught when the estimate
      says so: harder braking would meet it faster), then at K.
    seat_tol_m, seat_speed_m_s, seat_time_s: in its first seat_time_s the hold brings a
      ball between the flippers farther than R_f + seat_tol_m from the robot onto the face,
      closing at seat_speed_m_s (or the contact speed, `contact_speed`, if slower) at most
      relative to it (`seat_acceleration`; a ball that bounced off the face rolls on ahead of
      it, and braking would let it), then brakes.
    carry_speed_m_s: the seat also ends once the gap has changed slower than this for
      closing_exit_ticks ticks while the robot moves towards the ball faster than this: the
      ball goes with the robot (wedged between the flippers, or on the face with the estimate
      short of it), and seating it would only push the two on, faster and faster.
    direction_time_constant_s: d is low-pass filtered with this time constant (its noise is
      σ_v / |ṗ_b| rad and moves the path frame); a change beyond direction_jump_rad two ticks
      in a row (a bounce) is taken at once.
    bearing_time_constant_s: in CLOSING and the hold, the bearing λ(t) the heading follows is
      low-pass filtered with this time constant (near the ball its noise is σ_p / R_f ≈ 0.1 rad,
      which the torque law (3.43), K = η/T², would turn into α at the angular limit).
    release_m, hold_bearing_tol_rad: in the hold, a ball estimated farther than R_f + release_m,
      or off the robot's x axis by more than hold_bearing_tol_rad (not between the flippers:
      asin(gap / 2 / R_f) = 0.38 rad) for closing_exit_ticks ticks, is lost: plan again.
    reclose_m: a ball at rest farther than R_f + reclose_m from the robot in the hold (it
      bounced off the face and rolled ahead, or it stuck between the flippers short of the
      face: they are its width apart) for closing_exit_ticks ticks: plan again (the closing law
      then brings it in, from where the robot stands). Below the possession margin (3 cm).
    direction_speed_m_s: below this ball speed the approach direction is kept (noise makes v̂
      meaningless); a ball never seen faster is approached from the robot's side.
    switch_bonus_s: hysteresis in the choice of target, in seconds of planned time.
    side_switch_s: the same for the side a rolling ball is met from (ahead of it, obliquely
      or behind).
    oblique_side_rad: a rolling ball may also be met from d turned by ± this (0: not).
    chase_rest_s, chase_range_m: a rolling ball is caught up from behind only if it would come
      to rest by itself within chase_rest_s (pushed from behind, it cannot be stopped any
      sooner) and rolls away from a robot within chase_range_m of it.
    obstacle_margin_m: the robot is met with the ball no closer than this to an obstacle (m,
      between surfaces), and a ball at rest is approached from a side that leaves it.
    turn_coupling_m_s2: while planning, the heading may turn at ω ≤ this / |ṗ_r| (the ω|v| of
      linear acceleration turning costs, (3.15); `InterceptionParams.turn_coupling_m_s2` in
      the other modes).
    """

    accel_margin: float = 0.88
    speed_margin: float = 0.95
    angular_reserve: float = 0.13
    closing_decel_m_s2: float = 1.3
    closing_accel_m_s2: float = 1.6
    line_targets_m: tuple[float, ...] = (0.45, 0.55, 0.65)
    closing_fractions: tuple[float, ...] = (0.0, 0.5, 1.0)
    side_ahead_m: float = 0.5
    side_offset_m: float = 0.55
    clearance_m: float = 0.5
    line_tol_m: float = 0.03
    closing_lateral_tol_m: float = 0.04
    closing_lateral_speed_m_s: float = 0.15
    closing_speed_tol_m_s: float = 0.2
    closing_heading_tol_rad: float = 0.15
    closing_speed_gain_rad_s: float = 8.0
    closing_lateral_pole_rad_s: float = 5.0
    contact_tol_m: float = 0.015
    release_m: float = 0.15
    reclose_m: float = 0.015
    hold_bearing_tol_rad: float = 0.35
    direction_speed_m_s: float = 0.15
    switch_bonus_s: float = 0.1
    side_switch_s: float = 0.3
    oblique_side_rad: float = math.pi / 4
    chase_rest_s: float = 10.0
    chase_range_m: float = 1.5
    obstacle_margin_m: float = 0.1
    turn_coupling_m_s2: float = 1.0
    closing_exit_ticks: int = 3
    closing_flat_m: float = 0.03
    receive_margin_m_s: float = 0.04
    push_stop_s: float = 1.5
    soft_contact_m_s: float = 0.03
    align_margin_m: float = 0.03
    align_lateral_tol_m: float = 0.015
    align_soft_tol_m: float = 0.006
    align_lateral_speed_m_s: float = 0.05
    closing_entry_m: float = 0.7
    closing_turn_rate_rad_s: float = 1.0
    bearing_time_constant_s: float = 0.1
    hold_extra_decel_m_s2: float = 0.1
    hold_gentle_s: float = 0.5
    seat_tol_m: float = 0.02
    seat_speed_m_s: float = 0.15
    seat_time_s: float = 0.8
    carry_speed_m_s: float = 0.02
    direction_time_constant_s: float = 0.15
    direction_jump_rad: float = 0.35

    def __post_init__(self) -> None:
        for name in ("accel_margin", "speed_margin"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in (0, 1], got {getattr(self, name)!r}")
        if not 0.0 <= self.angular_reserve < self.accel_margin:
            raise ValueError("angular_reserve must be in [0, accel_margin)")
        positive = ("closing_decel_m_s2", "closing_accel_m_s2", "side_ahead_m", "side_offset_m",
                    "clearance_m", "line_tol_m", "closing_lateral_tol_m",
                    "closing_lateral_speed_m_s", "closing_speed_tol_m_s",
                    "closing_heading_tol_rad", "closing_speed_gain_rad_s",
                    "closing_lateral_pole_rad_s", "closing_turn_rate_rad_s", "contact_tol_m",
                    "release_m", "reclose_m", "align_lateral_tol_m", "align_lateral_speed_m_s",
                    "align_soft_tol_m", "direction_speed_m_s", "turn_coupling_m_s2",
                    "hold_extra_decel_m_s2", "hold_bearing_tol_rad", "seat_tol_m",
                    "seat_speed_m_s", "direction_jump_rad", "receive_margin_m_s",
                    "push_stop_s", "soft_contact_m_s", "carry_speed_m_s")
        if not self.closing_entry_m > self.clearance_m:
            raise ValueError("closing_entry_m must exceed clearance_m")
        for name in ("hold_gentle_s", "seat_time_s", "direction_time_constant_s", "closing_flat_m",
                     "bearing_time_constant_s", "align_margin_m"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {getattr(self, name)!r}")
        if self.closing_exit_ticks < 1:
            raise ValueError("closing_exit_ticks must be >= 1")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if not self.line_targets_m or not all(u > 0.0 for u in self.line_targets_m):
            raise ValueError("line_targets_m must be non-empty and positive")
        if not self.closing_fractions or not all(0.0 <= f <= 1.0 for f in self.closing_fractions):
            raise ValueError("closing_fractions must be non-empty, each in [0, 1]")
        if math.hypot(self.side_ahead_m, self.side_offset_m) <= self.clearance_m:
            raise ValueError("the side targets must lie beyond clearance_m")
        for name in ("switch_bonus_s", "side_switch_s", "chase_rest_s", "chase_range_m",
                     "obstacle_margin_m", "oblique_side_rad"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")


BallPath = Callable[[Array], tuple[Array, Array]]
"""τ (any shape) -> (p_b(τ), ṗ_b(τ)) (shape + (2,)), m and m/s, world: the ball's prediction."""
BallHeading = Callable[[Array], Array]
"""τ (any shape) -> the direction of the ball's roll then (shape + (2,), unit, world)."""
HoldRun = Callable[[Array], Array]
"""The ball's speed at contact (m/s, any shape) -> how far robot and ball roll on together until
the hold has the ball (m)."""


@dataclass(frozen=True, eq=False)
class ApproachPlan:
    """The chosen plan: the first step's world acceleration a (m/s²); t_meet, t* of its target
    (s); t_total, t* plus the planned rest to contact (s); the target's name; the least
    robot-ball centre distance along it off the ball's path (m); `found` False if no target could
    be met within the time grid (a is then a fallback); `side`, the direction from the ball the
    robot meets it from at t_meet (unit, world: d turned with the ball's path where it bounces
    before then); `candidates`: (name, t*, t_total, least distance) of every target considered,
    for diagnostics."""

    a_world: Array
    t_meet: float
    t_total: float
    target: str
    clearance_m: float
    found: bool
    side: Array
    candidates: tuple[tuple[str, float, float, float], ...] = ()


@dataclass(frozen=True, eq=False)
class KeepOut:
    """Where the robot's centre must not go: outside `box` (half sizes, m, centred on the world
    origin: the field's walls less the robot's radius; None: anywhere), inside `discs`
    (centre, m, world, and radius, m: obstacles grown by the robot's radius and a margin) and
    within `segments`' distance (ends, m, world, and distance, m: the goals' nets)."""

    box: Array | None = None
    discs: tuple[tuple[Array, float], ...] = ()
    segments: tuple[tuple[Array, Array, float], ...] = ()

    def excess(self, where: Array) -> Array:
        """How far (m) positions (..., 2) lie inside the forbidden region (0 where allowed)."""
        out = np.zeros(where.shape[:-1])
        if self.box is not None:
            out = np.maximum(out, np.max(np.abs(where) - self.box, axis=-1))
        for centre, radius in self.discs:
            out = np.maximum(out, radius - np.hypot(*np.moveaxis(where - centre, -1, 0)))
        for a, b, distance in self.segments:
            out = np.maximum(out, distance - segment_distance(where, a, b))
        return out


def segment_distance(where: Array, a: Array, b: Array) -> Array:
    """Distance (m) from positions (..., 2) to the segment a-b (a point if a = b)."""
    ab = b - a
    k = np.clip(((where - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.asarray(np.hypot(*np.moveaxis(where - a - k[..., None] * ab, -1, 0)))


def _perp(d: Array) -> Array:
    return np.array([-d[1], d[0]])


def line_targets(r_f: float, v_c: float, prm: PlanningParams) -> tuple[Array, Array, Array]:
    """(u, closing speed s0, time to contact) of the targets on the ball's path."""
    u = np.repeat(np.asarray(prm.line_targets_m, dtype=np.float64), len(prm.closing_fractions))
    f = np.tile(np.asarray(prm.closing_fractions, dtype=np.float64), len(prm.line_targets_m))
    s0 = f * closing_speed(u, r_f, v_c, prm.closing_decel_m_s2, prm.closing_flat_m)
    tail = closing_time(u, r_f, v_c, prm.closing_decel_m_s2, s0, prm.closing_accel_m_s2,
                        prm.closing_flat_m)
    return u, s0, tail


def _side_tail(limits: WheelLimits, d: Array, cap_a: float, cap_v: float, r_f: float,
               v_c: float, prm: PlanningParams) -> float:
    """Time (s) from a side target (at rest relative to the ball) to contact, via the best target
    on the path; the ball's frame taken as inertial, the robot facing the ball (θ = ∠(-d))."""
    n = _perp(d)
    c1, c2 = axis_wheel_coefficients(limits, math.atan2(-d[1], -d[0]), d, n)
    u, s0, tail = line_targets(r_f, v_c, prm)
    X = np.stack([u - prm.side_ahead_m, np.full_like(u, -prm.side_offset_m)], axis=-1)
    V = np.stack([-s0, np.zeros_like(u)], axis=-1)

    def targets(T: Array) -> tuple[Array, Array]:
        shape = T.shape + (2,)
        return np.broadcast_to(X[:, None, :], shape), np.broadcast_to(V[:, None, :], shape)

    rv = earliest_rendezvous(targets, u.size, np.zeros(2), c1, c2, cap_a, cap_v)
    return float(np.min(rv.t + tail))


def plan_approach(p_r: ArrayLike, v_r: ArrayLike, theta: ArrayLike, ball_path: BallPath,
                  d: ArrayLike, limits: WheelLimits, cap_a: float, cap_v: float, r_f: float,
                  v_c: float, step_s: float, prm: PlanningParams, previous: str | None = None,
                  keep_out: KeepOut | None = None, ball_heading: BallHeading | None = None,
                  hold_run: HoldRun | None = None) -> ApproachPlan:
    """The time-optimal approach to the ball's path ahead of it, and its first step (m/s²).

    Targets, in the ball's path frame (d along the path, n = d rotated by +90°): states on the
    path, u = line_targets_m ahead of the ball, moving towards it at a fraction of the closing
    speed v(u) (`closing_speed`; fraction 0 is I of 4.2.2 with the ball's velocity), from which
    the closing law meets the ball at v_c in `closing_time`; and two side targets (side_ahead_m,
    ±side_offset_m), at rest relative to the ball, to go round it when no target on the path can
    be reached without passing it. For each, t* is found with `earliest_rendezvous` in the axes
    (d, n) with the wheel coefficients at θ; the robot's path along each profile is sampled
    against the ball's predicted path, and a target whose plan comes closer than clearance_m
    (off the path) is unsafe. The safe target with the least t* + time to contact (for a side
    target via the best target on the path) wins, `previous` with a bonus of switch_bonus_s; if
    none is safe, the one coming least close. The command is the constant acceleration that puts
    the robot where its profile is after one step. θ may list several orientations (the present
    one and the one the robot turns to): the box then fits the wheels at each, so that the
    deceleration planned for is still there once the robot has turned. `ball_heading` (τ -> the
    direction of the ball's roll then, unit, world), if given, turns the targets with the
    path where it bounces (off a wall). `keep_out` rules out targets in it (beyond the walls,
    in an obstacle), and a plan that enters it is unsafe by as much as it does. With
    `hold_run` too, a target on the path is also ruled out where robot and ball, closing and
    then held along the ball's roll, would reach the region before the hold has the ball (a
    ball met just before it bounces off an obstacle or the wall is lost there).
    """
    p, v = np.asarray(p_r, dtype=np.float64), np.asarray(v_r, dtype=np.float64)
    du = np.asarray(d, dtype=np.float64)
    n = _perp(du)
    u_l, s_l, tail_l = line_targets(r_f, v_c, prm)
    L = u_l.size
    off = np.concatenate([np.stack([u_l, np.zeros(L)], axis=-1),
                          [[prm.side_ahead_m, prm.side_offset_m],
                           [prm.side_ahead_m, -prm.side_offset_m]]])
    vel = np.concatenate([np.stack([-s_l, np.zeros(L)], axis=-1), np.zeros((2, 2))])
    labels = [f"path {u:.2f} m at {s:.2f} m/s" for u, s in zip(u_l, s_l)] + ["side +", "side -"]
    K = len(labels)
    c1, c2 = axis_wheel_coefficients(limits, theta, du, n)
    v0 = np.array([v @ du, v @ n])

    h0 = ball_heading(np.zeros(1))[0] if ball_heading is not None else None

    def turn(T: Array) -> tuple[Array, Array]:
        """cos, sin of the ball's change of direction between now and T (0 if unknown)."""
        if h0 is None or not np.any(h0):
            return np.ones(T.shape), np.zeros(T.shape)
        assert ball_heading is not None
        h = ball_heading(T)
        return h @ h0, h @ _perp(h0)

    def turned(x: Array, T: Array) -> Array:
        """Offsets x (K, 2) in plan axes turned with the ball's path at each T (K, M)."""
        cos, sin = turn(T)
        xs = x[:, None, :]
        return np.stack([cos * xs[..., 0] - sin * xs[..., 1],
                         sin * xs[..., 0] + cos * xs[..., 1]], axis=-1)

    def targets(T: Array) -> tuple[Array, Array]:
        pb, vb = ball_path(T)
        rel = pb - p
        X = np.stack([rel @ du, rel @ n], axis=-1) + turned(off, T)
        V = np.stack([vb @ du, vb @ n], axis=-1) + turned(vel, T)
        return X, V

    def allowed(T: Array) -> NDArray[np.bool_]:
        assert keep_out is not None
        pb, vb = ball_path(T)
        o = turned(off, T)
        where = pb + o[..., :1] * du + o[..., 1:] * n
        ok = keep_out.excess(where) <= 0.0
        if hold_run is not None:
            # The robot closes from the target to R_f off the ball along the target's side,
            # while the ball rolls on, and robot and ball then roll on together in the hold:
            # the robot's way there, halfway and at its end, must be clear.
            speed = np.hypot(vb[:L, :, 0], vb[:L, :, 1])
            run = speed * tail_l[:, None] + hold_run(speed)
            ahead = vb[:L] * (run / np.maximum(speed, _TINY))[..., None]
            face = (where[:L] - pb[:L]) * (r_f / u_l[:, None, None])
            for f in (0.5, 1.0):
                ok[:L] &= keep_out.excess(where[:L] + f * (face - where[:L] + pb[:L] + ahead)
                                          ) <= 0.0
        return ok

    rv = earliest_rendezvous(targets, K, v0, c1, c2, cap_a, cap_v,
                             allowed=allowed if keep_out is not None else None)
    found = rv.found.copy()
    if hold_run is not None and not found[:L].any():
        found[L:] = False  # a detour leads to no target on the path: none leaves room
    t_meet = np.where(found, rv.t, 0.0)

    # The robot's planned path against the ball's predicted one.
    frac = np.linspace(0.0, 1.0, 13)[1:]
    tau = t_meet[:, None] * frac[None, :]
    x = [profile_position(v0[k], rv.v_peak[:, k:k + 1], rv.s[:, k:k + 1], rv.A[:, k:k + 1],
                          rv.capped[:, k:k + 1], t_meet[:, None], rv.v_target[:, k:k + 1], tau)
         for k in range(2)]
    pb, _ = ball_path(tau)
    cos, sin = turn(tau)  # relative to the ball's path where it is then
    du_rel, dw_rel = (p @ du) + x[0] - pb @ du, (p @ n) + x[1] - pb @ n
    rel_u, rel_w = cos * du_rel + sin * dw_rel, cos * dw_rel - sin * du_rel
    on_path = (rel_u >= r_f) & (np.abs(rel_w) <= prm.line_tol_m)
    gap = np.where(on_path, np.inf, np.hypot(rel_u, rel_w))
    least = np.min(gap, axis=1)
    depth = np.maximum(prm.clearance_m - least, 0.0)
    if keep_out is not None:  # this far into the forbidden region somewhere along the plan
        depth += np.max(keep_out.excess(p + x[0][..., None] * du + x[1][..., None] * n), axis=1)

    tail = np.empty(K)
    tail[:L] = tail_l
    safe_line = found[:L] & (depth[:L] <= 0.0)
    # The side targets only when no target on the path is safe: they are detours.
    tail[L:] = (math.inf if safe_line.any()
                else _side_tail(limits, du, cap_a, cap_v, r_f, v_c, prm))
    total = np.where(found, rv.t + tail, math.inf)
    table = tuple((labels[i], float(rv.t[i]), float(total[i]), float(least[i])) for i in range(K))
    score = total - np.array([prm.switch_bonus_s if lab == previous else 0.0 for lab in labels])
    safe = found & (depth <= 0.0) & np.isfinite(total)
    if safe.any():
        k = int(np.argmin(np.where(safe, score, math.inf)))
    elif found.any():
        k = int(np.argmin(np.where(found, depth + 1e-3 * np.minimum(score, 1e3), math.inf)))
    else:  # nothing within the grid: head for I's state at full capacity
        pb0, vb0 = ball_path(np.zeros(1))
        want = (pb0[0] + u_l[0] * du - p) + (vb0[0] - v)
        norm = float(np.hypot(*want))
        a = want / norm * cap_a / max(float(np.max(c1 + c2)), _TINY) if norm > 0 else np.zeros(2)
        return ApproachPlan(a, math.inf, math.inf, "none", float(least.min()), False, du,
                            table)

    # One step of the chosen profile: the constant acceleration reaching its position at h.
    if rv.t[k] > 0.0:
        h = min(step_s, float(rv.t[k]))
        hx = [float(profile_position(v0[j], rv.v_peak[k, j], rv.s[k, j], rv.A[k, j],
                                     rv.capped[k, j], rv.t[k], rv.v_target[k, j], h))
              for j in range(2)]
        a_plan = np.array([2.0 * (hx[j] - v0[j] * h) / (h * h) for j in range(2)])
    else:
        a_plan = rv.s[k] * rv.A[k]
    cos_k, sin_k = (float(x[0]) for x in turn(np.array([rv.t[k]])))
    return ApproachPlan(a_plan[0] * du + a_plan[1] * n, float(rv.t[k]), float(total[k]),
                        labels[k], float(least[k]), True, cos_k * du + sin_k * n, table)


def on_closing_curve(u: float, w: float, du: float, dw: float, heading_error: float,
                     r_f: float, v_c: float, prm: PlanningParams, scale: float = 1.0) -> bool:
    """Whether the closing law can take the robot from here (u, w m from the ball's centre along
    and across its path, moving at u̇, ẇ m/s relative to it, heading_error rad off the ball's
    bearing): on the ball's path, facing it, and not faster towards it than the closing curve
    allows (slower is fine: the law speeds up onto the curve), within the tolerances (times
    `scale`: 3 for staying on it)."""
    v = float(closing_speed(u, r_f, v_c, prm.closing_decel_m_s2, prm.closing_flat_m))
    return (r_f < u <= prm.closing_entry_m + 0.05 * (scale - 1.0)
            and abs(w) <= scale * prm.closing_lateral_tol_m
            and abs(dw) <= scale * prm.closing_lateral_speed_m_s
            and -v - scale * prm.closing_speed_tol_m_s <= du <= scale * _CLOSING_AWAY_M_S
            and abs(heading_error) <= scale * prm.closing_heading_tol_rad)


def closing_acceleration(u: float, w: float, du: float, dw: float, r_f: float, v_c: float,
                         prm: PlanningParams, stop_at: float | None = None
                         ) -> tuple[float, float]:
    """(ü, ẅ) (m/s², relative to the ball, along and across its path): the closing law.

    Along the path the relative speed follows u̇_d = -v(u) (`closing_speed`) with a speed loop
    of gain k and, within _CURVE_BAND of the curve, its feed-forward ü_d = a_c (-u̇)/v(u):
    ü = ü_d + k (u̇_d - u̇), speeding up towards the ball at a_1 at most (`closing_time`'s model);
    it meets the ball at v_c. a_c well below the wheels' capacity along the path leaves the
    loop room to correct. With `stop_at` (m, beyond R_f) the curve is capped by
    √(2 a_c (u - stop_at)): the robot comes to rest relative to the ball there.
    Across it, point tracking of the path with a double pole λ (3.16): ẅ = -2λ ẇ - λ² w.
    """
    a_c = prm.closing_decel_m_s2
    v = float(closing_speed(u, r_f, v_c, a_c, prm.closing_flat_m))
    if stop_at is not None:
        v = min(v, math.sqrt(2.0 * a_c * max(u - stop_at, 0.0)))
    near = -du >= v - _CURVE_BAND
    ff = (a_c * max(-du, 0.0) / v
          if near and u > r_f + prm.closing_flat_m and v > _CURVE_BAND else 0.0)
    ddu = max(ff + prm.closing_speed_gain_rad_s * (-v - du), -prm.closing_accel_m_s2)
    lam = prm.closing_lateral_pole_rad_s
    return ddu, -2.0 * lam * dw - lam * lam * w


def contact_speed(v_c: float, ball_speed: float, push_decel: float, prm: PlanningParams
                  ) -> float:
    """The relative speed (m/s) the closing law meets a ball rolling towards the robot at
    `ball_speed` (m/s, ≤ 0 for one at rest or rolling away) with: v_c if the hold, pushing at
    push_decel (m/s²), stops from it within 2 push_stop_s; else, for a slow ball, its speed
    less receive_margin_m_s, but no slower than the hold stops from within push_stop_s, nor
    than soft_contact_m_s."""
    gentle = push_decel * prm.push_stop_s
    if v_c <= 2.0 * gentle:
        return v_c
    return min(v_c, max(prm.soft_contact_m_s, gentle, ball_speed - prm.receive_margin_m_s))


def seat_acceleration(gap: float, gap_rate: float, r_f: float, speed: float,
                      prm: PlanningParams) -> float:
    """The relative acceleration (m/s², along the ball-to-robot line) that seats a ball held
    between the flippers on the front face: the gap's rate follows -min(speed,
    λ (gap - R_f)) (λ the closing law's lateral pole) with the closing law's speed gain, so
    the face meets the ball at `speed` (m/s) at most."""
    rate = -min(speed, prm.closing_lateral_pole_rad_s * max(gap - r_f, 0.0))
    return prm.closing_speed_gain_rad_s * (rate - gap_rate)


def turn_time(delta: float, omega: float, alpha: float, omega_max: float) -> float:
    """The least time (s) to turn through `delta` (rad, signed) from the rate `omega` (rad/s)
    to rest, with |ω̇| ≤ alpha and |ω| ≤ omega_max: the bang-bang of a double integrator
    (accelerate towards the target, cruise at omega_max if reached, brake; a robot already
    turning too fast towards it brakes first and comes back)."""
    if delta < 0.0:
        delta, omega = -delta, -omega
    omega = min(omega, omega_max)
    if omega * abs(omega) / (2.0 * alpha) <= delta:  # accelerate first
        peak = math.sqrt(alpha * delta + 0.5 * omega * omega)
        if peak <= omega_max:
            return (2.0 * peak - omega) / alpha
        cruise = delta - (2.0 * omega_max**2 - omega * omega) / (2.0 * alpha)
        return (2.0 * omega_max - omega) / alpha + cruise / omega_max
    peak = math.sqrt(0.5 * omega * omega - alpha * delta)  # overshoot: brake, turn back
    return (omega + 2.0 * peak) / alpha
