#!/usr/bin/env python3
"""Issue 16 experiment: per-point sparse direct solvers on the complex MNA system.

For each network and method: the one-off set-up time (ordering / symbolic analysis),
the mean time per frequency point over a sample of the sweep, the fill nnz(L+U), and
the largest relative probe error against a long-double-refined reference.

    python prototype/experiments/solvers.py lc40 rlc40 --points 24 --methods all

Optional solvers are skipped with a note when their package is missing.
"""
from __future__ import annotations

import argparse
import ctypes
import json
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from common import Timer, aligned, load, reference, rel_err, sample


# ---------------------------------------------------------------------------- SuperLU
def m_naive(case, P, g, c):
    """Today: splu of G + jωC at every point (COLAMD ordering recomputed each time)."""
    G, C = case.G, case.C

    def solve(w):
        lu = splu((G + (1j * w) * C).tocsc())
        solve.fill = lu.L.nnz + lu.U.nnz
        return lu.solve(case.b)
    return solve


def _slu_fixed(case, P, g, c, perm, sym):
    n = P.shape[0]
    A = P.copy().astype(complex)
    # permuted pattern, carrying the positions of the aligned values
    Ap = sp.csc_matrix((np.arange(P.nnz, dtype=float) + 1, P.indices, P.indptr), shape=(n, n))
    Ap = Ap[perm][:, perm].tocsc()
    Ap.sort_indices()
    pos = Ap.data.astype(np.int64) - 1
    gp, cp = g[pos], c[pos]
    Ap = sp.csc_matrix((np.zeros(P.nnz, complex), Ap.indices, Ap.indptr), shape=(n, n))
    bp = case.b[perm]
    inv = np.empty_like(perm)
    inv[perm] = np.arange(n)
    opts = dict(SymmetricMode=True) if sym else {}
    thresh = 0.01 if sym else 1.0

    def solve(w):
        Ap.data = gp + (1j * w) * cp
        lu = splu(Ap, permc_spec="NATURAL", diag_pivot_thresh=thresh, options=opts)
        solve.fill = lu.L.nnz + lu.U.nnz
        return lu.solve(bp)[inv]
    del A
    return solve


def m_slu_colamd_once(case, P, g, c):
    """SuperLU, COLAMD column order computed once (first point), NATURAL afterwards."""
    w0 = 2 * np.pi * np.sqrt(case.f[0] * case.f[-1])
    A0 = sp.csc_matrix((g + 1j * w0 * c, P.indices, P.indptr), shape=P.shape)
    perm = np.argsort(splu(A0, permc_spec="COLAMD").perm_c)  # A·Pc = A[:, argsort(perm_c)]
    n = P.shape[0]
    Ac = sp.csc_matrix((np.arange(P.nnz, dtype=float) + 1, P.indices, P.indptr), shape=(n, n))[:, perm].tocsc()
    Ac.sort_indices()
    pos = Ac.data.astype(np.int64) - 1
    gp, cp = g[pos], c[pos]
    Ap = sp.csc_matrix((np.zeros(P.nnz, complex), Ac.indices, Ac.indptr), shape=(n, n))

    def solve(w):
        Ap.data = gp + (1j * w) * cp
        lu = splu(Ap, permc_spec="NATURAL")
        solve.fill = lu.L.nnz + lu.U.nnz
        x = lu.solve(case.b)
        out = np.empty_like(x)
        out[perm] = x
        return out
    return solve


def m_slu_mmd_sym(case, P, g, c):
    """SuperLU, symmetric MMD(A+Aᵀ) order once, applied to rows and columns; diagonal pivots preferred."""
    w0 = 2 * np.pi * np.sqrt(case.f[0] * case.f[-1])
    A0 = sp.csc_matrix((g + 1j * w0 * c, P.indices, P.indptr), shape=P.shape)
    lu = splu(A0, permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True), diag_pivot_thresh=0.01)
    perm = np.argsort(lu.perm_c)  # Pc ones at (i, perm_c[i]): A·Pc = A[:, argsort(perm_c)]
    return _slu_fixed(case, P, g, c, perm, True)


def m_slu_amd_sym(case, P, g, c):
    """SuperLU with a symmetric AMD order (kvxopt.amd, for comparison only)."""
    from kvxopt import amd, spmatrix

    Pc = P.tocoo()
    perm = np.array(amd.order(spmatrix(1.0, Pc.row.tolist(), Pc.col.tolist(), P.shape)), dtype=np.int64).ravel()
    return _slu_fixed(case, P, g, c, perm, True)


def m_slu_metis_sym(case, P, g, c):
    """SuperLU with a METIS nested-dissection order (pymetis, for comparison only)."""
    import pymetis

    S = (P + P.T).tocsr()
    S.setdiag(0)
    S.eliminate_zeros()
    perm, _ = pymetis.nested_dissection(adjacency=None, xadj=S.indptr, adjncy=S.indices)
    return _slu_fixed(case, P, g, c, np.asarray(perm, dtype=np.int64), True)


# ---------------------------------------------------------------------------- SuiteSparse via kvxopt
def _kvx(P):
    from kvxopt import spmatrix
    Pc = P.tocoo()
    I, J = Pc.row.tolist(), Pc.col.tolist()
    order = np.lexsort((Pc.row, Pc.col))  # column-major, as kvxopt stores
    assert np.array_equal(order, np.arange(P.nnz))
    return spmatrix, I, J


def m_umfpack(case, P, g, c):
    """UMFPACK (kvxopt): symbolic analysis once, numeric factorisation per point."""
    from kvxopt import matrix, umfpack
    spmatrix, I, J = _kvx(P)
    n = P.shape[0]
    w0 = 2 * np.pi * np.sqrt(case.f[0] * case.f[-1])
    Fs = umfpack.symbolic(spmatrix(matrix(g + 1j * w0 * c), I, J, (n, n)))

    def solve(w):
        A = spmatrix(matrix(g + (1j * w) * c), I, J, (n, n))
        Fn = umfpack.numeric(A, Fs)
        x = matrix(case.b)
        umfpack.solve(A, Fn, x)
        solve.fill = None
        return np.array(x).ravel()
    return solve


def m_klu(case, P, g, c):
    """KLU (kvxopt): symbolic analysis (BTF + AMD) once, numeric factorisation per point."""
    from kvxopt import klu, matrix
    spmatrix, I, J = _kvx(P)
    n = P.shape[0]
    w0 = 2 * np.pi * np.sqrt(case.f[0] * case.f[-1])
    Fs = klu.symbolic(spmatrix(matrix(g + 1j * w0 * c), I, J, (n, n)))

    def solve(w):
        A = spmatrix(matrix(g + (1j * w) * c), I, J, (n, n))
        Fn = klu.numeric(A, Fs)
        x = matrix(case.b)
        klu.solve(A, Fs, Fn, x)
        solve.fill = None
        return np.array(x).ravel()
    return solve


def m_pyklu(case, P, g, c):
    """PyKLU: its only API factorises from scratch (analysis included) at each point."""
    from PyKLU import Klu
    A = sp.csc_matrix((g.astype(complex), P.indices.astype(np.int32), P.indptr.astype(np.int32)), shape=P.shape)

    def solve(w):
        A.data = g + (1j * w) * c
        solve.fill = None
        return Klu(A).solve(case.b)
    return solve


# ---------------------------------------------------------------------------- MUMPS
def _mumps(case, P, g, c, symmetric, ordering):
    import mumps
    n = P.shape[0]
    Pc = P.tocoo()
    w0 = 2 * np.pi * np.sqrt(case.f[0] * case.f[-1])
    A = sp.coo_array((g + 1j * w0 * c, (Pc.row, Pc.col)), shape=(n, n))
    ctx = mumps.Context()
    ctx.set_matrix(A, symmetric=symmetric)
    ctx.analyze(ordering=ordering)
    keep = np.asarray(ctx.row), np.asarray(ctx.col)
    if symmetric:
        up = Pc.row <= Pc.col
        gs, cs = g[up], c[up]
    else:
        gs, cs = g, c

    def solve(w):
        ctx.data[:] = gs + (1j * w) * cs  # the matrix values MUMPS holds, in its own order
        ctx.factor(reuse_analysis=True)
        solve.fill = int(ctx.mumps_instance.infog[29]) if hasattr(ctx.mumps_instance, "infog") else None
        return ctx.solve(case.b)
    del keep
    return solve


def m_mumps(case, P, g, c):
    """MUMPS unsymmetric LU, METIS ordering, analysis once."""
    return _mumps(case, P, g, c, False, "metis")


def m_mumps_sym(case, P, g, c):
    """MUMPS complex-symmetric LDLᵀ (MNA of R, L, C, K, I is symmetric), METIS, analysis once."""
    A = sp.csc_matrix((g + 1j * c, P.indices, P.indptr), shape=P.shape)
    if abs(A - A.T).max() > 1e-14 * abs(A).max():
        raise RuntimeError("not symmetric")
    return _mumps(case, P, g, c, True, "metis")


# ---------------------------------------------------------------------------- PARDISO (MKL)
class _Pardiso:
    """Minimal ctypes PARDISO driver (complex, mtype 13 unsymmetric or 6 symmetric) on pypardiso's MKL."""

    def __init__(self, mtype, n, indptr, indices):
        import pypardiso
        s = pypardiso.PyPardisoSolver()
        self.f = s._mkl_pardiso
        self.pt = np.zeros(64, np.int64)
        self.iparm = np.zeros(64, np.int32)
        self.iparm[0] = 1  # not default values
        self.iparm[1] = 2  # METIS
        self.iparm[9] = 13 if mtype == 13 else 8  # pivot perturbation 1e-13 / 1e-8
        self.iparm[10] = 1 if mtype == 13 else 0  # scaling
        self.iparm[12] = 1 if mtype == 13 else 0  # weighted matching
        self.iparm[34] = 1  # zero-based
        self.mtype, self.n = mtype, n
        self.ia, self.ja = indptr.astype(np.int32), indices.astype(np.int32)
        self.perm = np.zeros(n, np.int32)

    def call(self, phase, a, b=None):
        err = ctypes.c_int32(0)
        i32 = lambda v: ctypes.byref(ctypes.c_int32(v))
        x = np.zeros(self.n, complex)
        bb = np.zeros(self.n, complex) if b is None else np.ascontiguousarray(b, complex)
        self.f(self.pt.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)), i32(1), i32(1), i32(self.mtype),
               i32(phase), i32(self.n), a.ctypes.data_as(ctypes.c_void_p),
               self.ia.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)),
               self.ja.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)),
               self.perm.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)), i32(1),
               self.iparm.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)), i32(0),
               bb.ctypes.data_as(ctypes.c_void_p), x.ctypes.data_as(ctypes.c_void_p), ctypes.byref(err))
        if err.value:
            raise RuntimeError(f"pardiso error {err.value} in phase {phase}")
        return x


def _pardiso(case, P, g, c, mtype):
    # PARDISO wants CSR; CSR of A is CSC of Aᵀ: transpose the pattern
    n = P.shape[0]
    idx = sp.csc_matrix((np.arange(P.nnz, dtype=float) + 1, P.indices, P.indptr), shape=(n, n)).tocsr()
    if mtype == 6:
        idx = sp.triu(idx, format="csr")
    idx.sort_indices()
    pos = idx.data.astype(np.int64) - 1
    gp, cp = g[pos], c[pos]
    pd = _Pardiso(mtype, n, idx.indptr, idx.indices)
    w0 = 2 * np.pi * np.sqrt(case.f[0] * case.f[-1])
    a0 = gp + 1j * w0 * cp
    pd.call(11, a0)

    def solve(w):
        a = gp + (1j * w) * cp
        pd.call(22, a)
        solve.fill = int(pd.iparm[17])
        return pd.call(33, a, case.b)
    return solve


def m_pardiso(case, P, g, c):
    """MKL PARDISO complex unsymmetric (mtype 13), METIS, analysis once (2 threads)."""
    return _pardiso(case, P, g, c, 13)


def m_pardiso_sym(case, P, g, c):
    """MKL PARDISO complex symmetric (mtype 6), METIS, analysis once (2 threads)."""
    return _pardiso(case, P, g, c, 6)


METHODS = {k[2:]: v for k, v in dict(globals()).items() if k.startswith("m_")}


def run(name, methods, points):
    case = load(name)
    P, g, c = aligned(case.G, case.C)
    idx = sample(case.f, points)
    w = 2 * np.pi * case.f[idx]
    refs = [reference(case, wk)[case.rows] for wk in w]
    out = []
    for m in methods:
        row = dict(network=name, method=m, N=int(P.shape[0]), nnz=int(P.nnz), points=int(idx.size))
        try:
            with Timer() as t:
                solve = METHODS[m](case, P, g, c)
            row["setup_s"] = t.s
            errs, times = [], []
            for wk, ref in zip(w, refs):
                t0 = time.perf_counter()
                x = solve(wk)
                times.append(time.perf_counter() - t0)
                errs.append(rel_err(x[case.rows], ref))
            row["per_point_ms"] = 1e3 * float(np.median(times))
            row["max_rel_err"] = float(max(errs))
            row["median_rel_err"] = float(np.median(errs))
            row["fill"] = getattr(solve, "fill", None)
        except Exception as exc:  # an optional package missing or a solver refusing
            row["note"] = f"{type(exc).__name__}: {exc}"[:160]
        print(json.dumps(row), flush=True)
        out.append(row)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("networks", nargs="+")
    ap.add_argument("--points", type=int, default=24)
    ap.add_argument("--methods", default="all")
    a = ap.parse_args()
    methods = list(METHODS) if a.methods == "all" else a.methods.split(",")
    for n in a.networks:
        run(n, methods, a.points)


if __name__ == "__main__":
    main()
