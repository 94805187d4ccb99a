"""Scenario files (TOML): the task, the initial conditions and the parameters of one run.

A scenario names one task robot (`[robot]`, team blue id 1 unless given), its goal, an optional
ball and obstacles. `load_scenario` validates everything and raises `ConfigError` naming the
file and the field (the CLI exits 2 on it). The format is documented in docs/scenarios.md.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal

import msgspec

from mermaid_lite.config import (
    BallConfig,
    ConfigError,
    FieldConfig,
    NoiseConfig,
    Positive,
    RobotConfig,
    TimingConfig,
    decode,
    default_path,
    load,
)

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
TeamName = Annotated[str, msgspec.Meta(pattern=r"^[a-z][a-z0-9_]*$", max_length=32)]
RobotId = Annotated[int, msgspec.Meta(ge=1, le=99)]
Clock = Literal["lockstep", "realtime"]
Task = Literal["stabilize"]


class _Section(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    pass


class RobotStart(_Section, kw_only=True):
    team: TeamName = "blue"
    id: RobotId = 1
    pose: Vec3  # x, y (m), theta (rad), world frame
    velocity: Vec3 = (0.0, 0.0, 0.0)  # vx, vy (m/s) robot frame, omega (rad/s)


class Goal(_Section, kw_only=True):
    pose: Vec3  # x, y (m), theta (rad), world frame


class BallStart(_Section, kw_only=True):
    position: Vec2
    velocity: Vec2 = (0.0, 0.0)  # world frame, m/s


class ObstacleSpec(_Section, kw_only=True):
    """A rigid cylinder; static unless `velocity` is non-zero (then it keeps that velocity)."""

    position: Vec2
    velocity: Vec2 = (0.0, 0.0)
    radius: Positive = 0.25


class StabilizeParams(_Section, kw_only=True):
    """Posture stabilization (3.1, 3.3.1). Table 1: poles at -1.4 rad/s, z = 0.89."""

    law: Literal["discrete", "continuous"] = "discrete"  # (3.12) or (3.2)
    position_pole_rad_s: Annotated[float, msgspec.Meta(lt=0.0)] = -1.4
    orientation_pole_z: Annotated[float, msgspec.Meta(ge=0.0, lt=1.0)] = 0.89
    priority: Literal["none", "linear", "angular"] = "none"
    settle_band: Annotated[float, msgspec.Meta(gt=0.0, lt=1.0)] = 0.05  # Table 2: 5 %


class ConfigFiles(_Section, kw_only=True):
    """Configuration files, relative to the scenario file; default: the shipped configs/."""

    robot: str | None = None
    field: str | None = None
    noise: str | None = None
    timing: str | None = None
    ball: str | None = None


class Scenario(_Section, kw_only=True):
    name: Annotated[str, msgspec.Meta(min_length=1)]
    task: Task
    duration_s: Positive
    seed: Annotated[int, msgspec.Meta(ge=0)] = 0
    clock: Clock = "lockstep"
    robot: RobotStart
    goal: Goal | None = None
    ball: BallStart | None = None
    obstacles: list[ObstacleSpec] = []
    stabilize: StabilizeParams = StabilizeParams()
    configs: ConfigFiles = ConfigFiles()

    def __post_init__(self) -> None:
        if self.task == "stabilize" and self.goal is None:
            raise ValueError("task 'stabilize' needs a [goal] with a pose")
        for value in (*self.robot.pose, *self.robot.velocity):
            if not math.isfinite(value):
                raise ValueError("robot pose and velocity must be finite")


class Setup(msgspec.Struct, frozen=True, kw_only=True):
    """A scenario with every configuration file it refers to loaded."""

    scenario: Scenario
    robot: RobotConfig
    field: FieldConfig
    noise: NoiseConfig
    timing: TimingConfig
    ball: BallConfig
    source: str


def load_scenario(path: str | Path) -> Setup:
    """Load and validate a scenario and its configuration files; ConfigError on any problem."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as err:
        raise ConfigError(f"{path}: cannot read: {err.strerror}") from None
    scenario = decode(data, Scenario, str(path))
    files = scenario.configs

    def config(name: str | None, default: str, kind: type):
        chosen = path.parent / name if name else default_path(default)
        return load(chosen, kind)

    setup = Setup(
        scenario=scenario,
        robot=config(files.robot, "robot.toml", RobotConfig),
        field=config(files.field, "field.toml", FieldConfig),
        noise=config(files.noise, "noise.toml", NoiseConfig),
        timing=config(files.timing, "timing.toml", TimingConfig),
        ball=config(files.ball, "ball.toml", BallConfig),
        source=str(path),
    )
    _check_inside_field(setup, path)
    return setup


def _check_inside_field(setup: Setup, path: Path) -> None:
    half_x = setup.field.length_m / 2 + setup.field.margin_m
    half_y = setup.field.width_m / 2 + setup.field.margin_m
    points = {"robot.pose": setup.scenario.robot.pose[:2]}
    if setup.scenario.goal is not None:
        points["goal.pose"] = setup.scenario.goal.pose[:2]
    if setup.scenario.ball is not None:
        points["ball.position"] = setup.scenario.ball.position
    for i, obstacle in enumerate(setup.scenario.obstacles):
        points[f"obstacles[{i}].position"] = obstacle.position
    for field, (x, y) in points.items():
        if abs(x) > half_x or abs(y) > half_y:
            raise ConfigError(
                f"{path}: field {field}: ({x}, {y}) is outside the playing area "
                f"(|x| <= {half_x}, |y| <= {half_y})"
            )
