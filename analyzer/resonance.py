"""Every resonance of a circuit in a frequency band, with its mode.

A resonance is a frequency at which the network, with its independent sources
zeroed, can oscillate freely: an eigenvalue ``s`` of the MNA pencil,
``det(G + s·C) = 0``. Lossless networks have ``s = jω``; with resistors
``s = −σ + jω_d`` and this module reports the damped natural frequency ``ω_d/2π``
and ``Q = |s|/(2σ)``.

Method (:func:`find_resonances`):

1. **Eigen-analysis** of the row/column-equilibrated pencil, frequency-scaled by the
   band's geometric mean ``s0`` (``z = s/s0``):

   - up to :data:`DENSE_EIG_LIMIT` unknowns, dense QZ (``scipy.linalg.eig``) of
     ``(G, −C)``; infinite eigenvalues (singular ``C``: sources, ideal windings, nodes
     without capacitance) have ``β ≈ 0`` and are dropped; every candidate is then
     verified and refined (below), so spurious values from ill-conditioned infinite
     eigenvalues are discarded rather than reported;
   - above that, shift-invert Arnoldi (``scipy.sparse.linalg.eigs``) inside
     sub-regions of the band whose eigenvalue count is known exactly (next item); a
     region whose count is not matched is split and searched again.

2. **Independent count** of the eigenvalues in the search region
   ``T = {s : ω_lo ≤ Im s ≤ ω_hi, |Re s| ≤ Im s}`` (every mode with ``Q > 1/√2``): the
   argument principle on ``det A(s)`` from LU factorisations along the boundary of
   ``T``. In the dense path the QZ eigenvalues are divided out first
   (``g = det A / Π(s − s_k)``), so that ``g`` winds only around what QZ missed (a
   zero) or invented (a pole) and the contour is cheap to follow. For lossless LC +
   ideal-transformer networks the exact Sturm count of :mod:`analyzer.reciprocal` is
   used instead (see :func:`_reciprocal_counter`). A count that
   disagrees with the eigen-analysis is reported in ``warnings``.

3. **Refinement**: two-sided (block) Rayleigh-quotient iteration on the pencil with
   an LU factorisation at the current shift, to the last few ulps (≪ 1e-9 relative);
   degenerate eigenvalues (within :data:`CLUSTER_RTOL`) are refined together, as a
   block, and reported once per multiplicity.

4. **Bench emulation**: the circuit's own sources are swept over the band (log
   spacing), the peaks of the total response ``R(ω) = Σ_n |V_n|²`` are detected and
   each refined by Brent's method on ``d(1/R)/dω`` (a smooth, simple zero even at a
   lossless pole) to ~1e-14 relative. Each peak is matched with an eigenvalue (within
   1e-7 relative, or a bandwidth 1/Q for a damped mode). A driven mode (participation ≥
   :data:`PARTICIPATION_MIN`) that the grid missed is looked for closer: geometrically
   towards an undamped pole, over a few bandwidths and node by node for a damped one.
   ``excited`` is True when a matching peak was seen; a driven mode (participation ≥
   :data:`PARTICIPATION_WARN`) with no peak, and a peak with no eigenvalue, are
   reported in ``warnings``. For a lossless network only genuine poles count as peaks
   (finite maxima between two transmission zeros are not resonances).

Mode vectors: the null vector ``x`` of ``A(s)`` (node voltages, then branch currents,
as in :mod:`analyzer.mna`). Normalisation rule: the reference node is the first node
in circuit order whose ``|v|`` is within 1e-9 of the largest; ``x`` is divided by that
component's phase and by the largest ``|v|``, so the largest ``|v|`` is 1 and the
reference node's voltage is real and positive. For an undamped mode the voltages are
then real (floats); branch currents are in quadrature (imaginary) for L/C networks.
A degenerate eigenspace gets a deterministic basis: each basis mode is 1 at its own
pivot node (chosen by column-pivoted QR) and 0 at the other modes' pivot nodes, then
normalised as above.

Zero-frequency eigenvalues (rigid-body modes of a mechanical analog, inductor loops,
capacitor cut-sets) are never resonances; with ``fmin = 0`` the band starts at
``1e-6·fmax``.
"""
from __future__ import annotations

import math
import warnings as _warnings
from dataclasses import dataclass, field
from typing import Callable, Sequence

from collections.abc import Mapping

import numpy as np
import scipy.sparse as sp

from .circuit import MAX_FREQUENCY_HZ, Circuit
from .errors import AnalyzerError
from .mna import MnaSystem


class _LazyLinalg:
    """``scipy.linalg``, imported on first use (it costs ~0.2 s of start-up)."""

    def __getattr__(self, name):
        import scipy.linalg

        return getattr(scipy.linalg, name)


la = _LazyLinalg()

#: dense QZ up to this many MNA unknowns; sparse shift-invert above
DENSE_EIG_LIMIT = 500
#: dense LU for solves up to this many unknowns; sparse LU (SuperLU) above
DENSE_SOLVE_LIMIT = 60
#: eigenvalues closer than this (relative) are refined and reported as one degenerate group
CLUSTER_RTOL = 1e-9
#: |Re s| ≤ this·|s| after refinement counts as undamped (Q = None)
UNDAMPED_RTOL = 1e-10
#: modal participation below which a mode is not expected to show a peak
PARTICIPATION_MIN = 1e-8
#: participation above which a missing peak is a warning
PARTICIPATION_WARN = 1e-6
#: a refined peak this many times higher than its sampled neighbours is a pole
POLE_RATIO = 1e6
#: the band's lower edge when fmin = 0, as a fraction of fmax
LOW_EDGE = 1e-6
#: sparse path: regions holding more eigenvalues than this are split before Arnoldi
SLICE_MAX = 24
_TWO_PI = 2.0 * math.pi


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

    @property
    def frequencies_hz(self) -> np.ndarray:
        """``(R,)`` resonance frequencies, Hz."""
        return np.array([r.frequency_hz for r in self.resonances], dtype=float)


class _Singular(Exception):
    """The matrix is exactly singular at the requested point."""


class _Unreliable(Exception):
    """The argument-principle count could not be certified."""


# ---- the scaled pencil ------------------------------------------------------------------

class _Factor:
    """LU factorisation of ``A(z)``: solves with ``A`` or ``Aᴴ`` and the phase of det A."""

    def __init__(self, a, dense: bool):
        self.dense = dense
        if dense:
            with _warnings.catch_warnings():
                _warnings.simplefilter("ignore")
                self.lu, self.piv = la.lu_factor(a, check_finite=False)
            d = np.diag(self.lu)
            if not np.all(np.isfinite(d)) or np.any(d == 0):
                raise _Singular
            self.diag = d
        else:
            from scipy.sparse.linalg import splu

            try:
                self.lu = splu(a.tocsc())
            except RuntimeError:
                raise _Singular from None
            self.diag = self.lu.U.diagonal()
            if np.any(self.diag == 0):
                raise _Singular

    def solve(self, b: np.ndarray, trans: str = "N") -> np.ndarray:
        if self.dense:
            return la.lu_solve((self.lu, self.piv), b, trans={"N": 0, "H": 2}[trans],
                               check_finite=False)
        b = np.asarray(b, dtype=complex)
        return self.lu.solve(b, trans=trans)

    def phase(self) -> float:
        """arg det A (radians, mod 2π)."""
        ph = float(np.sum(np.angle(self.diag)))
        if self.dense:
            parity = int(np.count_nonzero(self.piv != np.arange(self.piv.size)))
        else:
            parity = _perm_parity(self.lu.perm_r) + _perm_parity(self.lu.perm_c)
        return ph + math.pi * (parity % 2)


def _perm_parity(p: np.ndarray) -> int:
    """Parity (0/1) of a permutation array, by pointer doubling (no Python loop over n)."""
    p = np.asarray(p)
    n = p.size
    label, q = np.arange(n), p.copy()
    for _ in range(max(1, int(math.ceil(math.log2(max(n, 2))))) + 1):
        label = np.minimum(label, label[q])
        q = q[q]
    cycles = int(np.count_nonzero(label == np.arange(n)))
    return (n - cycles) % 2


class _Pencil:
    """``A(z) = Gs + z·Cs``, the equilibrated MNA pencil in scaled frequency ``z = s/s0``.

    ``Gs = D1·G·D2``, ``Cs = s0·D1·C·D2``, ``bs = D1·b``; an unknown vector ``x`` of the
    circuit is ``d2·x_scaled``. Shapes ``(N, N)`` sparse (dense copies when small).
    """

    def __init__(self, system: MnaSystem, s0: float):
        from .topology import equilibrate

        G = sp.csr_matrix(system.G)
        C = sp.csr_matrix(system.C)
        real = not (np.iscomplexobj(G.data) or np.iscomplexobj(C.data))
        dtype = float if real else complex
        G, C = G.astype(dtype), C.astype(dtype)
        d1, d2 = equilibrate(G, C, s0)
        D1, D2 = sp.diags(d1), sp.diags(d2)
        self.system = system
        self.s0 = float(s0)
        self.n = G.shape[0]
        self.nn = len(system.nodes)
        self.d1, self.d2 = d1, d2
        self.Gs = (D1 @ G @ D2).tocsc()
        self.Cs = (self.s0 * (D1 @ C @ D2)).tocsc()
        self.CsH = self.Cs.conj().T.tocsc()
        self.bs = d1 * system.b
        self.dense = self.n <= DENSE_SOLVE_LIMIT
        if self.dense:
            self.Gd, self.Cd = self.Gs.toarray(), self.Cs.toarray()
        self.g_norm = _norm2(self.Gs)
        self.c_norm = _norm2(self.Cs)

    def matrix(self, z: complex):
        if self.dense:
            return self.Gd + z * self.Cd
        return (self.Gs + z * self.Cs).tocsc()

    def factor(self, z: complex) -> _Factor:
        return _Factor(self.matrix(z), self.dense)

    def factor_near(self, z: complex) -> tuple[_Factor, complex]:
        """Factor at ``z``, nudged by a few ulps if ``A(z)`` is exactly singular."""
        for k in range(6):
            try:
                return self.factor(z), z
            except _Singular:
                z = z + (abs(z) + 1.0) * 1e-14 * (1 + 1j) * (4 ** k)
        raise _Singular

    def a_norm(self, z: complex) -> float:
        return self.g_norm + abs(z) * self.c_norm

    def solve_omegas(self, omega: np.ndarray) -> np.ndarray:
        """Scaled solutions of ``A(jω/s0)·x = bs``: ``(F, N)`` complex; a row of inf where
        the matrix is exactly singular (ω exactly at a lossless resonance)."""
        omega = np.asarray(omega, dtype=float)
        z = 1j * omega / self.s0
        out = np.empty((omega.size, self.n), dtype=complex)
        if self.dense:
            batch = max(1, (32 * 2**20) // (16 * self.n * self.n))
            for a in range(0, z.size, batch):
                zz = z[a:a + batch]
                A = self.Gd[None] + zz[:, None, None] * self.Cd[None]
                try:
                    out[a:a + batch] = np.linalg.solve(
                        A, np.broadcast_to(self.bs, (zz.size, self.n))[..., None])[..., 0]
                except np.linalg.LinAlgError:
                    for k, zk in enumerate(zz):
                        out[a + k] = self._solve_one(zk)
            return out
        for k, zk in enumerate(z):
            out[k] = self._solve_one(zk)
        return out

    def _solve_one(self, z: complex) -> np.ndarray:
        try:
            return self.factor(z).solve(self.bs.astype(complex))
        except _Singular:
            return np.full(self.n, np.inf, dtype=complex)

    def residual(self, z: complex, x: np.ndarray) -> float:
        r = self.Gs @ x + z * (self.Cs @ x)
        return float(np.linalg.norm(r) / (self.a_norm(z) * np.linalg.norm(x)))


def _norm2(a: sp.spmatrix, iterations: int = 40) -> float:
    """2-norm estimate of a sparse matrix (power iteration, rounded up by 10 %)."""
    if a.nnz == 0:
        return 0.0
    x = np.random.default_rng(7).standard_normal(a.shape[1])
    est = 0.0
    aH = a.conj().T
    for _ in range(iterations):
        y = aH @ (a @ x)
        ny = np.linalg.norm(y)
        if ny == 0:
            return float(sp.linalg.norm(a))
        new = math.sqrt(ny / np.linalg.norm(x))
        x = y / ny
        if abs(new - est) <= 1e-6 * new:
            est = new
            break
        est = new
    return 1.1 * est


# ---- argument-principle count ------------------------------------------------------------

def _winding_count(p: _Pencil, vertices: Sequence[complex], known: np.ndarray | None = None,
                   max_evals: int = 20000) -> int:
    """Winding number of ``g(z) = det A(z) / Π_k (z − known_k)`` around the polygon
    ``vertices`` (z units, counter-clockwise): the number of eigenvalues of the pencil
    inside it minus the number of ``known`` values inside it.

    det A comes from an LU factorisation at each point, independently of how ``known``
    was obtained. With every eigenvalue deflated, ``g`` is a constant and the contour is
    cheap to follow; a missed eigenvalue is a zero of ``g`` (winding +1), a spurious
    known value a pole (−1). Adaptive steps: each half-step must change arg g by less
    than π/4 and log|g| by less than 1 (a zero or pole near the contour forces small
    steps). Raises :class:`_Unreliable` if an eigenvalue lies on the contour.
    """
    known = np.zeros(0, dtype=complex) if known is None else np.asarray(known, dtype=complex)
    evals = 0
    cache: dict[complex, tuple[float, float]] = {}

    def at(z: complex) -> tuple[float, float]:
        nonlocal evals
        hit = cache.get(z)
        if hit is not None:
            return hit
        evals += 1
        if evals > max_evals:
            raise _Unreliable("too many evaluations")
        try:
            f = p.factor(z)
        except _Singular:
            raise _Unreliable("an eigenvalue lies on the contour") from None
        dz = z - known
        if np.any(dz == 0):
            raise _Unreliable("a known eigenvalue lies on the contour")
        ph = f.phase() - float(np.sum(np.angle(dz)))
        mag = float(np.sum(np.log(np.abs(f.diag)))) - float(np.sum(np.log(np.abs(dz))))
        cache[z] = (ph, mag)
        return cache[z]

    def wrap(d: float) -> float:
        return (d + math.pi) % (2 * math.pi) - math.pi

    total = 0.0
    nv = len(vertices)
    for k in range(nv):
        a, b = complex(vertices[k]), complex(vertices[(k + 1) % nv])
        ts = np.linspace(0.0, 1.0, 17)
        # segments [t0, t1] along the edge, processed from a to b
        stack = [(float(ts[i]), float(ts[i + 1])) for i in range(len(ts) - 1)][::-1]
        while stack:
            t0, t1 = stack.pop()
            tm = 0.5 * (t0 + t1)
            (p0, m0), (pm, mm), (p1, m1) = (at(a + t * (b - a)) for t in (t0, tm, t1))
            d1, d2 = wrap(pm - p0), wrap(p1 - pm)
            if (abs(d1) < math.pi / 4 and abs(d2) < math.pi / 4
                    and abs(mm - m0) < 1.0 and abs(m1 - mm) < 1.0):
                total += d1 + d2
            else:
                if t1 - t0 < 1e-13:
                    raise _Unreliable("an eigenvalue lies on the contour")
                stack.append((tm, t1))
                stack.append((t0, tm))
    turns = total / (2 * math.pi)
    count = int(round(turns))
    if abs(turns - count) > 0.05:
        raise _Unreliable(f"winding number {turns:.3f} is not an integer")
    return count


def _reciprocal_counter(circuit: Circuit) -> Callable[[float, float], int] | None:
    """Exact eigenvalue count for lossless LC + ideal-transformer networks.

    Returns ``count(w1, w2)``: the number of natural frequencies in ``[w1, w2)``
    (rad/s) by the Sturm/inertia count of :meth:`ReciprocalForm.count_below`, or None
    when the circuit has no reciprocal form (the argument principle is used then).
    """
    form = _reciprocal_form_of(circuit)
    if form is None:
        return None

    def count(w1: float, w2: float) -> int:
        try:
            return int(form.count_below(w2 / _TWO_PI)) - int(form.count_below(w1 / _TWO_PI))
        except (AnalyzerError, ValueError, np.linalg.LinAlgError, RuntimeError) as exc:
            raise _Unreliable(f"reciprocal inertia count failed: {exc}") from None

    return count


# ---- refinement ---------------------------------------------------------------------------

def _orth(x: np.ndarray) -> np.ndarray:
    if x.shape[1] == 1:
        return x / np.linalg.norm(x)
    q, _ = np.linalg.qr(x)
    return q


def _refine(p: _Pencil, z: complex, X: np.ndarray, Y: np.ndarray, *, fixed: int = 0,
            maxit: int = 12) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two-sided block Rayleigh-quotient iteration for the ``m`` eigenvalues near ``z``.

    ``X``, ``Y``: ``(N, m)`` starting right/left vectors (scaled coordinates). The first
    ``fixed`` iterations keep the shift (plain inverse iteration, for random starts).
    Returns ``(zs (m,), X (N, m), Y (N, m))``: eigenvalues and right/left eigenvectors
    of the projected pencil, ``Yᴴ(Gs + zs·Cs)X ≈ 0``.
    """
    X = np.asarray(X, dtype=complex)
    Y = np.asarray(Y, dtype=complex)
    zs = None
    for it in range(maxit):
        f, z = p.factor_near(z)
        X = _orth(f.solve(p.Cs @ X))
        Y = _orth(f.solve(p.CsH @ Y, "H"))
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
            raise _Singular
        gp = Y.conj().T @ (p.Gs @ X)
        cp = Y.conj().T @ (p.Cs @ X)
        new = np.sort_complex(la.eigvals(gp, -cp))
        if it < fixed or not np.all(np.isfinite(new)):
            continue
        done = zs is not None and np.max(np.abs(new - zs)) <= 4e-15 * max(abs(z), 1e-300)
        zs = new
        z_new = complex(np.mean(new))
        if done or abs(z_new - z) <= 1e-15 * abs(z_new):
            break
        z = z_new
    gp = Y.conj().T @ (p.Gs @ X)
    cp = Y.conj().T @ (p.Cs @ X)
    w, vl, vr = la.eig(gp, -cp, left=True, right=True)
    order = np.lexsort((w.real, w.imag))
    return w[order], X @ vr[:, order], Y @ vl[:, order]


@dataclass
class _Cluster:
    """Refined eigenvalues of one (possibly degenerate) group, scaled coordinates."""

    z: np.ndarray  # (m,)
    X: np.ndarray  # (N, m) right
    Y: np.ndarray  # (N, m) left
    residual: np.ndarray  # (m,)


def _clusters(z: np.ndarray) -> list[np.ndarray]:
    """Groups of indices of ``z`` within CLUSTER_RTOL of each other (single linkage)."""
    order = np.lexsort((z.real, z.imag))
    groups: list[list[int]] = []
    for i in order:
        if groups and abs(z[i] - z[groups[-1][-1]]) <= CLUSTER_RTOL * abs(z[i]):
            groups[-1].append(int(i))
        else:
            groups.append([int(i)])
    return [np.array(g) for g in groups]


def _collide(a: _Cluster, b: _Cluster) -> bool:
    """Did two separately refined groups converge onto a common eigenvalue?"""
    d = np.abs(a.z[:, None] - b.z[None, :])
    return bool(np.any(d <= 1e-12 * np.abs(b.z)[None, :]))


def _refine_group(p: _Pencil, z0: np.ndarray, X0: np.ndarray, Y0: np.ndarray,
                  fixed: int = 0) -> _Cluster | None:
    """Refine a group; None if it does not converge to eigenvalues near its start."""
    try:
        zs, X, Y = _refine(p, complex(np.mean(z0)), X0, Y0, fixed=fixed)
    except (_Singular, la.LinAlgError):
        return None
    if not np.all(np.isfinite(zs)):
        return None
    scale = max(float(np.max(np.abs(z0))), 1e-300)
    if np.max(np.abs(np.sort_complex(zs) - np.sort_complex(z0))) > 1e-6 * scale:
        return None  # wandered off: the start was not an eigenvalue (spurious QZ value)
    res = np.array([p.residual(zs[i], X[:, i]) for i in range(zs.size)])
    if np.any(res > 1e-8):
        return None
    return _Cluster(zs, X, Y, res)


# ---- regions ---------------------------------------------------------------------------------

def _region(lo: float, hi: float) -> list[complex]:
    """The search trapezoid T (z units), counter-clockwise."""
    return [lo * (1 + 1j), hi * (1 + 1j), hi * (-1 + 1j), lo * (-1 + 1j)]


def _inside(poly: Sequence[complex], z: complex, rtol: float = 0.0) -> bool:
    """Point in convex counter-clockwise polygon (boundary included within rtol·|z|)."""
    n = len(poly)
    tol = rtol * abs(z)
    for k in range(n):
        a, b = poly[k], poly[(k + 1) % n]
        e = b - a
        cross = e.real * (z - a).imag - e.imag * (z - a).real
        if cross < -tol * abs(e):
            return False
    return True


def _clip(poly: Sequence[complex], axis: str, value: float, keep_below: bool) -> list[complex]:
    """Sutherland–Hodgman clip of a convex polygon by ``Re z ≤ value`` (axis "x") or
    ``Im z ≤ value`` (axis "y"); ``keep_below=False`` keeps the other side."""
    def coord(z: complex) -> float:
        return z.real if axis == "x" else z.imag

    def keep(z: complex) -> bool:
        return coord(z) <= value if keep_below else coord(z) >= value

    out: list[complex] = []
    n = len(poly)
    for k in range(n):
        a, b = poly[k], poly[(k + 1) % n]
        if keep(a):
            out.append(a)
        if keep(a) != keep(b):
            t = (value - coord(a)) / (coord(b) - coord(a))
            out.append(a + t * (b - a))
    return out


# ---- eigen-analysis: dense -----------------------------------------------------------------

def _dense_eigen(p: _Pencil, lo: float, hi: float, notes: list[str]
                 ) -> tuple[list[_Cluster], int, list[complex], np.ndarray]:
    """All eigenvalues with lo ≤ Im z ≤ hi by QZ, refined.

    Also returns the number of zero eigenvalues, the (refined) eigenvalues with
    Re z > 0 anywhere (1/s), and every finite eigenvalue (z units; the refined values
    where refined) for deflating the independent count."""
    a, b = p.Gs.toarray(), -p.Cs.toarray()
    try:
        (alpha, beta), vl, vr = la.eig(a, b, left=True, right=True, homogeneous_eigvals=True)
    except (la.LinAlgError, ValueError) as exc:  # QZ did not converge / non-finite entries
        raise AnalyzerError(f"the eigen-analysis failed ({exc}): the element values are too "
                            "extreme for this band") from None
    finite = np.abs(beta) > 1e-12 * np.abs(alpha)
    z = np.full(alpha.shape, np.inf + 0j)
    z[finite] = alpha[finite] / beta[finite]
    zf = z[finite]
    zero = int(np.count_nonzero(np.abs(zf) < 1e-6 * min(lo, 1.0)))
    pick = finite & (z.imag >= lo * (1 - 1e-6)) & (z.imag <= hi * (1 + 1e-6))
    idx = np.nonzero(pick)[0]
    clusters: list[_Cluster] = []
    chosen: list[np.ndarray] = []  # the QZ indices behind each cluster
    for g in _clusters(z[idx]):
        sel = idx[g]
        c = _refine_group(p, z[sel], vr[:, sel], vl[:, sel])
        if c is None:
            notes.append(f"discarded a spurious eigenvalue estimate near "
                         f"{abs(z[sel][0].imag) * p.s0 / _TWO_PI:.6g} Hz (QZ value that does "
                         "not refine to an eigenvalue: ill-conditioned infinite eigenvalues)")
            continue
        if clusters and _collide(clusters[-1], c):
            # two groups converged onto one eigenvalue: refine them together as a block
            both = np.concatenate([chosen[-1], sel])
            merged = _refine_group(p, z[both], vr[:, both], vl[:, both])
            if merged is None:
                notes.append(f"two eigenvalue estimates near {c.z[0].imag * p.s0 / _TWO_PI:.6g} Hz "
                             "refine to one value; kept once")
                continue
            clusters.pop()
            chosen.pop()
            c, sel = merged, both
        if c is not None:
            clusters.append(c)
            chosen.append(sel)
            z[sel] = c.z  # (same multiset, refined) for the deflated count
    # growing modes anywhere in the spectrum (active elements, wrong polarities)
    growing = finite & (z.real > 1e-8 * np.abs(z)) & (np.abs(z) >= 1e-6 * min(lo, 1.0)) \
        & (np.abs(z) < 1e8)
    unstable: list[complex] = []
    for i in np.nonzero(growing)[0]:
        c = _refine_group(p, z[i:i + 1], vr[:, i:i + 1], vl[:, i:i + 1])
        zi = complex(c.z[0]) if c is not None else complex(z[i])
        if abs(zi.imag) <= 1e-12 * abs(zi):  # a real eigenvalue (rounding may leave −0.0 or −1e-17j)
            zi = complex(zi.real, 0.0)
        if zi.real > 1e-9 * abs(zi) and zi.imag >= 0:  # one of each conjugate pair
            unstable.append(zi * p.s0)
    return clusters, zero, unstable, z[finite]


# ---- eigen-analysis: sparse ------------------------------------------------------------------

def _arnoldi_near(p: _Pencil, centre: complex, k: int) -> np.ndarray:
    """The ``k`` eigenvalues nearest ``centre`` by shift-invert Arnoldi (z units)."""
    from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigs

    f, centre = p.factor_near(centre)
    op = LinearOperator((p.n, p.n), matvec=lambda x: f.solve(p.Cs @ x), dtype=complex)
    v0 = np.random.default_rng(3).standard_normal(p.n) + 0j
    k = int(min(k, p.n - 2))
    try:
        theta = eigs(op, k=k, which="LM", v0=v0, return_eigenvectors=False,
                     maxiter=max(300, 20 * k))
    except ArpackNoConvergence as exc:
        theta = exc.eigenvalues
    theta = np.asarray(theta)
    theta = theta[np.abs(theta) > 0]
    return centre - 1.0 / theta


def _null_basis(p: _Pencil, z: complex, m: int) -> _Cluster | None:
    """Refine an ``m``-fold eigenvalue from random starts (block inverse iteration)."""
    rng = np.random.default_rng(5)
    X0 = rng.standard_normal((p.n, m)) + 1j * rng.standard_normal((p.n, m))
    Y0 = rng.standard_normal((p.n, m)) + 1j * rng.standard_normal((p.n, m))
    return _refine_group(p, np.full(m, z), X0, Y0, fixed=3)


def _sparse_eigen(p: _Pencil, lo: float, hi: float, count: Callable[[list[complex]], int],
                  notes: list[str]) -> tuple[list[_Cluster], int | None]:
    """Eigenvalues in the trapezoid T by shift-invert Arnoldi in sub-regions whose
    eigenvalue count is known; a region not fully accounted for is split in two."""
    top = _region(lo, hi)
    try:
        total = count(top)
    except _Unreliable as exc:
        notes.append(f"independent count failed ({exc}); sparse search not certified")
        total = None
    found: list[_Cluster] = []
    queue: list[tuple[list[complex], int | None]] = [(top, total)]
    budget = 400
    while queue and budget > 0:
        budget -= 1
        poly, n = queue.pop()
        if n == 0:
            continue
        zs = np.array(poly)
        xmin, xmax, ymin, ymax = zs.real.min(), zs.real.max(), zs.imag.min(), zs.imag.max()
        centre = complex(0.5 * (xmin + xmax), 0.5 * (ymin + ymax))
        if n is None:
            want = 30
        else:
            want = max(2 * n + 4, n + 8)
        got: list[_Cluster] = []
        for _ in range(3 if n is None or n <= SLICE_MAX else 0):  # big regions: split first
            cand = _arnoldi_near(p, centre, want)
            cand = cand[[_inside(poly, complex(c), 1e-12) for c in cand]]
            got = []
            for g in _clusters(cand):
                # a fresh random block of the group's size; the Arnoldi values seed the shift
                c = _null_basis(p, complex(np.mean(cand[g])), len(g))
                if c is not None:
                    got.append(c)
            have = sum(c.z.size for c in got)
            if n is None or have >= n or want >= p.n - 2:
                break
            want = min(2 * want, p.n - 2)
        have = sum(c.z.size for c in got)
        if n is None or have == n:
            found.extend(got)
            continue
        size = max(xmax - xmin, ymax - ymin)
        if size <= 1e-9 * abs(centre) and len(got) == 1:
            # one distinct eigenvalue whose multiplicity Arnoldi did not resolve
            c = _null_basis(p, complex(np.mean(got[0].z)), n)
            if c is not None:
                found.append(c)
                continue
        # split across the band (or, for a very flat box, across its width), slightly off
        # centre so that the cut never runs along the imaginary axis
        for frac in (0.5123, 0.4871, 0.5377):
            if xmax - xmin > 50 * (ymax - ymin):
                v, axis = xmin + frac * (xmax - xmin), "x"
            else:
                v, axis = ymin + frac * (ymax - ymin), "y"
            a_poly = _clip(poly, axis, v, True)
            b_poly = _clip(poly, axis, v, False)
            try:
                na = count(a_poly)
            except _Unreliable:
                continue
            queue.append((a_poly, na))
            queue.append((b_poly, n - na))
            break
        else:
            notes.append("sparse search: could not split a region around "
                         f"{abs(centre.imag) * p.s0 / _TWO_PI:.6g} Hz")
            found.extend(got)
    if queue:
        notes.append("sparse search stopped on its region budget; some modes may be missing")
    # the same eigenvalue seen from two regions (on a shared edge) counts once
    merged: list[_Cluster] = []
    for c in sorted(found, key=lambda c: (c.z[0].imag, c.z[0].real)):
        if merged and abs(merged[-1].z[0] - c.z[0]) <= CLUSTER_RTOL * abs(c.z[0]) \
                and merged[-1].z.size == c.z.size:
            continue
        merged.append(c)
    return merged, total


# ---- modes ---------------------------------------------------------------------------------------

@dataclass
class _Mode:
    z: complex
    x: np.ndarray  # (N,) circuit units, normalised
    participation: float
    residual: float
    group: int
    multiplicity: int


def _modes(p: _Pencil, clusters: list[_Cluster]) -> list[_Mode]:
    """Normalised mode vectors (see the module docstring for the rule)."""
    out: list[_Mode] = []
    nn = p.nn
    bnorm = np.linalg.norm(p.bs)
    for gi, c in enumerate(clusters):
        m = c.z.size
        X, Y, zs = c.X, c.Y, c.z
        spread = float(np.max(np.abs(zs - np.mean(zs)))) if m > 1 else 0.0
        if m > 1 and spread <= 1e-12 * abs(np.mean(zs)) and nn >= m:
            # degenerate: a deterministic basis, identity at m pivot nodes
            V = (p.d2[:, None] * X)[:nn]
            _, _, piv = la.qr(V.T, pivoting=True, mode="economic")
            pivots = np.sort(piv[:m])
            T = np.linalg.inv(V[pivots])
            X = X @ T
            zs = np.full(m, complex(np.mean(zs)))
        M = Y.conj().T @ (p.Cs @ X)
        try:
            Yhat = Y @ np.linalg.inv(M).conj().T  # biorthogonal: Ŷᴴ·Cs·X = I
        except np.linalg.LinAlgError:
            Yhat = Y
        for i in range(m):
            x = p.d2 * X[:, i]
            v = x[:nn]
            if nn:
                mags = np.abs(v)
                big = mags.max()
                ref = int(np.argmax(mags >= (1 - 1e-9) * big))
                x = x / (v[ref] / abs(v[ref]) * big)
            yh = Yhat[:, i]
            part = float(abs(np.vdot(yh, p.bs)) / (np.linalg.norm(yh) * bnorm)) if bnorm > 0 else 0.0
            out.append(_Mode(complex(zs[i]), x, part, float(c.residual[min(i, c.residual.size - 1)]),
                             gi, m))
    return out


# ---- bench emulation ---------------------------------------------------------------------------

@dataclass
class _Peak:
    omega: float
    ratio: float  # refined height / larger sampled neighbour


def _node_voltages(p: _Pencil, omega: np.ndarray) -> np.ndarray:
    """``(F, n_nodes)`` node voltages driven by the circuit's sources (V; inf at a pole)."""
    x = p.solve_omegas(omega)
    return x[:, :p.nn] * p.d2[None, :p.nn]


def _response(p: _Pencil, omega: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """``(F,)`` response R = Σ_n w_n·|V_n|² (V²; all w_n = 1 by default; inf at a pole)."""
    v = _node_voltages(p, omega)
    with np.errstate(over="ignore", invalid="ignore"):
        a = np.abs(v) ** 2
        r = np.sum(a if weights is None else a * weights[None, :], axis=1)
    r[~np.isfinite(r)] = np.inf
    return r


def _inv_r_slope(p: _Pencil, omega: float, weights: np.ndarray | None = None
                 ) -> tuple[float, float]:
    """``(d(1/R)/dω, R)`` at one frequency; (0, inf) exactly at a pole."""
    z = 1j * omega / p.s0
    try:
        f = p.factor(z)
    except _Singular:
        return 0.0, math.inf
    x = f.solve(p.bs.astype(complex))
    dx = -f.solve((1j / p.s0) * (p.Cs @ x))
    v = x[:p.nn] * p.d2[:p.nn]
    dv = dx[:p.nn] * p.d2[:p.nn]
    w = np.ones(p.nn) if weights is None else weights
    r = float(np.sum(w * np.abs(v) ** 2))
    if not np.isfinite(r) or r == 0:
        return 0.0, (math.inf if not np.isfinite(r) else 0.0)
    dr = 2.0 * float(np.sum(w * (v.conj() * dv).real))
    return -(dr / r) / r, r


def _peaks_on_grid(p: _Pencil, omega: np.ndarray, ref: str = "neighbours",
                   weights: np.ndarray | None = None) -> list[_Peak]:
    """Local maxima of R (see :func:`_response`) on a grid, each refined by Brent on
    d(1/R)/dω.

    A peak's ``ratio`` is its refined height over the larger of its two sampled
    neighbours (``ref="neighbours"``) or over the lower end of the grid (``"ends"``).
    """
    from scipy.optimize import brentq

    if omega.size < 3:
        return []
    r = _response(p, omega, weights)
    inner = np.nonzero((r[1:-1] > r[:-2]) & (r[1:-1] >= r[2:]))[0] + 1
    peaks: list[_Peak] = []
    for i in inner:
        if not np.isfinite(r[i]):
            peaks.append(_Peak(float(omega[i]), math.inf))
            continue
        pts = (omega[i - 1], omega[i], omega[i + 1])
        vals = [_inv_r_slope(p, w, weights) for w in pts]
        if any(math.isinf(v[1]) for v in vals):
            w = pts[[math.isinf(v[1]) for v in vals].index(True)]
            peaks.append(_Peak(float(w), math.inf))
            continue
        br = None
        if vals[0][0] < 0 < vals[1][0]:
            br = (pts[0], pts[1])
        elif vals[1][0] < 0 < vals[2][0]:
            br = (pts[1], pts[2])
        elif vals[0][0] < 0 < vals[2][0]:
            br = (pts[0], pts[2])
        if br is None:
            w = float(omega[i])
        else:
            try:
                w = brentq(lambda t: _inv_r_slope(p, t, weights)[0], br[0], br[1],
                           xtol=1e-15 * br[0], rtol=1e-15, maxiter=200)
            except (ValueError, RuntimeError):
                w = float(omega[i])
        rw = _inv_r_slope(p, w, weights)[1]
        base = max(r[i - 1], r[i + 1]) if ref == "neighbours" else min(r[0], r[-1])
        ratio = rw / base if base > 0 else math.inf
        peaks.append(_Peak(float(w), float(ratio)))
    return peaks


def _tolerance(z: complex) -> float:
    """Relative distance within which a bench peak matches a mode of eigenvalue z."""
    sigma = -z.real
    if abs(sigma) <= UNDAMPED_RTOL * abs(z):
        return 1e-7
    q = abs(z) / (2 * abs(sigma))
    return max(1e-7, 1.0 / q)


def _bench(p: _Pencil, modes: list[_Mode], w_lo: float, w_hi: float, points: int | None,
           notes: list[str]) -> tuple[dict[int, float], list[float]]:
    """Sweep the circuit's sources; returns ``{mode index: peak ω}`` and the peaks (rad/s)."""
    if not np.any(p.bs):
        notes.append("no independent source with a non-zero AC value: the bench sweep was "
                     "skipped and no mode is marked excited")
        return {}, []
    n_modes = len(modes)
    if points is None:
        # dense enough to separate neighbouring modes; the local search below catches
        # any mode the grid still misses, so large (sparse) systems sample more thinly
        per_mode = 100 if p.dense else 20
        points = int(min(20000, max(1000, per_mode * n_modes)))
    points = max(int(points), 3)
    step = (w_hi / w_lo) ** (1.0 / max(points - 1, 1))
    grid = w_lo * step ** np.arange(-2, points + 2)
    peaks = _peaks_on_grid(p, grid)
    lossless = all(abs(m.z.real) <= UNDAMPED_RTOL * abs(m.z) for m in modes)
    if lossless:
        peaks = [pk for pk in peaks if pk.ratio >= POLE_RATIO]
    peaks = [pk for pk in peaks if w_lo * (1 - 1e-9) <= pk.omega <= w_hi * (1 + 1e-9)]
    omegas = np.array([m.z.imag * p.s0 for m in modes])
    matched: dict[int, float] = {}
    unmatched: list[_Peak] = []

    def assign(pk: _Peak, only: Sequence[int] | None = None) -> bool:
        cands = range(n_modes) if only is None else only
        best, best_d = None, math.inf
        for k in cands:
            d = abs(pk.omega - omegas[k]) / omegas[k]
            if d <= _tolerance(modes[k].z) and d < best_d:
                best, best_d = k, d
        if best is None:
            return False
        for k in range(n_modes):  # the whole degenerate group shares the peak
            if modes[k].group == modes[best].group:
                matched.setdefault(k, pk.omega)
        return True

    for pk in peaks:
        if not assign(pk):
            unmatched.append(pk)
    # modes the sources drive but the coarse grid missed: look closer
    rel = step - 1.0
    for k, m in enumerate(modes):
        if k in matched or m.participation < PARTICIPATION_MIN:
            continue
        if abs(m.z.real) > UNDAMPED_RTOL * abs(m.z):
            # damped: a linear grid over a few bandwidths
            h = max(3.0 * rel, 4.0 * abs(m.z.real) / abs(m.z))
            local, ref = omegas[k] * (1.0 + np.linspace(-h, h, 48)), "neighbours"
        else:
            # undamped: close in on the pole geometrically from both sides, so a weakly
            # driven mode (small residue) still stands out above its background
            d = 10.0 ** -np.arange(3.0, 13.5, 0.5)
            local, ref = omegas[k] * np.concatenate([1 - d, (1 + d)[::-1]]), "ends"
        local = local[local > 0]
        for pk in _peaks_on_grid(p, local, ref):
            if lossless and pk.ratio < POLE_RATIO:
                continue
            if assign(pk, [k]):
                peaks.append(pk)
                break
        if k in matched or ref == "ends":
            continue
        # a damped mode masked in the total response may still peak at a single node
        # (the bench operator probes node by node): the nodes where the mode is largest
        v = _node_voltages(p, local)
        mags = np.abs(v)
        has_max = np.any((mags[1:-1] > mags[:-2]) & (mags[1:-1] >= mags[2:]), axis=0)
        shape = np.abs(m.x[:p.nn])
        for node in [n for n in np.argsort(-shape) if has_max[n]][:8]:
            w = np.zeros(p.nn)
            w[node] = 1.0
            hit = next((pk for pk in _peaks_on_grid(p, local, ref, w) if assign(pk, [k])), None)
            if hit is not None:
                peaks.append(hit)
                break
    if unmatched:
        fs = ", ".join(f"{pk.omega / _TWO_PI:.10g}" for pk in unmatched[:10])
        more = f" … ({len(unmatched)} in all)" if len(unmatched) > 10 else ""
        notes.append(f"bench sweep: response peak(s) at {fs}{more} Hz match no eigenvalue of "
                     "the network")
    return matched, sorted(pk.omega for pk in peaks)


# ---- the reciprocal (lossless) path ---------------------------------------------------------------

#: reciprocal path: the bench grid sweep is run up to this many DOFs (above, the exact
#: modal participation alone decides ``excited``)
RECIPROCAL_BENCH_N = 400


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


def _reciprocal_form_of(circuit: Circuit):
    """The :mod:`analyzer.reciprocal` form of a lossless circuit, or None."""
    if not circuit.is_lossless():
        return None
    from .reciprocal import reciprocal_form

    try:
        return reciprocal_form(circuit)
    except (AnalyzerError, NotImplementedError, ValueError, TypeError, np.linalg.LinAlgError):
        return None


def _reciprocal_resonances(circuit: Circuit, form, f_lo: float, fmax_hz: float,
                           points: int | None, result: ResonanceResult) -> ResonanceResult:
    """Resonances of a lossless reciprocal network from the real symmetric K − ω²M.

    The eigenpairs come from :meth:`ReciprocalForm.eigenpairs`: dense or spectrum
    slicing, complete by construction and certified by the inertia counts at the band
    edges (``count`` / ``eigen_count``). Every mode is undamped (Q = None); its node
    voltages are jω·T·q, normalised by the module's rule (real). ``participation`` is
    |qᵀ·Tᵀi|/(‖T·q‖·‖i‖), the modal force of the sources, exactly; a lossless mode
    with a non-zero modal force is a pole of the bench response, so ``excited`` is
    participation ≥ PARTICIPATION_MIN and ``peak_hz`` the mode's frequency. For
    networks up to :data:`RECIPROCAL_BENCH_N` DOFs the bench is also swept on a log
    grid (the fast reciprocal sweep) and every sampled response maximum must bracket
    a driven mode, else it is reported in ``warnings``.
    """
    import warnings as _w

    from .reciprocal import quadratic_norms

    notes = result.warnings
    result.method = "reciprocal-eigen"
    result.count_method = "reciprocal-sturm"
    lo_hz, hi_hz = f_lo * (1 - 1e-10), fmax_hz * (1 + 1e-10)
    with _w.catch_warnings():
        _w.simplefilter("ignore", RuntimeWarning)
        lam, Q = form.eigenpairs(lo_hz, hi_hz)
    found, expected = form.last_certificate
    result.count, result.eigen_count = expected, found
    try:  # the rigid-body (0 Hz) modes: an inertia count far below the band
        result.zero_eigenvalues = form.count_below(1e-6 * f_lo)
    except (AnalyzerError, RuntimeError, ValueError):
        result.zero_eigenvalues = None
    if found != expected:
        notes.append(f"independent count ({result.count_method}) finds {expected} "
                     f"eigenvalue(s) with {f_lo:g} <= f <= {fmax_hz:g} Hz and Q > 0.707, the "
                     f"eigen-analysis {found}")
    nodes = list(form.nodes)
    nn = len(nodes)
    index = form.node_index  # node → row of T (read only)
    k = lam.size
    omega = np.sqrt(np.maximum(lam, 0.0))
    inj = form.injection if form.injection is not None else np.zeros(nn, dtype=complex)
    Q = np.ascontiguousarray(Q)
    # ‖(K − λM)q‖/‖q‖ per mode (free from the inverse iteration route, else through G)
    rnorm = form.residual_norms(lam, Q) if k else np.zeros(0)
    load = form.load
    if k:  # Qᵀ·load without a complex copy of Q
        force = (Q.T @ np.ascontiguousarray(load.real)).astype(complex)
        if np.any(load.imag):
            force += 1j * (Q.T @ np.ascontiguousarray(load.imag))
    else:
        force = np.zeros(0, dtype=complex)
    # degenerate groups: the deterministic basis of the general path (identity at pivots)
    multiplicity = np.ones(k, dtype=int)
    close = np.flatnonzero(omega[1:] - omega[:-1] <= CLUSTER_RTOL * omega[1:]) + 1 if k > 1 else []
    i = 0
    for c in close:  # c: a mode within CLUSTER_RTOL of the one before it
        if c < i:
            continue
        i = c - 1
        j = i + 1
        while j < k and omega[j] - omega[j - 1] <= CLUSTER_RTOL * omega[j]:
            j += 1
        m = j - i
        V = np.asarray(form.T @ Q[:, i:j])  # (nn, m) node shapes
        if nn >= m:
            _, _, piv = la.qr(V.T, pivoting=True, mode="economic")
            pivots = np.sort(piv[:m])
            Tm = np.linalg.inv(V[pivots])
            Q[:, i:j] = Q[:, i:j] @ Tm
            force[i:j] = Tm.T @ force[i:j]
            rnorm[i:j] = form.residual_norms(lam[i:j], np.ascontiguousarray(Q[:, i:j]))
        omega[i:j] = float(np.mean(omega[i:j]))
        multiplicity[i:j] = m
        i = j
    # ‖T·q‖ per mode without forming the (nn, k) shapes
    tnorm = np.sqrt(np.maximum(quadratic_norms((form.T.T @ form.T).tocsr(), Q), 0.0))
    inj_norm = float(np.linalg.norm(inj))
    if inj_norm > 0 and k:
        with np.errstate(divide="ignore", invalid="ignore"):
            part = np.where(tnorm > 0, np.abs(force) / (tnorm * inj_norm), 0.0)
    else:
        part = np.zeros(k)
    # residuals ‖(K − λM)q‖/((‖K‖ + λ‖M‖)‖q‖)
    if k:
        knorm = _norm2(form.G) ** 2
        mnorm = float(abs(form.M).sum(axis=1).max()) if form.M.nnz else 0.0
        resid = rnorm / (knorm + lam * mnorm)
    else:
        resid = np.zeros(0)
    excited = part >= PARTICIPATION_MIN
    driven = bool(np.any(inj))
    if not driven:
        notes.append("no independent source with a non-zero AC value: the bench sweep was "
                     "skipped and no mode is marked excited")
        excited[:] = False
    elif form.n <= RECIPROCAL_BENCH_N and k:
        _reciprocal_bench(form, omega[excited], _TWO_PI * f_lo, _TWO_PI * fmax_hz, points, notes)
    result.bench_peaks_hz = [float(w / _TWO_PI) for w in omega[excited]]
    shared = {"circuit": circuit, "T": form.T, "Q": Q}
    append = result.resonances.append
    for r, (w, f, ex, pa, mu, re) in enumerate(zip(
            omega.tolist(), (omega / _TWO_PI).tolist(), excited.tolist(), part.tolist(),
            multiplicity.tolist(), resid.tolist())):
        s = complex(0.0, w)
        v = _LazyShape(shared, r)
        append(Resonance(
            frequency_hz=f, voltages=_ArrayMap(nodes, index, v, True),
            q=None, excited=ex, omega=w, s=s, damping_ratio=0.0,
            currents=_LazyCurrents(shared, s, v), participation=pa,
            peak_hz=f if ex else None, multiplicity=mu, residual=re))
    return result


def _reciprocal_bench(form, driven_omega: np.ndarray, w_lo: float, w_hi: float,
                      points: int | None, notes: list[str]) -> None:
    """Cross-check: sweep the sources (log grid), every sampled maximum of
    R = Σ|V_n|² must bracket a driven mode's frequency."""
    n_modes = driven_omega.size
    points = int(min(20000, max(1000, 100 * n_modes))) if points is None else max(int(points), 3)
    step = (w_hi / w_lo) ** (1.0 / max(points - 1, 1))
    grid = w_lo * step ** np.arange(-2, points + 2)
    # nudge grid points that sit exactly on a pole
    if n_modes:
        pos = np.searchsorted(driven_omega, grid)
        for off in (0, -1):
            near = np.clip(pos + off, 0, n_modes - 1)
            hit = np.abs(grid - driven_omega[near]) <= 1e-12 * grid
            grid[hit] *= 1 + 1e-9
    try:
        # big networks: every point solved directly (the modal split would reuse the
        # slicing this sweep is meant to check); small ones: the full modal sum of the
        # dense eigen-decomposition (cheap; their completeness rests on the inertia counts)
        from .reciprocal import MODAL_N

        how = "modal" if form.n <= MODAL_N else "direct"
        v = form.sweep(grid / _TWO_PI, method=how)
    except AnalyzerError:
        return
    with np.errstate(over="ignore", invalid="ignore"):
        r = np.sum(np.abs(v) ** 2, axis=1)
    inner = np.nonzero((r[1:-1] > r[:-2]) & (r[1:-1] >= r[2:]))[0] + 1
    bad = []
    for i in inner:
        a, b = grid[i - 1], grid[i + 1]
        if not (w_lo * (1 - 1e-9) <= grid[i] <= w_hi * (1 + 1e-9)):
            continue
        j = np.searchsorted(driven_omega, a)
        if j < n_modes and driven_omega[j] <= b:
            continue
        # no mode here: a pole the eigen-analysis missed, or a finite maximum between
        # two transmission zeros (not a resonance)? a pole grows on a fine grid
        fine = np.geomspace(a, b, 401)
        try:
            rf = np.sum(np.abs(form.sweep(fine / _TWO_PI, method=how)) ** 2, axis=1)
        except AnalyzerError:
            rf = np.array([np.inf])
        if np.max(rf) >= 1e3 * r[i]:
            bad.append(grid[i])
    if bad:
        fs = ", ".join(f"{w / _TWO_PI:.10g}" for w in bad[:10])
        more = f" … ({len(bad)} in all)" if len(bad) > 10 else ""
        notes.append(f"bench sweep: response peak(s) at {fs}{more} Hz match no eigenvalue of "
                     "the network")


# ---- public entry point ---------------------------------------------------------------------------

def find_resonances(circuit: Circuit | MnaSystem, fmin_hz: float, fmax_hz: float, *,
                    points: int | None = None, check_topology: bool = True,
                    method: str = "auto", form=None) -> ResonanceResult:
    """Every resonance of ``circuit`` with ``fmin_hz ≤ f ≤ fmax_hz`` (see module docstring).

    Parameters
    ----------
    circuit : a :class:`Circuit` (or an assembled :class:`MnaSystem`).
    fmin_hz, fmax_hz : band, Hz, ``0 ≤ fmin < fmax``; fmin = 0 means ``1e-6·fmax``.
    points : number of log-spaced bench sweep points (default 100 per mode in the band,
        20 for systems solved by sparse LU; at least 1000, at most 20000).
    check_topology : run :func:`analyzer.topology.check` first.
    method : ``"auto"`` (default): lossless reciprocal networks (C, L, K, ideal
        transformers, current sources) take the real symmetric path of
        :mod:`analyzer.reciprocal` (see :func:`_reciprocal_resonances`), every other
        circuit the general MNA path; ``"general"`` / ``"reciprocal"`` force one.
    form : a :class:`~analyzer.reciprocal.ReciprocalForm` of ``circuit`` already built.

    Returns
    -------
    ResonanceResult, modes ascending in frequency.

    Raises
    ------
    TopologyError / NetlistError : the circuit cannot be solved (topology check).
    AnalyzerError : a bad band.
    """
    fmin_hz, fmax_hz = float(fmin_hz), float(fmax_hz)
    if not (math.isfinite(fmin_hz) and math.isfinite(fmax_hz)) or fmin_hz < 0 or fmax_hz <= fmin_hz:
        raise AnalyzerError(f"resonance band needs 0 <= fmin < fmax, got {fmin_hz:g} .. {fmax_hz:g} Hz")
    if fmax_hz > MAX_FREQUENCY_HZ:
        raise AnalyzerError(f"resonance band: {fmax_hz:g} Hz is above the supported "
                            f"{MAX_FREQUENCY_HZ:g} Hz")
    if method not in ("auto", "general", "reciprocal"):
        raise ValueError(f"method must be 'auto', 'general' or 'reciprocal', got {method!r}")
    system = circuit if isinstance(circuit, MnaSystem) else None
    circuit = system.circuit if system is not None else circuit
    if method != "general" and form is None:
        circuit.resolve_references()
        form = _reciprocal_form_of(circuit)
    if method == "general":
        form = None
    elif method == "reciprocal" and form is None:
        raise AnalyzerError("method 'reciprocal': the circuit is not a lossless reciprocal "
                            "network (C, L, K, ideal transformers, current sources)")
    if check_topology:
        from .topology import check

        # a reciprocal form certifies a regular pencil (independent constraints, a
        # nonsingular mass matrix and massless block): the graph checks suffice
        check(circuit, matrix=not (form is not None and form.certifies_regular))
    f_lo = max(fmin_hz, LOW_EDGE * fmax_hz)
    if form is not None:
        result = ResonanceResult([], [], fmin_hz=f_lo, fmax_hz=fmax_hz)
        if form.n == 0:
            return result
        return _reciprocal_resonances(circuit, form, f_lo, fmax_hz, points, result)
    if system is None:
        system = MnaSystem.assemble(circuit)
    w_lo, w_hi = _TWO_PI * f_lo, _TWO_PI * fmax_hz
    # Band edges nudged outward so a resonance exactly at fmin or fmax is inside.
    w_lo_c, w_hi_c = w_lo * (1 - 1e-10), w_hi * (1 + 1e-10)
    s0 = math.sqrt(w_lo * w_hi)
    notes: list[str] = []
    result = ResonanceResult([], notes, fmin_hz=f_lo, fmax_hz=fmax_hz)
    if system.size == 0:
        return result
    p = _Pencil(system, s0)
    lo, hi = w_lo_c / s0, w_hi_c / s0
    region = _region(lo, hi)

    recip = _reciprocal_counter(circuit)

    def count(poly: list[complex], known: np.ndarray | None = None) -> int:
        if recip is not None:
            # lossless: every eigenvalue is on the imaginary axis; the regions are T and
            # pieces of it, whose axis segment spans their whole height
            zs = np.array(poly)
            if zs.real.min() > 0 or zs.real.max() < 0:
                return 0
            a = max(zs.imag.min(), lo)
            b = min(zs.imag.max(), hi)
            return recip(a * s0, b * s0) if b > a else 0
        if known is None:
            return _winding_count(p, poly)
        inside = int(np.count_nonzero([_inside(poly, complex(zk)) for zk in known]))
        return inside + _winding_count(p, poly, known)

    result.count_method = "reciprocal-sturm" if recip is not None else "argument-principle"
    if system.size <= DENSE_EIG_LIMIT:
        result.method = "dense-qz"
        clusters, zero, unstable, finite = _dense_eigen(p, lo, hi, notes)
        result.zero_eigenvalues = zero
        result.unstable = unstable
        try:
            result.count = count(region, finite)
        except _Unreliable as exc:
            notes.append(f"independent eigenvalue count failed: {exc}")
    else:
        result.method = "sparse-shift-invert"
        clusters, result.count = _sparse_eigen(p, lo, hi, count, notes)
    in_region = sum(int(np.count_nonzero([_inside(region, complex(z)) for z in c.z]))
                    for c in clusters)
    result.eigen_count = in_region
    if result.count is not None and result.count != in_region:
        notes.append(f"independent count ({result.count_method}) finds {result.count} "
                     f"eigenvalue(s) with {f_lo:g} <= f <= {fmax_hz:g} Hz and Q > 0.707, the "
                     f"eigen-analysis {in_region}")
    modes = [m for m in _modes(p, clusters) if lo <= m.z.imag <= hi]
    modes.sort(key=lambda m: (m.z.imag, m.group))
    if result.unstable:
        fastest = max(result.unstable, key=lambda s: s.real)
        notes.append(f"the network is active: {len(result.unstable)} natural frequenc"
                     f"{'y has' if len(result.unstable) == 1 else 'ies have'} Re s > 0 and "
                     f"grow{'s' if len(result.unstable) == 1 else ''} with time (fastest s = "
                     f"{fastest.real:.6g}{fastest.imag:+.6g}j 1/s); check controlled-source and "
                     "transformer polarities and K couplings")
    matched, peaks = _bench(p, modes, w_lo, w_hi, points, notes)
    result.bench_peaks_hz = [w / _TWO_PI for w in peaks]
    nodes, branches = system.nodes, system.branches
    nn = len(nodes)
    unseen: list[float] = []
    for k, m in enumerate(modes):
        s = complex(m.z) * s0
        undamped = abs(s.real) <= UNDAMPED_RTOL * abs(s)
        x = m.x
        if undamped:
            s = complex(0.0, s.imag)
            v = x[:nn]
            if nn and float(np.max(np.abs(v.imag))) <= 1e-7:
                volts: dict[str, complex] = {n: float(v[i].real) for i, n in enumerate(nodes)}
            else:
                volts = {n: complex(v[i]) for i, n in enumerate(nodes)}
            q = None
            zeta = 0.0
        else:
            volts = {n: complex(x[i]) for i, n in enumerate(nodes)}
            sigma = -s.real
            q = abs(s) / (2.0 * sigma)
            zeta = sigma / abs(s)
        excited = k in matched and (m.participation >= PARTICIPATION_MIN or m.multiplicity == 1)
        if not excited and m.participation >= PARTICIPATION_WARN and np.any(p.bs):
            unseen.append(s.imag / _TWO_PI)
        result.resonances.append(Resonance(
            frequency_hz=s.imag / _TWO_PI, voltages=volts, q=q, excited=bool(excited),
            omega=s.imag, s=s, damping_ratio=zeta,
            currents={b: complex(x[nn + j]) for j, b in enumerate(branches)},
            participation=m.participation,
            peak_hz=(matched[k] / _TWO_PI) if k in matched else None,
            multiplicity=m.multiplicity, residual=m.residual))
    if unseen:
        fs = ", ".join(f"{f:.10g}" for f in unseen[:10])
        more = f" … ({len(unseen)} in all)" if len(unseen) > 10 else ""
        notes.append(f"bench sweep: {len(unseen)} mode(s) driven by the sources show no response "
                     f"peak (masked by a neighbour or heavily damped): {fs}{more} Hz")
    return result
