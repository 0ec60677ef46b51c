"""Fast AC sweeps of general linear networks (issue 16 prototype).

Solves ``(G + jωC)·x = b`` at every ω of a sweep and returns the probe rows of x, for
any MNA system (lossy or lossless, reciprocal or not), faster than one
``scipy.sparse.linalg.splu`` per point by doing once per sweep what does not depend on ω:

1. **Aligned values.** G and C are put on one CSC pattern (the union of theirs), so
   the matrix at ω is ``data = g + ω·c`` on a fixed structure: no sparse addition,
   no format conversion per point.
2. **One fill-reducing order.** The pattern of an MNA matrix is symmetric for R, L, C,
   K, V, I networks and nearly so with controlled sources, so a *symmetric* order
   (minimum degree on A + Aᵀ) is computed once and applied to rows and columns;
   every point is then factored with ``permc_spec="NATURAL"`` and diagonal pivots
   preferred (SuperLU's ``SymmetricMode``). Today's per-point ``splu`` recomputes a
   COLAMD column order and pivots freely, which on a 2-D grid doubles the fill.
3. **Real arithmetic where the structure allows.** If the rows and columns can be
   2-coloured so that every G entry joins (kept row, current-like column) or (flipped
   row, voltage-like column) and every C entry the other two pairings — true for
   lossless networks of L, C, K, ideal transformers, V, I, E, F — then
   ``Ds·(G + jωC)·D`` with Ds, D diagonal of 1 and ∓j is the *real* matrix
   ``G + ω·Ĉ`` (Ĉ = ∓C by row). Same system, same conditioning, a real LU per point
   (about a quarter of the complex flops); the right-hand side, complex in general,
   is two real columns.
4. **Residual-driven iterative refinement.** The normwise backward error of every
   point is computed from its residual (one sparse product); the point is refined
   while it is above :data:`BACKWARD_TOL` (and ``refine`` times in any case), and
   refactored with full partial pivoting (COLAMD, threshold 1) if refinement stalls
   above it. The largest backward error is reported.
5. **Both cores.** SuperLU releases the GIL while it factors and solves, so long
   sweeps are cut into frequency blocks run on :data:`THREADS` threads, each with
   its own copy of the matrix.

Conventions: ω in rad/s; arrays over frequency have frequency first, ``(F, P)``.
Only numpy and scipy are imported; ``concurrent.futures`` only when threads are used.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

__all__ = ["SweepPlan", "SweepStats", "solve_sweep", "real_form_signs", "condense_branches"]

#: SuperLU diagonal pivot threshold in the symmetric mode (a diagonal entry is kept
#: as pivot when |a_jj| >= DIAG_PIVOT * max |a_ij| of its column). Small on purpose:
#: at low ω the lossless MNA has |ωL| << 1 on the diagonal next to ±1 incidences, and
#: a threshold of 0.1 pivots off the diagonal there, wrecking the order (lc40 at
#: 10 Hz: fill 59k -> 1.6M, 0.9 s for one point). Stability is checked instead: the
#: backward error of every point, refinement, full pivoting when it stays large.
#: (original:
#: as pivot when |a_jj| >= DIAG_PIVOT * max |a_ij| of its column)
DIAG_PIVOT = 1e-6
#: normwise backward error above which a point is refactored with full pivoting
BACKWARD_TOL = 1e-13
#: refinement steps per point (the first always runs when refine >= 1)
MAX_REFINE = 3
#: threads for long sweeps (os.cpu_count() capped), and the work below which one is used
THREADS = max(1, min(2, os.cpu_count() or 1))
THREAD_MIN_WORK = 2e6  # points × fill nnz
#: SuperLU supernode relaxation and panel size. Small values are fastest on MNA
#: matrices (short columns, little dense work): lc40 condensed 1.27 ms per factor
#: with (1, 1) against 1.91 ms with scipy's defaults; (80, 40) is 7x slower.
RELAX, PANEL = 1, 1


@dataclass
class SweepStats:
    """What one :meth:`SweepPlan.solve` did.

    ``backward_error`` is the largest normwise backward error over the points after
    refinement, ‖b − A·x‖∞ / (‖A‖∞·‖x‖∞ + ‖b‖∞); ``repivoted`` counts points that
    needed full partial pivoting.
    """

    n: int = 0
    nnz: int = 0
    fill: int = 0
    real: bool = False
    order: str = ""
    points: int = 0
    threads: int = 1
    refine_steps: int = 0
    repivoted: int = 0
    backward_error: float = 0.0
    extra: dict = field(default_factory=dict)


def _aligned(mats, n: int):
    """One CSC pattern for several (n, n) matrices: (indptr, indices, [values (nnz,) each])."""
    coo = [sp.coo_matrix(m) for m in mats]
    r = np.concatenate([m.row for m in coo])
    k = np.concatenate([m.col for m in coo])
    dt = np.result_type(*[m.dtype for m in coo], np.float64)
    vals, at = [], 0
    for m in coo:
        d = np.zeros(r.size, dt)
        d[at:at + m.nnz] = m.data
        at += m.nnz
        a = sp.csc_matrix((d, (r, k)), shape=(n, n))
        a.sum_duplicates()
        vals.append(a.data)
    return a.indptr, a.indices, vals


def real_form_signs(G: sp.spmatrix, C: sp.spmatrix) -> tuple[np.ndarray, np.ndarray] | None:
    """Row and column classes that make ``Ds·(G + jωC)·D`` real, or None.

    Returns ``(kept, current)``, two (N,) bool arrays: row i is kept (Ds_ii = 1) or
    multiplied by −j; column j is current-like (D_jj = 1) or voltage-like (D_jj = j).
    Then Ds·(G + jωC)·D = G + ω·Ĉ with Ĉ_ij = −C_ij on kept rows and +C_ij on the
    others. It exists iff G_ij ≠ 0 ⇒ kept_i = current_j and C_ij ≠ 0 ⇒ kept_i ≠
    current_j have a solution and G, C are real: a 2-colouring, found here on the
    double cover of the constraint graph (vertex (v, p) reads "v's class is p").
    """
    if np.iscomplexobj(G.data if sp.issparse(G) else G) or np.iscomplexobj(C.data if sp.issparse(C) else C):
        if np.any(sp.coo_matrix(G).data.imag) or np.any(sp.coo_matrix(C).data.imag):
            return None
    from scipy.sparse.csgraph import connected_components

    n = G.shape[0]
    Gc, Cc = sp.coo_matrix(G), sp.coo_matrix(C)
    Gc = Gc if not Gc.nnz else sp.coo_matrix((Gc.data[Gc.data != 0], (Gc.row[Gc.data != 0], Gc.col[Gc.data != 0])), shape=(n, n))
    Cc = Cc if not Cc.nnz else sp.coo_matrix((Cc.data[Cc.data != 0], (Cc.row[Cc.data != 0], Cc.col[Cc.data != 0])), shape=(n, n))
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

    An unknown w qualifies when its equation and column are those of an inductor
    branch current — G_ww = 0 and C_ww < 0 (MNA stamps −L there), every C entry of its
    row and column in other qualifying unknowns (mutual couplings K), no G entry
    joining two qualifying unknowns, no source in its row (b_w = 0) — and it is not
    a probe (``keep``). Then A_WW(ω) = jω·C_WW and the Schur complement onto the rest
    is G_VV + jω·C_VV + (j/ω)·Γ with Γ = G_VW·C_WW⁻¹·G_WV: nodal analysis, exactly.
    """
    G, C = sp.csr_matrix(G), sp.csr_matrix(C)
    n = G.shape[0]
    w = (G.diagonal() == 0) & (np.real(C.diagonal()) < 0) & (np.imag(C.diagonal()) == 0) & (b == 0)
    w[np.asarray(keep, dtype=np.int64)] = False
    Cc, Gc = C.tocoo(), G.tocoo()
    for _ in range(8):  # closure: C couples W only to W, G never joins two W's
        bad = np.zeros(n, dtype=bool)
        m = (Cc.data != 0) & (w[Cc.row] != w[Cc.col])
        bad[Cc.row[m]] = True
        bad[Cc.col[m]] = True
        m = (Gc.data != 0) & w[Gc.row] & w[Gc.col]
        bad[Gc.row[m]] = True
        bad[Gc.col[m]] = True
        bad &= w
        if not bad.any():
            break
        w &= ~bad
    return w


def condense_branches(G, C, b, keep):
    """Eliminate the inductor branch currents: (G', C', Γ, b', index map) or None.

    Returns ``(Gv, Cv, Gam, bv, v)`` with v the (M,) kept unknowns (original rows)
    and the condensed system (Gv + jω·Cv + (j/ω)·Gam)·x_v = bv, or None when nothing
    qualifies or Γ would fill in (C_WW with big coupled blocks).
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
        from scipy.sparse.linalg import spsolve

        X = sp.csr_matrix(spsolve(Cww, Gwv))  # mutual couplings: blocks of C_WW
    Gam = (Gvw @ X).tocsr()
    if Gam.nnz > 4 * (Gvw.nnz + Gwv.nnz) + v.size:
        return None
    return G[v][:, v].tocsr(), C[v][:, v].tocsr(), Gam, np.asarray(b)[v], v


class _Worker:
    """One thread's matrix A(ω) = g + ω·c + γ/ω, in the plan's order."""

    def __init__(self, plan: "SweepPlan"):
        self.plan = plan
        self.A = sp.csc_matrix((plan.g.copy(), plan.indices, plan.indptr), shape=(plan.n, plan.n))
        self.data = np.empty_like(plan.g)
        self.fill = 0

    def point(self, w: float, rhs: np.ndarray, refine: int):
        """Solve at ω = w: (x in plan order (n,) or (n, 2), backward error, repivoted, steps)."""
        from scipy.sparse.linalg import splu

        p = self.plan
        A = self.A
        np.multiply(p.c, w, out=self.data)
        self.data += p.g
        if p.gam is not None:
            self.data += p.gam / w
        A.data = self.data
        repiv = False
        try:
            lu = splu(A, permc_spec="NATURAL", diag_pivot_thresh=DIAG_PIVOT, relax=RELAX,
                      panel_size=PANEL, options=dict(SymmetricMode=True))
        except RuntimeError:  # a zero pivot in the symmetric mode: pivot freely
            lu, repiv = self._full_pivot(A, w), True
        anorm, bnorm = p.anorm(w), np.abs(rhs).max()
        x = lu.solve(rhs)
        r = rhs - A @ x
        be = np.abs(r).max() / (anorm * np.abs(x).max() + bnorm)
        steps = 0
        # refine `refine` times, then while the backward error is above BACKWARD_TOL
        # (LAPACK's xGERFS rule, capped); most points of a stable LU need no step
        while steps < refine or (be > BACKWARD_TOL and steps < MAX_REFINE):
            x = x + lu.solve(r)
            r = rhs - A @ x
            be_new = np.abs(r).max() / (anorm * np.abs(x).max() + bnorm)
            steps += 1
            if be_new > 0.5 * be and steps >= refine:
                be = min(be, be_new)
                break  # stalled
            be = be_new
        if be > BACKWARD_TOL and not repiv:  # the symmetric-mode LU is not good enough
            lu, repiv = self._full_pivot(A, w), True
            x = lu.solve(rhs)
            for _ in range(max(refine, 1)):
                x = x + lu.solve(rhs - A @ x)
                steps += 1
            r = rhs - A @ x
            be = np.abs(r).max() / (anorm * np.abs(x).max() + bnorm)
        self.fill = lu.L.nnz + lu.U.nnz
        return x, be, repiv, steps

    @staticmethod
    def _full_pivot(A, w):
        from scipy.sparse.linalg import splu

        from analyzer.errors import SingularCircuitError

        try:
            return splu(A, permc_spec="COLAMD", diag_pivot_thresh=1.0)
        except RuntimeError as exc:
            raise SingularCircuitError(
                f"the MNA matrix is singular at {w / (2 * math.pi):.6g} Hz ({exc})") from None


class SweepPlan:
    """Everything about ``G + jωC`` that does not depend on ω, computed once.

    Parameters
    ----------
    G, C : (N, N) sparse MNA matrices (S; F and −H as :mod:`analyzer.mna` stamps them).
    b : (N,) the right-hand side (A, V); the condensation needs to know where it is zero.
    rows : (P,) the unknowns wanted (never condensed out).
    order : ``"mmd"`` (SuperLU's minimum degree on A + Aᵀ, the default), ``"colamd"``,
        ``"natural"``, or an explicit permutation of the (condensed) unknowns.
    real : None (use the real form when it exists), False (never).
    condense : eliminate inductor branch currents (nodal analysis), when possible.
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
            g, c = g.real.astype(float), s * c.real
            gam = None if gam is None else s * gam.real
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
        self.inv = np.empty_like(self.perm)
        self.inv[self.perm] = np.arange(n)
        rowsum = lambda v: 0.0 if v is None else np.bincount(self.indices, weights=np.abs(v), minlength=n).max(initial=0.0)
        self._norms = rowsum(self.g), rowsum(self.c), rowsum(self.gam)
        self.nnz = indices.size
        self._b = b

    def full_order(self) -> np.ndarray:
        """The plan's order extended to the full MNA unknowns: (N_full,) permutation
        (condensed unknowns first — each touches only its two nodes — then the rest)."""
        if not self.condensed:
            return self.perm
        w = np.setdiff1d(np.arange(self.n_full), self.keep)
        return np.concatenate([w, self.keep[self.perm]])

    def anorm(self, w: float) -> float:
        """Upper bound of ‖A(ω)‖∞ (for the backward error)."""
        g, c, m = self._norms
        return g + abs(w) * c + (m / abs(w) if m else 0.0)

    @staticmethod
    def _order(indptr, indices, order):
        n = indptr.size - 1
        if not isinstance(order, str):
            return np.asarray(order, dtype=np.int64), "given"
        if order == "natural" or n == 0:
            return np.arange(n), "natural"
        from scipy.sparse.linalg import splu

        spec = {"mmd": "MMD_AT_PLUS_A", "colamd": "COLAMD"}[order]
        # the order depends on the pattern only: factor a diagonally dominant matrix on it
        cols = np.repeat(np.arange(n), np.diff(indptr))
        vals = np.where(indices == cols, n + 1.0, 1.0)
        A = sp.csc_matrix((vals, indices, indptr), shape=(n, n)) + sp.identity(n, format="csc")
        lu = splu(A.tocsc(), permc_spec=spec, diag_pivot_thresh=0.0 if order == "mmd" else 1.0,
                  options=dict(SymmetricMode=order == "mmd"))
        return np.argsort(lu.perm_c), order  # A·Pc = A[:, argsort(perm_c)]

    def solve(self, omega: np.ndarray, *, refine: int = 0, threads: int | None = None,
              stats: SweepStats | None = None) -> np.ndarray:
        """The plan's probe rows of x(ω) = (G + jωC)⁻¹·b at each ω of ``omega`` (F,) rad/s > 0.

        Returns (F, P) complex.
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        if omega.size and not np.all(omega > 0):
            raise ValueError("every ω must be > 0 (the DC point is a separate solve)")
        b = self._b
        rows = self._rows_c
        F = omega.size
        scale = 1.0
        if self.real:
            bs = (np.where(self._kept, 1.0, -1j) * b)[self.perm]  # Ds·b
            if not np.any(bs.imag):
                rhs = bs.real
            elif not np.any(bs.real):  # the usual case: current sources on flipped rows
                rhs, scale = bs.imag, 1j
            else:
                rhs = np.column_stack([bs.real, bs.imag])
            colscale = np.where(self._current[rows], 1.0, 1j) * scale
        else:
            rhs = b.astype(complex)[self.perm]
            colscale = np.ones(rows.size)
        prow = self.inv[rows]
        out = np.empty((F, rows.size), dtype=complex)
        st = stats if stats is not None else SweepStats()
        nth = threads if threads is not None else THREADS
        first = _Worker(self)
        results = {}
        if F:
            results[0] = first.point(omega[0], rhs, refine)
        nth = max(1, min(nth, F - 1)) if F * max(first.fill, 1) >= THREAD_MIN_WORK else 1

        def run(worker, ks):
            return [(k, worker.point(omega[k], rhs, refine)) for k in ks]

        rest = np.arange(1, F)
        if nth > 1 and rest.size:
            from concurrent.futures import ThreadPoolExecutor

            workers = [first] + [_Worker(self) for _ in range(nth - 1)]
            with ThreadPoolExecutor(nth) as ex:
                for acc in ex.map(run, workers, [rest[i::nth] for i in range(nth)]):
                    results.update(acc)
        else:
            results.update(run(first, rest))
        be_max, repiv, steps = 0.0, 0, 0
        for k in range(F):
            x, be, rp, s_ = results[k]
            xs = x[prow] if x.ndim == 1 else x[prow, 0] + 1j * x[prow, 1]
            out[k] = colscale * xs
            if not math.isnan(be):
                be_max = max(be_max, be)
            repiv += rp
            steps += s_
        st.n, st.nnz, st.real, st.order, st.points, st.threads = self.n, self.nnz, self.real, self.order, F, nth
        st.fill, st.refine_steps, st.repivoted, st.backward_error = first.fill, steps, repiv, be_max
        st.extra["condensed"] = self.condensed
        st.extra["n_full"] = self.n_full
        if not np.all(np.isfinite(out)):
            from analyzer.errors import SingularCircuitError

            bad = int(np.argmax(~np.all(np.isfinite(out), axis=1)))
            raise SingularCircuitError(f"the MNA matrix is singular at {omega[bad] / (2 * math.pi):.6g} Hz")
        return out


def solve_sweep(G: sp.spmatrix, C: sp.spmatrix, b: np.ndarray, omega: np.ndarray,
                probes_rows: np.ndarray, *, refine: int = 0, threads: int | None = None,
                order="mmd", condense: bool = True, real: bool | None = None,
                stats: SweepStats | None = None) -> np.ndarray:
    """``(F, P)`` complex probe rows of ``(G + jωC)⁻¹·b`` at each ω of ``omega`` (rad/s, > 0).

    One :class:`SweepPlan` (condensation, real form, order) and :meth:`SweepPlan.solve`;
    ``stats`` (a :class:`SweepStats`) is filled in when given.
    """
    plan = SweepPlan(G, C, b, probes_rows, order=order, real=real, condense=condense)
    return plan.solve(omega, refine=refine, threads=threads, stats=stats)
