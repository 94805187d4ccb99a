"""Wheel-space actuator saturation with priority modes (thesis section 3.4, (3.44)-(3.56)).

Stateless. One call limits one wheel-space quantity, speeds or accelerations:

- inputs: the contributions of the chassis' linear part, phi_v = J_v v / r (3.49), and of its
  angular part, phi_omega = J_omega omega / r (3.50), one value per wheel (n wheels, rad/s or
  rad/s^2); the priority mode ("none", "linear", "angular");
- parameter: the per-wheel limit, omega^a_MAX (rad/s) for speeds or alpha^a_MAX (rad/s^2) for
  accelerations (3.56);
- output: `Saturation`, the limited wheel values phi = k_linear phi_v + k_angular phi_omega with
  every |phi_i| <= limit, and the two scale factors (dimensionless, in [0, 1]).

Priority modes: "none" scales both parts alike (3.47)-(3.48); "linear" ("angular") keeps its
part whole if it fits alone and gives the other part the largest factor that still fits on every
wheel (3.52)-(3.55); if the prioritised part alone reaches the limit, it is scaled to it and the
other part is dropped.

Scaling the parts keeps them chassis motions: the result is the wheel image of
(k_linear v, k_angular omega). With no priority both factors are equal, so the direction of the
whole (v, omega) is kept (3.47)-(3.48).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import get_args

import numpy as np
import numpy.typing as npt

from mermaid_lite.messages import Priority


@dataclass(frozen=True)
class Saturation:
    """Limited wheel values and the scale factors applied to each part."""

    wheels: np.ndarray  # phi_i, rad/s or rad/s^2, one per wheel
    k_linear: float  # factor applied to phi_v
    k_angular: float  # factor applied to phi_omega


def saturate(
    phi_v: npt.ArrayLike, phi_omega: npt.ArrayLike, limit: float, priority: Priority
) -> Saturation:
    """Limit phi_v + phi_omega to |phi_i| <= limit, sharing the effort as `priority` says."""
    lin = np.asarray(phi_v, dtype=np.float64)
    ang = np.asarray(phi_omega, dtype=np.float64)
    if lin.ndim != 1 or lin.shape != ang.shape:
        raise ValueError("phi_v and phi_omega must be vectors of one value per wheel")
    if not limit > 0.0:
        raise ValueError(f"limit must be positive, got {limit}")
    if priority not in get_args(Priority):
        raise ValueError(f"unknown priority {priority!r}")
    phi_d = lin + ang  # (3.51)
    peak_d = _peak(phi_d)
    if peak_d <= limit:  # (3.44) holds: nothing to do
        return Saturation(phi_d, 1.0, 1.0)
    if priority == "none":
        k_linear = k_angular = limit / peak_d  # (3.47)
    elif priority == "linear":
        k_linear, k_angular = _prioritised(lin, ang, limit)  # (3.52)
    else:
        k_angular, k_linear = _prioritised(ang, lin, limit)  # (3.54)
    wheels = k_linear * lin + k_angular * ang  # (3.48), (3.53), (3.55)
    # The clip only removes the last-bit rounding of a wheel placed exactly at the limit.
    return Saturation(np.clip(wheels, -limit, limit), k_linear, k_angular)


def _prioritised(first: np.ndarray, second: np.ndarray, limit: float) -> tuple[float, float]:
    """Scale factors of (first, second) when `first` has priority."""
    peak = _peak(first)
    if peak >= limit:  # first alone saturates: all the effort goes to it, second is dropped
        return limit / peak, 0.0
    # second gets exactly the effort left (3.52)/(3.54). The printed ratio
    # K = (limit - |first|_MAX) / (|first + second|_MAX - |first|_MAX) is only a lower bound of
    # the largest admissible K (max_i |first_i + K second_i| is convex in K), equal when the
    # same wheel is the largest for every K in [0, 1], and leaves effort unused otherwise.
    return 1.0, _largest_fit(first, second, limit)


def _largest_fit(base: np.ndarray, part: np.ndarray, limit: float) -> float:
    """Largest k in [0, 1] with every |base_i + k part_i| <= limit; needs |base| < limit."""
    # Only wheels over the limit at k = 1 bound k (|base_i + k part_i| is convex in k); for them
    # part_i != 0 and the bound lies in (0, 1).
    over = np.abs(base + part) > limit
    bounds = (np.copysign(limit, part[over]) - base[over]) / part[over]
    return float(bounds.min(initial=1.0))


def _peak(wheels: np.ndarray) -> float:
    """The largest absolute value: |phi_MAX| of (3.47)."""
    return float(np.max(np.abs(wheels)))
