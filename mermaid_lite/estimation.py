"""Gaussian filtering helpers shared by the estimators.

Used by localisation/estimator.py (IMM of EKFs on the pose), perception/ball.py (EKF on the
ball) and perception/obstacles.py (IMM per obstacle track). Pure functions on numpy arrays:
    innovation, kalman_update: linear measurement z = H x + noise, noise ~ N(0, R); the
        caller's `residual` wraps angle components of z - H x;
    gaussian_log_likelihood: log N(nu; 0, S) from the innovation's covariance and NIS;
    moment_match: the single Gaussian with a mixture's mean and covariance; the caller's
        `difference` wraps angle components;
    switching_matrix: the transition matrix of a two-state continuous-time Markov chain.
Angle components of a state are the caller's to wrap after an update or a match.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Difference = Callable[[Array, Array], Array]  # a - b, angle components wrapped if any


class Innovation(NamedTuple):
    """Measurement residual nu = z - H x, its covariance S and nis = nu^T S^-1 nu."""

    nu: Array
    S: Array
    nis: float


class Update(NamedTuple):
    """Posterior mean and covariance, and the measurement's NIS and log-likelihood."""

    x: Array
    P: Array
    nis: float
    log_likelihood: float


def innovation(x: Array, P: Array, H: Array, z: Array, R: Array,
               residual: Difference = np.subtract) -> Innovation:
    """Innovation of a measurement z = H x + noise (noise ~ N(0, R)) against N(x, P)."""
    nu = residual(z, H @ x)
    S = H @ P @ H.T + R
    return Innovation(nu, S, float(nu @ np.linalg.solve(S, nu)))


def gaussian_log_likelihood(S: Array, nis: float) -> float:
    """log N(nu; 0, S) given nis = nu^T S^-1 nu."""
    return -0.5 * (nis + math.log(np.linalg.det(2.0 * math.pi * S)))


def kalman_update(x: Array, P: Array, H: Array, z: Array, R: Array,
                  residual: Difference = np.subtract) -> Update:
    """Kalman update of N(x, P) with z = H x + noise, noise ~ N(0, R).

    The covariance takes the Joseph form (I - K H) P (I - K H)^T + K R K^T, which stays
    symmetric and positive definite. `residual(z, H x)` may wrap angles; angle components of
    the returned state are not wrapped.
    """
    nu, S, nis = innovation(x, P, H, z, R, residual)
    K = np.linalg.solve(S, H @ P).T  # P H^T S^-1, S symmetric
    I_KH = np.eye(len(x)) - K @ H
    return Update(x + K @ nu, I_KH @ P @ I_KH.T + K @ R @ K.T, nis,
                  gaussian_log_likelihood(S, nis))


def moment_match(weights: Array | Sequence[float], xs: Sequence[Array], Ps: Sequence[Array],
                 difference: Difference = np.subtract) -> tuple[Array, Array]:
    """Mean and covariance of the mixture sum_i w_i N(xs[i], Ps[i]) (weights summing to 1).

    The mean is taken as xs[0] plus the weighted differences from it, so that with a wrapping
    `difference` headings near +-pi average to near +-pi rather than to 0. The mean's angle
    components are not wrapped; the covariance does not depend on whether they are.
    """
    ref = xs[0]
    x = ref + sum(w * difference(xi, ref) for w, xi in zip(weights, xs))
    P = np.zeros((len(ref), len(ref)))
    for w, xi, Pi in zip(weights, xs, Ps):
        d = difference(xi, x)
        P += w * (Pi + np.outer(d, d))
    return np.asarray(x), P


def switching_matrix(rate_01_per_s: float, rate_10_per_s: float, dt: float) -> Array:
    """p[i, j] = P(state j after dt | state i before) of a two-state Markov chain.

    Leaving state 0 happens at rate_01_per_s, leaving state 1 at rate_10_per_s (1/s); a state
    is assumed to switch at most once within dt.
    """
    a = 1.0 - math.exp(-rate_01_per_s * dt)
    b = 1.0 - math.exp(-rate_10_per_s * dt)
    return np.array([[1.0 - a, a], [b, 1.0 - b]])
