"""The simulated world: MuJoCo physics stepped in ticks, simulated sensors, ground truth.

Lifecycle: `World(...)` builds and compiles the model (`world.model`), places every body at its
initial pose with its initial velocity; each `advance()` is one tick (`timing.tick_s`) made of a
whole number of physics substeps. Per substep: wheel set-points follow a linear ramp from the
previous tick's set-points to the new ones (a motor profile, then held), moving obstacles are
put at p0 + v t, the physics steps, and robot contact onsets are counted (every substep, so none
is missed). `data` holds the state after the last step; its derived quantities (xpos, contacts)
are those of the step's start, one substep older, which is all a renderer needs.

Inputs: wheel speed set-points per robot (rad/s; clamped to +-max_wheel_speed_rad_s).
Outputs: odometry, fixes, camera frames (simulated sensors, `world.sensors`) and ground truth.
Noise: one numpy Generator per robot and sensor, seeded with
`SeedSequence(seed, spawn_key=(robot_index, sensor))`, so readings do not depend on the order in
which sensors are read. Same inputs and seed give bit-identical outputs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

import mujoco
import numpy as np

from mermaid_lite import messages
from mermaid_lite.config import BallConfig, FieldConfig, NoiseConfig, TimingConfig
from mermaid_lite.scenario import BallStart, ObstacleSpec
from primitives.kinematics import B, inverse_kinematics, wheel_jacobian
from world import model, sensors
from world.model import RobotEntry

__all__ = ["RobotEntry", "Sensor", "World", "substeps_per_tick"]

SUBSTEP_TOLERANCE = 1e-9  # relative: tick_s must be this close to n * physics_step_s
NOT_COUNTED = -1  # collision entity of geoms whose contacts are not collisions


class Sensor(IntEnum):
    """Second element of the noise streams' spawn key."""

    GYRO = 0
    FIX = 1
    CAMERA = 2


@dataclass(frozen=True)
class _Robot:
    """Where a robot lives in mjModel / mjData."""

    entry: RobotEntry
    qpos: int  # free joint: x y z, then quaternion w x y z
    dof: int  # free joint: linear (world frame), then angular (body frame)
    wheel_qpos: np.ndarray
    wheel_dofs: np.ndarray
    wheels: slice  # this robot's part of the World's per-wheel arrays
    wheel_jacobian: np.ndarray  # J of (A1.7)


def substeps_per_tick(timing: TimingConfig) -> int:
    """Physics steps in one tick; raises ValueError unless tick_s is a whole multiple."""
    n = round(timing.tick_s / timing.physics_step_s)
    if n < 1 or abs(n * timing.physics_step_s - timing.tick_s) > SUBSTEP_TOLERANCE * timing.tick_s:
        raise ValueError(
            f"tick_s {timing.tick_s} is not a whole multiple of physics_step_s "
            f"{timing.physics_step_s}"
        )
    return n


def yaw_of(quat: np.ndarray) -> float:
    """Heading (rad, about world z) of a body with quaternion (w, x, y, z)."""
    w, x, y, z = quat
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def rolling_angular_velocity(velocity: Sequence[float], radius_m: float) -> np.ndarray:
    """Angular velocity of a ball rolling without slip on the floor at `velocity` (world)."""
    vx, vy = velocity
    return np.array([-vy / radius_m, vx / radius_m, 0.0])


class World:
    """MSL field with robots, ball and obstacles, stepped one tick at a time."""

    def __init__(
        self,
        field: FieldConfig,
        ball: BallConfig,
        robots: Sequence[RobotEntry],
        ball_start: BallStart | None,
        obstacles: Sequence[ObstacleSpec],
        noise: NoiseConfig,
        timing: TimingConfig,
        seed: int,
    ) -> None:
        names = [(r.team, r.id) for r in robots]
        if len(set(names)) != len(names):
            raise ValueError(f"robots are not uniquely named: {names}")
        self._timing = timing
        self._noise = noise
        self._ball_config = ball
        self._obstacles = tuple(obstacles)
        self._substeps = substeps_per_tick(timing)
        xml = model.build_mjcf(field, ball, robots, ball_start, obstacles, timing)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self._robots = self._locate_robots(robots)
        self._index = {(r.entry.team, r.entry.id): i for i, r in enumerate(self._robots)}
        n_wheels = sum(r.entry.config.n_wheels for r in self._robots)
        self._wheel_actuators = np.array(
            [self.model.actuator(model.wheel_actuator(r.entry.team, r.entry.id, i)).id
             for r in self._robots for i in range(r.entry.config.n_wheels)], dtype=np.int64)
        self._previous_setpoints = np.zeros(n_wheels)
        self._setpoints = np.zeros(n_wheels)
        self._ball_qpos, self._ball_dof = self._locate_ball(ball_start)
        self._mocap = [
            (k, int(self.model.body_mocapid[self.model.body(model.obstacle_body(k)).id]))
            for k, spec in enumerate(self._obstacles) if model.is_moving(spec)
        ]
        self._geom_entity = self._collision_entities()
        self._touching: set[tuple[int, int]] = set()
        self._collisions = 0
        self._ball_geoms = self._geoms_of(model.BALL_BODY) if ball_start is not None else set()
        self._robot_entity = {self.model.body_rootid[self.model.body(
            model.chassis_body(r.entry.team, r.entry.id)).id]: i for i, r in enumerate(self._robots)}
        self._ball_touched = [False] * len(self._robots)  # during the last tick
        self.tick = 0
        self._wheel_dofs = np.concatenate(
            [r.wheel_dofs for r in self._robots] or [np.empty(0, np.int64)])
        self._set_initial_state(ball_start)
        self._previous_wheel_speeds = self.data.qvel[self._wheel_dofs].copy()
        self._rng = {
            (i, s): np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(i, int(s))))
            for i in range(len(self._robots)) for s in Sensor
        }

    # --- set-up ---------------------------------------------------------------------------

    def _locate_robots(self, robots: Sequence[RobotEntry]) -> list[_Robot]:
        located, first = [], 0
        for entry in robots:
            n = entry.config.n_wheels
            free = self.model.joint(model.free_joint(entry.team, entry.id))
            wheels = [self.model.joint(model.wheel_joint(entry.team, entry.id, i))
                      for i in range(n)]
            located.append(_Robot(
                entry=entry,
                qpos=int(free.qposadr[0]),
                dof=int(free.dofadr[0]),
                wheel_qpos=np.array([int(j.qposadr[0]) for j in wheels]),
                wheel_dofs=np.array([int(j.dofadr[0]) for j in wheels]),
                wheels=slice(first, first + n),
                wheel_jacobian=wheel_jacobian(entry.config.wheel_angles_rad,
                                              entry.config.wheel_distance_m),
            ))
            first += n
        return located

    def _locate_ball(self, ball_start: BallStart | None) -> tuple[int, int]:
        if ball_start is None:
            return -1, -1
        joint = self.model.joint(model.BALL_JOINT)
        return int(joint.qposadr[0]), int(joint.dofadr[0])

    def _collision_entities(self) -> np.ndarray:
        """Per geom: the robot or obstacle or field structure it belongs to, or NOT_COUNTED.

        Entities are top-level bodies (robots, obstacles, goals, walls); the floor and painted
        lines (world body) and the ball are not counted."""
        m = self.model
        entity = m.body_rootid[m.geom_bodyid].astype(np.int64)
        entity[entity == 0] = NOT_COUNTED
        if self._ball_qpos >= 0:
            entity[entity == m.body(model.BALL_BODY).id] = NOT_COUNTED
        return entity

    def _geoms_of(self, body: str) -> set[int]:
        body_id = self.model.body(body).id
        return {g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] == body_id}

    def _set_initial_state(self, ball_start: BallStart | None) -> None:
        d = self.data
        for robot in self._robots:
            vx, vy, omega = robot.entry.start.velocity
            d.qvel[robot.dof:robot.dof + 2] = B(robot.entry.start.pose[2]) @ (vx, vy)
            d.qvel[robot.dof + 5] = omega  # body z = world z: the robot starts level
            speeds = inverse_kinematics(robot.wheel_jacobian, robot.entry.config.wheel_radius_m,
                                        np.array([vx, vy, omega]))
            d.qvel[robot.wheel_dofs] = speeds
            self.set_wheel_setpoints(robot.entry.team, robot.entry.id, speeds)
        self._previous_setpoints = self._setpoints.copy()
        d.ctrl[self._wheel_actuators] = self._setpoints
        for robot in self._robots:  # ball handlers: always on, at speed from the start
            team, rid, cfg = robot.entry.team, robot.entry.id, robot.entry.config
            if cfg.has_ball_handler:
                for side in ("left", "right"):
                    omega = model.handler_speed_rad_s(cfg, side)
                    d.ctrl[self.model.actuator(model.handler_actuator(team, rid, side)).id] = omega
                    d.qvel[self.model.joint(model.handler_joint(team, rid, side)).dofadr[0]] = omega
        if ball_start is not None:
            d.qvel[self._ball_dof:self._ball_dof + 3] = (*ball_start.velocity, 0.0)
            d.qvel[self._ball_dof + 3:self._ball_dof + 6] = rolling_angular_velocity(
                ball_start.velocity, self._ball_config.radius_m)
        mujoco.mj_forward(self.model, d)

    # --- stepping -------------------------------------------------------------------------

    @property
    def t(self) -> float:
        return self.tick * self._timing.tick_s

    def set_wheel_setpoints(self, team: str, id: int, speeds_rad_s: np.ndarray) -> None:
        """New wheel speed set-points (rad/s), reached by the end of the next tick."""
        robot = self._lookup(team, id)[1]
        speeds = np.asarray(speeds_rad_s, dtype=np.float64)
        if speeds.shape != (robot.entry.config.n_wheels,) or not np.all(np.isfinite(speeds)):
            raise ValueError(f"{team} {id}: need {robot.entry.config.n_wheels} finite speeds, "
                             f"got {speeds_rad_s!r}")
        limit = robot.entry.config.max_wheel_speed_rad_s
        self._setpoints[robot.wheels] = np.clip(speeds, -limit, limit)

    def advance(self) -> None:
        """One tick of physics."""
        m, d = self.model, self.data
        self._previous_wheel_speeds = d.qvel[self._wheel_dofs].copy()
        step = self._setpoints - self._previous_setpoints
        first_substep = self.tick * self._substeps
        self._ball_touched = [False] * len(self._robots)
        for k in range(1, self._substeps + 1):
            d.ctrl[self._wheel_actuators] = self._previous_setpoints + step * (k / self._substeps)
            self._place_obstacles((first_substep + k - 1) * self._timing.physics_step_s)
            mujoco.mj_step(m, d)
            self._count_collisions()
            self._note_ball_contacts()
        self._previous_setpoints = self._setpoints.copy()
        self.tick += 1

    def _place_obstacles(self, t: float) -> None:
        for k, mocap in self._mocap:
            spec = self._obstacles[k]
            self.data.mocap_pos[mocap, :2] = _moved(spec, t)

    def _count_collisions(self) -> None:
        """Count contact onsets between robots and anything but the floor and the ball."""
        d = self.data
        entities = self._geom_entity[d.contact.geom]  # (ncon, 2)
        counted = (entities != NOT_COUNTED).all(axis=1) & (entities[:, 0] != entities[:, 1])
        touching = {(min(a, b), max(a, b)) for a, b in entities[counted].tolist()}
        self._collisions += len(touching - self._touching)
        self._touching = touching

    def _note_ball_contacts(self) -> None:
        """Remember which robots touched the ball during this tick."""
        if not self._ball_geoms:
            return
        d = self.data
        for a, b in d.contact.geom.tolist():
            other = b if a in self._ball_geoms else a if b in self._ball_geoms else None
            if other is None:
                continue
            robot = self._robot_entity.get(int(self.model.body_rootid[self.model.geom_bodyid[other]]))
            if robot is not None:
                self._ball_touched[robot] = True

    # --- sensors --------------------------------------------------------------------------

    def odometry(self, team: str, id: int) -> messages.Odometry:
        i, robot = self._lookup(team, id)
        angles = sensors.encoders(self.data.qpos[robot.wheel_qpos], self._noise.encoders)
        yaw_rate = float(self.data.qvel[robot.dof + 5])  # body-frame z: what a gyro measures
        return messages.Odometry(
            tick=self.tick, t=self.t, wheel_angles_rad=angles.tolist(),
            gyro_rad_s=sensors.gyro(yaw_rate, self._noise.gyro, self._rng[i, Sensor.GYRO]),
        )

    def fix(self, team: str, id: int) -> messages.Fix:
        i, robot = self._lookup(team, id)
        noise = self._noise.fix
        x, y, theta = sensors.fix(self._pose(robot), noise, self._rng[i, Sensor.FIX]).tolist()
        return messages.Fix(tick=self.tick, t=self.t, pose=(x, y, theta),
                            sigma=(noise.sigma_xy_m, noise.sigma_xy_m, noise.sigma_theta_rad))

    def camera(self, team: str, id: int) -> messages.Camera:
        i, robot = self._lookup(team, id)
        others = [r for r in self._robots if r is not robot]
        points = [self._pose(r)[:2] for r in others] + [self._obstacle_position(k)
                                                       for k in range(len(self._obstacles))]
        radii = [r.entry.config.body_radius_m for r in others] + [
            o.radius for o in self._obstacles]
        seen = sensors.camera(
            self._pose(robot), self._ball_position(), np.array(points).reshape(-1, 2),
            np.array(radii), self._noise.camera, self._rng[i, Sensor.CAMERA],
        )
        return messages.Camera(
            tick=self.tick, t=self.t,
            ball=[(x, y) for x, y in seen.ball.tolist()],
            obstacles=[messages.ObstacleDetection(position=(x, y), radius=r)
                       for (x, y), r in zip(seen.obstacles.tolist(),
                                            seen.obstacle_radii.tolist())],
        )

    # --- ground truth ---------------------------------------------------------------------

    def truth(self) -> messages.Truth:
        d = self.data
        robots = []
        for i, robot in enumerate(self._robots):
            x, y, theta = self._pose(robot).tolist()
            vx, vy = d.qvel[robot.dof:robot.dof + 2].tolist()
            omega = _world_yaw_rate(d.qpos[robot.qpos + 3:robot.qpos + 7],
                                    d.qvel[robot.dof + 3:robot.dof + 6])
            speeds = d.qvel[robot.wheel_dofs]
            previous = self._previous_wheel_speeds[robot.wheels]
            robots.append(messages.RobotTruth(
                team=robot.entry.team, id=robot.entry.id, pose=(x, y, theta),
                velocity=(vx, vy, omega), wheel_speeds_rad_s=speeds.tolist(),
                wheel_accels_rad_s2=((speeds - previous) / self._timing.tick_s).tolist(),
                ball_contact=self._ball_touched[i],
            ))
        ball = None
        position = self._ball_position()
        if position is not None:
            bx, by = position.tolist()
            bvx, bvy = d.qvel[self._ball_dof:self._ball_dof + 2].tolist()
            ball = messages.BodyTruth(position=(bx, by), velocity=(bvx, bvy),
                                      radius=self._ball_config.radius_m, name="ball")
        obstacles = [
            messages.BodyTruth(position=_moved(spec, self.t), velocity=_velocity(spec, self.t),
                               radius=spec.radius, name=spec.name or f"obstacle_{k}")
            for k, spec in enumerate(self._obstacles)
        ]
        return messages.Truth(tick=self.tick, t=self.t, robots=robots, ball=ball,
                              obstacles=obstacles, collisions=self._collisions)

    # --- helpers --------------------------------------------------------------------------

    def _lookup(self, team: str, id: int) -> tuple[int, _Robot]:
        try:
            i = self._index[team, id]
        except KeyError:
            raise KeyError(f"no robot {team} {id} in this world") from None
        return i, self._robots[i]

    def _pose(self, robot: _Robot) -> np.ndarray:
        q = self.data.qpos[robot.qpos:robot.qpos + 7]
        return np.array([q[0], q[1], yaw_of(q[3:7])])

    def _ball_position(self) -> np.ndarray | None:
        if self._ball_qpos < 0:
            return None
        return self.data.qpos[self._ball_qpos:self._ball_qpos + 2].copy()

    def _obstacle_position(self, k: int) -> np.ndarray:
        return np.asarray(_moved(self._obstacles[k], self.t))


def _world_yaw_rate(quat: np.ndarray, body_angular_velocity: np.ndarray) -> float:
    """z component, in the world frame, of an angular velocity given in the body frame."""
    world = np.zeros(3)
    mujoco.mju_rotVecQuat(world, body_angular_velocity, quat)
    return float(world[2])


def _moved(spec: ObstacleSpec, t: float) -> tuple[float, float]:
    """Position of an obstacle at time t: p0 + v t + a t^2 / 2."""
    (x, y), (vx, vy), (ax, ay) = spec.position, spec.velocity, spec.acceleration
    return (x + vx * t + 0.5 * ax * t * t, y + vy * t + 0.5 * ay * t * t)


def _velocity(spec: ObstacleSpec, t: float) -> tuple[float, float]:
    """Velocity of an obstacle at time t: v + a t."""
    return (spec.velocity[0] + spec.acceleration[0] * t, spec.velocity[1] + spec.acceleration[1] * t)
