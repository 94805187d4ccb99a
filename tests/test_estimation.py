"""The Gaussian filtering helpers of mermaid_lite.estimation against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mermaid_lite.estimation import (
    gaussian_log_likelihood,
    innovation,
    kalman_update,
    moment_match,
    switching_matrix,
)
from primitives.kinematics import wrap_angle


def wrapped_heading(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = a - b
    d[-1] = wrap_angle(d[-1])
    return d


def test_scalar_kalman_update_matches_the_closed_form() -> None:
    x, p, z, r = 1.0, 4.0, 3.0, 1.0
    update = kalman_update(np.array([x]), np.array([[p]]), np.eye(1), np.array([z]),
                           np.array([[r]]))
    k = p / (p + r)
    assert update.x[0] == pytest.approx(x + k * (z - x))
    assert update.P[0, 0] == pytest.approx((1.0 - k) * p)
    assert update.nis == pytest.approx((z - x) ** 2 / (p + r))
    s = p + r
    assert update.log_likelihood == pytest.approx(
        -0.5 * ((z - x) ** 2 / s + math.log(2.0 * math.pi * s)))


def test_partial_measurement_matches_the_information_form() -> None:
    rng = np.random.default_rng(0)
    A = rng.normal(size=(4, 4))
    P = A @ A.T + np.eye(4)
    x, H = rng.normal(size=4), np.eye(2, 4)
    z, R = rng.normal(size=2), np.diag([0.3, 0.5])
    update = kalman_update(x, P, H, z, R)
    P_info = np.linalg.inv(np.linalg.inv(P) + H.T @ np.linalg.inv(R) @ H)
    np.testing.assert_allclose(update.P, P_info, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(update.x, x + P_info @ H.T @ np.linalg.inv(R) @ (z - H @ x),
                               rtol=1e-10, atol=1e-12)
    nu, S, nis = innovation(x, P, H, z, R)
    assert update.log_likelihood == pytest.approx(gaussian_log_likelihood(S, nis))
    assert update.log_likelihood == pytest.approx(
        -0.5 * (nu @ np.linalg.inv(S) @ nu + math.log(np.linalg.det(2.0 * math.pi * S))))


def test_residual_wraps_the_heading_innovation() -> None:
    x, P = np.array([0.0, math.pi - 0.1]), np.eye(2)
    z = np.array([0.0, -math.pi + 0.1])  # 0.2 rad from x's heading, across +-pi
    update = kalman_update(x, P, np.eye(2), z, np.eye(2), wrapped_heading)
    assert update.x[1] == pytest.approx(math.pi)  # halfway, not through 0
    assert update.nis == pytest.approx(0.2**2 / 2.0)


def test_moment_match_of_two_gaussians_is_the_mixture_mean_and_variance() -> None:
    w, m, v = np.array([0.3, 0.7]), [-1.0, 2.0], [0.5, 2.0]
    x, P = moment_match(w, [np.array([mi]) for mi in m], [np.array([[vi]]) for vi in v])
    mean = w @ m
    assert x[0] == pytest.approx(mean)
    assert P[0, 0] == pytest.approx(w @ (np.array(v) + np.square(np.subtract(m, mean))))


def test_moment_match_of_headings_across_pi_stays_at_pi() -> None:
    xs = [np.array([1.0, math.pi - 0.1]), np.array([3.0, -math.pi + 0.1])]
    Ps = [0.01 * np.eye(2), 0.01 * np.eye(2)]
    x, P = moment_match([0.5, 0.5], xs, Ps, wrapped_heading)
    assert x[0] == pytest.approx(2.0)
    assert abs(wrap_angle(x[1])) == pytest.approx(math.pi)  # not 0
    assert P[1, 1] == pytest.approx(0.01 + 0.1**2)
    x_plain, _ = moment_match([0.5, 0.5], xs, Ps)  # without the wrap: the naive 0
    assert x_plain[1] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("dt", [0.0, 0.04, 1.0, 30.0])
def test_switching_matrix_rows_sum_to_one_and_follow_the_rates(dt: float) -> None:
    p = switching_matrix(0.1, 1.0, dt)
    np.testing.assert_allclose(p.sum(axis=1), 1.0, rtol=0, atol=1e-15)
    assert p[0, 0] == pytest.approx(math.exp(-0.1 * dt))
    assert p[1, 1] == pytest.approx(math.exp(-1.0 * dt))
    assert np.all((p >= 0.0) & (p <= 1.0))
