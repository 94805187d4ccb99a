"""Typed configuration: robot, field, sensor noise and timing, loaded from TOML.

Every structure is a frozen msgspec Struct, so a file with a wrong type, a value out of range
or an unknown key is rejected with the path of the offending field. `load` turns that into a
`ConfigError` naming the file; the CLI prints it and exits 2.

Units are SI, angles in radians. Frames: *world* (field centre, x towards the yellow goal) and
*robot* (origin at the chassis centre, x towards the flippers).
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, TypeVar

import msgspec

Positive = Annotated[float, msgspec.Meta(gt=0.0)]
NonNegative = Annotated[float, msgspec.Meta(ge=0.0)]
Probability = Annotated[float, msgspec.Meta(ge=0.0, le=1.0)]


class ConfigError(Exception):
    """A configuration or scenario file that cannot be used; str() names file and field."""


class _Config(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    pass


class RobotConfig(_Config, kw_only=True):
    """Physical robot and actuator limits. Defaults: the thesis' OmniSocRob (section 6.1)."""

    name: str = "OmniSocRob"
    mass_kg: Positive = 22.8
    wheel_radius_m: Positive = 0.10  # r (ERRATA 9: a radius, not a diameter)
    wheel_distance_m: Positive = 0.20  # L, chassis centre to each wheel
    # gamma_i: angle of wheel i's position (and axle) from the robot x axis; its rolling
    # direction is [-sin g, cos g] (A1.6). [pi, pi/3, -pi/3] gives the rows of (A1.7).
    wheel_angles_rad: tuple[float, ...] = (math.pi, math.pi / 3.0, -math.pi / 3.0)
    wheel_width_m: Positive = 0.04
    wheel_mass_kg: Positive = 0.5
    max_wheel_speed_rad_s: Positive = 30.0  # omega^a_MAX, at the wheel after the 21:1 gear
    max_wheel_accel_rad_s2: Positive = 22.0  # alpha^a_MAX, the driver's soft limit
    max_wheel_torque_nm: Positive = 4.0  # enforced by the world's motors
    chassis_apothem_m: Positive = 0.19  # centre to the front face (ball contact point)
    chassis_height_m: Positive = 0.45
    flipper_gap_m: Positive = 0.22  # between the inner faces of the two flippers
    flipper_length_m: Positive = 0.13  # how far the flippers reach beyond the front face
    flipper_thickness_m: Positive = 0.02
    # Sliding friction of the flippers' inner faces on the ball. A ball pushed in off the axis
    # meets a tip with the contact's normal nearly across the axis (its tangent 0.31 at 5 mm
    # off, 0.46 at 1 cm); roughly where the friction exceeds it, the ball wedges between the
    # tips instead of sliding to the axis. Lower, a robot turning about a dribbled ball loses
    # it more often (docs/experiments.md 7.4).
    flipper_friction: Positive = 0.5
    # A smooth tip: the flippers' last flipper_tip_length_m (0: none) slide on the ball with
    # flipper_tip_friction instead, so a ball met off the axis slides in, while the faces a
    # held ball lies against keep their grip.
    flipper_tip_length_m: NonNegative = 0.0
    flipper_tip_friction: Positive = 0.2
    # An active ball handler (not the thesis' robot; MSL robots have one): each flipper's tip is
    # a vertical roller of the flipper's thickness whose inner surface runs towards the robot at
    # this speed (m/s; 0: passive flippers), so the friction that wedges a ball between passive
    # tips pulls it in. Always on, each roller's motor within ball_handler_torque_nm.
    ball_handler_speed_m_s: NonNegative = 0.0
    ball_handler_torque_nm: Positive = 0.05
    ball_handler_friction: Positive = 1.0
    ball_radius_m: Positive = 0.11  # the ball the robot is built for (R_f uses it)

    def __post_init__(self) -> None:
        if len(self.wheel_angles_rad) < 3:
            raise ValueError("wheel_angles_rad needs at least 3 wheels")
        if self.flipper_gap_m < 2.0 * self.ball_radius_m - 1e-9:
            raise ValueError("flipper_gap_m is narrower than the ball's diameter")
        if self.flipper_tip_length_m >= self.flipper_length_m:
            raise ValueError("flipper_tip_length_m must be shorter than flipper_length_m")
        if self.has_ball_handler and self.flipper_tip_length_m > 0.0:
            raise ValueError("ball_handler_speed_m_s: the handler's rollers are the flippers' "
                             "tips; set flipper_tip_length_m to 0")

    @property
    def has_ball_handler(self) -> bool:
        return self.ball_handler_speed_m_s > 0.0

    @property
    def n_wheels(self) -> int:
        return len(self.wheel_angles_rad)

    @property
    def footprint_radius_m(self) -> float:
        """Circumradius of the hexagonal chassis: the robot's radius for clearance."""
        return self.chassis_apothem_m / math.cos(math.pi / 6.0)

    @property
    def body_radius_m(self) -> float:
        """Radius of the smallest centred circle holding the chassis and the flippers: the
        robot's size for clearance and obstacle avoidance."""
        tip = math.hypot(self.chassis_apothem_m + self.flipper_length_m,
                         self.flipper_gap_m / 2.0 + self.flipper_thickness_m)
        return max(self.footprint_radius_m, tip)

    @property
    def ball_holding_distance_m(self) -> float:
        """R_f: robot centre to ball centre when the ball touches the front face (4.3)."""
        return self.chassis_apothem_m + self.ball_radius_m


class FieldConfig(_Config, kw_only=True):
    """A RoboCup Middle-Size-League field (defaults: 18 m x 12 m)."""

    length_m: Positive = 18.0
    width_m: Positive = 12.0
    line_width_m: Positive = 0.125
    goal_width_m: Positive = 2.0
    goal_depth_m: Positive = 0.6
    goal_height_m: Positive = 1.0
    goal_area_length_m: Positive = 0.75
    goal_area_width_m: Positive = 3.5
    penalty_area_length_m: Positive = 2.25
    penalty_area_width_m: Positive = 6.5
    centre_circle_radius_m: Positive = 2.0
    margin_m: NonNegative = 1.0  # run-off area outside the lines
    walls: bool = True  # low barrier at the outer edge of the run-off area
    wall_height_m: Positive = 0.3


class BallConfig(_Config, kw_only=True):
    """The RoboCup ball of section 6.2."""

    radius_m: Positive = 0.11
    mass_kg: Positive = 0.45
    rolling_resistance: NonNegative = 0.015  # C_rr of (4.2)


class EncoderNoise(_Config, kw_only=True):
    counts_per_rev: Annotated[int, msgspec.Meta(gt=0)] = 42000  # 500 CPR x4 quadrature x21 gear


class GyroNoise(_Config, kw_only=True):
    sigma_rad_s: NonNegative = 0.005
    bias_rad_s: float = 0.0


class FixNoise(_Config, kw_only=True):
    """Self-localisation fix, as the thesis' Monte-Carlo localisation measured it."""

    sigma_xy_m: NonNegative = 0.04
    sigma_theta_rad: NonNegative = 0.03


class CameraNoise(_Config, kw_only=True):
    """Omnidirectional camera: sigma = sigma0 + per_m * distance, detections within range."""

    range_m: Positive = 5.0
    ball_sigma0_m: NonNegative = 0.01
    ball_sigma_per_m: NonNegative = 0.01
    obstacle_sigma0_m: NonNegative = 0.02
    obstacle_sigma_per_m: NonNegative = 0.02
    detect_probability: Probability = 0.95


class NoiseConfig(_Config, kw_only=True):
    encoders: EncoderNoise = EncoderNoise()
    gyro: GyroNoise = GyroNoise()
    fix: FixNoise = FixNoise()
    camera: CameraNoise = CameraNoise()


class TimingConfig(_Config, kw_only=True):
    """Rates. `tick_s` is a whole multiple of `physics_step_s`, and every fixed-rate period of
    `tick_s`; navigation, a soft-rate loop, may have any period and a jitter."""

    physics_step_s: Positive = 0.002
    tick_s: Positive = 0.01  # world quantum: lockstep step, sensor and driver base rate
    odometry_period_s: Positive = 0.01
    fix_period_s: Positive = 0.04
    camera_period_s: Positive = 0.04
    navigation_period_s: Positive = 0.04  # soft rate; the measured T is handed to primitives
    navigation_jitter_s: NonNegative = 0.0  # std of the period (thesis 7.1: 45 +- 13 ms)
    actuator_period_s: Positive = 0.01  # fixed rate of the actuator driver
    watchdog_periods: Annotated[int, msgspec.Meta(ge=1)] = 3  # navigation periods without a command

    def __post_init__(self) -> None:
        if not _is_multiple(self.tick_s, self.physics_step_s):
            raise ValueError("tick_s must be a whole multiple of physics_step_s")
        # Navigation runs at a soft rate: in lockstep it steps at the first tick it is due.
        for name in ("odometry_period_s", "fix_period_s", "camera_period_s", "actuator_period_s"):
            if not _is_multiple(getattr(self, name), self.tick_s):
                raise ValueError(f"{name} must be a whole multiple of tick_s")

    def ticks(self, period_s: float) -> int:
        """How many world ticks a period spans."""
        return max(1, round(period_s / self.tick_s))

    @property
    def watchdog_s(self) -> float:
        return self.watchdog_periods * self.navigation_period_s


def _is_multiple(period: float, base: float) -> bool:
    ratio = period / base
    return round(ratio) >= 1 and abs(ratio - round(ratio)) < 1e-6


C = TypeVar("C", bound=msgspec.Struct)


def read_table(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file, or raise ConfigError naming it."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except OSError as err:
        raise ConfigError(f"{path}: cannot read: {err.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path}: not valid TOML: {err}") from None


def convert(table: dict[str, Any], kind: type[C], source: str) -> C:
    """Validate a TOML table as `kind`, or raise ConfigError naming the source and the field."""
    try:
        return msgspec.convert(table, type=kind)
    except msgspec.ValidationError as err:
        raise ConfigError(f"{source}: {describe_validation_error(err)}") from None


def load(path: str | Path, kind: type[C]) -> C:
    """Read a TOML file into `kind`, or raise ConfigError naming the file and the field."""
    return convert(read_table(path), kind, str(path))


def describe_validation_error(err: msgspec.ValidationError) -> str:
    """'Expected `float` - at `$.robot.pose[0]`' -> 'field robot.pose[0]: Expected `float`'."""
    text = str(err)
    message, sep, where = text.rpartition(" - at `")
    if not sep:
        return text
    field = where.rstrip("`").removeprefix("$").removeprefix(".") or "(top level)"
    return f"field {field}: {message}"


def default_path(name: str) -> Path:
    """Path of a configuration file shipped in the `configs` package, e.g. 'robot.toml'."""
    return Path(str(resources.files("configs").joinpath(name)))
