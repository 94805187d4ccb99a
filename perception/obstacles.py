"""Obstacle tracking: nearest-neighbour association, an IMM of constant-velocity filters per track.

State, per track (world frame): for each model j, x_j = [x, y, v_x, v_y] (m, m/s) with
covariance P_j and probability mu_j; the radius (m, exponentially smoothed); hits and the time it
was last seen. Tracks are tentative until CONFIRM_HITS detections and deleted DELETE_AFTER_S
after their last one.
Model: constant velocity with white acceleration noise, QUIET (0.05 m/s^2: smooth velocity for
static and cruising obstacles) or MANEUVER (2 m/s^2: the other robots' acceleration limits),
switching as a Markov chain (interacting multiple models). Obstacles are what chapter 5 avoids
(5.4 uses their velocity); section 6.2 sees them up to 5 m.

Inputs, per camera frame (40 ms): obstacle detections in the ROBOT frame, centre (m) and radius
(m), without identities, centre noise sigma = sigma0 + per_m * distance (NoiseConfig.camera);
the robot's pose and its standard deviations (mapping to the world frame, added to the noise,
perception.ball.to_world); the frame's time t (s).
Association: global nearest neighbour, solved greedily on the cost -log N(nu; 0, S) over the pairs
inside the chi-square gate, confirmed tracks first (a young track's wide gate must not steal an
established track's detections); unmatched detections start tentative tracks.
The Kalman update, moment matching and model switching are mermaid_lite.estimation's.

Output: the confirmed tracks predicted to any requested t: ObstacleState (track id, position,
velocity, radius, position sigma).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mermaid_lite.config import NoiseConfig
from mermaid_lite.estimation import (
    gaussian_log_likelihood,
    innovation,
    kalman_update,
    moment_match,
    switching_matrix,
)
from perception.ball import H_POSITION, constant_velocity, to_world

Array = NDArray[np.float64]

MODEL_ACCEL_SIGMA = (0.05, 2.0)  # m/s^2: white acceleration noise, QUIET and MANEUVER models
MANEUVER_START_PER_S = 0.1  # model transition rates (1/s)
MANEUVER_END_PER_S = 1.0
INITIAL_MANEUVER_PROBABILITY = 0.1  # most obstacles stand or cruise
GATE = 13.8  # chi-square, 2 dof, 99.9 %: farther detections are not this track's
INITIAL_SPEED_SIGMA_M_S = 2.0  # velocity uncertainty of a new track
RADIUS_SMOOTHING = 0.2  # weight of a new radius measurement
CONFIRM_HITS = 3  # detections before a track is reported
DELETE_AFTER_S = 0.5  # a track unseen for longer is deleted


@dataclass(frozen=True)
class ObstacleState:
    """A confirmed obstacle track at `t`, world frame."""

    t: float
    track_id: int
    position: Array  # (2,) m
    velocity: Array  # (2,) m/s
    radius: float  # m
    sigma: float  # m, position standard deviation (RMS over the two axes)


class _Track:
    """An IMM of two constant-velocity filters (QUIET, MANEUVER) on one obstacle."""

    def __init__(self, track_id: int, t: float, z: Array, R: Array, radius: float) -> None:
        P = np.zeros((4, 4))
        P[0:2, 0:2] = R
        P[2:4, 2:4] = INITIAL_SPEED_SIGMA_M_S**2 * np.eye(2)
        self.track_id = track_id
        self.t = t  # time of the state
        self.xs = [np.concatenate([z, np.zeros(2)]) for _ in MODEL_ACCEL_SIGMA]
        self.Ps = [P.copy() for _ in MODEL_ACCEL_SIGMA]
        self.mu = np.array([1.0 - INITIAL_MANEUVER_PROBABILITY, INITIAL_MANEUVER_PROBABILITY])
        self.radius = radius
        self.hits = 1
        self.last_seen = t

    def predict(self, t: float) -> None:
        """Mix the models for the interval to t, then predict each with its own noise."""
        dt = t - self.t
        p = switching_matrix(MANEUVER_START_PER_S, MANEUVER_END_PER_S, dt)
        prior = p.T @ self.mu
        mixed = [moment_match(p[:, j] * self.mu / prior[j], self.xs, self.Ps) for j in range(2)]
        self.xs, self.Ps = [], []
        for (x, P), sigma in zip(mixed, MODEL_ACCEL_SIGMA):
            F, Q = constant_velocity(dt, sigma)
            self.xs.append(F @ x)
            self.Ps.append(F @ P @ F.T + Q)
        self.mu, self.t = prior, t

    def combined(self) -> tuple[Array, Array]:
        """The track's Gaussian: moment-matched over the models."""
        return moment_match(self.mu, self.xs, self.Ps)

    def update(self, z: Array, R: Array, radius: float) -> None:
        """Update every model with a detection; reweigh the models by its likelihood."""
        ll = np.zeros(2)
        for j in range(2):
            update = kalman_update(self.xs[j], self.Ps[j], H_POSITION, z, R)
            self.xs[j], self.Ps[j], ll[j] = update.x, update.P, update.log_likelihood
        weights = self.mu * np.exp(ll - ll.max())
        self.mu = weights / weights.sum()
        self.radius += RADIUS_SMOOTHING * (radius - self.radius)
        self.hits += 1
        self.last_seen = self.t


class ObstacleTracker:
    """Tracks of anonymous obstacle detections in the world frame."""

    def __init__(self, noise: NoiseConfig) -> None:
        self._sigma0 = noise.camera.obstacle_sigma0_m
        self._sigma_per_m = noise.camera.obstacle_sigma_per_m
        self._tracks: list[_Track] = []
        self._ids = itertools.count(1)
        self._t = -math.inf

    def update(self, detections: list[tuple[Array, float]], robot_pose: Array,
               robot_pose_sigma: Array, t: float) -> None:
        """Fold in one camera frame: (centre in the robot frame, radius) per detection."""
        if t <= self._t:
            return  # a frame older than the tracks
        self._t = t
        pose = np.asarray(robot_pose, dtype=np.float64)
        pose_sigma = np.asarray(robot_pose_sigma, dtype=np.float64)
        measured = []
        for centre, radius in detections:
            d = np.asarray(centre, dtype=np.float64)
            sigma_m = self._sigma0 + self._sigma_per_m * math.hypot(d[0], d[1])
            measured.append((*to_world(d, pose, pose_sigma, sigma_m), float(radius)))
        for track in self._tracks:
            track.predict(t)

        pairs = []  # (tentative, -log likelihood, track, detection) inside the gate
        for i, track in enumerate(self._tracks):
            x, P = track.combined()
            for j, (z, R, _) in enumerate(measured):
                _, S, nis = innovation(x, P, H_POSITION, z, R)
                if nis < GATE:
                    pairs.append((track.hits < CONFIRM_HITS, -gaussian_log_likelihood(S, nis),
                                  i, j))
        used_tracks: set[int] = set()
        used_detections: set[int] = set()
        for _, _, i, j in sorted(pairs):  # confirmed tracks choose first
            if i not in used_tracks and j not in used_detections:
                used_tracks.add(i)
                used_detections.add(j)
                self._tracks[i].update(*measured[j])

        self._tracks = [tr for tr in self._tracks if t - tr.last_seen <= DELETE_AFTER_S]
        self._tracks += [_Track(next(self._ids), t, z, R, radius)
                         for j, (z, R, radius) in enumerate(measured) if j not in used_detections]

    def estimate(self, t: float) -> list[ObstacleState]:
        """Confirmed tracks predicted to t (not before their last frame)."""
        out = []
        for track in self._tracks:
            if track.hits < CONFIRM_HITS:
                continue
            x, P = track.combined()
            # All models share F, so the mixture predicts with the mu-weighted noise.
            accel_sigma = math.sqrt(track.mu @ np.square(MODEL_ACCEL_SIGMA))
            F, Q = constant_velocity(max(t - track.t, 0.0), accel_sigma)
            x, P = F @ x, F @ P @ F.T + Q
            out.append(ObstacleState(t=max(t, track.t), track_id=track.track_id,
                                     position=x[0:2], velocity=x[2:4], radius=track.radius,
                                     sigma=math.sqrt(0.5 * np.trace(P[0:2, 0:2]))))
        return out
