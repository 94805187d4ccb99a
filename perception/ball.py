"""Ball estimation: an extended Kalman filter on the rolling-ball model of section 4.1.

State (world frame): x = [x, y, v_x, v_y] (m, m/s), the state of (4.3), with covariance P.
Model: (4.1)-(4.2) with f = 0: the ball decelerates at C_rr g along -v/|v| while it rolls and
stays at rest once stopped (`roll`, exact over any dt, with its Jacobian), plus white
acceleration noise BALL_ACCEL_SIGMA for what the model misses. At rest the Jacobian holds the
velocity at zero, so a resting ball stays exactly at rest; only a kick moves it.

Kicks and bounces (f != 0, unknown): a detection whose normalised innovation exceeds KICK_GATE
means the velocity changed. The last KICK_WINDOW detections are re-filtered with a velocity
impulse (KICK_SIGMA_M_S) inserted before each of them in turn, and the onset that explains them
best is kept: the new velocity is then estimated from every detection since the kick.

A newly seen ball (track initiation, `_initiate`): its velocity is unknown, not zero. Its first
detections (up to INIT_FRAMES) are fitted by weighted least squares with a constant velocity
(`fit_track`; the friction's lag over the window, C_rr g times the mean age of the detections,
is taken off the speed). Until that velocity is significant (chi-square of v against its
covariance beyond INIT_GATE) the ball is reported at rest at the fitted position; once it is,
the filter starts from the fit (position, velocity and their covariance), so that a rolling
ball is found moving as soon as the data can tell (a 1 m/s ball 1.5 m away: 4-5 frames, against
9 when a new ball was started at rest and found moving by the kick search). A ball still not
significantly moving after INIT_FRAMES is at rest (velocity exactly zero, as before).

Held ball (a robot given): a ball seen in the robot's flipper channel close to its front face
(`Contact.of`) meets a unilateral constraint: its centre cannot come closer to the robot, along
the robot's x axis n, than R_f (the face pushes it; it cannot pull). Without it the model above
is wrong for a pushed ball (f != 0 along n): a ball pushed at a few mm/s was held at rest, its
estimate left ~2 cm behind the ball by the camera's small gain, and a robot keeping the ball
at R_f backed away from it. So (`_predict_held`): the ball rolls freely as above; if that puts it
behind the face (gap < 0: the face caught it during dt), it is placed on the face (noise
FACE_SIGMA_M); and while it is at the face within TOUCH_SIGMAS of its uncertainty, its velocity
along n is at least that of the face, v_c . n (v_c: the chassis point at the ball's centre,
from the robot's pose and velocity, noise CONTACT_SIGMA_M_S). A ball faster than the face, or
clearly ahead of it, rolls on by itself on its friction. Across n the ball keeps
its own model: the flippers are a guard, not a grip (section 4.3.3). Near the face what counts
is where the ball is relative to the robot's estimated pose (the robot keeps it at R_f), and
the localisation error is not white: it wanders with a correlation time of about
LOCALISATION_CORRELATION_S. Taken as white measurement noise, as for a distant ball, it would
be averaged out of the ball's position but stay in the robot's, and the robot-ball distance
would be off by the whole localisation error (3 cm measured). So at the face the pose's
position error moves the ball's apparent position as a first-order Gauss-Markov process
(process noise, not measurement noise): the estimate follows the detections within a few
frames and the distance the robot computes carries the camera's noise only. A ball at the face
moves with the robot: one detection beyond the kick gate (an outlier: 5 sigma, 7 cm off, was
seen once in 250 frames) is held back until the next detection confirms that the ball left
(then both are folded in as above) or contradicts it (then it is dropped); a kick search on
the outlier alone made a held ball leave at 2 m/s.

Inputs, per camera frame (40 ms): zero or one detection in the ROBOT frame (m), noise
sigma = sigma0 + per_m * distance (NoiseConfig.camera); the robot's pose (x, y, theta) and its
standard deviations at the frame's stamp, which map the detection to the world frame and add to
its covariance (`to_world`); the frame's time t (s); optionally the robot's velocity (vx, vy
in m/s world, omega in rad/s), which with the robot's geometry (RobotConfig: R_f, flipper gap)
enables the held-ball model.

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

from mermaid_lite.config import BallConfig, NoiseConfig, RobotConfig
from mermaid_lite.estimation import innovation, kalman_update
from primitives.kinematics import B

Array = NDArray[np.float64]

GRAVITY_M_S2 = 9.81  # g of (4.2)
BALL_ACCEL_SIGMA = 0.05  # m/s^2: accelerations the model misses (floor, spin, C_rr error)
KICK_GATE = 13.8  # chi-square, 2 dof, 99.9 %: beyond it the ball was kicked or bounced
KICK_SIGMA_M_S = 3.0  # velocity change a kick or bounce may bring
KICK_WINDOW = 4  # detections searched for the kick's onset
LOST_AFTER_S = 1.0  # without detections for longer, the ball is reported lost (None)
# Held ball: detected within R_f + HOLD_MARGIN_SIGMAS detection sigmas of the robot centre,
# between the flippers. 3 sigma (3.9 cm at R_f) keeps a held ball classified as held in all
# but ~0.1 % of the frames; a free ball that close touches the robot within a frame or two.
HOLD_MARGIN_SIGMAS = 3.0
CONTACT_SIGMA_M_S = 0.02  # m/s: odometry's velocity error (~7 mm/s) plus the contact's play
FACE_SIGMA_M = 0.003  # m: where the ball's centre sits against the face (compliance, geometry)
LOCALISATION_CORRELATION_S = 0.25  # s: the pose error's correlation time (0.44 after 0.2 s)
TOUCH_SIGMAS = 2.0  # a ball estimated within this many sigma ahead of the face touches it
MAX_DROPPED = 2  # detections beyond the gate dropped in a row as outliers (`update`)
INIT_FRAMES = 8  # a new ball's velocity is decided within this many detections (0.32 s)
INIT_GATE = 13.8  # chi-square, 2 dof, 99.9 %: a new ball's fitted velocity is real motion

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


def fit_track(detections: list[tuple[float, Array, Array, Array]], deceleration: float
              ) -> tuple[Array, Array]:
    """[p, v] at the last detection's time and its covariance, fitted to (t, z, R, S) detections
    by generalised least squares with a constant velocity.

    R: the detection's own noise (the camera's); S: the localisation's share (its position and
    heading errors, `to_world`), which is not white: between detections i and j it is correlated by
    exp(-|t_i - t_j| / LOCALISATION_CORRELATION_S) (module docstring), so a pose error common
    to the window moves the fitted position but not the velocity. One detection: the position,
    v unknown (covariance KICK_SIGMA_M_S²). The fitted v is the mean over the window: the
    friction's loss since the window's mean time (C_rr g times it, along v) is taken off, which
    the EKF would otherwise have to unlearn.
    """
    n = len(detections)
    t_last = detections[-1][0]
    times = np.array([d[0] for d in detections])
    H = np.vstack([np.hstack([np.eye(2), (t - t_last) * np.eye(2)]) for t in times])
    z = np.concatenate([d[1] for d in detections])
    C = np.zeros((2 * n, 2 * n))
    roots = [np.linalg.cholesky(d[3] + 1e-12 * np.eye(2)) for d in detections]
    for i in range(n):
        C[2 * i:2 * i + 2, 2 * i:2 * i + 2] += detections[i][2]
        for j in range(n):  # blocks rho_ij L_i L_j^T: positive semi-definite as a whole
            rho = math.exp(-abs(times[i] - times[j]) / LOCALISATION_CORRELATION_S)
            C[2 * i:2 * i + 2, 2 * j:2 * j + 2] += rho * roots[i] @ roots[j].T
    W = np.linalg.inv(C)
    info = H.T @ W @ H
    if n < 2:
        info[2:4, 2:4] += np.eye(2) / KICK_SIGMA_M_S**2  # one position: v is anything
    P = np.linalg.inv(info)
    P = 0.5 * (P + P.T)
    x = P @ (H.T @ W @ z)
    speed = math.hypot(x[2], x[3])
    lag = deceleration * (t_last - float(np.mean(times)))
    if speed > lag > 0.0:
        x[2:4] *= (speed - lag) / speed
    return x, P


@dataclass(frozen=True)
class Contact:
    """The robot's front face next to the ball at a frame's time (world frame).

    position: the robot's centre (m); normal n: its x axis (unit vector), the face's normal;
    reach: R_f (m), where the ball's centre is when it touches the face; v_c: the velocity (m/s)
    of the chassis point at the ball's centre, v_r + omega J2 (p_b - p_r); pose_sigma_m: the
    localisation's position standard deviation (m, RMS of x and y).
    """

    position: Array
    normal: Array
    reach: float
    v_c: Array
    pose_sigma_m: float

    @staticmethod
    def of(detection_robot: Array, robot_pose: Array, robot_pose_sigma: Array,
           robot_velocity: Array, robot: RobotConfig, sigma_m: float) -> Contact | None:
        """The face, if the detection lies in the flipper channel within reach of it."""
        d = detection_robot
        R_f = robot.ball_holding_distance_m
        if not (d[0] > 0.0 and abs(d[1]) <= 0.5 * robot.flipper_gap_m
                and math.hypot(d[0], d[1]) <= R_f + HOLD_MARGIN_SIGMAS * sigma_m):
            return None
        Bt = B(robot_pose[2])
        offset = Bt @ d  # robot centre to ball, world frame
        omega = float(robot_velocity[2])
        v_c = np.asarray(robot_velocity[:2], dtype=np.float64) + omega * np.array(
            [-offset[1], offset[0]])
        pose_sigma = math.sqrt(0.5 * (robot_pose_sigma[0] ** 2 + robot_pose_sigma[1] ** 2))
        return Contact(robot_pose[0:2].copy(), Bt[:, 0].copy(), R_f, v_c, pose_sigma)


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
    contact: Contact | None = None  # the ball was held at this frame


class BallEstimator:
    """EKF on [x, y, v_x, v_y] (world frame): rolling friction of 4.1, kick-onset search."""

    def __init__(self, ball: BallConfig, noise: NoiseConfig,
                 robot: RobotConfig | None = None) -> None:
        self._robot = robot  # its geometry enables the held-ball model
        self._deceleration = ball.rolling_resistance * GRAVITY_M_S2  # C_rr g of (4.2)
        self._sigma0 = noise.camera.ball_sigma0_m
        self._sigma_per_m = noise.camera.ball_sigma_per_m
        self._x = np.zeros(4)
        self._P = np.zeros((4, 4))
        self._t = -math.inf  # time of the state = time of the last detection
        self._frames: list[_Frame] = []  # the last KICK_WINDOW detections
        self._held = False  # the last detection was at the robot's face
        self._suspect: _Frame | None = None  # a detection off the face, not yet confirmed
        # A new ball's first detections (t, z, R), while its velocity is being decided.
        self._initial: list[tuple[float, Array, Array, Array]] | None = None
        self.kicks = 0  # detections explained as kicks or bounces
        self.outliers = 0  # detections dropped as outliers (`update`'s kick_allowed)
        self._dropped = 0  # of them in a row

    def update(self, detection_robot_frame: Array | None, robot_pose: Array,
               robot_pose_sigma: Array, t: float, robot_velocity: Array | None = None,
               kick_allowed: bool | None = None) -> None:
        """Fold in one camera frame (detection None: the ball was not seen).

        `robot_velocity` (vx, vy world, omega) with the robot's geometry enables the held-ball
        model for a detection against the front face. `kick_allowed`: whether another
        estimator of the same ball found a kick or bounce in this frame; if not, a detection
        beyond the gate is an outlier, dropped (up to MAX_DROPPED in a row: then the ball did
        move), and any other waits for the next detection to confirm it, as at the face
        (None: the gate alone decides).
        """
        if detection_robot_frame is None or t <= self._t:
            return  # nothing seen, or a frame older than the state
        d = np.asarray(detection_robot_frame, dtype=np.float64)
        pose = np.asarray(robot_pose, dtype=np.float64)
        pose_sigma = np.asarray(robot_pose_sigma, dtype=np.float64)
        sigma_m = self._sigma0 + self._sigma_per_m * math.hypot(d[0], d[1])
        contact = (None if self._robot is None or robot_velocity is None
                   else Contact.of(d, pose, pose_sigma,
                                   np.asarray(robot_velocity, dtype=np.float64), self._robot,
                                   sigma_m))
        if contact is not None:  # the pose's position error is process noise at the face
            pose_sigma = np.array([0.0, 0.0, pose_sigma[2]])
        z, R = to_world(d, pose, pose_sigma, sigma_m)
        # Track initiation keeps the pose's error apart from the camera's (it is not white).
        initial = (t, z, sigma_m**2 * np.eye(2), R - sigma_m**2 * np.eye(2))
        if t - self._t > LOST_AFTER_S:  # a new ball: track initiation (module docstring)
            self._initial = [initial]
            self._frames = []
            self._held, self._suspect, self._dropped = False, None, 0
            self._initiate()
            return
        if self._initial is not None:
            self._initial.append(initial)
            self._initiate()
            return
        latest = _Frame(t, z, R, prior_t=self._t, prior_x=self._x, prior_P=self._P,
                        contact=contact)
        if self._outside_gate(latest):
            if self._suspect is not None:  # confirmed: the ball did leave the face, or move
                self._fold(self._suspect)
                latest = replace(latest, prior_t=self._t, prior_x=self._x, prior_P=self._P)
            elif kick_allowed is False and self._dropped < MAX_DROPPED:
                self._dropped += 1
                self.outliers += 1
                return
            elif self._held or kick_allowed is not None:
                self._suspect = latest  # at the face, or a kick: wait for the next detection
                return
        self._suspect = None  # folded in, or an outlier the next detection contradicted
        self._dropped = 0
        self._fold(latest)
        self._held = contact is not None

    def _initiate(self) -> None:
        """Track initiation: the fit of the first detections; moving once significant."""
        assert self._initial is not None
        t = self._initial[-1][0]
        x, P = fit_track(self._initial, self._deceleration)
        v, P_v = x[2:4], P[2:4, 2:4]
        moving = (len(self._initial) >= 2
                  and float(v @ np.linalg.solve(P_v, v)) > INIT_GATE)
        self._t = t
        if moving:
            self._x, self._P = x, P
            self._initial = None
            return
        self._x = np.concatenate([x[0:2], np.zeros(2)])  # at rest, as far as can be told
        self._P = np.zeros((4, 4))
        self._P[0:2, 0:2] = P[0:2, 0:2]
        if len(self._initial) >= INIT_FRAMES:
            self._initial = None  # at rest: from now on only a kick moves it

    def _outside_gate(self, frame: _Frame) -> bool:
        """The detection is beyond KICK_GATE of the prediction: a kick, a bounce or an outlier."""
        x, P = self._predict(self._x, self._P, frame.t - self._t, kicked=False,
                             contact=frame.contact)
        return innovation(x, P, H_POSITION, frame.z, frame.R).nis > KICK_GATE

    def _fold(self, frame: _Frame) -> None:
        """Filter one detection in: a kick search beyond the gate, a Kalman update within."""
        if self._outside_gate(frame):
            self._search_kick(frame)
        else:
            self._x, self._P, frames = self._refilter([frame], kicked=False)
            self._remember(self._frames + frames, frame.t)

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

    def _predict(self, x: Array, P: Array, dt: float, kicked: bool,
                 contact: Contact | None = None) -> tuple[Array, Array]:
        """Roll x forward dt; `kicked`: an unknown velocity change at the start of dt;
        `contact`: the ball is held at the end of dt (`_predict_held`)."""
        x_next, F = roll(x, dt, self._deceleration)
        Q = constant_velocity(dt, BALL_ACCEL_SIGMA)[1]
        if contact is not None:
            x_next, F, Q = _predict_held(x_next, F, Q, P, dt, contact)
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
            x_pred, P_pred = self._predict(x, P, f.t - t, kicked=kicked and not out,
                                           contact=f.contact)
            update = kalman_update(x_pred, P_pred, H_POSITION, f.z, f.R)
            out.append(replace(f, prior_t=t, prior_x=x, prior_P=P,
                               log_likelihood=update.log_likelihood))
            t, x, P = f.t, update.x, update.P
        return x, P, out

    def _remember(self, frames: list[_Frame], t: float) -> None:
        self._frames = frames[-KICK_WINDOW:]
        self._t = t


def _predict_held(rolled: Array, F: Array, Q: Array, P: Array, dt: float, contact: Contact
                  ) -> tuple[Array, Array, Array]:
    """The free roll (`roll`: state, Jacobian, process noise) with the front face's constraint.

    The pose's position error adds to the position's process noise (module docstring). gap =
    (p - p_r) . n - R_f of the rolled ball, with sigma s along n. gap < 0: the face caught the
    ball during dt: its position along n is the face's (it no longer depends on the prior;
    noise FACE_SIGMA_M). gap < TOUCH_SIGMAS s: it is at the face as far as can be told, and
    unless it rolls faster along n than the face moves it moves with it, v . n = v_c . n (noise
    CONTACT_SIGMA_M_S; a ball kept rolling freely while the estimate sat a few mm ahead of the
    face fell behind a pushed ball's speed). M = n n^T projects on what the face sets.
    """
    # The localisation error's share of the apparent position over dt (Gauss-Markov).
    wander = contact.pose_sigma_m**2 * -math.expm1(-2.0 * dt / LOCALISATION_CORRELATION_S)
    Q = Q.copy()
    Q[0:2, 0:2] += wander * np.eye(2)
    n = contact.normal
    gap = float((rolled[0:2] - contact.position) @ n) - contact.reach
    P_rolled = F @ P @ F.T + Q
    spread = math.sqrt(max(float(n @ P_rolled[0:2, 0:2] @ n), 0.0))
    caught = gap < 0.0
    pushed = (gap < TOUCH_SIGMAS * spread
              and float((contact.v_c - rolled[2:4]) @ n) >= 0.0)
    if not (caught or pushed):
        return rolled, F, Q
    M = np.outer(n, n)
    free = np.eye(2) - M
    x_new = rolled.copy()
    keep = np.eye(4)  # the rows the face leaves to the free roll
    if caught:
        x_new[0:2] -= gap * n
        keep[0:2, 0:2] = free
    if pushed:
        x_new[2:4] = free @ rolled[2:4] + M @ contact.v_c
        keep[2:4, 2:4] = free
    F_held = keep @ F
    Q_held = keep @ Q @ keep.T
    if caught:
        Q_held[0:2, 0:2] += FACE_SIGMA_M**2 * M
    if pushed:
        Q_held[2:4, 2:4] += CONTACT_SIGMA_M_S**2 * M
    return x_new, F_held, Q_held
