"""Simulated sensors: pure functions of the true state, the noise parameters and a Generator.

- encoders: wheel joint angles (rad, unwrapped) -> angles quantised to 2 pi / counts_per_rev;
- gyro: yaw rate (rad/s) -> yaw rate + N(0, sigma) + bias;
- fix: pose (x, y, theta), world frame -> pose + N(0, sigma_xy) on x and y, N(0, sigma_theta)
  on theta, theta wrapped to (-pi, pi];
- camera: robot pose, ball and obstacle positions (world frame) -> what lies within range_m of
  the robot centre, each kept with detect_probability, with position noise
  sigma = sigma0 + per_m * distance on each axis, in the robot frame.

Each call draws its random numbers from the Generator it is given and nothing else, so the
caller decides the streams (one per robot per sensor). The camera draws the same numbers
whatever is visible, so one frame's visibility does not shift the next frame's noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mermaid_lite.config import CameraNoise, EncoderNoise, FixNoise, GyroNoise
from primitives.kinematics import B, wrap_angle

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Detections:
    """One camera frame, robot frame (m): at most one ball, and obstacles with their radii."""

    ball: np.ndarray  # shape (0, 2) or (1, 2)
    obstacles: np.ndarray  # shape (k, 2)
    obstacle_radii: np.ndarray  # shape (k,)


def to_robot_frame(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """World points (n, 2) as seen from a robot at pose (x, y, theta): B(theta)^T (p - p_r)."""
    d = np.asarray(points, dtype=np.float64).reshape(-1, 2) - pose[:2]
    return d @ B(pose[2])  # each row d^T B = (B^T d)^T


def encoders(angles_rad: np.ndarray, noise: EncoderNoise) -> np.ndarray:
    """Angles as a counting encoder reports them: whole counts, rounded towards -inf."""
    resolution = TWO_PI / noise.counts_per_rev
    return np.floor(np.asarray(angles_rad, dtype=np.float64) / resolution) * resolution


def gyro(yaw_rate_rad_s: float, noise: GyroNoise, rng: np.random.Generator) -> float:
    return yaw_rate_rad_s + noise.sigma_rad_s * float(rng.standard_normal()) + noise.bias_rad_s


def fix(pose: np.ndarray, noise: FixNoise, rng: np.random.Generator) -> np.ndarray:
    """A self-localisation fix: the pose with Gaussian noise, theta wrapped."""
    e = rng.standard_normal(3)
    x = pose[0] + noise.sigma_xy_m * e[0]
    y = pose[1] + noise.sigma_xy_m * e[1]
    return np.array([x, y, wrap_angle(pose[2] + noise.sigma_theta_rad * e[2])])


def camera(
    pose: np.ndarray,
    ball: np.ndarray | None,
    obstacles: np.ndarray,
    obstacle_radii: np.ndarray,
    noise: CameraNoise,
    rng: np.random.Generator,
) -> Detections:
    """What the omnidirectional camera of a robot at `pose` sees (inputs world frame)."""
    balls = np.empty((0, 2)) if ball is None else np.asarray(ball, dtype=np.float64).reshape(1, 2)
    ball_seen = _detect(pose, balls, noise.ball_sigma0_m, noise.ball_sigma_per_m, noise, rng)
    obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 2)
    obstacle_seen = _detect(pose, obstacles, noise.obstacle_sigma0_m,
                            noise.obstacle_sigma_per_m, noise, rng)
    local_ball = to_robot_frame(pose, balls)
    local_obstacles = to_robot_frame(pose, obstacles)
    return Detections(
        ball=_noisy(local_ball, ball_seen),
        obstacles=_noisy(local_obstacles, obstacle_seen),
        obstacle_radii=np.asarray(obstacle_radii, dtype=np.float64)[obstacle_seen.mask],
    )


@dataclass(frozen=True)
class _Seen:
    mask: np.ndarray  # (n,) bool: within range and detected
    error: np.ndarray  # (n, 2): position noise, robot frame


def _detect(
    pose: np.ndarray,
    points: np.ndarray,
    sigma0_m: float,
    sigma_per_m: float,
    noise: CameraNoise,
    rng: np.random.Generator,
) -> _Seen:
    """Which points are detected and with what error; draws 3 numbers per point."""
    distance = np.hypot(points[:, 0] - pose[0], points[:, 1] - pose[1])
    detected = rng.random(len(points)) < noise.detect_probability
    sigma = sigma0_m + sigma_per_m * distance
    error = sigma[:, None] * rng.standard_normal((len(points), 2))
    return _Seen(mask=(distance <= noise.range_m) & detected, error=error)


def _noisy(local: np.ndarray, seen: _Seen) -> np.ndarray:
    return (local + seen.error)[seen.mask]
