"""The Mission follows core's path rule and budget; the View is the same in-process and
over the exec protocol."""

import csv
import json

import numpy as np
import pytest

import tidepool


def test_a_straight_leg_reveals_the_cells_on_the_line(ramp):
    m = tidepool.Mission(ramp)
    assert m.start == (0, 20) and m.position == (0, 20)
    r = m.tell((0, 10))
    # A vertical leg from the top-left cell: 11 cells, both ends included.
    assert r.cells.tolist() == [[0, row] for row in range(20, 9, -1)]
    np.testing.assert_array_equal(r.values, [41 * row for row in range(20, 9, -1)])
    assert m.budget_left == 179
    # Going back over seen cells costs nothing.
    assert len(m.tell((0, 20))) == 0 and m.budget_left == 179
    # A diagonal leg: max(|dcol|, |drow|) + 1 cells, the first already seen.
    r = m.tell((5, 15))
    assert r.cells.tolist() == [[k, 20 - k] for k in range(1, 6)]
    assert m.waypoints.tolist() == [[0, 10], [0, 20], [5, 15]]


def test_the_budget_stops_a_leg_midway_and_then_the_mission_refuses(ramp):
    m = tidepool.Mission(ramp, budget=30)
    r = m.tell((40, 20))
    assert len(r) == 30 and r.truncated and m.done
    with pytest.raises(tidepool.InvalidInputError, match="finished"):
        m.tell((0, 0))


def test_an_off_grid_waypoint_is_an_error_and_changes_nothing(ramp):
    m = tidepool.Mission(ramp)
    with pytest.raises(tidepool.InvalidInputError, match="off the 41 x 21 grid"):
        m.tell((41, 0))
    with pytest.raises(ValueError, match="waypoint"):
        m.tell("nope")
    assert m.budget_left == 190 and len(m.waypoints) == 0


def test_the_view_answers_with_the_path_rule(ramp):
    m = tidepool.Mission(ramp)
    m.tell((3, 20))
    v = m.view()
    assert (v.cols, v.rows, v.dx_m, v.dy_m) == (41, 21, 10.0, 10.0)
    assert v.position == (3, 20) and v.budget_left == 186 and v.waypoints_left == 39
    assert v.metres_left is None and v.land is None
    assert v.sample_cells.dtype == np.int64 and v.sample_cells.shape == (4, 2)
    np.testing.assert_array_equal(v.sample_values, [820.0, 821.0, 822.0, 823.0])
    assert v.can_visit(40, 0) and not v.can_visit(41, 0) and not v.can_visit(-1, 0)
    assert v.would_reveal(6, 20).tolist() == [[4, 20], [5, 20], [6, 20]]
    assert v.would_reveal(0, 20).shape == (0, 2)
    assert v.waypoints.tolist() == [[3, 20]]
    # What tell then reveals is what would_reveal said.
    assert m.tell((6, 17)).cells.tolist() == v.would_reveal(6, 17).tolist()


def test_view_from_a_protocol_line_equals_the_in_process_view(scenarios):
    m = tidepool.Mission(scenarios[0].field, budget=60)
    for wp in [(10, 5), (30, 18), (2, 2)]:
        m.tell(wp)
    v = m.view()
    line = v.to_json()
    msg = json.loads(line)
    assert msg["type"] == "view" and msg["protocol"] == 1
    assert msg["position"] == [2, 2] and len(msg["samples"]) == 60 - v.budget_left
    back = tidepool.View.from_json(line)
    assert back == v
    np.testing.assert_array_equal(back.sample_values, v.sample_values)
    assert back.would_reveal(40, 0).tolist() == v.would_reveal(40, 0).tolist()


def test_view_from_json_with_land_routes_round_it():
    land = np.zeros((5, 5), dtype=bool)
    land[1:4, 2] = True  # a wall in column 2, open at rows 0 and 4
    f = tidepool.Field(np.ones((5, 5)), land=land)
    m = tidepool.Mission(f, budget=10, start=(0, 2))
    v = m.view()
    back = tidepool.View.from_json(v.to_json())
    assert back == v and back.land is not None and back.land[2, 2]
    assert not back.can_visit(2, 2)
    route = back.route(4, 2)
    assert route is not None and all(not land[r, c] for c, r in route.tolist())
    assert route.tolist() == v.route(4, 2).tolist()


def test_a_malformed_protocol_line_is_refused_with_why():
    with pytest.raises(tidepool.InvalidInputError, match="line"):
        tidepool.View.from_json('{"type":"hello","protocol":1}')
    with pytest.raises(tidepool.InvalidInputError, match="off the"):
        tidepool.View.from_json(
            '{"type":"view","protocol":1,"grid":{"cols":3,"rows":3,"dx_m":10.0,"dy_m":10.0},'
            '"start":[0,2],"position":[5,2],"budget_left":5,"waypoints_left":3,'
            '"metres_left":null,"waypoints":[],"samples":[],"land":null}'
        )


def test_a_budget_in_metres_is_the_cores(ramp):
    m = tidepool.Mission(ramp, budget=0, budget_m=345.0)
    assert m.budget == 861
    m.tell((0, 10))
    assert m.travelled_m == 100.0 and m.view().metres_left == pytest.approx(245.0)


def test_a_mission_driven_by_hand_records_the_run_simulate_records(scenarios, tmp_path):
    run = tidepool.simulate("mi", scenarios[0], seed=1)
    m = tidepool.Mission(scenarios[0].field)
    for col, row in run.waypoints:
        m.tell((int(col), int(row)))
    assert m.done
    mine = m.record(scenario=run.scenario, who="by-hand", seed=1)
    assert (mine.scenario, mine.who, mine.kind, mine.seed) == (1, "by-hand", "robot", 1)
    np.testing.assert_array_equal(mine.waypoints, run.waypoints)
    np.testing.assert_array_equal(mine.sample_cells, run.sample_cells)
    np.testing.assert_array_equal(mine.sample_values, run.sample_values)
    assert mine.rules == run.rules and mine.travelled_m == run.travelled_m
    theirs = [{k: v for k, v in s.items() if k not in ("fit", "note", "seconds")} for s in run.steps]
    ours = [{k: v for k, v in s.items() if k not in ("fit", "note", "seconds")} for s in mine.steps]
    assert ours == theirs
    # Scored as the same run: the evaluation's rows (but `who` and `group`) agree.
    chosen = scenarios[:1]
    tidepool.write_scenarios(tmp_path / "scen", chosen, master_seed=1)
    tidepool.write_runs([run, mine], tmp_path / "runs", chosen)
    tidepool.evaluate(tmp_path / "scen", [tmp_path / "runs"], tmp_path / "eval", over_time=False, resamples=0)
    with open(tmp_path / "eval" / "runs.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    scored = {}
    for r in rows:
        scored.setdefault(r.pop("who"), []).append({k: v for k, v in r.items() if k != "group"})
    assert set(scored) == {"by-hand", "mi"}
    assert scored["by-hand"] == scored["mi"] and len(scored["mi"]) >= 2


def test_an_unfinished_mission_has_no_record_and_a_finished_one_is_checked(ramp):
    m = tidepool.Mission(ramp)
    m.tell((10, 0))
    with pytest.raises(tidepool.InvalidInputError, match="not done"):
        m.record(scenario=1, who="me")
    m.finish()
    with pytest.raises(tidepool.InvalidInputError, match="kind"):
        m.record(scenario=1, who="me", kind="robott")
    with pytest.raises(tidepool.InvalidInputError, match="scenario"):
        m.record(scenario=0, who="me")
    r = m.record(scenario=1, who="me", kind="human")
    assert r.kind == "human" and len(r.steps) == 1
    assert r.steps[0]["revealed"] == len(m.samples) == len(r.sample_cells) > 0
