"""Decks that mean the same thing here as in ngspice-39 (issue 17 item 5, issue 14): each
deck is run by ngspice itself and by the package, and the node voltages compared; what is
accepted and ignored is said on stderr; what would change the answer is refused."""
from __future__ import annotations

import numpy as np
import pytest

from analyzer.analysis import ngspice
from analyzer.analysis.sweep import sweep
from analyzer.circuit.netlist import parse
from analyzer.cli import main
from analyzer.errors import NetlistError

needs_ngspice = pytest.mark.skipif(ngspice.executable() is None, reason="ngspice not installed")


def _same_as_ngspice(deck: str, nodes: list[str], rtol: float = 1e-10) -> dict[str, np.ndarray]:
    raw = ngspice.run_ac(deck, timeout=60)
    circuit = parse(deck)
    np.testing.assert_array_equal(circuit.ac.frequencies(), raw.frequency_hz)
    result = sweep(circuit, raw.frequency_hz)
    for n in nodes:
        theirs = raw.voltage(n)
        np.testing.assert_allclose(result.voltage(n), theirs, rtol=rtol, atol=rtol * np.abs(theirs).max(),
                                   err_msg=n)
    return {n: result.voltage(n) for n in nodes}


@needs_ngspice
def test_power_is_left_associative_as_ngspice():
    deck = ("power\n.param pp = 2^3^2\nI1 0 a AC 1\nR1 a 0 {pp}\nI2 0 b AC 1\nR2 b 0 {2**3**2}\n"
            "I3 0 c AC 1\nR3 c 0 {2^-1*8 + 10}\n.ac lin 1 100 100\n.end\n")
    v = _same_as_ngspice(deck, ["a", "b", "c"])
    assert v["a"][0] == 64 and v["b"][0] == 64 and v["c"][0] == 14  # (2^3)^2, not 2^(3^2) = 512


@needs_ngspice
def test_instance_parameters_override_the_body_as_ngspice():
    # header default 5k, body .param 1k, X1 sets 2k: ngspice-39 uses 2k in X1 and 1k in X2;
    # X3's cell2 declares rv only in its body, which an instance may still set
    deck = """instance parameters
I1 0 a AC 1
X1 a cell rv=2k
I2 0 b AC 1
X2 b cell
I3 0 c AC 1
X3 c cell2 rv=3k
.subckt cell p rv=5k
.param rv=1k
R1 p 0 {rv}
.ends
.subckt cell2 p
.param rv=7k
R1 p 0 {rv}
.ends
.ac lin 1 100 100
.end
"""
    v = _same_as_ngspice(deck, ["a", "b", "c"])
    assert (v["a"][0], v["b"][0], v["c"][0]) == (2000, 1000, 3000)


@needs_ngspice
def test_options_rshunt_is_honoured_as_ngspice():
    deck = ("rshunt\n.options rshunt=1k\nI1 0 n1 AC 1\nC1 n1 n2 1u\nL1 n2 0 10m\nC2 n1 0 2u\n"
            ".ac dec 5 10 10k\n.end\n")
    circuit = parse(deck)
    assert sorted(e.name for e in circuit if e.name.startswith("Rshunt")) == ["Rshunt_n1", "Rshunt_n2"]
    v = _same_as_ngspice(deck, ["n1", "n2"])
    # closed form at 10 Hz: the node equations with 1 kΩ from each node to ground
    w, g = 2 * np.pi * 10.0, 1e-3
    y = np.array([[g + 1j * w * 3e-6, -1j * w * 1e-6], [-1j * w * 1e-6, g + 1j * w * 1e-6 + 1 / (1j * w * 10e-3)]])
    np.testing.assert_allclose([v["n1"][0], v["n2"][0]], np.linalg.solve(y, [1, 0]), rtol=1e-12)


@pytest.mark.parametrize("line", ["alter R1 = 2k", "let r = 3k\nalter R1 = $&r", "reset", "foreach v 1 2",
                                  "ac dec 10 1 1k", "source other.cir"])
def test_control_blocks_that_change_the_circuit_are_refused(line):
    deck = f"t\nI1 0 a AC 1\nR1 a 0 1k\n.control\nrun\n{line}\nrun\n.endc\n.end\n"
    with pytest.raises(NetlistError, match=".control command .* is not supported") as exc:
        parse(deck)
    word = line.split("\n")[-1].split()[0]
    assert f"'{word}'" in exc.value.message and exc.value.location.line == 6 + line.count("\n")


def test_harmless_control_blocks_are_accepted_silently():
    c = parse("t\nI1 0 a AC 1\nR1 a 0 1k\n.control\nrun\nset units=degrees\nlet x = vdb(a)\n"
              "print x\nwrdata out.txt v(a)\nquit\n.endc\n.end\n")
    assert len(c) == 2 and c.parse_notes == []


def test_every_ignored_command_is_named_on_stderr(tmp_path, capsys):
    deck = tmp_path / "d.cir"
    deck.write_text("t\nI1 0 a AC 1\nR1 a 0 1k\nC1 a 0 1u IC=0\nC2 a 0 1u ic=1\n.options reltol=1e-4\n"
                    ".print ac vdb(a)\n.save all\n.four 1k v(a)\n.ic v(a)=0\n.temp 50\n.ac lin 2 1 2\n.end\n")
    assert main(["sweep", str(deck), "--probe", "vdb(a)"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert [e.split(": note: ")[0] for e in err] == [f"{deck}:{n}" for n in (4, 6, 7, 8, 9, 10, 11)]
    for e, word in zip(err, ["IC=", ".options reltol", ".print", ".save", ".four", ".ic", ".temp"]):
        assert word in e and "accepted and ignored" in e


@needs_ngspice
def test_the_readme_deck_gives_ngspices_numbers(tmp_path, capsys):
    # netlists/ngspice_habits.cir, as the README runs it, against ngspice on the same file
    import csv
    from pathlib import Path

    deck = Path(__file__).resolve().parents[1] / "netlists" / "ngspice_habits.cir"
    raw = ngspice.run_ac(deck.read_text(), timeout=60)
    assert main(["sweep", str(deck), "--probe", "vdb(out)", "--probe", "vp(out)", "--probe", "i(V1)"]) == 0
    out, err = capsys.readouterr()
    assert "IC= accepted and ignored" in err
    rows = list(csv.reader(out.splitlines()))
    assert rows[0] == ["frequency_hz", "vdb(out)", "vp(out)", "i(V1)_re", "i(V1)_im"]
    t = np.array(rows[1:], dtype=float)
    np.testing.assert_array_equal(t[:, 0], raw.frequency_hz)
    v, i = raw.voltage("out"), raw.vectors["i(v1)"]
    np.testing.assert_allclose(t[:, 1], 20 * np.log10(np.abs(v)), rtol=0, atol=1e-9)
    np.testing.assert_allclose(t[:, 2], np.angle(v), rtol=0, atol=1e-9)
    np.testing.assert_allclose(t[:, 3] + 1j * t[:, 4], i, rtol=1e-9)
