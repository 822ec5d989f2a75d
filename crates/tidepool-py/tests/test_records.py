"""Run records in the project's files, and the evaluation the command line runs on them."""

import json

import pytest

import tidepool


def test_a_run_record_round_trips_through_its_json(scenarios):
    run = tidepool.simulate("random", scenarios[2], seed=3, budget=50)
    d = json.loads(run.to_json())
    assert d["who"] == "random" and d["scenario"] == 3 and len(d["samples"]) == 50
    back = tidepool.RunRecord.from_json(run.to_json(indent=True))
    assert back == run
    assert run.to_dict() == d
    assert len(run.steps) == len(run.waypoints)
    assert run.rules["budget"] == 50


def test_run_folders_are_what_the_evaluation_reads(tmp_path, scenarios):
    chosen = scenarios[:2]
    tidepool.write_scenarios(tmp_path / "scenarios", chosen, master_seed=1)
    runs = tidepool.simulate("lawnmower", chosen, seed=1)
    tidepool.write_runs(runs, tmp_path / "runs", chosen)
    assert (tmp_path / "runs" / "lawnmower" / "scenario_01_run.json").exists()
    back = tidepool.read_runs([tmp_path / "runs"], tidepool.load_scenarios(tmp_path / "scenarios"))
    assert sorted(r.scenario for r in back) == [1, 2]
    assert {r.who for r in back} == {"lawnmower"}
    text = tidepool.evaluate(
        tmp_path / "scenarios", [tmp_path / "runs"], tmp_path / "eval", over_time=False, resamples=0
    )
    assert "lawnmower" in text
    assert any((tmp_path / "eval").iterdir())


def test_the_report_is_built_from_run_folders(tmp_path, scenarios):
    chosen = scenarios[:2]
    tidepool.write_scenarios(tmp_path / "scenarios", chosen, master_seed=1)
    tidepool.write_runs(tidepool.simulate("lawnmower", chosen, seed=1), tmp_path / "runs", chosen)
    files = tidepool.report(
        tmp_path / "scenarios", [tmp_path / "runs"], tmp_path / "report", over_time=False, resamples=50
    )
    assert "index.html" in files
    assert (tmp_path / "report" / "index.html").exists()
    with pytest.raises(tidepool.InvalidInputError, match="resamples"):
        tidepool.report(tmp_path / "scenarios", [tmp_path / "runs"], tmp_path / "r2", resamples=0)


def test_evaluate_names_a_missing_folder(tmp_path):
    with pytest.raises(tidepool.TidepoolError):
        tidepool.evaluate(tmp_path / "none", [tmp_path / "runs"], tmp_path / "eval")
