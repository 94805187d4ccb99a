"""Potential-field baseline (section 5.1): same calls as the thesis' method, known failures.

The closed-loop harness and layouts are those of test_avoidance (same robot, same laws).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_avoidance import (
    FIG32,
    FIG33,
    ORIGIN,
    PARAMS,
    T,
    closed_loop,
    stabilize_velocity,
    track_acceleration,
)

from primitives import avoidance, potential_fields
from primitives.avoidance import Obstacle
from primitives.potential_fields import PotentialFieldParams, repulsive_velocity

PF = PotentialFieldParams()


def test_repulsion_is_firas_and_local() -> None:
    """k (1/ρ - 1/ρ0)/ρ² away from the obstacle inside ρ0, nothing beyond it."""
    obs = [Obstacle((0.0, 0.0), (0.0, 0.0), 0.25)]
    inflate = 0.25 + PF.body_radius_m + PF.safety_margin_m
    gap = 0.2
    v_rep, near = repulsive_velocity(np.array([inflate + gap, 0.0]), obs, PF)
    expected = PF.k_rep_m3_s * (1 / gap - 1 / PF.influence_m) / gap**2
    assert near == (0,)
    assert v_rep == pytest.approx([expected, 0.0])
    far, near = repulsive_velocity(np.array([inflate + PF.influence_m + 0.01, 0.0]), obs, PF)
    assert near == () and far == pytest.approx([0.0, 0.0])


def test_same_calls_as_the_thesis_method() -> None:
    """The two modules are interchangeable: same functions, same arguments, same result type."""
    p, v = np.array([-2.0, 0.0]), np.array([1.0, 0.0])
    obs = [Obstacle((-1.2, 0.1))]
    for module, params in ((avoidance, PARAMS), (potential_fields, PF)):
        r_v = module.avoid_velocity(p, np.array([1.5, 0.0]), obs, params, goal=ORIGIN,
                                    v_world=v, T=T)
        r_a = module.avoid_acceleration(p, v, np.array([1.0, 0.0]), obs, params, T,
                                        goal=ORIGIN)
        for res in (r_v, r_a):
            assert isinstance(res, avoidance.AvoidanceResult)
            assert res.active and res.blocking == (0,)
            assert res.command_world.shape == (2,)


@pytest.mark.parametrize("form", ["velocity", "acceleration"])
def test_sparse_layout_arrives(form: str) -> None:
    """Where attraction always wins, the baseline works: figure 32's layout."""
    controller = (stabilize_velocity(potential_fields, PF) if form == "velocity"
                  else track_acceleration(potential_fields, PF))
    run = closed_loop((-3.5, 0.0), ORIGIN, FIG32, controller, t_max=20.0)
    assert run.arrived
    ours = closed_loop((-3.5, 0.0), ORIGIN, FIG32, stabilize_velocity() if form == "velocity"
                       else track_acceleration(), t_max=20.0)
    assert ours.path_length < run.path_length  # the tangent detours are the shorter way


@pytest.mark.parametrize("form", ["velocity", "acceleration"])
def test_u_shape_traps_potential_fields_but_not_the_thesis_method(form: str) -> None:
    """Figure 33: the field's local minimum in the U holds the robot for good; the endpoint
    method of 5.3 finds the cluster's edge and leaves through the opening."""
    pf_ctrl, ours_ctrl = ((stabilize_velocity(potential_fields, PF), stabilize_velocity())
                          if form == "velocity"
                          else (track_acceleration(potential_fields, PF), track_acceleration()))
    trapped = closed_loop((-2.5, 0.0), ORIGIN, FIG33, pf_ctrl, t_max=25.0)
    assert not trapped.arrived and trapped.final_distance > 1.5
    xs, ys = trapped.positions[:, 0], trapped.positions[:, 1]
    assert xs.min() > -3.0 and xs.max() < -1.5 and np.abs(ys).max() < 1.0  # never left the U
    escaped = closed_loop((-2.5, 0.0), ORIGIN, FIG33, ours_ctrl, t_max=25.0)
    assert escaped.arrived and escaped.min_clearance >= PARAMS.safety_margin_m - 1e-9
    print(f"\nU, {form}: potential fields end {trapped.final_distance:.2f} m from the goal "
          f"after {trapped.path_length:.1f} m of travel, min clearance "
          f"{trapped.min_clearance:.3f} m; thesis method arrives, path {escaped.path_length:.2f} m")


def test_goal_near_an_obstacle_is_pushed_away() -> None:
    """The field's other classic failure: the repulsion holds the robot off a goal that lies
    within ρ0 of an obstacle; the thesis' method reaches it (it keeps only the margin)."""
    near_goal = [Obstacle((-0.7, 0.1))]  # goal 0.71 m from the centre, 0.14 m past the margin
    pf_run = closed_loop((-3.5, 0.5), ORIGIN, near_goal, stabilize_velocity(potential_fields, PF),
                         t_max=15.0)
    ours = closed_loop((-3.5, 0.5), ORIGIN, near_goal, stabilize_velocity(), t_max=15.0)
    assert not pf_run.arrived and pf_run.final_distance > 0.1
    assert ours.arrived and ours.min_clearance >= PARAMS.safety_margin_m - 1e-9
    assert math.isfinite(pf_run.min_clearance)
