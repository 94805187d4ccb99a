"""rerun views of a run: a sink fed from published state, and its default blueprint.

Entity layout (timeline `sim_time`, seconds):
- `field/...`: lines and goals (static);
- `world/robots/<team>_<id>` footprint and heading, `world/ball`, `world/obstacles`: ground truth;
- `world/trails/<name>`: one new segment per 50 ms (shown with an unbounded time range);
- `estimate/<team>_<id>/...`: what the robot believes (localisation pose, perceived ball);
- `estimate/<team>_<id>/markers`: points navigation names (goal, interception point, ...);
- `plots/<team>_<id>/...`: wheel speeds (applied and set-point), commands, control period, and
  the primitive (mode) in use as a state timeline.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from mermaid_lite.config import FieldConfig
from mermaid_lite.messages import Command, Percept, Pose, RunInfo, Truth, Wheels

TIMELINE = "sim_time"
COMMAND_SERIES = {"velocity": ["vx (m/s)", "vy (m/s)", "omega (rad/s)"],
                  "acceleration": ["ax (m/s^2)", "ay (m/s^2)", "alpha (rad/s^2)"]}
TRAIL_PERIOD_S = 0.05  # one trail segment per 50 ms
ESTIMATE_PERIOD_S = 0.04  # robot beliefs at the navigation rate
TEAM_COLOURS = {"blue": (40, 110, 255), "yellow": (250, 210, 0)}
BALL_COLOUR = (255, 120, 0)
OBSTACLE_COLOUR = (30, 30, 30)
LINE_COLOUR = (255, 255, 255)
ESTIMATE_COLOUR = (220, 0, 220)
MARKER_COLOUR = (255, 60, 60)
FIELD_GREEN = (20, 110, 40)


def robot_name(team: str, robot_id: int) -> str:
    return f"{team}_{robot_id}"


def _circle(centre: tuple[float, float], radius: float, n: int = 48, start: float = 0.0,
            stop: float = 2 * math.pi) -> list[tuple[float, float]]:
    angles = np.linspace(start, stop, n)
    return [(centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a)) for a in angles]


def _rectangle(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]


def field_lines(field: FieldConfig) -> list[list[tuple[float, float]]]:
    """The field's markings as polylines (world frame, m)."""
    hx, hy = field.length_m / 2, field.width_m / 2
    lines = [_rectangle(-hx, -hy, hx, hy), [(0.0, -hy), (0.0, hy)],
             _circle((0.0, 0.0), field.centre_circle_radius_m)]
    for side in (-1.0, 1.0):
        for depth, width in ((field.penalty_area_length_m, field.penalty_area_width_m),
                             (field.goal_area_length_m, field.goal_area_width_m)):
            lines.append(_rectangle(side * hx, -width / 2, side * (hx - depth), width / 2))
        lines.append(_rectangle(side * hx, -field.goal_width_m / 2,
                                side * (hx + field.goal_depth_m), field.goal_width_m / 2))
    return lines


def footprint(pose: tuple[float, float, float], apothem: float) -> list[list[tuple[float, float]]]:
    """Closed hexagon of the chassis (a flat face at the robot's +x) and a heading line, world frame."""
    x, y, theta = pose
    radius = apothem / math.cos(math.pi / 6)
    corners = [theta + math.pi / 6 + k * math.pi / 3 for k in range(7)]
    hexagon = [(x + radius * math.cos(a), y + radius * math.sin(a)) for a in corners]
    heading = [(x, y), (x + 2 * apothem * math.cos(theta), y + 2 * apothem * math.sin(theta))]
    return [hexagon, heading]


def blueprint(info: RunInfo) -> rrb.Blueprint:
    """Default layout: the field on the left, time series of the task robot on the right."""
    everything = rrb.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                      end=rrb.TimeRangeBoundary.cursor_relative())
    names = [robot_name(r.team, r.id) for r in info.robots]
    trails = {f"world/trails/{name}": rrb.VisibleTimeRanges([everything])
              for name in [*names, "ball"]}
    hx = info.field.length_m / 2 + info.field.margin_m
    hy = info.field.width_m / 2 + info.field.margin_m
    field_view = rrb.Spatial2DView(
        name="Field", origin="/", contents=["field/**", "world/**", "estimate/**"],
        overrides=trails, background=FIELD_GREEN,
        visual_bounds=rrb.VisualBounds2D(x_range=[-hx, hx], y_range=[-hy, hy]),
    )
    plots = []
    for name in names:
        plots += [
            rrb.TimeSeriesView(name=f"{name} wheel speeds (rad/s)", origin=f"plots/{name}/wheels"),
            rrb.TimeSeriesView(name=f"{name} command", origin=f"plots/{name}/command"),
            rrb.TimeSeriesView(name=f"{name} control period (ms)", origin=f"plots/{name}/period"),
            rrb.StateTimelineView(name=f"{name} primitive in use", origin=f"plots/{name}/mode"),
        ]
    return rrb.Blueprint(rrb.Horizontal(field_view, rrb.Vertical(*plots), column_shares=[3, 2]),
                         collapse_panels=True)


class RerunSink:
    """Logs a run's published state to a rerun recording (file, and a live viewer if asked)."""

    def __init__(self, info: RunInfo, rrd_path: Path | None, viewer: rr.GrpcSink | None = None):
        self.info = info
        self.stream = rr.RecordingStream("mermaid-lite", recording_id=info.run_id)
        sinks = [rr.FileSink(str(rrd_path))] if rrd_path is not None else []
        if viewer is not None:
            sinks.append(viewer)
        self.stream.set_sinks(*sinks, default_blueprint=blueprint(info))
        self._last: dict[str, tuple[float, float]] = {}
        self._logged_at: dict[str, float] = {}
        self._modes: dict[str, str] = {}
        self._log_static()

    def _log_static(self) -> None:
        self.stream.log("field/lines", rr.LineStrips2D(field_lines(self.info.field),
                                                       colors=LINE_COLOUR, radii=0.03), static=True)
        wheels = [f"wheel {i + 1}" for i in range(self.info.robot.n_wheels)]
        for robot in self.info.robots:
            name = robot_name(robot.team, robot.id)
            for kind in ("applied", "setpoint"):
                self.stream.log(f"plots/{name}/wheels/{kind}", rr.SeriesLines(
                    names=[f"{w} {kind}" for w in wheels]), static=True)
            for kind, names in COMMAND_SERIES.items():
                self.stream.log(f"plots/{name}/command/{kind}", rr.SeriesLines(names=names),
                                static=True)

    def _due(self, path: str, t: float, period: float) -> bool:
        """Whether `path` was last logged at least `period` ago (decimation)."""
        if t < self._logged_at.get(path, -math.inf) + period - 1e-9:
            return False
        self._logged_at[path] = t
        return True

    def _at(self, t: float) -> None:
        self.stream.set_time(TIMELINE, duration=t)

    def _trail(self, name: str, t: float, point: tuple[float, float],
               colour: tuple[int, int, int]) -> None:
        if not self._due(f"world/trails/{name}", t, TRAIL_PERIOD_S):
            return
        last = self._last.get(name)
        self._last[name] = point
        if last is not None and last != point:
            self.stream.log(f"world/trails/{name}", rr.LineStrips2D([[last, point]], colors=colour,
                                                                    radii=0.015))

    def truth(self, message: Truth) -> None:
        self._at(message.t)
        apothem = self.info.robot.chassis_apothem_m
        for robot in message.robots:
            name = robot_name(robot.team, robot.id)
            colour = TEAM_COLOURS.get(robot.team, (200, 200, 200))
            self.stream.log(f"world/robots/{name}", rr.LineStrips2D(
                footprint(robot.pose, apothem), colors=colour, radii=0.02, labels=[name, ""]))
            self._trail(name, message.t, robot.pose[:2], colour)
            self.stream.log(f"plots/{name}/wheels/applied", rr.Scalars(robot.wheel_speeds_rad_s))
        if message.ball is not None:
            self.stream.log("world/ball", rr.Points2D([message.ball.position],
                                                      radii=message.ball.radius, colors=BALL_COLOUR))
            self._trail("ball", message.t, message.ball.position, BALL_COLOUR)
        if message.obstacles:
            self.stream.log("world/obstacles", rr.Points2D(
                [o.position for o in message.obstacles],
                radii=[o.radius for o in message.obstacles], colors=OBSTACLE_COLOUR))

    def pose(self, team: str, robot_id: int, message: Pose) -> None:
        path = f"estimate/{robot_name(team, robot_id)}/pose"
        if not self._due(path, message.t, ESTIMATE_PERIOD_S):
            return
        self._at(message.t)
        x, y, theta = message.pose
        self.stream.log(path, rr.Arrows2D(
            origins=[(x, y)], vectors=[(0.3 * math.cos(theta), 0.3 * math.sin(theta))],
            colors=ESTIMATE_COLOUR))

    def percept(self, team: str, robot_id: int, message: Percept) -> None:
        path = f"estimate/{robot_name(team, robot_id)}"
        if not self._due(path, message.t, ESTIMATE_PERIOD_S):
            return
        self._at(message.t)
        if message.ball is not None:
            self.stream.log(f"{path}/ball", rr.Points2D([message.ball.position], radii=0.05,
                                                        colors=ESTIMATE_COLOUR))
        self.stream.log(f"{path}/obstacles", rr.Points2D(
            [o.position for o in message.obstacles], radii=[o.radius for o in message.obstacles],
            colors=ESTIMATE_COLOUR))

    def command(self, team: str, robot_id: int, message: Command) -> None:
        self._at(message.t)
        name = robot_name(team, robot_id)
        self.stream.log(f"plots/{name}/command/{message.kind}", rr.Scalars(message.value))
        self.stream.log(f"plots/{name}/period/T", rr.Scalars(1e3 * message.period_s))
        mode = message.primitive + (" (avoiding)" if message.avoiding else "")
        if self._modes.get(name) != mode:
            self._modes[name] = mode
            self.stream.log(f"plots/{name}/mode", rr.StateChange(state=mode))
        if message.markers:
            self.stream.log(f"estimate/{name}/markers", rr.Points2D(
                list(message.markers.values()), labels=list(message.markers), radii=0.06,
                colors=MARKER_COLOUR, show_labels=True))

    def wheels(self, team: str, robot_id: int, message: Wheels) -> None:
        self._at(message.t)
        self.stream.log(f"plots/{robot_name(team, robot_id)}/wheels/setpoint",
                        rr.Scalars(message.speeds_rad_s))

    def close(self) -> None:
        self.stream.flush()
        self.stream.disconnect()
