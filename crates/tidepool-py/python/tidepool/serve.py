"""Serve a Python planner class over Tidepool's planner protocol (JSON lines on stdin and
stdout; docs/guide/own-planner.md), so that ``--planner py:MODULE:CLASS`` runs it wherever
a built-in planner runs: ``simulate``, ``reproduce``, sweeps and ``pilot``.

Usage (Tidepool starts it; by hand only to try it)::

    python -m tidepool.serve MODULE:CLASS ['{"option": value}']

The class is made once per run as ``CLASS(**options)``; at each decision its ``choose``
is given a :class:`tidepool.View` (the same object a planner gets in-process from
``tidepool.simulate``) and returns ``(col, row)``. Its ``name`` and ``version`` attributes
(else the module's ``__version__``) go into the run record with the options.
"""

from __future__ import annotations

import importlib
import json
import operator
import sys
import traceback
from typing import Any, Optional, Sequence

from tidepool import View


def load(spec: str, options: dict) -> Any:
    """The planner ``MODULE:CLASS`` made with keyword ``options``."""
    module_name, _, class_name = spec.partition(":")
    if not module_name or not class_name:
        raise SystemExit(f"tidepool.serve: expected MODULE:CLASS, got {spec!r}")
    try:
        module = importlib.import_module(module_name)
    except Exception as e:  # the planner's own import errors, whatever they are
        traceback.print_exc(file=sys.stderr)
        raise SystemExit(f"tidepool.serve: cannot import {module_name!r}: {e!r}") from e
    cls = getattr(module, class_name, None)
    if cls is None:
        raise SystemExit(f"tidepool.serve: module {module_name!r} has no {class_name!r}")
    if not callable(getattr(cls, "choose", None)):
        raise SystemExit(f"tidepool.serve: {spec} has no method choose(self, view)")
    try:
        return cls(**options)
    except Exception as e:
        traceback.print_exc(file=sys.stderr)
        raise SystemExit(f"tidepool.serve: {spec}(**{options!r}) failed: {e!r}") from e


def version_of(planner: Any, spec: str) -> Optional[str]:
    """The planner's ``version``, else its module's ``__version__``, as text."""
    v = getattr(planner, "version", None)
    if v is None:
        v = getattr(sys.modules.get(spec.partition(":")[0]), "__version__", None)
    return None if v is None else str(v)


def cell_of(answer: Any) -> tuple:
    """``(col, row)`` from what ``choose`` returned, or ValueError saying what it was."""
    try:
        col, row = answer
        return operator.index(col), operator.index(row)
    except (TypeError, ValueError):
        raise ValueError(f"choose returned {answer!r}, not (col, row) as two integers") from None


def serve(spec: str, options: dict, lines=sys.stdin, out=sys.stdout) -> None:
    """Answers the protocol's messages from ``lines`` on ``out`` until ``lines`` ends."""
    planner = load(spec, options)

    def send(message: dict) -> None:
        out.write(json.dumps(message) + "\n")
        out.flush()

    for line in lines:
        # A view line is parsed once, by View.from_json (Tidepool writes its type first).
        kind = "view" if line.startswith('{"type":"view"') else json.loads(line).get("type")
        if kind == "hello":
            send(
                {
                    "type": "hello",
                    "name": str(getattr(planner, "name", spec)),
                    "version": version_of(planner, spec),
                    "options": options or None,
                }
            )
        elif kind == "view":
            try:
                col, row = cell_of(planner.choose(View.from_json(line)))
                send({"type": "waypoint", "col": col, "row": row})
            except Exception as e:
                traceback.print_exc(file=sys.stderr)
                send({"type": "error", "message": f"{type(e).__name__}: {e}"})
        else:
            send({"type": "error", "message": f"tidepool.serve: unknown message type {kind!r}"})


def main(argv: Optional[Sequence[str]] = None) -> None:
    """``python -m tidepool.serve MODULE:CLASS [OPTIONS_JSON]``."""
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) not in (1, 2):
        raise SystemExit("usage: python -m tidepool.serve MODULE:CLASS ['{\"option\": value}']")
    options = json.loads(args[1]) if len(args) == 2 and args[1] else {}
    if not isinstance(options, dict):
        raise SystemExit(f"tidepool.serve: the options are not a JSON object: {args[1]}")
    serve(args[0], options)


if __name__ == "__main__":
    main()
