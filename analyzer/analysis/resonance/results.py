"""What :func:`~analyzer.analysis.resonance.find_resonances` returns: :class:`Resonance`
and :class:`ResonanceResult`, with the lazy mappings that keep a big network's mode
voltages and branch currents uncomputed until they are read.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..mna import MnaSystem


@dataclass
class Resonance:
    """One natural mode of the circuit.

    Attributes
    ----------
    frequency_hz : damped natural frequency ω_d/2π (Hz); the undamped natural
        frequency for a lossless mode.
    voltages : node → mode voltage (V, arbitrary common scale: largest |v| = 1; float for
        an undamped mode, complex otherwise), in circuit node order.
    q : quality factor |s|/(2σ); None for an undamped mode; negative for a growing one.
    excited : the bench sweep of the netlist's own sources shows a response peak here.
    omega : ω_d, rad/s.
    s : the pencil eigenvalue −σ + jω_d, 1/s.
    damping_ratio : ζ = σ/|s| (0 undamped).
    currents : branch element → branch current of the mode (A, same scale as voltages).
    participation : |ŷᴴb|/(‖ŷ‖·‖b‖) for the (equilibrated) left eigenvector ŷ and source
        vector b: how strongly the sources drive the mode (0 for a drive at a node of it).
    peak_hz : the refined bench peak matched to the mode, if any (Hz).
    multiplicity : number of eigenvalues in this mode's degenerate group (1 if simple).
    residual : ‖A(s)x‖/(‖A(s)‖·‖x‖) of the equilibrated pencil after refinement.
    """

    frequency_hz: float
    voltages: dict[str, complex]
    q: float | None = None
    excited: bool = True
    omega: float = 0.0
    s: complex = 0j
    damping_ratio: float = 0.0
    currents: dict[str, complex] = field(default_factory=dict, repr=False)
    participation: float = 0.0
    peak_hz: float | None = None
    multiplicity: int = 1
    residual: float = 0.0

    def voltage_array(self) -> np.ndarray:
        """The mode's node voltages as one ``(N,)`` array in ``voltages`` order (float
        for an undamped mode, complex otherwise), without a Python object per node:
        what an output of 500,000 nodes × 20 modes needs."""
        v = self.voltages
        if isinstance(v, _ArrayMap):
            row = v._row
            if isinstance(row, _LazyShape):
                row = v._row = row.array()
            row = np.asarray(row)
            return row.real.copy() if v._real else row.astype(complex)
        values = list(v.values())
        if all(isinstance(x, float) for x in values):
            return np.array(values, dtype=float)
        return np.array(values, dtype=complex)


@dataclass
class ResonanceResult:
    """All resonances in a band, ascending in frequency.

    Attributes
    ----------
    resonances : the modes, ascending in frequency (degenerate ones repeated).
    warnings : disagreements between eigen-analysis, independent count and bench sweep,
        discarded spurious eigenvalues, growing (active) modes, …
    method : ``"dense-qz"`` or ``"sparse-shift-invert"``.
    count : independent number of eigenvalues in the search region, or None.
    count_method : ``"argument-principle"``, ``"reciprocal-sturm"`` or ``""``.
    eigen_count : eigenvalues the eigen-analysis found in the search region.
    bench_peaks_hz : refined peaks of the swept response that count as resonances.
    zero_eigenvalues : eigenvalues at s ≈ 0 (dense method only, else None).
    unstable : eigenvalues with Re s > 0 (1/s), dense method only.
    fmin_hz, fmax_hz : the band searched (after the fmin = 0 substitution).
    region_slope : the search region is ``{2π·fmin ≤ Im s ≤ 2π·fmax, |Re s| ≤
        region_slope·Im s}``: 1 (every mode with |Q| ≥ 1/√2), or wider in the dense path
        to take in each heavily damped mode its eigen-analysis finds in the band.
    """

    resonances: list[Resonance]
    warnings: list[str]
    method: str = ""
    count: int | None = None
    count_method: str = ""
    eigen_count: int = 0
    bench_peaks_hz: list[float] = field(default_factory=list)
    zero_eigenvalues: int | None = None
    unstable: list[complex] = field(default_factory=list)
    fmin_hz: float = 0.0
    fmax_hz: float = 0.0
    region_slope: float = 1.0

    @property
    def frequencies_hz(self) -> np.ndarray:
        """``(R,)`` resonance frequencies, Hz."""
        return np.array([r.frequency_hz for r in self.resonances], dtype=float)


class _ArrayMap(Mapping):
    """Read-only mapping name → value over one row of a shared array (built lazily)."""

    __slots__ = ("_keys", "_index", "_row", "_real")

    def __init__(self, keys: list[str], index: dict[str, int], row: np.ndarray, real: bool):
        self._keys, self._index, self._row, self._real = keys, index, row, real

    def __getitem__(self, key):
        row = self._row
        if isinstance(row, _LazyShape):
            row = self._row = row.array()
        v = row[self._index[key]]
        return float(v.real) if self._real else complex(v)

    def __iter__(self):
        return iter(self._keys)

    def __len__(self) -> int:
        return len(self._keys)

    def __repr__(self) -> str:
        return repr(dict(self.items()))


class _LazyShape:
    """Node voltages T·q_r of mode r, normalised (module rule), computed on first use."""

    __slots__ = ("_shared", "_r", "_v")

    def __init__(self, shared: dict, r: int):
        self._shared, self._r, self._v = shared, r, None

    def array(self) -> np.ndarray:
        if self._v is None:
            v = np.asarray(self._shared["T"] @ self._shared["Q"][:, self._r]).ravel()
            if v.size:
                mags = np.abs(v)
                big = float(mags.max())
                if big > 0:
                    ref = int(np.argmax(mags >= (1 - 1e-9) * big))
                    v = v / (math.copysign(big, v[ref]) if v[ref] != 0 else big)
            self._v = v
        return self._v


class _LazyCurrents(Mapping):
    """Branch currents of one mode, computed from its node voltages on first access.

    ``A(s)·[v; i] = 0`` is solved for the branch currents ``i`` in the least-squares
    sense (exact for an eigenvector) on the circuit's MNA matrices.
    """

    def __init__(self, shared: dict, s: complex, v: np.ndarray):
        self._shared, self._s, self._v, self._cache = shared, s, v, None

    def _values(self) -> dict[str, complex]:
        if self._cache is None:
            sh = self._shared
            if "system" not in sh:
                sh["system"] = MnaSystem.assemble(sh["circuit"])
            system = sh["system"]
            nn = len(system.nodes)
            A = (system.G + self._s * system.C).tocsc()
            An, Ab = A[:, :nn], A[:, nn:]
            v = self._v.array() if isinstance(self._v, _LazyShape) else self._v
            rhs = -(An @ v)
            if Ab.shape[1] == 0:
                i = np.zeros(0, dtype=complex)
            elif Ab.shape[0] <= 1500:
                i = np.linalg.lstsq(Ab.toarray(), rhs, rcond=None)[0]
            else:
                from scipy.sparse.linalg import spsolve

                AbH = Ab.conj().T.tocsc()
                i = spsolve((AbH @ Ab).tocsc(), AbH @ rhs)
            self._cache = {b: complex(i[j]) for j, b in enumerate(system.branches)}
        return self._cache

    def __getitem__(self, key):
        return self._values()[key]

    def __iter__(self):
        return iter(self._values())

    def __len__(self) -> int:
        return len(self._values())

    def __repr__(self) -> str:
        return repr(self._values())
