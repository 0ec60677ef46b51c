"""The equilibrated MNA pencil ``A(z) = Gs + z·Cs`` in scaled frequency, and its LU factors.

Every general-path computation of :mod:`analyzer.analysis.resonance` (eigen-analysis,
contour counts, bench sweeps) works on a :class:`_Pencil`: the row/column-equilibrated
MNA matrices, frequency-scaled by the band's geometric mean ``s0`` (``z = s/s0``).
"""
from __future__ import annotations

import math
import warnings as _warnings

import numpy as np
import scipy.sparse as sp

from ..mna import MnaSystem


class _LazyLinalg:
    """``scipy.linalg``, imported on first use (it costs ~0.2 s of start-up)."""

    def __getattr__(self, name):
        import scipy.linalg

        return getattr(scipy.linalg, name)


la = _LazyLinalg()

#: dense LU for solves up to this many unknowns; sparse LU (SuperLU) above
DENSE_SOLVE_LIMIT = 60
_TWO_PI = 2.0 * math.pi


class _Singular(Exception):
    """The matrix is exactly singular at the requested point."""


class _Unreliable(Exception):
    """The argument-principle count could not be certified."""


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

            try:  # the pattern's symmetric minimum-degree order (issue 17, item 6)
                self.lu = splu(a.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1,
                               options=dict(SymmetricMode=True))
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
        from ..topology import equilibrate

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
