"""Message schemas: msgpack maps with a schema version, validated on receipt.

Every message is a frozen msgspec Struct encoded as a msgpack map (field name -> value), so any
msgpack implementation can produce or read them. Decoding checks type, shape (fixed-length
vectors) and finiteness of every float; anything else raises `InvalidMessage` and the receiving
process drops and counts it. `docs/protocol.md` lists which key carries which message.

Conventions: SI units, angles in radians; `tick` is the world tick the data belongs to and `t`
its simulated time (tick * tick_s); vectors are named with their frame.
"""

from __future__ import annotations

from typing import Annotated, Literal, TypeVar

import msgspec

from mermaid_lite.config import BallConfig, FieldConfig, NoiseConfig, RobotConfig, TimingConfig
from mermaid_lite.scenario import (AvoidanceSpec, DribbleTaskParams, Goal, InterceptParams,
                                   StabilizeParams, TrackParams)

SCHEMA_VERSION = 1

# A finite float: msgspec rejects NaN and +-inf through the bounds check.
F = Annotated[float, msgspec.Meta(ge=-1e15, le=1e15)]
Vec2 = tuple[F, F]
Vec3 = tuple[F, F, F]
Tick = Annotated[int, msgspec.Meta(ge=0)]
Version = Literal[1]

Priority = Literal["none", "linear", "angular"]
CommandKind = Literal["velocity", "acceleration"]


class InvalidMessage(Exception):
    """A payload that is not a valid message of the expected kind."""


class Message(msgspec.Struct, frozen=True, kw_only=True):
    v: Version = SCHEMA_VERSION


# ---------------------------------------------------------------------------------------------
# World -> everyone


class Clock(Message, frozen=True, kw_only=True):
    """Lockstep: all sensor data of `tick` has been published; robots may compute it."""

    tick: Tick
    t: F


class End(Message, frozen=True, kw_only=True):
    """The run is over; processes publish their final status and exit."""

    tick: Tick
    t: F
    reason: str


# ---------------------------------------------------------------------------------------------
# World -> one robot (simulated sensors; never ground truth)


class Odometry(Message, frozen=True, kw_only=True):
    """Wheel encoders (quantised angles) and the rate gyro, sampled at `t`."""

    tick: Tick
    t: F
    wheel_angles_rad: list[F]  # one per wheel, unwrapped, quantised to the encoder resolution
    gyro_rad_s: F  # chassis yaw rate with noise and bias


class Fix(Message, frozen=True, kw_only=True):
    """A self-localisation fix (world frame) with its standard deviations."""

    tick: Tick
    t: F
    pose: Vec3  # x (m), y (m), theta (rad), world frame
    sigma: Vec3


class ObstacleDetection(msgspec.Struct, frozen=True, kw_only=True):
    position: Vec2  # robot frame, m: centre of the obstacle
    radius: F  # m


class Camera(Message, frozen=True, kw_only=True):
    """One omnidirectional camera frame: what is visible within range, in the robot frame."""

    tick: Tick
    t: F
    ball: list[Vec2]  # zero or one detection, robot frame (m)
    obstacles: list[ObstacleDetection]


# ---------------------------------------------------------------------------------------------
# Robot processes


class Pose(Message, frozen=True, kw_only=True):
    """Localisation output: pose and velocity estimate at `t`."""

    tick: Tick
    t: F
    pose: Vec3  # x, y (m), theta (rad), world frame
    velocity: Vec3  # vx, vy (m/s) world frame, omega (rad/s)
    sigma: Vec3  # standard deviations of pose


class BallRelative(msgspec.Struct, frozen=True, kw_only=True):
    """The ball relative to the robot, from the detections in the robot's odometry frame:
    the localisation's error is not in it (perception/relative.py)."""

    offset: Vec2  # ball centre minus the robot's estimated centre, world axes, m
    velocity: Vec2  # over the ground, world axes, m/s
    acceleration: Vec2  # world axes, m/s^2
    sigma: F  # offset standard deviation, m


class BallEstimate(msgspec.Struct, frozen=True, kw_only=True):
    position: Vec2  # world frame, m
    velocity: Vec2  # world frame, m/s
    acceleration: Vec2  # world frame, m/s^2 (rolling friction of (4.2) while moving)
    sigma: F  # position standard deviation, m
    age_s: F  # time since the last detection
    relative: BallRelative | None = None  # the same ball relative to the robot, if seen


class ObstacleEstimate(msgspec.Struct, frozen=True, kw_only=True):
    position: Vec2  # world frame, m
    velocity: Vec2  # world frame, m/s
    radius: F  # m


class Percept(Message, frozen=True, kw_only=True):
    """Perception output: filtered ball and obstacles at `t`, world frame."""

    tick: Tick
    t: F
    ball: BallEstimate | None
    obstacles: list[ObstacleEstimate]


class Command(Message, frozen=True, kw_only=True):
    """Navigation output: a chassis command in the robot frame, with its type.

    kind="velocity": value = (vx, vy, omega) in m/s, m/s, rad/s.
    kind="acceleration": value = (ax, ay, alpha) in m/s^2, m/s^2, rad/s^2.
    """

    tick: Tick
    t: F
    kind: CommandKind
    value: Vec3
    priority: Priority = "none"
    period_s: F  # the sampling period T measured by navigation for this command
    action: str  # primitive action in charge
    behaviour: str
    primitive: str = ""  # the navigation primitive (or mode) the action used
    status: Literal["running", "success", "failure"] = "running"  # the action's, after this step
    avoiding: bool = False  # obstacle avoidance changed the primitive's command
    markers: dict[str, Vec2] = {}  # named world-frame points for the viewer (e.g. the goal)


class Wheels(Message, frozen=True, kw_only=True):
    """Actuator driver output: wheel speed set-points for the motors."""

    tick: Tick
    t: F
    speeds_rad_s: list[F]  # one per wheel, within the driver's limits
    watchdog: bool  # true while braking because commands stopped arriving
    command_tick: Annotated[int, msgspec.Meta(ge=-1)]  # tick of the command in use, -1 if none


class Ack(Message, frozen=True, kw_only=True):
    """Lockstep: `node` has published everything it had for `tick`."""

    tick: Tick
    node: str


class Status(Message, frozen=True, kw_only=True):
    """Health of a process: invalid messages dropped, per key kind."""

    node: str
    t: F
    invalid: dict[str, int]
    final: bool
    figures: dict[str, F] = {}  # wall-clock figures, never part of metrics.json


# ---------------------------------------------------------------------------------------------
# Ground truth: for the recorder (viewer and metrics) only. No robot process subscribes to it.


class RobotTruth(msgspec.Struct, frozen=True, kw_only=True):
    team: str
    id: int
    pose: Vec3  # world frame
    velocity: Vec3  # vx, vy world frame, omega
    wheel_speeds_rad_s: list[F]  # as measured on the joints
    wheel_accels_rad_s2: list[F]  # mean over the last tick
    ball_contact: bool = False  # touched the ball during the last tick


class BodyTruth(msgspec.Struct, frozen=True, kw_only=True):
    position: Vec2
    velocity: Vec2
    radius: F
    name: str = ""  # "ball", "obstacle_<k>" in scenario order, or "target"


class Truth(Message, frozen=True, kw_only=True):
    tick: Tick
    t: F
    robots: list[RobotTruth]
    ball: BodyTruth | None
    obstacles: list[BodyTruth]
    collisions: Annotated[int, msgspec.Meta(ge=0)]  # robot contacts with anything but floor, ball


M = TypeVar("M", bound=msgspec.Struct)

_encoder = msgspec.msgpack.Encoder()
_decoders: dict[type, msgspec.msgpack.Decoder] = {}


def encode(message: msgspec.Struct) -> bytes:
    return _encoder.encode(message)


def decode(payload: bytes, kind: type[M]) -> M:
    """Decode and validate one message, or raise InvalidMessage saying what is wrong."""
    decoder = _decoders.get(kind)
    if decoder is None:
        decoder = _decoders[kind] = msgspec.msgpack.Decoder(kind)
    try:
        return decoder.decode(payload)
    except (msgspec.ValidationError, msgspec.DecodeError) as err:
        raise InvalidMessage(str(err)) from None


# ---------------------------------------------------------------------------------------------
# Run information, served by the world on the `info` queryable.


class RosterEntry(msgspec.Struct, frozen=True, kw_only=True):
    """One robot of the run and the task its navigation process runs."""

    team: str
    id: int
    task: str  # a scenario task ("stabilize", ...) or "idle"
    goal: Goal | None = None  # world frame
    target_start: Vec2 | None = None  # where the object to track starts (a hint, world frame)
    stabilize: StabilizeParams = StabilizeParams()
    track: TrackParams = TrackParams()
    intercept: InterceptParams = InterceptParams()
    dribble: DribbleTaskParams = DribbleTaskParams()
    avoidance: AvoidanceSpec = AvoidanceSpec()


class RunInfo(Message, frozen=True, kw_only=True):
    """Everything a process of a run needs to know that is not its own configuration."""

    run_id: str
    scenario: str
    task: str
    clock: Literal["lockstep", "realtime"]
    seed: int
    duration_s: F
    end_after_success_s: F | None  # end the run this long after the task robot's success
    timing: TimingConfig
    field: FieldConfig
    robot: RobotConfig  # the model the world simulates (viewer footprints)
    ball: BallConfig  # the ball's size and rolling resistance
    noise: NoiseConfig  # specification of the simulated sensors (estimators use it)
    robots: list[RosterEntry]
