"""The package under test, as the harness sees it: every import of ``analyzer`` is here.

If the circuit core moves, re-point these names and nothing else.
"""
from __future__ import annotations

from analyzer.errors import AnalyzerError  # noqa: F401  (the package's error base class)
from analyzer.circuit.netlist import parse  # noqa: F401  text -> Circuit
from analyzer.analysis.resonance import find_resonances  # noqa: F401  (circuit, fmin, fmax) -> ResonanceResult
from analyzer.circuit.spice import export_ngspice  # noqa: F401  Circuit -> ngspice deck text
from analyzer.analysis.sweep import sweep as general_sweep  # noqa: F401  general MNA path, SweepResult
from analyzer.analysis.sweep import sweep_voltages  # noqa: F401  (circuit, f, probes) -> (F, P), picks the path
from analyzer.analysis import ngspice  # noqa: F401  run_ac(deck) -> RawAc, executable()

__all__ = ["AnalyzerError", "parse", "find_resonances", "export_ngspice", "general_sweep",
           "sweep_voltages", "ngspice", "general_voltages", "mna_matrix"]


def mna_matrix(circuit, omega: float):
    """The package's sparse MNA matrix G + jωC (for fill measurements only)."""
    from analyzer.analysis.mna import MnaSystem

    return MnaSystem.assemble(circuit).matrix(omega)


def general_voltages(circuit, freq_hz, probes):
    """Probe voltages ``(F, P)`` from the general MNA path, whatever the circuit is."""
    import numpy as np

    res = general_sweep(circuit, freq_hz)
    return np.stack([res.voltage(p) for p in probes], axis=1)
