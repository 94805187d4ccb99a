"""Actuator driver: velocity ramps, integrated accelerations, wheel limits, watchdog."""

from __future__ import annotations

import math

import numpy as np
import pytest

from actuators.driver import ActuatorDriver, DriverOutput
from mermaid_lite.config import RobotConfig, TimingConfig
from mermaid_lite.messages import Command

TIMING = TimingConfig()
DT = TIMING.actuator_period_s
WATCHDOG_STEPS = round(TIMING.watchdog_s / DT)
ROBOT3 = RobotConfig()
ROBOT4 = RobotConfig(name="quad", wheel_angles_rad=tuple(math.pi / 4 * k for k in (1, 3, -3, -1)))
ROBOTS = pytest.mark.parametrize("robot", [ROBOT3, ROBOT4], ids=["3 wheels", "4 wheels"])
OMEGA = ROBOT3.max_wheel_speed_rad_s
ALPHA = ROBOT3.max_wheel_accel_rad_s2
SLACK = 1e-9


def make(robot: RobotConfig, watchdog_s: float = 1e3) -> ActuatorDriver:
    """A driver at the actuator period; the watchdog is kept out of the way unless tested."""
    return ActuatorDriver(robot, DT, watchdog_s)


def jacobian(robot: RobotConfig) -> np.ndarray:
    """J / r: chassis velocity to wheel speeds, rows [-sin g, cos g, L] / r (A1.6)."""
    g = np.asarray(robot.wheel_angles_rad)
    j = np.column_stack((-np.sin(g), np.cos(g), np.full_like(g, robot.wheel_distance_m)))
    return j / robot.wheel_radius_m


def chassis(robot: RobotConfig, speeds: np.ndarray) -> np.ndarray:
    return np.linalg.lstsq(jacobian(robot), speeds, rcond=None)[0]


def peak(x: np.ndarray) -> float:
    return float(np.max(np.abs(x)))


def along(u: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """The projection of u on the line of `direction` (equal to u iff u is parallel to it)."""
    return (u @ direction) / (direction @ direction) * direction


def cmd(value, kind="velocity", priority="none", tick=0) -> Command:
    return Command(tick=tick, t=tick * TIMING.tick_s, kind=kind, value=tuple(value),
                   priority=priority, period_s=TIMING.navigation_period_s, action="test",
                   behaviour="test")


def run(driver: ActuatorDriver, first: int, last: int) -> list[DriverOutput]:
    """Steps at now = i * DT for i in first..last."""
    return [driver.step(i * DT) for i in range(first, last + 1)]


def assert_within_limits(outputs: list[DriverOutput], start: np.ndarray) -> None:
    speeds = np.array([start] + [o.speeds_rad_s for o in outputs])
    assert np.max(np.abs(speeds)) <= OMEGA * (1 + SLACK)
    assert np.max(np.abs(np.diff(speeds, axis=0))) / DT <= ALPHA * (1 + SLACK)


def speed_limited(robot: RobotConfig, u: np.ndarray) -> np.ndarray:
    """Oracle of (3.47): the velocity scaled so that the fastest wheel is within omega_MAX."""
    return u * min(1.0, OMEGA / peak(jacobian(robot) @ u))


@ROBOTS
@pytest.mark.parametrize(
    "target", [(0.5, 0.0, 0.0), (1.5, -1.0, 4.0), (3.0, 2.0, 0.0), (0.0, 0.0, 25.0)]
)
def test_velocity_step_ramps_at_the_acceleration_limit_along_the_target(robot, target):
    driver = make(robot)
    goal = speed_limited(robot, np.array(target))
    steps = math.ceil(peak(jacobian(robot) @ goal) / (ALPHA * DT) - SLACK)
    driver.command(cmd(target), 0.0)
    outputs = run(driver, 1, steps + 5)
    assert_within_limits(outputs, np.zeros(robot.n_wheels))
    for k, out in enumerate(outputs, start=1):
        fraction = min(1.0, k * ALPHA * DT / peak(jacobian(robot) @ goal))
        np.testing.assert_allclose(chassis(robot, out.speeds_rad_s), fraction * goal, atol=1e-9)
    np.testing.assert_allclose(outputs[-1].speeds_rad_s, jacobian(robot) @ goal, atol=1e-9)


def test_wheel_speeds_follow_A17_for_the_default_robot():
    # (A1.7) as printed, which is right; (3.45) misprints the second row (ERRATA 1).
    s3 = math.sqrt(3.0) / 2.0
    a17 = np.array([[0.0, -1.0, 0.2], [-s3, 0.5, 0.2], [s3, 0.5, 0.2]])
    driver = make(ROBOT3)
    driver.command(cmd((0.1, 0.05, 0.2)), 0.0)
    out = run(driver, 1, 10)[-1]
    np.testing.assert_allclose(out.speeds_rad_s, a17 @ [0.1, 0.05, 0.2] / 0.1, atol=1e-12)


@ROBOTS
@pytest.mark.parametrize("mode", ["linear", "angular"])
def test_prioritised_part_ramps_first_and_is_kept(robot, mode):
    driver = make(robot)
    target = np.array([2.0, 0.0, 10.0])  # together beyond omega_MAX, each part alone within
    driver.command(cmd(target, priority=mode), 0.0)
    outputs = run(driver, 1, 400)
    assert_within_limits(outputs, np.zeros(robot.n_wheels))
    u = np.array([chassis(robot, o.speeds_rad_s) for o in outputs])
    kept, other = (slice(0, 2), 2) if mode == "linear" else (slice(2, 3), 0)
    np.testing.assert_allclose(u[-1, kept], target[kept], atol=1e-9)  # prioritised part intact
    assert abs(u[-1, other]) < abs(target[other]) - 0.1  # the other part gave way
    assert peak(outputs[-1].speeds_rad_s) == pytest.approx(OMEGA)  # ... no more than needed
    ramping = np.linalg.norm(u[:, kept] - target[kept], axis=1) > 1e-6
    assert ramping[:10].all()
    np.testing.assert_allclose(u[ramping, other], 0.0, atol=1e-9)  # the other part waits


@ROBOTS
def test_prioritised_ramp_that_would_leave_the_speed_limits_still_reaches_the_target(robot):
    driver = make(robot)
    spin = OMEGA * robot.wheel_radius_m / robot.wheel_distance_m  # every wheel at omega_MAX
    driver.command(cmd((0.0, 0.0, spin)), 0.0)
    start = run(driver, 1, 200)[-1].speeds_rad_s
    np.testing.assert_allclose(np.abs(start), OMEGA)
    driver.command(cmd((2.5, 0.0, 0.0), priority="linear", tick=1), 200 * DT)
    outputs = run(driver, 201, 600)
    assert_within_limits(outputs, start)
    np.testing.assert_allclose(chassis(robot, outputs[-1].speeds_rad_s), [2.5, 0.0, 0.0], atol=1e-9)


@ROBOTS
def test_acceleration_command_integrates_exactly_when_unsaturated(robot):
    driver = make(robot)
    a = np.array([0.5, -0.3, 1.0])
    assert peak(jacobian(robot) @ a) < ALPHA
    driver.command(cmd(a, kind="acceleration"), 0.0)
    for k, out in enumerate(run(driver, 1, 30), start=1):
        u = chassis(robot, out.speeds_rad_s)
        np.testing.assert_allclose(u, k * DT * a, rtol=1e-9, atol=1e-12)


@ROBOTS
@pytest.mark.parametrize("priority", ["none", "linear", "angular"])
def test_integrated_velocity_keeps_the_acceleration_direction_at_the_speed_limit(robot, priority):
    driver = make(robot)
    a = np.array([1.0, 0.5, 2.0])
    assert peak(jacobian(robot) @ a) < ALPHA  # the acceleration itself is not saturated
    driver.command(cmd(a, kind="acceleration", priority=priority), 0.0)
    outputs = run(driver, 1, 300)
    assert_within_limits(outputs, np.zeros(robot.n_wheels))
    np.testing.assert_allclose(peak(outputs[-1].speeds_rad_s), OMEGA)
    for out in outputs:
        u = chassis(robot, out.speeds_rad_s)
        np.testing.assert_allclose(u, along(u, a), atol=1e-9)


@ROBOTS
def test_acceleration_saturated_with_angular_priority_drops_the_linear_part_at_the_limit(robot):
    driver = make(robot)
    driver.command(cmd((5.0, 0.0, 0.0)), 0.0)
    run(driver, 1, 200)  # at the speed limit along x
    driver.command(cmd((0.0, 20.0, 50.0), kind="acceleration", priority="angular", tick=1), 2.0)
    outputs = run(driver, 201, 260)
    u = np.array([chassis(robot, o.speeds_rad_s) for o in outputs])
    np.testing.assert_allclose(u[:, 1], 0.0, atol=1e-9)  # angular alone takes alpha_MAX
    assert np.all(np.diff(u[:, 2]) > 0.0)


@ROBOTS
def test_saturated_acceleration_keeps_its_direction_up_to_the_speed_limit(robot):
    driver = make(robot)
    a = np.array([20.0, 10.0, 5.0])
    driver.command(cmd(a, kind="acceleration"), 0.0)
    outputs = run(driver, 1, 250)
    assert_within_limits(outputs, np.zeros(robot.n_wheels))
    ramp = np.diff([o.speeds_rad_s for o in outputs[:50]], axis=0) / DT
    np.testing.assert_allclose(np.max(np.abs(ramp), axis=1), ALPHA)  # the limit, every step
    assert peak(outputs[-1].speeds_rad_s) == pytest.approx(OMEGA)
    for out in outputs:
        u = chassis(robot, out.speeds_rad_s)
        np.testing.assert_allclose(u, along(u, a), atol=1e-9)


@ROBOTS
def test_sideways_acceleration_at_the_speed_limit_turns_the_velocity(robot):
    driver = make(robot)
    driver.command(cmd((5.0, 0.0, 0.0)), 0.0)
    start = run(driver, 1, 200)[-1].speeds_rad_s
    assert peak(start) == pytest.approx(OMEGA)
    driver.command(cmd((0.0, 2.0, 0.0), kind="acceleration", tick=1), 200 * DT)
    outputs = run(driver, 201, 300)
    assert_within_limits(outputs, start)
    vy = [chassis(robot, o.speeds_rad_s)[1] for o in outputs]
    assert np.all(np.diff(vy) > 0.0) and vy[-1] > 0.5


@pytest.mark.parametrize("start", [0, 3, 17, 46, 104])  # 17, 46, 104: differences round low
def test_watchdog_triggers_exactly_after_the_timeout(start):
    driver = make(ROBOT3, TIMING.watchdog_s)
    driver.command(cmd((1.0, 0.0, 0.0)), start * DT)
    outputs = run(driver, start + 1, start + WATCHDOG_STEPS + 1)
    assert [o.watchdog for o in outputs] == [False] * (WATCHDOG_STEPS - 1) + [True, True]


@ROBOTS
@pytest.mark.parametrize("priority", ["none", "linear"])
def test_watchdog_brakes_along_the_motion_and_a_new_command_resumes(robot, priority):
    driver = make(robot, TIMING.watchdog_s)
    every = round(TIMING.navigation_period_s / DT)
    outputs = []
    for i in range(1, 301):
        if i <= 100 and i % every == 0:  # navigation sends until step 100, then falls silent
            driver.command(cmd((1.5, 0.5, 3.0), priority=priority, tick=i), i * DT)
        outputs.append(driver.step(i * DT))
    trigger = 100 + WATCHDOG_STEPS
    assert [o.watchdog for o in outputs] == [i >= trigger for i in range(1, 301)]
    assert [o.command_tick for o in outputs[trigger - 2:]] == [100] + [-1] * (301 - trigger)
    assert_within_limits(outputs, np.zeros(robot.n_wheels))
    braking = np.array([o.speeds_rad_s for o in outputs[trigger - 2:]])
    np.testing.assert_allclose(chassis(robot, braking[0]), [1.5, 0.5, 3.0], atol=1e-9)
    assert np.all(np.diff(np.abs(braking), axis=0) <= 1e-12)  # every wheel slows down
    np.testing.assert_array_equal(braking[-1], 0.0)
    for speeds in braking:  # the brake keeps the direction of motion, whatever the priority
        u = chassis(robot, speeds)
        np.testing.assert_allclose(u, along(u, np.array([1.5, 0.5, 3.0])), atol=1e-9)
    driver.command(cmd((0.5, 0.0, 0.0), tick=300), 300 * DT)
    resumed = run(driver, 301, 300 + WATCHDOG_STEPS - 1)
    assert not any(o.watchdog for o in resumed)
    assert all(o.command_tick == 300 for o in resumed)
    u = np.array([chassis(robot, o.speeds_rad_s) for o in resumed])
    assert np.all(np.diff(u[:, 0]) > 0.0)  # ramping towards (0.5, 0, 0) again
    np.testing.assert_allclose(u[:, 1:], 0.0, atol=1e-9)


def test_without_a_command_the_robot_stays_at_rest_and_no_watchdog_is_reported():
    driver = make(ROBOT3, TIMING.watchdog_s)
    for out in run(driver, 1, 2 * WATCHDOG_STEPS):
        assert (out.watchdog, out.command_tick) == (False, -1)
        np.testing.assert_array_equal(out.speeds_rad_s, np.zeros(3))


def test_a_command_older_than_the_one_in_use_is_ignored():
    driver = make(ROBOT3)
    assert driver.command(cmd((1.0, 0.0, 0.0), tick=10), 0.0)
    assert not driver.command(cmd((-1.0, 0.0, 0.0), tick=9), 0.0)
    out = run(driver, 1, 3)[-1]
    assert out.command_tick == 10
    assert chassis(ROBOT3, out.speeds_rad_s)[0] > 0.0


def test_a_robot_started_in_motion_is_slowed_within_the_limits_not_stopped_at_once():
    robot = RobotConfig()
    driver = ActuatorDriver(robot, 0.01, 0.12)
    moving = np.array([10.0, -5.0, -5.0])  # rad/s, from the encoders
    driver.measured(moving)
    first = driver.step(0.01).speeds_rad_s
    assert np.max(np.abs(first - moving)) <= robot.max_wheel_accel_rad_s2 * 0.01 + 1e-9
    assert np.all(np.abs(first) < np.abs(moving))
    driver.command(Command(tick=1, t=0.01, kind="velocity", value=(0.0, 0.0, 0.0),
                           period_s=0.04, action="", behaviour=""), 0.01)
    driver.measured(np.zeros(3))  # ignored once commands arrive
    assert np.allclose(driver.step(0.02).speeds_rad_s, first, atol=robot.max_wheel_accel_rad_s2 * 0.01)
