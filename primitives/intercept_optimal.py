"""The time-optimal interception of a rolling ball for the rigid three-wheeled chassis, and the
receding-horizon approach of mode "optimal" built on it.

`primitives.interception.min_intercept_time` is a relaxation: the best-case linear acceleration
in every direction at once, no turning. This is the minimum time itself, by direct optimal
control (CasADi: RK4 multiple shooting over N intervals, solved by IPOPT), for a model of the
robot: a rigid body (`Chassis`: mass and yaw inertia) driven by the rim forces of its three
wheels, each wheel's motor torque (rim force times r plus its rotor's inertia times its
acceleration) within its limit, and the driver's limits on the wheel accelerations (α^a_MAX, of
J [a_R; α] / r with a_R the acceleration in the turning robot frame, the Ḃ v of (3.15)) and
speeds (ω^a_MAX). Turning, the hexagonal capacity and the torque limit are all in.

The robot must meet the ball as the bound has it (the ball's centre d_i ahead of the robot's
centre within position_tol_m, its velocity within velocity_tol_m_s), on the robot's axis
(facing it) and from any side; the ball rolls as in 4.1 (no bounce). Not in it: the ball as an
obstacle before contact and perception (the robot knows the ball's state from t = 0). IPOPT
finds a local optimum: three starts (meeting the ball ahead, from behind, from the robot's side),
the best kept. So t_s is an upper bound on the true minimum time. `InterceptionOCP` builds the
problem once, with the start and the ball as parameters, and solves it again warm.

`RecedingApproach` is that problem as a controller: every tick, warm from the last tick's
solution, the least time to the start of mode "planned"'s closing law (the ball a set distance
ahead, closing on it), whose first interval's accelerations are the command.

Inputs and outputs in SI units, world frame; no I/O.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from primitives.intercept_planning import KeepOut, closing_speed, segment_distance
from primitives.interception import (BallState, InterceptionParams, RobotState,
                                     min_intercept_time)
from primitives.limits import WheelLimits


# With the flippers in (`funnel_tol_m`): how fast the allowed offset from the axis widens, and
# the floor under the ball's distance in front, lowers beyond the tips' reach (m per m).
_FUNNEL_SLOPE = 5.0
_FAR_M = 1e3  # where an unused keep-out slot lies (m), and the walls when there are none
# What missing the meeting's tolerances costs a receding solve, in s per unit missed: position
# (m), velocity (m/s), yaw rate (rad/s), side (m/s: the ball's speed towards the face short of
# what the side window asks) and clearance (m). Each is well above what loosening that
# tolerance saves (of the order of 1 s per unit), so the penalty is exact: where the meeting
# can be kept, the solution is the hard problem's.
_MISS_COST_S = (20.0, 5.0, 1.0, 5.0, 20.0)
_EXACT_S = 1e-2  # a cold solve's meeting missed by less (in cost, s) is kept: it starts a plan
# With a ball handler a rolling ball may be met from up to 90° off the side it rolls towards,
# the robot moving across its roll: the rollers pull it in against the flipper it presses on
# (for the passive flippers that was tried and not kept, docs/experiments.md 7.4). On every
# fifth case of the batch the plan's meeting then comes at 1.06 times the bound at the
# median, against 1.27 within 45°.
HANDLER_SIDE_MAX_RAD = math.pi / 2


@dataclass(frozen=True)
class Optimum:
    """The minimum time found (s; inf if no start converged) and its trajectory at the N + 1
    nodes: times (s), positions (m), headings (rad), velocities (m/s) and yaw rates (rad/s),
    world frame; `commands`, over each of the N intervals as it begins: a_R (m/s², the turning
    robot frame, as the driver takes it) and α (rad/s²); `miss`, by how much the meeting
    misses its tolerances (a receding solve's, in _MISS_COST_S' units; else zeros)."""

    t_s: float
    times: np.ndarray
    positions: np.ndarray
    headings: np.ndarray
    velocities: np.ndarray
    yaw_rates: np.ndarray
    commands: np.ndarray
    iterations: int = 0  # the solver's iterations, over every start it took
    miss: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(len(_MISS_COST_S)))


def _ball(p0: ca.MX, v0: ca.MX, c: float, t: ca.MX) -> tuple[ca.MX, ca.MX]:
    """The ball's position and velocity at t (4.1: decelerating at c along its path; a ball at
    rest stays)."""
    s0 = ca.sqrt(ca.sumsqr(v0) + 1e-18)  # smooth at rest: the solver differentiates it
    u = v0 / s0
    tt = ca.fmin(t, s0 / c)
    return p0 + u * (s0 * tt - 0.5 * c * tt * tt), u * (s0 - c * tt)


@dataclass(frozen=True)
class Chassis:
    """The rigid body the wheels drive: mass (kg) and yaw inertia (kg m²) of the whole robot,
    each wheel's rotor inertia (kg m², at the wheel) and its motor torque limit (N m)."""

    mass_kg: float
    yaw_inertia_kg_m2: float
    wheel_inertia_kg_m2: float
    torque_nm: float


class InterceptionOCP:
    """The minimum-time interception problem of the module docstring, built once: the robot's
    start and the ball's state are its parameters, so that it can be solved again from a start
    nearby, warm from the last solution (primal and dual), as a receding horizon would.

    With `funnel_tol_m` the flippers are in too: wherever the ball is within the flipper tips'
    reach (`InterceptionParams.flipper_reach_m`) of the robot's centre, it must be in front
    of the robot and within funnel_tol_m of its axis (a ball met off the axis hits a tip, one
    beside the robot hits its body); farther out the allowed offset widens by _FUNNEL_SLOPE
    per metre (a smooth stand-in for "anywhere"), checked at the nodes. With `closing_m_s` the
    robot meets the ball closing on it at that speed (m/s) along its axis, not at rest
    relative to it: the start of a closing law (`params.d_i_m` then sets how far ahead).
    With `clearance_m` the robot's centre stays at least that far (m) from the ball's at every
    node after the start (the flippers kept off it on the way); with `yaw_rate_tol_rad_s` it
    meets the ball turning no faster than that (rad/s); with `side_max_rad` it meets a rolling
    ball from no farther than that (rad) off the side it rolls towards, so that the ball rolls
    into the face and the robot's braking presses it there (unless `solve` is told any side
    will do). With `keep_out_discs` the robot's centre stays, at every node after the start,
    within the walls and out of that many discs of the `KeepOut` given to `solve` (the ones
    nearest the robot's way to the ball; nets are not in it). `receding` tunes IPOPT for warm
    re-solves from a nearby solution (a small barrier parameter and bound push at the start, a
    looser tolerance): 5-10 iterations each. It also makes the meeting's tolerances and the
    clearance soft, at the exact costs of _MISS_COST_S: a robot that has fallen behind its
    last plan (the chassis lags a plan that rides the limits) gets the nearest meeting from
    where it is, not an infeasible problem.
    """

    def __init__(self, limits: WheelLimits, chassis: Chassis, params: InterceptionParams,
                 intervals: int = 40, funnel_tol_m: float | None = None,
                 closing_m_s: float = 0.0, receding: bool = False,
                 clearance_m: float | None = None, yaw_rate_tol_rad_s: float | None = None,
                 side_max_rad: float | None = None, keep_out_discs: int | None = None) -> None:
        J = limits.J
        D, lever = ca.DM(J[:, :2].T), ca.DM(J[:, 2:].T)  # rim forces -> force (robot), torque
        x = ca.MX.sym("x", 6)  # p_x, p_y, θ (world), ṗ_x, ṗ_y, ω
        F = ca.MX.sym("F", 3)  # the wheels' rim forces (N)
        c, s = ca.cos(x[2]), ca.sin(x[2])
        a_robot = ca.mtimes(D, F) / chassis.mass_kg
        alpha = ca.mtimes(lever, F) / chassis.yaw_inertia_kg_m2
        f = ca.Function("f", [x, F], [ca.vertcat(x[3], x[4], x[5],
                                                 c * a_robot[0] - s * a_robot[1],
                                                 s * a_robot[0] + c * a_robot[1], alpha)])
        v_robot = ca.vertcat(c * x[3] + s * x[4], -s * x[3] + c * x[4])
        # The wheels' speeds, and their accelerations: J [a_R; α] / r, with a_R = d v_R / dt
        # = the force's acceleration less ω ẑ × v_R (turning the robot frame).
        speeds = ca.Function("speeds", [x], [ca.mtimes(ca.DM(J), ca.vertcat(v_robot, x[5]))
                                             / limits.r_m])
        a_rel = a_robot - x[5] * ca.vertcat(-v_robot[1], v_robot[0])
        wheel_acc = ca.mtimes(ca.DM(J), ca.vertcat(a_rel, alpha)) / limits.r_m
        loads = ca.Function("loads", [x, F], [wheel_acc, limits.r_m * F
                                              + chassis.wheel_inertia_kg_m2 * wheel_acc])
        self._commands = ca.Function("commands", [x, F], [ca.vertcat(a_rel, alpha)]).map(
            intervals)
        opti = ca.Opti()
        X, U, T = opti.variable(6, intervals + 1), opti.variable(3, intervals), opti.variable()
        x0, p_b, v_b = opti.parameter(6), opti.parameter(2), opti.parameter(2)
        dt = T / intervals
        for k in range(intervals):  # RK4 multiple shooting, forces held over each interval
            k1 = f(X[:, k], U[:, k])
            k2 = f(X[:, k] + dt / 2 * k1, U[:, k])
            k3 = f(X[:, k] + dt / 2 * k2, U[:, k])
            k4 = f(X[:, k] + dt * k3, U[:, k])
            opti.subject_to(X[:, k + 1] == X[:, k] + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
            wheel_acc_k, torque_k = loads(X[:, k], U[:, k])
            opti.subject_to(opti.bounded(-limits.alpha_max_rad_s2, wheel_acc_k,
                                         limits.alpha_max_rad_s2))
            opti.subject_to(opti.bounded(-chassis.torque_nm, torque_k, chassis.torque_nm))
            opti.subject_to(opti.bounded(-limits.omega_max_rad_s, speeds(X[:, k + 1]),
                                         limits.omega_max_rad_s))
        opti.subject_to(X[:, 0] == x0)
        opti.subject_to(opti.bounded(0.05, T, 60.0))
        decel = params.ball.deceleration_m_s2
        miss = opti.variable(len(_MISS_COST_S)) if receding else ca.DM.zeros(len(_MISS_COST_S))
        if receding:
            opti.subject_to(miss >= 0.0)
        for k in range(1, intervals + 1):  # the ball at the nodes: the funnel, the clearance
            if funnel_tol_m is None and clearance_m is None:
                break
            pb_k, _ = _ball(p_b, v_b, decel, k * dt)
            g = pb_k - X[:2, k]
            if funnel_tol_m is not None:
                ck, sk = ca.cos(X[2, k]), ca.sin(X[2, k])
                q_x, q_y = ck * g[0] + sk * g[1], -sk * g[0] + ck * g[1]
                out = _FUNNEL_SLOPE * ca.fmax(0.0, ca.sqrt(ca.sumsqr(g) + 1e-9)
                                              - params.flipper_reach_m)
                opti.subject_to(q_y ** 2 <= (funnel_tol_m + out) ** 2)
                opti.subject_to(q_x >= params.holding_distance_m - out)
            if clearance_m is not None:
                opti.subject_to(ca.sumsqr(g) >= (clearance_m - miss[4])**2)
        pb, vb = _ball(p_b, v_b, decel, T)
        xT = X[:, intervals]
        head = ca.vertcat(ca.cos(xT[2]), ca.sin(xT[2]))
        opti.subject_to(ca.sumsqr(xT[:2] + params.d_i_m * head - pb)
                        <= (params.position_tol_m + miss[0])**2)
        opti.subject_to(ca.sumsqr(xT[3:5] - vb - closing_m_s * head)
                        <= (params.velocity_tol_m_s + miss[1])**2)
        side_on = opti.parameter()  # 1: the side limit holds, 0: any side will do
        if side_max_rad is not None:  # -head · v̂_b ≥ cos(side_max_rad)
            opti.subject_to(side_on * (ca.dot(head, vb) + math.cos(side_max_rad)
                                       * ca.sqrt(ca.sumsqr(vb) + 1e-6)) <= 1e-3 + miss[3])
        if yaw_rate_tol_rad_s is not None:
            opti.subject_to(opti.bounded(-yaw_rate_tol_rad_s - miss[2], xT[5],
                                         yaw_rate_tol_rad_s + miss[2]))
        self._walls, self._discs = None, None
        if keep_out_discs is not None:  # the walls' box, then each disc, at the nodes
            self._walls = opti.parameter(2)
            self._discs = [(opti.parameter(2), opti.parameter()) for _ in range(keep_out_discs)]
            for k in range(1, intervals + 1):
                opti.subject_to(opti.bounded(-self._walls, X[:2, k], self._walls))
                for centre, radius in self._discs:
                    opti.subject_to(ca.sumsqr(X[:2, k] - centre) >= radius**2)
        opti.minimize(T + ca.dot(ca.DM(_MISS_COST_S), miss) if receding else T)
        options = {"print_level": 0, "max_iter": 1000, "sb": "yes",
                   "warm_start_init_point": "yes"}
        if receding:
            options |= {"mu_init": 1e-4, "warm_start_bound_push": 1e-6,
                        "warm_start_mult_bound_push": 1e-6,
                        "warm_start_slack_bound_push": 1e-6,
                        "tol": 1e-4, "acceptable_tol": 1e-3, "acceptable_iter": 2}
        opti.solver("ipopt", {"print_time": False}, options)
        self._opti, self._X, self._U, self._T, self._miss = opti, X, U, T, miss
        self._x0, self._p_b, self._v_b, self._side_on = x0, p_b, v_b, side_on
        self._intervals, self._d_i = intervals, params.d_i_m
        self._last: tuple[np.ndarray, np.ndarray, float, np.ndarray] | None = None

    def solve(self, p_r: np.ndarray, theta: float, v_r: np.ndarray, p_b: np.ndarray,
              v_b: np.ndarray, t_guess: float, warm: bool = False, omega: float = 0.0,
              any_side: bool = False, keep_out: KeepOut | None = None,
              elapsed_s: float = 0.0) -> Optimum:
        """The least time (s) for the robot at p_r (m), θ (rad), moving at v_r (m/s, world) and
        turning at `omega` (rad/s) to meet the ball at p_b with v_b (m, m/s, world). Cold, from
        three starts (meeting the ball ahead, from behind, from the robot's side; `t_guess` (s)
        seeds them), the best kept; `warm`, from the last solution alone, moved on by
        `elapsed_s` (s, the time since it was found; a cold solve if there is none);
        `any_side` lifts the side limit for this solve; `keep_out` is where the robot must not
        go (with `keep_out_discs`), never asked to be farther out than it is now."""
        opti, X, U, T, N = self._opti, self._X, self._U, self._T, self._intervals
        if warm and self._last is not None:  # θ unwrapped next to the last start's
            ref = float(self._last[0][2, 0])
            theta = ref + math.remainder(theta - ref, 2.0 * math.pi)
        opti.set_value(self._x0, [*p_r, theta, *v_r, omega])
        opti.set_value(self._p_b, p_b)
        opti.set_value(self._v_b, v_b)
        opti.set_value(self._side_on, 0.0 if any_side else 1.0)
        if self._walls is not None:
            self._set_keep_out(keep_out or KeepOut(), p_r, p_b)
        if warm and self._last is not None:
            starts: list[np.ndarray | None] = [None]
        else:
            starts = [p_b + v_b * t_guess - p_r]
            if float(np.hypot(*v_b)) > 0.0:
                starts += [-v_b, v_b]
        best: Optimum | None = None
        iterations = 0
        for side in starts:
            if side is None:
                assert self._last is not None
                xs, us, t_last, lam = self._last
                xs, us, t_last = _moved_on(xs, us, t_last, elapsed_s)
                opti.set_initial(X, xs)
                opti.set_initial(U, us)
                opti.set_initial(T, t_last)
                opti.set_initial(opti.lam_g, lam)
            else:
                h = side / max(float(np.hypot(*side)), 1e-9)  # robot-to-ball direction, contact
                th_T = theta + math.remainder(math.atan2(h[1], h[0]) - theta, 2.0 * math.pi)
                end = p_b + v_b * t_guess - self._d_i * h
                w = np.linspace(0.0, 1.0, N + 1)
                opti.set_initial(T, t_guess)
                for i in range(2):
                    opti.set_initial(X[i, :], p_r[i] + w * (end[i] - p_r[i]))
                    opti.set_initial(X[3 + i, :], (end[i] - p_r[i]) / t_guess)
                opti.set_initial(X[2, :], theta + w * (th_T - theta))
                opti.set_initial(X[5, :], (th_T - theta) / t_guess)
                opti.set_initial(U, 0.0)
                opti.set_initial(opti.lam_g, 0.0)
            try:
                sol = opti.solve()
            except RuntimeError:  # this start did not converge
                iterations += int(opti.debug.stats()["iter_count"])
                continue
            iterations += int(sol.stats()["iter_count"])
            t_opt = float(sol.value(T))
            if best is None or t_opt < best.t_s:
                xs, us = np.asarray(sol.value(X)), np.asarray(sol.value(U)).reshape(3, N)
                self._last = (xs, us, t_opt, np.asarray(sol.value(opti.lam_g)))
                commands = np.asarray(self._commands(xs[:, :N], us)).T
                best = Optimum(t_opt, np.linspace(0.0, t_opt, N + 1), xs[:2].T, xs[2],
                               xs[3:5].T, xs[5], commands, iterations,
                               np.asarray(sol.value(self._miss), dtype=float).reshape(-1))
        if best is None:
            none = np.empty(0)
            return Optimum(math.inf, none, none.reshape(0, 2), none, none.reshape(0, 2), none,
                           none.reshape(0, 3), iterations)
        return dataclasses.replace(best, iterations=iterations)

    def _set_keep_out(self, keep_out: KeepOut, p_r: np.ndarray, p_b: np.ndarray) -> None:
        """The walls and the discs nearest the segment from the robot to the ball, each shrunk
        to where the robot is now (unused slots: a point far away)."""
        assert self._walls is not None and self._discs is not None
        box = np.full(2, _FAR_M) if keep_out.box is None else keep_out.box
        self._opti.set_value(self._walls, np.maximum(box, np.abs(p_r)))
        near = sorted(keep_out.discs,
                      key=lambda disc: float(segment_distance(disc[0], p_r, p_b)))
        for j, (centre, radius) in enumerate(self._discs):
            if j < len(near):
                c, r = near[j]
                r = min(r, float(np.hypot(*(p_r - c))))
            else:
                c, r = np.full(2, _FAR_M), 0.0
            self._opti.set_value(centre, c)
            self._opti.set_value(radius, r)


def _moved_on(xs: np.ndarray, us: np.ndarray, t_s: float, elapsed_s: float
              ) -> tuple[np.ndarray, np.ndarray, float]:
    """A solution (states at the N + 1 nodes, forces over the N intervals, its time t_s) from
    elapsed_s (s) on, on N intervals again: the warm start of the next tick's solve, which
    begins where the robot is now (unchanged if elapsed_s is not within (0, t_s))."""
    n = us.shape[1]
    if not 0.0 < elapsed_s < t_s:
        return xs, us, t_s
    old = np.linspace(0.0, t_s, n + 1)
    new = np.linspace(elapsed_s, t_s, n + 1)
    states = np.vstack([np.interp(new, old, row) for row in xs])
    held = np.minimum((new[:-1] * n / t_s).astype(int), n - 1)  # the interval each begins in
    return states, us[:, held], t_s - elapsed_s


def time_optimal_interception(p_r: np.ndarray, theta: float, v_r: np.ndarray, p_b: np.ndarray,
                              v_b: np.ndarray, limits: WheelLimits, chassis: Chassis,
                              params: InterceptionParams, t_guess: float, intervals: int = 40,
                              funnel_tol_m: float | None = None) -> Optimum:
    """`InterceptionOCP.solve`, cold, for one start: the least time (s) for the robot at p_r
    (m), θ (rad), moving at v_r (m/s, world, not turning) to meet the ball at p_b with v_b (m,
    m/s, world); `t_guess` (s) seeds the search; `funnel_tol_m` as in `InterceptionOCP`."""
    return InterceptionOCP(limits, chassis, params, intervals, funnel_tol_m).solve(
        p_r, theta, v_r, p_b, v_b, t_guess)


@dataclass(frozen=True)
class RecedingParams:
    """`RecedingApproach`'s problem: the closing law's start it plans for, the ball ahead_m
    ahead of the robot's centre (m), closing on it at closing_share of the closing curve's v(u)
    there, within position_tol_m (m) and velocity_tol_m_s (m/s); `intervals` shooting
    intervals (12: a warm solve in about 30 ms, within the 40 ms navigation period); `clearance_m`,
    the least distance between the robot's and the ball's centres on the way (m, None: any;
    0.47: the flipper tips' reach and 4 cm);
    yaw_rate_tol_rad_s, the fastest turn at the meeting (rad/s: the closing law takes over
    from a robot turning slower than `PlanningParams.closing_turn_rate_rad_s`); wheel_share,
    the share of the wheels' acceleration and the motors' torque the problem plans with (the
    rest is left for what the estimates did not foresee: the next solve's correction);
    side_max_rad, how far off the side a rolling ball comes from it may be met (rad:
    `PlanningParams.oblique_side_rad`; met from farther round, robot and ball roll on
    together, the ball pushed, and stop no sooner than it would by itself), while the ball is
    faster than side_speed_m_s (m/s: `PlanningParams.direction_speed_m_s`); a slower one is
    met from any side (held to a side, the robot circled a ball come almost to rest);
    keep_out_discs, how many of the obstacles nearest the robot's way the problem keeps the
    robot out of, with the walls (`InterceptionOCP`; those it leaves out are checked after),
    while it meets a slow ball from any side (a ball at rest beside an obstacle: the way
    round it is the problem's; a rolling ball's way to an obstacle is a bounce, mode
    "planned"'s planner's, and held to its side the problem found no meeting);
    miss_budget_s, how much of its cost (s, `_MISS_COST_S`) a warm solve's meeting with a
    rolling ball may miss by and still be followed (0.5: about one tolerance more on one of
    them); beyond it the tick solves again, cold (a slow ball's meeting must be kept).
    `for_interception` gives a robot with a ball handler HANDLER_SIDE_MAX_RAD."""

    ahead_m: float = 0.5
    closing_share: float = 0.5
    position_tol_m: float = 0.02
    velocity_tol_m_s: float = 0.1
    intervals: int = 12
    clearance_m: float | None = 0.47
    yaw_rate_tol_rad_s: float = 0.3
    wheel_share: float = 0.9
    side_max_rad: float = math.pi / 4
    side_speed_m_s: float = 0.15
    keep_out_discs: int = 3
    miss_budget_s: float = 0.5

    @classmethod
    def for_interception(cls, params: InterceptionParams) -> RecedingParams:
        """The defaults for the interception's robot: with a ball handler, the wider side."""
        return cls(side_max_rad=HANDLER_SIDE_MAX_RAD) if params.ball_handler else cls()

    def __post_init__(self) -> None:
        for name in ("ahead_m", "position_tol_m", "velocity_tol_m_s", "yaw_rate_tol_rad_s",
                     "side_speed_m_s", "miss_budget_s"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {getattr(self, name)!r}")
        if not 0.0 < self.wheel_share <= 1.0:
            raise ValueError(f"wheel_share must be in (0, 1], got {self.wheel_share!r}")
        if not 0.0 <= self.closing_share <= 1.0:
            raise ValueError(f"closing_share must be in [0, 1], got {self.closing_share!r}")
        if self.intervals < 2:
            raise ValueError(f"intervals must be >= 2, got {self.intervals!r}")
        if self.keep_out_discs < 0:
            raise ValueError(f"keep_out_discs must be >= 0, got {self.keep_out_discs!r}")


@dataclass(frozen=True)
class ApproachStep:
    """One tick of `RecedingApproach`: the command for the coming period, a_R (m/s², the
    turning robot frame) and α (rad/s²); t_meet (s) to the closing law's start; `side`, the
    direction from the ball to the robot there (unit, world); `path`, the whole solution."""

    a_robot: np.ndarray
    alpha: float
    t_meet: float
    side: np.ndarray
    path: Optimum


class RecedingApproach:
    """The time-optimal approach to the closing law's start as a receding-horizon controller:
    `InterceptionOCP` with a closing speed (`RecedingParams`), solved every tick from the robot's
    and the ball's estimates, warm from the last solution (cold, from three starts, after
    `reset` or once the last solution has run out); the first interval's accelerations are the
    command. A warm solve whose meeting misses by more than `RecedingParams.miss_budget_s` is
    done again at once, cold, and the cheaper of the two (time and miss) kept; a cold solve
    must keep the meeting. A tick whose solves fail goes on along the last solution. The ball
    rolls freely in the problem: the caller checks the path against bounces and the goals'
    nets. `receding` defaults to `RecedingParams.for_interception(params)`."""

    def __init__(self, limits: WheelLimits, chassis: Chassis, params: InterceptionParams,
                 receding: RecedingParams | None = None) -> None:
        receding = receding or RecedingParams.for_interception(params)
        pl = params.planning
        v_u = float(closing_speed(receding.ahead_m, params.holding_distance_m,
                                  params.contact_speed_m_s, pl.closing_decel_m_s2,
                                  pl.closing_flat_m))
        meeting = dataclasses.replace(params, d_i_m=receding.ahead_m,
                                      position_tol_m=receding.position_tol_m,
                                      velocity_tol_m_s=receding.velocity_tol_m_s)
        self.limits, self.receding = limits, receding
        self.closing_m_s = receding.closing_share * v_u
        share = receding.wheel_share
        self._ocp = InterceptionOCP(
            dataclasses.replace(limits, alpha_max_rad_s2=share * limits.alpha_max_rad_s2),
            dataclasses.replace(chassis, torque_nm=share * chassis.torque_nm), meeting,
            receding.intervals, closing_m_s=self.closing_m_s, receding=True,
            clearance_m=receding.clearance_m, yaw_rate_tol_rad_s=receding.yaw_rate_tol_rad_s,
            side_max_rad=receding.side_max_rad, keep_out_discs=receding.keep_out_discs)
        self._meeting = meeting
        self.meeting_m = receding.ahead_m + receding.position_tol_m  # ball to robot, at most
        self._last: Optimum | None = None  # the last solution found
        self._age = 0.0  # how long ago it was found (s)

    def reset(self) -> None:
        """The next solve is cold."""
        self._last = None

    def step(self, robot: RobotState, ball: BallState, T: float,
             keep_out: KeepOut | None = None) -> ApproachStep | None:
        """Solve from this tick's state, T (s) after the last; a ball slower than
        `RecedingParams.side_speed_m_s` is met from any side, the robot kept out of `keep_out`
        (walls and obstacles, grown); None if the solves fail and the last solution has run out
        (the next solve is then cold)."""
        # A slow ball is met from any side, kept out of the obstacles: a meeting missed there
        # is one on a blocked side (mode "planned"'s planner's), and must be kept.
        slow = float(np.hypot(*ball.v)) < self.receding.side_speed_m_s
        budget = _EXACT_S if slow else self.receding.miss_budget_s
        keep_out = keep_out if slow else None
        opt = None
        if self._last is not None:
            opt = self._solve(robot, ball, slow, keep_out, elapsed_s=self._age + T)
        if opt is None or _miss_cost(opt) > budget:
            cold = self._solve(robot, ball, slow, keep_out)
            if _miss_cost(cold) <= _EXACT_S and (slow or opt is None or _cost(cold) < _cost(opt)):
                opt = cold
            elif slow:
                opt = None
        if opt is not None and math.isfinite(opt.t_s):
            self._last, self._age = opt, 0.0
        elif self._last is not None:
            self._age += T
            if self._age >= self._last.t_s:
                self._last = None
        if self._last is None:
            return None
        last, age = self._last, self._age
        k = min(int(age / (last.t_s / len(last.commands))), len(last.commands) - 1)
        head = np.array([math.cos(last.headings[-1]), math.sin(last.headings[-1])])
        return ApproachStep(last.commands[k, :2].copy(), float(last.commands[k, 2]),
                            last.t_s - age, -head, last)

    def _solve(self, robot: RobotState, ball: BallState, any_side: bool,
               keep_out: KeepOut | None, elapsed_s: float | None = None) -> Optimum:
        """One solve: warm from the last solution moved on by elapsed_s (s), or cold (None)."""
        t_guess = 2.0
        if elapsed_s is None:
            bound = min_intercept_time(robot, ball, self.limits, self._meeting)
            t_guess = max(0.3, 1.2 * bound) if math.isfinite(bound) else 2.0
        return self._ocp.solve(robot.p, robot.theta, robot.v, ball.p, ball.v, t_guess,
                               warm=elapsed_s is not None, omega=robot.omega, any_side=any_side,
                               keep_out=keep_out, elapsed_s=elapsed_s or 0.0)


def _miss_cost(opt: Optimum) -> float:
    """What a solution's missed meeting costs (s; inf if there is no solution)."""
    return float(np.dot(_MISS_COST_S, opt.miss)) if math.isfinite(opt.t_s) else math.inf


def _cost(opt: Optimum) -> float:
    """A receding solution's cost: its time and its missed meeting's (s)."""
    return opt.t_s + _miss_cost(opt)
