"""Node voltages against ngspice's AC analysis of the same decks.

ngspice is an independent simulator: where both agree to 1e-6 relative away
from resonances, the parser, the MNA stamps and the solver are all right.
Outside CI the tests skip when ngspice is absent; with CI=true they fail.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from analyzer.analysis import ngspice
from analyzer.circuit.netlist import parse, parse_file
from analyzer.analysis.resonance import find_resonances
from analyzer.circuit.spice import export_ngspice
from analyzer.analysis.sweep import sweep

NETLISTS = Path(__file__).resolve().parent.parent / "netlists"

if ngspice.executable() is None:
    if os.environ.get("CI") == "true":
        pytest.fail("ngspice is required in CI (apt-get install ngspice)", pytrace=False)
    pytest.skip("ngspice not installed", allow_module_level=True)


def _away_from_resonances(circuit, f: np.ndarray, rel: float = 2e-3) -> np.ndarray:
    """Mask of frequencies farther than ``rel`` (relative) from every resonance."""
    lo, hi = max(f.min(), 1e-9), f.max()
    if hi <= lo:
        return np.ones(f.shape, bool)
    res = [r.frequency_hz for r in find_resonances(circuit, lo * 0.5, hi * 2).resonances]
    mask = np.ones(f.shape, bool)
    for fr in res:
        mask &= np.abs(f - fr) > rel * fr
    return mask


def _compare(circuit, deck: str, nodes=None, rtol=1e-6):
    raw = ngspice.run_ac(deck)
    f = raw.frequency_hz
    ours = sweep(circuit, f)
    np.testing.assert_allclose(f, circuit.ac.frequencies(), rtol=1e-12)
    mask = _away_from_resonances(circuit, f)
    assert mask.sum() >= 0.5 * f.size
    nodes = nodes or circuit.nodes
    checked = 0
    for node in nodes:
        theirs = raw.voltage(node)[mask]
        mine = ours.voltage(node)[mask]
        # relative to the node's own response level, so that a near-zero value
        # (at a node of a mode) is compared at the precision of its neighbours
        scale = np.maximum(np.abs(theirs), 1e-9 * np.abs(theirs).max())
        err = np.abs(mine - theirs) / scale
        assert err.max() <= rtol, f"v({node}): max relative difference {err.max():.3g}"
        checked += 1
    assert checked == len(nodes)


@pytest.mark.parametrize("name", ["rlc_series.cir", "ladder_lc.cir", "transformer_load.cir"])
def test_example_decks_exported(name):
    circuit = parse_file(NETLISTS / name)
    _compare(circuit, export_ngspice(circuit))


def test_beam_deck_written_the_spice_way_runs_unchanged():
    """The E/F/0 V transformer deck goes to ngspice as it is, and gives our voltages."""
    path = NETLISTS / "beam20_spice.cir"
    circuit = parse_file(path)
    _compare(circuit, path.read_text())


def test_beam_with_ideal_transformers_matches_its_spice_form():
    """beam20.cir (N transformers) exported to an E/F deck: ngspice and we agree on it,
    and without the deck's leak resistors it is the same circuit as the original."""
    circuit = parse_file(NETLISTS / "beam20.cir")
    deck = export_ngspice(circuit)
    # the exported deck carries 1 TΩ leaks for ngspice's operating point: solve
    # exactly that circuit on our side too
    _compare(parse(deck), deck)
    expanded = parse(export_ngspice(circuit, leak_resistance=None))
    f = circuit.ac.frequencies()
    mask = _away_from_resonances(circuit, f)
    a, b = sweep(circuit, f[mask]), sweep(expanded, f[mask])
    for node in circuit.nodes:
        np.testing.assert_allclose(b.voltage(node), a.voltage(node), rtol=1e-9,
                                   atol=1e-9 * np.abs(a.voltage(node)).max())


def test_controlled_sources_and_coupling():
    text = """controlled sources
V1 in 0 AC 1 30
R1 in a 50
L1 a 0 1m
L2 b 0 4m
K1 L1 L2 0.9
R2 b 0 200
E1 c 0 b 0 2.5
R3 c d 1k
C3 d 0 100n
Vs d e 0
R4 e 0 10
F1 0 f Vs 3
R5 f 0 100
G1 0 g c 0 1m
R6 g 0 2k
H1 h 0 Vs 50
R7 h 0 1k
.ac dec 20 10 1meg
.end
"""
    circuit = parse(text)
    _compare(circuit, export_ngspice(circuit))


@pytest.mark.parametrize("spec", [
    "dec 10 1 999.5", "dec 10 1 1001", "dec 13 0.1 17", "dec 3 1 2.2", "dec 2500 1 10",
    "dec 20 10 1meg", "oct 12 27.5 4186", "oct 3 1 64", "lin 5 0 1k",
    "dec 20 100 100k", "dec 7 10 47k", "dec 1 1 1meg", "dec 13 2 3", "oct 9 100 102.4k", "oct 4 5 700",
    "lin 1000 100 100k", "lin 11 0.1 1", "lin 7 0 3k", "lin 3 100 200", "lin 1 100 200",
])
def test_ac_points_are_ngspices(spec):
    # off-grid fstop: ngspice-39 stretches the dec ratio so that the last point is fstop
    circuit = parse(f"points\nI1 0 a AC 1\nR1 a 0 1\n.ac {spec}\n.end\n")
    raw = ngspice.run_ac(export_ngspice(circuit), timeout=60)
    ours = circuit.ac.frequencies()
    assert ours.size == raw.frequency_hz.size
    # bit for bit: ngspice accumulates f·r (f + d), and .meas windows depend on the last bit
    np.testing.assert_array_equal(ours, raw.frequency_hz)
