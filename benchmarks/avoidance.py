"""Cost per call of the obstacle avoiders against the number of obstacles (1..10).

Each call wraps a stabilization velocity (or a tracking acceleration) from a robot moving at
1.5 m/s towards a goal 4 m away, with n obstacles of radius 0.25 m scattered near the straight
path (a third of them moving at up to 2 m/s): the situation of every navigation tick in a
crowded field. Prints the median over repeated calls, in µs, for the thesis' method (velocity
form with the acceleration limit, torque form) and the potential-field baseline. No pass/fail;
the budget is 200 µs per call for 10 obstacles at 25 Hz.

    .venv/bin/python benchmarks/avoidance.py [--layouts 50] [--repeat 20]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from primitives import avoidance, potential_fields
from primitives.avoidance import AvoidanceParams, Obstacle
from primitives.potential_fields import PotentialFieldParams

T = 0.04  # s, navigation period
GOAL = np.array([4.0, 0.0])


def layouts(n: int, count: int, rng: np.random.Generator) -> list[list[Obstacle]]:
    out = []
    for _ in range(count):
        obs = []
        for k in range(n):
            x, y = rng.uniform(0.8, 3.6), rng.normal(0.0, 0.6)
            v = (0.0, 0.0) if k % 3 else tuple(rng.uniform(-1.4, 1.4, size=2))
            obs.append(Obstacle((x, y), v, 0.25))
        out.append(obs)
    return out


def time_per_call(call: Callable[[list[Obstacle]], object], cases: list[list[Obstacle]],
                  repeat: int) -> float:
    """Median wall time of one call (µs) over `repeat` passes through the cases."""
    samples = []
    for _ in range(repeat):
        start = time.perf_counter()
        for obs in cases:
            call(obs)
        samples.append((time.perf_counter() - start) / len(cases))
    return 1e6 * statistics.median(samples)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--layouts", type=int, default=50, help="layouts per n (default 50)")
    parser.add_argument("--repeat", type=int, default=20, help="passes (default 20)")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    p, v = np.zeros(2), np.array([1.5, 0.0])
    v_d, a_d = np.array([2.5, 0.0]), np.array([1.0, 0.2])
    ours, pf = AvoidanceParams(), PotentialFieldParams()
    methods: dict[str, Callable[[list[Obstacle]], object]] = {
        "thesis velocity": lambda obs: avoidance.avoid_velocity(
            p, v_d, obs, ours, goal=GOAL, v_world=v, T=T),
        "thesis velocity (no v)": lambda obs: avoidance.avoid_velocity(
            p, v_d, obs, ours, goal=GOAL),
        "thesis torque": lambda obs: avoidance.avoid_acceleration(
            p, v, a_d, obs, ours, T, goal=GOAL),
        "potential fields": lambda obs: potential_fields.avoid_velocity(
            p, v_d, obs, pf, goal=GOAL, v_world=v, T=T),
    }
    print("µs per call (median); obstacles of radius 0.25 m near a 4 m path, 1/3 moving")
    print(f"{'n':>3}" + "".join(f"{name:>24}" for name in methods))
    for n in range(1, 11):
        cases = layouts(n, args.layouts, rng)
        row = [time_per_call(call, cases, args.repeat) for call in methods.values()]
        print(f"{n:>3}" + "".join(f"{us:>24.1f}" for us in row))


if __name__ == "__main__":
    main()
