#!/usr/bin/env python3
"""Issue 16 / 17 item 6 experiment: fill nnz(L+U) of one factorisation per ordering.

Deterministic (no timing): for each network, the complex MNA matrix at the sweep's
geometric-mean frequency, factored by SuperLU with

- ``colamd``: today's per-point ``splu`` default (COLAMD, partial pivoting);
- ``mmd_ata``: SuperLU's MMD on AᵀA;
- ``mmd_sym``: the prototype's order, SuperLU's MMD on A + Aᵀ, applied symmetrically;
- ``amd_sym`` / ``metis_sym``: AMD (kvxopt) and METIS nested dissection (pymetis), if
  installed, applied symmetrically;

each on the full MNA system and on the condensed one (inductor branches eliminated),
plus a single-point CPU time (min of 3) as an indication.
"""
from __future__ import annotations

import json
import os
import resource
import sys

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from common import load  # noqa: E402
from fastsweep import condense_branches  # noqa: E402


def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def orders(A):
    out = {}
    n = A.shape[0]
    lu = splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
    out["mmd_sym"] = np.argsort(lu.perm_c)
    try:
        from kvxopt import amd, spmatrix
        P = (abs(A) + abs(A.T)).tocoo()
        out["amd_sym"] = np.array(amd.order(spmatrix(1.0, P.row.tolist(), P.col.tolist(), (n, n))), dtype=np.int64).ravel()
    except ImportError:
        pass
    try:
        import pymetis
        S = (abs(A) + abs(A.T)).tocsr()
        S.setdiag(0)
        S.eliminate_zeros()
        perm, _ = pymetis.nested_dissection(adjacency=None, xadj=S.indptr, adjncy=S.indices)
        out["metis_sym"] = np.asarray(perm, dtype=np.int64)  # A'[i] = A[perm[i]]
    except ImportError:
        pass
    return out


def time_lu(fn):
    ts = []
    for _ in range(3):
        c = cpu()
        lu = fn()
        ts.append(cpu() - c)
    return lu, min(ts)


def main():
    for name in sys.argv[1:]:
        case = load(name)
        w = 2 * np.pi * np.sqrt(case.f[0] * case.f[-1])
        systems = {"full": ((case.G + 1j * w * case.C).tocsc(), None)}
        red = condense_branches(case.G, case.C, case.b, case.rows)
        if red is not None:
            Gv, Cv, Gam, _, _ = red
            systems["condensed"] = ((Gv + 1j * w * Cv + (1j / w) * Gam).tocsc(), None)
        for label, (A, _) in systems.items():
            row = dict(network=name, system=label, n=int(A.shape[0]), nnz=int(A.nnz))
            lu, t = time_lu(lambda: splu(A))
            row["colamd"] = [int(lu.L.nnz + lu.U.nnz), round(1e3 * t, 2)]
            lu, t = time_lu(lambda: splu(A, permc_spec="MMD_ATA"))
            row["mmd_ata"] = [int(lu.L.nnz + lu.U.nnz), round(1e3 * t, 2)]
            for k, p in orders(A).items():
                Ap = A[p][:, p].tocsc()
                lu, t = time_lu(lambda: splu(Ap, permc_spec="NATURAL", diag_pivot_thresh=1e-6, relax=1,
                                             panel_size=1, options=dict(SymmetricMode=True)))
                row[k] = [int(lu.L.nnz + lu.U.nnz), round(1e3 * t, 2)]
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
