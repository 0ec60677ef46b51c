"""The short public API: ``from analyzer import Circuit, sweep, find_resonances, load_model,
solve_modes, study`` (plus the errors), each documented with an example that runs."""
from __future__ import annotations

import doctest
from pathlib import Path

import pytest

import analyzer

ROOT = Path(__file__).resolve().parents[1]
PUBLIC = ["Circuit", "sweep", "find_resonances", "load_model", "solve_modes", "study"]
ERRORS = ["AnalyzerError", "NetlistError", "ModelError", "TopologyError", "SingularCircuitError"]


def test_public_names_import_from_the_package():
    from analyzer import Circuit, find_resonances, load_model, solve_modes, sweep  # noqa: F401

    for name in PUBLIC + ERRORS:
        assert name in analyzer.__all__ and getattr(analyzer, name) is not None
    assert issubclass(analyzer.NetlistError, analyzer.AnalyzerError)


@pytest.mark.parametrize("name", PUBLIC)
def test_each_public_name_has_a_working_example(name, monkeypatch):
    monkeypatch.chdir(ROOT)  # the examples read the shipped models
    obj = getattr(analyzer, name)
    assert obj.__doc__ and "Example" in obj.__doc__
    finder = doctest.DocTestFinder(recurse=False)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    tests = finder.find(obj, name, globs={})
    assert tests and tests[0].examples, f"{name}: no doctest examples"
    for t in tests:
        runner.run(t)
    assert runner.failures == 0, f"{name}: {runner.failures} failing example(s)"


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError):
        analyzer.no_such_thing  # noqa: B018
