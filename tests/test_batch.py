"""Batch bookkeeping: generated layouts, rows from metrics and the summary tables (pure
functions)."""

import numpy as np

from mermaid_lite.batch import (FIELD_HALF, REACTION_S, Case, _layout, dribble_row, dribble_summary,
                                intercept_summary)


def _row(variant: str, success: bool, **extra) -> dict:
    base = {"variant": variant, "success": success, "time_s": 2.0 if success else None,
            "ratio": 1.2 if success else None, "reachable": True, "violation": False,
            "collisions": 0, "min_clearance_m": 0.15, "ball_lost": False, "bounce": False,
            "premature_touches": 0}
    return base | extra


def test_clearance_row_flags_a_violation_and_the_path_ratio() -> None:
    case = Case((), {"shortest_m": 4.0})
    metrics = {"success": True, "time_s": 3.0, "min_clearance_m": 0.07, "safety_margin_m": 0.10,
               "ball_path_length_m": 5.0, "collisions": 0, "ball_lost": False}
    row = dribble_row(metrics, case)
    assert row["violation"] and row["ratio"] == 1.25  # 7 cm < 10 cm - 2 cm
    assert not dribble_row(metrics | {"min_clearance_m": 0.085}, case)["violation"]
    assert dribble_row(metrics | {"success": False}, case)["ratio"] is None


def test_summaries_count_per_variant() -> None:
    rows = [_row("thesis", True), _row("thesis", False, violation=True, collisions=3),
            _row("thesis", True, ball_lost=True), _row("thesis", False, reachable=False),
            _row("potential", False)]
    table = dribble_summary(rows)
    assert table[0].startswith("| variant | ball at goal (reachable) | ball lost |")
    assert table[2] == "| thesis | 66.7 % (2/3) | 25.0 % (1/4) | 1 | 1 | 1.20 / 1.20 / 1.20 | 2.00 |"
    assert table[3].startswith("| potential | 0.0 % (0/1) |")
    table = intercept_summary([_row("planned", True, bounce=True), _row("planned", False,
                                                                        premature_touches=2)])
    assert table[2].startswith("| planned | 50.0 % (1/2) |") and table[2].endswith("| 1 |")


def test_layout_starts_every_obstacle_clear_of_start_and_goal_and_on_the_field() -> None:
    """Where it starts, and a crossing one for its first REACTION_S as well."""
    rng = np.random.default_rng(3)
    start, goal, keep_clear = np.array([-2.0, 0.0]), np.array([3.0, 1.0]), 0.8
    layouts = [_layout(rng, start, goal, keep_clear, 0.5) for _ in range(200)]
    moving = [o for layout in layouts for o in layout if o[1].any()]
    assert len(moving) > 100  # crossing ones are drawn too, and checked where they start
    for centre, velocity, radius in (o for layout in layouts for o in layout):
        clear_of = min(np.linalg.norm(centre - start), np.linalg.norm(centre - goal))
        assert clear_of >= keep_clear + radius
        assert np.all(np.abs(centre) <= FIELD_HALF)
        reach = centre + np.linspace(0.0, REACTION_S, 21)[:, None] * velocity
        assert np.min(np.linalg.norm(reach - start, axis=1)) >= keep_clear + radius - 1e-9
