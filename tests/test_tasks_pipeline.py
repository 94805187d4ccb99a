"""The thesis' tasks through real processes (lockstep): each does what its experiment shows."""

import pytest

from conftest import SCENARIOS, metrics, run_ok

pytestmark = pytest.mark.process


def _run(tmp_path, scenario, *sets):
    run_ok("scenario", "run", str(SCENARIOS / scenario), "--out", str(tmp_path),
           *[arg for item in sets for arg in ("--set", item)])
    return metrics(tmp_path)


def test_track_table3_converges_and_faces_the_object(tmp_path):
    m = _run(tmp_path, "track_table3.toml")
    assert m["success"] and m["converged_s"] < 7.0, m
    assert m["tracking_error_m"]["max"] <= 0.10 and m["relative_angle_rad"]["max"] < 0.1, m
    assert m["collisions"] == 0


def test_intercept_table4_gets_the_ball_faster_than_the_thesis(tmp_path):
    m = _run(tmp_path, "intercept_table4.toml")
    assert m["success"] and m["stopped_s"] is not None and m["stopped_s"] < 8.50, m  # thesis
    assert [s["to"] for s in m["mode_switches"]][-2:] == ["braking", "done"], m
    assert m["collisions"] == 0


def test_intercept_table4_with_a_ball_handler_stops_with_the_ball_sooner(tmp_path):
    """An active ball handler (not the thesis' robot): its rollers take the ball in at a faster
    contact and hold it while the robot brakes at K. The passive robot gains possession at
    3.49 s and stops with the ball at 5.67 s."""
    m = _run(tmp_path, "intercept_table4.toml", "tune.robot.ball_handler_speed_m_s=1.0")
    assert m["success"] and m["time_s"] < 3.3 and m["stopped_s"] < 4.5, m
    assert m["collisions"] == 0


def test_intercept_optimal_gets_a_ball_that_bounces_and_stops_with_it(tmp_path):
    """Mode optimal in the navigation process, Table 4 with the obstacle: it gains possession
    and stops with the ball, through one closing and one hold."""
    m = _run(tmp_path, "intercept_table4_obstacle.toml", "intercept.mode=optimal")
    assert m["success"] and m["stopped_s"] is not None, m
    assert [s["to"] for s in m["mode_switches"]] == ["closing", "braking", "done"], m
    assert m["collisions"] == 0 and m["invalid_messages"] == 0, m


@pytest.mark.parametrize("scenario", ["avoid_figure32.toml", "avoid_figure33.toml",
                                      "avoid_crossing.toml"])
def test_avoidance_arrives_keeping_the_margin(tmp_path, scenario):
    m = _run(tmp_path, scenario, "end_after_success_s=0.5")
    assert m["success"] and m["collisions"] == 0, m
    assert m["min_clearance_m"] >= m["safety_margin_m"] - 0.02, m


def test_potential_fields_are_trapped_by_the_u_formation(tmp_path):
    """The local minimum the thesis' method exists for (figure 33)."""
    m = _run(tmp_path, "avoid_figure33.toml", "avoidance.method=potential", "duration_s=12.0")
    assert not m["success"], m
