"""Primitive actions: each selects navigation primitives and feeds them references.

A primitive action is the unit that drives the robot (exactly one at a time, chosen by a
behaviour). Lifecycle, as in py_trees: `initialise` when it takes control, `step` every
navigation cycle with the measured period T, `status` after a step, `terminate` when it hands
over. The arithmetic lives in `primitives/`; actions only wire references to it.
"""

from __future__ import annotations

import abc
import dataclasses
import enum
import math
from dataclasses import dataclass, field
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from mermaid_lite.chassis import chassis_of
from mermaid_lite.config import BallConfig, FieldConfig, RobotConfig
from mermaid_lite.messages import CommandKind, ObstacleEstimate, Priority
from mermaid_lite.navigation.beliefs import Beliefs
from mermaid_lite.scenario import (AvoidanceSpec, Goal, InterceptParams, StabilizeParams,
                                   TrackParams)
from primitives import avoidance, potential_fields
from primitives.avoidance import AvoidanceParams, BallAvoidance, ObstacleInput, ObstacleLike
from primitives.potential_fields import PotentialFieldParams
from primitives.interception import (BallState, InterceptionMode, InterceptionParams,
                                     Interceptor, RobotState, ball_acceleration, predict_ball)
from primitives.dribbling import BallState as DribbleBallState
from primitives.dribbling import Dribbler, DribbleLimits
from primitives.dribbling import RobotState as DribbleRobot
from primitives.intercept_optimal import RecedingApproach
from primitives.kinematics import B, robot_acceleration, world_acceleration, wrap_angle
from primitives.limits import WheelLimits
from primitives.orientation import (OrientationReference, TorqueOrientationParams,
                                    TorqueOrientationState, VelocityOrientationParams,
                                    face_point, orientation_torque, orientation_velocity)
from primitives.shaping import motion_budget, shape_velocity
from primitives.stabilization import (StabilizationParams, continuous_stabilization,
                                      discrete_stabilization)
from primitives.tracking import (DiscreteTrackingState, PointReference, TrackingParams,
                                 continuous_tracking, discrete_tracking)


class Status(enum.Enum):
    RUNNING = "running"
    """Still working towards its goal."""
    SUCCESS = "success"
    """Goal reached and held for the required time."""
    FAILURE = "failure"
    """Cannot reach its goal."""


@dataclass(frozen=True)
class ChassisCommand:
    """A command for the actuator driver, robot frame."""

    kind: CommandKind
    value: np.ndarray  # (vx, vy, omega) or (ax, ay, alpha)
    priority: Priority = "none"
    primitive: str = ""
    markers: dict[str, tuple[float, float]] = field(default_factory=dict)  # world frame, viewer
    avoiding: bool = False  # obstacle avoidance changed the primitive's command


class PrimitiveAction(abc.ABC):
    """A primitive action; one with a target may expose it as `goal_position()` (m, world, or
    None), the horizon of the obstacle avoider's safety condition (5.7) when it is wrapped in
    `AvoidObstacles`. A goal that moves (`goal_moves`: the ball's) is not judged unreachable."""

    name: ClassVar[str]
    goal_moves: ClassVar[bool] = False

    def initialise(self, beliefs: Beliefs) -> None:
        """Called when the action takes control of the robot."""

    @abc.abstractmethod
    def step(self, beliefs: Beliefs, period_s: float) -> ChassisCommand:
        """One navigation cycle with the measured sampling period T."""

    @abc.abstractmethod
    def status(self) -> Status:
        """Outcome so far (after the last step)."""

    def terminate(self) -> None:
        """Called when another action takes over."""


class Hold(PrimitiveAction):
    """Stand still: zero chassis velocity."""

    name = "hold"

    def step(self, beliefs: Beliefs, period_s: float) -> ChassisCommand:
        return ChassisCommand("velocity", np.zeros(3), primitive="none")

    def status(self) -> Status:
        return Status.RUNNING


class GoToPosture(PrimitiveAction):
    """Reach a posture (or a position, heading free) and keep it: point stabilization
    (3.2)/(3.12) + orientation velocity control (3.37), shaped to the wheel limits if asked.

    Succeeds once position and orientation have stayed within tolerance for `hold_s`.
    """

    name = "go_to_posture"

    def __init__(
        self,
        goal: Goal,
        params: StabilizeParams,
        robot: RobotConfig,
        *,
        position_tolerance_m: float = 0.05,
        angle_tolerance_rad: float = 0.05,
        hold_s: float = 0.5,
    ) -> None:
        self.target = np.asarray(goal.xy, dtype=float)
        self.heading = None if goal.pose is None else float(goal.pose[2])
        self.params = params
        pole = params.position_pole_rad_s
        self.position_params = StabilizationParams((pole, pole))
        self.orientation_params = VelocityOrientationParams(params.orientation_pole_z)
        self.budget = motion_budget(robot.wheel_radius_m, robot.wheel_distance_m,
                                    robot.max_wheel_accel_rad_s2, params.budget_shares)
        self.position_tolerance_m = position_tolerance_m
        self.angle_tolerance_rad = angle_tolerance_rad
        self.hold_s = hold_s
        self._held_since: float | None = None

    def goal_position(self) -> np.ndarray:
        return self.target

    def initialise(self, beliefs: Beliefs) -> None:
        self._held_since = None

    def _heading_error(self, theta: float) -> float:
        return 0.0 if self.heading is None else wrap_angle(self.heading - theta)

    def step(self, beliefs: Beliefs, period_s: float) -> ChassisCommand:
        p, theta, p_g = beliefs.position, beliefs.theta, self.target
        omega = 0.0 if self.heading is None else orientation_velocity(
            theta, OrientationReference(self.heading), period_s, self.orientation_params)
        if self.params.law == "discrete":
            v = discrete_stabilization(p, p_g, theta, omega, period_s, self.position_params)
        else:
            v = continuous_stabilization(p, p_g, theta, self.position_params)
        if self.params.profile == "shaped":
            v, omega = shape_velocity(v, omega, float(np.linalg.norm(p - p_g)),
                                      self._heading_error(theta), self.budget, period_s)
        self._track_hold(beliefs)
        return ChassisCommand(
            "velocity", np.array([v[0], v[1], omega]), self.params.priority,
            primitive=f"stabilize_{self.params.law}+orientation_velocity+{self.params.profile}",
            markers={"goal": (float(p_g[0]), float(p_g[1]))},
        )

    def _track_hold(self, beliefs: Beliefs) -> None:
        inside = (np.linalg.norm(beliefs.position - self.target) <= self.position_tolerance_m
                  and abs(self._heading_error(beliefs.theta)) <= self.angle_tolerance_rad)
        if not inside:
            self._held_since = None
        elif self._held_since is None:
            self._held_since = beliefs.t

    def status(self) -> Status:
        return Status.RUNNING if self._held_since is None else Status.SUCCESS


def avoider_for(method: str, robot: RobotConfig, safety_margin_m: float, *,
                dribbling: bool = False, ball_limits: DribbleLimits | None = None
                ) -> tuple[Any, AvoidanceParams | PotentialFieldParams]:
    """The avoider module of a method (chapter 5 or potential fields) and its parameters, for
    the robot alone or, dribbling, for the ball it steers (section 5.5): the disc the robot
    sweeps about the ball, and, given `ball_limits` (`Dribbler.limits`), the ball's admissible
    motion as the steered body's: speed v_max, acceleration a_max, braking on its own friction
    C_rr g (the robot can only push)."""
    if method == "potential":
        radius = (AvoidanceParams.for_dribbling(robot).body_radius_m if dribbling
                  else robot.body_radius_m)
        speed = {} if ball_limits is None else {"max_speed_m_s": ball_limits.v_max_m_s}
        return potential_fields, PotentialFieldParams(body_radius_m=radius,
                                                      safety_margin_m=safety_margin_m, **speed)
    if not dribbling:
        return avoidance, AvoidanceParams.for_robot(robot, safety_margin_m=safety_margin_m)
    motion = {} if ball_limits is None else {
        "max_speed_m_s": ball_limits.v_max_m_s, "max_accel_m_s2": ball_limits.a_max_m_s2,
        "braking_fraction": min(1.0, ball_limits.brake_m_s2 / ball_limits.a_max_m_s2)}
    return avoidance, AvoidanceParams.for_dribbling(robot, safety_margin_m=safety_margin_m,
                                                    **motion)


GOAL_MARGIN_FLOOR_M = 0.02  # m: the least safety margin a moving goal may leave an obstacle


def obstacles_for_goal(obstacles: Sequence[ObstacleLike], goal: np.ndarray,
                       params: AvoidanceParams | PotentialFieldParams
                       ) -> tuple[ObstacleInput, ...]:
    """The obstacles as (position, velocity, radius), each one that a moving goal lies within
    the safety margin of shrunk so that the goal keeps what it leaves (the body disc's
    clearance, down to GOAL_MARGIN_FLOOR_M): where the robot's centre meets a ball at rest next
    to an obstacle may lie within the margin, and the avoider (which grows every obstacle by
    body radius plus margin) would hold the robot short of the ball. The other obstacles keep
    the full margin. The disc (chassis and flippers) is conservative there: pushing the ball
    straight at the obstacle, the flipper tips stay 0.11 m off it."""
    out: list[ObstacleInput] = []
    for o in obstacles:
        clear = (float(np.hypot(*(np.asarray(o.position, dtype=float) - goal))) - o.radius
                 - params.body_radius_m)
        cut = max(0.0, params.safety_margin_m - max(clear, GOAL_MARGIN_FLOOR_M))
        out.append(((float(o.position[0]), float(o.position[1])),
                    (float(o.velocity[0]), float(o.velocity[1])), max(0.0, o.radius - cut)))
    return tuple(out)


class AvoidObstacles(PrimitiveAction):
    """Any primitive action with reactive obstacle avoidance (chapter 5) wrapped around it.

    The inner action's command goes to the world frame, through the avoider (velocity form
    (5.3)-(5.4) for velocity commands, torque form (5.20)-(5.21) for acceleration commands),
    and back. `method` picks the thesis' avoider or the potential-fields baseline (5.1).
    """

    def __init__(self, inner: PrimitiveAction, robot: RobotConfig, method: str,
                 safety_margin_m: float) -> None:
        self.inner = inner
        self.name = inner.name
        self.avoider, self.params = avoider_for(method, robot, safety_margin_m)
        self.unreachable = False

    def initialise(self, beliefs: Beliefs) -> None:
        self.inner.initialise(beliefs)

    def terminate(self) -> None:
        self.inner.terminate()

    def status(self) -> Status:
        return Status.FAILURE if self.unreachable else self.inner.status()

    def step(self, beliefs: Beliefs, period_s: float) -> ChassisCommand:
        command = self.inner.step(beliefs, period_s)
        if not beliefs.obstacles:
            return command
        theta, omega = beliefs.theta, float(beliefs.velocity[2])
        v_world = beliefs.velocity[:2]
        v_robot = B(theta).T @ v_world
        goal = getattr(self.inner, "goal_position", lambda: None)()
        obstacles: Sequence[ObstacleInput] = beliefs.obstacles
        if goal is not None and self.inner.goal_moves:
            obstacles = obstacles_for_goal(obstacles, goal, self.params)
        linear = command.value[:2]
        if command.kind == "velocity":
            result = self.avoider.avoid_velocity(beliefs.position, B(theta) @ linear,
                                                 obstacles, self.params, goal=goal,
                                                 v_world=v_world, T=period_s)
            linear = B(theta).T @ result.command_world
        else:
            a_world = world_acceleration(linear, theta, omega, v_robot)
            result = self.avoider.avoid_acceleration(beliefs.position, v_world, a_world,
                                                     obstacles, self.params, period_s,
                                                     goal=goal)
            linear = robot_acceleration(result.command_world, theta, omega, v_robot)
        self.unreachable = result.unreachable and not self.inner.goal_moves
        return dataclasses.replace(command, value=np.array([*linear, command.value[2]]),
                                   avoiding=result.active)


def _stop(beliefs: Beliefs, priority: Priority, primitive: str) -> ChassisCommand:
    """Accelerations that bring translation and rotation to rest in about half a second."""
    v_robot = B(beliefs.theta).T @ beliefs.velocity[:2]
    value = np.array([*(-v_robot / STOP_TIME_S), -beliefs.velocity[2] / STOP_TIME_S])
    return ChassisCommand("acceleration", value, priority, primitive=primitive)


STOP_TIME_S = 0.5


BALL_MARGIN_M = 0.05  # m: the robot's outline to the ball's surface while the ball is avoided


class InterceptBall(PrimitiveAction):
    """Gain possession of a rolling ball: the control selection of figure 16 (section 4.2),
    IPNG + point tracking + braking, facing the ball (or tracking only, the thesis' baseline;
    or mode "planned", or mode "optimal": planned with the receding-horizon approach, the
    chassis' rigid body read off the world's model of the robot, `chassis_of`).

    In modes "planned" and "optimal" the ball is avoided until capture is ready (figure 12, section 5.5:
    `BallAvoidance`, where the command would otherwise touch it within 0.8 s), so that the
    robot does not push it away with a premature touch while it gets round to the front of it.
    The thesis' modes run as in its experiment 7.4, without:
    with the ball avoided (centre kept d_i from it, the thesis' margin d_i - R_f) the Table 4
    run took longer with tracking only (7.6 s against 6.2 s) and IPNG no longer gained
    possession (it brushes the disc round the ball and pushes the ball on contact). Mode
    "planned" also predicts the ball's bounces off the field's walls and the static obstacles
    perceived (not in the thesis).

    The ball is perception's relative estimate (its offset from the robot, without the
    localisation's error) within RELATIVE_NEAR_M of the robot, the world-frame one beyond
    RELATIVE_FAR_M, blended linearly in between: near the ball a centimetre decides whether it
    meets the face or a flipper tip; farther out the world frame's prompter kicks count more.

    When perception loses the ball the last estimate is carried on with the ball model (4.1,
    with the field's walls) for `MEMORY_S`, and for as long as the ball it predicts lies beyond
    the camera's range (the robot could not see it there, so it goes to look); with none at all
    the robot stops and waits.
    Closing in on the ball and holding it (mode "planned"), the goal for the obstacle avoider
    is where the robot's centre meets the ball, so that an obstacle beyond the ball, which the
    robot will not reach, does not push it off the ball's axis.
    Succeeds when the interceptor has braked to rest.
    """

    name = "intercept_ball"
    goal_moves = True
    MEMORY_S = 3.0
    RELATIVE_NEAR_M = 0.8  # m, robot centre to ball: the relative estimate alone within this
    RELATIVE_FAR_M = 1.2  # m: the world-frame estimate alone beyond this

    def __init__(self, params: InterceptParams, robot: RobotConfig, ball: BallConfig,
                 field: FieldConfig | None = None, camera_range_m: float = math.inf) -> None:
        self.params = InterceptionParams.from_config(robot, ball, field)
        self.camera_range_m = camera_range_m
        # Obstacles the ball may bounce off: those perceived slower than the tracker's noise on
        # a static one (the dribbling avoider's threshold).
        self._static_m_s = AvoidanceParams.for_dribbling(robot).static_speed_m_s
        # Mode "planned" plans facing the ball's approach, not the ball: its body with the
        # flippers is kept BALL_MARGIN_M off the ball.
        self.ball_avoidance = BallAvoidance(
            AvoidanceParams.for_robot(robot, safety_margin_m=BALL_MARGIN_M),
            clearance_m=robot.body_radius_m + robot.ball_radius_m + BALL_MARGIN_M,
            holding_distance_m=self.params.holding_distance_m,
            reach_m=self.params.flipper_reach_m)
        limits = WheelLimits.from_robot(robot)
        self.interceptor = Interceptor(
            self.params, limits, mode=params.mode,
            avoid=self.ball_avoidance if params.mode in ("planned", "optimal") else None,
            approach=(RecedingApproach(limits, chassis_of(robot), self.params)
                      if params.mode == "optimal" else None))
        self._last_seen: tuple[float, BallState] | None = None
        self._contact: np.ndarray | None = None  # the robot's centre at contact, closing in

    def initialise(self, beliefs: Beliefs) -> None:
        self.interceptor.initialise()
        self._contact = None

    def goal_position(self) -> np.ndarray | None:
        return self._contact

    def _ball(self, beliefs: Beliefs) -> BallState | None:
        """The ball now: perceived, or predicted from the last estimate."""
        if beliefs.ball is not None:
            ball, relative = beliefs.ball, beliefs.ball.relative
            state = BallState(p=np.array(ball.position), v=np.array(ball.velocity),
                              a=np.array(ball.acceleration))
            if relative is not None:
                offset = np.array(relative.offset)
                share = float(np.clip(
                    (self.RELATIVE_FAR_M - float(np.hypot(*offset)))
                    / (self.RELATIVE_FAR_M - self.RELATIVE_NEAR_M), 0.0, 1.0))
                state = BallState(
                    p=state.p + share * (beliefs.position + offset - state.p),
                    v=state.v + share * (np.array(relative.velocity) - state.v),
                    a=state.a + share * (np.array(relative.acceleration) - state.a))
            self._last_seen = (beliefs.t, state)
            return state
        if self._last_seen is None:
            return None
        seen_at, seen = self._last_seen
        p, v = predict_ball(seen.p, seen.v, beliefs.t - seen_at, self.params.ball)
        out_of_sight = float(np.hypot(*(p - beliefs.position))) > self.camera_range_m
        if beliefs.t - seen_at > self.MEMORY_S and not out_of_sight:
            return None
        return BallState(p=p, v=v, a=ball_acceleration(v, self.params.ball))

    def step(self, beliefs: Beliefs, period_s: float) -> ChassisCommand:
        ball = self._ball(beliefs)
        self._contact = None
        if ball is None:
            return _stop(beliefs, "none", "no ball")
        discs = [(np.array(o.position), o.radius) for o in beliefs.obstacles
                 if float(np.hypot(*o.velocity)) < self._static_m_s]
        command = self.interceptor.step(
            RobotState(p=beliefs.position, theta=beliefs.theta, v=beliefs.velocity[:2],
                       omega=float(beliefs.velocity[2])), ball, period_s, discs)
        p_i, meeting = command.diagnostics.p_i, command.diagnostics.meeting
        self._contact = command.diagnostics.contact
        markers = {"interception point": (float(p_i[0]), float(p_i[1]))}
        if meeting is not None:
            markers["planned meeting"] = (float(meeting[0]), float(meeting[1]))
        return ChassisCommand("acceleration", np.array(command.value), "none",
                              primitive=command.mode.value, markers=markers)

    def status(self) -> Status:
        done = self.interceptor.mode is InterceptionMode.DONE
        return Status.SUCCESS if done else Status.RUNNING


ARRIVED_M = 0.10  # m: a dribbled ball at rest this close to its goal has arrived
AT_REST_M_S = 0.05  # m/s: a ball slower than this is at rest


class DribbleBall(PrimitiveAction):
    """Push the ball to a goal position without losing it: the object controller (4.24)-(4.28)
    and hybrid position/force control on the dribbling constraints (4.29)-(4.56), with the
    obstacle avoidance of section 5.5 on the ball's motion.

    The avoider (velocity form (5.3)-(5.4)) makes the object controller's velocity reference
    safe for the ball, with the dribbling radius and the ball's admissible motion
    (`avoider_for`); the object controller then follows it (`primitives.dribbling`,
    `steered_force`). With the thesis' avoider the robot also pushes only from where its own
    body keeps the margin (`clear_orbit`) and dodges what would break it (`_dodge`), neither
    in the thesis. Without a ball estimate it stops. Succeeds once the ball is at rest at
    the goal (within ARRIVED_M);
    fails while the avoider finds the goal unreachable (the ball is then brought to rest short
    of the obstacles, held).
    """

    name = "dribble_ball"
    GUARD_HORIZON_S = 0.5  # s: a moving obstacle this close in time makes the robot dodge it
    GUARD_TRAVEL_S = 1.0  # s: a static one within the robot's travel in this time
    GUARD_LOOKAHEAD_M = 0.1  # m: and at least this close along its motion (a slow robot)

    def __init__(self, goal: np.ndarray, robot: RobotConfig, ball: BallConfig,
                 avoidance: AvoidanceSpec) -> None:
        self.goal = np.asarray(goal, dtype=float)
        self._obstacles: tuple[ObstacleEstimate, ...] = ()
        self._heading = 0.0  # the robot's: the direction it pushes the ball in (rad, world)
        steered = avoidance.method != "none"
        self._guard = (AvoidanceParams.for_robot(
            robot, safety_margin_m=avoidance.safety_margin_m, slack_m=0.0,
            horizon_s=self.GUARD_HORIZON_S, lookahead_m=self.GUARD_LOOKAHEAD_M,
            static_speed_m_s=AvoidanceParams.for_dribbling(robot).static_speed_m_s)
            if avoidance.method == "thesis" else None)
        self._holding_m = robot.ball_holding_distance_m
        self.dribbler = Dribbler(robot, ball, steer=self._steer if steered else None,
                                 standing=self._standing if self._guard is not None else None)
        if steered:
            self._avoider, self._avoid_params = avoider_for(
                avoidance.method, robot, avoidance.safety_margin_m, dribbling=True,
                ball_limits=self.dribbler.limits)
        self._arrived = False
        self._unreachable = False

    def _steer(self, p_b: np.ndarray, v_b: np.ndarray, v_r: np.ndarray, T: float) -> np.ndarray:
        """(5.5): the velocity form on the ball's reference v_r, knowing its velocity v_b."""
        if not self._obstacles:
            self._unreachable = False
            return v_r
        result = self._avoider.avoid_velocity(p_b, v_r, self._obstacles, self._avoid_params,
                                              goal=self.goal, v_world=v_b,
                                              heading_rad=self._heading)
        self._unreachable = result.unreachable
        return np.asarray(result.command_world)

    def _standing(self, p_b: np.ndarray, theta_ref: float, theta_f: float) -> tuple[float, float]:
        """Push only from where the robot's body keeps the margin (`clear_orbit`)."""
        return avoidance.clear_orbit(p_b, theta_ref, theta_f, self._holding_m, self._obstacles,
                                     self._guard)

    def initialise(self, beliefs: Beliefs) -> None:
        self.dribbler.reset()

    def step(self, beliefs: Beliefs, period_s: float) -> ChassisCommand:
        if beliefs.ball is None:
            return _stop(beliefs, "none", "no ball")
        self._obstacles, self._heading = beliefs.obstacles, beliefs.theta
        command = self.dribbler.step(
            DribbleRobot(pose=beliefs.pose, velocity=beliefs.velocity),
            DribbleBallState(position=np.array(beliefs.ball.position),
                             velocity=np.array(beliefs.ball.velocity)),
            self.goal, period_s)
        # The dribbler lets go once the ball would roll to the goal: arrived once it has.
        ball_p, ball_v = np.array(beliefs.ball.position), np.array(beliefs.ball.velocity)
        self._arrived = (command.arrived and float(np.hypot(*ball_v)) < AT_REST_M_S
                         and float(np.hypot(*(ball_p - self.goal))) <= ARRIVED_M)
        value, dodging = np.asarray(command.acceleration), False
        if self._guard is not None and self._obstacles:
            value, dodging = self._dodge(beliefs, value, period_s)
        primitive = "dodging" if dodging else "pushing" if command.pushing else "orbiting"
        return ChassisCommand("acceleration", value, "none", primitive=primitive,
                              markers={"goal": (float(self.goal[0]), float(self.goal[1]))},
                              avoiding=command.steered or dodging)

    def _dodge(self, beliefs: Beliefs, a_robot: np.ndarray, T: float) -> tuple[np.ndarray, bool]:
        """The robot's own command through the torque form (5.20)-(5.21) for its own body and
        limits (not in the thesis): the dribbler's, unless the robot would break its margin
        within GUARD_HORIZON_S of a moving obstacle or its travel in GUARD_TRAVEL_S (at least
        GUARD_LOOKAHEAD_M) of a static one; the turning part is kept. The 5.5 avoider steers
        the ball, and the robot follows it within the ball's admissible motion, far below its
        own: an obstacle crossing at up to 2 m/s, or headed at the robot while it turns about
        the ball, cannot be got away from at that pace, and the robot, lagging its place behind
        the ball, can cut a corner."""
        theta, omega = beliefs.theta, float(beliefs.velocity[2])
        v_world = beliefs.velocity[:2]
        v_robot = B(theta).T @ v_world
        a_world = world_acceleration(a_robot[:2], theta, omega, v_robot)
        reach = max(self.GUARD_LOOKAHEAD_M,
                    float(np.hypot(*v_world)) * self.GUARD_TRAVEL_S)
        guard = dataclasses.replace(self._guard, lookahead_m=reach)
        result = avoidance.avoid_acceleration(beliefs.position, v_world, a_world,
                                              self._obstacles, guard, T)
        if not result.active:
            return a_robot, False
        linear = robot_acceleration(result.command_world, theta, omega, v_robot)
        return np.array([*linear, a_robot[2]]), True

    def status(self) -> Status:
        if self._arrived:
            return Status.SUCCESS
        return Status.FAILURE if self._unreachable else Status.RUNNING


class TrackObject(PrimitiveAction):
    """Follow a moving object at a distance, facing it: point tracking (3.16)/(3.20) of the
    point `distance_m` behind it along its velocity, and torque orientation control (3.43)
    towards its bearing (independent position and orientation references).

    The object is the perceived obstacle nearest to where it is expected (it starts at the
    task's hint). Behind a slow object (< 0.2 m/s) the point is on the robot's side of it.
    """

    name = "track_object"
    SLOW_M_S = 0.2
    GATE_M = 1.0  # largest jump of the object between two cycles still taken as the object

    def __init__(self, start_hint: np.ndarray, params: TrackParams) -> None:
        self.params = params
        self.tracking = TrackingParams(*params.lambda_rad_s)
        self.orientation = TorqueOrientationParams()
        self._expected = np.asarray(start_hint, dtype=float)
        self._orientation_state = TorqueOrientationState()
        self._discrete: DiscreteTrackingState | None = None
        self._lost = False

    def initialise(self, beliefs: Beliefs) -> None:
        self._orientation_state = TorqueOrientationState()
        self._discrete = None

    def _find(self, obstacles: tuple[ObstacleEstimate, ...]) -> ObstacleEstimate | None:
        if not obstacles:
            return None
        nearest = min(obstacles, key=lambda o: float(np.linalg.norm(np.array(o.position) - self._expected)))
        if np.linalg.norm(np.array(nearest.position) - self._expected) > self.GATE_M:
            return None
        return nearest

    def reference(self, beliefs: Beliefs, target: ObstacleEstimate) -> PointReference:
        """The point to track: `distance_m` behind the object, moving with it."""
        p_o, v_o = np.array(target.position), np.array(target.velocity)
        speed = float(np.linalg.norm(v_o))
        if speed >= self.SLOW_M_S:
            back = -v_o / speed
        else:
            away = beliefs.position - p_o
            back = away / max(float(np.linalg.norm(away)), 1e-9)
        return PointReference(p_o + self.params.distance_m * back, v_o, np.zeros(2))

    def step(self, beliefs: Beliefs, period_s: float) -> ChassisCommand:
        target = self._find(beliefs.obstacles)
        self._lost = target is None
        p, theta, omega = beliefs.position, beliefs.theta, float(beliefs.velocity[2])
        v_robot = B(theta).T @ beliefs.velocity[:2]
        if target is None:  # not in sight: stop translating and turning
            return _stop(beliefs, self.params.priority, "lost")
        self._expected = np.array(target.position) + np.array(target.velocity) * period_s
        ref = self.reference(beliefs, target)
        if self.params.law == "continuous":
            a = continuous_tracking(p, v_robot, theta, omega, ref, self.tracking)
        else:
            state = DiscreteTrackingState(
                v_prev=v_robot, p_e_prev=None if self._discrete is None else self._discrete.p_e_prev)
            a, self._discrete = discrete_tracking(state, p, theta, omega, ref, period_s, self.tracking)
        relative_velocity = np.array(target.velocity) - beliefs.velocity[:2]
        bearing = face_point(p, np.array(target.position), relative_velocity)
        alpha, self._orientation_state = orientation_torque(
            self._orientation_state, theta, bearing, period_s, self.orientation)
        return ChassisCommand("acceleration", np.array([a[0], a[1], alpha]), self.params.priority,
                              primitive=f"tracking_{self.params.law}+orientation_torque")

    def status(self) -> Status:
        return Status.FAILURE if self._lost else Status.RUNNING
