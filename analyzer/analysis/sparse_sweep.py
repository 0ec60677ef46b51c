"""Planned sparse sweeps of general MNA systems: what does not depend on ω, done once.

Solves ``(G + jωC)·x = b`` at every ω of a sweep and returns the wanted rows of x, for
any MNA system (lossy or lossless, reciprocal or not), much faster than one
``scipy.sparse.linalg.splu`` per point (today's 2-D grids: 3–5×), with the accuracy
of an equilibrated, iteratively refined solve:

1. **Aligned values.** G and C are put on one CSC pattern (the union of theirs), so the
   matrix at ω is ``data = g + ω·c`` on a fixed structure: no sparse addition and no
   format conversion per point.
2. **Inductor branches condensed.** An unknown that is an inductor's branch current
   (K couplings included) and not wanted is eliminated exactly: the Schur complement
   onto the rest is ``G_VV + jω·C_VV + (j/ω)·Γ`` with ``Γ = G_VW·C_WW⁻¹·G_WV``, nodal
   analysis for that part of the circuit (an LC grid: 4,720 unknowns → 1,600).
3. **Real arithmetic where the structure allows.** If rows and columns 2-colour so
   that every G entry joins (kept row, current-like column) or (flipped row,
   voltage-like column) and every C (and Γ) entry the other two pairings — lossless
   networks of L, C, K, ideal transformers, V, I, E, F — then ``Ds·(G + jωC)·D`` with
   Ds, D diagonal of 1 and ∓j is the real matrix ``G + ω·Ĉ``: the same system and
   conditioning, a real LU per point (a quarter of the complex flops); a complex
   right-hand side is two real columns.
4. **One fill-reducing order.** MNA patterns are symmetric for R L C K V I networks and
   nearly so with controlled sources, so a *symmetric* order (minimum degree on
   A + Aᵀ) is computed once and applied to rows and columns; every point is factored
   in that order (``permc_spec="NATURAL"``) with diagonal pivots preferred (SuperLU's
   ``SymmetricMode``). A per-point ``splu`` recomputes a COLAMD column order and
   pivots freely, which doubles the fill on a 2-D grid (lc40: 129 k → 40 k non-zeros
   in L + U) and multiplies it by 4 on a random graph (issue 17, item 6).
5. **Equilibrated and refined.** Each point's matrix is scaled by powers of two (exact)
   in rows and columns (LAPACK ?geequ's rule on |G| + ω|C|): MNA rows mix siemens,
   volts per volt and ohms, and unscaled pivoting left componentwise backward errors
   of O(1) and forward errors to ~1e-5 (issue 17, item 3). Then fixed-precision
   iterative refinement with ?gerfs's rule — a step while the componentwise
   (Oettli–Prager) backward error is above 4ε and at least halves, at most
   :data:`REFINE_STEPS` — and, should it stay above :data:`REPIVOT_BERR` (a small
   diagonal pivot), the point is refactored with partial pivoting (COLAMD,
   threshold 1) and refined again. Every point's backward error is kept
   (:attr:`SweepStats.backward_error` is the largest).
6. **Both cores where it pays.** SuperLU releases the GIL while it factors and
   solves, so sweeps with at least :data:`THREAD_MIN_WORK` (points × fill) are cut
   into frequency blocks run on two threads, each with its own matrix; small circuits
   never start a thread.

Conventions: ω in rad/s, > 0 (the condensed system has a Γ/ω term; a DC point is a
plain solve, :class:`~analyzer.analysis.mna.MnaSystem` does it); arrays over frequency
have frequency first, ``(F, P)``. Only numpy and scipy (sparse, sparse.linalg,
sparse.csgraph) are imported; ``concurrent.futures`` only when threads are used.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..errors import SingularCircuitError

__all__ = ["SweepPlan", "SweepStats", "condense_branches", "equilibration_factors", "real_form_signs",
           "solve_sweep"]

#: SuperLU's diagonal pivot threshold in the symmetric mode (a diagonal entry is kept as
#: pivot when |a_jj| ≥ DIAG_PIVOT·max_i |a_ij|). Small on purpose: at low ω a lossless
#: MNA matrix has |ωL| ≪ 1 on the diagonal next to ±1 incidences, and a threshold of
#: 0.1 pivots off the diagonal there and wrecks the order (lc40 at 10 Hz: fill 59 k →
#: 1.6 M, 0.9 s for one point). Stability is checked instead, point by point.
DIAG_PIVOT = 1e-6
#: refinement steps at most per point (LAPACK ?gerfs's ITMAX)
REFINE_STEPS = 5
#: refine while the componentwise backward error is above this (?gerfs: 4ε)
REFINE_BERR = 4 * np.finfo(float).eps
#: a point whose backward error stays above this after refinement is refactored with
#: partial pivoting
REPIVOT_BERR = 1e-12
#: threads for long sweeps, and the work (points × nnz(L + U)) below which one is used
THREADS = max(1, min(2, os.cpu_count() or 1))
THREAD_MIN_WORK = 2e7
# (SuperLU's relax / panel_size keep scipy's defaults: relax = panel_size = 1, a little
# faster on MNA matrices, crashes SuperLU on an exactly singular matrix, scipy 1.17)


@dataclass
class SweepStats:
    """What one :meth:`SweepPlan.solve` did.

    ``method``: ``"sparse-plan"``, ``"dense"`` (:class:`~analyzer.analysis.mna.MnaSystem`'s
    batched LU) or ``"reciprocal-…"`` (the lossless fast path, which computes no
    backward error: None). ``backward_error`` is the largest componentwise
    (Oettli–Prager) backward error over the points, max_i |b − A·x|_i / (|A|·|x| +
    |b|)_i, after refinement (the per-point values are ``point_errors``, (F,));
    ``repivoted`` counts points refactored with partial pivoting; ``fill`` is
    nnz(L + U) of the first point's factor.
    """

    method: str = "sparse-plan"
    n: int = 0
    n_full: int = 0
    nnz: int = 0
    fill: int = 0
    real: bool = False
    condensed: bool = False
    order: str = ""
    points: int = 0
    threads: int = 1
    refine_steps: int = 0
    repivoted: int = 0
    backward_error: float | None = 0.0
    point_errors: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    def as_dict(self) -> dict:
        """The statistics as plain JSON-able values (``point_errors`` left out)."""
        return {"method": self.method, "unknowns": self.n_full, "unknowns_solved": self.n, "nonzeros": self.nnz,
                "fill": self.fill, "real_form": self.real, "condensed": self.condensed,
                "order": self.order, "points": self.points, "threads": self.threads,
                "refinement_steps": self.refine_steps, "repivoted_points": self.repivoted,
                "backward_error": self.backward_error}


def _aligned(mats, n: int):
    """One CSC pattern for several (n, n) matrices: (indptr, indices, [values (nnz,) each])."""
    coo = [sp.coo_matrix(m) for m in mats]
    r = np.concatenate([m.row for m in coo])
    k = np.concatenate([m.col for m in coo])
    dt = np.result_type(*[m.dtype for m in coo], np.float64)
    vals, at = [], 0
    a = None
    for m in coo:
        d = np.zeros(r.size, dt)
        d[at:at + m.nnz] = m.data
        at += m.nnz
        a = sp.csc_matrix((d, (r, k)), shape=(n, n))
        a.sum_duplicates()
        a.sort_indices()
        vals.append(a.data)
    return a.indptr, a.indices, vals


def _nonzero_coo(A, n: int) -> sp.coo_matrix:
    A = sp.coo_matrix(A)
    keep = A.data != 0
    return sp.coo_matrix((A.data[keep], (A.row[keep], A.col[keep])), shape=(n, n))


def real_form_signs(G: sp.spmatrix, C: sp.spmatrix) -> tuple[np.ndarray, np.ndarray] | None:
    """Row and column classes that make ``Ds·(G + jωC)·D`` real, or None.

    Returns ``(kept, current)``, two (N,) bool arrays: row i is kept (Ds_ii = 1) or
    multiplied by −j; column j is current-like (D_jj = 1) or voltage-like (D_jj = j).
    Then Ds·(G + jωC)·D = G + ω·Ĉ with Ĉ_ij = −C_ij on kept rows and +C_ij on the
    others. It exists iff G_ij ≠ 0 ⇒ kept_i = current_j and C_ij ≠ 0 ⇒ kept_i ≠
    current_j have a solution and G, C are real: a 2-colouring, found on the double
    cover of the constraint graph (vertex (v, p) reads "v's class is p").
    """
    from scipy.sparse.csgraph import connected_components

    Gc, Cc = sp.coo_matrix(G), sp.coo_matrix(C)
    if (np.iscomplexobj(Gc.data) and np.any(Gc.data.imag)) or (np.iscomplexobj(Cc.data) and np.any(Cc.data.imag)):
        return None
    n = Gc.shape[0]
    Gc, Cc = _nonzero_coo(Gc, n), _nonzero_coo(Cc, n)
    # vertices: row i -> i, column j -> n + j; doubled: 2v + p
    rg, cg = Gc.row, n + Gc.col
    rc, cc = Cc.row, n + Cc.col
    a = np.concatenate([2 * rg, 2 * rg + 1, 2 * rc, 2 * rc + 1])
    bb = np.concatenate([2 * cg, 2 * cg + 1, 2 * cc + 1, 2 * cc])
    V = 4 * n
    adj = sp.coo_matrix((np.ones(a.size, dtype=np.int8), (a, bb)), shape=(V, V))
    _, lab = connected_components(adj, directed=False)
    lab = lab.reshape(2 * n, 2)
    if np.any(lab[:, 0] == lab[:, 1]):
        return None  # an odd cycle: some entry is both "G-like" and "C-like" (e.g. R ∥ C)
    cls = lab[:, 0] > lab[:, 1]  # the smaller label of each pair is "class 1"
    return cls[:n], cls[n:]


def inductor_branches(G: sp.spmatrix, C: sp.spmatrix, b: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Unknowns that can be condensed out exactly: (N,) bool.

    An unknown w qualifies when its equation and column are those of an inductor branch
    current — G_ww = 0 and C_ww < 0 (MNA stamps −L there), every C entry of its row and
    column in other qualifying unknowns (mutual couplings K), no G entry joining two
    qualifying unknowns, no source in its row (b_w = 0) — and it is not wanted
    (``keep``, row indices). Then A_WW(ω) = jω·C_WW and the Schur complement onto the rest
    is G_VV + jω·C_VV + (j/ω)·Γ with Γ = G_VW·C_WW⁻¹·G_WV: nodal analysis, exactly.
    """
    G, C = sp.csr_matrix(G), sp.csr_matrix(C)
    n = G.shape[0]
    cd = C.diagonal()
    w = (G.diagonal() == 0) & (np.real(cd) < 0) & (np.imag(cd) == 0) & (np.asarray(b) == 0)
    w[np.asarray(keep, dtype=np.int64)] = False
    Cc, Gc = _nonzero_coo(C, n), _nonzero_coo(G, n)
    for _ in range(n + 1):  # closure: C couples W only to W, G never joins two W's
        bad = np.zeros(n, dtype=bool)
        m = w[Cc.row] != w[Cc.col]
        bad[Cc.row[m]] = True
        bad[Cc.col[m]] = True
        m = w[Gc.row] & w[Gc.col]
        bad[Gc.row[m]] = True
        bad[Gc.col[m]] = True
        bad &= w
        if not bad.any():
            break
        w &= ~bad
    return w


def condense_branches(G, C, b, keep):
    """Eliminate the inductor branch currents: ``(Gv, Cv, Γ, bv, v)`` or None.

    v (M,) are the kept unknowns (original rows) and the condensed system is
    ``(Gv + jω·Cv + (j/ω)·Γ)·x_v = bv``; None when nothing qualifies or Γ would fill in
    (big coupled blocks of C_WW).
    """
    w = inductor_branches(G, C, b, keep)
    if not w.any():
        return None
    v = np.flatnonzero(~w)
    wi = np.flatnonzero(w)
    G, C = sp.csr_matrix(G), sp.csr_matrix(C)
    Cww = C[wi][:, wi].tocsc()
    Gvw, Gwv = G[v][:, wi].tocsc(), G[wi][:, v].tocsc()
    if (Cww - sp.diags(Cww.diagonal())).count_nonzero() == 0:
        X = sp.diags(1.0 / Cww.diagonal()) @ Gwv
    else:
        from scipy.sparse.linalg import splu

        try:  # mutual couplings: blocks of C_WW (positive definite for |k| < 1)
            X = sp.csr_matrix(splu(Cww).solve(Gwv.toarray())) if wi.size * v.size <= 4e7 else None
        except RuntimeError:
            X = None
        if X is None:
            return None
    Gam = (Gvw @ X).tocsr()
    Gam.eliminate_zeros()
    if Gam.nnz > 4 * (Gvw.nnz + Gwv.nnz) + v.size:
        return None
    return G[v][:, v].tocsr(), C[v][:, v].tocsr(), Gam, np.asarray(b)[v], v


def _pow2_recip(x: np.ndarray) -> np.ndarray:
    """1/x rounded to a power of two (1 where x is 0 or not finite): scaling by it is exact."""
    out = np.ones_like(x)
    ok = (x > 0) & np.isfinite(x)
    out[ok] = np.exp2(-np.round(np.log2(x[ok])))
    return out


def equilibration_factors(absA) -> tuple[np.ndarray, np.ndarray]:
    """Row and column scale factors (r (N,), c (N,), powers of two) of LAPACK's ?geequ:
    max_j |r_i·a_ij| ≈ 1, then max_i |r_i·a_ij·c_j| ≈ 1. ``absA``: |A| (sparse, or a
    dense (..., N, N) batch, factors then (..., N))."""
    if sp.issparse(absA):
        absA = sp.csr_matrix(absA)
        r = _pow2_recip(np.asarray(absA.max(axis=1).toarray()).ravel())
        c = _pow2_recip(np.asarray((sp.diags(r) @ absA).max(axis=0).toarray()).ravel())
        return r, c
    r = _pow2_recip(absA.max(axis=-1))
    c = _pow2_recip((r[..., :, None] * absA).max(axis=-2))
    return r, c


def backward_errors(A, absA, x: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """The residual b − A·x and the componentwise backward error of x (largest over
    columns): ``(r, berr)``. A, absA sparse (N, N); x, b (N,) or (N, k)."""
    r = b - A @ x
    den = absA @ np.abs(x) + np.abs(b)
    ar = np.abs(r)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(den > 0, ar / den, np.where(ar > 0, np.inf, 0.0))
    return r, float(np.max(q, initial=0.0))


class _Worker:
    """One thread's matrix A(ω) = (g + ω·c + γ/ω), equilibrated, in the plan's order."""

    def __init__(self, plan: "SweepPlan"):
        p = self.plan = plan
        self.A = sp.csc_matrix((p.g.copy(), p.indices, p.indptr), shape=(p.n, p.n))
        self.absA = sp.csc_matrix((np.abs(p.g), p.indices, p.indptr), shape=(p.n, p.n))
        self.fill = 0

    def point(self, w: float, rhs: np.ndarray):
        """Solve at ω = w: (x in plan order (n,) or (n, 2), backward error, repivoted, steps)."""
        from scipy.sparse.linalg import splu

        p = self.plan
        data = p.c * w
        data += p.g
        if p.gam is not None:  # (ω > 0 here)
            data += p.gam / w
        absd = np.abs(data)
        # ?geequ on |A(ω)|: row maxima through the row-sorted copy, then column maxima
        rmax = np.maximum.reduceat(absd[p.byrow], p.rowstart)
        r = _pow2_recip(rmax)
        cmax = np.maximum.reduceat(absd * r[p.indices], p.indptr[:-1])
        c = _pow2_recip(cmax)
        scale = r[p.indices] * c[p.cols]
        A, absA = self.A, self.absA
        A.data = data * scale
        absA.data = absd * scale
        bs = rhs * (r if rhs.ndim == 1 else r[:, None])
        repiv = False
        try:
            lu = splu(A, permc_spec="NATURAL", diag_pivot_thresh=DIAG_PIVOT,
                      options=dict(SymmetricMode=True))
        except RuntimeError:  # a zero pivot in the symmetric mode: pivot freely
            lu, repiv = self._partial_pivot(A, w), True
        y, berr, steps = self._refine(lu, A, absA, bs)
        if berr > REPIVOT_BERR and not repiv:  # a small diagonal pivot: pivot properly
            lu, repiv = self._partial_pivot(A, w), True
            y, berr, more = self._refine(lu, A, absA, bs)
            steps += more
        self.fill = lu.L.nnz + lu.U.nnz
        x = y * (c if y.ndim == 1 else c[:, None])
        return x, berr, repiv, steps

    @staticmethod
    def _refine(lu, A, absA, b):
        """LAPACK ?gerfs's iteration: (y, backward error, steps)."""
        y = lu.solve(b)
        r, berr = backward_errors(A, absA, y, b)
        steps = 0
        while berr > REFINE_BERR and steps < REFINE_STEPS:
            yn = y + lu.solve(r)
            rn, bn = backward_errors(A, absA, yn, b)
            steps += 1
            if not bn <= 0.5 * berr:  # stalled (or worse): keep the better one
                if bn < berr:
                    y, berr = yn, bn
                break
            y, r, berr = yn, rn, bn
        return y, berr, steps

    @staticmethod
    def _partial_pivot(A, w):
        from scipy.sparse.linalg import splu

        try:
            return splu(A, permc_spec="COLAMD", diag_pivot_thresh=1.0)
        except RuntimeError as exc:
            raise SingularCircuitError(
                f"the MNA matrix is singular at {w / (2 * math.pi):.6g} Hz ({exc}); "
                "the frequency is exactly a resonance of a lossless network, "
                "or part of the circuit is undetermined") from None


class SweepPlan:
    """Everything about ``G + jωC`` that does not depend on ω, computed once.

    Parameters
    ----------
    G, C : (N, N) sparse MNA matrices (S and F; the units :mod:`.mna` stamps).
    b : (N,) the right-hand side (A, V); the condensation needs to know where it is 0.
    rows : (P,) the unknowns wanted (never condensed out).
    order : ``"mmd"`` (SuperLU's minimum degree on A + Aᵀ, the default), ``"colamd"``,
        ``"natural"``, or an explicit permutation of the (condensed) unknowns.
    real : None (use the real form when it exists) or False (never).
    condense : eliminate inductor branch currents (nodal analysis) where possible.
    """

    def __init__(self, G: sp.spmatrix, C: sp.spmatrix, b: np.ndarray, rows: np.ndarray, *,
                 order="mmd", real: bool | None = None, condense: bool = True):
        b = np.asarray(b)
        rows = np.asarray(rows, dtype=np.int64)
        self.n_full = G.shape[0]
        red = condense_branches(G, C, b, rows) if condense else None
        if red is None:
            Gam, self.keep = None, np.arange(self.n_full)
        else:
            G, C, Gam, b, self.keep = red
        n = G.shape[0]
        self.n = n
        self.condensed = red is not None
        pos_in = np.full(self.n_full, -1, dtype=np.int64)
        pos_in[self.keep] = np.arange(n)
        self._rows_c = pos_in[rows]
        # Γ enters as (j/ω)·Γ: "C-like" for the real-form colouring
        Clike = C if Gam is None else (abs(sp.csr_matrix(C)) + abs(Gam)) * 1.0
        signs = real_form_signs(G, Clike) if real is not False else None
        self.real = signs is not None
        indptr, indices, vals = _aligned([G, C] + ([Gam] if Gam is not None else []), n)
        g, c = vals[0], vals[1]
        gam = vals[2] if Gam is not None else None
        if self.real:
            kept, current = signs
            s = np.where(kept[indices], -1.0, 1.0)  # Ds·(jX)·D = ∓X on kept / flipped rows
            g, c = np.real(g).astype(float), s * np.real(c)
            gam = None if gam is None else s * np.real(gam)
            self._kept, self._current = kept, current
        else:
            g, c = g.astype(complex), 1j * c.astype(complex)
            gam = None if gam is None else 1j * gam.astype(complex)
        self.perm, self.order = self._order(indptr, indices, order)
        pos = sp.csc_matrix((np.arange(1, indices.size + 1, dtype=float), indices, indptr), shape=(n, n))
        pos = pos[self.perm][:, self.perm].tocsc()
        pos.sort_indices()
        at = pos.data.astype(np.int64) - 1
        self.indptr, self.indices = pos.indptr, pos.indices
        self.g, self.c = g[at], c[at]
        self.gam = None if gam is None else gam[at]
        self.cols = np.repeat(np.arange(n), np.diff(self.indptr))
        self.byrow = np.argsort(self.indices, kind="stable")
        counts = np.bincount(self.indices, minlength=n)
        if n and np.any(counts == 0):  # an empty row: singular at every frequency
            raise SingularCircuitError("the MNA matrix has an empty row: part of the circuit is undetermined")
        self.rowstart = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        self.inv = np.empty_like(self.perm)
        self.inv[self.perm] = np.arange(n)
        self.nnz = int(indices.size)
        self._b = b

    def full_order(self) -> np.ndarray:
        """The plan's order extended to the full MNA unknowns: (N_full,) permutation
        (condensed unknowns first — each touches only its two nodes — then the rest)."""
        if not self.condensed:
            return self.perm
        w = np.setdiff1d(np.arange(self.n_full), self.keep)
        return np.concatenate([w, self.keep[self.perm]])

    @staticmethod
    def _order(indptr, indices, order):
        n = indptr.size - 1
        if not isinstance(order, str):
            return np.asarray(order, dtype=np.int64), "given"
        if order == "natural" or n == 0:
            return np.arange(n), "natural"
        return symmetric_order(indptr, indices, order), order

    def solve(self, omega: np.ndarray, *, threads: int | None = None,
              stats: SweepStats | None = None) -> np.ndarray:
        """The plan's rows of x(ω) = (G + jωC)⁻¹·b at each ω of ``omega`` (F,) rad/s (> 0
        for a condensed plan).

        Returns (F, P) complex. Raises :class:`SingularCircuitError` where the matrix
        is exactly singular (a lossless resonance).
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        if omega.size and not np.all(omega > 0 if self.gam is not None else omega >= 0):
            raise ValueError("every ω must be > 0 (a condensed plan has a Γ/ω term: solve DC "
                             "with condense=False)")
        b = self._b
        rows = self._rows_c
        F = omega.size
        scale = 1.0
        if self.real:
            bs = (np.where(self._kept, 1.0, -1j) * b)[self.perm]  # Ds·b
            if not np.any(bs.imag):
                rhs = np.ascontiguousarray(bs.real)
            elif not np.any(bs.real):  # the usual case: current sources on flipped rows
                rhs, scale = np.ascontiguousarray(bs.imag), 1j
            else:
                rhs = np.column_stack([bs.real, bs.imag])
            colscale = np.where(self._current[rows], 1.0, 1j) * scale
        else:
            rhs = b.astype(complex)[self.perm]
            colscale = np.ones(rows.size)
        prow = self.inv[rows]
        out = np.empty((F, rows.size), dtype=complex)
        st = stats if stats is not None else SweepStats()
        berrs = np.zeros(F)
        nth = THREADS if threads is None else max(1, int(threads))
        first = _Worker(self)
        results = {}

        def point(worker, k):  # only the plan's rows are kept: memory (F, P), never (F, N)
            x, be, rp, s_ = worker.point(omega[k], rhs)
            return (x[prow] if x.ndim == 1 else x[prow, 0] + 1j * x[prow, 1]), be, rp, s_

        if F:
            results[0] = point(first, 0)
        nth = max(1, min(nth, F - 1)) if F * max(first.fill, 1) >= THREAD_MIN_WORK else 1

        def run(worker, ks):
            return [(k, point(worker, k)) for k in ks]

        rest = np.arange(1, F)
        if nth > 1 and rest.size:
            from concurrent.futures import ThreadPoolExecutor

            workers = [first] + [_Worker(self) for _ in range(nth - 1)]
            blocks = np.array_split(rest, nth)  # contiguous frequency blocks
            with ThreadPoolExecutor(nth) as ex:
                for acc in ex.map(run, workers, blocks):
                    results.update(acc)
        else:
            results.update(run(first, rest))
        repiv = steps = 0
        for k in range(F):
            xs, be, rp, s_ = results.pop(k)
            out[k] = colscale * xs
            berrs[k] = be
            repiv += rp
            steps += s_
        st.n, st.n_full, st.nnz, st.real, st.condensed = self.n, self.n_full, self.nnz, self.real, self.condensed
        st.order, st.points, st.threads = self.order, F, nth
        st.fill, st.refine_steps, st.repivoted = first.fill, steps, repiv
        st.point_errors = berrs
        st.backward_error = float(berrs.max(initial=0.0))
        if not np.all(np.isfinite(out)):
            bad = int(np.argmax(~np.all(np.isfinite(out), axis=1)))
            raise SingularCircuitError(f"the MNA matrix is singular at {omega[bad] / (2 * math.pi):.6g} Hz")
        return out


def symmetric_order(indptr: np.ndarray, indices: np.ndarray, order: str = "mmd") -> np.ndarray:
    """A fill-reducing permutation p of a square CSC pattern, (n,): the matrix is to be
    factored as A[p][:, p]. ``"mmd"``: SuperLU's multiple minimum degree on A + Aᵀ;
    ``"colamd"``: its COLAMD column order (on AᵀA). Depends on the pattern only: SuperLU
    factors a diagonally dominant matrix on it and its column permutation is kept."""
    from scipy.sparse.linalg import splu

    n = indptr.size - 1
    spec = {"mmd": "MMD_AT_PLUS_A", "colamd": "COLAMD"}[order]
    cols = np.repeat(np.arange(n), np.diff(indptr))
    vals = np.where(indices == cols, n + 1.0, 1.0)
    A = sp.csc_matrix((vals, indices, indptr), shape=(n, n)) + sp.identity(n, format="csc")
    lu = splu(A.tocsc(), permc_spec=spec, diag_pivot_thresh=0.0 if order == "mmd" else 1.0,
              options=dict(SymmetricMode=order == "mmd"))
    return np.argsort(lu.perm_c)  # A·Pc = A[:, argsort(perm_c)]


def solve_sweep(G: sp.spmatrix, C: sp.spmatrix, b: np.ndarray, omega: np.ndarray, rows: np.ndarray, *,
                threads: int | None = None, order="mmd", condense: bool = True, real: bool | None = None,
                stats: SweepStats | None = None) -> np.ndarray:
    """``(F, P)`` complex rows ``rows`` of ``(G + jωC)⁻¹·b`` at each ω of ``omega`` (rad/s, > 0):
    one :class:`SweepPlan` and its :meth:`~SweepPlan.solve`."""
    plan = SweepPlan(G, C, b, rows, order=order, real=real, condense=condense)
    return plan.solve(omega, threads=threads, stats=stats)
