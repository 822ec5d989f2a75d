"""examples/python/compare_planners.py, run as a user runs it, writes the report that
compares the user's planner with mi, entropy and the agents."""

import csv
import subprocess
import sys
from pathlib import Path

import tidepool

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "python" / "compare_planners.py"
USER_PLANNER = "py:__main__:FarthestFromSamples"


def test_the_quick_example_writes_a_report_naming_every_planner_it_compares(tmp_path):
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, str(EXAMPLE), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    index = out / "report" / "index.html"
    assert f"report: {index}" in done.stdout

    agents = [p for p in tidepool.planners() if p.startswith("agent_")]
    assert agents
    expected = {USER_PLANNER, "mi", "entropy", *agents}

    # Two scenarios (a GP draw and a mixture) and one run of each planner on each.
    manifest_fields = sorted(p.name for p in (out / "scenarios").glob("scenario_*.csv"))
    assert len(manifest_fields) == 2
    assert (out / "scenarios" / "manifest.json").exists()
    runs = tidepool.read_runs([out / "runs"], tidepool.load_scenarios(out / "scenarios"))
    assert sorted(r.who for r in runs) == sorted(w for w in expected for _ in range(2))

    # The report's Table 1 scores every planner over both scenarios.
    with open(out / "report" / "tables" / "table1.csv", newline="") as f:
        table = [r for r in csv.DictReader(f) if r["family"] == "all"]
    assert {r["method"] for r in table} == expected
    assert all(r["n"] == "2" for r in table)
    html = index.read_text()
    for name in expected:
        assert name in html, name
