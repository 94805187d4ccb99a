"""Ball estimation: an extended Kalman filter on the rolling-ball model of section 4.1.

State (world frame): x = [x, y, v_x, v_y] (m, m/s), the state of (4.3), with covariance P.
Model: (4.1)-(4.2) with f = 0: the ball decelerates at C_rr g along -v/|v| while it rolls and
stays at rest once stopped (`roll`, exact over any dt, with its Jacobian), plus white
acceleration noise BALL_ACCEL_SIGMA for what the model misses. At rest the Jacobian holds the
velocity at zero, so a resting ball stays exactly at rest; only a kick moves it.

Kicks and bounces (f != 0, unknown): a detection whose normalised innovation exceeds KICK_GATE
means the velocity changed. The last KICK_WINDOW detections are re-filtered with a velocity
impulse (KICK_SIGMA_M_S) inserted before each of them in turn, and the onset that explains them
best is kept: the new velocity is then estimated from every detection since the kick. A newly
seen ball starts at rest and is found moving the same way.

Inputs, per camera frame (40 ms): zero or one detection in the ROBOT frame (m), noise
sigma = sigma0 + per_m * distance (NoiseConfig.camera); the robot's pose (x, y, theta) and its
standard deviations at the frame's stamp, which map the detection to the world frame and add to
its covariance (`to_world`); the frame's time t (s).

Output: BallState at any requested t (predicted between frames): position, velocity,
acceleration (the expected friction deceleration), position sigma and the age of the last
detection; None before the first detection and once LOST_AFTER_S has passed without one.

`to_world`, `constant_velocity` and `H_POSITION` (the measurement matrix of a position seen in
[p, v]) are shared with perception/obstacles.py; the Kalman update is mermaid_lite.estimation's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from mermaid_lite.config import BallConfig, NoiseConfig
from mermaid_lite.estimation import innovation, kalman_update
from primitives.kinematics import B

Array = NDArray[np.float64]

GRAVITY_M_S2 = 9.81  # g of (4.2)
BALL_ACCEL_SIGMA = 0.05  # m/s^2: accelerations the model misses (floor, spin, C_rr error)
KICK_GATE = 13.8  # chi-square, 2 dof, 99.9 %: beyond it the ball was kicked or bounced
KICK_SIGMA_M_S = 3.0  # velocity change a kick or bounce may bring
KICK_WINDOW = 4  # detections searched for the kick's onset
LOST_AFTER_S = 1.0  # without detections for longer, the ball is reported lost (None)

H_POSITION = np.eye(2, 4)  # the camera observes the position of [p, v]


@dataclass(frozen=True)
class BallState:
    """Ball estimate at `t`, world frame."""

    t: float
    position: Array  # (2,) m
    velocity: Array  # (2,) m/s
    acceleration: Array  # (2,) m/s^2
    sigma: float  # m, position standard deviation (RMS over the two axes)
    age_s: float  # time since the last detection


def to_world(detection_robot: Array, robot_pose: Array, robot_pose_sigma: Array,
             sigma_m: float) -> tuple[Array, Array]:
    """World position of a robot-frame detection and its covariance: sensor plus pose error.

    z = p + B(theta) d; the pose error enters through dz/dp = I and dz/dtheta = B'(theta) d.
    """
    offset = B(robot_pose[2]) @ detection_robot
    dz_dtheta = np.array([-offset[1], offset[0]])
    R = (sigma_m**2 * np.eye(2) + np.diag(np.square(robot_pose_sigma[:2]))
         + robot_pose_sigma[2] ** 2 * np.outer(dz_dtheta, dz_dtheta))
    return robot_pose[:2] + offset, R


def constant_velocity(dt: float, accel_sigma: float) -> tuple[Array, Array]:
    """Transition F and white-acceleration process noise Q of [p, v] (2-D) over dt."""
    F = np.eye(4)
    F[0:2, 2:4] = dt * np.eye(2)
    q = accel_sigma**2 * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]])
    return F, np.kron(q, np.eye(2))


def roll(x: Array, dt: float, deceleration: float) -> tuple[Array, Array]:
    """Ball state after dt (s) rolling against friction `deceleration` (m/s^2), and its Jacobian.

    (4.1)-(4.2) with f = 0: v decreases by deceleration * dt along v/|v| until the ball stops;
    a ball at rest stays at rest (only a kick, handled by the estimator, moves it).
    """
    p, v = x[0:2], x[2:4]
    speed = math.hypot(v[0], v[1])
    F = np.eye(4)
    if deceleration * dt >= speed:  # at rest, or it stops within dt
        F[2:4, 2:4] = 0.0
        if speed == 0.0:
            return x.copy(), F
        along = np.outer(v, v) / speed**2
        F[0:2, 2:4] = speed / (2.0 * deceleration) * (np.eye(2) + along)
        return np.concatenate([p + v * speed / (2.0 * deceleration), np.zeros(2)]), F
    shrink = deceleration * dt / speed
    across = np.eye(2) - np.outer(v, v) / speed**2
    F[0:2, 2:4] = dt * (np.eye(2) - 0.5 * shrink * across)
    F[2:4, 2:4] = np.eye(2) - shrink * across
    return np.concatenate([p + v * dt * (1.0 - 0.5 * shrink), v * (1.0 - shrink)]), F


@dataclass(frozen=True)
class _Frame:
    """A detection kept for the kick-onset search, with the state before it."""

    t: float
    z: Array  # world frame
    R: Array
    prior_t: float  # the filter state just before this detection (after the previous one)
    prior_x: Array
    prior_P: Array
    log_likelihood: float = 0.0  # of z given the track before it


class BallEstimator:
    """EKF on [x, y, v_x, v_y] (world frame): rolling friction of 4.1, kick-onset search."""

    def __init__(self, ball: BallConfig, noise: NoiseConfig) -> None:
        self._deceleration = ball.rolling_resistance * GRAVITY_M_S2  # C_rr g of (4.2)
        self._sigma0 = noise.camera.ball_sigma0_m
        self._sigma_per_m = noise.camera.ball_sigma_per_m
        self._x = np.zeros(4)
        self._P = np.zeros((4, 4))
        self._t = -math.inf  # time of the state = time of the last detection
        self._frames: list[_Frame] = []  # the last KICK_WINDOW detections
        self.kicks = 0  # detections explained as kicks or bounces (a diagnostic)

    def update(self, detection_robot_frame: Array | None, robot_pose: Array,
               robot_pose_sigma: Array, t: float) -> None:
        """Fold in one camera frame (detection None: the ball was not seen)."""
        if detection_robot_frame is None or t <= self._t:
            return  # nothing seen, or a frame older than the state
        d = np.asarray(detection_robot_frame, dtype=np.float64)
        sigma_m = self._sigma0 + self._sigma_per_m * math.hypot(d[0], d[1])
        z, R = to_world(d, np.asarray(robot_pose, dtype=np.float64),
                        np.asarray(robot_pose_sigma, dtype=np.float64), sigma_m)
        if t - self._t > LOST_AFTER_S:
            # A new ball: at rest until the kick search finds it moving.
            self._x = np.concatenate([z, np.zeros(2)])
            self._P = np.zeros((4, 4))
            self._P[0:2, 0:2] = R
            self._t = t
            self._frames = []
            return
        latest = _Frame(t, z, R, prior_t=self._t, prior_x=self._x, prior_P=self._P)
        x, P = self._predict(self._x, self._P, t - self._t, kicked=False)
        if innovation(x, P, H_POSITION, z, R).nis > KICK_GATE:
            self._search_kick(latest)
        else:
            self._x, self._P, frames = self._refilter([latest], kicked=False)
            self._remember(self._frames + frames, t)

    def estimate(self, t: float) -> BallState | None:
        """The ball predicted to t (not before the last detection), or None if lost."""
        age = t - self._t
        if age > LOST_AFTER_S:
            return None
        x, P = self._predict(self._x, self._P, max(age, 0.0), kicked=False)
        v = x[2:4]
        # Expected friction over the velocity uncertainty: -C_rr g v/|v| once |v| >> sigma_v,
        # fading to 0 for a ball at rest.
        spread = math.sqrt(v @ v + 0.5 * np.trace(P[2:4, 2:4]))
        acceleration = -self._deceleration * v / spread if spread > 0.0 else np.zeros(2)
        return BallState(t=max(t, self._t), position=x[0:2], velocity=v,
                         acceleration=acceleration,
                         sigma=math.sqrt(0.5 * np.trace(P[0:2, 0:2])), age_s=max(age, 0.0))

    def _predict(self, x: Array, P: Array, dt: float, kicked: bool) -> tuple[Array, Array]:
        """Roll x forward dt; `kicked`: an unknown velocity change at the start of dt."""
        x_next, F = roll(x, dt, self._deceleration)
        Q = constant_velocity(dt, BALL_ACCEL_SIGMA)[1]
        if kicked:
            G = np.vstack([dt * np.eye(2), np.eye(2)])  # a velocity impulse, carried over dt
            Q = Q + KICK_SIGMA_M_S**2 * G @ G.T
        return x_next, F @ P @ F.T + Q

    def _search_kick(self, latest: _Frame) -> None:
        """Re-filter the remembered detections with a kick before each; keep the likeliest."""
        frames = [*self._frames, latest]
        best: tuple[float, Array, Array, list[_Frame]] | None = None
        for onset in range(len(frames)):
            x, P, refiltered = self._refilter(frames[onset:], kicked=True)
            kept = frames[:onset] + refiltered
            total = sum(f.log_likelihood for f in kept)
            if best is None or total > best[0]:
                best = (total, x, P, kept)
        assert best is not None
        _, self._x, self._P, kept = best
        self._remember(kept, latest.t)
        self.kicks += 1

    def _refilter(self, frames: list[_Frame], kicked: bool) -> tuple[Array, Array, list[_Frame]]:
        """Filter `frames` from the state before the first (`kicked`: a kick just after it)."""
        t, x, P = frames[0].prior_t, frames[0].prior_x, frames[0].prior_P
        out = []
        for f in frames:
            x_pred, P_pred = self._predict(x, P, f.t - t, kicked=kicked and not out)
            update = kalman_update(x_pred, P_pred, H_POSITION, f.z, f.R)
            out.append(replace(f, prior_t=t, prior_x=x, prior_P=P,
                               log_likelihood=update.log_likelihood))
            t, x, P = f.t, update.x, update.P
        return x, P, out

    def _remember(self, frames: list[_Frame], t: float) -> None:
        self._frames = frames[-KICK_WINDOW:]
        self._t = t
