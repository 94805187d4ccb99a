"""PoseEstimator against a synthetic robot: kinematic truth, quantised encoders, gyro and fixes."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from localisation.estimator import PoseEstimator
from mermaid_lite.config import NoiseConfig, RobotConfig
from mermaid_lite.messages import Fix, Odometry
from primitives.kinematics import wheel_jacobian, wrap_angle

ROBOT = RobotConfig()
NOISE = NoiseConfig()
TRUTH_STEP_S = 0.001
ODOMETRY_PERIOD_S = 0.01
FIX_EVERY = 4  # odometry periods per fix (40 ms)
FIX_SIGMA = (0.04, 0.04, 0.03)
CREEP_SIGMA = 0.03  # m/s, per axis: odometry velocity error of the MuJoCo world's wheels
CREEP_TIME_S = 0.4


@dataclass(frozen=True)
class Run:
    t: np.ndarray  # (n,) odometry stamps
    pose: np.ndarray  # (n, 3) true pose, world frame
    velocity: np.ndarray  # (n, 3) true vx, vy (world frame), omega
    odometry: list[Odometry]
    fixes: list[Fix]  # fixes[k] belongs to odometry[FIX_EVERY * k]


def simulate(seed: int, duration_s: float, theta0: float = 3.0, omega_max: float = 3.0,
             slip: tuple[float, float, tuple[float, float]] | None = None,
             gyro_bias: float = 0.0) -> Run:
    """Random robot-frame velocity targets every 0.5 s, reached at 2 m/s^2 and 6 rad/s^2.

    The wheels always creep: their rims move CREEP_SIGMA (robot frame, correlated over
    CREEP_TIME_S) faster than the chassis, as in the MuJoCo world. `slip` = (start, end,
    (vx, vy)): for that time they turn as if the chassis moved that much faster as well.
    """
    rng = np.random.default_rng(seed)
    creep = np.zeros(2)
    creep_keep = math.exp(-TRUTH_STEP_S / CREEP_TIME_S)
    J = wheel_jacobian(ROBOT.wheel_angles_rad, ROBOT.wheel_distance_m)
    count = 2.0 * math.pi / NOISE.encoders.counts_per_rev
    per_odometry = round(ODOMETRY_PERIOD_S / TRUTH_STEP_S)
    step_limit = np.array([2.0, 2.0, 6.0]) * TRUTH_STEP_S
    pose = np.array([0.0, 0.0, theta0])
    v = np.zeros(3)  # robot frame
    target = np.zeros(3)
    phi = np.zeros(3)
    ts, poses, vels, odometry, fixes = [], [], [], [], []
    for k in range(round(duration_s / TRUTH_STEP_S) + 1):
        t = k * TRUTH_STEP_S
        if k % per_odometry == 0:
            i = k // per_odometry
            c, s = math.cos(pose[2]), math.sin(pose[2])
            v_world = np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])
            ts.append(i * ODOMETRY_PERIOD_S)
            poses.append(pose.copy())
            vels.append(v_world)
            odometry.append(Odometry(
                tick=i, t=i * ODOMETRY_PERIOD_S,
                wheel_angles_rad=list(np.round(phi / count) * count),
                gyro_rad_s=float(v[2] + gyro_bias + rng.normal(0.0, NOISE.gyro.sigma_rad_s))))
            if i % FIX_EVERY == 0:
                z = pose + rng.normal(0.0, 1.0, 3) * FIX_SIGMA
                fixes.append(Fix(tick=i, t=i * ODOMETRY_PERIOD_S,
                                 pose=(z[0], z[1], wrap_angle(z[2])), sigma=FIX_SIGMA))
        if k % 500 == 0:
            target = rng.uniform([-2.0, -2.0, -omega_max], [2.0, 2.0, omega_max])
        v = v + np.clip(target - v, -step_limit, step_limit)
        creep = creep_keep * creep + math.sqrt(1.0 - creep_keep**2) * rng.normal(0, CREEP_SIGMA, 2)
        wheel_v = v.copy()
        wheel_v[:2] += creep
        if slip is not None and slip[0] <= t < slip[1]:
            wheel_v[:2] += slip[2]
        phi = phi + J @ wheel_v / ROBOT.wheel_radius_m * TRUTH_STEP_S
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pose = pose + TRUTH_STEP_S * np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])
    return Run(np.array(ts), np.array(poses), np.array(vels), odometry, fixes)


def estimate_run(run: Run, fix_lag: int = 0, fix_first: bool = False,
                 noise: NoiseConfig = NOISE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Feed a run; returns per odometry stamp: errors (pose, velocity), sigmas, slip probability.

    fix_lag: a fix is delivered that many odometry messages after its own stamp;
    fix_first: a same-stamp fix is delivered before its odometry.
    """
    est = PoseEstimator(ROBOT, noise)
    fixes = {FIX_EVERY * k + fix_lag: f for k, f in enumerate(run.fixes)}
    errors, sigmas, slip = [], [], []
    for i, odometry in enumerate(run.odometry):
        if fix_first and i in fixes:
            est.fix(fixes[i])
        est.odometry(odometry)
        if not fix_first and i in fixes:
            est.fix(fixes[i])
        if not est.ready:
            errors.append(np.full(6, np.nan))
            sigmas.append(np.full(3, np.nan))
            slip.append(np.nan)
            continue
        e = est.estimate()
        assert e.t == pytest.approx(run.t[i])
        assert -math.pi < e.pose[2] <= math.pi
        error = np.r_[e.pose - run.pose[i], e.velocity - run.velocity[i]]
        error[2] = wrap_angle(error[2])
        errors.append(error)
        sigmas.append(e.sigma)
        slip.append(est.slip_probability)
    return np.array(errors), np.array(sigmas), np.array(slip)


def rms(a: np.ndarray) -> float:
    """Root mean square of the norm of each row (or of each value)."""
    return float(np.sqrt(np.mean(np.sum(a.reshape(len(a), -1) ** 2, axis=1))))


@pytest.mark.parametrize("seed", [1, 2])
def test_estimate_beats_the_fixes(seed: int) -> None:
    run = simulate(seed, 20.0)
    errors, sigmas, _ = estimate_run(run)
    settled = run.t > 2.0
    e = errors[settled]
    assert rms(e[:, 0:2]) < 0.025  # raw fixes: 0.04 * sqrt(2) = 0.057 m
    assert np.all(np.sqrt(np.mean(e[:, 0:2] ** 2, axis=0)) < 0.02)  # raw: 0.04 m per axis
    assert rms(e[:, 2]) < 0.008  # raw fixes: 0.03 rad
    assert rms(e[:, 3:5]) < 1.4 * CREEP_SIGMA * math.sqrt(2.0)  # creep: unobservable
    assert rms(e[:, 5]) < 1.5 * NOISE.gyro.sigma_rad_s
    assert np.max(np.hypot(e[:, 0], e[:, 1])) < 0.06
    # The reported sigma is honest: per-axis RMS error within a factor 2 of it.
    ratio = np.sqrt(np.mean(e[:, 0:3] ** 2, axis=0)) / np.mean(sigmas[settled], axis=0)
    assert np.all((ratio > 0.5) & (ratio < 2.0)), ratio


def test_heading_wraps_at_pi() -> None:
    run = simulate(3, 10.0, theta0=math.pi - 0.05, omega_max=3.0)
    crossings = np.sum(np.abs(np.diff(np.array([wrap_angle(a) for a in run.pose[:, 2]]))) > 6.0)
    assert crossings >= 4
    errors, _, _ = estimate_run(run)
    assert np.max(np.abs(errors[run.t > 0.5, 2])) < 0.04
    assert rms(errors[run.t > 2.0, 0:2]) < 0.025


def test_recovers_from_wheel_slip() -> None:
    slip = (6.0, 7.0, (0.9, -0.4))  # ~1 m/s of wheel spin for 1 s: dead reckoning drifts ~1 m
    run = simulate(4, 10.0, slip=slip)
    errors, _, slip_probability = estimate_run(run)
    position_error = np.hypot(errors[:, 0], errors[:, 1])
    during = (run.t >= 6.0) & (run.t < 7.0)
    assert np.max(position_error[during]) < 0.2
    assert np.mean(slip_probability[(run.t >= 6.3) & (run.t < 7.0)]) > 0.7
    # Within 1 s of the end the velocity is right and the pose as good as before.
    after = run.t >= 8.0
    assert np.max(position_error[after]) < 0.05
    assert rms(errors[after, 3:5]) < 1.4 * CREEP_SIGMA * math.sqrt(2.0)
    assert np.max(slip_probability[after]) < 0.2
    # During the slip the estimated velocity follows the chassis, not the wheels.
    assert rms(errors[(run.t >= 6.5) & (run.t < 7.0), 3:5]) < 0.35


def test_fix_order_within_a_stamp_does_not_matter() -> None:
    run = simulate(6, 4.0)
    after, _, _ = estimate_run(run)
    before, _, _ = estimate_run(run, fix_first=True)
    np.testing.assert_allclose(before, after, atol=1e-12)
    assert rms(after[run.t > 2.0, 0:2]) < 0.025


def test_late_fixes_are_shifted_to_the_state_time() -> None:
    run = simulate(5, 8.0)
    on_time, _, _ = estimate_run(run)
    late, _, _ = estimate_run(run, fix_lag=2)  # each fix 20 ms after its stamp (4 cm of motion)
    assert rms(late[run.t > 2.0, 0:2]) < 1.1 * rms(on_time[run.t > 2.0, 0:2])


def test_gyro_bias_is_estimated() -> None:
    run = simulate(7, 20.0, gyro_bias=0.02)
    errors, _, _ = estimate_run(run)
    late = run.t > 10.0
    assert abs(np.mean(errors[late, 5])) < 0.002  # omega error: the bias is removed
    assert rms(errors[late, 2]) < 0.008


def test_initialises_from_the_first_fix() -> None:
    run = simulate(8, 0.2)
    est = PoseEstimator(ROBOT, NOISE)
    est.odometry(run.odometry[0])
    assert not est.ready
    est.fix(run.fixes[0])
    assert est.ready
    e = est.estimate()
    np.testing.assert_allclose(e.pose, run.fixes[0].pose)
    np.testing.assert_allclose(e.sigma, FIX_SIGMA)
