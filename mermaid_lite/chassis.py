"""The rigid body a robot's wheels drive, read off the MuJoCo model the world builds of it."""

from __future__ import annotations

import mujoco
import numpy as np

from mermaid_lite.config import BallConfig, FieldConfig, RobotConfig, TimingConfig
from mermaid_lite.scenario import RobotStart
from primitives.intercept_optimal import Chassis
from world.model import WHEEL_ARMATURE_KG_M2, RobotEntry, build_mjcf, free_joint


def chassis_of(robot: RobotConfig) -> Chassis:
    """The whole robot's mass (kg) and yaw inertia (kg m²), from the world's model of it alone
    (wheels, flippers, kicker and ballast in), its rotors' inertia and its motors' torque limit."""
    entry = RobotEntry("blue", 1, robot, RobotStart(pose=(0.0, 0.0, 0.0)))
    model = mujoco.MjModel.from_xml_string(
        build_mjcf(FieldConfig(), BallConfig(), [entry], None, (), TimingConfig()))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    dof = model.jnt_dofadr[model.joint(free_joint("blue", 1)).id]
    return Chassis(float(full[dof, dof]), float(full[dof + 5, dof + 5]), WHEEL_ARMATURE_KG_M2,
                   robot.max_wheel_torque_nm)
