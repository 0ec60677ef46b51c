"""Tests of the safe expression evaluator (analyzer.circuit.expr)."""
from __future__ import annotations

import builtins
import math

import pytest

from analyzer.errors import NetlistError
from analyzer.circuit.expr import evaluate


@pytest.mark.parametrize(
    "text, value",
    [
        ("1+2*3", 7.0),
        ("(1+2)*3", 9.0),
        ("10-4-3", 3.0),  # left-associative
        ("24/4/2", 3.0),
        ("2**3**2", 64.0),  # left-associative power, as ngspice-39 ((2^3)^2; Python says 512)
        ("2^3^2", 64.0),
        ("-2**2", -4.0),  # power binds tighter than unary minus
        ("(-2)**2", 4.0),
        ("2**-1", 0.5),
        ("2^-1", 0.5),
        ("-+-3", 3.0),
        ("- 3 * 2", -6.0),
        ("2*-3", -6.0),
        ("1e3", 1000.0),
        ("1.5e-3*2", 3e-3),
        (".5", 0.5),
        ("2k*3", 6000.0),  # SPICE suffixes inside expressions
        ("1meg/1k", 1000.0),
        ("0.183uF", 0.183e-6),
        ("3.3nH", 3.3e-9),
        ("pi", math.pi),
        ("PI/2", math.pi / 2),
        ("sqrt(16)", 4.0),
        ("exp(0)", 1.0),
        ("log(exp(2))", 2.0),  # log is natural, as in ngspice
        ("ln(1)", 0.0),
        ("log10(1000)", 3.0),
        ("sin(0)+cos(0)", 1.0),
        ("tan(0)", 0.0),
        ("atan(1)*4", math.pi),
        ("abs(-3)", 3.0),
        ("min(3, 1, 2)", 1.0),
        ("max(3, 1, 2)", 3.0),
        ("max(-1)", -1.0),
        ("pow(2, 10)", 1024.0),
        ("SQRT(4)", 2.0),  # function names are case-insensitive
        ("  1 +\t2 ", 3.0),
    ],
)
def test_values(text: str, value: float) -> None:
    assert evaluate(text, {}) == pytest.approx(value, rel=1e-15, abs=1e-300)


def test_parameters_case_insensitive() -> None:
    params = {"lam": 2e-9, "Nu": 100.0, "TAU": 26.25}
    assert evaluate("TAU**2/(Lam*nu^2)", params) == pytest.approx(26.25**2 / (2e-9 * 1e4))
    assert evaluate("tau", params) == 26.25


def test_full_precision() -> None:
    assert evaluate("1/3", {}) == 1 / 3
    assert evaluate("2e-9*3.49*26.25", {}) == 2e-9 * 3.49 * 26.25


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("x+1", "undefined parameter 'x'"),
        ("1/0", "division by zero"),
        ("1/(2-2)", "division by zero"),
        ("0**-1", "division by zero"),
        ("foo(1)", "unknown function 'foo'"),
        ("1+", "syntax error at column 3"),
        ("(1", "expected ')'"),
        ("1 2", "syntax error at column 3"),
        ("", "empty expression"),
        ("2*)", "syntax error at column 3"),
        ("sqrt(-1)", "math error in sqrt"),
        ("log(0)", "math error in log"),
        ("exp(1000)", "math error in exp"),
        ("10**400", "overflow"),
        ("(-8)**(1/3)", "not a real number"),
        ("pow(1)", "pow() takes 2 arguments"),
        ("sqrt(1, 2)", "sqrt() takes 1 argument"),
        ("min()", "min() takes at least 1 argument"),
        ("1 $ 2", "unexpected character '$'"),
        ("pi(2)", "unknown function 'pi'"),
    ],
)
def test_errors(text: str, fragment: str) -> None:
    with pytest.raises(NetlistError) as info:
        evaluate(text, {})
    assert fragment in str(info.value)
    assert info.value.location is None  # the netlist parser adds the location


@pytest.mark.parametrize(
    "text",
    [
        "__import__('os')",
        "__import__(\"os\").system(\"true\")",
        "().__class__",
        "os.system",
        "[1][0]",
        "lambda: 1",
        "1 if 1 else 2",
        "a; b",
    ],
)
def test_python_is_not_evaluated(text: str) -> None:
    with pytest.raises(NetlistError, match="syntax error|unknown function|undefined parameter"):
        evaluate(text, {"a": 1.0, "b": 2.0, "os": 1.0})


def test_import_is_syntax_error_at_quote() -> None:
    with pytest.raises(NetlistError, match=r"syntax error at column 12"):
        evaluate("__import__('os')", {})


def test_does_not_use_eval(monkeypatch: pytest.MonkeyPatch) -> None:
    def forbidden(*args, **kwargs):
        raise AssertionError("eval/exec/compile must not be used")

    for name in ("eval", "exec", "compile"):
        monkeypatch.setattr(builtins, name, forbidden)
    assert evaluate("sqrt(a)*2^3 + max(1, 2)", {"a": 4.0}) == 18.0
