"""Orientation control (section 3.3): velocity form (3.37), torque form with lead (3.43)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from primitives.kinematics import wrap_angle
from primitives.orientation import (
    THESIS_TORQUE_POLES,
    OrientationReference,
    TorqueOrientationParams,
    TorqueOrientationState,
    VelocityOrientationParams,
    face_point,
    lead_char_poly,
    lead_double_pole,
    lead_eta,
    orientation_torque,
    orientation_velocity,
    torque_closed_loop_poles,
    torque_gain,
)

PERIODS = (0.01, 0.02, 0.04, 0.045, 0.1)
THESIS = TorqueOrientationParams()
WITH_FF = TorqueOrientationParams(feed_forward=True)
# Another reachable design: the poles that η = 0.5 gives with the lead zero b = 0.8.
OTHER_DESIGN = TorqueOrientationParams(b=0.8, poles=tuple(np.roots(lead_char_poly(0.5, 0.8))))
Reference = Callable[[float], OrientationReference]


def _pole_miss(got: np.ndarray, wanted: tuple[complex, ...]) -> float:
    """Largest distance between two sets of three poles, best matched."""
    w = np.asarray(wanted)
    return min(float(np.max(np.abs(got[list(k)] - w))) for k in itertools.permutations(range(3)))


def _plant(theta: float, omega: float, alpha: float, T: float) -> tuple[float, float]:
    """The double integrator θ̈ = α (3.32) over T with α held (zero-order hold)."""
    return theta + omega * T + 0.5 * alpha * T**2, omega + alpha * T


def _run_torque(
    ref: Reference, T: float, steps: int, params: TorqueOrientationParams, theta0: float = 0.0
) -> np.ndarray:
    """Errors wrap(θ_r - θ) at n = 0..steps of (3.43) on the double integrator, from rest."""
    theta, omega, state = theta0, 0.0, TorqueOrientationState()
    errors = []
    for n in range(steps + 1):
        r = ref(n * T)
        errors.append(wrap_angle(r.theta_r - theta))
        alpha, state = orientation_torque(state, theta, r, T, params)
        theta, omega = _plant(theta, omega, alpha, T)
    return np.array(errors)


# --- velocity form (3.33)-(3.37) -------------------------------------------------------------


@given(
    alpha=st.floats(0.0, 0.99), T=st.floats(0.01, 0.1), theta=st.floats(-10.0, 10.0),
    e=st.floats(-3.1, 3.1), omega_r=st.floats(-5.0, 5.0),
)
def test_velocity_pole_is_alpha_for_any_T(
    alpha: float, T: float, theta: float, e: float, omega_r: float
) -> None:
    """On θ_{n+1} = θ_n + ω_n T: e_{n+1} = α e_n, for a fixed reference and, with feed-forward,
    for a reference turning at ω_r."""
    for ff, w_r in ((False, 0.0), (True, omega_r)):
        params = VelocityOrientationParams(alpha=alpha, feed_forward=ff)
        ref = OrientationReference(theta + e, omega_r=w_r)
        omega = orientation_velocity(theta, ref, T, params)
        e_next = wrap_angle(ref.theta_r + w_r * T - (theta + omega * T))
        assert e_next == pytest.approx(alpha * e, abs=1e-9)


@pytest.mark.parametrize("alpha", [0.0, 0.5, 0.89, 0.99])
@pytest.mark.parametrize("T", [0.01, 0.045, 0.1])
@pytest.mark.parametrize(("theta0", "theta_r"), [(0.0, 2.5), (1.0, -2.0), (3.0, -3.0)])
def test_velocity_step_has_no_overshoot(
    alpha: float, T: float, theta0: float, theta_r: float
) -> None:
    params, ref, theta = VelocityOrientationParams(alpha), OrientationReference(theta_r), theta0
    errors = []
    for _ in range(300):
        errors.append(wrap_angle(theta_r - theta))
        theta += orientation_velocity(theta, ref, T, params) * T
    e = np.array(errors)
    assert abs(e[0]) < math.pi  # (3.0, -3.0): the short way, 0.28 rad
    assert np.all(e * np.sign(e[0]) >= 0.0)
    assert np.all(np.diff(np.abs(e)) <= 1e-15)
    np.testing.assert_allclose(e, e[0] * alpha ** np.arange(300), atol=1e-12)


@pytest.mark.parametrize("T", [0.01, 0.04, 0.1])
def test_velocity_ramp_needs_the_feed_forward(T: float) -> None:
    alpha, omega_r = 0.89, 1.5

    def errors(ff: bool) -> np.ndarray:
        params, theta, out = VelocityOrientationParams(alpha, ff), 0.0, []
        for n in range(400):
            ref = OrientationReference(0.5 + omega_r * n * T, omega_r=omega_r)
            out.append(wrap_angle(ref.theta_r - theta))
            theta += orientation_velocity(theta, ref, T, params) * T
        return np.array(out)

    assert errors(False)[-1] == pytest.approx(omega_r * T / (1 - alpha), rel=1e-6)
    np.testing.assert_allclose(errors(True), 0.5 * alpha ** np.arange(400), atol=1e-9)


def test_velocity_turns_the_short_way() -> None:
    params = VelocityOrientationParams()
    assert orientation_velocity(3.0, OrientationReference(-3.0), 0.04, params) > 0.0
    assert orientation_velocity(-3.0, OrientationReference(3.0), 0.04, params) < 0.0


# --- torque form (3.38)-(3.43) ---------------------------------------------------------------


def test_thesis_poles_are_consistent_with_b() -> None:
    """A double pole at 0.533 fixes b and η; they come out as the thesis' b = 0.86 and 0.703."""
    b, eta, third = lead_double_pole(0.533)
    assert b == pytest.approx(0.86, abs=1e-3)
    assert third == pytest.approx(0.703, abs=1e-3)
    assert eta == pytest.approx(THESIS.eta, abs=1e-3)
    roots = np.roots(lead_char_poly(eta, b))
    assert _pole_miss(roots, (0.533, 0.533, third)) < 1e-6
    assert THESIS.eta == pytest.approx(0.4638, abs=1e-4)  # ERRATA 3: about 0.46, not 0.661


@pytest.mark.parametrize("T", PERIODS)
def test_torque_poles_land_where_designed(T: float) -> None:
    K = torque_gain(THESIS, T)
    assert K == pytest.approx(THESIS.eta / T**2)
    poles = torque_closed_loop_poles(K, THESIS.b, T)
    assert _pole_miss(poles, THESIS_TORQUE_POLES) < 5e-3
    # The z-plane poles depend on K T² only, so they are the same for every T.
    at_40ms = torque_closed_loop_poles(THESIS.eta / 0.04**2, THESIS.b, 0.04)
    assert _pole_miss(poles, tuple(at_40ms)) < 1e-12
    # ERRATA 3: the printed η = 0.661 puts them at 0.81 and 0.43 ± 0.41j instead.
    printed = torque_closed_loop_poles(0.661 / T**2, 0.86, T)
    assert _pole_miss(printed, (0.812, 0.429 + 0.408j, 0.429 - 0.408j)) < 1e-3
    assert _pole_miss(printed, THESIS_TORQUE_POLES) > 0.3


@pytest.mark.parametrize("T", PERIODS)
@pytest.mark.parametrize("params", [THESIS, OTHER_DESIGN])
def test_torque_poles_by_simulating_the_double_integrator(
    T: float, params: TorqueOrientationParams
) -> None:
    """The one-step map of controller + plant, found by simulation, has the designed poles."""

    def step(x: np.ndarray) -> np.ndarray:  # x = (θ, ω, e_{n-1}), reference θ_r = 0
        state = TorqueOrientationState(x[2])
        alpha, state = orientation_torque(state, x[0], OrientationReference(0.0), T, params)
        return np.array([*_plant(x[0], x[1], alpha, T), state.e_prev])

    eps = 1e-3
    scale = np.array([1.0, 1.0 / T, 1.0])  # a comparable size for each state
    M = np.column_stack([step(eps * s * unit) / (eps * s) for s, unit in zip(scale, np.eye(3))])
    poles = torque_closed_loop_poles(torque_gain(params, T), params.b, T)
    assert _pole_miss(np.linalg.eigvals(M), tuple(poles)) < 1e-6
    assert _pole_miss(poles, params.poles) < 5e-3
    # And any error trajectory obeys the characteristic recurrence.
    e = _run_torque(lambda t: OrientationReference(0.3), T, 40, params)
    c = lead_char_poly(params.eta, params.b)
    residual = c[0] * e[3:] + c[1] * e[2:-1] + c[2] * e[1:-2] + c[3] * e[:-3]
    assert np.abs(residual[1:]).max() < 1e-12  # from n = 1, once e_{n-1} is a real past error


def test_lead_eta_recovers_reachable_designs_and_rejects_others() -> None:
    assert OTHER_DESIGN.eta == pytest.approx(0.5)
    with pytest.raises(ValueError, match="not reachable"):
        lead_eta(0.86, (0.5, 0.5, 0.7))
    with pytest.raises(ValueError):
        lead_eta(0.86, (0.5, 0.6))
    with pytest.raises(ValueError, match="unstable"):
        TorqueOrientationParams(b=0.86, poles=tuple(np.roots(lead_char_poly(5.0, 0.86))))


@given(e=st.floats(-1.5, 1.5), e_prev=st.floats(-1.5, 1.5), theta=st.floats(-10.0, 10.0),
       T=st.floats(0.01, 0.1))
def test_torque_law_is_3_43(e: float, e_prev: float, theta: float, T: float) -> None:
    ref = OrientationReference(theta + e)
    alpha, state = orientation_torque(TorqueOrientationState(e_prev), theta, ref, T, THESIS)
    assert alpha == pytest.approx(torque_gain(THESIS, T) * (e - THESIS.b * e_prev), abs=1e-6)
    assert state.e_prev == pytest.approx(e)


def test_torque_error_crossing_pi_gives_no_derivative_kick() -> None:
    """The target passes behind the robot: e goes from π - 0.01 to -π + 0.01, a 0.02 rad step."""
    T, e = 0.04, -math.pi + 0.01
    alpha, _ = orientation_torque(TorqueOrientationState(math.pi - 0.01), 0.0,
                                  OrientationReference(e), T, THESIS)
    b = THESIS.b
    assert alpha == pytest.approx(torque_gain(THESIS, T) * ((1 - b) * e + b * 0.02))


@pytest.mark.parametrize("T", PERIODS)
@pytest.mark.parametrize(("theta0", "theta_r"), [(0.0, 1.0), (0.5, -2.5), (3.0, -3.0)])
def test_torque_step_has_zero_steady_state_error(T: float, theta0: float, theta_r: float) -> None:
    e = _run_torque(lambda t: OrientationReference(theta_r), T, 150, THESIS, theta0)
    assert abs(e[0]) < math.pi
    assert np.abs(e).max() <= abs(e[0]) * 1.5  # a bounded transient
    assert abs(e[-1]) < 1e-12


@pytest.mark.parametrize("T", [0.01, 0.04, 0.1])
@pytest.mark.parametrize("params", [THESIS, WITH_FF])
def test_torque_ramp_error_is_bounded(T: float, params: TorqueOrientationParams) -> None:
    """A reference turning at 1.5 rad/s (wrapping past ±π): bounded, and zero in steady state
    with or without feed-forward (the loop holds two integrators; a ramp has α_r = 0)."""
    omega_r = 1.5
    e = _run_torque(lambda t: OrientationReference(0.5 + omega_r * t, omega_r), T, 200, params)
    assert np.abs(e).max() < 0.5 + 2 * omega_r * T  # the robot starts at rest
    assert abs(e[-1]) < 1e-9


@pytest.mark.parametrize("T", [0.01, 0.04, 0.1])
def test_torque_parabola_error_needs_the_feed_forward(T: float) -> None:
    alpha_r = 0.8

    def ref(t: float) -> OrientationReference:
        return OrientationReference(0.4 * t + 0.5 * alpha_r * t**2, 0.4 + alpha_r * t, alpha_r)

    without, with_ff = (_run_torque(ref, T, 200, p) for p in (THESIS, WITH_FF))
    assert np.abs(without).max() < 1.0
    assert without[-1] == pytest.approx(alpha_r * T**2 / (THESIS.eta * (1 - THESIS.b)), rel=1e-6)
    assert abs(with_ff[-1]) < 1e-9


# --- bearing references ----------------------------------------------------------------------


def test_face_point_rates_match_finite_differences() -> None:
    def robot(t: float) -> np.ndarray:
        return np.array([0.3 * t, -1.0 + 0.2 * t**2])

    def ball(t: float) -> np.ndarray:
        return np.array([2.0 - 1.0 * t, 0.5 + 0.7 * t - 0.1 * t**2])

    def rel(t: float, h: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
        d = [ball(t + k * h) - robot(t + k * h) for k in (-1, 0, 1)]
        return (d[2] - d[0]) / (2 * h), (d[2] - 2 * d[1] + d[0]) / h**2

    h = 1e-4
    for t in (0.0, 0.8, 1.9):
        ref = face_point(robot(t), ball(t), *rel(t))
        d = ball(t) - robot(t)
        assert ref.theta_r == pytest.approx(math.atan2(d[1], d[0]))
        bearing = [face_point(robot(t + k * h), ball(t + k * h)).theta_r for k in (-1, 0, 1)]
        assert ref.omega_r == pytest.approx((bearing[2] - bearing[0]) / (2 * h), abs=1e-6)
        second_difference = (bearing[2] - 2 * bearing[1] + bearing[0]) / h**2
        assert ref.alpha_r == pytest.approx(second_difference, abs=1e-4)
    static = face_point(np.array([1.0, 1.0]), np.array([0.0, 0.0]))
    assert (static.theta_r, static.omega_r, static.alpha_r) == (-3 * math.pi / 4, 0.0, 0.0)
    with pytest.raises(ValueError):
        face_point(np.ones(2), np.ones(2))


def test_keeping_a_passing_ball_in_sight() -> None:
    """Torque control of a bearing reference: feed-forward of α_r shrinks the lag."""
    T = 0.04

    def ref(t: float) -> OrientationReference:
        ball, ball_v = np.array([-3.0 + 1.5 * t, 1.0]), np.array([1.5, 0.0])
        return face_point(np.zeros(2), ball, ball_v)

    theta0 = ref(0.0).theta_r
    lag = {p.feed_forward: np.abs(_run_torque(ref, T, 100, p, theta0)[10:]).max()
           for p in (THESIS, WITH_FF)}
    assert lag[True] < 0.5 * lag[False] < 0.5 * 0.2


@pytest.mark.parametrize("alpha", [-0.1, 1.0, 1.5])
def test_velocity_pole_must_be_in_the_unit_interval(alpha: float) -> None:
    with pytest.raises(ValueError):
        VelocityOrientationParams(alpha=alpha)


def test_torque_refuses_bad_periods() -> None:
    with pytest.raises(ValueError):
        torque_gain(THESIS, 0.0)
    with pytest.raises(ValueError):
        orientation_velocity(0.0, OrientationReference(1.0), -0.04, VelocityOrientationParams())
