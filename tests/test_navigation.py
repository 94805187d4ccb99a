"""The behaviour / primitive-action runtime, driven with scripted beliefs and single ticks."""

import msgspec
import numpy as np
import pytest

from mermaid_lite.config import BallConfig, FieldConfig, RobotConfig
from mermaid_lite.messages import BallEstimate, BallRelative, ObstacleEstimate, RosterEntry
from mermaid_lite.navigation.actions import (GOAL_MARGIN_FLOOR_M, AvoidObstacles, DribbleBall,
                                             GoToPosture, Hold, InterceptBall, Status,
                                             TrackObject, obstacles_for_goal)
from mermaid_lite.navigation.behaviours import (Behaviour, DribbleAndRecover, SingleAction,
                                                behaviour_for)
from mermaid_lite.navigation.beliefs import Beliefs
from mermaid_lite.navigation.runtime import Runtime
from mermaid_lite.scenario import (AvoidanceSpec, DribbleTaskParams, Goal, InterceptParams,
                                   StabilizeParams, TrackParams)
from plant import drive
from primitives.avoidance import AvoidanceParams
from primitives.kinematics import discrete_position_step, wrap_angle


def beliefs(t, pose):
    return Beliefs(t=t, pose=np.array(pose, dtype=float), velocity=np.zeros(3))


class Recording(Hold):
    def __init__(self, name, log):
        self.name, self.log = name, log

    def initialise(self, b):
        self.log.append(("initialise", self.name))

    def terminate(self):
        self.log.append(("terminate", self.name))


class Switcher(Behaviour):
    """Picks action `a` before t = 1 s and `b` after."""

    name = "switcher"

    def __init__(self, log):
        self.a, self.b = Recording("a", log), Recording("b", log)

    def update(self, b):
        return self.a if b.t < 1.0 else self.b


def test_exactly_one_action_in_charge_and_switches_are_clean():
    log = []
    runtime = Runtime(Switcher(log), 0.04)
    for t in (0.0, 0.5, 1.0, 1.5):
        runtime.step(beliefs(t, (0, 0, 0)), t)
    assert log == [("initialise", "a"), ("terminate", "a"), ("initialise", "b")]
    assert runtime.active is runtime.behaviour.b


def test_the_measured_period_is_handed_to_the_action():
    seen = []

    class Probe(Hold):
        def step(self, b, period_s):
            seen.append(period_s)
            return super().step(b, period_s)

    class Always(Behaviour):
        name = "always"

        def update(self, b):
            return probe

    probe = Probe()
    runtime = Runtime(Always(), nominal_period_s=0.04)
    for now in (10.0, 10.05, 10.08, 10.08, 10.2):
        runtime.step(beliefs(now, (0, 0, 0)), now)
    assert seen == pytest.approx([0.04, 0.05, 0.03, 0.04, 0.12])  # first and zero: nominal


@pytest.mark.parametrize("law", ["discrete", "continuous"])
@pytest.mark.parametrize("start", [(-2.0, 1.5, 3.14159), (1.0, -1.0, -2.0), (0.3, 0.2, 0.0)])
def test_go_to_posture_reaches_and_holds_the_goal_on_the_kinematic_model(law, start):
    action = GoToPosture(Goal(pose=(0.0, 0.0, 0.0)), StabilizeParams(law=law), RobotConfig())
    runtime = Runtime(SingleAction("stabilize", action), 0.04)
    pose, t, period = np.array(start), 0.0, 0.04
    for _ in range(400):
        decision = runtime.step(beliefs(t, pose), t)
        vx, vy, omega = decision.command.value
        assert decision.command.kind == "velocity"
        pose = np.array([*discrete_position_step(pose[:2], pose[2], np.array([vx, vy]), omega,
                                                  period), pose[2] + omega * period])
        t += period
    assert np.linalg.norm(pose[:2]) < 1e-3 and abs(pose[2]) < 1e-3
    assert decision.status is Status.SUCCESS


def test_roster_entries_pick_their_behaviour():
    robot, b = RobotConfig(), beliefs(0, (0, 0, 0))
    idle = behaviour_for(None, robot, BallConfig())
    assert idle.name == "idle" and isinstance(idle.update(b), Hold)
    stabilize = behaviour_for(RosterEntry(team="blue", id=1, task="stabilize",
                                          goal=Goal(pose=(0, 0, 0))), robot,
                              BallConfig())
    assert stabilize.name == "stabilize" and isinstance(stabilize.update(b), AvoidObstacles)
    assert isinstance(stabilize.update(b).inner, GoToPosture)
    track = behaviour_for(RosterEntry(team="blue", id=1, task="track", target_start=(1, -1)), robot,
                          BallConfig())
    assert track.name == "track" and isinstance(track.update(b).inner, TrackObject)
    assert behaviour_for(RosterEntry(team="blue", id=2, task="idle"), robot, BallConfig()).name == "idle"


def _ball_at(t, position):
    ball = BallEstimate(position=position, velocity=(0.0, 0.0), acceleration=(0.0, 0.0),
                        sigma=0.01, age_s=0.0)
    return Beliefs(t=t, pose=np.zeros(3), velocity=np.zeros(3), ball=ball)


class Scripted(Hold):
    """An action whose status the test sets."""

    def __init__(self, name):
        self.name, self.outcome = name, Status.RUNNING

    def status(self):
        return self.outcome


def test_a_ball_out_of_reach_for_longer_than_the_task_allows_is_intercepted_then_dribbled_on():
    dribble, recover = Scripted("dribble"), Scripted("recover")
    task = DribbleTaskParams()  # out of reach for 0.5 s: beyond R_f + 0.2 m or off the flippers
    behaviour = DribbleAndRecover(dribble, recover, RobotConfig(), task)
    runtime = Runtime(behaviour, 0.04)
    held, away = (0.30, 0.0), (0.30, 0.25)  # at the face; beside it, off the flippers' angle
    ahead = (0.48, 0.0)  # out of possession, but in front: the dribble's own recovery (4.51)
    assert runtime.step(_ball_at(0.0, held), 0.0).action == "dribble"
    for t in (0.2, 0.6, 0.9):
        assert runtime.step(_ball_at(t, ahead), t).action == "dribble"
    for t in (1.0, 1.3):  # a slip shorter than lost_after_s, twice: the dribble's own to fix
        assert runtime.step(_ball_at(t, away), t).action == "dribble"
    assert runtime.step(_ball_at(1.4, held), 1.4).action == "dribble"
    for t in (2.0, 2.3, 2.5):
        assert runtime.step(_ball_at(t, away), t).action == "dribble"
    assert runtime.step(_ball_at(2.56, away), 2.56).action == "recover"
    recover.outcome = Status.SUCCESS  # stopped with the ball: not yet the task's success
    assert runtime.step(_ball_at(3.0, held), 3.0).status is Status.RUNNING
    dribble.outcome = Status.SUCCESS
    decision = runtime.step(_ball_at(3.04, held), 3.04)
    assert (decision.action, decision.status) == ("dribble", Status.SUCCESS)
    recover.outcome = Status.RUNNING
    far_ahead = (0.52, 0.0)  # straight ahead, but beyond the reach
    for t in (4.0, 4.3, 4.5):
        assert runtime.step(_ball_at(t, far_ahead), t).action == "dribble"
    assert runtime.step(_ball_at(4.56, far_ahead), 4.56).action == "recover"


def test_a_dribble_entry_recovers_the_ball_by_interception_unless_told_not_to():
    robot, entry = RobotConfig(), RosterEntry(team="blue", id=1, task="dribble",
                                              goal=Goal(position=(0, 0)))
    behaviour = behaviour_for(entry, robot, BallConfig())
    assert isinstance(behaviour, DribbleAndRecover)
    assert isinstance(behaviour.dribble, DribbleBall)  # it steers the ball round obstacles itself
    assert isinstance(behaviour.recover, AvoidObstacles)
    assert isinstance(behaviour.recover.inner, InterceptBall)
    thesis = behaviour_for(msgspec.structs.replace(entry, dribble=DribbleTaskParams(recover=False)),
                           robot, BallConfig())
    assert isinstance(thesis, SingleAction) and isinstance(thesis.action, DribbleBall)


def _object(t):
    """Table 3's object: from (1, -1) at (1, 1) m/s, accelerating at (-0.025, -0.025) m/s^2."""
    p = np.array([1.0, -1.0]) + np.array([1.0, 1.0]) * t - 0.0125 * t * t
    v = np.array([1.0, 1.0]) - 0.025 * t
    return (ObstacleEstimate(position=tuple(p), velocity=tuple(v), radius=0.25),)


def _tracking_error(law, pose_noise_m):
    action = TrackObject(np.array([1.0, -1.0]), TrackParams(law=law))
    times, poses = drive(action, (0.0, 3.0, 0.0), 9.0, obstacles=_object, pose_noise_m=pose_noise_m)
    o = _object(times[-1])[0]
    behind = np.array(o.position) - np.array(o.velocity) / np.linalg.norm(o.velocity)
    to_object = np.array(o.position) - poses[-1, :2]
    facing = wrap_angle(np.arctan2(to_object[1], to_object[0]) - poses[-1, 2])
    return float(np.linalg.norm(poses[-1, :2] - behind)), abs(facing)


@pytest.mark.parametrize("law", ["continuous", "discrete"])
def test_track_object_follows_table_3_facing_the_object(law):
    error, facing = _tracking_error(law, 0.0)
    assert error < 0.06 and facing < 0.03  # a / lambda^2 = 3.5 cm: no acceleration feed-forward


def test_the_discrete_tracking_law_is_the_one_pose_noise_breaks():
    """Section 7.3: (3.20) is dead-beat on the measured position; (3.16) is not."""
    continuous, _ = _tracking_error("continuous", 0.005)
    discrete, _ = _tracking_error("discrete", 0.005)
    assert continuous < 0.06 < 0.2 < discrete


@pytest.mark.parametrize("speed, obstacle_x, dodges", [
    (1.0, 1.2, True),   # its margin breaks 0.88 m ahead: within 1 s of travel
    (0.2, 1.2, False),
    (0.2, 0.72, False),  # 0.40 m ahead, but 2 s away at this pace
    (1.0, 0.72, True),
])
def test_dribbling_dodges_a_static_obstacle_within_a_second_of_its_travel(speed, obstacle_x,
                                                                          dodges):
    """Pushing the ball along +x past a static obstacle whose disc, grown by the robot's body
    and the margin, the robot's centre would enter (0.45 m off its line, 0.55 m grown)."""
    action = DribbleBall(np.array([5.0, 0.0]), RobotConfig(), BallConfig(), AvoidanceSpec())
    ball = BallEstimate(position=(0.30, 0.0), velocity=(speed, 0.0), acceleration=(0.0, 0.0),
                        sigma=0.01, age_s=0.0)
    beliefs = Beliefs(t=0.0, pose=np.zeros(3), velocity=np.array([speed, 0.0, 0.0]), ball=ball,
                      obstacles=(ObstacleEstimate(position=(obstacle_x, 0.45),
                                                  velocity=(0.0, 0.0), radius=0.2),))
    action.initialise(beliefs)
    assert (action.step(beliefs, 0.04).primitive == "dodging") == dodges


@pytest.mark.parametrize("camera_range_m, looks_on", [(5.0, True), (50.0, False)])
def test_a_lost_ball_is_followed_while_it_would_be_out_of_sight(camera_range_m, looks_on):
    """Seen once, rolling away at 2.5 m/s; 4 s later (past MEMORY_S) it is predicted about 9 m
    away: beyond a 5 m camera the robot still goes for it, within a 50 m one it is lost."""
    action = InterceptBall(InterceptParams(mode="planned"), RobotConfig(), BallConfig(),
                           FieldConfig(), camera_range_m)
    ball = BallEstimate(position=(1.0, 0.0), velocity=(2.5, 0.0), acceleration=(0.0, 0.0),
                        sigma=0.01, age_s=0.0)
    seen = Beliefs(t=0.0, pose=np.zeros(3), velocity=np.zeros(3), ball=ball)
    action.initialise(seen)
    action.step(seen, 0.04)
    later = Beliefs(t=4.0, pose=np.zeros(3), velocity=np.zeros(3))
    assert InterceptBall.MEMORY_S < later.t
    assert (action.step(later, 0.04).primitive != "no ball") == looks_on


def test_a_moving_goal_next_to_an_obstacle_shrinks_that_obstacle_to_what_the_goal_leaves() -> None:
    """A ball at rest against an obstacle: the robot's centre meets it where its body disc
    clears the obstacle by 6.5 cm, inside the 10 cm margin: that obstacle shrinks by the
    difference (never leaving less than the floor), so the grown disc just reaches the goal;
    an obstacle clear of the goal by more than the margin keeps its size."""
    robot = RobotConfig()
    params = AvoidanceParams.for_robot(robot, safety_margin_m=0.1)
    near = ObstacleEstimate(position=(0.96, 0.0), velocity=(0.0, 0.0), radius=0.25)
    far = ObstacleEstimate(position=(-2.0, 1.0), velocity=(0.3, 0.0), radius=0.25)
    clear = 0.96 - 0.3 - 0.25 - robot.body_radius_m
    assert 0.0 < clear < 0.1
    (p_near, v_near, r_near), (p_far, v_far, r_far) = obstacles_for_goal(
        [near, far], np.array([0.3, 0.0]), params)
    assert r_near == pytest.approx(0.25 - (0.1 - clear))
    assert r_near + robot.body_radius_m + 0.1 == pytest.approx(0.96 - 0.3)  # reaches the goal
    assert (p_far, v_far, r_far) == ((-2.0, 1.0), (0.3, 0.0), 0.25)
    (_, _, r_inside), = obstacles_for_goal([near], np.array([0.5, 0.0]), params)
    assert r_inside == pytest.approx(0.25 - (0.1 - GOAL_MARGIN_FLOOR_M))


def test_closing_in_the_avoider_ignores_an_obstacle_beyond_the_ball() -> None:
    """A ball at rest 0.6 m ahead, an obstacle just beyond it: closing in, the goal handed to
    the avoider is where the robot's centre meets the ball (R_f short of it), which the
    obstacle's disc, grown by the robot's body and the margin, does not reach: the
    interceptor's command passes unchanged. Without that goal the avoider steers away."""
    robot = RobotConfig()
    ball = BallEstimate(position=(0.6, 0.0), velocity=(0.0, 0.0), acceleration=(0.0, 0.0),
                        sigma=0.01, age_s=0.0)
    seen = Beliefs(t=0.0, pose=np.zeros(3), velocity=np.zeros(3), ball=ball,
                   obstacles=(ObstacleEstimate(position=(1.0, 0.0), velocity=(0.0, 0.0),
                                               radius=0.2),))
    avoiding = {}
    for with_goal in (True, False):
        inner = InterceptBall(InterceptParams(mode="planned"), robot, BallConfig(), FieldConfig())
        action = AvoidObstacles(inner, robot, "thesis", 0.1)
        action.initialise(seen)
        if not with_goal:
            inner.goal_position = lambda: None
        command = action.step(seen, 0.04)
        assert command.primitive == "closing"
        avoiding[with_goal] = command.avoiding
        if with_goal:
            np.testing.assert_allclose(inner.goal_position(),
                                       [0.6 - robot.ball_holding_distance_m, 0.0], atol=1e-9)
            assert action.status() is Status.RUNNING
    assert avoiding == {True: False, False: True}


def test_intercepting_the_ball_is_placed_by_its_offset_from_the_robot() -> None:
    """Near the robot the ball is where the robot sees it: its own estimated position plus the
    relative estimate's offset (the world-frame position, 5 cm off, carries the localisation's
    error), and the interception point moves with it; beyond RELATIVE_FAR_M the world-frame
    estimate is kept."""
    def point(distance: float, relative: bool) -> float:
        action = InterceptBall(InterceptParams(mode="planned"), RobotConfig(), BallConfig(),
                               FieldConfig())
        offset = BallRelative(offset=(distance, 0.0), velocity=(0.0, 0.0),
                              acceleration=(0.0, 0.0), sigma=0.003)
        ball = BallEstimate(position=(0.55 + distance, 0.0), velocity=(0.0, 0.0),
                            acceleration=(0.0, 0.0), sigma=0.01, age_s=0.0,
                            relative=offset if relative else None)
        beliefs = Beliefs(t=0.0, pose=np.array([0.5, 0.0, 0.0]), velocity=np.zeros(3),
                          ball=ball)
        action.initialise(beliefs)
        return action.step(beliefs, 0.04).markers["interception point"][0]

    assert point(0.6, False) - point(0.6, True) == pytest.approx(0.05, abs=1e-9)
    assert InterceptBall.RELATIVE_FAR_M < 1.5
    assert point(1.5, False) == point(1.5, True)
