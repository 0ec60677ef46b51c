"""The hysteretic inductor of the circuit core (``Lname n1 n2 L loss_factor=eta``): an inductance
L/(1 + jη), i.e. the inductor with a conductance η/(ωL) in parallel, checked against that
parallel conductance built as a resistor at one frequency, and against s² = −(1 + jη)/(LC)."""
from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from analyzer import Circuit, find_resonances, sweep
from analyzer.analysis.reciprocal import reciprocal_form
from analyzer.circuit.netlist import parse, write
from analyzer.circuit.spice import export_ngspice
from analyzer.cli import main
from analyzer.errors import NetlistError

TANK = """lossy tank
I1 0 a AC 1
L1 a 0 2m loss_factor=0.05
C1 a 0 1u
.end
"""


def test_netlist_round_trip_keeps_the_loss_factor():
    c = parse(TANK)
    assert c["L1"].loss_factor == 0.05 and c["L1"].value == 2e-3
    text = write(c)
    assert "L1 a 0 0.002 loss_factor=0.05" in text
    assert parse(text) == c
    assert not c.is_lossless()


@pytest.mark.parametrize("line, message", [
    ("L1 a 0 2m loss_factor=-0.1", "loss_factor must be >= 0"),
    ("L1 a 0 2m loss=0.1", "unknown keyword 'loss'"),
    ("L1 a 0 2m loss_factor=abc", "loss_factor: expected a number"),
])
def test_bad_loss_factors_are_errors_naming_the_line(line, message):
    with pytest.raises(NetlistError, match=message) as exc:
        parse(TANK.replace("L1 a 0 2m loss_factor=0.05", line))
    assert exc.value.location.line == 3


@pytest.mark.parametrize("f", [50.0, 1591.5, 2e4])
def test_equals_the_inductor_with_a_conductance_eta_over_omega_l_across_it(f):
    eta, L, C = 0.05, 2e-3, 1e-6
    w = 2 * math.pi * f
    lossy = Circuit("lossy")
    lossy.current_source("I1", "0", "a", ac=1.0)
    lossy.inductor("L1", "a", "0", L, loss_factor=eta)
    lossy.capacitor("C1", "a", "0", C)
    plain = Circuit("L in parallel with R = omega*L/eta")
    plain.current_source("I1", "0", "a", ac=1.0)
    plain.inductor("L1", "a", "0", L)
    plain.resistor("R1", "a", "0", w * L / eta)
    plain.capacitor("C1", "a", "0", C)
    va, vb = sweep(lossy, [f]).voltage("a")[0], sweep(plain, [f]).voltage("a")[0]
    assert abs(va - vb) <= 1e-12 * abs(vb)
    assert abs(va - 1 / (1j * w * C + (1 + 1j * eta) / (1j * w * L))) <= 1e-12 * abs(va)


def test_resonance_of_a_hysteretic_tank():
    eta, L, C = 0.05, 2e-3, 1e-6
    c = Circuit("tank")
    c.current_source("I1", "0", "a", ac=1.0)
    c.inductor("L1", "a", "0", L, loss_factor=eta)
    c.capacitor("C1", "a", "0", C)
    res = find_resonances(c, 100.0, 1e4).resonances
    assert len(res) == 1
    expect = 1j / math.sqrt(L * C) * cmath.sqrt(1 + 1j * eta)  # s² = −(1 + jη)/(LC), decaying root
    assert abs(res[0].s - expect) <= 1e-10 * abs(expect)
    assert res[0].damping_ratio == pytest.approx(math.sin(math.atan(eta) / 2), rel=1e-9)


def test_not_a_lossless_reciprocal_network():
    c = parse(TANK)
    assert not c.is_lossless()
    assert reciprocal_form(c) is None


def test_coupled_hysteretic_inductors_are_refused():
    with pytest.raises(NetlistError, match="K1: couples L1, which has a loss_factor"):
        parse(TANK.replace(".end", "L2 a 0 1m\nK1 L1 L2 0.5\n.end"))


def test_export_spice_refuses_rather_than_export_another_circuit(tmp_path, capsys):
    with pytest.raises(NetlistError, match="L1: a hysteretic inductor"):
        export_ngspice(parse(TANK))
    deck = tmp_path / "tank.cir"
    deck.write_text(TANK)
    out = tmp_path / "tank_ngspice.cir"
    assert main(["export-spice", str(deck), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"{deck}:3: L1: a hysteretic inductor") and "no ngspice equivalent" in err
    assert not out.exists()


def test_sweep_command_solves_a_hysteretic_deck(tmp_path, capsys):
    deck = tmp_path / "tank.cir"
    deck.write_text(TANK)
    assert main(["sweep", str(deck), "--start", "1k", "--stop", "2k", "--points", "3", "--probe", "a"]) == 0
    rows = [list(map(float, ln.split(","))) for ln in capsys.readouterr().out.splitlines()[1:]]
    for f, re_, im in rows:
        w = 2 * math.pi * f
        v = 1 / (1j * w * 1e-6 + (1 + 0.05j) / (1j * w * 2e-3))
        assert abs(complex(re_, im) - v) <= 1e-12 * abs(v)
    assert np.isfinite(rows).all()
