"""The package's surface: every public item has a docstring and a type stub, the wheel is
the installed one and carries its typing marker."""

import ast
import inspect
from pathlib import Path

import tidepool
from tidepool import _native

PACKAGE = Path(tidepool.__file__).parent


def stub_names():
    """Top-level names of _native.pyi, and each class's members."""
    tree = ast.parse((PACKAGE / "_native.pyi").read_text())
    top, members = set(), {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            top.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            top.update(t.id for t in targets if isinstance(t, ast.Name))
        if isinstance(node, ast.ClassDef):
            members[node.name] = {
                n.name for n in node.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
            }
    return top, members


def public(obj):
    return [n for n in dir(obj) if not n.startswith("_")]


def test_the_package_is_the_installed_wheel_with_its_typing_marker():
    assert "site-packages" in str(PACKAGE)
    assert (PACKAGE / "py.typed").exists()
    assert _native.__file__.endswith(".so")


def test_every_public_item_is_exported_documented_and_stubbed():
    top, members = stub_names()
    assert sorted(tidepool.__all__) == sorted(public(_native) + ["__version__"])
    for name in tidepool.__all__:
        if name == "__version__":
            continue
        obj = getattr(tidepool, name)
        assert name in top, f"{name} has no stub"
        assert inspect.getdoc(obj), f"{name} has no docstring"
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for m in public(obj):
                assert m in members[name], f"{name}.{m} has no stub"
                assert inspect.getdoc(getattr(obj, m)), f"{name}.{m} has no docstring"


def test_errors_are_one_family():
    assert issubclass(tidepool.InvalidInputError, tidepool.TidepoolError)
    assert issubclass(tidepool.InvalidInputError, ValueError)
    assert issubclass(tidepool.PlannerError, tidepool.TidepoolError)
    assert issubclass(tidepool.TidepoolError, Exception)
