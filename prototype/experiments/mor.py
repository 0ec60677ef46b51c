#!/usr/bin/env python3
"""Issue 16 experiment: rational Krylov (PRIMA-style) reduced models for long sweeps.

K expansion points s_k = jω_k (log-spaced over the sweep), q block-Krylov vectors at
each: A(s_k)⁻¹·b, (A(s_k)⁻¹·C)^i·A(s_k)⁻¹·b. The basis is made real ([Re V, Im V],
orthonormalised) so that the projection Gr = VᵀGV, Cr = VᵀCV is a congruence (PRIMA:
passive RLC stays passive). The reduced pencil is diagonalised once; every sweep point
is then O(m·P). Error: against the direct solution at every point (prototype plan),
relative to the largest probe voltage at that point.

    python prototype/experiments/mor.py rlc40 --K 4,8,12 --q 8,16
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import sys

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from common import load  # noqa: E402
from fastsweep import SweepPlan  # noqa: E402


def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def reduced_sweep(case, plan, omega, K, q):
    G, C, b = case.G.tocsc().astype(complex), case.C.tocsc().astype(complex), case.b.astype(complex)
    p = plan.full_order()
    Gp, Cp = G[p][:, p].tocsc(), C[p][:, p].tocsc()
    bp = b[p]
    wk = np.geomspace(omega[0], omega[-1], K)
    n = bp.size
    Q = np.zeros((n, 0))

    def add(u):  # real basis: orthonormalise Re u and Im u against Q (twice: CGS2)
        nonlocal Q
        for part in (u.real, u.imag):
            x = part.copy()
            nx0 = np.linalg.norm(x)
            if nx0 == 0:
                continue
            for _ in range(2):
                x -= Q @ (Q.T @ x)
            nx = np.linalg.norm(x)
            if nx > 1e-10 * nx0:
                Q = np.column_stack([Q, x / nx])

    for w in wk:
        lu = splu((Gp + 1j * w * Cp).tocsc(), permc_spec="NATURAL", diag_pivot_thresh=1e-6,
                  options=dict(SymmetricMode=True))
        v = lu.solve(bp)
        for _ in range(q):
            add(v)
            v = lu.solve(Cp @ v)
            v = v / np.linalg.norm(v)
            # keep the Krylov direction fresh: project out what Q already spans
            v = v - Q @ (Q.T @ v.real) - 1j * (Q @ (Q.T @ v.imag))
    inv = np.empty_like(p)
    inv[p] = np.arange(p.size)
    Gr, Cr = Q.T @ (Gp @ Q), Q.T @ (Cp @ Q)
    br = Q.T @ bp
    Lr = Q[inv[case.rows], :]  # probe rows
    # C (so Cr) is singular when nodes have no capacitance: shift-invert about a real
    # s0 instead, (Gr + s·Cr) = (Gr + s0·Cr)·(I + (s − s0)·T), T = (Gr + s0·Cr)⁻¹·Cr = XΘX⁻¹
    s0 = float(np.sqrt(omega[0] * omega[-1]))
    A0 = Gr + s0 * Cr
    T = np.linalg.solve(A0, Cr)
    th, X = np.linalg.eig(T)
    z = np.linalg.solve(X, np.linalg.solve(A0, br))
    LX = Lr @ X  # (P, m)
    s = 1j * omega
    if os.environ.get("MOR_DENSE"):  # evaluation check: solve the reduced system directly
        Y = np.linalg.solve(Gr[None] + s[:, None, None] * Cr[None], np.broadcast_to(br, (s.size, br.size))[..., None])[..., 0]
        return Y @ Lr.T, Q.shape[1]
    out = (LX[None, :, :] * (z[None, None, :] / (1.0 + (s[:, None, None] - s0) * th[None, None, :]))).sum(-1)
    return out, Q.shape[1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("networks", nargs="+")
    ap.add_argument("--K", default="4,8,16")
    ap.add_argument("--q", default="8,16")
    a = ap.parse_args()
    for name in a.networks:
        case = load(name)
        omega = 2 * np.pi * case.f
        plan = SweepPlan(case.G, case.C, case.b, case.rows)
        c0 = cpu()
        direct = plan.solve(omega, refine=1, threads=1)
        t_direct = cpu() - c0
        scale = np.abs(direct).max(axis=1)
        for K in [int(x) for x in a.K.split(",")]:
            for q in [int(x) for x in a.q.split(",")]:
                c0 = cpu()
                red, m = reduced_sweep(case, plan, omega, K, q)
                t = cpu() - c0
                err = np.abs(red - direct).max(axis=1) / scale
                print(json.dumps(dict(network=name, K=K, q=q, m=m, cpu_s=round(t, 3), direct_cpu_s=round(t_direct, 3),
                                      max_err=float(err.max()), median_err=float(np.median(err)),
                                      frac_points_above_1e6=float(np.mean(err > 1e-6)))), flush=True)


if __name__ == "__main__":
    main()
