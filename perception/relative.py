"""The ball relative to the robot, without the localisation's error in it.

Close to the ball what the robot needs is where the ball lies relative to itself (how far off
its axis, how far from its face), and the camera sees exactly that: each detection is in the
robot frame. The world-frame estimate (`BallEstimator` fed with the localisation's pose) is not
built for it: the localisation's error (about 1 cm, wandering with a correlation time of a
quarter of a second) is averaged out of the ball's position but is all in the robot's, so the
offset the robot computes from the two carries it whole (measured before this estimate: the
ball's lateral offset seen from 0.45 m off by 0.9 cm RMS, about what one detection has).

`RelativeBall` runs a second `BallEstimator` in the robot's odometry frame: the frame that
dead reckoning from the localisation's velocity (slip-corrected wheel odometry and gyro)
carries along. Over the seconds a capture takes that frame moves with the ground to within a
few millimetres, smoothly, so the ball's model (rolling friction, kicks, the face's
constraint) holds in it unchanged, and detections are averaged with no more pose error in
them than that drift (ODOMETRY_POSE_SIGMA). The offset is mapped back into world axes with the
localisation's heading, so that the localisation's pose plus the offset is the ball as the
robot sees it.

Kicks and bounces need both estimates. With little pose error in its detections this one is
more confident, and left to its own gate it took one detection 4 sigma off (a frame in a
thousand) for a kick, its ball leaving at 1.6 m/s for a frame. A detection beyond its gate that
the world-frame estimate finds no kick in is dropped (`BallEstimator.update`'s kick_allowed);
one that it does find a kick in waits for the next detection to confirm it (one frame, 40 ms:
an outlier beyond both gates looks like a kick to both). The world-frame estimate's own false
kicks (a localisation correction can look like one) do not reach this one's gate. Navigation
takes this estimate near the ball, where its centimetre counts, and the world-frame one
farther out (`mermaid_lite.navigation.actions.InterceptBall`).

Inputs, per camera frame: the detection (robot frame, m) and the localisation's pose and
velocity (world frame) at its stamp; `advance` integrates the frame between pose messages.
Output (`estimate`): offset (ball centre minus robot centre, world axes, m), the ball's
velocity and acceleration over the ground (world axes), position sigma.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mermaid_lite.config import BallConfig, NoiseConfig, RobotConfig
from perception.ball import BallEstimator
from primitives.kinematics import B

Array = NDArray[np.float64]

# The frame's drift over a capture (m, m, rad), taken as its pose error: it also lets the
# held-ball model follow the detections at the face, as it does with the localisation's.
ODOMETRY_POSE_SIGMA = np.array([0.003, 0.003, 0.002])


@dataclass(frozen=True)
class BallOffset:
    """The ball relative to the robot: offset and velocities in world axes."""

    offset: Array  # (2,) m, ball centre minus robot centre
    velocity: Array  # (2,) m/s, over the ground
    acceleration: Array  # (2,) m/s^2
    sigma: float  # m, of the offset


class OdometryFrame:
    """Dead reckoning from the localisation's velocity: the robot's pose in a frame that moves
    with the ground, smoothly, without the fixes' corrections. It starts aligned with the world
    and turns from it as far as the localisation's heading wanders (the fixes' corrections)."""

    def __init__(self) -> None:
        self.pose: Array | None = None  # x, y, theta in the odometry frame
        self._t = 0.0
        self._world_theta = 0.0  # the localisation's heading at self._t
        self._velocity = np.zeros(3)  # and its velocity (world axes)

    def advance(self, t: float, world_pose: Array, world_velocity: Array) -> None:
        """Integrate to t (trapezoidal) with the velocity (vx, vy world axes, omega) that the
        localisation gives at t."""
        velocity = np.asarray(world_velocity, dtype=np.float64)
        if self.pose is None:
            self.pose = np.array([0.0, 0.0, float(world_pose[2])])
        elif t > self._t:
            mean = 0.5 * (self._velocity + velocity)
            step = (t - self._t) * np.concatenate([self.to_world_axes().T @ mean[:2],
                                                   [mean[2]]])
            self.pose = self.pose + step
        if t >= self._t:
            self._t, self._velocity = t, velocity
            self._world_theta = float(world_pose[2])

    def to_world_axes(self) -> Array:
        """Rotation from this frame's axes to the world's, by the localisation's heading."""
        assert self.pose is not None
        return B(self._world_theta - float(self.pose[2]))

    def velocity(self, world_velocity: Array) -> Array:
        """The robot's velocity (vx, vy, omega) in this frame's axes."""
        v = self.to_world_axes().T @ np.asarray(world_velocity[:2], dtype=np.float64)
        return np.array([v[0], v[1], float(world_velocity[2])])


class RelativeBall:
    """The ball estimated in the robot's odometry frame (module docstring)."""

    def __init__(self, ball: BallConfig, noise: NoiseConfig, robot: RobotConfig) -> None:
        self.frame = OdometryFrame()
        self._ball = BallEstimator(ball, noise, robot)

    @property
    def outliers(self) -> int:
        """Detections dropped as outliers (beyond the gate, and no kick to the world-frame
        estimate)."""
        return self._ball.outliers

    def update(self, detection_robot_frame: Array | None, t: float, world_pose: Array,
               world_velocity: Array, kicked: bool) -> None:
        """Fold in one camera frame stamped t, the robot's pose and velocity at t given;
        `kicked`: whether the world-frame estimate found a kick or bounce in it (module
        docstring)."""
        self.frame.advance(t, world_pose, world_velocity)
        assert self.frame.pose is not None
        self._ball.update(detection_robot_frame, self.frame.pose, ODOMETRY_POSE_SIGMA, t,
                          self.frame.velocity(world_velocity), kick_allowed=kicked)

    def estimate(self, t: float, world_pose: Array, world_velocity: Array) -> BallOffset | None:
        """The ball relative to the robot at t (the pose message's), or None if lost."""
        self.frame.advance(t, world_pose, world_velocity)
        ball = self._ball.estimate(t)
        if ball is None or self.frame.pose is None:
            return None
        R = self.frame.to_world_axes()
        return BallOffset(offset=R @ (ball.position - self.frame.pose[:2]),
                          velocity=R @ ball.velocity, acceleration=R @ ball.acceleration,
                          sigma=ball.sigma)
