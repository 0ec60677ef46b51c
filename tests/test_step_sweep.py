""".step / --step: each run's circuit against the deck with the value written in (an
independent parse), the sweep of each run against ngspice on that substituted deck,
and resonances per run against the closed form 1/(2π√(LC))."""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

import ngspice_run
from analyzer.circuit.netlist import parse, restamp
from analyzer.cli import main
from analyzer.errors import NetlistError
from ngspice_run import run, wrdata_columns

# a band-pass with a subcircuit whose default depends on a stepped parameter, and a
# parameter computed from another (cv from cval): restamping must re-evaluate both
DECK = """stepped band-pass
.param rv=1k cval=100n cv={{cval*2}}
.subckt tank a b lval=1m
L1 a b {{lval}}
C1 a b 1u
.ends
V1 in 0 dc 0 ac 1
R1 in out {{rv}}
X1 out 0 tank lval={{cv*1e4}}
C2 out 0 {{cv}}
{steps}
.ac dec 20 100 100k
{control}
.end
"""
STEPS = ".step param rv list 3k 1k\n.step param cval 100n 300n 200n"


def _substituted(rv: float, cval: float, control: str = "") -> str:
    deck = DECK.format(steps="", control=control)
    return deck.replace(".param rv=1k cval=100n", f".param rv={rv!r} cval={cval!r}")


def test_restamp_equals_the_deck_with_the_values_written_in():
    c = parse(DECK.format(steps=STEPS, control=""))
    assert [s.name for s in c.steps] == ["rv", "cval"]
    assert c.statements is not None
    for rv, cval in [(1e3, 1e-7), (3e3, 3e-7), (2.2e3, 4.7e-8)]:
        mine = restamp(c, {"RV": rv, "cval": cval})
        assert mine == parse(_substituted(rv, cval))
        assert mine["C2"].value == 2 * cval and mine["L.X1.L1"].value == pytest.approx(2 * cval * 1e4)
    assert restamp(c, {}) == c
    # statements are kept only when asked or when the deck steps
    assert parse(_substituted(1e3, 1e-7)).statements is None
    assert parse(_substituted(1e3, 1e-7), keep_statements=True).statements is not None


def test_restamp_error_names_the_parameters():
    c = parse("t\n.param r=3\nV1 a 0 ac 1\nR1 a 0 {r-2}\n.step param r list 1 3\n")
    with pytest.raises(NetlistError, match=r"resistance must be a positive number, got -1.0 \(with r=1\)") as info:
        restamp(c, {"r": 1.0})
    assert info.value.location.line == 4


def test_step_inside_subckt_refused():
    with pytest.raises(NetlistError, match=".step inside a .subckt") as info:
        parse("t\n.subckt s a\n.step param r list 1 2\nR1 a 0 1\n.ends\nX1 n s\nR2 n 0 1\n")
    assert info.value.location.line == 3


@pytest.fixture(scope="module")
def ngspice_runs(tmp_path_factory):
    """ngspice's vdb(out) and vp(out) of each run, on the deck with the values written in."""
    ngspice_run.require_ngspice()
    tmp = tmp_path_factory.mktemp("step")
    out = {}
    for rv in (1e3, 3e3):
        for cval in (1e-7, 3e-7):
            control = ".control\nrun\nset numdgt=17\nwrdata w.txt vdb(out) vp(out)\nquit\n.endc"
            run(_substituted(rv, cval, control), tmp)
            cols = wrdata_columns(tmp / "w.txt")  # freq vdb freq vp
            out[(rv, cval)] = cols[:, 0], cols[:, 1], cols[:, 3]
    return out


def test_stepped_sweep_equals_ngspice_per_run(ngspice_runs, tmp_path, capsys):
    deck = tmp_path / "deck.cir"
    deck.write_text(DECK.format(steps=STEPS, control=""))
    assert main(["sweep", str(deck), "--probe", "vdb(out)", "--probe", "vp(out)"]) == 0
    rows = list(csv.reader(capsys.readouterr().out.splitlines()))
    assert rows[0] == ["rv", "cval", "frequency_hz", "vdb(out)", "vp(out)"]
    table = np.array(rows[1:], dtype=float)
    # the first .step varies fastest and is sorted ascending (LTspice's order)
    order = [(1e3, 1e-7), (3e3, 1e-7), (1e3, 3e-7), (3e3, 3e-7)]
    blocks = np.split(table, 4)
    for (rv, cval), block in zip(order, blocks):
        f, vdb, vp = ngspice_runs[(rv, cval)]
        assert (block[:, 0] == rv).all() and (block[:, 1] == cval).all()
        np.testing.assert_array_equal(block[:, 2], f)
        np.testing.assert_allclose(block[:, 3], vdb, rtol=0, atol=1e-8)
        assert np.abs(np.angle(np.exp(1j * (block[:, 4] - vp)))).max() < 1e-9
    # the runs differ (the parameters reach the elements)
    assert np.abs(blocks[0][:, 3] - blocks[3][:, 3]).max() > 1.0


def test_command_line_step_json(ngspice_runs, tmp_path):
    deck = tmp_path / "deck.cir"
    deck.write_text(DECK.format(steps=STEPS, control=""))
    out = tmp_path / "s.json"
    # --step of a stepped parameter replaces the deck's line (cval: one value now)
    assert main(["sweep", str(deck), "--probe", "vdb(out)", "--probe", "out",
                 "--step", "cval list 300n", "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert list(doc) == ["steps"]
    assert [s["params"] for s in doc["steps"]] == [{"rv": 1e3, "cval": 3e-7}, {"rv": 3e3, "cval": 3e-7}]
    for s in doc["steps"]:
        f, vdb, _ = ngspice_runs[(s["params"]["rv"], s["params"]["cval"])]
        assert set(s) == {"params", "frequency_hz", "voltages", "probes", "solver"}
        np.testing.assert_array_equal(s["frequency_hz"], f)
        np.testing.assert_allclose(s["probes"]["vdb(out)"], vdb, rtol=0, atol=1e-8)
        v = np.array(s["voltages"]["out"]["re"]) + 1j * np.array(s["voltages"]["out"]["im"])
        np.testing.assert_allclose(20 * np.log10(np.abs(v)), vdb, rtol=0, atol=1e-8)


def test_command_line_step_on_a_deck_without_step(tmp_path, capsys):
    deck = tmp_path / "rc.cir"
    deck.write_text("rc\n.param r=1k\nV1 in 0 ac 1\nR1 in out {r}\nC1 out 0 1u\n.ac lin 3 100 300\n")
    assert main(["sweep", str(deck), "--probe", "vm(out)", "--step", "dec r 1k 100k 1"]) == 0
    rows = list(csv.reader(capsys.readouterr().out.splitlines()))
    assert rows[0] == ["r", "frequency_hz", "vm(out)"]
    table = np.array(rows[1:], dtype=float)
    assert table.shape == (9, 3)
    r, f = table[:, 0], table[:, 1]
    np.testing.assert_allclose(r, np.repeat([1e3, 1e4, 1e5], 3), rtol=1e-15)
    expected = 1 / np.abs(1 + 2j * np.pi * f * r * 1e-6)  # the RC divider, closed form
    np.testing.assert_allclose(table[:, 2], expected, rtol=1e-12)


@pytest.mark.parametrize("argv_tail, message", [
    (["--step", "r 1 2"], "--step r: expected 'start stop increment'"),
    (["--step", "q list 1 2"], "no element value depends on 'q'"),
    (["--step", "r list 1 2", "--step", "r list 3"], "stepped twice"),
    (["--step", "temp 1 2 1"], "temperature"),
    (["--step", "r 1 2001 1", "--points", "1000"], "2,001 runs x 1,000 frequency points are 2,001,000 rows"),
])
def test_command_line_step_errors(tmp_path, capsys, argv_tail, message):
    deck = tmp_path / "rc.cir"
    deck.write_text("rc\n.param r=1k\nV1 in 0 ac 1\nR1 in out {r}\nC1 out 0 1u\n.ac lin 3 100 300\n")
    out = tmp_path / "o.csv"
    assert main(["sweep", str(deck), "-o", str(out), *argv_tail]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not out.exists()


def test_deck_step_on_an_unused_parameter_is_refused_at_its_line(tmp_path, capsys):
    deck = tmp_path / "rc.cir"
    deck.write_text("rc\n.param r=1k q=1\nV1 in 0 ac 1\nR1 in out {r}\nC1 out 0 1u\n"
                    ".step param q list 1 2\n.ac lin 3 100 300\n")
    assert main(["sweep", str(deck)]) == 2
    assert capsys.readouterr().err.startswith(f"{deck}:6: .step param q: no element value depends on 'q'")


def test_resonances_per_step_closed_form(tmp_path, capsys):
    deck = tmp_path / "lc.cir"
    deck.write_text("lc\n.param lv=1m cv=1u\nI1 0 a ac 1\nL1 a 0 {lv}\nC1 a 0 {cv}\n"
                    ".step param lv list 1m 4m\n.step oct param cv 1u 4u 1\n.ac dec 10 100 100k\n")
    assert main(["resonances", str(deck), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    runs = [(s["params"]["lv"], s["params"]["cv"]) for s in doc["steps"]]
    assert runs == [(l, c) for c in (1e-6, 2e-6, 4e-6) for l in (1e-3, 4e-3)]
    for s, (l, c) in zip(doc["steps"], runs):
        (r,) = s["resonances"]
        assert r["frequency_hz"] == pytest.approx(1 / (2 * math.pi * math.sqrt(l * c)), rel=1e-10)
    assert main(["resonances", str(deck), "--step", "cv list 1u"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("step lv=0.001 cv=1e-06\n") and "\nstep lv=0.004 cv=1e-06\n" in text
    assert text.count("1 resonance in") == 2


def test_commands_that_do_not_step_say_so(tmp_path, capsys):
    deck = tmp_path / "rc.cir"
    deck.write_text("rc\n.param r=1k\nV1 in 0 ac 1\nR1 in out {r}\nC1 out 0 1u\n"
                    ".step param r list 1k 2k\n.ac lin 3 100 300\n")
    assert main(["export-spice", str(deck), "-o", str(tmp_path / "x.cir")]) == 0
    assert f"{deck}:6: note: .step: accepted and ignored by export-spice" in capsys.readouterr().err
