"""Tidepool: adaptive-sampling research in Python.

Thin bindings of the Tidepool Rust workspace: fields and scenario sets, the Mission
(ask/tell, the study's budget and path rule) and the View a planner is given, the
built-in planners and Python planners run in-process (``simulate``), the GP and V4
reconstructions, scoring, run records and the evaluation that ``tidepool evaluate``
runs. Every number comes from the library; its errors are raised as ``TidepoolError``
(bad input as ``InvalidInputError``, also a ``ValueError``; failing planners as
``PlannerError``).

A Python planner is any object with ``choose(self, view) -> (col, row)`` and,
optionally, ``name`` and ``version`` attributes; ``simulate(MyPlanner, fields,
options={...})`` makes one per run with the options as keyword arguments.
"""

from ._native import (
    GP,
    V4,
    Estimate,
    Field,
    InvalidInputError,
    Mission,
    PlannerError,
    Reveal,
    RunRecord,
    Scenario,
    TidepoolError,
    View,
    __version__,
    checkpoints_for,
    evaluate,
    generate_scenarios,
    load_scenarios,
    paper_scenarios,
    paper_unit,
    planners,
    read_runs,
    reconstruct,
    report,
    rmse,
    simulate,
    write_runs,
    write_scenarios,
)

__all__ = [
    "GP",
    "V4",
    "Estimate",
    "Field",
    "InvalidInputError",
    "Mission",
    "PlannerError",
    "Reveal",
    "RunRecord",
    "Scenario",
    "TidepoolError",
    "View",
    "__version__",
    "checkpoints_for",
    "evaluate",
    "generate_scenarios",
    "load_scenarios",
    "paper_scenarios",
    "paper_unit",
    "planners",
    "read_runs",
    "reconstruct",
    "report",
    "rmse",
    "simulate",
    "write_runs",
    "write_scenarios",
]
