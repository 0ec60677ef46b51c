"""Tests of the SPICE-dialect parser and writer (analyzer.circuit.netlist)."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from analyzer.circuit import (
    AcSpec, CCCS, CCVS, Capacitor, Circuit, Coupling, CurrentSource, IdealTransformer,
    Inductor, Resistor, VCCS, VCVS, VoltageSource,
)
from analyzer.errors import Location, NetlistError
from analyzer.circuit.netlist import parse, parse_file, parse_value, write

NETLISTS = Path(__file__).resolve().parent.parent / "netlists"


def err(text: str, filename: str | None = None) -> NetlistError:
    with pytest.raises(NetlistError) as info:
        parse(text, filename)
    return info.value


# ---------------------------------------------------------------------------
# values


@pytest.mark.parametrize(
    "token, value",
    [
        ("1", 1.0), ("-2.5e3", -2500.0), ("+4", 4.0), (".5", 0.5), ("5.", 5.0),
        ("1t", 1e12), ("1T", 1e12), ("1g", 1e9), ("1meg", 1e6), ("1MEG", 1e6), ("10Meg", 1e7),
        ("1k", 1e3), ("1K", 1e3), ("1m", 1e-3), ("1M", 1e-3),  # M is milli, as in SPICE
        ("1u", 1e-6), ("1µ", 1e-6), ("1n", 1e-9), ("1p", 1e-12), ("1f", 1e-15),
        ("1mil", 25.4e-6), ("2MIL", 50.8e-6),
        ("0.183uF", 0.183e-6), ("9.099H", 9.099), ("1kohm", 1e3), ("3.3nH", 3.3e-9),
        ("1e-6", 1e-6), ("1E-6", 1e-6), ("1e3k", 1e6), ("10mH", 10e-3), ("1uF", 1e-6),
        ("5V", 5.0), ("1A", 1.0), ("100Hz", 100.0), ("1megohm", 1e6), ("2.2kΩ", 2200.0),
        # SPICE: a lone F is femto, so "1e-6F" is 1e-21 (NOT a microfarad)
        ("1e-6F", 1e-21), ("1F", 1e-15),
    ],
)
def test_parse_value(token: str, value: float) -> None:
    assert parse_value(token) == pytest.approx(value, rel=1e-15)


def test_parse_value_correctly_rounded() -> None:
    assert parse_value("0.183u") == 0.183e-6
    assert parse_value("0.1") == 0.1
    assert parse_value(repr(1 / 3)) == 1 / 3


@pytest.mark.parametrize("token", ["abc", "", "-", "1.2.3", "k1", "1k2", "1e", "{1}", "1/2", "--1"])
def test_parse_value_invalid(token: str) -> None:
    if token == "1e":  # "e" is just an ignored unit letter
        assert parse_value(token) == 1.0
        return
    with pytest.raises(NetlistError, match="invalid number"):
        parse_value(token)


# ---------------------------------------------------------------------------
# lines, comments, continuations


def test_title_comments_and_end() -> None:
    c = parse(
        "R1 a 0 1k is the title, not an element\n"
        "* a comment\n"
        "   * an indented comment\n"
        "R1 a 0 1k ; semicolon comment\n"
        "C1 a 0 1u $ dollar comment\n"
        "L1 a 0 1m $\n"
        "\n"
        "V1 a$b 0 AC 1\n"  # '$' not followed by a blank is part of the name
        ".end\n"
        "this is ignored\n"
    )
    assert c.title == "R1 a 0 1k is the title, not an element"
    assert [e.name for e in c] == ["R1", "C1", "L1", "V1"]
    assert c["V1"].n1 == "a$b"


def test_continuation_lines() -> None:
    c = parse("t\nV1 in 0\n* comment between\n+ DC 1\n\n+ AC 2 45\nR1 in 0\n+ 50\n")
    v = c["V1"]
    assert (v.dc, v.ac, v.phase) == (1.0, 2.0, 45.0)
    assert v.location == Location(None, 2)
    assert c["R1"].location == Location(None, 7)


def test_error_on_continued_line_reports_first_physical_line() -> None:
    e = err("title\nR0 a 0 1\n\nR1 a\n+ b\n+ -5\n", "deck.cir")
    assert e.location == Location("deck.cir", 4)
    assert "R1" in e.message and "resistance" in e.message
    assert str(e).startswith("deck.cir:4: ")


def test_error_in_expression_on_continuation() -> None:
    e = err("t\nC1 a 0\n+ {1/0}\n")
    assert e.location == Location(None, 2) and "division by zero" in e.message


def test_continuation_without_line() -> None:
    e = err("t\n+ R1 a 0 1\n")
    assert e.location.line == 2 and "continuation" in e.message


def test_case_insensitive() -> None:
    c = parse(
        "t\n.PARAM RVAL=2K\nr1 A GND {rval}\nl1 A b 1M\nL2 B 0 1m\nk1 L1 l2 0.5\n"
        ".SUBCKT Sec X Y\nCx x y 1u\n.ENDS SEC\nXa A b sec\n.AC DEC 10 1 1K\n"
    )
    assert c["R1"].n1 == "a" and c["R1"].n2 == "0" and c["r1"].value == 2000.0
    assert c["L1"].value == 1e-3
    assert c["K1"].mutual == pytest.approx(0.5e-3)
    assert c["C.Xa.Cx"].nodes == ("a", "b")
    assert c.ac == AcSpec("dec", 10, 1.0, 1000.0)


def test_element_locations() -> None:
    c = parse("t\n\nR1 a 0 1\nC1 a 0 1\n", "x.cir")
    assert c["R1"].location == Location("x.cir", 3)
    assert c["C1"].location == Location("x.cir", 4)


def test_duplicate_name_has_location() -> None:
    e = err("t\nR1 a 0 1\nr1 b 0 2\n", "d.cir")
    assert e.location == Location("d.cir", 3) and "duplicate" in e.message and "d.cir:2" in e.message


def test_reference_errors_have_location() -> None:
    e = err("t\nL1 a 0 1m\nK1 L1 L9 0.5\n", "k.cir")
    assert e.location == Location("k.cir", 3) and "L9" in e.message
    e = err("t\nR1 a 0 1\nF1 a 0 R1 2\n", "f.cir")
    assert e.location == Location("f.cir", 3) and "not a voltage source" in e.message


# ---------------------------------------------------------------------------
# elements


def test_all_element_kinds() -> None:
    c = parse(
        "kinds\n"
        "R1 a 0 1k\nC1 a 0 1u\nL1 a b 1m\nL2 b 0 2m\nK1 L1 L2 0.9\n"
        "V1 a 0 DC 1 AC 2 30\nV2 b 0 5\nV3 c 0\nV4 c 0 AC\nV5 c 0 AC 3\nV6 c 0 AC 1 DC 2\n"
        "V7 c 0 SIN(0 1 1k) AC 1\nV8 c 0 DC 1 PULSE (0 1 0 1n 1n 1u 2u)\n"
        "I1 0 a AC 1\n"
        "E1 o 0 a b 10\nG1 o 0 a b 1m\nF1 o 0 V1 2\nH1 o 0 V2 50\n"
        "N1 p 0 s 0 3\nN2 p 0 s 0 ratio=0.5\nN3 p 0 s 0 ratio = -2\n"
    )
    assert c["R1"] == Resistor("R1", "a", "0", 1000.0)
    assert c["C1"] == Capacitor("C1", "a", "0", 1e-6)
    assert c["L1"] == Inductor("L1", "a", "b", 1e-3)
    assert c["K1"] == Coupling("K1", "L1", "L2", 0.9)
    assert c["K1"].mutual == pytest.approx(0.9 * math.sqrt(2e-6))
    assert c["V1"] == VoltageSource("V1", "a", "0", 1.0, 2.0, 30.0)
    assert c["V2"] == VoltageSource("V2", "b", "0", 5.0, 0.0, 0.0)
    assert c["V3"] == VoltageSource("V3", "c", "0", 0.0, 0.0, 0.0)
    assert c["V4"] == VoltageSource("V4", "c", "0", 0.0, 1.0, 0.0)  # AC alone = magnitude 1
    assert c["V5"].ac == 3.0
    assert (c["V6"].dc, c["V6"].ac) == (2.0, 1.0)
    assert (c["V7"].dc, c["V7"].ac) == (0.0, 1.0)
    assert (c["V8"].dc, c["V8"].ac) == (1.0, 0.0)
    assert c["I1"] == CurrentSource("I1", "0", "a", 0.0, 1.0, 0.0)
    assert c["E1"] == VCVS("E1", "o", "0", "a", "b", 10.0)
    assert c["G1"] == VCCS("G1", "o", "0", "a", "b", 1e-3)
    assert c["F1"] == CCCS("F1", "o", "0", "V1", 2.0)
    assert c["H1"] == CCVS("H1", "o", "0", "V2", 50.0)
    assert c["N1"] == IdealTransformer("N1", "p", "0", "s", "0", 3.0)
    assert c["N2"].ratio == 0.5
    assert c["N3"].ratio == -2.0


@pytest.mark.parametrize(
    "line, fragment",
    [
        ("R1 a 0", "too few fields"),
        ("R1 a 0 1k ic=0", "unknown keyword 'ic'"),  # (IC= is a C and L keyword)
        ("L1 a 0 1m ic=x", "IC: expected a number"),
        ("R1 a 0 1k r=2k", "resistance is given twice"),
        ("C1 a 0 c=1u capacitance=2u", "capacitance is given twice"),
        ("R1 a 0 tc1=0.01", "too few fields"),
        ("R1 a 0 1k tc1=0.01", "tc1= is not supported (temperature coefficients"),
        ("C1 a 0 1u m=2", "m= is not supported"),
        ("R1 a 0 2k ac=4k", "ac= is not supported"),
        ("L1 a 0 1m nt=3", "unknown keyword 'nt'"),
        ("C1 a 0 1u 2u", "unexpected '2u'"),
        ("R1 a 0 rval", "use {rval} for a parameter"),
        ("R1 a 0 0", "resistance must be a positive number"),
        ("C1 a 0 -1u", "capacitance must be a positive number"),
        ("K1 L1 L2 1.5", "0 < |k| <= 1"),
        ("V1 a 0 DC", "DC needs a value"),
        ("V1 a 0 AC 1 0 7", "unexpected '7'"),
        ("V1 a 0 AC 1 AC 2", "repeated 'AC 2'"),
        ("V1 a 0 DISTOF1 1", "unexpected 'DISTOF1 1'"),
        ("V1 a 0 SIN", "SIN needs '(...)'"),
        ("V1 a", "too few fields"),
        ("E1 a 0 b", "too few fields"),
        ("E1 a 0 POLY(1) b 0 1 2", "POLY controlled sources are not supported"),
        ("G1 a 0 value={v(b)*v(b)}", "G1: a product of two signals is not linear in node voltages"),
        ("F1 a 0 V1", "too few fields"),
        ("N1 p 0 s 0", "too few fields"),
        ("N1 p 0 s 0 0", "turns ratio must be non-zero"),
        ("N1 p 0 s 0 1 2", "unexpected '2'"),
        ("R1 a 0 {1/0}", "division by zero"),
        ("R1 a 0 {undefined_p}", "undefined parameter 'undefined_p'"),
        ("R1 a 0 {1+}", "syntax error"),
        ("R1 a 0 {1", "unterminated '{'"),
        ("R1 a 0 {__import__('os')}", "syntax error"),
        ("V1 a 0 SIN(0 1", "unbalanced '('"),
    ],
)
def test_element_errors(line: str, fragment: str) -> None:
    e = err(f"title\n* comment\n{line}\n", "e.cir")
    assert fragment in e.message
    assert e.location == Location("e.cir", 3)


@pytest.mark.parametrize(
    "line, fragment",
    [
        ("D1 a 0 dmod", "D1: diode (D) elements are non-linear and not supported in AC analysis"),
        ("Q1 c b e qmod", "Q1: bipolar transistor (Q) elements are non-linear"),
        ("M1 d g s b nmos", "M1: MOSFET (M) elements are non-linear"),
        ("J1 d g s jmod", "JFET (J)"),
        ("Z1 d g s zmod", "MESFET (Z)"),
        ("B1 a 0 V={v(b)**2}", "behavioural source (B)"),
        ("S1 a 0 c 0 smod", "voltage-controlled switch (S)"),
        ("W1 a 0 V1 wmod", "current-controlled switch (W)"),
        ("A1 a 0 amod", "XSPICE code model (A)"),
        ("T1 a 0 b 0 z0=50 td=1n", "T1: lossless transmission line (T) elements are not supported"),
        ("O1 a 0 b 0 lmod", "lossy transmission line (O)"),
        ("U1 a b 0 umod l=1", "uniform RC line (U)"),
        ("Y1 a 0 b 0 ymod", "transmission line (Y)"),
        ("P1 a 0 b 0 pmod", "coupled multiconductor line (P)"),
        ("Q7x", "Q7x: bipolar transistor"),
        ("%1 a 0 1", "unknown element type '%'"),
        ("1R a 0 1", "unknown element type '1'"),
    ],
)
def test_unsupported_elements(line: str, fragment: str) -> None:
    e = err(f"title\n{line}\n", "u.cir")
    assert fragment in e.message
    assert e.location == Location("u.cir", 2)


# ---------------------------------------------------------------------------
# dot-commands


def test_ignored_dot_commands_and_control_block() -> None:
    c = parse(
        "t\n.options reltol=1e-6\n.option noacct\n.op\n.tran 1n 1u\n.dc V1 0 1 0.1\n"
        ".print ac v(a)\n.plot ac vdb(a)\n.probe\n.save all\n.temp 27\n.meas ac x max v(a)\n"
        ".model dmod D(is=1e-14)\n.ic v(a)=0\n.nodeset v(a)=0\n"
        ".control\nrun\nlet x = v(a)\n* a comment\nwrdata out.txt v(a)\n.endc\n"
        "R1 a 0 1\n"
    )
    assert [e.name for e in c] == ["R1"]
    # each ignored kind is named once (a note the CLI prints), the .control block silently
    notes = [(loc.line, text.split(":")[0]) for loc, text in c.parse_notes]
    assert notes == [(2, ".options reltol"), (3, ".option noacct"), (4, ".op"), (5, ".tran"), (6, ".dc"),
                     (7, ".print"), (8, ".plot"), (9, ".probe"), (10, ".save"), (11, ".temp"),
                     (13, ".model"), (14, ".ic"), (15, ".nodeset")]
    # .meas is kept for the commands that run it (they name it on stderr when they do not)
    assert [(loc.line, text) for loc, text in c.measures] == [(12, ".meas ac x max v(a)")]
    assert all("accepted and ignored" in text for _, text in c.parse_notes)


@pytest.mark.parametrize(
    "text, line, fragment",
    [
        ("t\nR1 a 0 1\n.foo bar\n", 3, "unsupported dot-command .foo"),
        ("t\n.noise v(a) V1 dec 10 1 1k\n", 2, "unsupported dot-command .noise"),
        ("t\n.lib tt\n", 2, ".lib: a section definition outside a library file"),
        ("t\n.lib a.lib tt extra\n", 2, "expected '.lib FILE SECTION'"),
        ("t\nR1 a 0 1\n.endl\n", 3, ".endl outside a .lib section"),
        ("t\n.control\nrun\n", 2, ".control block without .endc"),
        ("t\n.endc\n", 2, ".endc without .control"),
    ],
)
def test_dot_command_errors(text: str, line: int, fragment: str) -> None:
    e = err(text)
    assert fragment in e.message and e.location.line == line


def test_title_command() -> None:
    assert parse("first\n.title The Real Title\nR1 a 0 1\n").title == "The Real Title"


def test_ac_line() -> None:
    c = parse("t\n.param n=5\n.ac OCT {2*n} 10 1k\n", "a.cir")
    assert c.ac == AcSpec("oct", 10, 10.0, 1000.0)
    assert c.ac.location == Location("a.cir", 3)
    assert parse("t\n.ac lin 1 0 0\n").ac == AcSpec("lin", 1, 0.0, 0.0)


@pytest.mark.parametrize(
    "line, fragment",
    [
        (".ac dec 10 0 1k", "fstart must be > 0"),
        (".ac oct 10 -1 1k", "fstart must be > 0"),
        (".ac lin 10 -1 1k", "fstart must be >= 0"),
        (".ac dec 0 1 1k", "integer >= 1"),
        (".ac dec 2.5 1 1k", "integer >= 1"),
        (".ac dec 10 1k 1", "must be >= fstart"),
        (".ac log 10 1 1k", "spacing must be lin, dec or oct"),
        (".ac dec 10 1", "expected '.ac lin|dec|oct"),
        (".ac dec 10 1 1k 5", "expected '.ac lin|dec|oct"),
    ],
)
def test_ac_errors(line: str, fragment: str) -> None:
    e = err(f"t\nR1 a 0 1\n{line}\n")
    assert fragment in e.message and e.location.line == 3


def test_second_ac_is_an_error() -> None:
    e = err("t\n.ac dec 10 1 1k\n.ac lin 10 1 1k\n")
    assert "only one .ac" in e.message and e.location.line == 3


# ---------------------------------------------------------------------------
# parameters


def test_params() -> None:
    c = parse(
        "t\n"
        ".param a=2 b={a*3} c = {b + 1}\n"
        ".param d = 1k e=d*2 f={ sqrt( c ) }\n"  # bare expressions and spaces around '='
        ".param g=1u, h=2\n"
        "R1 x 0 {a}\nR2 x 0 {b}\nR3 x 0 {c}\nR4 x 0 {e}\nR5 x 0 {f}\nC1 x 0 {G*h}\n"
        "R6 x 0 'a*100'\n"
        "R7 x 0 {later}\n"  # elements see parameters defined further down
        ".param later=7\n"
    )
    values = [c[n].value for n in ("R1", "R2", "R3", "R4", "R5", "C1", "R6", "R7")]
    assert values == [2.0, 6.0, 7.0, 2000.0, math.sqrt(7.0), 2e-6, 200.0, 7.0]


def test_param_full_precision_and_redefinition() -> None:
    c = parse("t\n.param x={1/3}\nR1 a 0 {x}\n.param y=1\n.param y={y+1}\nR2 a 0 {y}\n")
    assert c["R1"].value == 1 / 3
    assert c["R2"].value == 2.0


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("t\n.param a={b}\n.param b=1\n", "undefined parameter 'b'"),  # params see earlier ones only
        ("t\n.param a\n", "expected name=value"),
        ("t\n.param a=\n", "expected name=value"),
        ("t\n.param 1a=2\n", "invalid parameter name '1a'"),
        ("t\n.param pi=3\n", "built-in constant"),
        ("t\n.param a={1/0}\n", "division by zero"),
        ("t\n.param\n", "expected name=value"),
    ],
)
def test_param_errors(text: str, fragment: str) -> None:
    e = err(text)
    assert fragment in e.message and e.location.line == 2


# ---------------------------------------------------------------------------
# subcircuits

SUBCKT_DECK = """subckt test
.param cdef=1u
.subckt cell in out params: c={cdef} l=1m
Lm0 in mid {l}
Cm0 mid 0 {c}
Rm0 mid out 1k
Vs out sense 0
Fm0 sense GND Vs 2
Km0 Lm0 Lx 0.5
Lx sense 0 1m
.ends cell
.subckt pair a b c=3u
.subckt inner p q
Ci p q 1p
.ends inner
X1 a m cell c={c}
X2 m b cell
Xi a b inner
.ends pair
X1 n1 n2 cell
X2 n2 n3 cell c=2u l={2*1m}
Xp n3 0 pair
Xq n3 n4 pair c=5u
"""


def test_subckt_flattening_names_and_nodes() -> None:
    c = parse(SUBCKT_DECK)
    names = [e.name for e in c]
    assert names[:7] == ["L.X1.Lm0", "C.X1.Cm0", "R.X1.Rm0", "V.X1.Vs", "F.X1.Fm0", "K.X1.Km0", "L.X1.Lx"]
    assert c["L.X1.Lm0"].nodes == ("n1", "x1.mid")
    assert c["R.X1.Rm0"].nodes == ("x1.mid", "n2")
    assert c["F.X1.Fm0"].nodes == ("x1.sense", "0")  # ground stays global
    # references inside the body are renamed with the elements
    assert c["F.X1.Fm0"].vsense == "V.X1.Vs"
    assert (c["K.X1.Km0"].inductor1, c["K.X1.Km0"].inductor2) == ("L.X1.Lm0", "L.X1.Lx")
    # nested instances
    assert c["C.Xp.X1.Cm0"].nodes == ("xp.x1.mid", "0")
    assert c["L.Xp.X2.Lm0"].nodes == ("xp.m", "xp.x2.mid")
    assert c["R.Xp.X2.Rm0"].nodes == ("xp.x2.mid", "0")
    assert c["F.Xp.X1.Fm0"].vsense == "V.Xp.X1.Vs"
    assert c["C.Xp.Xi.Ci"].nodes == ("n3", "0")


def test_subckt_parameters() -> None:
    c = parse(SUBCKT_DECK)
    assert c["C.X1.Cm0"].value == 1e-6  # default from a global parameter
    assert c["L.X1.Lm0"].value == 1e-3
    assert c["C.X2.Cm0"].value == 2e-6  # instance overrides
    assert c["L.X2.Lm0"].value == 2e-3
    assert c["C.Xp.X1.Cm0"].value == 3e-6  # passed down from pair's default
    assert c["C.Xp.X2.Cm0"].value == 1e-6
    assert c["C.Xq.X1.Cm0"].value == 5e-6  # pair's override passed down


def test_subckt_local_params_and_reference_to_top_level() -> None:
    c = parse(
        "t\n.param k=2\nVtop a 0 AC 1\n"
        ".subckt s x\n.param r2={2*r}\nR1 x 0 {r2}\nF1 x 0 Vtop {k}\n.ends\n"
        ".subckt t x params: r=1\nXs x s\n.ends\n"
        "X1 a t r=5\n"
    )
    assert c["R.X1.Xs.R1"].value == 10.0
    assert c["F.X1.Xs.F1"].vsense == "Vtop"  # not defined in the body: stays global


def test_nested_definition_is_local() -> None:
    e = err("t\n.subckt outer a\n.subckt inner b\nR1 b 0 1\n.ends\n.ends\nX1 n inner\n")
    assert "unknown subckt 'inner'" in e.message and e.location.line == 7


def test_subckt_error_inside_instance_names_instance() -> None:
    e = err("t\n.subckt s a params: c=1u\nC1 a 0 {c}\n.ends\nX1 n s c=-1\n", "s.cir")
    assert e.location == Location("s.cir", 3)  # the line inside the definition
    assert "C.X1.C1: capacitance" in e.message and "instance of subckt 's' at s.cir:5" in e.message


@pytest.mark.parametrize(
    "text, line, fragment",
    [
        ("t\nX1 a b nosuch\n", 2, "unknown subckt 'nosuch'"),
        ("t\n.subckt s a b\nR1 a b 1\n.ends\nX1 n s\n", 5, "has 2 port(s) (a b), got 1 node(s)"),
        ("t\n.subckt s a b\nR1 a b 1\n.ends\nX1 n m k s\n", 5, "got 3 node(s)"),
        ("t\n.subckt s a\nX1 a s\n.ends\nX1 n s\n", 3, "recursive subckt 's' (s -> s)"),
        ("t\n.subckt s a\nX1 a u\n.ends\n.subckt u a\nX1 a s\n.ends\nX1 n s\n", 6,
         "recursive subckt 's' (s -> u -> s)"),
        ("t\n.subckt s a\nR1 a 0 1\n", 2, ".subckt s: missing .ends"),
        ("t\n.subckt s a\nR1 a 0 1\n.end\n", 2, "missing .ends"),
        ("t\n.ends\n", 2, ".ends without .subckt"),
        ("t\n.subckt s a\n.ends u\n", 3, "does not match .subckt s"),
        ("t\n.subckt s a\n.ends\n.subckt S b\n.ends\n", 4, "defined twice"),
        ("t\n.subckt s a a\n.ends\n", 2, "port 'a' listed twice"),
        ("t\n.subckt s a 0\n.ends\n", 2, "ground cannot be a port"),
        ("t\n.subckt\n", 2, ".subckt needs a name"),
        ("t\n.subckt s a params: c=1\n.ends\nX1 n s d=2\n", 4, "has no parameter 'd'"),
        ("t\n.subckt s a\nR1 a 0 {zz}\n.ends\nX1 n s\n", 3, "undefined parameter 'zz'"),
        ("t\n.subckt s a\n.ac dec 1 1 10\n.ends\nX1 n s\n", 3, ".ac inside a .subckt"),
        ("t\nX1\n", 2, "expected 'Xname nodes... subckt"),
        ("t\n.subckt s a\nR1 a 0 1\n.ends\nX1 n s\nx1 n s\n", 6, "duplicate instance name 'x1'"),
    ],
)
def test_subckt_errors(text: str, line: int, fragment: str) -> None:
    e = err(text)
    assert fragment in e.message
    assert e.location.line == line


def test_subckt_defined_after_use() -> None:
    c = parse("t\nX1 a s\n.subckt s p\nR1 p 0 1\n.ends\n")
    assert c["R.X1.R1"].n1 == "a"


# ---------------------------------------------------------------------------
# includes


def test_include_relative_to_including_file(tmp_path: Path) -> None:
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "parts.inc").write_text(
        "* no title line in an included file\n.param rv=50\n.include 'more.inc'\n"
    )
    (tmp_path / "lib" / "more.inc").write_text(".subckt rr a\nR1 a 0 {rv}\n.ends\n.end\nignored junk\n")
    top = tmp_path / "top.cir"
    top.write_text("top\n.include \"lib/parts.inc\"\nX1 n rr\n.INC lib/more.inc\n".replace(
        ".INC lib/more.inc\n", ""))
    c = parse_file(top)
    assert c["R.X1.R1"].value == 50.0
    assert c["R.X1.R1"].location == Location(str(tmp_path / "lib" / "more.inc"), 2)


def test_error_inside_included_file(tmp_path: Path) -> None:
    (tmp_path / "bad.inc").write_text("R1 a 0 1\n\nC1 a 0 {nope}\n")
    top = tmp_path / "top.cir"
    top.write_text("top\n.include bad.inc\n")
    with pytest.raises(NetlistError) as info:
        parse_file(top)
    assert info.value.location == Location(str(tmp_path / "bad.inc"), 3)
    assert "undefined parameter 'nope'" in info.value.message


def test_missing_include(tmp_path: Path) -> None:
    top = tmp_path / "top.cir"
    top.write_text("top\nR1 a 0 1\n.include missing.inc\n")
    with pytest.raises(NetlistError) as info:
        parse_file(top)
    assert info.value.location == Location(str(top), 3)
    assert "cannot read" in info.value.message and "missing.inc" in info.value.message


def test_include_cycle(tmp_path: Path) -> None:
    (tmp_path / "a.inc").write_text(".include b.inc\n")
    (tmp_path / "b.inc").write_text("R1 a 0 1\n.include a.inc\n")
    top = tmp_path / "top.cir"
    top.write_text("top\n.include a.inc\n")
    with pytest.raises(NetlistError) as info:
        parse_file(top)
    assert "cycle" in info.value.message
    assert info.value.location == Location(str(tmp_path / "b.inc"), 2)
    top.write_text("top\n.include top.cir\n")
    with pytest.raises(NetlistError, match="cycle"):
        parse_file(top)


def test_include_from_text_is_relative_to_cwd(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "p.inc").write_text("R1 a 0 7\n")
    monkeypatch.chdir(tmp_path)
    assert parse("t\n.include p.inc\n")["R1"].value == 7.0


def test_parse_file_missing(tmp_path: Path) -> None:
    with pytest.raises(NetlistError) as info:
        parse_file(tmp_path / "nope.cir")
    assert info.value.location.file == str(tmp_path / "nope.cir")


# ---------------------------------------------------------------------------
# writer and round trips


def _roundtrip(c: Circuit) -> Circuit:
    text = write(c)
    back = parse(text)
    assert back == c, text
    assert write(back) == text
    return back


def test_roundtrip_builder_circuit_full_precision() -> None:
    c = Circuit("round trip: every kind", AcSpec("dec", 7, 1 / 3, 1e6 / 7))
    c.resistor("R1", "a", "b", 1 / 3)
    c.capacitor("C1", "b", "0", 2e-9 * 3.49 * 26.25)
    c.inductor("L1", "b", "c", math.pi * 1e-3)
    c.inductor("L2", "c", "0", 1e-300)
    c.coupling("K1", "L1", "L2", -1 / 7)
    c.voltage_source("V1", "a", "0", dc=0.1, ac=1.0, phase=-90.0)
    c.current_source("I1", "0", "c", ac=2 / 3, phase=1e-17)
    c.vcvs("E1", "e", "0", "a", "b", -1 / 9)
    c.vccs("G1", "e", "0", "a", "b", 1e-12 / 3)
    c.cccs("F1", "e", "0", "V1", 5e-324)
    c.ccvs("H1", "f", "0", "V1", 1e300)
    c.transformer("N1", "p", "0", "s", "f", 3.0000000000000004)
    c.resistor("R2", "s", "0", 123456789.12345679)
    back = _roundtrip(c)
    assert back["R1"].value == 1 / 3
    assert back.ac == c.ac


def test_roundtrip_parsed_subckt_names() -> None:
    c = parse(SUBCKT_DECK)
    back = _roundtrip(c)
    assert "C.Xp.X1.Cm0" in back and isinstance(back["C.Xp.X1.Cm0"], Capacitor)
    assert isinstance(back["K.X1.Km0"], Coupling) and back["K.X1.Km0"].mutual == c["K.X1.Km0"].mutual


def test_roundtrip_title_and_no_ac() -> None:
    c = Circuit("")
    c.resistor("R1", "a", "0", 1.0)
    _roundtrip(c)
    c = Circuit("R1 a 0 1 looks like an element")
    _roundtrip(c)


@pytest.mark.parametrize("name", sorted(p.name for p in NETLISTS.glob("*.cir")))
def test_shipped_netlists_roundtrip(name: str) -> None:
    c = parse_file(NETLISTS / name)
    assert c.ac is not None and len(c) > 0
    _roundtrip(c)


def test_write_format() -> None:
    c = Circuit("fmt")
    c.voltage_source("V1", "a", "0", ac=1.0)
    c.transformer("N1", "a", "0", "b", "0", 3.0)
    c.resistor("R1", "b", "0", 100.0)
    c.ac = AcSpec("lin", 1, 1000.0, 1000.0)
    assert write(c) == (
        "fmt\nV1 a 0 DC 0.0 AC 1.0 0.0\nN1 a 0 b 0 3.0\nR1 b 0 100.0\n.ac lin 1 1000.0 1000.0\n.end\n"
    )


@pytest.mark.parametrize(
    "build, fragment",
    [
        (lambda c: c.resistor("load", "a", "0", 1.0), "must start with 'R'"),
        (lambda c: c.resistor("R1", "a b", "0", 1.0), "node name 'a b'"),
        (lambda c: c.resistor("R1", "a;b", "0", 1.0), "node name 'a;b'"),
        (lambda c: c.resistor("R{1}", "a", "0", 1.0), "element name"),
    ],
)
def test_write_rejects_unwritable_names(build, fragment: str) -> None:
    c = Circuit("t")
    build(c)
    with pytest.raises(ValueError, match=fragment):
        write(c)


# ---------------------------------------------------------------------------
# the shipped example netlists


def test_rlc_series() -> None:
    c = parse_file(NETLISTS / "rlc_series.cir")
    assert (c["R1"].value, c["L1"].value, c["C1"].value) == (10.0, 10e-3, 1e-6)
    assert c.ac == AcSpec("dec", 50, 100.0, 1e5)


def test_ladder_lc() -> None:
    c = parse_file(NETLISTS / "ladder_lc.cir")
    assert sum(isinstance(e, Inductor) for e in c) == 10
    assert sum(isinstance(e, Capacitor) for e in c) == 10
    assert c["L.X10.L1"].nodes == ("n9", "n10")
    assert c["RL"].value == pytest.approx(math.sqrt(1e-3 / 1e-6))


def test_transformer_load() -> None:
    c = parse_file(NETLISTS / "transformer_load.cir")
    assert c["N1"] == IdealTransformer("N1", "p", "0", "s", "0", 3.0)


def _station_capacitance(c: Circuit) -> dict[str, float]:
    total: dict[str, float] = {}
    for e in c:
        if isinstance(e, Capacitor):
            assert e.n2 == "0"
            total[e.n1] = total.get(e.n1, 0.0) + e.value
    return total


def test_beam20_netlists_are_the_same_beam() -> None:
    ours = parse_file(NETLISTS / "beam20.cir")
    spice = parse_file(NETLISTS / "beam20_spice.cir")
    cm = 2e-9 * 3.49 * 26.25
    caps = _station_capacitance(ours)
    assert caps == _station_capacitance(spice)
    assert caps["v0"] == caps["v20"] == cm / 2 and caps["v10"] == cm
    assert cm == pytest.approx(0.183225e-6, rel=1e-15)
    lb = 26.25**2 / (2e-9 * 100**2) * 26.25 / 1.5e10
    for c in (ours, spice):
        inductors = [e for e in c if isinstance(e, Inductor)]
        assert [(e.n1, e.n2) for e in inductors] == [(f"a{n - 1}", f"a{n}") for n in range(1, 20)]
        assert all(e.value == pytest.approx(lb, rel=1e-15) for e in inductors)
        assert c["I1"] == CurrentSource("I1", "0", "v0", 0.0, 1.0, 0.0)
        assert c.ac == AcSpec("lin", 2000, 10.0, 2000.0)
    transformers = [e for e in ours if isinstance(e, IdealTransformer)]
    assert [(t.p1, t.p2, t.s1, t.s2, t.ratio) for t in transformers] == [
        (f"v{k + 1}", f"v{k}", f"a{k}", "0", 1.0) for k in range(20)
    ]
    # the ngspice form: E + 0 V sense + F(-1) per segment, leak resistors on v and a nodes
    for k in range(20):
        assert spice[f"Et{k}"] == VCVS(f"Et{k}", f"v{k + 1}", f"t{k}", f"a{k}", "0", 1.0)
        assert spice[f"Vt{k}"] == VoltageSource(f"Vt{k}", f"t{k}", f"v{k}")
        assert spice[f"Ft{k}"] == CCCS(f"Ft{k}", f"a{k}", "0", f"Vt{k}", -1.0)
    leaks = [e for e in spice if isinstance(e, Resistor)]
    assert len(leaks) == 41 and all(e.value == 1e12 for e in leaks)
    assert not any(isinstance(e, Resistor) for e in ours)


def test_value_keywords_and_ic_as_ngspice() -> None:
    # ngspice-39: r= c= l= (and resistance= ...) give the value; IC= has no effect in AC
    c = parse("t\n.param rv=2k\nR1 a 0 r={rv}\nR2 a b resistance=3\nC1 a 0 c=1u ic=0\n"
              "C2 b 0 2u IC=1\nL1 b 0 l=1m ic=0\nL2 a 0 inductance=2m loss_factor=0.5\n")
    assert [(e.name, e.value) for e in c] == [("R1", 2000.0), ("R2", 3.0), ("C1", 1e-6), ("C2", 2e-6),
                                              ("L1", 1e-3), ("L2", 2e-3)]
    assert c["L2"].loss_factor == 0.5
    notes = [(loc.line, text) for loc, text in c.parse_notes]
    assert len(notes) == 1 and notes[0][0] == 5 and "IC= accepted and ignored" in notes[0][1]
