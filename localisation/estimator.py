"""Pose and velocity estimation: an IMM of two EKFs fusing wheel odometry, gyro and fixes.

State of each EKF (world frame unless said):
    x = [x, y, theta, s_x, s_y, b]
    x, y (m), theta (rad): the posture q of (A1.2);
    s = [s_x, s_y] (m/s, ROBOT frame): wheel slip, what the wheels report in excess of the
        chassis' velocity (Gauss-Markov);
    b (rad/s): gyro bias (random walk, prior mean from NoiseConfig).
Two modes share this state and differ only in the slip process: GRIP (s is the few cm/s of
creep that wheels always show, correlated over ~0.3 s; odometry is trusted and fixes are
averaged over seconds) and SLIP (s wanders at up to ~1 m/s; fixes correct the odometry within a
few frames). An interacting-multiple-model (IMM) filter weighs them by how well each predicts
the fixes, so slip episodes are caught without giving up the smoothing.

Inputs (times come from the messages' `t`, never from a clock):
    Odometry, every 10 ms: unwrapped wheel angles phi (rad, quantised) and the gyro rate (rad/s).
        Predict: r*phi_dot = J [vx, vy, omega] (A1.7, ERRATA 1 rows [-sin g, cos g, L]) gives
        the robot-frame velocity v_odo = pinv(J) r*dphi/dt over the interval; the chassis moves
        with v = v_odo - s and omega = gyro - b (the gyro gives omega: it does not slip);
        posture kinematics p_dot = B(theta) v, theta_dot = omega (A1.3).
    Fix, every 40 ms: world-frame pose with its standard deviations (section 6.1: 4 cm, 0.03 rad).
        Update: z = [x, y, theta] + noise; theta innovations wrapped to (-pi, pi].
        A fix stamped after the last odometry waits for the odometry covering its stamp (the
        interval is split there); a fix stamped earlier is shifted by the odometry displacement
        since its stamp (recorded for HISTORY_S), older ones are dropped.

Outputs: PoseEstimate(t, pose (x, y, theta), velocity (vx, vy WORLD frame, omega), sigma of
pose). Ready after the first fix, which initialises the pose.

Parameters: RobotConfig (r, L, gamma_i), NoiseConfig (gyro sigma and bias); the tuning constants
below (SI units).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mermaid_lite.config import NoiseConfig, RobotConfig
from mermaid_lite.estimation import kalman_update, moment_match, switching_matrix
from mermaid_lite.messages import Fix, Odometry
from primitives.kinematics import (
    B,
    discrete_position_step,
    forward_kinematics,
    wheel_jacobian,
    wrap_angle,
)

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SlipModel:
    """Gauss-Markov slip velocity: stationary sigma (m/s), correlation time (s)."""

    sigma_m_s: float
    time_constant_s: float


GRIP = SlipModel(sigma_m_s=0.03, time_constant_s=0.3)  # wheel creep, as the MuJoCo world shows
SLIP = SlipModel(sigma_m_s=0.5, time_constant_s=3.0)
GRIP_TO_SLIP_PER_S = 0.02  # mode transition rates (1/s): rare slips lasting ~2 s
SLIP_TO_GRIP_PER_S = 0.5
ODOMETRY_VELOCITY_PSD = 0.01**2  # (m/s)^2 s: odometry velocity errors besides slip
HEADING_PSD = 0.002**2  # rad^2/s: heading errors besides gyro noise
GYRO_BIAS_PSD = 1e-4**2  # (rad/s)^2/s: bias drift
GYRO_BIAS_SIGMA0_RAD_S = 0.01  # prior uncertainty about the configured gyro bias
HISTORY_S = 0.2  # how late a fix may arrive and still be used

_N = 6  # state size
_POSE = slice(0, 3)
_SLIP = slice(3, 5)
_BIAS = 5
_H = np.eye(3, _N)  # a fix observes the pose


@dataclass(frozen=True)
class PoseEstimate:
    """Estimate at `t`: pose (x, y, theta) and velocity (vx, vy world frame, omega)."""

    t: float
    pose: Array  # (3,) m, m, rad, world frame
    velocity: Array  # (3,) m/s, m/s (world frame), rad/s
    sigma: Array  # (3,) standard deviations of pose


def _difference(a: Array, b: Array) -> Array:
    """a - b with the heading difference wrapped."""
    d = a - b
    d[2] = wrap_angle(d[2])
    return d


class _Ekf:
    """One mode's EKF: mean x, covariance P."""

    def __init__(self, x: Array, P: Array, slip: SlipModel) -> None:
        self.x, self.P, self.slip = x, P, slip

    def predict(self, dt: float, v_odo: Array, omega_gyro: float, gyro_sigma: float) -> None:
        """Integrate A1.3 over dt with v = v_odo - s (robot frame) and omega = gyro - b (3.11)."""
        theta, b = self.x[2], self.x[_BIAS]
        omega = omega_gyro - b
        rot = B(theta + 0.5 * omega * dt)  # mid-interval heading
        p = discrete_position_step(self.x[0:2], theta, v_odo - self.x[_SLIP], omega, dt)
        dp = p - self.x[0:2]
        dp_dtheta = np.array([-dp[1], dp[0]])  # sinc(omega dt / 2) ~ 1 in the Jacobian
        decay = math.exp(-dt / self.slip.time_constant_s)

        self.x[0:2] = p
        self.x[2] = wrap_angle(theta + omega * dt)
        self.x[_SLIP] *= decay

        F = np.eye(_N)
        F[0:2, 2] = dp_dtheta
        F[0:2, _SLIP] = -rot * dt
        F[0:2, _BIAS] = -0.5 * dt * dp_dtheta
        F[2, _BIAS] = -dt
        F[_SLIP, _SLIP] *= decay
        Q = np.diag([
            ODOMETRY_VELOCITY_PSD * dt,
            ODOMETRY_VELOCITY_PSD * dt,
            (gyro_sigma * dt) ** 2 + HEADING_PSD * dt,
            self.slip.sigma_m_s**2 * (1.0 - decay**2),
            self.slip.sigma_m_s**2 * (1.0 - decay**2),
            GYRO_BIAS_PSD * dt,
        ])
        self.P = F @ self.P @ F.T + Q

    def update(self, z: Array, R: Array) -> float:
        """Kalman update with a pose fix z ~ N(pose, R); returns the fix's log-likelihood."""
        self.x, self.P, _, log_likelihood = kalman_update(self.x, self.P, _H, z, R, _difference)
        self.x[2] = wrap_angle(self.x[2])
        return log_likelihood


def _combine(weights: Array, filters: list[_Ekf]) -> tuple[Array, Array]:
    """Moment-matched mixture of the filters' Gaussians (headings averaged as differences)."""
    x, P = moment_match(weights, [f.x for f in filters], [f.P for f in filters], _difference)
    x[2] = wrap_angle(x[2])
    return x, P


class PoseEstimator:
    """IMM of two EKFs (GRIP, SLIP): predict on odometry, update on fixes."""

    def __init__(self, robot: RobotConfig, noise: NoiseConfig) -> None:
        self._J = wheel_jacobian(robot.wheel_angles_rad, robot.wheel_distance_m)
        self._r = robot.wheel_radius_m
        self._gyro_sigma = noise.gyro.sigma_rad_s
        self._gyro_bias0 = noise.gyro.bias_rad_s
        self._filters: list[_Ekf] = []
        self._mu = np.array([0.9, 0.1])  # mode probabilities after the last fix
        self._prior = self._mu  # mode probabilities at the next fix, before it
        self._t = math.nan  # time of the state; NaN until the first fix
        self._t_fix = math.nan  # stamp of the last fix used
        self._last_odometry: Odometry | None = None
        self._v_odo = np.zeros(2)  # robot frame, mean over the last odometry interval
        self._omega_gyro = 0.0  # last gyro sample
        self._pending: list[Fix] = []  # fixes stamped after the state time, by stamp
        self._history: deque[tuple[float, Array]] = deque()  # (t, pose) after each odometry

    @property
    def ready(self) -> bool:
        return bool(self._filters)

    @property
    def slip_probability(self) -> float:
        """Probability of the SLIP mode after the last fix (a diagnostic)."""
        return float(self._mu[1])

    def odometry(self, msg: Odometry) -> None:
        """Predict to `msg.t` with the wheel speeds and gyro rate since the previous message."""
        last = self._last_odometry
        if last is not None and msg.t <= last.t:
            return  # duplicate or out of order: the angle difference would be meaningless
        self._last_odometry = msg
        self._omega_gyro = msg.gyro_rad_s
        if last is None:
            return
        dphi = np.subtract(msg.wheel_angles_rad, last.wheel_angles_rad)
        self._v_odo = forward_kinematics(self._J, self._r, dphi / (msg.t - last.t))[:2]
        omega_mean = 0.5 * (last.gyro_rad_s + msg.gyro_rad_s)  # trapezoid over the interval
        if not self.ready:
            return
        while self._pending and self._pending[0].t <= msg.t:
            fix = self._pending.pop(0)
            self._predict(fix.t, omega_mean)
            self._update(fix, np.zeros(3))
        self._predict(msg.t, omega_mean)
        self._history.append((self._t, self.estimate().pose))
        while self._history[0][0] < self._t - HISTORY_S:
            self._history.popleft()

    def fix(self, msg: Fix) -> None:
        """Correct with a world-frame pose fix (or initialise from the first one)."""
        if not self.ready:
            self._initialise(msg)
        elif msg.t > self._t:  # wait for the odometry covering msg.t
            kept = [f for f in self._pending if f.t != msg.t and f.t >= msg.t - HISTORY_S]
            self._pending = sorted([*kept, msg], key=lambda fix: fix.t)
        elif msg.t > self._t_fix and self._history and self._history[0][0] <= msg.t:
            then = next(pose for t, pose in self._history if t >= msg.t)
            self._update(msg, _difference(self.estimate().pose, then))
        # else: older than the last fix used or than the history: dropped.

    def estimate(self) -> PoseEstimate:
        """The current estimate (call only when `ready`)."""
        x, P = _combine(self._prior, self._filters)
        v_world = B(x[2]) @ (self._v_odo - x[_SLIP])
        return PoseEstimate(
            t=self._t,
            pose=x[_POSE],
            velocity=np.array([v_world[0], v_world[1], self._omega_gyro - x[_BIAS]]),
            sigma=np.sqrt(np.diag(P)[_POSE]),
        )

    def _initialise(self, fix: Fix) -> None:
        x = np.array([*fix.pose, 0.0, 0.0, self._gyro_bias0])
        x[2] = wrap_angle(x[2])
        self._filters = []
        for mode in (GRIP, SLIP):
            sigma0 = [*fix.sigma, mode.sigma_m_s, mode.sigma_m_s, GYRO_BIAS_SIGMA0_RAD_S]
            self._filters.append(_Ekf(x.copy(), np.diag(np.square(sigma0)), mode))
        last = self._last_odometry
        # If the odometry is already past the fix, start there (a few ms of motion missed).
        self._t = fix.t if last is None else max(fix.t, last.t)
        self._t_fix = fix.t

    def _predict(self, t: float, omega_gyro: float) -> None:
        dt = t - self._t
        if dt > 0.0:
            for f in self._filters:
                f.predict(dt, self._v_odo, omega_gyro, self._gyro_sigma)
            self._t = t

    def _update(self, fix: Fix, shift: Array) -> None:
        """IMM step for a fix (shifted by `shift` to the state time): update, weigh, mix."""
        z = np.asarray(fix.pose, dtype=np.float64) + shift
        R = np.diag(np.square(fix.sigma))
        log_likelihood = np.array([f.update(z, R) for f in self._filters])
        log_posterior = log_likelihood + np.log(self._prior)
        posterior = np.exp(log_posterior - log_posterior.max())
        self._mu = posterior / posterior.sum()
        # Mix for the next interval (assumed as long as this one): filter j starts from the
        # mixture of all filters given that mode j holds at its end.
        p = switching_matrix(GRIP_TO_SLIP_PER_S, SLIP_TO_GRIP_PER_S, fix.t - self._t_fix)
        self._prior = p.T @ self._mu
        mixed = [_combine(p[:, j] * self._mu / self._prior[j], self._filters) for j in range(2)]
        for f, (x, P) in zip(self._filters, mixed):
            f.x, f.P = x, P
        self._t_fix = fix.t

