"""Linear ``E``/``G`` ``VALUE={...}`` sources (``VOL=``, ``CUR=``) mean here what they mean to
ngspice-39 (the same deck run by both), and equal the closed form; non-linear ones are
refused naming the line."""
from __future__ import annotations

import numpy as np
import pytest

from analyzer.circuit.linear_expr import linear_form
from analyzer.circuit.netlist import parse
from analyzer.cli import main
from analyzer.errors import NetlistError
from ngspice_run import against_ngspice

#: made up: a divider a-b-c sensed by V2 and every linear form read from it
DECK = """value sources
.param k=2
.func half(x) = {{x/2}}
V1 a 0 AC 1 {phase}
R1 a b 1k
R2 b 0 3k
V2 b c 0
R3 c 0 2k
E1 e1 0 VALUE={{k*V(a,b)}}
R4 e1 0 1k
E2 e2 0 VALUE={{V(a) - 3*V(b) + 1 + 500*I(V2)}}
R5 e2 0 1k
G1 0 g1 VALUE={{0.5m*V(a,b)}}
R6 g1 0 1k
G2 0 g2 cur='half(V(b)) * 1m - 2m*I(V2)*1k'
R7 g2 0 1k
E3 e3 0 vol='3*V(b)'
C8 e3 0 1u
R8 e3 0 1k
.subckt amp in out
E1 out 0 VALUE={{10*V(in) - V(out, 0)*0}}
.ends
X1 b xo amp
R9 xo 0 1k
E4 e4 0 VALUE={{4}}
R10 e4 0 1k
.ac dec 3 100 10k
.end
"""


@pytest.mark.parametrize("phase", [0, 30])
def test_linear_value_sources_as_ngspice(tmp_path, phase):
    v = against_ngspice(tmp_path, DECK.format(phase=phase), ["e1", "e2", "g1", "g2", "e3", "xo", "e4"])
    src = np.exp(1j * np.deg2rad(phase))
    vb = src * 3e3 * 2e3 / 5e3 / (1e3 + 1.2e3)  # R2 || R3 = 1.2k under R1
    iv2 = vb / 2e3
    np.testing.assert_allclose(v["e1"], 2 * (src - vb), rtol=1e-14)
    np.testing.assert_allclose(v["e2"], src - 3 * vb + 500 * iv2, rtol=1e-14)  # the constant 1 is DC
    np.testing.assert_allclose(v["g1"], 0.5e-3 * (src - vb) * 1e3, rtol=1e-14)  # into g1 from 0
    np.testing.assert_allclose(v["g2"], (vb / 2 * 1e-3 - 2 * iv2) * 1e3, rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(v["e3"], 3 * vb, rtol=1e-14)
    np.testing.assert_allclose(v["xo"], 10 * vb, rtol=1e-14)
    assert np.all(v["e4"] == 0)  # a constant: 0 V in AC


def test_linear_form_terms():
    c, t = linear_form("2*V(a,b) - V(c)/4 + 3*I(V1) + 1 - (V(a,b))", {})
    assert c == 1.0 and t == {("v", "a", "b"): 1.0, ("v", "c", "0"): -0.25, ("i", "v1"): 3.0}


@pytest.mark.parametrize("expr, fragment", [
    ("V(a)*V(a)", "a product of two signals is not linear"),
    ("sqrt(V(a))", "sqrt() of a signal is not linear"),
    ("2^V(a)", "'^' of a signal is not linear"),
    ("1/V(a)", "division by a signal is not linear"),
    ("V(a,b,c)", "expected V(node) or V(node1, node2)"),
    ("I(V1,V2)", "expected I(Vname)"),
    ("V(a)/0", "division by zero"),
])
def test_nonlinear_value_is_refused_naming_the_line(tmp_path, capsys, expr, fragment):
    deck = tmp_path / "nl.cir"
    deck.write_text(f"nl\nV1 a 0 AC 1\nR1 a 0 1k\nE1 b 0 VALUE={{{expr}}}\nR2 b 0 1k\n.ac lin 1 100 100\n.end\n")
    assert main(["sweep", str(deck)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"{deck}:4: E1: ") and fragment in err and "\n" not in err


def test_the_constant_term_is_noted(tmp_path, capsys):
    deck = tmp_path / "k.cir"
    deck.write_text("k\nV1 a 0 AC 1\nR1 a b 1k\nE1 b 0 VALUE={V(a)/2 + 5}\n.ac lin 1 100 100\n.end\n")
    assert main(["sweep", str(deck), "--probe", "vr(b)"]) == 0
    out = capsys.readouterr()
    assert f"{deck}:4: note: E1: the constant term 5.0 of VALUE= is a DC offset" in out.err
    assert float(out.out.splitlines()[1].split(",")[1]) == 0.5


@pytest.mark.parametrize("line, fragment", [
    ("E1 b 0 VALUE=2*V(a)", "expected 'Ename n+ n- VALUE={expression}'"),
    ("E1 b 0 cur={V(a)}", "CUR controlled sources are not supported"),
    ("G1 b 0 vol={V(a)}", "VOL controlled sources are not supported"),
])
def test_value_form_errors(line, fragment):
    with pytest.raises(NetlistError) as info:
        parse(f"t\nV1 a 0 AC 1\nR1 a 0 1\n{line}\nR2 b 0 1\n")
    assert fragment in info.value.message and info.value.location.line == 4
