"""Scenario files (TOML): the task, the initial conditions and the parameters of one run.

A scenario names one task robot (`[robot]`, team blue id 1 unless given), its goal, an optional
ball and obstacles. `load_scenario` validates everything and raises `ConfigError` naming the
file and the field (the CLI exits 2 on it). The format is documented in docs/scenarios.md.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import msgspec

from mermaid_lite.config import (
    BallConfig,
    ConfigError,
    FieldConfig,
    NoiseConfig,
    NonNegative,
    Positive,
    RobotConfig,
    TimingConfig,
    convert,
    default_path,
    read_table,
)

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
TEAM_PATTERN = r"[a-z][a-z0-9_]{0,31}"
TeamName = Annotated[str, msgspec.Meta(pattern=f"^{TEAM_PATTERN}$")]
RobotId = Annotated[int, msgspec.Meta(ge=1, le=99)]
Clock = Literal["lockstep", "realtime"]
Task = Literal["stabilize", "track", "intercept", "dribble", "avoid"]


class _Section(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    pass


class RobotStart(_Section, kw_only=True):
    team: TeamName = "blue"
    id: RobotId = 1
    pose: Vec3  # x, y (m), theta (rad), world frame
    velocity: Vec3 = (0.0, 0.0, 0.0)  # vx, vy (m/s) robot frame, omega (rad/s)

    @property
    def velocity_world(self) -> tuple[float, float]:
        """The start's linear velocity (m/s) in the world frame."""
        c, s = math.cos(self.pose[2]), math.sin(self.pose[2])
        vx, vy = self.velocity[0], self.velocity[1]
        return (c * vx - s * vy, s * vx + c * vy)


class Goal(_Section, kw_only=True):
    """A posture (`pose`) or, where the heading does not matter, a `position` (world frame)."""

    pose: Vec3 | None = None  # x, y (m), theta (rad)
    position: Vec2 | None = None  # x, y (m)

    def __post_init__(self) -> None:
        if (self.pose is None) == (self.position is None):
            raise ValueError("give exactly one of pose = [x, y, theta] or position = [x, y]")

    @property
    def xy(self) -> Vec2:
        return self.position if self.pose is None else (self.pose[0], self.pose[1])


class BallStart(_Section, kw_only=True):
    position: Vec2
    velocity: Vec2 = (0.0, 0.0)  # world frame, m/s


class ObstacleSpec(_Section, kw_only=True):
    """A rigid cylinder; static unless it has a velocity or an acceleration, which it keeps
    (a kinematic body: p(t) = p0 + v t + a t^2 / 2, world frame)."""

    position: Vec2
    velocity: Vec2 = (0.0, 0.0)
    acceleration: Vec2 = (0.0, 0.0)
    radius: Positive = 0.25
    name: str = ""  # a label (viewer, metrics); the track task's `[target]` is "target"


class StabilizeParams(_Section, kw_only=True):
    """Posture stabilization (3.1, 3.3.1). Table 1: poles at -1.4 rad/s, z = 0.89."""

    law: Literal["discrete", "continuous"] = "discrete"  # (3.12) or (3.2)
    position_pole_rad_s: Annotated[float, msgspec.Meta(lt=0.0)] = -1.4
    orientation_pole_z: Annotated[float, msgspec.Meta(ge=0.0, lt=1.0)] = 0.89
    priority: Literal["none", "linear", "angular"] = "none"
    # "thesis": the laws as printed; "shaped": bounded by what the wheel limits let the robot
    # follow (primitives/shaping.py), which removes the overshoot the limits cause.
    profile: Literal["thesis", "shaped"] = "shaped"
    # Shares of r * alpha_MAX for linear braking, angular braking and turning while moving.
    budget_shares: tuple[float, float, float] = (0.4, 0.3, 0.3)
    settle_band: Annotated[float, msgspec.Meta(gt=0.0, lt=1.0)] = 0.05  # Table 2: 5 %


class TrackParams(_Section, kw_only=True):
    """Posture tracking (3.2, 3.3.2): keep `distance_m` behind a moving object, facing it.

    Section 7.3 / Table 3: lambda1 = lambda2 = 1 rad/s, 1 m from the object.
    """

    law: Literal["continuous", "discrete"] = "continuous"  # (3.16) or (3.20)
    lambda_rad_s: tuple[Annotated[float, msgspec.Meta(gt=0.0)],
                        Annotated[float, msgspec.Meta(gt=0.0)]] = (1.0, 1.0)
    distance_m: Positive = 1.0
    priority: Literal["none", "linear", "angular"] = "none"
    converge_band_m: Positive = 0.10  # tracking error below which the robot counts as on track


class InterceptParams(_Section, kw_only=True):
    """Ball interception (4.2) and what counts as possession (issue metrics)."""

    # planned: near time-optimal re-planning (ours); optimal: planned with the time-optimal
    # approach solved every tick (ours); ipng: the thesis' scheme (figure 16); tracking: the
    # thesis' tracking-only baseline
    mode: Literal["planned", "optimal", "ipng", "tracking"] = "planned"
    possession_margin_m: Positive = 0.03  # ball centre within R_f + this of the robot centre
    relative_speed_m_s: Positive = 0.3  # ball and robot moving together below this
    hold_s: Positive = 0.5  # possession must last this long
    rest_speed_m_s: Positive = 0.05  # robot and ball "at rest" below this


class DribbleTaskParams(_Section, kw_only=True):
    """Dribbling (4.3): push the ball to `[goal] position`; what counts as arrived and lost."""

    arrive_band_m: Positive = 0.20  # ball centre within this of the goal, still held
    possession_margin_m: Positive = 0.03  # ball centre within R_f + this, inside the flippers
    lost_after_s: Positive = 0.5  # out of possession longer than this: the ball is lost
    recover: bool = True  # a ball out of reach is intercepted, then dribbled on (not in the thesis)
    recover_reach_m: Positive = 0.20  # out of reach: beyond R_f + this, or outside the flippers


class AvoidanceSpec(_Section, kw_only=True):
    """Reactive obstacle avoidance (chapter 5) wrapped around the task's primitive."""

    method: Literal["thesis", "potential", "none"] = "thesis"  # chapter 5 | potential fields
    safety_margin_m: NonNegative = 0.10  # kept between the robot's surface and obstacles'
    arrive_band_m: Positive = 0.10  # task avoid: the robot centre within this of the goal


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
    # End early, this long after the task robot's primitive action reports success (batches).
    end_after_success_s: Annotated[float, msgspec.Meta(ge=0.0)] | None = None
    seed: Annotated[int, msgspec.Meta(ge=0)] = 0
    clock: Clock = "lockstep"
    robot: RobotStart
    goal: Goal | None = None
    ball: BallStart | None = None
    obstacles: list[ObstacleSpec] = []
    target: ObstacleSpec | None = None  # the object the track task follows
    stabilize: StabilizeParams = StabilizeParams()
    track: TrackParams = TrackParams()
    intercept: InterceptParams = InterceptParams()
    dribble: DribbleTaskParams = DribbleTaskParams()
    avoidance: AvoidanceSpec = AvoidanceSpec()
    configs: ConfigFiles = ConfigFiles()

    def __post_init__(self) -> None:
        if self.task == "stabilize" and (self.goal is None or self.goal.pose is None):
            raise ValueError("task 'stabilize' needs a [goal] with a pose")
        if self.task in ("intercept", "dribble") and self.ball is None:
            raise ValueError(f"task '{self.task}' needs a [ball] (position, velocity)")
        if self.task in ("dribble", "avoid") and self.goal is None:
            raise ValueError(f"task '{self.task}' needs a [goal] position")
        if self.task == "track" and self.target is None:
            raise ValueError("task 'track' needs a [target] (position, velocity, acceleration)")
        for value in (*self.robot.pose, *self.robot.velocity):
            if not math.isfinite(value):
                raise ValueError("robot pose and velocity must be finite")


class Setup(msgspec.Struct, frozen=True, kw_only=True):
    """A scenario with every configuration file it refers to loaded."""

    @property
    def bodies(self) -> list[ObstacleSpec]:
        """Every obstacle the world holds: the scenario's, then the track target."""
        target = self.scenario.target
        named = [msgspec.structs.replace(target, name="target")] if target else []
        return [*self.scenario.obstacles, *named]

    scenario: Scenario
    robot: RobotConfig
    field: FieldConfig
    noise: NoiseConfig
    timing: TimingConfig
    ball: BallConfig
    source: str
    overrides: tuple[str, ...] = ()  # the --set items it was loaded with


CONFIG_KINDS: dict[str, tuple[str, type]] = {
    "robot": ("robot.toml", RobotConfig),
    "field": ("field.toml", FieldConfig),
    "noise": ("noise.toml", NoiseConfig),
    "timing": ("timing.toml", TimingConfig),
    "ball": ("ball.toml", BallConfig),
}


def load_scenario(path: str | Path, overrides: Sequence[str] = ()) -> Setup:
    """Load and validate a scenario and its configuration files; ConfigError on any problem.

    `overrides` are 'dotted.key=VALUE' strings (VALUE in TOML syntax; a bare word is a
    string) applied to the scenario before validation, e.g. 'stabilize.law=continuous' or
    'tune.timing.navigation_jitter_s=0.013'. A `[tune.<config>]` table (robot, field, noise,
    timing, ball) changes fields of that configuration file.
    """
    path = Path(path)
    table = read_table(path)
    for item in overrides:
        _apply_override(table, item, path)
    tune = table.pop("tune", {})
    if not isinstance(tune, dict) or set(tune) - CONFIG_KINDS.keys():
        raise ConfigError(f"{path}: field tune: tables allowed: {', '.join(CONFIG_KINDS)}")
    scenario = convert(table, Scenario, str(path))
    files = scenario.configs
    configs = {}
    for name, (default, kind) in CONFIG_KINDS.items():
        chosen = getattr(files, name)
        source = path.parent / chosen if chosen else default_path(default)
        base = _merged(read_table(source), tune.get(name, {}))
        configs[name] = convert(base, kind, f"{source} (tuned by {path})" if name in tune
                                else str(source))
    setup = Setup(scenario=scenario, source=str(path), overrides=tuple(overrides), **configs)
    _check_inside_field(setup, path)
    return setup


def _merged(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in changes.items():
        out[key] = _merged(out.get(key, {}), value) if isinstance(value, dict) else value
    return out


def _apply_override(table: dict[str, Any], item: str, path: Path) -> None:
    key, sep, text = item.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set {item!r}: expected KEY=VALUE, e.g. stabilize.law=continuous")
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text  # a bare word: a string
    *parents, leaf = key.strip().split(".")
    node = table
    for part in parents:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ConfigError(f"{path}: --set {item!r}: {part} is not a table")
    node[leaf] = value


def _check_inside_field(setup: Setup, path: Path) -> None:
    half_x = setup.field.length_m / 2 + setup.field.margin_m
    half_y = setup.field.width_m / 2 + setup.field.margin_m
    points = {"robot.pose": setup.scenario.robot.pose[:2]}
    if setup.scenario.goal is not None:
        points["goal"] = setup.scenario.goal.xy
    if setup.scenario.ball is not None:
        points["ball.position"] = setup.scenario.ball.position
    for i, obstacle in enumerate(setup.scenario.obstacles):
        points[f"obstacles[{i}].position"] = obstacle.position
    if setup.scenario.target is not None:
        points["target.position"] = setup.scenario.target.position
    for field, (x, y) in points.items():
        if abs(x) > half_x or abs(y) > half_y:
            raise ConfigError(
                f"{path}: field {field}: ({x}, {y}) is outside the playing area "
                f"(|x| <= {half_x}, |y| <= {half_y})"
            )
