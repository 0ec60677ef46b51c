"""Frequency sweeps: complex node voltages of a circuit at many frequencies.

:func:`sweep` solves the general MNA system at every point and keeps every unknown;
:func:`sweep_voltages` returns only the probed node voltages: the fast real symmetric
path (:mod:`analyzer.analysis.reciprocal`) for small or ladder-like lossless networks,
else general MNA on the probed rows (:mod:`analyzer.analysis.sparse_sweep` for big
systems). The
frequency points of an ``.ac`` line are :func:`analyzer.circuit.frequencies.frequency_points`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..circuit.builder import Circuit
from ..circuit.elements import canonical_node
from .mna import MnaSystem
from .sparse_sweep import SweepStats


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


def sweep(circuit: Circuit | MnaSystem, frequency_hz: np.ndarray, *,
          stats: SweepStats | None = None) -> SweepResult:
    """Solve ``circuit`` at every frequency of ``frequency_hz`` (Hz), driven by its own sources.

    Parameters
    ----------
    circuit : a :class:`~analyzer.circuit.Circuit`, or its assembled :class:`MnaSystem`.
    frequency_hz : ``(F,)`` frequencies, Hz (a scalar is one point).
    stats : a :class:`SweepStats` to fill in (method, backward error per point), or None.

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
    return SweepResult(system, f, system.solve(2 * np.pi * f, stats=stats))


#: a lossless network whose first-order form H(ω) has a half-bandwidth above this (a
#: 2-D grid: about its side) is swept by the planned sparse path, not by banded LUs of H
LADDER_BAND = 8


def reciprocal_sweep_pays(form, points: int) -> bool:
    """Whether the reciprocal form's own sweep beats the planned sparse path: small
    networks (a batched dense solve, or the full modal sum for long sweeps) and narrow
    ladders (banded LUs, the modal split) — a beam analog's H has half-bandwidth 2. A
    2-D grid's is ~its side: banded LUs of half-bandwidth 58 cost 10 ms a point on the
    30 × 30 grid against 1.5 ms for the plan's sparse LU of its nodal real form."""
    from .reciprocal.form import MODAL_N, MODAL_POINTS_PER_DOF
    from .reciprocal.sweeps import DENSE_SWEEP_N

    if form.n + form.n_l <= DENSE_SWEEP_N or form._hbw <= LADDER_BAND:
        return True
    return form.n <= MODAL_N and points >= MODAL_POINTS_PER_DOF * form.n


def sweep_voltages(circuit: Circuit, frequency_hz: np.ndarray, probes: list[str], *,
                   form=None, stats: SweepStats | None = None) -> np.ndarray:
    """Complex voltages of ``probes`` at each frequency, ``(F, P)`` volts.

    Lossless reciprocal networks (C, L, K, ideal transformers, current sources) that are
    small or ladder-like take the real symmetric ``K − ω²M`` path of
    :mod:`analyzer.analysis.reciprocal` (see :func:`reciprocal_sweep_pays`); every other
    circuit is solved by general MNA (:meth:`MnaSystem.solve` with the probed rows only:
    batched dense LU for small systems, the planned sparse sweep above). ``form``: that
    form, already built (or None). ``stats``: a :class:`SweepStats` to fill in (the
    method, and the backward error where the method computes one).
    """
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    st = stats if stats is not None else SweepStats()
    if form is None and circuit.is_lossless():
        from .reciprocal import reciprocal_form

        form = reciprocal_form(circuit)
    if form is not None and reciprocal_sweep_pays(form, f.size):
        out = form.sweep(f, probes)
        st.method, st.points, st.n, st.n_full = f"reciprocal-{form.last_sweep_method}", f.size, form.n, form.n
        st.backward_error, st.point_errors = None, np.zeros(0)
        return out
    system = MnaSystem.assemble(circuit)
    names = [canonical_node(p) for p in probes]
    live = [k for k, p in enumerate(names) if p != "0"]
    rows = np.array([system.index(names[k]) for k in live], dtype=np.int64)
    out = np.zeros((f.size, len(probes)), dtype=complex)
    if f.size:
        out[:, live] = system.solve(2 * np.pi * f, rows=rows, stats=st)
    return out
