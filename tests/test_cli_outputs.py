"""What the netlist commands print (issue 10, problem 7 and the small things): labelled
frequencies of lossy resonances, the peak of the driven response, `sweep` of a model file,
shortest round-trip CSV numbers without -0, "1 resonance", single-point .ac decks, and the
mechanical cpm of a netlist written by `analyzer build`."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize as so

from analyzer.circuit.netlist import parse, write
from analyzer.cli import main
from analyzer.mechanics.compile import compile_model, note_values
from analyzer.mechanics.lumped import lumped_modes
from analyzer.mechanics.modelfile import load_model

ROOT = Path(__file__).resolve().parent.parent
NETLISTS = ROOT / "netlists"
MODELS = ROOT / "models"
R, L, C = 10.0, 10e-3, 1e-6  # netlists/rlc_series.cir


def _rlc_closed_forms():
    w0 = 1 / math.sqrt(L * C)
    sigma = R / (2 * L)
    wd = math.sqrt(w0**2 - sigma**2)
    return w0 / (2 * math.pi), wd / (2 * math.pi), w0 / (2 * sigma), sigma / w0


def _rlc_peak_hz() -> float:
    """The maximum of Σ|V_n|² over the deck's nodes in, a, c (V(in) = 1 V) near f0."""
    def total(f):
        w = 2 * math.pi * f
        i = 1.0 / (R + 1j * w * L + 1 / (1j * w * C))
        va, vc = 1.0 - R * i, i / (1j * w * C)
        return -(1.0 + abs(va) ** 2 + abs(vc) ** 2)
    return so.minimize_scalar(total, bracket=(1500.0, 1590.0, 1700.0), tol=1e-12).x


def test_lossy_resonance_is_labelled(capsys):
    """netlists/rlc_series.cir: f0 = 1/(2π√(LC)) = 1591.5 Hz, labelled the undamped natural
    frequency (was: only 1589.56 Hz, the damped one, under 'frequency (Hz)')."""
    f0, fd, q, zeta = _rlc_closed_forms()
    assert main(["resonances", str(NETLISTS / "rlc_series.cir")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert ": 1 resonance in 100 .. 100000 Hz;" in lines[0]
    assert "f0 = undamped natural frequency |s|/2pi" in lines[0] and "fd = damped natural frequency" in lines[0]
    assert lines[1].split() == ["#", "damped", "fd", "(Hz)", "Q", "zeta", "undamped", "f0", "(Hz)",
                                "peak", "(Hz)", "excited"]
    row = lines[2].split()
    assert float(row[1]) == pytest.approx(fd, rel=1e-9)
    assert float(row[2]) == pytest.approx(q, rel=1e-5) and float(row[3]) == pytest.approx(zeta, rel=1e-3)
    assert row[4] == "1591.549431" and float(row[4]) == pytest.approx(f0, rel=1e-9)
    assert float(row[5]) == pytest.approx(_rlc_peak_hz(), rel=1e-7)


def test_lossy_resonance_json_carries_every_frequency(capsys):
    f0, fd, q, zeta = _rlc_closed_forms()
    assert main(["resonances", str(NETLISTS / "rlc_series.cir"), "--json"]) == 0
    (r,) = json.loads(capsys.readouterr().out)["resonances"]
    assert r["undamped_natural_frequency_hz"] == pytest.approx(f0, rel=1e-9)
    assert r["damped_natural_frequency_hz"] == pytest.approx(fd, rel=1e-9) == r["frequency_hz"]
    assert r["q"] == pytest.approx(q, rel=1e-9) and r["damping_ratio"] == pytest.approx(zeta, rel=1e-9)
    assert r["peak_frequency_hz"] == pytest.approx(_rlc_peak_hz(), rel=1e-7)
    s = complex(r["s"]["re"], r["s"]["im"])
    assert abs(s) / (2 * math.pi) == pytest.approx(f0, rel=1e-9)


def test_sweep_of_a_model_file_names_the_command(capsys, tmp_path):
    """Was: 'description: diode (D) elements are non-linear' (the TOML read as a netlist)."""
    path = MODELS / "gopher_uniform.toml"
    for cmd in ("sweep", "resonances", "export-spice"):
        args = [cmd, str(path)] + (["-o", str(tmp_path / "x.cir")] if cmd == "export-spice" else [])
        assert main(args) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1
        assert err.startswith(f"{path}: a model file (TOML), not a netlist: use `analyzer modes {path}`"), err
        assert "analyzer build" in err
        assert not (tmp_path / "x.cir").exists()


def test_csv_numbers_are_shortest_round_trip_without_negative_zero(tmp_path):
    deck = tmp_path / "div.cir"
    deck.write_text("divider\nV1 in 0 AC 1\nR1 in a 1k\nR2 a 0 1k\nC1 a 0 1u\n.ac lin 3 0 10\n.end\n")
    out = tmp_path / "s.csv"
    assert main(["sweep", str(deck), "-o", str(out)]) == 0
    rows = out.read_text().splitlines()
    assert rows[1] == "0.0,1.0,0.0,0.5,0.0"  # was 0,1,-0,0.5,-0
    cells = [c for row in rows[1:] for c in row.split(",")]
    assert all(c == repr(float(c)) for c in cells)  # shortest form that reads back the same float
    assert not any(c.startswith("-0.0") and float(c) == 0.0 for c in cells)
    w = 2 * np.pi * 5.0
    va = 1.0 / (2.0 + 1j * w * 1e3 * 1e-6)  # R1 = R2 = 1k, C1 = 1u at 5 Hz
    second = [float(c) for c in rows[2].split(",")]
    assert complex(second[3], second[4]) == pytest.approx(va, rel=1e-12)


def test_single_point_ac_deck(tmp_path, capsys):
    """netlists/transformer_load.cir has `.ac lin 1 1k 1k` (was: 'the band needs start < stop')."""
    assert main(["resonances", str(NETLISTS / "transformer_load.cir")]) == 0
    captured = capsys.readouterr()
    assert "0 resonances" in captured.out
    assert "no capacitor or inductor" in captured.err
    # a deck that does store energy is told which band to give
    deck = tmp_path / "lc.cir"
    deck.write_text("tank\nI1 0 a AC 1\nL1 a 0 1m\nC1 a 0 1u\n.ac lin 1 5k 5k\n.end\n")
    assert main(["resonances", str(deck)]) == 2
    err = capsys.readouterr().err
    assert "single frequency 5000 Hz" in err and "--start" in err and "--stop" in err
    assert main(["resonances", str(deck), "--start", "1k", "--stop", "10k"]) == 0
    assert "1 resonance in" in capsys.readouterr().out


def test_resonances_of_a_built_netlist_show_the_mechanical_cpm(tmp_path, capsys):
    model_path = MODELS / "gopher_nonuniform_sprung50.toml"
    deck = tmp_path / "b.cir"
    assert main(["build", str(model_path), "-o", str(deck)]) == 0
    assert main(["resonances", str(deck)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "nu = 100" in out[0] and out[1].split()[:4] == ["#", "frequency", "(Hz)", "cpm"]
    model = load_model(model_path)
    lumped = [m.cpm for m in lumped_modes(model.beam, model.sprung_masses)]
    cpm = [float(ln.split()[2]) for ln in out[2:]]
    np.testing.assert_allclose(cpm, lumped, atol=1e-6)  # printed with 6 decimals
    assert main(["resonances", str(deck), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    got = [r["mechanical"]["damped_natural_frequency_cpm"] for r in doc["resonances"]]
    np.testing.assert_allclose(got, lumped, rtol=1e-9)
    # the note survives the writer and the parser, and only the analyzer's own note is kept
    c = compile_model(model).circuit
    back = parse(write(c))
    assert len(back.notes) == 1 and note_values(back.notes)["nu"] == 100.0
    assert note_values(back.notes)["tau"] == 26.25
    # the shipped netlists carry it too
    assert note_values(parse((NETLISTS / "gopher_uniform.cir").read_text()).notes)["nu"] == 100.0


def test_a_damped_built_netlist_shows_both_mechanical_frequencies(tmp_path, capsys):
    text = (MODELS / "gopher_uniform_sprung.toml").read_text().replace("f0_cpm = 370",
                                                                       "f0_cpm = 370\ndamping = 300.0")
    model_path = tmp_path / "d.toml"
    model_path.write_text(text)
    deck = tmp_path / "d.cir"
    assert main(["build", str(model_path), "-o", str(deck)]) == 0
    assert main(["resonances", str(deck), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    from analyzer.mechanics.solve import solve_modes

    modes = solve_modes(load_model(model_path), "lumped")
    rows = doc["resonances"]
    assert len(rows) == len(modes)
    for r, m in zip(rows, modes):
        assert r["mechanical"]["damped_natural_frequency_cpm"] == pytest.approx(m.cpm, rel=1e-9)
        assert r["mechanical"]["undamped_natural_frequency_cpm"] == pytest.approx(
            m.omega_undamped * 60 / (2 * math.pi), rel=1e-9)
