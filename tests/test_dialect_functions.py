"""``.func``, ``.global`` and ``.lib FILE SECTION`` mean here what they mean to ngspice-39:
each deck (made up) is run by ngspice and by the package, the node voltages compared, and
each compared with its closed form too."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from analyzer.analysis.sweep import sweep
from analyzer.circuit.netlist import parse, parse_file
from analyzer.errors import NetlistError
from ngspice_run import against_ngspice, read_binary_raw, run


def _against_ngspice(tmp_path: Path, deck: str, nodes: list[str]) -> dict[str, complex]:
    """The node voltages at the deck's first frequency, after checking ngspice's agree."""
    return {n: complex(v[0]) for n, v in against_ngspice(tmp_path, deck, nodes).items()}


FUNC_DECK = """functions
.func par(a,b) = {a*b/(a+b)}
.func twice(x) {2*x}
.func three(x) 'x*3'
.func kilo() = {1k}
.param r0 = {twice(500)}
V1 in 0 AC 1
R1 in out {par(r0, twice(r0))}
R2 out 0 {three(kilo())}
X1 out s
.subckt s a
.func twice(x) {4*x}
R1 a 0 {twice(1k)}
.ends
.ac lin 1 100 100
.end
"""


def test_func_as_ngspice(tmp_path):
    v = _against_ngspice(tmp_path, FUNC_DECK, ["out"])
    r1 = 1e3 * 2e3 / 3e3  # par(1k, 2k)
    load = 1 / (1 / 3e3 + 1 / 4e3)  # three(1k) beside the subcircuit's own twice(1k) = 4k
    assert v["out"] == pytest.approx(load / (load + r1), rel=1e-15)


@pytest.mark.parametrize("deck, fragment", [
    ("t\n.func sqrt(x) {x}\nR1 a 0 1\n", "built-in function"),
    ("t\n.func f(x,x) {x}\nR1 a 0 1\n", "argument is named twice"),
    ("t\n.func f(x) {x}\n.func f(y) {y}\nR1 a 0 1\n", "defined twice"),
    ("t\n.func f(x) {x}\nR1 a 0 {f(1,2)}\n", "f() takes 1 argument, got 2"),
    ("t\n.func f(x) {f(x)}\nR1 a 0 {f(1)}\n", "nested more than"),
    ("t\n.func f(x)\nR1 a 0 1\n", "expected '.func name"),
    ("t\n.func f(x) = {x+}\nR1 a 0 {f(1)}\n", "syntax error"),
])
def test_func_errors(deck, fragment):
    with pytest.raises(NetlistError, match=None) as info:
        parse(deck, "d.cir")
    assert fragment in info.value.message
    assert info.value.location is not None and info.value.location.file == "d.cir"


GLOBAL_DECK = """globals
.global vcc
V1 vcc 0 AC 1
.subckt half a
R1 vcc a 1k
R2 a mid 1k
R3 mid 0 2k
.ends
X1 o1 half
X2 o2 half
R9 o1 o2 500
.ac lin 1 100 100
.end
"""


def test_global_as_ngspice(tmp_path):
    v = _against_ngspice(tmp_path, GLOBAL_DECK, ["o1", "x1.mid", "o2"])
    assert v["o1"] == pytest.approx(0.75, rel=1e-15) and v["x1.mid"] == pytest.approx(0.5, rel=1e-15)
    # without .global each instance's vcc is its own (floating) node
    local = parse(GLOBAL_DECK.replace(".global vcc\n", ""))
    assert {"x1.vcc", "x2.vcc"} <= set(local.nodes)


@pytest.mark.parametrize("deck, fragment", [
    ("t\n.subckt s a\n.global b\nR1 a b 1\n.ends\nX1 n s\n", ".global inside a .subckt"),
    ("t\n.global a\n.subckt s a\nR1 a 0 1\n.ends\nX1 n s\n", "port 'a' is a .global node"),
    ("t\n.global\nR1 a 0 1\n", ".global needs node names"),
])
def test_global_errors(deck, fragment):
    with pytest.raises(NetlistError) as info:
        parse(deck)
    assert fragment in info.value.message


LIB_DECK = """library
V1 in 0 AC 1
.lib libs/models.lib {corner}
R2 out 0 1k
.ac lin 2 100 1000
.end
"""


def _write_libs(tmp_path: Path) -> None:
    (tmp_path / "libs").mkdir()
    (tmp_path / "libs" / "models.lib").write_text(
        "* two corners\n.lib fast\nR1 in out 500\n.lib other.lib extra\n.endl fast\n"
        ".LIB Slow\nR1 in out 2k\n.endl\n")
    # a .lib inside a library file is relative to that file, as ngspice reads it
    (tmp_path / "libs" / "other.lib").write_text(".lib extra\nC1 out 0 1u\n.endl\n")


@pytest.mark.parametrize("corner, r1, c1", [("fast", 500.0, 1e-6), ("SLOW", 2e3, 0.0)])
def test_lib_sections_as_ngspice(tmp_path, corner, r1, c1):
    _write_libs(tmp_path)
    deck = LIB_DECK.format(corner=corner)
    run(deck, tmp_path, "-r", "ng.raw")
    names, data = read_binary_raw((tmp_path / "ng.raw").read_bytes())
    result = sweep(parse_file(tmp_path / "deck.cir"), data[:, 0].real)
    w = 2 * np.pi * data[:, 0].real
    load = 1 / (1 / 1e3 + 1j * w * c1)
    np.testing.assert_allclose(result.voltage("out"), load / (load + r1), rtol=1e-14)
    np.testing.assert_allclose(result.voltage("out"), data[:, names.index("v(out)")], rtol=1e-12)


def test_lib_errors_name_the_line(tmp_path):
    _write_libs(tmp_path)
    (tmp_path / "deck.cir").write_text(LIB_DECK.format(corner="typical"))
    with pytest.raises(NetlistError) as info:
        parse_file(tmp_path / "deck.cir")
    assert "no section 'typical'" in info.value.message and info.value.location.line == 3
    (tmp_path / "libs" / "models.lib").write_text(".lib fast\nR1 in out 500 oops\n.endl\n")
    (tmp_path / "deck.cir").write_text(LIB_DECK.format(corner="fast"))
    with pytest.raises(NetlistError) as info:
        parse_file(tmp_path / "deck.cir")
    assert info.value.location.file.endswith("models.lib") and info.value.location.line == 2
    (tmp_path / "libs" / "models.lib").write_text(".lib fast\n.lib models.lib fast\n.endl\n")
    with pytest.raises(NetlistError, match=".lib cycle"):
        parse_file(tmp_path / "deck.cir")


def test_lib_obeys_restrict_includes(tmp_path, capsys):
    from analyzer.cli import main

    _write_libs(tmp_path)
    (tmp_path / "decks").mkdir()
    deck = tmp_path / "decks" / "d.cir"
    deck.write_text(LIB_DECK.format(corner="slow").replace("libs/", "../libs/"))
    assert main(["sweep", str(deck), "--restrict-includes"]) == 2
    assert f"{deck}:3: .lib '../libs/models.lib'" in capsys.readouterr().err
    assert main(["sweep", str(deck)]) == 0
