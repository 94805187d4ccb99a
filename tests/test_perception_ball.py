"""BallEstimator against synthetic rolling balls seen from a moving, rotating robot."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import pytest

from mermaid_lite.config import BallConfig, NoiseConfig, RobotConfig
from perception.ball import INIT_FRAMES, BallEstimator, fit_track, roll, to_world
from primitives.kinematics import B

BALL = BallConfig()
NOISE = NoiseConfig()
DECELERATION = BALL.rolling_resistance * 9.81  # 0.147 m/s^2
FRAME_S = 0.04
OUTPUT_S = 0.01
POSE_SIGMA = np.array([0.007, 0.007, 0.004])  # what localisation reports (tests/test_localisation)

Event = tuple[float, Callable[[np.ndarray], np.ndarray]]  # (time, new velocity from old)


def ball_truth(t: float, p0: tuple[float, float], v0: tuple[float, float],
               events: Sequence[Event]) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form rolling ball of (4.1)-(4.2): position and velocity at t."""
    p, v, t0 = np.array(p0, float), np.array(v0, float), 0.0
    for te, change in [*events, (math.inf, lambda v: v)]:
        end = min(t, te)
        speed = float(np.hypot(*v))
        if speed > 0.0:
            tau = min(end - t0, speed / DECELERATION)
            p = p + v * tau - 0.5 * DECELERATION * tau**2 * v / speed
            v = v * (1.0 - DECELERATION * tau / speed)
        if t < te:
            return p, v
        v, t0 = change(v), te
    raise AssertionError("unreachable")


def robot_truth(t: float) -> np.ndarray:
    """The observing robot circles slowly and spins at 1 rad/s."""
    return np.array([0.5 * math.cos(0.3 * t), 0.5 * math.sin(0.3 * t), t + 3.0])


def run(seed: int, p0: tuple[float, float], v0: tuple[float, float], duration_s: float,
        events: Sequence[Event] = (), detect: Callable[[float], bool] | None = None,
        query: bool = True) -> tuple[np.ndarray, BallEstimator, list, list]:
    """Frames every 40 ms, estimates every 10 ms (`query` False: only at the end).

    Returns rows (t, true p, v, estimated p, v), the estimator, the states, detection times.
    """
    steps = round(duration_s / OUTPUT_S)
    rng = np.random.default_rng(seed)
    est = BallEstimator(BALL, NOISE)
    pose_error = np.zeros(3)
    rows, states, seen_at = [], [], []
    keep = math.exp(-FRAME_S / 0.5)  # localisation errors are correlated over ~0.5 s
    for i in range(steps + 1):
        t = i * OUTPUT_S
        p, v = ball_truth(t, p0, v0, events)
        if i % round(FRAME_S / OUTPUT_S) == 0:
            pose_error = keep * pose_error + math.sqrt(1 - keep**2) * rng.normal(0, POSE_SIGMA)
            robot = robot_truth(t)
            d = B(robot[2]).T @ (p - robot[:2])
            distance = float(np.hypot(*d))
            seen = distance < NOISE.camera.range_m and rng.random() < 0.95
            if detect is not None:
                seen = seen and detect(t)
            sigma = NOISE.camera.ball_sigma0_m + NOISE.camera.ball_sigma_per_m * distance
            detection = d + rng.normal(0.0, sigma, 2) if seen else None
            est.update(detection, robot + pose_error, POSE_SIGMA, t)
            if seen:
                seen_at.append(t)
        state = est.estimate(t) if query or i == steps else None
        states.append(state)
        estimate = np.full(4, np.nan) if state is None else np.r_[state.position, state.velocity]
        rows.append(np.r_[t, p, v, estimate])
    return np.array(rows), est, states, seen_at


def errors(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity error norms per row."""
    return (np.hypot(*(rows[:, 5:7] - rows[:, 1:3]).T), np.hypot(*(rows[:, 7:9] - rows[:, 3:5]).T))


def rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


def test_roll_stops_where_friction_says_and_jacobian_matches() -> None:
    x = np.array([1.0, 2.0, 0.6, -0.8])  # 1 m/s: stops after 6.8 s and 3.4 m
    stopped, F = roll(x, 10.0, DECELERATION)
    np.testing.assert_allclose(stopped[0:2], x[0:2] + x[2:4] * 1.0**2 / (2 * DECELERATION))
    np.testing.assert_array_equal(stopped[2:4], 0.0)
    np.testing.assert_array_equal(F[2:4, 2:4], 0.0)  # at rest, the velocity stays zero
    moving, F = roll(x, 0.04, DECELERATION)
    np.testing.assert_allclose(np.hypot(*moving[2:4]), 1.0 - DECELERATION * 0.04)
    h = 1e-6
    numeric = np.column_stack([(roll(x + h * e, 0.04, DECELERATION)[0]
                                - roll(x - h * e, 0.04, DECELERATION)[0]) / (2 * h)
                               for e in np.eye(4)])
    np.testing.assert_allclose(F, numeric, atol=1e-7)


def test_pose_uncertainty_adds_to_the_measurement_noise() -> None:
    z, R = to_world(np.array([2.0, 0.0]), np.array([1.0, 1.0, math.pi / 2]),
                    np.array([0.03, 0.04, 0.1]), 0.05)
    np.testing.assert_allclose(z, [1.0, 3.0], atol=1e-12)  # 2 m ahead of a robot facing +y
    # Heading error moves the ball across the line of sight: along world x here.
    np.testing.assert_allclose(R, np.diag([0.05**2 + 0.03**2 + (2 * 0.1) ** 2,
                                           0.05**2 + 0.04**2]), atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rolling_ball_velocity_and_deceleration(seed: int) -> None:
    rows, _, states, _ = run(seed, (0.5, -1.5), (1.0, 0.9), 4.0)
    converged = rows[:, 0] > 1.0
    position_error, velocity_error = errors(rows[converged])
    assert rms(velocity_error) < 0.04  # the thesis' sigma_v (section 7.4)
    assert rms(position_error) < 0.03  # the raw detections: 2 to 5 cm
    v = rows[converged, 3:5]
    along = v / np.hypot(*v.T)[:, None]
    a = np.array([s.acceleration for s, c in zip(states, converged) if c])
    assert np.mean(np.sum(a * along, axis=1)) == pytest.approx(-DECELERATION, abs=0.003)
    assert np.max(np.abs(along[:, 0] * a[:, 1] - along[:, 1] * a[:, 0])) < 0.02  # no sideways


def test_ball_comes_to_rest_and_stays() -> None:
    rows, _, states, _ = run(3, (1.0, 0.5), (0.3, -0.3), 6.0)  # stops after 2.9 s
    rest = rows[:, 0] > 4.0
    position_error, _ = errors(rows[rest])
    assert np.all(rows[rest, 3:5] == 0.0)
    assert np.max(np.hypot(*rows[rest, 7:9].T)) < 0.01
    assert np.max(position_error) < 0.03
    assert all(np.all(np.abs(s.acceleration) < 0.01) for s, r in zip(states, rest) if r)


def test_ball_at_rest_seen_from_a_spinning_robot_does_not_move() -> None:
    rows, est, states, _ = run(4, (1.5, 1.0), (0.0, 0.0), 5.0)
    later = rows[:, 0] > 0.5
    position_error, velocity_error = errors(rows[later])
    assert np.max(velocity_error) < 0.01
    assert est.kicks == 0
    assert position_error[-1] < 0.02
    assert states[-1] is not None and states[-1].sigma < 0.01


def test_fit_track_recovers_a_constant_velocity_exactly() -> None:
    """Noise-free detections on a straight roll without friction: the fit is the truth, at
    the last detection's time, whatever the (correlated) pose share of the noise."""
    p0, v = np.array([1.0, -2.0]), np.array([0.8, 0.3])
    R, S = 0.02**2 * np.eye(2), np.diag([0.01**2, 0.03**2])
    detections = [(t, p0 + v * t, R, S) for t in np.arange(5) * FRAME_S]
    x, P = fit_track(detections, deceleration=0.0)
    np.testing.assert_allclose(x, [*(p0 + v * 4 * FRAME_S), *v], atol=1e-9)
    assert np.all(np.linalg.eigvalsh(P) > 0.0)
    one, P1 = fit_track(detections[:1], deceleration=0.0)
    np.testing.assert_allclose(one[0:2], p0, atol=1e-12)  # one detection: v unknown
    assert P1[2, 2] > 100 * P[2, 2]


@pytest.mark.parametrize("seed", range(6))
def test_newly_seen_rolling_ball_is_found_moving_within_a_few_frames(seed: int) -> None:
    """Track initiation: a ball rolling at 1 m/s, 1.5 m away when first seen, has its velocity
    within 0.25 m/s after 6 detections (a ball started at rest and found by the kick search
    needed 9)."""
    rows, _, _, seen_at = run(seed, (1.5, 0.0), (0.0, 1.0), 1.0)
    sixth = seen_at[5]
    row = rows[np.searchsorted(rows[:, 0], sixth)]
    assert np.hypot(*(row[7:9] - row[3:5])) < 0.25


def test_newly_seen_ball_at_rest_reports_exactly_zero_velocity() -> None:
    """Until its velocity is significant a new ball is at rest: while it is being decided
    (the first INIT_FRAMES detections) its velocity is exactly zero, and it stays at rest."""
    rows, est, _, seen_at = run(5, (1.5, 1.0), (0.0, 0.0), 2.0)
    assert len(seen_at) > INIT_FRAMES
    deciding = ~np.isnan(rows[:, 7]) & (rows[:, 0] < seen_at[INIT_FRAMES - 1])
    assert np.count_nonzero(deciding) > 10 and np.all(rows[deciding, 7:9] == 0.0)
    assert np.max(np.abs(rows[~np.isnan(rows[:, 7]), 7:9])) < 0.005 and est.kicks == 0


def _event_errors(kind: str, frames_after: list[int], runs: int = 12) -> np.ndarray:
    """Velocity error at the n-th frame after a bounce (or a kick from rest), per run."""
    out = []
    for seed in range(runs):
        rng = np.random.default_rng(100 + seed)
        t_event = 1.0 + rng.uniform(0.0, FRAME_S)
        heading = rng.uniform(0.0, 2.0 * math.pi)
        direction = np.array([math.cos(heading), math.sin(heading)])
        if kind == "bounce":  # off a wall normal to x: vx reverses, 30 % lost
            v0 = 1.5 * direction
            p0 = tuple(np.array([0.5, 0.5]) - v0)
            events: list[Event] = [(t_event, lambda v: np.array([-0.7 * v[0], 0.8 * v[1]]))]
        else:
            v0, p0 = np.zeros(2), tuple(rng.uniform(-2.0, 2.0, 2))
            kick = rng.uniform(0.5, 3.0) * direction
            events = [(t_event, lambda v, kick=kick: kick)]
        rows, _, _, _ = run(seed, p0, tuple(v0), 1.6, events)
        _, velocity_error = errors(rows)
        first = math.ceil(t_event / FRAME_S) * FRAME_S
        out.append([velocity_error[round((first + (n - 1) * FRAME_S) / OUTPUT_S)]
                    for n in frames_after])
    return np.array(out)


def test_bounce_is_followed_within_a_few_frames() -> None:
    e = _event_errors("bounce", [3, 5, 8])  # |delta v| ~ 1.3 to 2.6 m/s
    median = np.median(e, axis=0)
    assert median[0] < 0.5
    assert median[1] < 0.3
    assert np.percentile(e[:, 2], 90) < 0.25


def test_kick_from_rest_is_followed_within_a_few_frames() -> None:
    e = _event_errors("kick", [3, 5, 12])  # 0.5 to 3 m/s from rest
    median = np.median(e, axis=0)
    assert median[0] < 0.8
    assert median[1] < 0.4
    assert np.percentile(e[:, 2], 90) < 0.25


def test_missed_frames_and_output_between_frames() -> None:
    gap = (2.0, 2.5)  # on top of the 5 % misses
    rows, _, states, _ = run(5, (-1.0, 0.0), (0.8, 0.4), 4.0,
                          detect=lambda t: not gap[0] <= t < gap[1])
    position_error, velocity_error = errors(rows[rows[:, 0] > 1.0])
    assert rms(position_error) < 0.03
    assert rms(velocity_error) < 0.05
    during = [s for s, t in zip(states, rows[:, 0]) if gap[0] + 0.1 < t < gap[1]]
    assert all(s is not None and s.age_s > 0.05 for s in during)
    assert np.all(np.diff([s.age_s for s in during]) > 0)  # predicted, not held


def test_estimate_is_pure() -> None:
    """Asking for estimates between frames changes nothing that follows."""
    queried = run(6, (0.0, 1.0), (0.5, -0.5), 2.0)[2][-1]
    not_queried = run(6, (0.0, 1.0), (0.5, -0.5), 2.0, query=False)[2][-1]
    assert queried is not None and not_queried is not None
    np.testing.assert_array_equal(queried.position, not_queried.position)
    np.testing.assert_array_equal(queried.velocity, not_queried.velocity)


def test_lost_ball_is_reported_none_and_found_again() -> None:
    hidden = (1.0, 2.5)
    rows, _, states, seen_at = run(7, (1.0, 1.0), (0.4, 0.0), 3.0,
                                   detect=lambda t: not hidden[0] <= t < hidden[1])
    times = rows[:, 0]
    last_seen = max(t for t in seen_at if t < hidden[0])
    found = min(t for t in seen_at if t >= hidden[1])
    for t, s in zip(times, states):
        if last_seen <= t <= last_seen + 1.0:
            assert s is not None and s.age_s == pytest.approx(t - last_seen)
        elif last_seen + 1.0 + 1e-9 < t < found:
            assert s is None
        elif t >= found:
            assert s is not None
    position_error, velocity_error = errors(rows[times > found + 0.4])
    assert np.max(position_error) < 0.06
    assert rms(velocity_error) < 0.15


# ---------------------------------------------------------------------------------------------
# A ball at the robot's front face (dribbling): the held-ball model


ROBOT = RobotConfig()
R_F = ROBOT.ball_holding_distance_m


def robot_pushing(t: float, accel: float = 0.4, brake_at: float = math.inf,
                  brake: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Robot pose and world velocity: from rest along a heading of 0.3 rad, accelerating at
    `accel` (m/s²), then from `brake_at` decelerating at `brake` (m/s²) to rest."""
    heading = np.array([math.cos(0.3), math.sin(0.3)])
    if t <= brake_at:
        s, v = 0.5 * accel * t * t, accel * t
    else:
        v0, tb = accel * brake_at, t - brake_at
        tb = min(tb, v0 / brake)
        s, v = 0.5 * accel * brake_at**2 + v0 * tb - 0.5 * brake * tb * tb, v0 - brake * tb
    p = np.array([-1.0, 0.5]) + s * heading
    return np.array([*p, 0.3]), np.array([*(v * heading), 0.0])


def held_run(seed: int, duration_s: float, robot_config: RobotConfig | None = ROBOT,
             ball_at: Callable[[float, np.ndarray], np.ndarray] | None = None,
             outliers: Sequence[float] = (), **motion: float
             ) -> tuple[np.ndarray, BallEstimator]:
    """A robot pushing the ball at its face (or `ball_at(t, pose)`), seen by its camera.

    Localisation errors are correlated over ~0.25 s, as measured in the pipeline, and the
    estimator is given the ERRONEOUS pose, as perception is. Rows: t, true ball (p, v), the
    estimate (p, v), the estimated robot-ball distance, the true one.
    """
    rng = np.random.default_rng(seed)
    est = BallEstimator(BALL, NOISE, robot_config)
    keep, pose_error, rows = math.exp(-FRAME_S / 0.25), np.zeros(3), []
    for i in range(round(duration_s / OUTPUT_S) + 1):
        t = i * OUTPUT_S
        pose, velocity = robot_pushing(t, **motion)
        ball = (pose[:2] + R_F * np.array([math.cos(pose[2]), math.sin(pose[2])])
                if ball_at is None else ball_at(t, pose))
        ball_v = (velocity[:2] if ball_at is None
                  else (ball_at(t + 1e-4, robot_pushing(t + 1e-4, **motion)[0]) - ball) / 1e-4)
        if i % round(FRAME_S / OUTPUT_S) == 0:
            pose_error = keep * pose_error + math.sqrt(1 - keep**2) * rng.normal(0, POSE_SIGMA)
            d = B(pose[2]).T @ (ball - pose[:2])
            sigma = NOISE.camera.ball_sigma0_m + NOISE.camera.ball_sigma_per_m * np.hypot(*d)
            detection = d + rng.normal(0.0, sigma, 2)
            if any(abs(t - o) < 1e-9 for o in outliers):
                detection = detection + np.array([0.07, 0.0])  # 5 sigma off, once
            est.update(detection, pose + pose_error, POSE_SIGMA, t, velocity)
        state = est.estimate(t)
        assert state is not None
        believed = pose[:2] + pose_error[:2]  # where the robot thinks it is
        rows.append(np.r_[t, ball, ball_v, state.position, state.velocity,
                          np.hypot(*(state.position - believed)), np.hypot(*(ball - pose[:2]))])
    return np.array(rows), est


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pushed_ball_is_followed_without_lag(seed: int) -> None:
    """A ball pushed from rest at 0.4 m/s²: without the face the model holds it at rest and the
    estimate falls centimetres behind (the dribbler then backed away from it); with it the
    distance the robot computes carries the camera's noise only."""
    rows, est = held_run(seed, 4.0)
    plain, _ = held_run(seed, 4.0, robot_config=None)
    later = rows[:, 0] > 0.5
    distance_error = rows[later, 9] - rows[later, 10]
    _, velocity_error = errors(rows[later])
    assert abs(float(np.mean(distance_error))) < 0.003
    assert rms(distance_error) < 0.006
    assert rms(velocity_error) < 0.03
    assert est.kicks == 0
    plain_error = plain[later, 9] - plain[later, 10]
    assert rms(plain_error) > 2.0 * rms(distance_error)  # what the face changes


def test_ball_rolling_ahead_of_a_braking_robot_is_let_go() -> None:
    """The face cannot pull: a robot braking at 1 m/s² leaves the ball to roll on at C_rr g."""
    def ball_at(t: float, pose: np.ndarray) -> np.ndarray:
        heading = np.array([math.cos(0.3), math.sin(0.3)])
        p0 = robot_pushing(0.0)[0][:2] + R_F * heading
        if t <= 1.0:
            return p0 + 0.2 * t * t * heading
        v0, tb = 0.4, min(t - 1.0, 0.4 / DECELERATION)
        return p0 + (0.2 + v0 * tb - 0.5 * DECELERATION * tb * tb) * heading

    rows, est = held_run(3, 3.0, ball_at=ball_at, brake_at=1.0, brake=1.0)
    after = rows[:, 0] > 1.6  # the ball well ahead of the face
    _, velocity_error = errors(rows[after])
    position_error, _ = errors(rows[after])
    assert rms(velocity_error) < 0.04
    assert np.max(position_error) < 0.03
    assert np.min(rows[after, 10]) > R_F + 0.05  # it did get away from the face


def test_one_outlier_at_the_face_is_not_a_kick() -> None:
    """One detection 7 cm off a held ball (seen once in 250 frames in the pipeline) is dropped:
    explained as a kick it had sent the estimate away at 2 m/s."""
    rows, est = held_run(4, 3.0, outliers=(2.0,))
    assert est.kicks == 0
    _, velocity_error = errors(rows[rows[:, 0] > 0.5])
    assert np.max(velocity_error) < 0.1
