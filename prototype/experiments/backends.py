#!/usr/bin/env python3
"""Issue 16 experiment: would another sparse LU pay on the plan's matrices?

The prototype plan (condensed, real form where possible, symmetric MMD order) gives
the matrix at each ω; each backend factors and solves it there. CPU time per point:
minimum of 3 repetitions, median over 12 points of the sweep (the machine is shared;
minima are the stable statistic). Error: against the plan's own refined solve,
relative to the largest probe.

    python prototype/experiments/backends.py lc40 rlc40 rand5k er1k
"""
from __future__ import annotations

import ctypes
import json
import os
import resource
import sys

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from common import load, sample  # noqa: E402
from fastsweep import PANEL, RELAX, SweepPlan  # noqa: E402


def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def backends(plan):
    n = plan.n
    indptr, indices = plan.indptr, plan.indices
    out = {}

    def slu(data, rhs):
        A = sp.csc_matrix((data, indices, indptr), shape=(n, n))
        return splu(A, permc_spec="NATURAL", diag_pivot_thresh=1e-6, relax=RELAX, panel_size=PANEL,
                    options=dict(SymmetricMode=True)).solve(rhs)
    out["superlu_plan"] = slu

    def slu_colamd(data, rhs):  # today's choice of order, on the same (condensed) matrix
        A = sp.csc_matrix((data, indices, indptr), shape=(n, n))
        return splu(A).solve(rhs)
    out["superlu_colamd"] = slu_colamd
    try:
        from kvxopt import klu, matrix, spmatrix, umfpack
        Pc = sp.csc_matrix((np.ones(indices.size), indices, indptr), shape=(n, n)).tocoo()
        I, J = Pc.row.tolist(), Pc.col.tolist()
        fs = {}

        def kv(mod):
            def f(data, rhs):
                A = spmatrix(matrix(data), I, J, (n, n))
                if mod not in fs:
                    fs[mod] = (klu if mod == "klu" else umfpack).symbolic(A)
                Fs = fs[mod]
                x = matrix(rhs.astype(data.dtype))
                if mod == "klu":
                    klu.solve(A, Fs, klu.numeric(A, Fs), x)
                else:
                    umfpack.solve(A, umfpack.numeric(A, Fs), x)
                return np.array(x).ravel()
            return f
        out["klu_kvxopt"] = kv("klu")
        out["umfpack_kvxopt"] = kv("umfpack")
    except ImportError:
        pass
    try:
        from PyKLU import Klu

        def pk(data, rhs):
            A = sp.csc_matrix((data, indices.astype(np.int32), indptr.astype(np.int32)), shape=(n, n))
            return Klu(A).solve(rhs)
        out["pyklu"] = pk
    except ImportError:
        pass
    try:
        import pypardiso
        lib = pypardiso.PyPardisoSolver()._mkl_pardiso
        # CSR of A = CSC of Aᵀ: transpose once
        At = sp.csc_matrix((np.arange(1, indices.size + 1, dtype=float), indices, indptr), shape=(n, n)).tocsr()
        At.sort_indices()
        pos = At.data.astype(np.int64) - 1
        ia, ja = At.indptr.astype(np.int32), At.indices.astype(np.int32)
        state = {}

        def pd(data, rhs):
            cplx = np.iscomplexobj(data)
            mtype = 13 if cplx else 11
            a = np.ascontiguousarray(data[pos])
            b = np.ascontiguousarray(rhs, dtype=data.dtype)
            x = np.zeros_like(b)
            if "pt" not in state:
                state["pt"] = np.zeros(64, np.int64)
                it = np.zeros(64, np.int32)
                it[0], it[1], it[9], it[10], it[12], it[34] = 1, 2, 13, 1, 1, 1
                state["iparm"] = it
                phases = (11, 22, 33)
            else:
                phases = (22, 33)
            err = ctypes.c_int32(0)
            i32 = lambda v: ctypes.byref(ctypes.c_int32(v))
            for ph in phases:
                lib(state["pt"].ctypes.data_as(ctypes.POINTER(ctypes.c_int64)), i32(1), i32(1), i32(mtype), i32(ph),
                    i32(n), a.ctypes.data_as(ctypes.c_void_p), ia.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)),
                    ja.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)), np.zeros(n, np.int32).ctypes.data_as(ctypes.POINTER(ctypes.c_int32)),
                    i32(1), state["iparm"].ctypes.data_as(ctypes.POINTER(ctypes.c_int32)), i32(0),
                    b.ctypes.data_as(ctypes.c_void_p), x.ctypes.data_as(ctypes.c_void_p), ctypes.byref(err))
                if err.value:
                    raise RuntimeError(f"pardiso {err.value}")
            return x
        out["pardiso_mkl"] = pd
    except ImportError:
        pass
    return out


def main():
    for name in sys.argv[1:]:
        case = load(name)
        plan = SweepPlan(case.G, case.C, case.b, case.rows)
        w = 2 * np.pi * case.f[sample(case.f, 12)]
        bs = (np.where(plan._kept, 1.0, -1j) * plan._b)[plan.perm] if plan.real else plan._b.astype(complex)[plan.perm]
        if plan.real:
            rhs = bs.imag if not np.any(bs.real) else bs.real
        else:
            rhs = bs
        prow = plan.inv[plan._rows_c]
        datas = [plan.g + wk * plan.c + (plan.gam / wk if plan.gam is not None else 0) for wk in w]
        refs = [slu_ref(plan, d, rhs)[prow] for d in datas]
        for label, fn in backends(plan).items():
            times, errs = [], []
            try:
                for d, ref in zip(datas, refs):
                    best = np.inf
                    for _ in range(3):
                        c = cpu()
                        x = fn(d, rhs)
                        best = min(best, cpu() - c)
                    times.append(best)
                    errs.append(float(np.abs(x[prow] - ref).max() / np.abs(ref).max()))
                row = dict(network=name, backend=label, n=plan.n, real=plan.real, ms_per_point=1e3 * float(np.median(times)),
                           max_err_vs_plan=max(errs))
            except Exception as exc:  # noqa: BLE001
                row = dict(network=name, backend=label, note=f"{type(exc).__name__}: {exc}"[:200])
            print(json.dumps(row), flush=True)


def slu_ref(plan, data, rhs):
    A = sp.csc_matrix((data, plan.indices, plan.indptr), shape=(plan.n, plan.n))
    lu = splu(A)
    x = lu.solve(rhs)
    for _ in range(2):
        x = x + lu.solve(rhs - A @ x)
    return x


if __name__ == "__main__":
    main()
