"""Simulated sensors: noise statistics, camera range and detection, frames, quantisation; and
how the World feeds them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mermaid_lite.config import (
    BallConfig,
    CameraNoise,
    EncoderNoise,
    FieldConfig,
    FixNoise,
    GyroNoise,
    NoiseConfig,
    RobotConfig,
    TimingConfig,
)
from mermaid_lite.scenario import BallStart, ObstacleSpec, RobotStart
from world import sensors
from world.sim import RobotEntry, Sensor, World

SAMPLES = 4000
CAMERA = CameraNoise()


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def test_fix_noise_has_the_configured_sigma() -> None:
    noise = FixNoise(sigma_xy_m=0.04, sigma_theta_rad=0.03)
    pose = np.array([1.0, -2.0, 0.5])
    g = rng()
    fixes = np.array([sensors.fix(pose, noise, g) for _ in range(SAMPLES)])
    errors = fixes - pose
    assert np.std(errors[:, 0]) == pytest.approx(0.04, rel=0.1)
    assert np.std(errors[:, 1]) == pytest.approx(0.04, rel=0.1)
    assert np.std(errors[:, 2]) == pytest.approx(0.03, rel=0.1)
    assert np.abs(errors.mean(axis=0)) == pytest.approx([0.0] * 3, abs=0.003)
    correlation = np.corrcoef(errors.T)
    assert np.abs(correlation[np.triu_indices(3, 1)]).max() < 0.06  # independent axes


def test_fix_theta_is_wrapped() -> None:
    g = rng()
    fixes = np.array([sensors.fix(np.array([0.0, 0.0, math.pi - 0.01]), FixNoise(), g)
                      for _ in range(500)])
    assert np.all(fixes[:, 2] > -math.pi) and np.all(fixes[:, 2] <= math.pi)
    assert np.any(fixes[:, 2] < 0.0)  # some went past pi and came back as -pi + ...


def test_gyro_is_rate_plus_bias_plus_noise() -> None:
    noise = GyroNoise(sigma_rad_s=0.005, bias_rad_s=0.02)
    g = rng()
    readings = np.array([sensors.gyro(1.5, noise, g) for _ in range(SAMPLES)])
    assert readings.mean() == pytest.approx(1.52, abs=5e-4)
    assert readings.std() == pytest.approx(0.005, rel=0.1)


def test_encoders_quantise_to_whole_counts() -> None:
    noise = EncoderNoise(counts_per_rev=42000)
    resolution = 2.0 * math.pi / 42000
    angles = np.array([0.0, 1e-5, 0.3, -0.3, 123.456, -50.0])  # unwrapped: many turns
    counts = sensors.encoders(angles, noise) / resolution
    assert counts == pytest.approx(np.round(counts), abs=1e-6)
    error = angles - sensors.encoders(angles, noise)
    assert np.all(error >= 0.0) and np.all(error < resolution)
    assert sensors.encoders(np.array([0.5 * resolution]), noise)[0] == 0.0


def test_to_robot_frame() -> None:
    pose = np.array([1.0, 1.0, math.pi / 2.0])  # facing world +y
    local = sensors.to_robot_frame(pose, np.array([[1.0, 3.0], [0.0, 1.0]]))
    assert local == pytest.approx(np.array([[2.0, 0.0], [0.0, 1.0]]))


def frames(pose, ball, obstacles, noise=CAMERA, n=SAMPLES):
    g = rng()
    radii = np.full(len(obstacles), 0.25)
    return [sensors.camera(pose, ball, np.array(obstacles, dtype=float).reshape(-1, 2), radii,
                           noise, g) for _ in range(n)]


def test_camera_sees_nothing_beyond_its_range() -> None:
    pose = np.array([0.0, 0.0, 0.3])
    r = CAMERA.range_m
    near = frames(pose, np.array([r - 0.05, 0.0]), [[0.0, r - 0.05]], n=500)
    far = frames(pose, np.array([r + 0.05, 0.0]), [[0.0, -(r + 0.05)]], n=500)
    assert sum(len(f.ball) for f in near) > 400
    assert sum(len(f.obstacles) for f in near) > 400
    assert all(len(f.ball) == 0 and len(f.obstacles) == 0 for f in far)


def test_camera_detects_with_the_configured_probability() -> None:
    noise = CameraNoise(detect_probability=0.8)
    seen = frames(np.zeros(3), np.array([1.0, 0.0]), [[2.0, 0.0], [0.0, 3.0]], noise)
    assert np.mean([len(f.ball) for f in seen]) == pytest.approx(0.8, abs=0.02)
    assert np.mean([len(f.obstacles) for f in seen]) == pytest.approx(1.6, abs=0.04)


@pytest.mark.parametrize("distance", [1.0, 4.0])
def test_camera_noise_grows_with_distance(distance: float) -> None:
    noise = CameraNoise(detect_probability=1.0)
    pose = np.array([0.5, -0.5, 1.0])
    bearing = 0.7
    target = pose[:2] + distance * np.array([math.cos(bearing), math.sin(bearing)])
    seen = frames(pose, target, [target], noise)
    truth = sensors.to_robot_frame(pose, target[None, :])[0]
    ball = np.array([f.ball[0] for f in seen]) - truth
    obstacle = np.array([f.obstacles[0] for f in seen]) - truth
    expected_ball = noise.ball_sigma0_m + noise.ball_sigma_per_m * distance
    expected_obstacle = noise.obstacle_sigma0_m + noise.obstacle_sigma_per_m * distance
    assert ball.std(axis=0) == pytest.approx([expected_ball] * 2, rel=0.1)
    assert obstacle.std(axis=0) == pytest.approx([expected_obstacle] * 2, rel=0.1)
    assert np.all(np.abs(ball.mean(axis=0)) < 0.1 * expected_ball)  # centred on the truth


def test_camera_reports_obstacle_radii_of_what_it_sees() -> None:
    g = rng()
    seen = sensors.camera(np.zeros(3), None, np.array([[1.0, 0.0], [9.0, 0.0], [0.0, 2.0]]),
                          np.array([0.3, 0.4, 0.5]), CameraNoise(detect_probability=1.0), g)
    assert seen.ball.shape == (0, 2)
    assert seen.obstacle_radii.tolist() == [0.3, 0.5]


def test_camera_draws_the_same_numbers_whatever_is_visible() -> None:
    a, b = rng(3), rng(3)
    sensors.camera(np.zeros(3), np.array([1.0, 0.0]), np.array([[2.0, 0.0]]), np.array([0.2]),
                   CAMERA, a)
    sensors.camera(np.zeros(3), np.array([99.0, 0.0]), np.array([[99.0, 0.0]]),
                   np.array([0.2]), CAMERA, b)
    assert a.random() == b.random()


# ---------------------------------------------------------------------------------------------
# Through the World


def two_robot_world(noise: NoiseConfig = NoiseConfig(), seed: int = 0) -> World:
    robots = [RobotEntry("blue", 1, RobotConfig(), RobotStart(pose=(0.0, 0.0, math.pi / 2.0))),
              RobotEntry("yellow", 2, RobotConfig(), RobotStart(pose=(2.0, 0.0, 0.0)))]
    return World(FieldConfig(), BallConfig(), robots, BallStart(position=(0.0, 1.5)),
                 [ObstacleSpec(position=(-3.0, 0.0), radius=0.4),
                  ObstacleSpec(position=(0.0, -6.0), radius=0.4)],
                 noise, TimingConfig(), seed)


def test_world_camera_sees_ball_robots_and_obstacles_in_the_robot_frame() -> None:
    exact = NoiseConfig(camera=CameraNoise(ball_sigma0_m=0.0, ball_sigma_per_m=0.0,
                                           obstacle_sigma0_m=0.0, obstacle_sigma_per_m=0.0,
                                           detect_probability=1.0))
    world = two_robot_world(exact)
    frame = world.camera("blue", 1)  # facing world +y: robot x = world y, robot y = -world x
    assert frame.ball[0] == pytest.approx((1.5, 0.0), abs=1e-3)
    seen = sorted((tuple(round(c, 2) for c in o.position), o.radius) for o in frame.obstacles)
    footprint = RobotConfig().body_radius_m
    assert seen == [((0.0, -2.0), pytest.approx(footprint)), ((0.0, 3.0), 0.4)]  # 6 m: unseen
    assert (frame.tick, frame.t) == (0, 0.0)


def test_world_fix_statistics_and_sigma() -> None:
    world = two_robot_world()
    fixes = np.array([world.fix("yellow", 2).pose for _ in range(SAMPLES)])
    sigma = NoiseConfig().fix
    assert np.std(fixes[:, 0]) == pytest.approx(sigma.sigma_xy_m, rel=0.1)
    assert np.std(fixes[:, 2]) == pytest.approx(sigma.sigma_theta_rad, rel=0.1)
    assert np.mean(fixes[:, 0]) == pytest.approx(2.0, abs=0.005)
    assert world.fix("yellow", 2).sigma == (sigma.sigma_xy_m, sigma.sigma_xy_m,
                                             sigma.sigma_theta_rad)


def test_world_odometry_follows_the_wheels() -> None:
    world = two_robot_world()
    resolution = 2.0 * math.pi / NoiseConfig().encoders.counts_per_rev
    world.set_wheel_setpoints("blue", 1, np.array([10.0, -10.0, 5.0]))
    for _ in range(50):
        world.advance()
    odometry = world.odometry("blue", 1)
    truth = world.truth().robots[0]
    angles = np.array(odometry.wheel_angles_rad)
    assert np.all(np.abs(angles) > 1.0)  # the wheels turned
    assert angles / resolution == pytest.approx(np.round(angles / resolution), abs=1e-6)
    gyro = np.array([world.odometry("blue", 1).gyro_rad_s for _ in range(SAMPLES)])
    assert gyro.mean() == pytest.approx(truth.velocity[2], abs=5e-4)
    assert gyro.std() == pytest.approx(NoiseConfig().gyro.sigma_rad_s, rel=0.1)
    assert (odometry.tick, odometry.t) == (50, pytest.approx(0.5))


def test_world_noise_streams_are_per_robot_and_seeded() -> None:
    a, b, c = two_robot_world(seed=1), two_robot_world(seed=1), two_robot_world(seed=2)
    b.fix("blue", 1)  # reading another robot's fix first does not change yellow's
    b.camera("yellow", 2)  # nor does reading another sensor of the same robot
    assert a.fix("yellow", 2) == b.fix("yellow", 2)
    assert a.fix("yellow", 2) != c.fix("yellow", 2)


def test_world_noise_streams_are_the_documented_seed_sequences() -> None:
    world = two_robot_world(seed=5)
    for index, (team, id) in enumerate((("blue", 1), ("yellow", 2))):
        stream = np.random.default_rng(np.random.SeedSequence(5, spawn_key=(index, Sensor.FIX)))
        pose = np.array(world.truth().robots[index].pose)
        expected = sensors.fix(pose, NoiseConfig().fix, stream)
        assert world.fix(team, id).pose == tuple(expected.tolist())
