"""Point tracking (section 3.2): (3.20) is exact on (3.22)-(3.23); overshoot (3.28)-(3.30)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from primitives.kinematics import B, discrete_position_step
from primitives.tracking import (
    DiscreteTrackingState,
    PointReference,
    TrackingParams,
    continuous_tracking,
    discrete_tracking,
    error_response,
    overshoot_free_lambda,
    overshoots,
)

coord = st.floats(-5.0, 5.0)
vec2 = st.tuples(coord, coord).map(np.array)
periods = st.floats(0.01, 0.1)
lambdas = st.floats(0.1, 5.0)
ACC = np.array([-0.025, -0.025])  # section 7.3: the object's acceleration (m/s², world)


def _ref_at(t: float) -> PointReference:
    """The reference of section 7.3: from (1, -1) m at (1, 1) m/s, constant acceleration."""
    p0, v0 = np.array([1.0, -1.0]), np.array([1.0, 1.0])
    return PointReference(p0 + v0 * t + 0.5 * ACC * t**2, v0 + ACC * t, ACC)


def _recurrence_residual(errors: np.ndarray, T: float, params: TrackingParams) -> float:
    """max |p_e(n+1) - (z1 + z2) p_e(n) + z1 z2 p_e(n-1)| along a trajectory (3.26)."""
    z1, z2 = math.exp(-params.lambda1_rad_s * T), math.exp(-params.lambda2_rad_s * T)
    e = np.asarray(errors)
    return float(np.abs(e[2:] - (z1 + z2) * e[1:-1] + z1 * z2 * e[:-2]).max())


def _run_discrete_model(
    law: str, p_e0: np.ndarray, p_e_dot0: np.ndarray, theta0: float, omega: float, T: float,
    steps: int, params: TrackingParams,
) -> np.ndarray:
    """Errors p_e(n), n = 0..steps, of a law on the discrete model (3.22)-(3.23) at constant T."""
    p, theta = _ref_at(0.0).p_g + p_e0, theta0
    v = B(theta0).T @ (_ref_at(0.0).p_g_dot + p_e_dot0)
    state = DiscreteTrackingState(v_prev=v)
    errors = [p_e0]
    for n in range(steps):
        ref = _ref_at(n * T)
        if law == "discrete":
            a, state = discrete_tracking(state, p, theta, omega, ref, T, params)
        else:
            a = continuous_tracking(p, v, theta, omega, ref, params)
        v = v + a * T  # (3.23)
        p = discrete_position_step(p, theta, v, omega, T)  # (3.22)
        theta += omega * T
        errors.append(p - _ref_at((n + 1) * T).p_g)
    return np.array(errors)


def _rk4(f: Callable[[float, np.ndarray], np.ndarray], x: np.ndarray, dt: float, steps: int
         ) -> np.ndarray:
    """States x(n dt), n = 0..steps, of ẋ = f(t, x) by the classical Runge-Kutta method."""
    out = [x]
    for n in range(steps):
        t = n * dt
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(x)
    return np.array(out)


def _run_continuous_time(
    p_e0: np.ndarray, p_e_dot0: np.ndarray, theta0: float, omega: float, params: TrackingParams,
    dt: float, steps: int,
) -> np.ndarray:
    """Errors p_e(n dt) of (3.16) on the dynamic model (3.13)-(3.14), θ = θ0 + ω t."""

    def f(t: float, x: np.ndarray) -> np.ndarray:
        p, v, theta = x[:2], x[2:4], x[4]
        a = continuous_tracking(p, v, theta, omega, _ref_at(t), params)
        return np.concatenate([B(theta) @ v, a, [omega]])

    ref0 = _ref_at(0.0)
    x0 = np.concatenate([ref0.p_g + p_e0, B(theta0).T @ (ref0.p_g_dot + p_e_dot0), [theta0]])
    xs = _rk4(f, x0, dt, steps)
    return np.array([x[:2] - _ref_at(n * dt).p_g for n, x in enumerate(xs)])


@settings(max_examples=300)
@given(
    p=vec2, p_e_prev=vec2, v_prev=vec2, theta=st.floats(-10.0, 10.0), frac=st.floats(-0.9, 0.9),
    T=periods, lam1=lambdas, lam2=lambdas, p_g=vec2, p_g_dot=vec2, p_g_ddot=vec2,
)
def test_discrete_law_error_obeys_3_26_exactly(
    p: np.ndarray, p_e_prev: np.ndarray, v_prev: np.ndarray, theta: float, frac: float, T: float,
    lam1: float, lam2: float, p_g: np.ndarray, p_g_dot: np.ndarray, p_g_ddot: np.ndarray,
) -> None:
    omega = frac * 2 * math.pi / T  # anywhere below the singularity
    params = TrackingParams(lam1, lam2)
    state = DiscreteTrackingState(v_prev=v_prev, p_e_prev=p_e_prev)
    a, nxt = discrete_tracking(state, p, theta, omega, PointReference(p_g, p_g_dot, p_g_ddot),
                               T, params)
    np.testing.assert_allclose(nxt.v_prev, v_prev + a * T, atol=1e-12)  # (3.23)
    np.testing.assert_array_equal(nxt.p_e_prev, p - p_g)
    p_next = discrete_position_step(p, theta, nxt.v_prev, omega, T)  # (3.22)
    p_g_next = p_g + p_g_dot * T + 0.5 * p_g_ddot * T**2  # the reference's exact motion
    z1, z2 = math.exp(-lam1 * T), math.exp(-lam2 * T)
    np.testing.assert_allclose(
        p_next - p_g_next, (z1 + z2) * (p - p_g) - z1 * z2 * p_e_prev, atol=1e-9
    )


@pytest.mark.parametrize("T", [0.01, 0.04, 0.1])
@pytest.mark.parametrize(("lam1", "lam2"), [(1.0, 1.0), (0.8, 2.5)])
def test_discrete_samples_follow_the_continuous_design(T: float, lam1: float, lam2: float) -> None:
    """From rest, the first-step memory makes p_e(nT) = e(nT) of (3.19) exactly."""
    params = TrackingParams(lam1, lam2)
    p_e0, p_e_dot0 = np.array([-1.0, 4.0]), np.array([-1.0, -1.0])  # Table 3, robot at rest
    errors = _run_discrete_model("discrete", p_e0, p_e_dot0, 0.0, 2.0, T, 60, params)
    want = np.array([error_response(p_e0, p_e_dot0, lam1, lam2, n * T) for n in range(61)])
    np.testing.assert_allclose(errors, want, atol=1e-9)


@pytest.mark.parametrize("T", [0.01, 0.04, 0.1])
def test_continuous_law_deviates_on_the_discrete_model_more_as_omega_T_grows(T: float) -> None:
    params = TrackingParams(1.0, 1.5)
    p_e0, p_e_dot0 = np.array([-1.0, 4.0]), np.array([-0.8, -1.1])
    dev_c, dev_d = (
        [
            _recurrence_residual(
                _run_discrete_model(law, p_e0, p_e_dot0, 0.3, w, T, 30, params), T, params
            )
            for w in (0.0, 2.5, 5.0, 10.0, 15.0)
        ]
        for law in ("continuous", "discrete")
    )
    assert max(dev_d) < 1e-9
    assert dev_c[0] > 1e-6  # measurable even without rotation
    assert np.all(np.diff(dev_c) > 0.0)
    assert dev_c[-1] > 10.0 * dev_c[0]


def test_continuous_law_gives_3_19_in_continuous_time() -> None:
    params = TrackingParams(1.0, 2.0)
    p_e0, p_e_dot0 = np.array([-1.0, 4.0]), np.array([0.5, -1.0])
    errors = _run_continuous_time(p_e0, p_e_dot0, 0.4, 3.0, params, 2e-3, 1500)
    want = np.array([error_response(p_e0, p_e_dot0, 1.0, 2.0, n * 2e-3) for n in range(1501)])
    np.testing.assert_allclose(errors, want, atol=1e-9)


@given(e0=coord, e_dot0=coord, lam1=lambdas, lam2=lambdas, t=st.floats(-0.1, 5.0))
def test_error_response_solves_3_19(
    e0: float, e_dot0: float, lam1: float, lam2: float, t: float
) -> None:
    def e(t: float) -> float:
        return float(error_response(e0, e_dot0, lam1, lam2, t))

    assert e(0.0) == pytest.approx(e0, abs=1e-12)
    h, scale = 1e-4, (1.0 + abs(e0) + abs(e_dot0)) * max(lam1, lam2) ** 2  # finite differences
    assert (e(h) - e(-h)) / (2 * h) == pytest.approx(e_dot0, abs=1e-6 * scale)
    e_dot = (e(t + h) - e(t - h)) / (2 * h)
    e_ddot = (e(t + h) - 2 * e(t) + e(t - h)) / h**2
    residual = e_ddot + (lam1 + lam2) * e_dot + lam1 * lam2 * e(t)  # (3.19)
    assert residual == pytest.approx(0.0, abs=1e-4 * scale)
    # λ1 = λ2 is the limit of λ1 -> λ2: no cancellation near it.
    assert float(error_response(e0, e_dot0, lam1, lam1 * (1 + 1e-12), t)) == pytest.approx(
        float(error_response(e0, e_dot0, lam1, lam1, t)), abs=1e-9
    )


# Grid of initial errors and error velocities (3.28): closing in fast and slow, at rest,
# moving away, on both sides of zero.
E0 = (-2.0, -0.5, 0.3, 1.5)
E_DOT0 = (-3.0, -0.2, 0.0, 2.0)
GRID = [(ex, edx) for ex in E0 for edx in E_DOT0]


def _crossed(errors: np.ndarray, p_e0: np.ndarray) -> np.ndarray:
    """Per component: did the error change sign (beyond rounding) after t = 0?"""
    return np.asarray(np.any(errors * np.sign(p_e0) < -1e-9, axis=0))


@pytest.mark.parametrize(("x", "y"), list(zip(GRID, reversed(GRID), strict=True)))
def test_overshoot_free_lambda_avoids_overshoot(
    x: tuple[float, float], y: tuple[float, float]
) -> None:
    p_e0, p_e_dot0 = np.array([x[0], y[0]]), np.array([x[1], y[1]])
    lam_d = 1.0
    lam = overshoot_free_lambda(p_e0, p_e_dot0, lam_d)
    assert lam >= lam_d
    assert not overshoots(p_e0, p_e_dot0, lam).any()
    for lam_run in {lam, lam_d}:
        params = TrackingParams(lam_run, lam_run)
        horizon = 10.0 / lam_run  # the error is then below 1e-3 of its start
        # Fine simulation of (3.16) on (3.13)-(3.14), the robot turning at 1.5 rad/s.
        fine = _run_continuous_time(p_e0, p_e_dot0, 0.2, 1.5, params, horizon / 500, 500)
        # The discrete law (3.20) on (3.22)-(3.23) at T = 40 ms.
        steps = math.ceil(horizon / 0.04)
        sampled = _run_discrete_model("discrete", p_e0, p_e_dot0, 0.2, 1.5, 0.04, steps, params)
        predicted = overshoots(p_e0, p_e_dot0, lam_run)
        np.testing.assert_array_equal(_crossed(fine, p_e0), predicted)
        np.testing.assert_array_equal(_crossed(sampled, p_e0), predicted)


def test_printed_3_30_has_its_inequality_flipped() -> None:
    """e(0) = -1 closing in at 2 m/s: (3.30) as printed says λ = 1 < 2 is safe; it overshoots."""
    p_e0, p_e_dot0 = np.array([-1.0, 0.0]), np.array([2.0, 0.0])
    params = TrackingParams(1.0, 1.0)
    fine = _run_continuous_time(p_e0, p_e_dot0, 0.0, 0.0, params, 1e-2, 500)
    assert _crossed(fine, p_e0)[0]
    assert overshoots(p_e0, p_e_dot0, 1.0)[0]
    assert not overshoots(p_e0, p_e_dot0, 3.0)[0]
    assert overshoot_free_lambda(p_e0, p_e_dot0, 1.0) == pytest.approx(2.0)


def test_overshoot_cannot_be_avoided_above_lambda_max() -> None:
    p_e0, p_e_dot0 = np.array([0.1, 1.0]), np.array([-2.0, 0.0])  # needs λ >= 20
    lam = overshoot_free_lambda(p_e0, p_e_dot0, 1.0, lambda_max=5.0)
    assert lam == 5.0
    np.testing.assert_array_equal(overshoots(p_e0, p_e_dot0, lam), [True, False])
    assert overshoot_free_lambda(p_e0, p_e_dot0, 1.0) == pytest.approx(20.0)


def test_zero_initial_error_never_crosses_but_makes_an_excursion() -> None:
    p_e0, p_e_dot0 = np.array([0.0, 0.0]), np.array([1.0, -1.0])
    assert overshoot_free_lambda(p_e0, p_e_dot0, 2.0) == 2.0
    errors = _run_continuous_time(p_e0, p_e_dot0, 0.0, 0.0, TrackingParams(2.0, 2.0), 1e-2, 500)
    assert np.all(errors[1:] * np.sign(p_e_dot0) > 0.0)
    assert np.abs(errors).max() == pytest.approx(1.0 / (2.0 * math.e), rel=1e-3)


def test_reference_ahead_is_exact_for_constant_acceleration() -> None:
    for t in (0.0, 0.7, 3.0):
        np.testing.assert_allclose(_ref_at(t).ahead(0.04), _ref_at(t + 0.04).p_g, atol=1e-12)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_lambdas_must_be_positive(bad: float) -> None:
    with pytest.raises(ValueError):
        TrackingParams(bad, 1.0)
    with pytest.raises(ValueError):
        TrackingParams(1.0, bad)
    if not bad > 0:
        with pytest.raises(ValueError):
            overshoot_free_lambda(np.ones(2), np.ones(2), bad)
