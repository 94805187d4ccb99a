"""The time-optimal interception of a rolling ball for the rigid three-wheeled chassis.

`primitives.interception.min_intercept_time` is a relaxation: the best-case linear acceleration
in every direction at once, no turning. This is the minimum time itself, by direct optimal
control (CasADi: RK4 multiple shooting over N intervals, solved by IPOPT), for a model of the
world's robot: a rigid body (mass and yaw inertia of the MuJoCo model) driven by the rim forces
of its three wheels, each wheel's motor torque (rim force times r plus its rotor's inertia times
its acceleration) within the world's limit, and the driver's limits on the wheel accelerations
(α^a_MAX, of J [a_R; α] / r with a_R the acceleration in the turning robot frame, the Ḃ v of
(3.15)) and speeds (ω^a_MAX). Turning, the hexagonal capacity and the torque limit are all in.

The robot must meet the ball as the bound has it (the ball's centre d_i ahead of the robot's
centre within position_tol_m, its velocity within velocity_tol_m_s), on the robot's axis
(facing it) and from any side; the ball rolls as in 4.1 (no bounce). Not in it: the ball as an
obstacle before contact and perception (the robot knows the ball's state from t = 0). IPOPT
finds a local optimum: three starts (meeting the ball ahead, from behind, from the robot's side),
the best kept. So t_s is an upper bound on the true minimum time. `InterceptionOCP` builds the
problem once, with the start and the ball as parameters, and solves it again warm.

Inputs and outputs in SI units, world frame; no I/O beyond reading the world's model.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import casadi as ca
import mujoco
import numpy as np

from mermaid_lite.scenario import Setup
from primitives.interception import InterceptionParams
from primitives.limits import WheelLimits
from world.model import WHEEL_ARMATURE_KG_M2, free_joint
from world.node import build_world


# With the flippers in (`funnel_tol_m`): how fast the allowed offset from the axis widens, and
# the floor under the ball's distance in front, lowers beyond the tips' reach (m per m).
_FUNNEL_SLOPE = 5.0


@dataclass(frozen=True)
class Optimum:
    """The minimum time found (s; inf if no start converged) and its trajectory at the N + 1
    nodes: times (s), positions (m), headings (rad), velocities (m/s) and yaw rates (rad/s),
    world frame."""

    t_s: float
    times: np.ndarray
    positions: np.ndarray
    headings: np.ndarray
    velocities: np.ndarray
    yaw_rates: np.ndarray
    iterations: int = 0  # the solver's iterations, over every start it took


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

    @classmethod
    def of_world(cls, setup: Setup) -> Chassis:
        """Read off the MuJoCo model the world process builds for `setup`."""
        model = build_world(setup, seed=0).model
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        robot = setup.scenario.robot
        dof = model.jnt_dofadr[model.joint(free_joint(robot.team, robot.id)).id]
        return cls(float(full[dof, dof]), float(full[dof + 5, dof + 5]), WHEEL_ARMATURE_KG_M2,
                   setup.robot.max_wheel_torque_nm)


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
    """

    def __init__(self, limits: WheelLimits, chassis: Chassis, params: InterceptionParams,
                 intervals: int = 40, funnel_tol_m: float | None = None,
                 closing_m_s: float = 0.0) -> None:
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
        if funnel_tol_m is not None:
            for k in range(1, intervals + 1):
                pb_k, _ = _ball(p_b, v_b, decel, k * dt)
                g = pb_k - X[:2, k]
                ck, sk = ca.cos(X[2, k]), ca.sin(X[2, k])
                q_x, q_y = ck * g[0] + sk * g[1], -sk * g[0] + ck * g[1]
                out = _FUNNEL_SLOPE * ca.fmax(0.0, ca.sqrt(ca.sumsqr(g) + 1e-9)
                                              - params.flipper_reach_m)
                opti.subject_to(q_y ** 2 <= (funnel_tol_m + out) ** 2)
                opti.subject_to(q_x >= params.holding_distance_m - out)
        pb, vb = _ball(p_b, v_b, decel, T)
        xT = X[:, intervals]
        head = ca.vertcat(ca.cos(xT[2]), ca.sin(xT[2]))
        opti.subject_to(ca.sumsqr(xT[:2] + params.d_i_m * head - pb) <= params.position_tol_m**2)
        opti.subject_to(ca.sumsqr(xT[3:5] - vb - closing_m_s * head)
                        <= params.velocity_tol_m_s**2)
        opti.minimize(T)
        opti.solver("ipopt", {"print_time": False},
                    {"print_level": 0, "max_iter": 1000, "sb": "yes",
                     "warm_start_init_point": "yes"})
        self._opti, self._X, self._U, self._T = opti, X, U, T
        self._x0, self._p_b, self._v_b = x0, p_b, v_b
        self._intervals, self._d_i = intervals, params.d_i_m
        self._last: tuple[np.ndarray, np.ndarray, float, np.ndarray] | None = None

    def solve(self, p_r: np.ndarray, theta: float, v_r: np.ndarray, p_b: np.ndarray,
              v_b: np.ndarray, t_guess: float, warm: bool = False, omega: float = 0.0
              ) -> Optimum:
        """The least time (s) for the robot at p_r (m), θ (rad), moving at v_r (m/s, world) and
        turning at `omega` (rad/s) to meet the ball at p_b with v_b (m, m/s, world). Cold, from
        three starts (meeting the ball ahead, from behind, from the robot's side; `t_guess` (s)
        seeds them), the best kept; `warm`, from the last solution alone (a cold solve if there
        is none)."""
        opti, X, U, T, N = self._opti, self._X, self._U, self._T, self._intervals
        opti.set_value(self._x0, [*p_r, theta, *v_r, omega])
        opti.set_value(self._p_b, p_b)
        opti.set_value(self._v_b, v_b)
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
                xs = np.asarray(sol.value(X))
                self._last = (xs, np.asarray(sol.value(U)), t_opt,
                              np.asarray(sol.value(opti.lam_g)))
                best = Optimum(t_opt, np.linspace(0.0, t_opt, N + 1), xs[:2].T, xs[2],
                               xs[3:5].T, xs[5], iterations)
        if best is None:
            none = np.empty(0)
            return Optimum(math.inf, none, none.reshape(0, 2), none, none.reshape(0, 2), none,
                           iterations)
        return dataclasses.replace(best, iterations=iterations)


def time_optimal_interception(p_r: np.ndarray, theta: float, v_r: np.ndarray, p_b: np.ndarray,
                              v_b: np.ndarray, limits: WheelLimits, chassis: Chassis,
                              params: InterceptionParams, t_guess: float, intervals: int = 40,
                              funnel_tol_m: float | None = None) -> Optimum:
    """`InterceptionOCP.solve`, cold, for one start: the least time (s) for the robot at p_r
    (m), θ (rad), moving at v_r (m/s, world, not turning) to meet the ball at p_b with v_b (m,
    m/s, world); `t_guess` (s) seeds the search; `funnel_tol_m` as in `InterceptionOCP`."""
    return InterceptionOCP(limits, chassis, params, intervals, funnel_tol_m).solve(
        p_r, theta, v_r, p_b, v_b, t_guess)
