"""``export-spice --keep-hierarchy``: the deck keeps ``.subckt``, ``X``, ``.param`` and
expressions, ngspice runs it, and its numbers equal those of the flat export run in ngspice
and of our own sweep."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from analyzer.analysis.sweep import sweep
from analyzer.circuit.netlist import parse_file
from analyzer.circuit.spice import export_ngspice
from analyzer.cli import main
from ngspice_run import read_binary_raw, run

#: made up: transformers inside parameterised, nested subcircuits and at the top, a .func,
#: pi in an expression (which ngspice-39 lacks), ratio= and positional ratios
SOURCE = """hierarchy test
.param rl = 2k  n0 = 3
.func twice(x) {2*x}
V1 in 0 AC 1
R0 in p 100
.subckt stage a b c params: n=2 rload=1k
N1 a 0 b 0 {n}
R1 b c {rload}
C1 c 0 {1u/(2*pi)}
.ends stage
X1 p s1 o1 stage n={n0} rload={rl/2}
X2 p s2 o2 stage
.subckt outer i o
.param rr = 500
X9 i m 0 stage n=1.5
R2 m o {twice(rr)}
R3 o 0 1k
.ends
X3 p o3 outer
N2 p 0 t 0 ratio=4
Rt t 0 10k
.ac dec 4 10 100k
.end
"""
NODES = ["in", "p", "s1", "o1", "s2", "o2", "x3.m", "o3", "t"]


def _export(tmp_path: Path, source: str, *flags: str) -> str:
    (tmp_path / "src.cir").write_text(source)
    out = tmp_path / ("hier.cir" if flags else "flat.cir")
    assert main(["export-spice", str(tmp_path / "src.cir"), "-o", str(out), *flags]) == 0
    return out.read_text()


def _ngspice(tmp_path: Path, deck: str, name: str) -> dict[str, np.ndarray]:
    run(deck, tmp_path, "-r", f"{name}.raw", name=f"{name}.cir")
    names, data = read_binary_raw((tmp_path / f"{name}.raw").read_bytes())
    return {n: data[:, k] for k, n in enumerate(names)}


def test_the_deck_reads_like_the_source(tmp_path):
    deck = _export(tmp_path, SOURCE, "--keep-hierarchy")
    lines = deck.splitlines()
    for line in [".param rl = 2k  n0 = 3", ".func twice(x) {2*x}", ".subckt stage a b c params: n=2 rload=1k",
                 "  XN1 a 0 b 0 analyzer_ntx params: n={n}", "  R1 b c {rload}",
                 "  C1 c 0 {1u/(2*3.141592653589793)}", "X1 p s1 o1 stage n={n0} rload={rl/2}",
                 "  X9 i m 0 stage n=1.5", "  R2 m o {twice(rr)}", "XN2 p 0 t 0 analyzer_ntx params: n=4",
                 ".subckt analyzer_ntx p1 p2 s1 s2 params: n=1", "F1 s1 s2 V1 {-n}", ".options rshunt=1e12",
                 ".ac dec 4 10 100k", ".end"]:
        assert line in lines, line
    assert "Rleak" not in deck and "E1 p1 mid s1 s2 {n}" in lines


def test_ngspice_gives_the_numbers_of_the_flat_export_and_of_our_sweep(tmp_path):
    hier = _ngspice(tmp_path, _export(tmp_path, SOURCE, "--keep-hierarchy"), "hier")
    flat = _ngspice(tmp_path, _export(tmp_path, SOURCE), "flat")
    f = hier["frequency"].real
    assert f.tolist() == flat["frequency"].real.tolist()
    ours = sweep(parse_file(tmp_path / "src.cir"), f)  # no leaks: they change the AC result by < 1e-7
    for n in NODES:
        scale = np.abs(flat[f"v({n})"]).max()
        np.testing.assert_allclose(hier[f"v({n})"], flat[f"v({n})"], rtol=1e-12, atol=1e-12 * scale, err_msg=n)
        np.testing.assert_allclose(hier[f"v({n})"], ours.voltage(n), rtol=1e-7, atol=1e-7 * scale, err_msg=n)
    # our parser reads the exported deck back: the same circuit, the 1 TΩ shunts included
    back = sweep(parse_file(tmp_path / "hier.cir"), f)
    for n in NODES:
        np.testing.assert_allclose(back.voltage(n), hier[f"v({n})"], rtol=1e-11,
                                   atol=1e-11 * np.abs(hier[f"v({n})"]).max(), err_msg=n)


def test_the_default_export_is_unchanged(tmp_path):
    assert _export(tmp_path, SOURCE) == export_ngspice(parse_file(tmp_path / "src.cir"))


def test_included_files_are_inlined_and_names_kept_apart(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "cells.lib").write_text(".lib typ\n.subckt analyzer_ntx a b\nR1 a b 1k\n.ends\n.endl\n")
    source = ("included\n.lib lib/cells.lib typ\nV1 in 0 AC 1\nX1 in p analyzer_ntx\nN1 p 0 s 0 2\n"
              "Rs s 0 1k\n.options rshunt=1e13\n.ac lin 3 100 300\n.end\n")
    deck = _export(tmp_path, source, "--keep-hierarchy")
    assert ".subckt analyzer_ntx a b" in deck and "XN1 p 0 s 0 analyzer_ntx2 params: n=2" in deck
    assert ".lib" not in deck and deck.count("rshunt") == 1  # the deck's own rshunt kept
    other = tmp_path / "elsewhere"
    other.mkdir()
    v = _ngspice(other, deck, "hier")
    # 1k in series with 4 x 1k reflected: V(p) = 4/5, V(s) = V(p)/2
    np.testing.assert_allclose(v["v(p)"], 0.8, rtol=1e-8)  # (the 1 TΩ shunts: ~1e-9 here)
    np.testing.assert_allclose(v["v(s)"], 0.4, rtol=1e-8)  # (the 1 TΩ shunts: ~1e-9 here)


def test_refusals_of_the_flat_export_hold(tmp_path, capsys):
    (tmp_path / "h.cir").write_text("h\nV1 a 0 AC 1\nL1 a 0 1m loss_factor=0.1\n.ac lin 1 1k 1k\n.end\n")
    assert main(["export-spice", str(tmp_path / "h.cir"), "-o", str(tmp_path / "o.cir"), "--keep-hierarchy"]) == 2
    assert "hysteretic inductor" in capsys.readouterr().err and not (tmp_path / "o.cir").exists()


def test_nested_definitions_and_a_parameter_of_the_outer_one(tmp_path):
    source = ("nested\n.subckt outer a b params: k=2\n.subckt inner p q\nN1 p 0 q 0 {k}\n.ends inner\n"
              "X1 a b inner\nRb b 0 1k\n.ends outer\nV1 in 0 AC 1\nR0 in x 1k\nX9 x y outer k=3\n"
              ".ac lin 1 100 100\n.end\n")
    deck = _export(tmp_path, source, "--keep-hierarchy")
    assert "  .subckt inner p q" in deck.splitlines() and "    XN1 p 0 q 0 analyzer_ntx params: n={k}" in deck
    v = _ngspice(tmp_path, deck, "hier")
    # k = 3: 1k on the secondary is 9k on the primary, under R0 = 1k
    np.testing.assert_allclose(v["v(x)"], 0.9, rtol=1e-8)  # (the 1 TΩ shunts: ~1e-9 here)
    np.testing.assert_allclose(v["v(y)"], 0.3, rtol=1e-8)  # (the 1 TΩ shunts: ~1e-9 here)
