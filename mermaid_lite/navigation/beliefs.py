"""What navigation believes at one instant: its own estimate and what it perceives."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mermaid_lite.messages import BallEstimate, ObstacleEstimate


@dataclass(frozen=True)
class Beliefs:
    """Robot state and surroundings at time `t` (world frame unless named otherwise)."""

    t: float
    pose: np.ndarray  # x, y (m), theta (rad)
    velocity: np.ndarray  # vx, vy (m/s) world frame, omega (rad/s)
    ball: BallEstimate | None = None
    obstacles: tuple[ObstacleEstimate, ...] = ()

    @property
    def position(self) -> np.ndarray:
        return self.pose[:2]

    @property
    def theta(self) -> float:
        return float(self.pose[2])
