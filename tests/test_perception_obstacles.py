"""ObstacleTracker against synthetic obstacles seen from a moving, rotating robot."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

from mermaid_lite.config import NoiseConfig
from perception.obstacles import DELETE_AFTER_S, ObstacleState, ObstacleTracker
from primitives.kinematics import B

NOISE = NoiseConfig()
FRAME_S = 0.04
POSE_SIGMA = np.array([0.007, 0.007, 0.004])  # what localisation reports
RADIUS = 0.26
RADIUS_NOISE_M = 0.02


@dataclass(frozen=True)
class Obstacle:
    """Truth: position and velocity (world frame) as functions of t."""

    position: Callable[[float], np.ndarray]
    velocity: Callable[[float], np.ndarray]


def static(x: float, y: float) -> Obstacle:
    return Obstacle(lambda t: np.array([x, y]), lambda t: np.zeros(2))


def straight(p0: tuple[float, float], v: tuple[float, float], t0: float = 0.0) -> Obstacle:
    return Obstacle(lambda t: np.add(p0, np.multiply(v, t - t0)), lambda t: np.array(v, float))


def robot_truth(t: float) -> np.ndarray:
    """The observing robot circles slowly and spins at 1 rad/s."""
    return np.array([0.5 * math.cos(0.3 * t), 0.5 * math.sin(0.3 * t), t + 3.0])


def run(seed: int, obstacles: list[Obstacle], duration_s: float,
        hidden: Callable[[int, float], bool] = lambda k, t: False,
        ) -> list[tuple[float, list[ObstacleState]]]:
    """One camera frame every 40 ms (5 % missed, shuffled order); the estimates after each."""
    rng = np.random.default_rng(seed)
    tracker = ObstacleTracker(NOISE)
    pose_error = np.zeros(3)
    keep = math.exp(-FRAME_S / 0.5)  # localisation errors are correlated over ~0.5 s
    out = []
    for i in range(round(duration_s / FRAME_S) + 1):
        t = i * FRAME_S
        pose_error = keep * pose_error + math.sqrt(1 - keep**2) * rng.normal(0, POSE_SIGMA)
        robot = robot_truth(t)
        detections = []
        for k, obstacle in enumerate(obstacles):
            d = B(robot[2]).T @ (obstacle.position(t) - robot[:2])
            distance = float(np.hypot(*d))
            if distance < NOISE.camera.range_m and rng.random() < 0.95 and not hidden(k, t):
                camera = NOISE.camera
                sigma = camera.obstacle_sigma0_m + camera.obstacle_sigma_per_m * distance
                detections.append((d + rng.normal(0.0, sigma, 2),
                                   RADIUS + rng.normal(0.0, RADIUS_NOISE_M)))
        rng.shuffle(detections)
        tracker.update(detections, robot + pose_error, POSE_SIGMA, t)
        out.append((t, tracker.estimate(t)))
    return out


def matched(log: list[tuple[float, list[ObstacleState]]], obstacles: list[Obstacle],
            after: float) -> dict[int, list[tuple[float, ObstacleState]]]:
    """Estimates after `after`, by the index of the nearest true obstacle."""
    out: dict[int, list[tuple[float, ObstacleState]]] = {k: [] for k in range(len(obstacles))}
    for t, estimates in log:
        if t > after:
            for e in estimates:
                k = int(np.argmin([np.hypot(*(e.position - o.position(t))) for o in obstacles]))
                out[k].append((t, e))
    return out


def rms(a: list[float]) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


@pytest.mark.parametrize("seed", [0, 7])  # 7: an outlier starts a track next to a confirmed one
def test_static_obstacles_from_a_spinning_robot(seed: int) -> None:
    obstacles = [static(2.0, 1.0), static(-1.5, 2.5), static(0.5, -3.0)]
    log = run(seed, obstacles, 5.0)
    assert all(len(estimates) == 3 for t, estimates in log if t > 0.5)
    for k, track in matched(log, obstacles, after=1.5).items():
        assert len({e.track_id for _, e in track}) == 1
        assert rms([np.hypot(*(e.position - obstacles[k].position(t))) for t, e in track]) < 0.05
        v = np.array([e.velocity for _, e in track])
        assert rms(list(np.hypot(*v.T))) < 0.12
        assert np.hypot(*np.mean(v, axis=0)) < 0.05
        assert abs(track[-1][1].radius - RADIUS) < 0.015


def test_obstacle_at_2_m_s() -> None:
    obstacles = [straight((-3.0, -1.0), (2.0, 0.0))]
    log = run(1, obstacles, 3.0)  # 2 to 4 m away: detections within 6 to 10 cm
    track = matched(log, obstacles, after=1.5)[0]
    assert len({e.track_id for _, e in track}) == 1
    assert rms([np.hypot(*(e.velocity - (2.0, 0.0))) for _, e in track]) < 0.1
    assert rms([np.hypot(*(e.position - obstacles[0].position(t))) for t, e in track]) < 0.06


def test_crossing_obstacles_keep_their_tracks() -> None:
    # Diagonal paths crossing at (0.35, -0.35) 0.3 s apart: closest approach ~0.5 m.
    obstacles = [straight((-2.5, -2.5), (1.2, 1.2)), straight((2.5, -2.5), (-1.2, 1.2), t0=0.3)]
    log = run(2, obstacles, 4.2)
    for k, track in matched(log, obstacles, after=0.5).items():
        assert len({e.track_id for _, e in track}) == 1
        assert rms([np.hypot(*(e.velocity - obstacles[k].velocity(t))) for t, e in track]) < 0.2
    ids = [{e.track_id for e in estimates} for t, estimates in log if t > 0.5]
    assert all(len(s) == 2 for s in ids) and len(set.union(*ids)) == 2


def test_manoeuvring_obstacle_keeps_one_track() -> None:
    def position(t: float) -> np.ndarray:  # accelerates at 2 m/s^2, then circles at 2 m/s
        if t < 1.0:
            return np.array([-2.0 + t * t, -1.0])
        a = 0.5 * 2.0 * (t - 1.0)  # 2 m/s on a 2 m radius: 2 m/s^2 towards the centre
        return np.array([-1.0 + 2.0 * math.sin(a), 1.0 - 2.0 * math.cos(a)])

    def velocity(t: float) -> np.ndarray:
        if t < 1.0:
            return np.array([2.0 * t, 0.0])
        a = t - 1.0
        return np.array([2.0 * math.cos(a), 2.0 * math.sin(a)])

    obstacles = [Obstacle(position, velocity)]
    log = run(3, obstacles, 4.0)
    track = matched(log, obstacles, after=0.5)[0]
    assert len({e.track_id for _, e in track}) == 1
    assert all(len(estimates) == 1 for t, estimates in log if t > 0.5)
    assert rms([np.hypot(*(e.velocity - velocity(t))) for t, e in track]) < 0.5


def test_missed_detections_do_not_kill_a_track() -> None:
    obstacles = [straight((-1.0, 2.0), (0.5, -0.5)), static(2.0, 0.0)]
    gap = (1.5, 1.9)  # 0.4 s: shorter than DELETE_AFTER_S
    log = run(4, obstacles, 3.0, hidden=lambda k, t: k == 0 and gap[0] <= t < gap[1])
    track = matched(log, obstacles, after=1.0)[0]
    assert len({e.track_id for _, e in track}) == 1
    during = [(t, e) for t, e in track if gap[0] <= t < gap[1]]
    assert len(during) == round((gap[1] - gap[0]) / FRAME_S)  # predicted through the gap
    assert max(np.hypot(*(e.position - obstacles[0].position(t))) for t, e in during) < 0.15


def test_obstacle_leaving_the_view_is_deleted() -> None:
    # From 2 m to beyond the 5 m range at 2 m/s: last seen around t = 1.5 s.
    obstacles = [straight((2.0, 0.0), (2.0, 0.0)), static(-1.0, -1.0)]
    log = run(5, obstacles, 3.0)
    in_view = [t for t, _ in log
               if np.hypot(*(obstacles[0].position(t) - robot_truth(t)[:2])) < 5.0]
    last_in_view = max(in_view)
    for t, estimates in log:
        near_first = [e for e in estimates if e.position[0] > 1.0]
        if t > last_in_view + DELETE_AFTER_S + FRAME_S:
            assert not near_first
        elif 0.2 < t <= last_in_view:
            assert len(near_first) == 1
        if t > 0.2:
            assert sum(1 for e in estimates if np.hypot(*(e.position + 1.0)) < 0.3) == 1


def test_tracks_are_confirmed_after_three_hits() -> None:
    log = run(6, [static(1.0, 1.0)], 0.3)
    counts = [len(estimates) for _, estimates in log]
    assert counts[:2] == [0, 0]  # one and two hits: tentative
    assert counts[2] == 1 or counts[3] == 1  # three hits (or four, after a missed frame)
