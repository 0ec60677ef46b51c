"""Frequency sweeps: SPICE's ``.ac`` frequency points and swept node voltages."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .circuit import Circuit, _log_grid, ac_point_count, canonical_node
from .mna import MnaSystem

SPACINGS = ("lin", "dec", "oct")


def frequency_points(spacing: str, points: int, fstart: float, fstop: float) -> np.ndarray:
    """The frequencies (Hz) of ``.ac spacing points fstart fstop``, as ngspice steps them.

    ``lin``: ``points`` values from ``fstart`` to ``fstop`` inclusive. ``oct``: ``points``
    per octave from ``fstart``, ratio ``2**(1/points)``, up to ``fstop`` (plus ngspice's
    relative tolerance). ``dec``: as ngspice-39, ``floor(points·log10(fstop/fstart))``
    equal steps from ``fstart`` to exactly ``fstop`` (about ``points`` per decade); a band
    narrower than one step is the single point ``fstart``. Bad arguments (see
    :func:`analyzer.circuit.ac_point_count`) raise :class:`NetlistError`.
    """
    count = ac_point_count(spacing, points, fstart, fstop)
    spacing = spacing.lower()
    if spacing == "lin":
        return np.linspace(fstart, fstop, count) if count > 1 else np.array([float(fstart)])
    steps, span, limit = _log_grid(spacing, points, fstart, fstop)
    if span == 0:
        return np.array([float(fstart)])
    k = np.arange(count + 1)
    if span * (count + 1) / steps < 300:
        f = fstart * 10.0 ** (span * k / steps)
    else:  # 10**(decades) alone would overflow (1e-300 .. 1e90)
        f = 10.0 ** (math.log10(fstart) + span * k / steps)
    if spacing == "dec":
        f[int(steps)] = fstop  # the stretched ratio lands here, exactly
    return f[f <= limit]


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
    """Solve ``circuit`` at every frequency in ``frequency_hz`` (Hz)."""
    system = circuit if isinstance(circuit, MnaSystem) else MnaSystem.assemble(circuit)
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    return SweepResult(system, f, system.solve(2 * np.pi * f))


def sweep_voltages(circuit: Circuit, frequency_hz: np.ndarray, probes: list[str], *,
                   form=None) -> np.ndarray:
    """Complex voltages of ``probes`` at each frequency, ``(F, P)`` volts.

    Lossless reciprocal networks (C, L, K, ideal transformers, current sources)
    take the real symmetric ``K − ω²M`` path of :mod:`analyzer.reciprocal`; every
    other circuit is solved by general MNA. ``form``: that form, already built.
    """
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    if form is None and circuit.is_lossless():
        from .reciprocal import reciprocal_form

        form = reciprocal_form(circuit)
    if form is not None:
        return form.sweep(f, probes)
    result = sweep(circuit, f)
    out = np.empty((f.size, len(probes)), dtype=complex)
    for k, p in enumerate(probes):
        out[:, k] = result.voltage(p)
    return out
