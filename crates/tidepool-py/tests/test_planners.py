"""simulate: the built-in planners as the command line runs them, Python planners
in-process with their rule, their records and their errors."""

import json
from pathlib import Path

import numpy as np
import pytest

import tidepool


class Sweep:
    """Goes east along its row by `step`, then moves one row down (a test rule)."""

    name = "sweep"
    version = "2.1"

    def __init__(self, step=5):
        self.step = step

    def choose(self, view):
        col, row = view.position
        if col + self.step < view.cols:
            return (col + self.step, row)
        return (0, row - 1)


class Raises:
    """Fails at its third decision."""

    def __init__(self):
        self.n = 0

    def choose(self, view):
        self.n += 1
        if self.n == 3:
            raise RuntimeError("the planner's own message")
        return (self.n, 0)


class OffGrid:
    """Chooses a cell off the grid."""

    def choose(self, view):
        return (view.cols + 3, 0)


def expected_sweep(step, max_waypoints, cols=41):
    """The waypoints Sweep's rule gives, worked out by hand from the top-left start."""
    col, row, out = 0, 20, []
    for _ in range(max_waypoints):
        col, row = (col + step, row) if col + step < cols else (0, row - 1)
        out.append([col, row])
    return out


def test_the_builtin_planners_are_named_as_the_command_line_names_them():
    names = tidepool.planners()
    assert names[:3] == ["entropy", "entropy_mean", "random"]
    for n in ["lawnmower", "ucb", "mi", "agent_coverage"]:
        assert n in names


def test_simulate_entropy_records_a_robot_run_of_the_papers_budget(scenarios):
    # Its waypoints against the command line's: test_cli.py.
    run = tidepool.simulate("entropy", scenarios[0], seed=1)
    assert run.who == "entropy" and run.kind == "robot" and run.seed == 1
    assert len(run.sample_values) == 190
    assert run.planner_options["alpha"] == 0.25


def test_simulate_is_repeatable_and_a_list_gives_a_list_in_order(scenarios):
    runs = tidepool.simulate("random", scenarios[:3], seed=7)
    assert [r.scenario for r in runs] == [1, 2, 3]
    again = tidepool.simulate("random", scenarios[1], seed=7)
    assert again.waypoints.tolist() == runs[1].waypoints.tolist()


def test_a_python_planners_waypoints_are_its_rules(ramp):
    run = tidepool.simulate(Sweep, ramp, max_waypoints=12, options={"step": 7})
    assert run.waypoints.tolist() == expected_sweep(7, 12)
    # Its samples are the Mission's: the cells of the legs, in order, values from the field.
    m = tidepool.Mission(ramp, max_waypoints=12)
    for wp in expected_sweep(7, 12):
        m.tell(tuple(wp))
    assert run.sample_cells.tolist() == m.sample_cells.tolist()
    np.testing.assert_array_equal(run.sample_values, m.sample_values)


def test_a_python_planners_record_says_what_it_was(ramp):
    run = tidepool.simulate(Sweep, ramp, max_waypoints=3, options={"step": 2})
    assert run.who == 'py:test_planners:Sweep{"step":2}'
    assert run.external == {
        "command": 'py:test_planners:Sweep{"step":2}',
        "name": "sweep",
        "version": "2.1",
        "options": {"step": 2},
    }
    plain = tidepool.simulate(Sweep(), ramp, max_waypoints=3)
    assert plain.who == "py:test_planners:Sweep"
    assert "options" not in plain.external
    by_name = tidepool.simulate("py:test_planners:Sweep", ramp, max_waypoints=3, options={"step": 2})
    assert by_name.waypoints.tolist() == run.waypoints.tolist()
    assert tidepool.RunRecord.from_json(run.to_json()) == run


def test_an_exception_in_choose_surfaces_with_its_message(ramp):
    with pytest.raises(tidepool.PlannerError) as e:
        tidepool.simulate(Raises, ramp)
    text = str(e.value)
    assert "py:test_planners:Raises" in text
    assert "RuntimeError: the planner's own message" in text
    assert isinstance(e.value.__cause__, RuntimeError)
    assert str(e.value.__cause__) == "the planner's own message"


def test_a_cell_off_the_grid_is_a_clear_error(ramp):
    with pytest.raises(tidepool.PlannerError, match=r"chose \(col 44, row 0\), off the 41 x 21 grid"):
        tidepool.simulate(OffGrid, ramp)


def test_an_unknown_planner_or_option_is_refused_with_the_known_ones(ramp):
    with pytest.raises(tidepool.InvalidInputError, match="unknown planner"):
        tidepool.simulate("nope", ramp)
    with pytest.raises(tidepool.InvalidInputError, match="unknown planner option"):
        tidepool.simulate("ucb", ramp, options={"betta": 1.0})
    with pytest.raises(TypeError, match="planner"):
        tidepool.simulate(42, ramp)


def test_builtin_options_reach_the_planner(scenarios):
    run = tidepool.simulate("ucb", scenarios[0], options={"beta": 3.0}, budget=40)
    assert run.planner_options["beta"] == 3.0 and len(run.sample_values) == 40


def test_the_same_planner_decides_alike_in_process_and_over_the_exec_pipe():
    import sys

    sys.path.insert(0, str(Path(__file__).parent / "planners"))
    from first_unsampled import FirstUnsampled

    land = np.zeros((8, 12), dtype=bool)
    land[2:6, 5] = True
    field = tidepool.Field(np.arange(96, dtype=float).reshape(8, 12), land=land)
    script = Path(__file__).parent / "planners" / "first_unsampled.py"
    piped = tidepool.simulate(f"exec:{sys.executable} {script}", field, budget=40, max_waypoints=15)
    local = tidepool.simulate(FirstUnsampled, field, budget=40, max_waypoints=15)
    assert piped.waypoints.tolist() == local.waypoints.tolist()
    assert piped.sample_cells.tolist() == local.sample_cells.tolist()
    assert piped.external["name"] == local.external["name"] == "first_unsampled"


def test_a_python_planner_choosing_land_is_a_clear_error():
    land = np.zeros((5, 5), dtype=bool)
    land[2, 2] = True

    class Landlubber:
        def choose(self, view):
            return (2, 2)

    field = tidepool.Field(np.ones((5, 5)), land=land)
    with pytest.raises(tidepool.PlannerError, match="land or water not reachable"):
        tidepool.simulate(Landlubber, field, budget=10)
