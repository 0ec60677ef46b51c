"""End to end: the project's netlist parser and MNA sweep, on ngspice's frequency points
(analyzer.circuit.frequencies), then analyzer.analysis.measure, against ngspice-39's own .meas results of the
same deck."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from analyzer.circuit.expr import evaluate
from analyzer.circuit.netlist import parse
from analyzer.analysis.sweep import sweep
from analyzer.circuit.frequencies import frequency_points
from analyzer.analysis.measure import run_measures
from analyzer.analysis.measure_syntax import parse_meas
from ngspice_run import read_binary_raw, run
from test_measure import CIRCUIT, MEASURES, SWEEPS, _ngspice_block, _split, _with_param_copies


def _ngspice(tmp: Path, deck: str) -> tuple[dict[str, float], np.ndarray]:
    out = run(deck, tmp, env={"NGSPICE_MEAS_PRECISION": "15"})
    results = {l.split()[0][:-3]: float(l.split()[2]) for l in _ngspice_block(out)
               if l.split()[0].endswith("__p")}
    run(deck, tmp, "-r", "v.raw", name="vectors.cir")  # (ngspice skips .meas with -r)
    return results, read_binary_raw((tmp / "v.raw").read_bytes())[1][:, 0].real


@pytest.mark.parametrize("ac", SWEEPS)
def test_our_solver_and_measure_equal_ngspice(tmp_path: Path, ac: str):
    lines = _with_param_copies(_split(MEASURES))
    deck = CIRCUIT.format(ac=ac) + "\n".join(lines) + "\n.end\n"
    theirs, f_ngspice = _ngspice(tmp_path, deck)
    circuit = parse(deck)
    f = frequency_points(circuit.ac.spacing, circuit.ac.points, circuit.ac.fstart, circuit.ac.fstop)
    np.testing.assert_array_equal(f, f_ngspice)
    report = run_measures([parse_meas(l) for l in lines], f, sweep(circuit, f), evaluate=evaluate)
    ours = {r.name: r.value for r in report.results}
    assert not report.failures and len(theirs) == len(_split(MEASURES)) - 1  # all but the PARAM
    for name, value in theirs.items():
        assert ours[name] == pytest.approx(value, rel=1e-13), name


def test_exact_powers_move_a_window_edge(tmp_path: Path):
    """On exact powers of ten the "1 kHz" point is 1000 and FROM=1k takes it in; ngspice's
    999.9999999999985 is left out, and PP over [1k, 10k] differs by 23 %."""
    line = ".meas ac ppw PP vdb(out) FROM=1k TO=10k"
    deck = CIRCUIT.format(ac="dec 20 100 100k") + "\n".join(_with_param_copies([line])) + "\n.end\n"
    theirs, _ = _ngspice(tmp_path, deck)
    circuit = parse(deck)
    exact = 100.0 * 10.0 ** (np.arange(61) / 20)
    got = run_measures([parse_meas(line)], exact, sweep(circuit, exact)).results[0].value
    assert got / theirs["ppw"] - 1 > 0.2
