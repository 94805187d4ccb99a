"""MJCF model of the world: MSL field, goals, walls, omnidirectional robots, ball, obstacles.

Pure: configurations and initial poses in, an MJCF XML string out (no files, no MuJoCo calls).
Every body is built at its initial pose, so the model alone shows the scene; velocities are
set by `world.sim.World`.

Frames (as in `mermaid_lite.config`): world at the field centre, x towards the yellow goal, z
up; robot at the chassis centre on the floor, x towards the flippers (the front face).

Wheels (A1.6): wheel i sits at L (cos g_i, sin g_i), its axle is radial and it rolls along
(-sin g_i, cos g_i). Its hinge axis points from the wheel towards the chassis centre, so a
positive wheel speed moves the rim's contact point along the rolling direction: r phi_dot_i =
[-sin g_i, cos g_i, L] . (vx, vy, omega) (A1.7; ERRATA 1 for the general row). A wheel is a
capsule along its axle that touches only the floor, through an explicit contact pair whose
friction is small along the capsule axis (the rollers) and large along the rolling direction
(PLATFORM-NOTES, MuJoCo). Contact frames of a capsule-plane pair have the capsule axis as their
first tangent, so the pair's first friction coefficient is the one along the axle.

Contact parameters are decided by geom priority (the higher one's condim, friction and solref
apply): robot parts (damped, so robots do not bounce) > hard field objects (obstacles, goals,
walls: a lightly damped contact, so the ball bounces off them) > ball (condim 6 with rolling
friction, so it rolls on the floor with resistance C_rr) > floor.

Naming: robot parts under `robot_prefix(team, id)`; the ball `ball`; scenario obstacles
`obstacle/<k>` in scenario order; `goal/yellow` (+x), `goal/blue` (-x); `walls`; `floor`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

from mermaid_lite.config import BallConfig, FieldConfig, RobotConfig, TimingConfig
from mermaid_lite.scenario import BallStart, ObstacleSpec, RobotStart

# --- Solver -----------------------------------------------------------------------------------
# Elliptic cones with a large impratio make rolling friction decelerate the ball at C_rr g at
# any speed (PLATFORM-NOTES). The `discrete` integrator (MuJoCo >= 4.0) solves the contacts
# together with the velocity servos' implicit damping. Under implicitfast, measured here, the
# servos' switch between implicit damping and saturated torque made the wheels judder (per-tick
# wheel accelerations of 15-25-25 rad/s^2 on a 22 rad/s^2 ramp), and the two coincident
# contacts of each wheel capsule built up opposing forces that snapped every few hundred ms
# (speed jumps of 0.1 rad/s at constant set-points); under `discrete` both are gone.
CONE = "elliptic"
IMPRATIO = 10.0  # dimensionless
INTEGRATOR = "discrete"
GRAVITY_M_S2 = 9.81

# --- Contact priorities and parameters ----------------------------------------------------------
FLOOR_PRIORITY = 0
BALL_PRIORITY = 1
HARD_PRIORITY = 2  # obstacles, goals, walls
ROBOT_PRIORITY = 3
FLOOR_FRICTION = (1.0, 0.005, 0.0001)  # sliding, torsional (m), rolling (m)
ROBOT_FRICTION = (0.5, 0.005, 0.0001)  # chassis and kicker (the flippers: RobotConfig)
HARD_FRICTION = (0.3, 0.005, 0.0001)
# Time constant (s), damping ratio: a soft, lightly damped spring, so the ball rebounds. The
# discrete integrator adds damping of order h / time constant, and replaces rows whose time
# constant x damping ratio is below the physics step by non-bouncing ones: measured rebound
# e = 0.4 at 1 m/s, 0.5 at 3 m/s, with 3 mm and 11 mm of penetration.
HARD_SOLREF = (0.05, 0.1)
BALL_SLIDING_FRICTION = 0.7
BALL_TORSIONAL_FRICTION_M = 0.005
BALL_CONDIM = 6
# Solid sphere rolling with rolling friction mu_roll: deceleration (5/7) mu_roll g / r, so
# mu_roll = 1.4 C_rr r gives C_rr g (4.2) (PLATFORM-NOTES).
BALL_ROLLING_FACTOR = 1.4  # mu_roll / (C_rr r), dimensionless

# --- Wheels and motors --------------------------------------------------------------------------
# Friction of the wheel-floor pairs. With elliptic cones, a wheel sliding along its axle needs
# some slip along its rolling direction to transmit traction there, in proportion to the axial
# coefficient: 0.001 (a roller bearing's rolling resistance) keeps that slip small.
WHEEL_AXIAL_FRICTION = 0.001  # along the axle: the rollers turn freely
WHEEL_ROLLING_FRICTION = 1.2  # along the rolling direction: rubber on carpet
WHEEL_PAIR_CONDIM = 3
# A capsule touches a plane at both ends of its segment. A wheel-wide capsule would touch at
# L -+ w/2 and scrub (full slip, opposite ways) whenever the robot turns, losing a fifth of
# its yaw rate; a very short one touches at one point (two coincident contacts), as a Swedish
# wheel's roller does. The visual cylinder keeps the wheel's width.
WHEEL_CONTACT_HALF_LENGTH_M = 1e-6
# Velocity servo gain, N m per rad/s (4 N m at 0.4 rad/s of error). Swept 5-30 on the thesis'
# stabilisation run (section 7.1): 10 follows the driver's 22 rad/s^2 ramps most closely; a
# softer servo lags more as the load changes, a stiffer one saturates and catches up later.
WHEEL_SERVO_KV_NM_S_PER_RAD = 10.0
# Rotor inertia seen at the wheel through the 21:1 gear: about 6.5e-6 kg m^2 (a RE35-class
# rotor) times 21^2.
WHEEL_ARMATURE_KG_M2 = 6.5e-6 * 21.0**2
WHEEL_BEARING_DAMPING_NM_S_PER_RAD = 1e-3

# --- Chassis ------------------------------------------------------------------------------------
HEX_SIDES = 6
CHASSIS_CLEARANCE_M = 0.03  # floor to the underside of the base plate
BASE_PLATE_THICKNESS_M = 0.05
BASE_PLATE_MASS_FRACTION = 0.8  # of the chassis' own mass: batteries and motors sit low
# Ballast in the base plate, placed to bring the centre of mass onto the chassis' vertical axis
# (the flippers and kicker sit at the front): the robot then spins without a centripetal load.
BALLAST_MASS_KG = 1.0
BALLAST_SIZE_M = 0.04  # edge of the ballast cube
FLIPPER_ROOT_OVERLAP_M = 0.03  # flippers start this far inside the front face
FLIPPER_BOTTOM_M = 0.03  # height of the flippers' lower edge above the floor
FLIPPER_TOP_M = 0.18
FLIPPER_MASS_KG = 0.2  # each, with its ball handler's roller if any
HANDLER_ROLLER_MASS_KG = 0.03
# Each roller rides on a sprung slide across the gap: at rest it reaches this far into it, so
# a ball between the tips is gripped by both, and a ball pushes it out against the spring
# (preloaded to HANDLER_PRELOAD_N, stiffer by HANDLER_SPRING_N_PER_M).
HANDLER_PROTRUSION_M = 0.005
HANDLER_TRAVEL_M = 0.015
HANDLER_SPRING_N_PER_M = 200.0
HANDLER_PRELOAD_N = 2.0
HANDLER_SLIDE_DAMPING_N_S_PER_M = 5.0
HANDLER_ROLLER_ARMATURE_KG_M2 = 1e-5  # the roller's gear motor's rotor, seen at the roller
# Velocity servo gain of a roller, N m per rad/s: the default torque limit at 10 rad/s (0.1 m/s
# at the surface) of error.
HANDLER_SERVO_GAIN = 0.005
KICKER_THICKNESS_M = 0.02
KICKER_WIDTH_M = 0.16
KICKER_HEIGHT_M = 0.08  # centred on the ball's centre height
KICKER_MASS_KG = 0.5
KICKER_STROKE_M = 0.05
KICKER_HOLD_KP_N_PER_M = 2000.0  # position servo holding the plate retracted
KICKER_DAMPING_N_S_PER_M = 60.0  # about critical for the plate on that spring

# --- Field furniture ----------------------------------------------------------------------------
LINE_HALF_THICKNESS_M = 0.0005  # painted lines: flat boxes just above the floor
CIRCLE_SEGMENTS = 64
FLOOR_BORDER_M = 1.0  # floor drawn this far beyond the run-off area
GOAL_POST_RADIUS_M = 0.06
NET_THICKNESS_M = 0.02
WALL_THICKNESS_M = 0.05
OBSTACLE_HEIGHT_M = 0.8  # MSL robots are at most 80 cm tall

# --- Colours (rgba) -----------------------------------------------------------------------------
GRASS_RGBA = (0.18, 0.45, 0.2, 1.0)
LINE_RGBA = (1.0, 1.0, 1.0, 1.0)
YELLOW_RGBA = (0.95, 0.85, 0.1, 1.0)
BLUE_RGBA = (0.15, 0.35, 0.9, 1.0)
NET_RGBA = (0.9, 0.9, 0.9, 0.35)
WALL_RGBA = (0.3, 0.3, 0.3, 1.0)
OBSTACLE_RGBA = (0.05, 0.05, 0.05, 1.0)
BALL_RGBA = (1.0, 0.45, 0.0, 1.0)
CHASSIS_RGBA = (0.15, 0.15, 0.15, 1.0)
UPPER_RGBA = (0.6, 0.6, 0.65, 1.0)
PART_RGBA = (0.75, 0.75, 0.75, 1.0)
WHEEL_RGBA = (0.1, 0.1, 0.1, 1.0)
VISUAL_GROUP = 1  # wheel look-alike cylinders
HIDDEN_GROUP = 3  # wheel capsules and ballast (hidden in the default viewer)

Point = tuple[float, float]
Point3 = tuple[float, float, float]


@dataclass(frozen=True)
class RobotEntry:
    """A robot of the world: who it is, what it is, where it starts.

    `team` and `id` name it; `start.team` and `start.id` are not used."""

    team: str
    id: int
    config: RobotConfig
    start: RobotStart


# ---------------------------------------------------------------------------------------------
# Names


def robot_prefix(team: str, robot_id: int) -> str:
    return f"robot/{team}/{robot_id}/"


def chassis_body(team: str, robot_id: int) -> str:
    return robot_prefix(team, robot_id) + "chassis"


def wheel_joint(team: str, robot_id: int, i: int) -> str:
    return robot_prefix(team, robot_id) + f"wheel{i}"


def wheel_actuator(team: str, robot_id: int, i: int) -> str:
    return robot_prefix(team, robot_id) + f"motor{i}"


def handler_joint(team: str, robot_id: int, side: str) -> str:
    return robot_prefix(team, robot_id) + f"handler_{side}"


def handler_slide(team: str, robot_id: int, side: str) -> str:
    return robot_prefix(team, robot_id) + f"handler_slide_{side}"


def handler_actuator(team: str, robot_id: int, side: str) -> str:
    return robot_prefix(team, robot_id) + f"handler_motor_{side}"


def wheel_geom(team: str, robot_id: int, i: int) -> str:
    return robot_prefix(team, robot_id) + f"wheel{i}/capsule"


def free_joint(team: str, robot_id: int) -> str:
    return robot_prefix(team, robot_id) + "free"


def kicker_joint(team: str, robot_id: int) -> str:
    return robot_prefix(team, robot_id) + "kicker"


def obstacle_body(k: int) -> str:
    return f"obstacle/{k}"


BALL_BODY = "ball"
BALL_JOINT = "ball/free"
BALL_GEOM = "ball/sphere"
FLOOR_GEOM = "floor"
YELLOW_GOAL = "goal/yellow"
BLUE_GOAL = "goal/blue"
WALLS_BODY = "walls"


# ---------------------------------------------------------------------------------------------
# Pure geometry


def ball_rolling_friction_m(ball: BallConfig) -> float:
    """mu_roll (a length) that makes a solid sphere decelerate at C_rr g."""
    return BALL_ROLLING_FACTOR * ball.rolling_resistance * ball.radius_m


def hexagon(apothem_m: float) -> list[Point]:
    """Vertices of a regular hexagon with a flat face at +x, `apothem_m` from the centre."""
    circumradius = apothem_m / math.cos(math.pi / HEX_SIDES)
    return [
        (circumradius * math.cos(a), circumradius * math.sin(a))
        for a in (math.pi / HEX_SIDES + k * 2.0 * math.pi / HEX_SIDES for k in range(HEX_SIDES))
    ]


def prism_vertices(outline: Sequence[Point], half_height_m: float) -> list[float]:
    """Flat vertex list of a prism over `outline`, centred on z = 0."""
    return [c for x, y in outline for z in (-half_height_m, half_height_m) for c in (x, y, z)]


def yaw_quaternion(theta: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation by `theta` about z."""
    return (math.cos(theta / 2.0), 0.0, 0.0, math.sin(theta / 2.0))


def field_line_segments(field: FieldConfig) -> list[tuple[Point, Point]]:
    """Centre lines of the painted markings: boundary, halfway line, areas, centre circle."""
    hx, hy = field.length_m / 2.0, field.width_m / 2.0
    segments: list[tuple[Point, Point]] = [
        ((-hx, -hy), (hx, -hy)),
        ((-hx, hy), (hx, hy)),
        ((-hx, -hy), (-hx, hy)),
        ((hx, -hy), (hx, hy)),
        ((0.0, -hy), (0.0, hy)),
    ]
    for sign in (1.0, -1.0):
        for depth, width in (
            (field.goal_area_length_m, field.goal_area_width_m),
            (field.penalty_area_length_m, field.penalty_area_width_m),
        ):
            x_line, x_inner, y = sign * hx, sign * (hx - depth), width / 2.0
            segments += [
                ((x_line, y), (x_inner, y)),
                ((x_line, -y), (x_inner, -y)),
                ((x_inner, -y), (x_inner, y)),
            ]
    circle = _circle(field.centre_circle_radius_m, CIRCLE_SEGMENTS)
    segments += list(zip(circle, circle[1:] + circle[:1]))
    return segments


def _circle(radius_m: float, n: int) -> list[Point]:
    return [
        (radius_m * math.cos(2.0 * math.pi * k / n), radius_m * math.sin(2.0 * math.pi * k / n))
        for k in range(n)
    ]


def flipper_box(config: RobotConfig, sign: float) -> tuple[Point3, Point3]:
    """(centre, half sizes) of the flipper on the left (sign +1) or right (-1), robot frame; with
    a ball handler, up to its roller's axis."""
    x_start = config.chassis_apothem_m - FLIPPER_ROOT_OVERLAP_M
    x_end = config.chassis_apothem_m + config.flipper_length_m
    if config.has_ball_handler:
        x_end -= config.flipper_thickness_m / 2.0
    centre = (
        (x_start + x_end) / 2.0,
        sign * (config.flipper_gap_m / 2.0 + config.flipper_thickness_m / 2.0),
        (FLIPPER_BOTTOM_M + FLIPPER_TOP_M) / 2.0,
    )
    half = ((x_end - x_start) / 2.0, config.flipper_thickness_m / 2.0,
            (FLIPPER_TOP_M - FLIPPER_BOTTOM_M) / 2.0)
    return centre, half


def handler_roller(config: RobotConfig, sign: float) -> Point3:
    """Axis (centre) of the ball handler's roller at the tip of the flipper on the left (sign +1)
    or right (-1), robot frame, at rest: the flipper's thickness across, its front flush with
    the flipper's end and its inner side HANDLER_PROTRUSION_M into the gap."""
    r = config.flipper_thickness_m / 2.0
    return (config.chassis_apothem_m + config.flipper_length_m - r,
            sign * (config.flipper_gap_m / 2.0 + r - HANDLER_PROTRUSION_M),
            (FLIPPER_BOTTOM_M + FLIPPER_TOP_M) / 2.0)


def kicker_centre(config: RobotConfig) -> Point3:
    """Kicker plate, retracted: its front flush with the front face, at the ball's centre height."""
    return (config.chassis_apothem_m - KICKER_THICKNESS_M / 2.0, 0.0, config.ball_radius_m)


def wheel_centre(config: RobotConfig, gamma: float) -> Point3:
    L = config.wheel_distance_m
    return (L * math.cos(gamma), L * math.sin(gamma), config.wheel_radius_m)


def flipper_masses(config: RobotConfig) -> tuple[float, float]:
    """(box or boxes, ball handler's roller) of each flipper's mass (kg)."""
    roller = HANDLER_ROLLER_MASS_KG if config.has_ball_handler else 0.0
    return FLIPPER_MASS_KG - roller, roller


def off_axis_parts(config: RobotConfig) -> list[tuple[float, Point]]:
    """Mass (kg) and (x, y) of the parts around the chassis: flippers, kicker, wheels."""
    box, roller = flipper_masses(config)
    flippers = [(box, flipper_box(config, sign)[0][:2]) for sign in (1.0, -1.0)]
    if config.has_ball_handler:
        flippers += [(roller, handler_roller(config, sign)[:2]) for sign in (1.0, -1.0)]
    wheels = [(config.wheel_mass_kg, wheel_centre(config, g)[:2]) for g in config.wheel_angles_rad]
    return flippers + [(KICKER_MASS_KG, kicker_centre(config)[:2])] + wheels


def ballast_position(config: RobotConfig) -> Point:
    """Where the ballast goes so the whole robot's centre of mass is on its vertical axis."""
    parts = off_axis_parts(config)
    return (-sum(m * p[0] for m, p in parts) / BALLAST_MASS_KG,
            -sum(m * p[1] for m, p in parts) / BALLAST_MASS_KG)


def chassis_masses(config: RobotConfig) -> tuple[float, float]:
    """(base plate, upper body) masses so the whole robot weighs `mass_kg`."""
    own = config.mass_kg - BALLAST_MASS_KG - sum(m for m, _ in off_axis_parts(config))
    if own <= 0.0:
        raise ValueError(f"{config.name}: mass_kg is too small for its wheels, flippers, kicker")
    return BASE_PLATE_MASS_FRACTION * own, (1.0 - BASE_PLATE_MASS_FRACTION) * own


# ---------------------------------------------------------------------------------------------
# MJCF assembly


def build_mjcf(
    field: FieldConfig,
    ball: BallConfig,
    robots: Sequence[RobotEntry],
    ball_start: BallStart | None,
    obstacles: Sequence[ObstacleSpec],
    timing: TimingConfig,
) -> str:
    """The whole world as an MJCF document."""
    root = ET.Element("mujoco", model="mermaid_lite")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(
        root,
        "option",
        timestep=_num(timing.physics_step_s),
        gravity=_vec(0.0, 0.0, -GRAVITY_M_S2),
        cone=CONE,
        impratio=_num(IMPRATIO),
        integrator=INTEGRATOR,
    )
    asset = ET.SubElement(root, "asset")
    worldbody = ET.SubElement(root, "worldbody")
    contact = ET.SubElement(root, "contact")
    actuator = ET.SubElement(root, "actuator")
    ET.SubElement(worldbody, "light", pos=_vec(0.0, 0.0, 10.0), dir=_vec(0.0, 0.0, -1.0),
                  directional="true")
    _add_field(worldbody, field)
    # Moving bodies first: lower dof indices for the bodies with many contacts (sparse solver).
    for robot in robots:
        _add_robot(worldbody, asset, contact, actuator, robot)
    if ball_start is not None:
        _add_ball(worldbody, ball, ball_start)
    for k, spec in enumerate(obstacles):
        _add_obstacle(worldbody, k, spec)
    return ET.tostring(root, encoding="unicode")


def _add_field(worldbody: ET.Element, field: FieldConfig) -> None:
    hx = field.length_m / 2.0 + field.margin_m
    hy = field.width_m / 2.0 + field.margin_m
    ET.SubElement(
        worldbody, "geom", name=FLOOR_GEOM, type="plane",
        size=_vec(hx + FLOOR_BORDER_M, hy + FLOOR_BORDER_M, 1.0), rgba=_vec(*GRASS_RGBA),
        priority=str(FLOOR_PRIORITY), friction=_vec(*FLOOR_FRICTION),
    )
    for k, (a, b) in enumerate(field_line_segments(field)):
        _add_line(worldbody, f"line/{k}", a, b, field.line_width_m)
    for name, sign, rgba in ((YELLOW_GOAL, 1.0, YELLOW_RGBA), (BLUE_GOAL, -1.0, BLUE_RGBA)):
        _add_goal(worldbody, field, name, sign, rgba)
    if field.walls:
        _add_walls(worldbody, hx, hy, field.wall_height_m)


def _add_line(parent: ET.Element, name: str, a: Point, b: Point, width_m: float) -> None:
    """A painted line from a to b, squared ends overlapping the neighbours by half a width."""
    (ax, ay), (bx, by) = a, b
    length = math.hypot(bx - ax, by - ay)
    ET.SubElement(
        parent, "geom", name=name, type="box", contype="0", conaffinity="0",
        pos=_vec((ax + bx) / 2.0, (ay + by) / 2.0, LINE_HALF_THICKNESS_M),
        axisangle=_vec(0.0, 0.0, 1.0, math.atan2(by - ay, bx - ax)),
        size=_vec(length / 2.0 + width_m / 2.0, width_m / 2.0, LINE_HALF_THICKNESS_M),
        rgba=_vec(*LINE_RGBA),
    )


def _hard_geom(parent: ET.Element, name: str, rgba: tuple[float, ...], **attrs: str) -> None:
    """A collidable part of the field or an obstacle: the ball bounces off it."""
    ET.SubElement(
        parent, "geom", name=name, rgba=_vec(*rgba), priority=str(HARD_PRIORITY),
        friction=_vec(*HARD_FRICTION), solref=_vec(*HARD_SOLREF), **attrs,
    )


def _add_goal(
    worldbody: ET.Element, field: FieldConfig, name: str, sign: float, rgba: tuple[float, ...]
) -> None:
    """Posts on the goal line, crossbar, and net walls at the back and the sides."""
    body = ET.SubElement(worldbody, "body", name=name)
    x_line = sign * field.length_m / 2.0
    x_post = x_line + sign * GOAL_POST_RADIUS_M
    x_back = x_line + sign * (field.goal_depth_m + NET_THICKNESS_M / 2.0)
    half_w = field.goal_width_m / 2.0
    y_post = half_w + GOAL_POST_RADIUS_M
    height = field.goal_height_m
    for side, y in (("left", y_post), ("right", -y_post)):
        _hard_geom(body, f"{name}/post_{side}", rgba, type="cylinder",
                   pos=_vec(x_post, y, height / 2.0), size=_vec(GOAL_POST_RADIUS_M, height / 2.0))
    _hard_geom(body, f"{name}/crossbar", rgba, type="cylinder", size=_vec(GOAL_POST_RADIUS_M),
               fromto=_vec(x_post, -y_post, height, x_post, y_post, height))
    _hard_geom(body, f"{name}/net_back", NET_RGBA, type="box",
               pos=_vec(x_back, 0.0, height / 2.0),
               size=_vec(NET_THICKNESS_M / 2.0, y_post, height / 2.0))
    x_side, side_half_length = (x_post + x_back) / 2.0, abs(x_back - x_post) / 2.0
    for side, y in (("left", half_w + NET_THICKNESS_M / 2.0),
                    ("right", -half_w - NET_THICKNESS_M / 2.0)):
        _hard_geom(body, f"{name}/net_{side}", NET_RGBA, type="box",
                   pos=_vec(x_side, y, height / 2.0),
                   size=_vec(side_half_length, NET_THICKNESS_M / 2.0, height / 2.0))


def _add_walls(worldbody: ET.Element, hx: float, hy: float, height_m: float) -> None:
    """Low barrier just outside the run-off area (hx, hy: its half sizes)."""
    body = ET.SubElement(worldbody, "body", name=WALLS_BODY)
    t = WALL_THICKNESS_M
    for side, pos, size in (
        ("east", (hx + t / 2.0, 0.0), (t / 2.0, hy + t)),
        ("west", (-hx - t / 2.0, 0.0), (t / 2.0, hy + t)),
        ("north", (0.0, hy + t / 2.0), (hx + t, t / 2.0)),
        ("south", (0.0, -hy - t / 2.0), (hx + t, t / 2.0)),
    ):
        _hard_geom(body, f"{WALLS_BODY}/{side}", WALL_RGBA, type="box",
                   pos=_vec(*pos, height_m / 2.0), size=_vec(*size, height_m / 2.0))


def is_moving(spec: ObstacleSpec) -> bool:
    return spec.velocity != (0.0, 0.0) or spec.acceleration != (0.0, 0.0)


def _add_obstacle(worldbody: ET.Element, k: int, spec: ObstacleSpec) -> None:
    """A rigid cylinder: fixed, or a mocap body when it moves (its pose is set each substep)."""
    attrs = {"mocap": "true"} if is_moving(spec) else {}
    body = ET.SubElement(worldbody, "body", name=obstacle_body(k),
                         pos=_vec(*spec.position, OBSTACLE_HEIGHT_M / 2.0), **attrs)
    _hard_geom(body, f"{obstacle_body(k)}/cylinder", OBSTACLE_RGBA, type="cylinder",
               size=_vec(spec.radius, OBSTACLE_HEIGHT_M / 2.0))


def _add_ball(worldbody: ET.Element, ball: BallConfig, start: BallStart) -> None:
    body = ET.SubElement(worldbody, "body", name=BALL_BODY,
                         pos=_vec(*start.position, ball.radius_m))
    ET.SubElement(body, "freejoint", name=BALL_JOINT)
    ET.SubElement(
        body, "geom", name=BALL_GEOM, type="sphere", size=_vec(ball.radius_m),
        mass=_num(ball.mass_kg), rgba=_vec(*BALL_RGBA), condim=str(BALL_CONDIM),
        priority=str(BALL_PRIORITY),
        friction=_vec(BALL_SLIDING_FRICTION, BALL_TORSIONAL_FRICTION_M,
                      ball_rolling_friction_m(ball)),
    )


def _add_robot(
    worldbody: ET.Element,
    asset: ET.Element,
    contact: ET.Element,
    actuator: ET.Element,
    robot: RobotEntry,
) -> None:
    cfg, prefix = robot.config, robot_prefix(robot.team, robot.id)
    x, y, theta = robot.start.pose
    body = ET.SubElement(worldbody, "body", name=chassis_body(robot.team, robot.id),
                         pos=_vec(x, y, 0.0), quat=_vec(*yaw_quaternion(theta)))
    ET.SubElement(body, "freejoint", name=free_joint(robot.team, robot.id))
    _add_chassis(body, asset, prefix, cfg)
    _add_flippers(body, actuator, robot)
    _add_kicker(body, actuator, robot)
    for i, gamma in enumerate(cfg.wheel_angles_rad):
        _add_wheel(body, contact, actuator, robot, i, gamma)


def _robot_geom(parent: ET.Element, name: str, rgba: tuple[float, ...],
                sliding_friction: float = ROBOT_FRICTION[0], **attrs: str) -> None:
    ET.SubElement(parent, "geom", name=name, rgba=_vec(*rgba), priority=str(ROBOT_PRIORITY),
                  friction=_vec(sliding_friction, *ROBOT_FRICTION[1:]), **attrs)


def _add_chassis(body: ET.Element, asset: ET.Element, prefix: str, cfg: RobotConfig) -> None:
    """Hexagonal prism in two parts: a heavy base plate and a light upper body."""
    outline = hexagon(cfg.chassis_apothem_m)
    base_mass, upper_mass = chassis_masses(cfg)
    base_top = CHASSIS_CLEARANCE_M + BASE_PLATE_THICKNESS_M
    base_half_height = BASE_PLATE_THICKNESS_M / 2.0
    for part, bottom, top, mass, rgba in (
        ("base", CHASSIS_CLEARANCE_M, base_top, base_mass, CHASSIS_RGBA),
        ("upper", base_top, cfg.chassis_height_m, upper_mass, UPPER_RGBA),
    ):
        mesh = prefix + part
        half = (top - bottom) / 2.0
        ET.SubElement(asset, "mesh", name=mesh, vertex=_vec(*prism_vertices(outline, half)))
        _robot_geom(body, mesh, rgba, type="mesh", mesh=mesh, mass=_num(mass),
                    pos=_vec(0.0, 0.0, bottom + half))
    ET.SubElement(body, "geom", name=prefix + "ballast", type="box", contype="0",
                  conaffinity="0", group=str(HIDDEN_GROUP), mass=_num(BALLAST_MASS_KG),
                  size=_vec(*(BALLAST_SIZE_M / 2.0,) * 3), rgba=_vec(*CHASSIS_RGBA),
                  pos=_vec(*ballast_position(cfg), CHASSIS_CLEARANCE_M + base_half_height))


def _add_flippers(body: ET.Element, actuator: ET.Element, robot: RobotEntry) -> None:
    """Two flippers; their inner faces are flipper_gap_m apart. Each is one box, or a face and
    a smooth tip (flipper_tip_length_m) of its own friction, the mass shared by length, or a
    face and a ball handler's roller."""
    cfg, prefix = robot.config, robot_prefix(robot.team, robot.id)
    tip = cfg.flipper_tip_length_m
    box_mass, roller_mass = flipper_masses(cfg)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        (x, y, z), (hx, hy, hz) = flipper_box(cfg, sign)
        parts = [(f"flipper_{side}", x - tip / 2.0, hx - tip / 2.0, cfg.flipper_friction)]
        if tip > 0.0:
            parts.append((f"flipper_{side}_tip", x + hx - tip / 2.0, tip / 2.0,
                          cfg.flipper_tip_friction))
        for name, part_x, part_hx, friction in parts:
            _robot_geom(body, prefix + name, PART_RGBA, friction, type="box",
                        mass=_num(box_mass * part_hx / hx), pos=_vec(part_x, y, z),
                        size=_vec(part_hx, hy, hz))
        if cfg.has_ball_handler:
            _add_handler_roller(body, actuator, robot, side, sign, roller_mass)


def _add_handler_roller(body: ET.Element, actuator: ET.Element, robot: RobotEntry, side: str,
                        sign: float, mass_kg: float) -> None:
    """A vertical roller on a sprung slide across the gap and a hinge, its velocity servo
    turning it so that its inner surface runs towards the robot (-x) at ball_handler_speed_m_s."""
    cfg, prefix = robot.config, robot_prefix(robot.team, robot.id)
    r = cfg.flipper_thickness_m / 2.0
    roller = ET.SubElement(body, "body", name=prefix + f"handler_{side}",
                           pos=_vec(*handler_roller(cfg, sign)))
    ET.SubElement(roller, "joint", name=handler_slide(robot.team, robot.id, side), type="slide",
                  axis=_vec(0.0, sign, 0.0), range=_vec(0.0, HANDLER_TRAVEL_M),
                  stiffness=_num(HANDLER_SPRING_N_PER_M),
                  springref=_num(-HANDLER_PRELOAD_N / HANDLER_SPRING_N_PER_M),
                  damping=_num(HANDLER_SLIDE_DAMPING_N_S_PER_M))
    joint = handler_joint(robot.team, robot.id, side)
    ET.SubElement(roller, "joint", name=joint, type="hinge", axis=_vec(0.0, 0.0, 1.0),
                  armature=_num(HANDLER_ROLLER_ARMATURE_KG_M2))
    _robot_geom(roller, prefix + f"handler_{side}_roller", PART_RGBA, cfg.ball_handler_friction,
                type="cylinder", mass=_num(mass_kg),
                size=_vec(r, (FLIPPER_TOP_M - FLIPPER_BOTTOM_M) / 2.0))
    torque = cfg.ball_handler_torque_nm
    ET.SubElement(actuator, "velocity", name=handler_actuator(robot.team, robot.id, side),
                  joint=joint, kv=_num(HANDLER_SERVO_GAIN), forcerange=_vec(-torque, torque))


def handler_speed_rad_s(config: RobotConfig, side: str) -> float:
    """The roller's set-point: its inner surface (towards the ball) runs to -x."""
    omega = config.ball_handler_speed_m_s / (config.flipper_thickness_m / 2.0)
    return -omega if side == "left" else omega


def _add_kicker(body: ET.Element, actuator: ET.Element, robot: RobotEntry) -> None:
    """A plate flush with the front face, on a slide joint held retracted by a servo."""
    cfg, prefix = robot.config, robot_prefix(robot.team, robot.id)
    joint = kicker_joint(robot.team, robot.id)
    kicker = ET.SubElement(body, "body", name=prefix + "kicker", pos=_vec(*kicker_centre(cfg)))
    ET.SubElement(kicker, "joint", name=joint, type="slide", axis=_vec(1.0, 0.0, 0.0),
                  range=_vec(0.0, KICKER_STROKE_M), damping=_num(KICKER_DAMPING_N_S_PER_M))
    _robot_geom(kicker, prefix + "kicker_plate", PART_RGBA, type="box", mass=_num(KICKER_MASS_KG),
                size=_vec(KICKER_THICKNESS_M / 2.0, KICKER_WIDTH_M / 2.0, KICKER_HEIGHT_M / 2.0))
    ET.SubElement(actuator, "position", name=prefix + "kicker_hold", joint=joint,
                  kp=_num(KICKER_HOLD_KP_N_PER_M), ctrlrange=_vec(0.0, KICKER_STROKE_M))


def _add_wheel(
    body: ET.Element,
    contact: ET.Element,
    actuator: ET.Element,
    robot: RobotEntry,
    i: int,
    gamma: float,
) -> None:
    """Wheel i: local x is the hinge axis, pointing from the wheel to the chassis centre."""
    cfg = robot.config
    r, w, m = cfg.wheel_radius_m, cfg.wheel_width_m, cfg.wheel_mass_kg
    wheel = ET.SubElement(
        body, "body", name=robot_prefix(robot.team, robot.id) + f"wheel{i}",
        pos=_vec(*wheel_centre(cfg, gamma)), axisangle=_vec(0.0, 0.0, 1.0, gamma + math.pi),
    )
    # A disc: (1/2) m r^2 about the axle, (1/4) m r^2 + (1/12) m w^2 about a diameter.
    across = m * r * r / 4.0 + m * w * w / 12.0
    ET.SubElement(wheel, "inertial", pos=_vec(0.0, 0.0, 0.0), mass=_num(m),
                  diaginertia=_vec(m * r * r / 2.0, across, across))
    joint = wheel_joint(robot.team, robot.id, i)
    ET.SubElement(wheel, "joint", name=joint, type="hinge", axis=_vec(1.0, 0.0, 0.0),
                  armature=_num(WHEEL_ARMATURE_KG_M2),
                  damping=_num(WHEEL_BEARING_DAMPING_NM_S_PER_RAD))
    capsule = wheel_geom(robot.team, robot.id, i)
    ET.SubElement(wheel, "geom", name=capsule, type="capsule", size=_vec(r),
                  fromto=_axle(WHEEL_CONTACT_HALF_LENGTH_M), contype="0", conaffinity="0",
                  group=str(HIDDEN_GROUP), rgba=_vec(*WHEEL_RGBA))
    ET.SubElement(wheel, "geom", type="cylinder", fromto=_axle(w / 2.0), size=_vec(r),
                  contype="0", conaffinity="0", group=str(VISUAL_GROUP), rgba=_vec(*WHEEL_RGBA))
    ET.SubElement(
        contact, "pair", geom1=FLOOR_GEOM, geom2=capsule, condim=str(WHEEL_PAIR_CONDIM),
        friction=_vec(WHEEL_AXIAL_FRICTION, WHEEL_ROLLING_FRICTION, 0.0, 0.0, 0.0),
    )
    limit = cfg.max_wheel_speed_rad_s
    ET.SubElement(
        actuator, "velocity", name=wheel_actuator(robot.team, robot.id, i), joint=joint,
        kv=_num(WHEEL_SERVO_KV_NM_S_PER_RAD), ctrlrange=_vec(-limit, limit),
        forcerange=_vec(-cfg.max_wheel_torque_nm, cfg.max_wheel_torque_nm),
    )


def _axle(half_length_m: float) -> str:
    """fromto of a segment along a wheel's local x (its axle), centred on the wheel."""
    return _vec(-half_length_m, 0.0, 0.0, half_length_m, 0.0, 0.0)


def _num(value: float) -> str:
    """Shortest text that reads back as the same float."""
    return repr(float(value))


def _vec(*values: float) -> str:
    return " ".join(_num(v) for v in values)
