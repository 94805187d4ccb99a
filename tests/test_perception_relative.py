"""The ball relative to the robot (perception/relative.py): no localisation error in it."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from mermaid_lite.config import BallConfig, NoiseConfig, RobotConfig
from perception.ball import MAX_DROPPED, BallEstimator
from perception.relative import OdometryFrame, RelativeBall
from primitives.kinematics import B

BALL, NOISE, ROBOT = BallConfig(), NoiseConfig(), RobotConfig()
FRAME_S = 0.04
POSE_SIGMA = np.array([0.01, 0.01, 0.004])  # the localisation's error, as in the pipeline
CORRELATION_S = 0.25  # its correlation time
ODOMETRY_SIGMA_M_S = 0.007  # the velocity's error

Motion = Callable[[float], tuple[np.ndarray, np.ndarray]]  # t -> true pose, world velocity


def offsets(seed: int, motion: Motion, ball: np.ndarray, duration_s: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A ball at rest seen by a moving robot whose localisation errs (Gauss-Markov).

    Returns, per frame in the robot's frame: the true offset, the offset from the world-frame
    estimate minus the believed position, and `RelativeBall`'s offset."""
    rng = np.random.default_rng(seed)
    world = BallEstimator(BALL, NOISE, ROBOT)
    relative = RelativeBall(BALL, NOISE, ROBOT)
    keep = math.exp(-FRAME_S / CORRELATION_S)
    error = rng.normal(0.0, POSE_SIGMA)
    true, from_world, from_relative = [], [], []
    for i in range(round(duration_s / FRAME_S) + 1):
        t = i * FRAME_S
        pose, velocity = motion(t)
        error = keep * error + math.sqrt(1.0 - keep**2) * rng.normal(0.0, POSE_SIGMA)
        believed = pose + error
        measured_v = velocity + np.r_[rng.normal(0.0, ODOMETRY_SIGMA_M_S, 2), 0.0]
        d = B(pose[2]).T @ (ball - pose[:2])
        sigma = NOISE.camera.ball_sigma0_m + NOISE.camera.ball_sigma_per_m * float(np.hypot(*d))
        detection = d + rng.normal(0.0, sigma, 2)
        kicks = world.kicks
        world.update(detection, believed, POSE_SIGMA, t, measured_v)
        relative.update(detection, t, believed, measured_v, kicked=world.kicks > kicks)
        w, r = world.estimate(t), relative.estimate(t, believed, measured_v)
        assert w is not None and r is not None
        to_robot = B(believed[2]).T  # the robot's frame as the robot believes it
        true.append(d)
        from_world.append(to_robot @ (w.position - believed[:2]))
        from_relative.append(to_robot @ r.offset)
    return np.array(true), np.array(from_world), np.array(from_relative)


def standing(t: float) -> tuple[np.ndarray, np.ndarray]:
    """Facing the ball, turning slowly to and fro and creeping towards it."""
    omega = 0.3 * math.cos(2.0 * t)
    return (np.array([0.02 * t, 0.0, 0.15 * math.sin(2.0 * t)]),
            np.array([0.02, 0.0, omega]))


def circling(t: float) -> tuple[np.ndarray, np.ndarray]:
    """Round the ball at 0.8 m, 0.5 rad/s, spinning at 2 rad/s."""
    a = 0.5 * t
    return (np.array([0.8 * math.cos(a), 0.8 * math.sin(a), 2.0 * t]),
            np.array([-0.4 * math.sin(a), 0.4 * math.cos(a), 2.0]))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_offset_off_the_axis_carries_no_localisation_error(seed: int) -> None:
    """A ball 0.45 m ahead (where the robot checks its alignment for the flippers): the
    world-frame estimate's offset carries the localisation's centimetre; the relative one
    averages the camera's noise down, to the odometry's drift over the averaging (mm)."""
    true, world, relative = offsets(seed, standing, np.array([0.45, 0.01]), 3.0)
    settled = slice(len(true) // 3, None)
    lateral_world = np.sqrt(np.mean(np.square(world[settled, 1] - true[settled, 1])))
    lateral_relative = np.sqrt(np.mean(np.square(relative[settled, 1] - true[settled, 1])))
    assert lateral_relative < 0.6 * lateral_world
    assert lateral_relative < 0.007


def test_offset_follows_a_robot_spinning_round_the_ball() -> None:
    """The odometry frame turns with the robot: the offset stays right at 2 rad/s."""
    true, _, relative = offsets(3, circling, np.zeros(2), 4.0)
    error = np.hypot(*(relative[10:] - true[10:]).T)
    assert float(np.sqrt(np.mean(error**2))) < 0.015


def test_odometry_frame_moves_as_the_robot_does() -> None:
    """Dead reckoning from exact velocities: the displacement mapped into world axes is the
    robot's true one, whatever heading the frame started from."""
    frame = OdometryFrame()
    dt = 0.01
    for i in range(301):
        pose, velocity = circling(i * dt)
        frame.advance(i * dt, pose, velocity)
        if i == 0:
            start = frame.pose.copy()
    assert frame.pose is not None
    moved = frame.to_world_axes() @ (frame.pose[:2] - start[:2])
    true_moved = circling(3.0)[0][:2] - circling(0.0)[0][:2]
    assert np.allclose(moved, true_moved, atol=2e-3)
    assert frame.pose[2] - start[2] == pytest.approx(6.0, abs=1e-9)


def test_an_outlier_only_the_confident_estimate_sees_is_dropped() -> None:
    """A ball at rest 0.45 m ahead, one detection 6 cm off: beyond the relative estimate's gate
    (no pose error in it), within the world-frame one's. Not a kick for the world estimate, so
    it is dropped: the relative ball stays at rest where it was."""
    world, relative = BallEstimator(BALL, NOISE, ROBOT), RelativeBall(BALL, NOISE, ROBOT)
    pose, still = np.zeros(3), np.zeros(3)
    rng = np.random.default_rng(4)
    for i in range(40):
        detection = np.array([0.45, 0.0]) + rng.normal(0.0, 0.002, 2)
        if i == 30:
            detection = np.array([0.45, 0.06])
        kicks = world.kicks
        world.update(detection, pose, POSE_SIGMA * 3.0, i * FRAME_S, still)
        relative.update(detection, i * FRAME_S, pose, still, kicked=world.kicks > kicks)
    estimate = relative.estimate(39 * FRAME_S, pose, still)
    assert estimate is not None and world.kicks == 0
    assert relative.outliers == 1
    assert np.allclose(estimate.offset, [0.45, 0.0], atol=0.003)
    assert np.allclose(estimate.velocity, 0.0, atol=1e-3)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_kick_is_followed_within_a_few_frames(seed: int) -> None:
    """A ball at rest 0.6 m ahead kicked away at 1.5 m/s: the world-frame estimate finds the
    kick, the relative one waits one frame for it to be confirmed and follows."""
    rng = np.random.default_rng(seed)
    world, relative = BallEstimator(BALL, NOISE, ROBOT), RelativeBall(BALL, NOISE, ROBOT)
    pose, still = np.zeros(3), np.zeros(3)
    kick_at, frames_after = 1.0, 4
    for i in range(round(kick_at / FRAME_S) + frames_after + 1):
        t = i * FRAME_S
        ball = np.array([0.6 + 1.5 * max(t - kick_at, 0.0), 0.0])
        sigma = NOISE.camera.ball_sigma0_m + NOISE.camera.ball_sigma_per_m * float(ball[0])
        detection = ball + rng.normal(0.0, sigma, 2)
        kicks = world.kicks
        world.update(detection, pose + rng.normal(0.0, POSE_SIGMA), POSE_SIGMA, t, still)
        relative.update(detection, t, pose, still, kicked=world.kicks > kicks)
    estimate = relative.estimate(t, pose, still)
    assert estimate is not None
    assert estimate.velocity[0] == pytest.approx(1.5, abs=0.3)
    assert estimate.offset[0] == pytest.approx(float(ball[0]), abs=0.03)


def test_a_kick_the_world_estimate_missed_is_followed_after_a_few_dropped_frames() -> None:
    """Told no kick at all while the ball left at 1.5 m/s: MAX_DROPPED detections are dropped
    as outliers, then the ball evidently moved and the estimate follows it."""
    relative, pose, still = RelativeBall(BALL, NOISE, ROBOT), np.zeros(3), np.zeros(3)
    kick_at = 1.0
    frames_after = MAX_DROPPED + 3  # dropped, then held back one frame, then confirmed
    for i in range(round(kick_at / FRAME_S) + frames_after + 1):
        t = i * FRAME_S
        relative.update(np.array([0.6 + 1.5 * max(t - kick_at, 0.0), 0.0]), t, pose, still,
                        kicked=False)
    estimate = relative.estimate(t, pose, still)
    assert estimate is not None and relative.outliers == MAX_DROPPED
    assert estimate.velocity[0] == pytest.approx(1.5, abs=0.3)
