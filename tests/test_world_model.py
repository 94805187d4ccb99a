"""The MJCF model: geometry, masses, wheels and their contact pairs, field, goals, obstacles."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from mermaid_lite.config import BallConfig, FieldConfig, RobotConfig, TimingConfig
from mermaid_lite.scenario import BallStart, ObstacleSpec, RobotStart
from world import model

ROBOT = RobotConfig()
FOUR_WHEELS = RobotConfig(wheel_angles_rad=(math.pi / 4, 3 * math.pi / 4, -3 * math.pi / 4,
                                            -math.pi / 4))


def compile_world(
    robots: list[model.RobotEntry] | None = None,
    ball: BallStart | None = None,
    obstacles: list[ObstacleSpec] | None = None,
    field: FieldConfig = FieldConfig(),
) -> tuple[mujoco.MjModel, mujoco.MjData]:
    xml = model.build_mjcf(field, BallConfig(), robots or [], ball, obstacles or [],
                           TimingConfig())
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return m, d


def one_robot(pose=(0.0, 0.0, 0.0), config: RobotConfig = ROBOT):
    return compile_world([model.RobotEntry("blue", 1, config, RobotStart(pose=pose))])


def ray(m, d, origin, direction) -> tuple[float, str]:
    """Distance along a unit ray to the first geom it hits and its name (-1, "" if none)."""
    geom = np.zeros(1, dtype=np.int32)
    dist = mujoco.mj_ray(m, d, np.asarray(origin, float), np.asarray(direction, float), None, 1,
                         -1, geom)
    return dist, m.geom(geom[0]).name if geom[0] >= 0 else ""


def test_options_follow_the_platform_notes() -> None:
    xml = model.build_mjcf(FieldConfig(), BallConfig(), [], None, [], TimingConfig())
    assert '<compiler angle="radian"' in xml
    m = mujoco.MjModel.from_xml_string(xml)
    assert m.opt.timestep == TimingConfig().physics_step_s
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.opt.impratio == 10.0


@pytest.mark.parametrize("config", [ROBOT, FOUR_WHEELS])
@pytest.mark.parametrize("theta", [0.0, 2.0])
def test_wheels_sit_at_L_gamma_with_radial_axles(config: RobotConfig, theta: float) -> None:
    m, d = one_robot((1.0, 2.0, theta), config)
    c, s = math.cos(theta), math.sin(theta)
    for i, gamma in enumerate(config.wheel_angles_rad):
        joint = m.joint(model.wheel_joint("blue", 1, i))
        local = np.array([math.cos(gamma), math.sin(gamma)])
        radial = np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])
        centre = d.xanchor[joint.id]
        assert centre[:2] == pytest.approx([1.0, 2.0] + config.wheel_distance_m * radial)
        assert centre[2] == pytest.approx(config.wheel_radius_m)
        # The hinge points from the wheel to the chassis centre: phi_dot > 0 rolls the contact
        # along (-sin g, cos g), so r phi_dot = [-sin g, cos g, L] . v (A1.6).
        assert d.xaxis[joint.id] == pytest.approx([*-radial, 0.0])


def test_wheel_contacts_are_floor_pairs_with_low_friction_along_the_axle() -> None:
    m, d = one_robot((0.0, 0.0, 0.7))
    floor = m.geom(model.FLOOR_GEOM).id
    for i in range(ROBOT.n_wheels):
        capsule = m.geom(model.wheel_geom("blue", 1, i))
        assert capsule.contype[0] == 0 and capsule.conaffinity[0] == 0
        axle = d.xaxis[m.joint(model.wheel_joint("blue", 1, i)).id]
        contacts = [k for k in range(d.ncon) if capsule.id in d.contact.geom[k]]
        assert contacts, "each wheel touches the floor"
        for k in contacts:
            assert floor in d.contact.geom[k]
            tangent1 = d.contact.frame[k][3:6]
            assert abs(tangent1 @ axle) == pytest.approx(1.0)  # first friction axis = axle
            axial, rolling = d.contact.friction[k][:2]
            assert axial < 0.01 * rolling


def test_robot_mass_is_total_and_centre_of_mass_is_low_and_central() -> None:
    for config in (ROBOT, FOUR_WHEELS, RobotConfig(ball_handler_speed_m_s=1.0)):
        m, d = one_robot(config=config)
        body = m.body(model.chassis_body("blue", 1)).id
        assert m.body_subtreemass[body] == pytest.approx(config.mass_kg)
        com = d.subtree_com[body]
        assert com[:2] == pytest.approx([0.0, 0.0], abs=1e-9)
        # Tipping needs a/g > d/h; d >= L cos(60 deg) = 0.1 m for three wheels. Keep h well
        # under d g / 2.2 m/s^2 (ERRATA 9) = 0.45 m.
        assert com[2] < 0.12


def test_too_light_a_robot_is_rejected() -> None:
    with pytest.raises(ValueError):
        model.chassis_masses(RobotConfig(mass_kg=2.0))


@pytest.mark.parametrize("theta", [0.0, 1.0])
def test_chassis_is_a_hexagon_with_its_front_face_at_plus_x(theta: float) -> None:
    m, d = one_robot((0.0, 0.0, theta))
    a = ROBOT.chassis_apothem_m
    height = ROBOT.chassis_height_m - 0.05  # above the flippers and the wheels
    for k in range(6):
        normal = theta + k * math.pi / 3.0  # face normals at multiples of 60 deg
        direction = np.array([-math.cos(normal), -math.sin(normal), 0.0])
        dist, name = ray(m, d, -2.0 * direction + [0.0, 0.0, height], direction)
        assert 2.0 - dist == pytest.approx(a, abs=1e-5), name
        corner = normal + math.pi / 6.0
        direction = np.array([-math.cos(corner), -math.sin(corner), 0.0])
        dist, _ = ray(m, d, -2.0 * direction + [0.0, 0.0, height], direction)
        assert 2.0 - dist == pytest.approx(ROBOT.footprint_radius_m, abs=1e-5)


def test_flippers_leave_exactly_the_gap_in_front_of_the_front_face() -> None:
    m, d = one_robot()
    z = ROBOT.ball_radius_m
    x = ROBOT.chassis_apothem_m + ROBOT.flipper_length_m / 2.0
    for sign in (1.0, -1.0):
        dist, name = ray(m, d, [x, 0.0, z], [0.0, sign, 0.0])
        assert dist == pytest.approx(ROBOT.flipper_gap_m / 2.0)
        assert "flipper" in name
    # They reach flipper_length_m beyond the front face.
    tip = ROBOT.chassis_apothem_m + ROBOT.flipper_length_m
    y = ROBOT.flipper_gap_m / 2.0 + ROBOT.flipper_thickness_m / 2.0
    dist, name = ray(m, d, [1.0, y, z], [-1.0, 0.0, 0.0])
    assert 1.0 - dist == pytest.approx(tip) and "flipper" in name
    # Between them, the ball meets the front face (the kicker plate is flush with it).
    dist, _ = ray(m, d, [1.0, 0.0, z], [-1.0, 0.0, 0.0])
    assert 1.0 - dist == pytest.approx(ROBOT.chassis_apothem_m)


def test_a_smooth_tip_has_its_own_friction_and_leaves_the_flippers_mass_and_shape() -> None:
    tipped = RobotConfig(flipper_tip_length_m=0.006, flipper_tip_friction=0.2)
    m, d = one_robot(config=tipped)
    z = tipped.ball_radius_m
    tip = tipped.chassis_apothem_m + tipped.flipper_length_m
    for sign in (1.0, -1.0):
        for x, friction in ((tip - 0.003, 0.2), (tip - 0.009, tipped.flipper_friction)):
            dist, name = ray(m, d, [x, 0.0, z], [0.0, sign, 0.0])
            assert dist == pytest.approx(tipped.flipper_gap_m / 2.0), name
            assert m.geom(name).friction[0] == pytest.approx(friction), name
    body = m.body(model.chassis_body("blue", 1)).id
    assert m.body_subtreemass[body] == pytest.approx(tipped.mass_kg)
    y = tipped.flipper_gap_m / 2.0 + tipped.flipper_thickness_m / 2.0
    dist, name = ray(m, d, [1.0, y, z], [-1.0, 0.0, 0.0])
    assert 1.0 - dist == pytest.approx(tip) and name.endswith("_tip")
    with pytest.raises(ValueError, match="flipper_tip_length_m"):
        RobotConfig(flipper_tip_length_m=tipped.flipper_length_m)


def test_kicker_is_held_retracted_by_a_position_servo() -> None:
    m, _ = one_robot()
    joint = m.joint(model.kicker_joint("blue", 1))
    assert joint.type[0] == mujoco.mjtJoint.mjJNT_SLIDE
    servos = [a for a in range(m.nu) if m.actuator_trnid[a, 0] == joint.id]
    assert len(servos) == 1
    assert m.actuator_biastype[servos[0]] == mujoco.mjtBias.mjBIAS_AFFINE  # a position servo


def test_motors_are_velocity_servos_with_torque_and_speed_limits() -> None:
    m, _ = one_robot()
    for i in range(ROBOT.n_wheels):
        motor = m.actuator(model.wheel_actuator("blue", 1, i))
        assert motor.trnid[0] == m.joint(model.wheel_joint("blue", 1, i)).id
        assert motor.gainprm[0] == model.WHEEL_SERVO_KV_NM_S_PER_RAD
        assert motor.biasprm[2] == -model.WHEEL_SERVO_KV_NM_S_PER_RAD  # force = kv (ctrl - speed)
        assert motor.forcerange == pytest.approx([-4.0, 4.0])
        assert motor.ctrlrange == pytest.approx([-30.0, 30.0])


def test_ball_rolls_with_rolling_friction_and_priority() -> None:
    m, _ = compile_world(ball=BallStart(position=(1.0, 2.0)))
    ball = m.geom(model.BALL_GEOM)
    assert ball.condim[0] == 6
    assert ball.priority[0] > m.geom(model.FLOOR_GEOM).priority[0]
    assert ball.friction[2] == pytest.approx(1.4 * 0.015 * 0.11)  # 2.31e-3 m
    assert m.body_mass[m.body(model.BALL_BODY).id] == pytest.approx(0.45)
    assert ball.size[0] == pytest.approx(0.11)


def test_lines_are_visual_only_and_inside_the_field() -> None:
    field = FieldConfig()
    m, _ = compile_world(field=field)
    lines = [g for g in range(m.ngeom) if m.geom(g).name.startswith("line/")]
    assert len(lines) == len(model.field_line_segments(field))
    for g in lines:
        assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0
    for a, b in model.field_line_segments(field):
        for x, y in (a, b):
            assert abs(x) <= field.length_m / 2.0 + 1e-9 and abs(y) <= field.width_m / 2.0 + 1e-9


def test_centre_circle_has_the_configured_radius() -> None:
    field = FieldConfig(centre_circle_radius_m=1.5)
    points = [p for seg in model.field_line_segments(field) for p in seg]
    on_circle = [math.hypot(*p) for p in points if abs(math.hypot(*p) - 1.5) < 1e-9]
    assert len(on_circle) >= model.CIRCLE_SEGMENTS


def test_goals_block_the_ball_at_the_back_and_the_posts() -> None:
    field = FieldConfig()
    m, d = compile_world(field=field)
    z = 0.11
    hx = field.length_m / 2.0
    for sign, goal in ((1.0, model.YELLOW_GOAL), (-1.0, model.BLUE_GOAL)):
        # Through the mouth to the back net.
        dist, name = ray(m, d, [0.0, 0.0, z], [sign, 0.0, 0.0])
        assert dist == pytest.approx(hx + field.goal_depth_m)
        assert name.startswith(goal)
        # Along the goal line the post stands at the edge of the mouth.
        dist, name = ray(m, d, [sign * (hx + model.GOAL_POST_RADIUS_M), 0.0, z], [0.0, 1.0, 0.0])
        assert dist == pytest.approx(field.goal_width_m / 2.0) and "post" in name


@pytest.mark.parametrize("walls", [True, False])
def test_walls_surround_the_run_off_area_if_configured(walls: bool) -> None:
    field = FieldConfig(walls=walls)
    m, d = compile_world(field=field)
    dist, name = ray(m, d, [0.0, 0.0, 0.1], [0.0, 1.0, 0.0])
    if walls:
        assert dist == pytest.approx(field.width_m / 2.0 + field.margin_m)
        assert name.startswith(model.WALLS_BODY)
    else:
        assert dist == -1.0  # nothing there


def test_obstacles_are_fixed_or_mocap_cylinders() -> None:
    m, d = compile_world(obstacles=[ObstacleSpec(position=(1.0, 2.0), radius=0.3),
                                    ObstacleSpec(position=(-1.0, 0.0), velocity=(0.5, 0.0))])
    static = m.body(model.obstacle_body(0))
    moving = m.body(model.obstacle_body(1))
    assert static.mocapid[0] == -1 and static.jntnum[0] == 0
    assert moving.mocapid[0] >= 0
    assert d.xpos[static.id][:2] == pytest.approx([1.0, 2.0])
    dist, _ = ray(m, d, [1.0, 0.0, 0.1], [0.0, 1.0, 0.0])
    assert dist == pytest.approx(2.0 - 0.3)
    assert m.nq == 0  # neither has a joint


def test_robots_start_at_their_pose() -> None:
    robots = [model.RobotEntry("blue", 1, ROBOT, RobotStart(pose=(1.0, -2.0, 2.5))),
              model.RobotEntry("yellow", 4, FOUR_WHEELS, RobotStart(pose=(-3.0, 1.0, -1.0)))]
    m, d = compile_world(robots)
    for r in robots:
        body = m.body(model.chassis_body(r.team, r.id)).id
        x, y, theta = r.start.pose
        assert d.xpos[body] == pytest.approx([x, y, 0.0])
        assert math.atan2(d.xmat[body][3], d.xmat[body][0]) == pytest.approx(theta)


def test_a_ball_handler_has_sprung_driven_rollers_at_the_tips() -> None:
    handled = RobotConfig(ball_handler_speed_m_s=1.0)
    m, d = one_robot(config=handled)
    z = handled.ball_radius_m
    tip = handled.chassis_apothem_m + handled.flipper_length_m
    r = handled.flipper_thickness_m / 2.0
    for side, sign in (("left", 1.0), ("right", -1.0)):
        # At the roller's axis it reaches HANDLER_PROTRUSION_M into the gap; behind it, the face.
        dist, name = ray(m, d, [tip - r, 0.0, z], [0.0, sign, 0.0])
        assert dist == pytest.approx(handled.flipper_gap_m / 2.0 - model.HANDLER_PROTRUSION_M)
        assert name.endswith(f"handler_{side}_roller")
        assert m.geom(name).friction[0] == pytest.approx(handled.ball_handler_friction)
        dist, name = ray(m, d, [tip - 3.0 * r, 0.0, z], [0.0, sign, 0.0])
        assert dist == pytest.approx(handled.flipper_gap_m / 2.0) and name.endswith(side)
        slide = m.joint(model.handler_slide("blue", 1, side))
        assert slide.type[0] == mujoco.mjtJoint.mjJNT_SLIDE and slide.range[1] > 0.0
        spin = m.joint(model.handler_joint("blue", 1, side))
        assert spin.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        motor = m.actuator(model.handler_actuator("blue", 1, side))
        assert motor.forcerange[1] == pytest.approx(handled.ball_handler_torque_nm)
    with pytest.raises(ValueError, match="ball_handler_speed_m_s"):
        RobotConfig(ball_handler_speed_m_s=1.0, flipper_tip_length_m=0.006)
