"""The command line and the package are one platform: built-in planners choose the same
cells from either, and ``--planner py:MODULE:CLASS`` serves a Python class through
``python -m tidepool.serve`` (in ``simulate`` and in a sweep plan), deciding as the same
class does in-process, with its failures named."""

import json
import os
import subprocess
import sys
from pathlib import Path

import tidepool

HERE = Path(__file__).parent


def cli(args, cwd=HERE):
    """Runs the tidepool binary (TIDEPOOL_BIN) with this interpreter serving py: planners."""
    binary = os.environ.get("TIDEPOOL_BIN", "")
    assert Path(binary).is_file(), (
        f"TIDEPOOL_BIN={binary!r} is not the tidepool binary: run ./scripts/test, or set it "
        "after `cargo build --profile ci -p tidepool` (target/ci/tidepool)"
    )
    env = dict(os.environ, TIDEPOOL_PYTHON=sys.executable)
    return subprocess.run([binary, *args], cwd=cwd, env=env, capture_output=True, text=True)


def cells(record_cells):
    """``[[col, row], ...]`` from a run file's ``{"col", "row"}`` objects."""
    return [[c["col"], c["row"]] for c in record_cells]


def only_run(out, scenario):
    """The run record in the one planner folder under ``out``."""
    (folder,) = [d for d in out.iterdir() if d.is_dir()]
    return json.loads((folder / f"scenario_{scenario:02}_run.json").read_text())


def test_the_command_line_and_the_package_choose_the_same_cells_for_a_builtin(tmp_path, scenarios):
    r = cli(["simulate", "--planner", "entropy", "--scenario", "1", "--seed", "1",
             "--out", str(tmp_path)])
    assert r.returncode == 0, r.stderr
    run = tidepool.simulate("entropy", scenarios[0], seed=1)
    assert run.waypoints.tolist() == cells(only_run(tmp_path, 1)["waypoints"])


def test_a_py_planner_on_the_command_line_decides_as_in_process_and_says_what_it_was(
    tmp_path, scenarios
):
    from test_planners import Sweep

    name = 'py:test_planners:Sweep{"step":3}'
    r = cli(["simulate", "--planner", name, "--scenario", "2", "--budget", "60",
             "--max-waypoints", "15", "--out", str(tmp_path)])
    assert r.returncode == 0, r.stderr
    piped = only_run(tmp_path, 2)
    local = tidepool.simulate(Sweep, scenarios[1], budget=60, max_waypoints=15,
                              options={"step": 3}, seed=1)
    assert cells(piped["waypoints"]) == local.waypoints.tolist()
    assert cells(s["cell"] for s in piped["samples"]) == local.sample_cells.tolist()
    assert piped["who"] == local.who == name
    assert piped["external"] == local.external == {
        "command": name, "name": "sweep", "version": "2.1", "options": {"step": 3},
    }


def test_a_py_planner_runs_in_a_sweep_plan(tmp_path):
    plan = tmp_path / "plan.toml"
    plan.write_text(
        "scenarios = 1\nfamilies = [\"mixture\"]\n"
        "planners = [\"random\", 'py:test_planners:Sweep{\"step\":4}']\n"
        "[evaluation]\ncoords = [\"m\"]\n"
    )
    out = tmp_path / "sweep"
    r = cli(["sweep", "--plan", str(plan), "--out", str(out)])
    assert r.returncode == 0, r.stderr
    runs = (out / "merged" / "runs.csv").read_text()
    assert 'py:test_planners:Sweep{""step"":4}' in runs, runs


def test_a_py_planner_that_raises_or_cannot_be_imported_fails_its_run_naming_it(tmp_path):
    r = cli(["simulate", "--planner", "py:test_planners:Raises", "--scenario", "1",
             "--out", str(tmp_path / "a")])
    assert r.returncode != 0
    assert "py:test_planners:Raises" in r.stderr, r.stderr
    assert "RuntimeError: the planner's own message" in r.stderr, r.stderr
    r = cli(["simulate", "--planner", "py:no_such_module:P", "--scenario", "1",
             "--out", str(tmp_path / "b")])
    assert r.returncode != 0
    assert "cannot import 'no_such_module'" in r.stderr, r.stderr
