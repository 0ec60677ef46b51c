#!/usr/bin/env python3
"""Issue 16 experiment: real arithmetic on lossless networks.

Compares, per frequency point, on the lossless grids:

- ``mna_amd``: the complex MNA system, SuperLU with a symmetric MMD(A+Aᵀ) order reused;
- ``kmm_slu``: the real symmetric K − ω²M (node fluxes, inductor branches eliminated),
  SuperLU with a symmetric order reused (one real LU per point);
- ``h_slu``: the real symmetric first-order form H(ω) of :mod:`analyzer.reciprocal`
  (size n_L + n, the conditioning of the MNA system), same solver;
- ``kmm_klu`` / ``kmm_cholmod``: K − ω²M by KLU / CHOLMOD LDLᵀ (kvxopt), if installed.

Errors are against the long-double-refined complex MNA reference, relative to the
largest probe voltage (see ``common.rel_err``).
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from common import Timer, aligned, load, reference, rel_err, sample


def sym_order(A: sp.spmatrix) -> np.ndarray:
    """SuperLU's MMD on A+Aᵀ, as a permutation p with A[p][:, p] the reordered matrix."""
    lu = splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True), diag_pivot_thresh=0.0)
    return np.argsort(lu.perm_c)


class FixedOrderLU:
    """Real or complex SuperLU of A0 + t·A1 in a fixed symmetric order (diagonal pivots preferred)."""

    def __init__(self, A0, A1, dtype, thresh=0.01):
        P, g, c = aligned(A0, A1)
        n = P.shape[0]
        t0 = 1.0
        perm = sym_order(sp.csc_matrix((g + t0 * c, P.indices, P.indptr), shape=P.shape))
        Ip = sp.csc_matrix((np.arange(P.nnz, dtype=float) + 1, P.indices, P.indptr), shape=(n, n))[perm][:, perm].tocsc()
        Ip.sort_indices()
        pos = Ip.data.astype(np.int64) - 1
        self.g, self.c = g[pos].astype(dtype), c[pos].astype(dtype)
        self.A = sp.csc_matrix((np.zeros(P.nnz, dtype), Ip.indices, Ip.indptr), shape=(n, n))
        self.perm = perm
        self.thresh = thresh

    def factor(self, t):
        self.A.data = self.g + t * self.c
        self.lu = splu(self.A, permc_spec="NATURAL", diag_pivot_thresh=self.thresh,
                       options=dict(SymmetricMode=True))
        return self

    def solve(self, b):
        x = np.empty_like(self.lu.solve(b[self.perm]))
        x[self.perm] = self.lu.solve(b[self.perm])
        return x

    @property
    def fill(self):
        return self.lu.L.nnz + self.lu.U.nnz


def run(name, points):
    from analyzer.reciprocal import reciprocal_form

    case = load(name)
    with Timer() as tb:
        form = reciprocal_form(case.circuit)
    idx = sample(case.f, points)
    w = 2 * np.pi * case.f[idx]
    refs = [reference(case, wk)[case.rows] for wk in w]
    probes = [case.system.nodes[r] for r in case.rows]
    Tp = form._probe_matrix(probes)  # (P, n)
    K, M, f = form.K.tocsc(), form.M.tocsc(), form.load
    out = []

    def record(method, setup, solve, fill=None):
        times, errs = [], []
        for wk, ref in zip(w, refs):
            t0 = time.perf_counter()
            v = solve(wk)
            times.append(time.perf_counter() - t0)
            errs.append(rel_err(v, ref))
        row = dict(network=name, method=method, setup_s=setup, per_point_ms=1e3 * float(np.median(times)),
                   max_rel_err=float(max(errs)), fill=fill() if fill else None,
                   n=int(K.shape[0]), n_h=int(form.n + form.n_l))
        print(json.dumps(row), flush=True)
        out.append(row)

    # complex MNA, reused symmetric order
    with Timer() as t:
        lu = FixedOrderLU(case.G, case.C, complex)
    record("mna_amd", t.s, lambda wk: lu.factor(1j * wk).solve(case.b)[case.rows], lambda: lu.fill)

    # real K − ω²M: v = jω·T·(K − ω²M)⁻¹·f
    with Timer() as t:
        lk = FixedOrderLU(K, -M, float)
    fr = np.real(f)

    def kmm(wk):
        q = lk.factor(wk * wk).solve(fr)
        return 1j * wk * (Tp @ q)
    record("kmm_slu", t.s + tb.s, kmm, lambda: lk.fill)

    # real first-order H(ω) = H0 + ω·H1
    with Timer() as t:
        lh = FixedOrderLU(form._H0, form._H1, float)
    b = form._rhs()[:, 0]
    qpos = form._q_pos

    def hform(wk):
        z = lh.factor(wk).solve(b)[qpos]
        return 1j * (Tp @ z)
    record("h_slu", t.s + tb.s, hform, lambda: lh.fill)

    try:
        from kvxopt import cholmod, klu, matrix, spmatrix

        P, g, c = aligned(K, -M)
        Pc = P.tocoo()
        I, J = Pc.row.tolist(), Pc.col.tolist()
        n = P.shape[0]
        with Timer() as t:
            Fs = klu.symbolic(spmatrix(matrix(g + 1.0 * c), I, J, (n, n)))

        def kk(wk):
            A = spmatrix(matrix(g + wk * wk * c), I, J, (n, n))
            Fn = klu.numeric(A, Fs)
            x = matrix(fr)
            klu.solve(A, Fs, Fn, x)
            return 1j * wk * (Tp @ np.array(x).ravel())
        record("kmm_klu", t.s + tb.s, kk)

        lower = Pc.row >= Pc.col
        Il, Jl = Pc.row[lower].tolist(), Pc.col[lower].tolist()
        gl, cl = g[lower], c[lower]
        cholmod.options["supernodal"] = 0  # simplicial LDLᵀ: indefinite K − ω²M allowed (no pivoting)
        with Timer() as t:
            Fc = cholmod.symbolic(spmatrix(matrix(gl + cl), Il, Jl, (n, n)), uplo="L")

        def kc(wk):
            A = spmatrix(matrix(gl + wk * wk * cl), Il, Jl, (n, n))
            cholmod.numeric(A, Fc)
            x = matrix(fr)
            cholmod.solve(Fc, x)
            return 1j * wk * (Tp @ np.array(x).ravel())
        record("kmm_cholmod_ldl", t.s + tb.s, kc)
    except ImportError as exc:
        print(json.dumps(dict(network=name, note=f"kvxopt missing: {exc}")))
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("networks", nargs="+")
    ap.add_argument("--points", type=int, default=24)
    a = ap.parse_args()
    for nm in a.networks:
        run(nm, a.points)
