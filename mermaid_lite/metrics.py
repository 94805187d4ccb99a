"""Run metrics from simulated-time data only, so lockstep runs compare byte for byte.

`RunMetrics` collects ground truth and commands as the recorder receives them and
`result()` returns the dictionary written to metrics.json. Figures:

- settling time (Table 2): the time after which an error component stays within `band`
  times its initial magnitude; overshoot: how far, as a fraction of the initial error, the
  component crossed to the other side of the goal;
- the largest wheel speed and acceleration the world actually applied, the collisions it
  counted, and the control period navigation measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mermaid_lite.messages import Command, RunInfo, Truth
from primitives.dribbling import between_flippers
from primitives.kinematics import wrap_angle

AXES = ("x", "y", "theta")
DIGITS = 6
SETTLE_FLOOR = 0.05  # m or rad: about what self-localisation resolves (sigma 4 cm fixes)
PREMATURE_CHANNEL_MARGIN_M = 0.05  # a touch with the ball this close to R_f in the channel is the capture


def settling_time(
    t: np.ndarray, error: np.ndarray, band: float, floor: float = SETTLE_FLOOR
) -> float | None:
    """First time after which |error| stays within band * |error[0]| (at least `floor`).

    None if it is still outside at the last sample. The floor keeps a component that starts
    on target (zero initial error) from never settling because of noise.
    """
    limit = max(band * abs(error[0]), floor)
    outside = np.flatnonzero(np.abs(error) > limit)
    if outside.size == 0:
        return float(t[0])
    last = outside[-1]
    return None if last == len(t) - 1 else float(t[last + 1])


def overshoot(error: np.ndarray) -> float:
    """Largest excursion past zero, as a fraction of the initial error (0 if none)."""
    if error[0] == 0.0:
        return 0.0
    crossed = -error * math.copysign(1.0, error[0])
    return max(0.0, float(crossed.max()) / abs(error[0]))


def heading_error(error: np.ndarray) -> np.ndarray:
    """Heading error, continuous in time, towards the turn of the goal the robot ends at.

    Starting half a turn away, either way round is a correct answer (the estimate's noise
    decides); the error is measured against the goal angle + 2 pi k the robot converges to.
    """
    unwrapped = np.unwrap(error)
    return unwrapped - (unwrapped[-1] - wrap_angle(float(unwrapped[-1])))


def _round(value: Any) -> Any:
    if isinstance(value, float):
        return round(value, DIGITS)
    if isinstance(value, dict):
        return {k: _round(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_round(v) for v in value]
    return value


@dataclass
class RunMetrics:
    info: RunInfo
    times: list[float] = field(default_factory=list)
    poses: list[tuple[float, float, float]] = field(default_factory=list)
    velocities: list[tuple[float, float, float]] = field(default_factory=list)  # world vx, vy, w
    targets: list[tuple[float, float, float, float]] = field(default_factory=list)  # p, v
    balls: list[tuple[float, float, float, float]] = field(default_factory=list)  # p, v
    ball_contacts: list[bool] = field(default_factory=list)  # the task robot touched it
    primitives: list[tuple[float, str]] = field(default_factory=list)  # (t, primitive in use)
    robot_clearance: float = math.inf  # smallest robot surface to obstacle surface gap (m)
    ball_clearance: float = math.inf  # the same for the ball
    periods: list[float] = field(default_factory=list)
    wheel_speed_max: float = 0.0
    wheel_accel_max: float = 0.0
    collisions: int = 0

    @property
    def task_robot(self) -> tuple[str, int]:
        entry = self.info.robots[0]
        return entry.team, entry.id

    def truth(self, message: Truth) -> None:
        team, rid = self.task_robot
        for robot in message.robots:
            self.wheel_speed_max = max(self.wheel_speed_max, *map(abs, robot.wheel_speeds_rad_s))
            self.wheel_accel_max = max(self.wheel_accel_max, *map(abs, robot.wheel_accels_rad_s2))
            if (robot.team, robot.id) == (team, rid):
                self.times.append(message.t)
                self.poses.append(robot.pose)
                self.velocities.append(robot.velocity)
                self.ball_contacts.append(robot.ball_contact)
        if message.ball is not None:
            self.balls.append((*message.ball.position, *message.ball.velocity))
        self._clearances(message)
        target = next((o for o in message.obstacles if o.name == "target"), None)
        if target is not None:
            self.targets.append((*target.position, *target.velocity))
        self.collisions = message.collisions

    def _clearances(self, message: Truth) -> None:
        if not message.obstacles:
            return
        team, rid = self.task_robot
        centres = np.array([o.position for o in message.obstacles])
        radii = np.array([o.radius for o in message.obstacles])
        robot = next((r for r in message.robots if (r.team, r.id) == (team, rid)), None)
        if robot is not None:
            gaps = np.linalg.norm(centres - robot.pose[:2], axis=1) - radii
            self.robot_clearance = min(self.robot_clearance,
                                       float(gaps.min()) - self.info.robot.body_radius_m)
        if message.ball is not None:
            gaps = np.linalg.norm(centres - message.ball.position, axis=1) - radii
            self.ball_clearance = min(self.ball_clearance,
                                      float(gaps.min()) - message.ball.radius)

    def trajectory_csv(self) -> str:
        """The task robot's ground truth per tick (velocity in the robot frame, as Figure 31)."""
        header = "t_s,x_m,y_m,theta_rad,vx_robot_m_s,vy_robot_m_s,omega_rad_s"
        if self.targets:
            header += ",target_x_m,target_y_m,target_vx_m_s,target_vy_m_s"
        if self.balls:
            header += ",ball_x_m,ball_y_m,ball_vx_m_s,ball_vy_m_s"
        rows = [header]
        for i, (t, (x, y, theta), (vx, vy, omega)) in enumerate(
                zip(self.times, self.poses, self.velocities)):
            c, s = math.cos(theta), math.sin(theta)
            values = [t, x, y, theta, c * vx + s * vy, -s * vx + c * vy, omega]
            if self.targets:
                values += list(self.targets[i])
            if self.balls:
                values += list(self.balls[i])
            rows.append(",".join(f"{v:.6g}" for v in values))
        return "\n".join(rows) + "\n"

    def command(self, team: str, robot_id: int, message: Command) -> None:
        if (team, robot_id) == self.task_robot:
            self.periods.append(message.period_s)
            self.primitives.append((message.t, message.primitive))

    def result(self, invalid_by_node: dict[str, dict[str, int]]) -> dict[str, Any]:
        periods_ms = 1e3 * np.array(self.periods) if self.periods else np.zeros(1)
        out: dict[str, Any] = {
            "scenario": self.info.scenario,
            "task": self.info.task,
            "seed": self.info.seed,
            "clock": self.info.clock,
            "success": False,
            "time_s": None,
            "control_period_ms": {"mean": float(periods_ms.mean()), "std": float(periods_ms.std())},
            "wheel_speed_max_rad_s": self.wheel_speed_max,
            "wheel_accel_max_rad_s2": self.wheel_accel_max,
            "collisions": self.collisions,
            "invalid_messages": sum(sum(c.values()) for c in invalid_by_node.values()),
            "invalid_messages_by_node": {k: v for k, v in sorted(invalid_by_node.items()) if v},
        }
        if math.isfinite(self.robot_clearance):
            dribbling = self.info.task == "dribble"
            out["min_clearance_m"] = min(self.robot_clearance,
                                         self.ball_clearance if dribbling else math.inf)
            out["safety_margin_m"] = self.info.robots[0].avoidance.safety_margin_m
        if self.info.task == "stabilize":
            out |= self._stabilize()
        elif self.info.task == "track":
            out |= self._track()
        elif self.info.task == "intercept":
            out |= self._intercept()
        elif self.info.task == "dribble":
            out |= self._dribble()
        elif self.info.task == "avoid":
            out |= self._avoid()
        return _round(out)

    def _stabilize(self) -> dict[str, Any]:
        entry = self.info.robots[0]
        if not self.times or entry.goal is None or entry.goal.pose is None:
            return {}
        t = np.array(self.times)
        error = np.array(self.poses) - np.array(entry.goal.pose)
        error[:, 2] = heading_error(error[:, 2])
        band = entry.stabilize.settle_band
        settling = {axis: settling_time(t, error[:, i], band) for i, axis in enumerate(AXES)}
        achieved = all(value is not None for value in settling.values())
        return {
            "success": achieved,
            "time_s": max(settling.values()) if achieved else None,  # type: ignore[type-var]
            "settling_time_s": settling,
            "overshoot": {axis: overshoot(error[:, i]) for i, axis in enumerate(AXES)},
            "final_error": {axis: float(error[-1, i]) for i, axis in enumerate(AXES)},
        }

    def _track(self) -> dict[str, Any]:
        """Tracking error to the true reference point and relative angle, after convergence."""
        params = self.info.robots[0].track
        if not self.times or len(self.targets) != len(self.times):
            return {}
        t = np.array(self.times)
        pose, target = np.array(self.poses), np.array(self.targets)
        reference = tracking_reference(pose[:, :2], target[:, :2], target[:, 2:], params.distance_m)
        error = np.linalg.norm(pose[:, :2] - reference, axis=1)
        to_target = target[:, :2] - pose[:, :2]
        relative_angle = np.array([wrap_angle(a) for a in
                                   np.arctan2(to_target[:, 1], to_target[:, 0]) - pose[:, 2]])
        distance_error = np.linalg.norm(to_target, axis=1) - params.distance_m
        outside = np.flatnonzero(error > params.converge_band_m)
        start = 0 if outside.size == 0 else outside[-1] + 1
        if start >= len(t):
            return {"success": False, "time_s": None, "converged_s": None}
        after = slice(start, None)
        return {
            "success": True,
            "time_s": float(t[start]),
            "converged_s": float(t[start]),
            "tracking_error_m": _stats(error[after]),
            "relative_angle_rad": _stats(np.abs(relative_angle[after])),
            "distance_error_m": _stats(np.abs(distance_error[after])),
        }


    def _between_flippers(self, margin_m: float) -> np.ndarray:
        """Per tick: the ball centre within R_f + margin of the robot centre, inside the flippers."""
        return between_flippers(np.array(self.poses), np.array(self.balls)[:, :2],
                                self.info.robot, margin_m)

    def _intercept(self) -> dict[str, Any]:
        """Possession (ball held between the flippers, moving with the robot) and its timing."""
        params = self.info.robots[0].intercept
        if not self.times or len(self.balls) != len(self.times):
            return {}
        t = np.array(self.times)
        velocity, ball = np.array(self.velocities), np.array(self.balls)
        held = (self._between_flippers(params.possession_margin_m)
                & (np.linalg.norm(ball[:, 2:] - velocity[:, :2], axis=1) < params.relative_speed_m_s))
        start = first_held(t, held, params.hold_s)
        at_rest = (held & (np.linalg.norm(velocity[:, :2], axis=1) < params.rest_speed_m_s)
                   & (np.linalg.norm(ball[:, 2:], axis=1) < params.rest_speed_m_s))
        stopped = None if start is None else first_held(t, at_rest & (t >= start), 0.0)
        touches = premature_touches(t, np.array(self.ball_contacts),
                                    self._between_flippers(PREMATURE_CHANNEL_MARGIN_M), start)
        return {
            "success": start is not None,
            "time_s": start,
            "stopped_s": stopped,
            "mode_switches": self._mode_switches(),
            "premature_touches": touches,
        }

    def _dribble(self) -> dict[str, Any]:
        """The ball brought within the band of the goal while held, and whether it got away."""
        entry = self.info.robots[0]
        params = entry.dribble
        if not self.times or len(self.balls) != len(self.times) or entry.goal is None:
            return {}
        t = np.array(self.times)
        pose, ball = np.array(self.poses), np.array(self.balls)
        held = self._between_flippers(params.possession_margin_m)
        arrived = held & (np.linalg.norm(ball[:, :2] - np.array(entry.goal.xy), axis=1)
                          <= params.arrive_band_m)
        done = np.flatnonzero(arrived)
        time_s = float(t[done[0]]) if done.size else None
        return {
            "success": time_s is not None,
            "time_s": time_s,
            "ball_lost": longest_run(t, ~held) > params.lost_after_s,
            "ball_out_of_possession_s": longest_run(t, ~held),
            "path_length_m": path_length(pose[:, :2]),
            "ball_path_length_m": path_length(ball[:, :2]),
            "mode_switches": self._mode_switches(),
        }

    def _mode_switches(self) -> list[dict[str, Any]]:
        """Each change of the navigation primitive in use: {t, from, to}."""
        return [{"t": b_t, "from": a, "to": b}
                for (_, a), (b_t, b) in zip(self.primitives, self.primitives[1:]) if a != b]

    def _avoid(self) -> dict[str, Any]:
        """Arrival within the band of the goal position, and the path it took."""
        entry = self.info.robots[0]
        if not self.times or entry.goal is None:
            return {}
        t, pose = np.array(self.times), np.array(self.poses)
        inside = np.flatnonzero(np.linalg.norm(pose[:, :2] - np.array(entry.goal.xy), axis=1)
                                <= entry.avoidance.arrive_band_m)
        time_s = float(t[inside[0]]) if inside.size else None
        end = inside[0] + 1 if inside.size else len(t)
        return {"success": time_s is not None, "time_s": time_s,
                "path_length_m": path_length(pose[:end, :2]),
                "straight_line_m": float(np.linalg.norm(pose[0, :2] - np.array(entry.goal.xy)))}


def longest_run(t: np.ndarray, condition: np.ndarray) -> float:
    """Longest time over which `condition` holds without a break (s)."""
    longest, start = 0.0, None
    for time, ok in zip(t, condition):
        if ok and start is None:
            start = time
        elif not ok:
            start = None
        if start is not None:
            longest = max(longest, float(time - start))
    return longest


def path_length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def premature_touches(t: np.ndarray, contact: np.ndarray, in_channel: np.ndarray,
                      possession_s: float | None) -> int:
    """Contact onsets before possession with the ball outside the flipper channel: the ball
    knocked by the chassis or a flipper. The capture itself, a touch in the channel, is not one
    (whatever the mode, and however often the ball bounces on the face while it comes in)."""
    onset = np.flatnonzero(contact[1:] & ~contact[:-1]) + 1
    outside = onset[~in_channel[onset]]
    return int(np.count_nonzero(t[outside] < (math.inf if possession_s is None else possession_s)))


def first_held(t: np.ndarray, condition: np.ndarray, hold_s: float) -> float | None:
    """Start of the first interval over which `condition` holds for at least `hold_s`."""
    start = None
    for time, ok in zip(t, condition):
        if not ok:
            start = None
        elif start is None:
            start = float(time)
        if start is not None and time - start >= hold_s - 1e-9:
            return start
    return None


def tracking_reference(p: np.ndarray, p_o: np.ndarray, v_o: np.ndarray, distance: float,
                       slow: float = 0.2) -> np.ndarray:
    """The point `distance` behind each object position along its velocity (on the robot's side
    when it is slow): the track task's reference, as TrackObject defines it."""
    speed = np.linalg.norm(v_o, axis=1, keepdims=True)
    away = p - p_o
    back = np.where(speed >= slow, -v_o / np.maximum(speed, 1e-9),
                    away / np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-9))
    return p_o + distance * back


def _stats(values: np.ndarray) -> dict[str, float]:
    return {"mean": float(values.mean()), "rms": float(np.sqrt((values ** 2).mean())),
            "max": float(values.max())}
