"""Frequency sweeps: complex node voltages of a circuit at many frequencies.

:func:`sweep` solves the general MNA system at every point and keeps every unknown;
:func:`sweep_voltages` returns only the probed node voltages and takes the fast real
symmetric path (:mod:`analyzer.analysis.reciprocal`) for lossless networks. The
frequency points of an ``.ac`` line are :func:`analyzer.circuit.frequencies.frequency_points`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..circuit.builder import Circuit
from ..circuit.elements import canonical_node
from .mna import MnaSystem


@dataclass
class SweepResult:
    """Solution of a circuit at each frequency.

    ``frequency_hz`` is ``(F,)``; ``x`` is ``(F, N)`` complex MNA unknowns.
    """

    system: MnaSystem
    frequency_hz: np.ndarray
    x: np.ndarray

    def voltage(self, node: str) -> np.ndarray:
        """Complex voltage of ``node`` at each frequency, ``(F,)`` volts."""
        if canonical_node(node) == "0":
            return np.zeros(self.frequency_hz.shape, dtype=complex)
        return self.x[:, self.system.index(node)]

    def current(self, element: str) -> np.ndarray:
        """Branch current of an element with one (V, L, E, H, N primary), ``(F,)`` amperes."""
        return self.x[:, self.system.branch_row(element)]

    def voltages(self, nodes: list[str] | None = None) -> dict[str, np.ndarray]:
        return {n: self.voltage(n) for n in (nodes if nodes is not None else self.system.nodes)}


def sweep(circuit: Circuit | MnaSystem, frequency_hz: np.ndarray) -> SweepResult:
    """Solve ``circuit`` at every frequency of ``frequency_hz`` (Hz), driven by its own sources.

    Parameters
    ----------
    circuit : a :class:`~analyzer.circuit.Circuit`, or its assembled :class:`MnaSystem`.
    frequency_hz : ``(F,)`` frequencies, Hz (a scalar is one point).

    Returns
    -------
    SweepResult: ``voltage(node)`` gives ``(F,)`` complex volts, ``current(element)``
    ``(F,)`` complex amperes of an element with a branch current (V, L, E, H, N).

    Raises :class:`~analyzer.errors.SingularCircuitError` at a frequency where the MNA
    matrix is singular (exactly a resonance of a lossless network).

    Example
    -------
    >>> from analyzer import Circuit, sweep
    >>> c = Circuit("RC low-pass")
    >>> _ = c.voltage_source("V1", "in", "0", ac=1.0)
    >>> _ = c.resistor("R1", "in", "out", 1e3)
    >>> _ = c.capacitor("C1", "out", "0", 1e-6)
    >>> v = sweep(c, [159.154943]).voltage("out")   # the corner: |v| = 1/sqrt(2)
    >>> round(float(abs(v[0])), 6)
    0.707107
    """
    system = circuit if isinstance(circuit, MnaSystem) else MnaSystem.assemble(circuit)
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    return SweepResult(system, f, system.solve(2 * np.pi * f))


def sweep_voltages(circuit: Circuit, frequency_hz: np.ndarray, probes: list[str], *,
                   form=None) -> np.ndarray:
    """Complex voltages of ``probes`` at each frequency, ``(F, P)`` volts.

    Lossless reciprocal networks (C, L, K, ideal transformers, current sources)
    take the real symmetric ``K − ω²M`` path of :mod:`analyzer.analysis.reciprocal`; every
    other circuit is solved by general MNA. ``form``: that form, already built.
    """
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    if form is None and circuit.is_lossless():
        from .reciprocal import reciprocal_form

        form = reciprocal_form(circuit)
    if form is not None:
        return form.sweep(f, probes)
    # only the probed unknowns are kept: memory is (F, P), whatever the circuit's size
    system = MnaSystem.assemble(circuit)
    names = [canonical_node(p) for p in probes]
    rows = np.array([system.index(p) for p in names if p != "0"], dtype=int)
    x = system.solve(2 * np.pi * f, rows=rows)
    out = np.zeros((f.size, len(probes)), dtype=complex)
    cols = [k for k, p in enumerate(names) if p != "0"]
    out[:, cols] = x
    return out
