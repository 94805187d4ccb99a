"""Point stabilization (section 3.1): (3.12) is exact on the model (3.11); (3.2) is not."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from primitives.kinematics import B, discrete_position_step
from primitives.stabilization import (
    StabilizationParams,
    continuous_stabilization,
    discrete_stabilization,
)

coord = st.floats(-9.0, 9.0)
vec2 = st.tuples(coord, coord).map(np.array)
periods = st.floats(0.01, 0.1)
poles = st.tuples(st.floats(-10.0, -0.1), st.floats(-10.0, -0.1)).map(StabilizationParams)
# ω as a fraction of the first singularity 2π/T (Property 3.2).
below_singularity = st.floats(-0.9, 0.9)

THESIS = StabilizationParams()  # s = -1.4 rad/s for x and y (section 7.1)


def _one_step_error(
    law: str, p_e: np.ndarray, theta: float, omega: float, T: float, params: StabilizationParams
) -> np.ndarray:
    """p_e(n+1) on the discrete model (3.11) under the continuous or the discrete law."""
    p_g = np.array([1.0, -0.5])
    p = p_g + p_e
    if law == "discrete":
        v = discrete_stabilization(p, p_g, theta, omega, T, params)
    else:
        v = continuous_stabilization(p, p_g, theta, params)
    return discrete_position_step(p, theta, v, omega, T) - p_g


@settings(max_examples=300)
@given(
    p=vec2, p_g=vec2, theta=st.floats(-10.0, 10.0), frac=below_singularity, T=periods, params=poles
)
def test_discrete_law_error_obeys_e_AT_exactly(
    p: np.ndarray, p_g: np.ndarray, theta: float, frac: float, T: float, params: StabilizationParams
) -> None:
    omega = frac * 2 * math.pi / T
    v = discrete_stabilization(p, p_g, theta, omega, T, params)
    p_next = discrete_position_step(p, theta, v, omega, T)
    np.testing.assert_allclose(p_next - p_g, params.e_AT(T) @ (p - p_g), atol=1e-9)  # (3.5)


@given(T=st.lists(periods, min_size=5, max_size=40), omega=st.floats(-15.0, 15.0))
def test_discrete_law_emulates_A_for_any_measured_periods(T: list[float], omega: float) -> None:
    """With a different T each step, p_e(t_N) = e^{A t_N} p_e(0): the continuous design holds."""
    p_g, p, theta = np.array([0.0, 0.0]), np.array([-2.0, 1.5]), math.pi  # Table 1
    for Tn in T:
        v = discrete_stabilization(p, p_g, theta, omega, Tn, THESIS)
        p = discrete_position_step(p, theta, v, omega, Tn)
        theta += omega * Tn
    np.testing.assert_allclose(p, math.exp(-1.4 * sum(T)) * np.array([-2.0, 1.5]), atol=1e-9)


@pytest.mark.parametrize("T", [0.01, 0.04, 0.1])
def test_continuous_law_deviates_from_e_AT_more_as_omega_T_grows(T: float) -> None:
    params = StabilizationParams((-1.4, -2.0))
    p_e, theta = np.array([-2.0, 1.5]), 2.0
    want = params.e_AT(T) @ p_e
    omegas = np.linspace(0.0, 15.0, 7)
    dev_c, dev_d = (
        [np.linalg.norm(_one_step_error(law, p_e, theta, w, T, params) - want) for w in omegas]
        for law in ("continuous", "discrete")
    )
    assert max(dev_d) < 1e-9
    # Even at ω = 0 the continuous law is a forward-Euler emulation: off by ~ (aT)²/2 |p_e|...
    assert dev_c[0] > 0.1 * (1.4 * T) ** 2 * np.linalg.norm(p_e)
    # ...and the rotation during the step adds to it, growing with ωT.
    assert np.all(np.diff(dev_c) > 0.0)
    assert dev_c[-1] > 5.0 * dev_c[0]


def test_continuous_deviation_grows_with_T() -> None:
    p_e, theta, omega = np.array([-2.0, 1.5]), 0.3, 10.0
    devs = []
    for T in (0.01, 0.02, 0.04, 0.07, 0.1):
        p_e_next = _one_step_error("continuous", p_e, theta, omega, T, THESIS)
        devs.append(np.linalg.norm(p_e_next - THESIS.e_AT(T) @ p_e))
    assert np.all(np.diff(devs) > 0.0)


def test_continuous_law_is_exact_in_continuous_time() -> None:
    """(3.2) on ṗ = B(θ) v, θ = θ0 + ω t (RK4, 1 ms) gives p_e(t) = e^{At} p_e(0) (3.4)."""
    params = StabilizationParams((-1.4, -0.7))
    p_g, p, theta0, omega, dt = np.array([0.5, 0.2]), np.array([-2.0, 1.5]), math.pi, 3.0, 1e-3

    def f(t: float, p: np.ndarray) -> np.ndarray:
        th = theta0 + omega * t
        return B(th) @ continuous_stabilization(p, p_g, th, params)

    for n in range(2000):
        t = n * dt
        k1 = f(t, p)
        k2 = f(t + dt / 2, p + dt / 2 * k1)
        k3 = f(t + dt / 2, p + dt / 2 * k2)
        k4 = f(t + dt, p + dt * k3)
        p = p + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    want = np.exp(np.array([-1.4, -0.7]) * 2.0) * np.array([-2.5, 1.3])
    np.testing.assert_allclose(p - p_g, want, atol=1e-9)


@given(p=vec2, p_g=vec2, shift=vec2, theta=st.floats(-4.0, 4.0), omega=st.floats(-15, 15))
def test_laws_act_on_the_error(
    p: np.ndarray, p_g: np.ndarray, shift: np.ndarray, theta: float, omega: float
) -> None:
    """ERRATA 2: only p - p_g matters, and p = p_g gives v = 0 (requirement 2 of 3.1)."""
    T = 0.04
    for law in (
        lambda p, g: discrete_stabilization(p, g, theta, omega, T, THESIS),
        lambda p, g: continuous_stabilization(p, g, theta, THESIS),
    ):
        np.testing.assert_allclose(law(p + shift, p_g + shift), law(p, p_g), atol=1e-9)
        np.testing.assert_array_equal(law(p_g, p_g), [0.0, 0.0])


def test_velocity_points_to_the_goal_in_the_robot_frame() -> None:
    # Goal 1 m ahead along world x; the robot faces world +y, so the goal is on its right.
    v = discrete_stabilization(np.zeros(2), np.array([1.0, 0.0]), math.pi / 2, 0.0, 0.04, THESIS)
    assert v[1] < 0.0 and abs(v[0]) < 1e-12
    np.testing.assert_allclose(B(math.pi / 2) @ v, [(1 - math.exp(-1.4 * 0.04)) / 0.04, 0.0],
                               atol=1e-12)


@pytest.mark.parametrize("bad", [(0.0, -1.0), (1.4, -1.4), (-math.inf, -1.0), (math.nan, -1.0)])
def test_poles_must_be_hurwitz(bad: tuple[float, float]) -> None:
    with pytest.raises(ValueError):
        StabilizationParams(bad)
