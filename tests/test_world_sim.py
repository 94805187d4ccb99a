"""World physics: ball rolling resistance, wheel kinematics (A1.7), motor limits, stability,
obstacles, flippers, collision counting, initial conditions and determinism."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import mujoco
import numpy as np
import pytest

from mermaid_lite import messages
from mermaid_lite.config import BallConfig, FieldConfig, NoiseConfig, RobotConfig, TimingConfig
from mermaid_lite.scenario import BallStart, ObstacleSpec, RobotStart
from world import model
from world.sim import RobotEntry, World, substeps_per_tick

G = 9.81
ROBOT = RobotConfig()
TIMING = TimingConfig()
L = ROBOT.wheel_distance_m
S3 = math.sqrt(3.0) / 2.0
J = np.array([[0.0, -1.0, L], [-S3, 0.5, L], [S3, 0.5, L]])  # (A1.7), ERRATA 1
ALPHA_PER_TICK = ROBOT.max_wheel_accel_rad_s2 * TIMING.tick_s  # rad/s per tick


def make_world(
    robots: Sequence[RobotEntry] = (),
    ball: BallStart | None = None,
    obstacles: Sequence[ObstacleSpec] = (),
    field: FieldConfig = FieldConfig(),
    seed: int = 0,
    ball_config: BallConfig = BallConfig(),
) -> World:
    return World(field, ball_config, robots, ball, obstacles, NoiseConfig(), TIMING, seed)


def robot(pose: tuple[float, float, float], velocity=(0.0, 0.0, 0.0), team="blue", id=1,
          config: RobotConfig = ROBOT) -> RobotEntry:
    return RobotEntry(team, id, config, RobotStart(team=team, id=id, pose=pose, velocity=velocity))


def wheel_speeds_for(v: Sequence[float], jacobian: np.ndarray = J) -> np.ndarray:
    """phi_dot = J (vx, vy, omega) / r (A1.7)."""
    return jacobian @ np.asarray(v, dtype=np.float64) / ROBOT.wheel_radius_m


def run_until(world: World, done: Callable[[], bool], max_ticks: int,
              each_tick: Callable[[], None] = lambda: None) -> int:
    """Advance until `done()`; returns the ticks it took. Fails if it never happens."""
    for n in range(1, max_ticks + 1):
        each_tick()
        world.advance()
        if done():
            return n
    raise AssertionError(f"condition not reached within {max_ticks} ticks")


def ramp_towards(world: World, target: np.ndarray, team="blue", id=1) -> Callable[[], None]:
    """A tick callback that moves the set-points towards `target` at alpha_MAX, like a driver."""
    [truth] = [r for r in world.truth().robots if (r.team, r.id) == (team, id)]
    state = {"now": np.array(truth.wheel_speeds_rad_s)}

    def each_tick() -> None:
        step = target - state["now"]  # scaled as a whole: the wheels stay kinematically consistent
        state["now"] = state["now"] + step * min(1.0, ALPHA_PER_TICK / max(np.abs(step).max(),
                                                                            1e-12))
        world.set_wheel_setpoints(team, id, state["now"])

    return each_tick


def robot_frame_velocity(world: World, index: int = 0) -> np.ndarray:
    r = world.truth().robots[index]
    c, s = math.cos(r.pose[2]), math.sin(r.pose[2])
    vx, vy, omega = r.velocity
    return np.array([c * vx + s * vy, -s * vx + c * vy, omega])


def tilt_rad(world: World, team: str = "blue", id: int = 1) -> float:
    """Angle between the chassis' z axis and the vertical."""
    body = world.model.body(model.chassis_body(team, id)).id
    return math.acos(min(1.0, world.data.xmat[body][8]))


# ---------------------------------------------------------------------------------------------
# Ball


@pytest.mark.parametrize("speed", [0.5, 3.0])
def test_ball_decelerates_at_crr_g_and_stops_within_predicted_distance(speed: float) -> None:
    decel = BallConfig().rolling_resistance * G  # 0.147 m/s^2 (4.2)
    x0 = -38.0
    world = make_world(ball=BallStart(position=(x0, 0.0), velocity=(speed, 0.0)),
                       field=FieldConfig(length_m=80.0, walls=False))
    samples: list[tuple[float, float]] = []

    def stopped() -> bool:
        samples.append((world.t, world.truth().ball.velocity[0]))
        return abs(samples[-1][1]) < 1e-3

    stop_ticks = run_until(world, stopped, max_ticks=int(2.0 * speed / decel / TIMING.tick_s))
    t, v = np.array(samples).T
    fast = v > 0.2 * speed  # fit while well away from the stop
    measured = -np.polyfit(t[fast], v[fast], 1)[0]
    assert measured == pytest.approx(decel, rel=0.15)
    distance = world.truth().ball.position[0] - x0
    assert distance == pytest.approx(speed**2 / (2.0 * decel), rel=0.15)
    assert stop_ticks * TIMING.tick_s == pytest.approx(speed / decel, rel=0.15)
    assert abs(world.truth().ball.position[1]) < 1e-3  # it rolled straight


def test_ball_starts_rolling_without_slip() -> None:
    world = make_world(ball=BallStart(position=(0.0, 0.0), velocity=(1.0, -0.5)))
    world.advance()
    velocity = np.array(world.truth().ball.velocity)
    assert velocity == pytest.approx([1.0, -0.5], abs=0.01)


# ---------------------------------------------------------------------------------------------
# Wheels: kinematics (A1.7), anisotropic friction, limits, stability

DIRECTIONS = [(math.cos(a), math.sin(a), 0.0) for a in np.arange(8) * math.pi / 4.0]


@pytest.mark.parametrize("command", DIRECTIONS + [(0.0, 0.0, 2.0), (0.0, 0.0, -3.0),
                                                  (0.6, -0.6, 1.0)])
def test_wheel_speeds_from_J_give_the_commanded_chassis_velocity(command) -> None:
    world = make_world([robot((1.0, -2.0, 0.7))])
    target = wheel_speeds_for(command)
    accels: list[float] = []

    def settled() -> bool:
        accels.append(np.abs(world.truth().robots[0].wheel_accels_rad_s2).max())
        return world.tick >= 150

    run_until(world, settled, 150, ramp_towards(world, target))
    measured = robot_frame_velocity(world)
    # The wheels follow the alpha_MAX ramp smoothly and then hold still: no judder.
    assert max(accels) <= 1.05 * ROBOT.max_wheel_accel_rad_s2
    assert max(accels[-50:]) < 0.5
    linear_error = np.hypot(*(measured[:2] - command[:2]))
    assert linear_error < 0.05  # 5 % of 1 m/s
    assert abs(measured[2] - command[2]) < 0.05 * max(1.0, abs(command[2]))
    assert world.truth().collisions == 0  # rolling on the floor is no collision


def test_a_four_wheeled_robot_follows_its_own_jacobian() -> None:
    gammas = (math.pi / 4.0, 3.0 * math.pi / 4.0, -3.0 * math.pi / 4.0, -math.pi / 4.0)
    config = RobotConfig(wheel_angles_rad=gammas)
    rows = np.array([[-math.sin(g), math.cos(g), L] for g in gammas])  # (A1.6)
    world = make_world([robot((0.0, 0.0, -0.4), config=config)])
    command = (0.6, 0.8, 0.5)
    target = wheel_speeds_for(command, rows)
    run_until(world, lambda: world.tick >= 150, 150, ramp_towards(world, target))
    assert robot_frame_velocity(world) == pytest.approx(command, abs=0.05)


def test_sliding_along_an_axle_is_nearly_free() -> None:
    # Driving along +x, wheel 0 (gamma = pi, axle along x) is held at zero speed: its contact
    # must slide along its axle at the chassis speed, with almost no force.
    command = (1.0, 0.0, 0.0)
    target = wheel_speeds_for(command)
    assert target[0] == pytest.approx(0.0, abs=1e-12)
    world = make_world([robot((0.0, 0.0, 0.0))])
    run_until(world, lambda: world.tick >= 150, 150, ramp_towards(world, target))
    assert robot_frame_velocity(world)[0] == pytest.approx(1.0, abs=0.05)
    motor0 = world.model.actuator(model.wheel_actuator("blue", 1, 0)).id
    assert abs(world.data.actuator_force[motor0]) < 0.05 * ROBOT.max_wheel_torque_nm


def test_rolling_against_a_braked_wheel_is_resisted() -> None:
    # Wheels 1 and 2 turn as for (0, 1, 0) while wheel 0, rolling along -y, is held at zero.
    # If its rolling friction held no better than its axial one it would skid and the chassis
    # would go along +y; it grips, so the chassis turns about it as J^-1 says: the contact of
    # wheel 0 does not move along its rolling direction.
    target = wheel_speeds_for((0.0, 1.0, 0.0)) * np.array([0.0, 1.0, 1.0])
    world = make_world([robot((0.0, 0.0, 0.0))])
    run_until(world, lambda: world.tick >= 150, 150, ramp_towards(world, target))
    measured = robot_frame_velocity(world)
    expected = np.linalg.solve(J, ROBOT.wheel_radius_m * target)  # (0, 1/3, 5/3)
    assert measured == pytest.approx(expected, abs=0.03)
    assert abs(J[0] @ measured) < 0.01  # wheel 0's rolling direction: no skid


# Along each wheel's axle the clamped set-points keep the commanded direction (the other two
# wheels clamp equally), so the motion they ask for is feasible; and a pure spin.
FAR_BEYOND_LIMITS = [(10.0 * math.cos(a), 10.0 * math.sin(a), 0.0)
                     for a in (0.0, math.pi / 3.0, 2.0 * math.pi / 3.0)] + [(0.0, 0.0, 20.0)]


@pytest.mark.parametrize("command", FAR_BEYOND_LIMITS)
def test_setpoints_are_clamped_and_torque_is_limited(command) -> None:
    world = make_world([robot((0.0, 0.0, 0.0))])
    motors = [world.model.actuator(model.wheel_actuator("blue", 1, i)).id for i in range(3)]
    peak_speed = peak_torque = 0.0
    for sign, ticks in ((1.0, 150), (-1.0, 250)):  # up to full speed, then reverse
        world.set_wheel_setpoints("blue", 1, sign * wheel_speeds_for(command))
        for _ in range(ticks):
            world.advance()
            assert np.all(np.abs(world.data.ctrl[motors]) <= ROBOT.max_wheel_speed_rad_s)
            peak_speed = max(peak_speed, *np.abs(world.truth().robots[0].wheel_speeds_rad_s))
            peak_torque = max(peak_torque, *np.abs(world.data.actuator_force[motors]))
    assert peak_speed <= ROBOT.max_wheel_speed_rad_s + 0.3
    assert peak_speed > ROBOT.max_wheel_speed_rad_s - 0.5  # it does get there
    assert peak_torque == pytest.approx(ROBOT.max_wheel_torque_nm)  # saturated, never above


@pytest.mark.parametrize("direction", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)])
def test_robot_stays_level_accelerating_at_the_wheel_limits(direction) -> None:
    world = make_world([robot((0.0, 0.0, 0.0))])
    full = wheel_speeds_for(direction)
    full *= ROBOT.max_wheel_speed_rad_s / np.max(np.abs(full))
    worst = 0.0
    for target in (full, -full, np.zeros(3)):  # the reversal takes the most torque
        world.set_wheel_setpoints("blue", 1, target)
        for _ in range(60):
            world.advance()
            worst = max(worst, tilt_rad(world))
    assert math.degrees(worst) < 3.0
    assert abs(world.data.qpos[2]) < 0.005  # still on its wheels


def test_wheel_accelerations_are_the_change_of_speed_over_a_tick() -> None:
    world = make_world([robot((0.0, 0.0, 0.0))])
    world.set_wheel_setpoints("blue", 1, np.array([5.0, -5.0, 5.0]))
    before = np.array(world.truth().robots[0].wheel_speeds_rad_s)
    world.advance()
    truth = world.truth().robots[0]
    expected = (np.array(truth.wheel_speeds_rad_s) - before) / TIMING.tick_s
    assert np.array(truth.wheel_accels_rad_s2) == pytest.approx(expected)
    assert np.all(np.abs(expected) > 1.0)


def test_setpoints_ramp_linearly_across_the_substeps_of_a_tick(monkeypatch) -> None:
    world = make_world([robot((0.0, 0.0, 0.0))])
    motor = world.model.actuator(model.wheel_actuator("blue", 1, 0)).id
    seen: list[float] = []
    step = mujoco.mj_step

    def spy(m, d) -> None:
        seen.append(float(d.ctrl[motor]))
        step(m, d)

    world.set_wheel_setpoints("blue", 1, np.array([10.0, 0.0, 0.0]))
    monkeypatch.setattr(mujoco, "mj_step", spy)
    world.advance()
    world.advance()
    n = substeps_per_tick(TIMING)
    assert seen == pytest.approx([10.0 * k / n for k in range(1, n + 1)] + [10.0] * n)


def test_a_robot_that_starts_moving_keeps_moving() -> None:
    velocity = (0.8, -0.4, 0.5)
    world = make_world([robot((0.0, 0.0, 1.0), velocity=velocity)])
    assert robot_frame_velocity(world) == pytest.approx(velocity, abs=1e-9)
    for _ in range(50):
        world.advance()
        assert robot_frame_velocity(world) == pytest.approx(velocity, abs=0.05)


def test_setpoints_need_one_finite_value_per_wheel() -> None:
    world = make_world([robot((0.0, 0.0, 0.0))])
    with pytest.raises(ValueError):
        world.set_wheel_setpoints("blue", 1, np.zeros(4))
    with pytest.raises(ValueError):
        world.set_wheel_setpoints("blue", 1, np.array([0.0, math.nan, 0.0]))
    with pytest.raises(KeyError):
        world.set_wheel_setpoints("yellow", 1, np.zeros(3))


# ---------------------------------------------------------------------------------------------
# Time


def test_time_is_ticks_times_tick_s() -> None:
    world = make_world()
    for _ in range(7):
        world.advance()
    assert world.tick == 7
    assert world.t == 7 * TIMING.tick_s
    assert world.data.time == pytest.approx(world.t)


def test_a_tick_must_be_a_whole_number_of_physics_steps() -> None:
    assert substeps_per_tick(TIMING) == 5

    class Uneven:
        tick_s = 0.01
        physics_step_s = 0.003

    with pytest.raises(ValueError):
        substeps_per_tick(Uneven())  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# Obstacles and the ball


def test_moving_obstacle_keeps_its_velocity_and_pushes_the_ball() -> None:
    obstacle = ObstacleSpec(position=(-2.0, 0.0), velocity=(1.0, 0.0), radius=0.25)
    world = make_world(ball=BallStart(position=(-1.0, 0.0)), obstacles=[obstacle])
    ball_r = BallConfig().radius_m
    gaps, ball_x = [], []
    for _ in range(300):
        world.advance()
        truth = world.truth()
        gaps.append(math.dist(truth.ball.position, truth.obstacles[0].position))
        ball_x.append(truth.ball.position[0])
    assert truth.obstacles[0].position == pytest.approx((-2.0 + world.t, 0.0))
    assert truth.obstacles[0].velocity == (1.0, 0.0)
    mocap = world.model.body_mocapid[world.model.body(model.obstacle_body(0)).id]
    assert world.data.mocap_pos[mocap, 0] == pytest.approx(-2.0 + world.t, abs=0.01)
    assert truth.ball.position[0] > truth.obstacles[0].position[0]  # still ahead of it
    assert ball_x[-1] - ball_x[-101] > 0.9  # it kept pace over the last second: pushed along
    assert min(gaps) > obstacle.radius + ball_r - 0.01  # no deep penetration


def test_ball_bounces_off_a_static_obstacle() -> None:
    speed, radius = 2.0, 0.25
    world = make_world(ball=BallStart(position=(-1.0, 0.0), velocity=(speed, 0.0)),
                       obstacles=[ObstacleSpec(position=(0.0, 0.0), radius=radius)])
    run_until(world, lambda: world.truth().ball.velocity[0] < 0.0, 100)
    rebound, closest = 0.0, math.inf
    for _ in range(30):
        world.advance()
        truth = world.truth()
        rebound = min(rebound, truth.ball.velocity[0])
        closest = min(closest, math.dist(truth.ball.position, (0.0, 0.0)))
    assert rebound < -0.3 * speed  # a real rebound, not just a stop
    assert closest > radius + BallConfig().radius_m - 0.02
    assert world.truth().obstacles[0].position == (0.0, 0.0)


def test_ball_fits_between_the_flippers_and_stays() -> None:
    holding = ROBOT.ball_holding_distance_m
    world = make_world([robot((0.0, 0.0, 0.0))], ball=BallStart(position=(holding, 0.0)))
    ball_geom = world.model.geom(model.BALL_GEOM).id
    deepest = 0.0
    for _ in range(100):
        world.advance()
        contacts = world.data.contact
        touching = (contacts.geom == ball_geom).any(axis=1)
        deepest = min(deepest, *contacts.dist[touching])
    assert deepest > -0.002  # 2 mm of soft-contact penetration at most
    assert world.truth().ball.position == pytest.approx((holding, 0.0), abs=0.01)
    assert world.truth().collisions == 0  # the ball does not count


@pytest.mark.parametrize("offset_m", [0.01, 0.015])
@pytest.mark.parametrize(("friction", "tip_m", "slides_in"),
                         [(0.2, 0.0, True), (0.5, 0.0, False), (0.5, 0.006, True)])
def test_a_ball_pushed_in_off_the_axis_slides_in_only_past_smooth_tips(
        friction: float, tip_m: float, slides_in: bool, offset_m: float) -> None:
    """Driven at 0.2 m/s into a ball at rest 1-1.5 cm off its axis (section 7.4's ball, which
    rolls on easily), the robot brings it within 2 cm of the face within a second if a flipper
    tip's contact angle (tangent 0.46-0.59) is steeper than the tip's friction (0.2: the whole
    flipper, or its last 6 mm alone); at 0.5 the ball wedges between the tips and is pushed
    along 2.7-4.4 cm out."""
    ball = BallConfig(rolling_resistance=0.0036)
    config = RobotConfig(flipper_friction=friction, flipper_tip_length_m=tip_m,
                         flipper_tip_friction=0.2)
    world = make_world([robot((0.0, 0.0, 0.0), config=config)],
                       ball=BallStart(position=(0.6, offset_m)), ball_config=ball)
    each_tick = ramp_towards(world, wheel_speeds_for((0.2, 0.0, 0.0)))

    def ball_x() -> float:
        r, b = world.truth().robots[0], world.truth().ball
        return b.position[0] - r.pose[0]

    run_until(world, lambda: world.truth().robots[0].ball_contact, 300, each_tick)
    closest = math.inf
    for _ in range(100):
        each_tick()
        world.advance()
        closest = min(closest, ball_x())
    assert (closest <= ROBOT.ball_holding_distance_m + 0.02) == slides_in



@pytest.mark.parametrize("handler_m_s", [0.0, 1.0])
def test_a_ball_handler_pulls_in_a_ball_met_off_the_axis_and_holds_it_through_braking(
        handler_m_s: float) -> None:
    """Driven at 1 m/s into a ball at rest 4 cm off its axis: the passive flippers wedge it
    between their tips and, as the robot brakes at the wheels' limit, it rolls off; the
    handler's rollers bring it onto the face and keep it there while the robot stops."""
    config = RobotConfig(ball_handler_speed_m_s=handler_m_s)
    world = make_world([robot((0.0, 0.0, 0.0), velocity=(1.0, 0.0, 0.0), config=config)],
                       ball=BallStart(position=(0.8, 0.04)),
                       ball_config=BallConfig(rolling_resistance=0.0036))
    held = ROBOT.ball_holding_distance_m + 0.03  # possession's margin

    def ball_x() -> float:
        r, b = world.truth().robots[0], world.truth().ball
        return b.position[0] - r.pose[0]

    run_until(world, lambda: world.truth().robots[0].ball_contact, 100)
    closest = math.inf
    for _ in range(50):  # 1 s on at 1 m/s
        world.advance()
        closest = min(closest, ball_x())
    brake = ramp_towards(world, np.zeros(3))
    run_until(world, lambda: abs(world.truth().robots[0].velocity[0]) < 0.01, 100, brake)
    for _ in range(25):
        brake()
        world.advance()
    stays = ball_x() <= held and math.hypot(*world.truth().ball.velocity) < 0.05
    assert (closest <= held) == stays == (handler_m_s > 0.0), (closest, ball_x())


# ---------------------------------------------------------------------------------------------
# Collisions


def test_collisions_count_onsets_with_obstacles_not_with_floor_or_ball() -> None:
    world = make_world([robot((0.0, 0.0, 0.0))], ball=BallStart(position=(0.0, 2.0)),
                       obstacles=[ObstacleSpec(position=(1.5, 0.0), radius=0.25)])
    forward = ramp_towards(world, wheel_speeds_for((0.5, 0.0, 0.0)))
    backward = ramp_towards(world, wheel_speeds_for((-0.5, 0.0, 0.0)))
    # First touch: a flipper tip (gap/2 off the centre line) meets the cylinder.
    tip = ROBOT.chassis_apothem_m + ROBOT.flipper_length_m
    contact_x = 1.5 - math.sqrt(0.25**2 - (ROBOT.flipper_gap_m / 2.0) ** 2) - tip
    run_until(world, lambda: world.truth().collisions >= 1, 400, forward)
    assert world.truth().collisions == 1
    assert world.truth().robots[0].pose[0] == pytest.approx(contact_x, abs=0.02)
    run_until(world, lambda: world.tick >= 500, 500, forward)  # keep pushing: same contact
    assert world.truth().collisions == 1
    run_until(world, lambda: world.truth().robots[0].pose[0] < 0.5, 400, backward)
    assert world.truth().collisions == 1
    run_until(world, lambda: world.truth().collisions >= 2, 400, forward)
    assert world.truth().collisions == 2


@pytest.mark.parametrize("start", [(9.0, 3.0), (8.4, 1.06)], ids=["wall", "goal post"])
def test_collisions_count_walls_and_goals(start: tuple[float, float]) -> None:
    world = make_world([robot((*start, 0.0))])
    forward = ramp_towards(world, wheel_speeds_for((0.5, 0.0, 0.0)))
    run_until(world, lambda: world.truth().collisions >= 1, 300, forward)
    run_until(world, lambda: world.tick >= 300, 300, forward)
    assert world.truth().collisions == 1


def test_robot_robot_contact_counts_once_per_onset() -> None:
    blue = robot((-0.5, 0.0, 0.0), velocity=(0.5, 0.0, 0.0))
    yellow = robot((0.5, 0.0, math.pi), velocity=(0.5, 0.0, 0.0), team="yellow")
    world = make_world([blue, yellow])  # their set-points keep them driving at each other
    run_until(world, lambda: world.truth().collisions >= 1, 200)
    run_until(world, lambda: world.tick >= 250, 250)  # pushing nose to nose
    assert world.truth().collisions == 1


# ---------------------------------------------------------------------------------------------
# Determinism


def scripted_run(seed: int, read_camera_first: bool) -> list:
    world = make_world(
        [robot((0.0, 0.0, 0.0)), robot((2.0, 1.0, 1.0), team="yellow", id=3)],
        ball=BallStart(position=(1.0, 0.5), velocity=(-0.5, 0.2)),
        obstacles=[ObstacleSpec(position=(-2.0, 1.0), velocity=(0.3, 0.0))],
        seed=seed,
    )
    order = ("camera", "odometry", "fix") if read_camera_first else ("odometry", "fix", "camera")
    out: list[bytes] = []
    for k in range(60):
        world.set_wheel_setpoints("blue", 1, np.array([3.0, -2.0, 1.0]) * math.sin(0.1 * k))
        world.set_wheel_setpoints("yellow", 3, np.array([-1.0, 2.0, 2.0]))
        world.advance()
        for team, id in (("blue", 1), ("yellow", 3)):
            readings = {sensor: getattr(world, sensor)(team, id) for sensor in order}
            out.extend(messages.encode(readings[s]) for s in ("odometry", "fix", "camera"))
        out.append(messages.encode(world.truth()))
    return out


def test_same_seed_gives_bit_identical_results_whatever_the_reading_order() -> None:
    a = scripted_run(seed=7, read_camera_first=False)
    b = scripted_run(seed=7, read_camera_first=True)
    assert a == b  # the encoded bytes: bit-for-bit
    c = scripted_run(seed=8, read_camera_first=False)
    assert a != c


def test_truth_reports_which_robot_touches_the_ball():
    """A ball resting against the front face touches; one a metre away does not."""
    from mermaid_lite.config import BallConfig, FieldConfig, NoiseConfig, RobotConfig, TimingConfig
    from mermaid_lite.scenario import BallStart, RobotStart
    from world.sim import RobotEntry, World

    robot = RobotConfig()
    entries = [RobotEntry(team="blue", id=1, config=robot, start=RobotStart(pose=(0.0, 0.0, 0.0))),
               RobotEntry(team="blue", id=2, config=robot, start=RobotStart(pose=(-1.3, 0.0, 0.0)))]
    ball = BallStart(position=(robot.ball_holding_distance_m + 0.002, 0.0), velocity=(-0.3, 0.0))
    world = World(FieldConfig(), BallConfig(), entries, ball, [], NoiseConfig(), TimingConfig(), 0)
    touched = [False, False]
    for _ in range(20):
        world.advance()
        for k, r in enumerate(world.truth().robots):
            touched[k] |= r.ball_contact
    assert touched == [True, False]
