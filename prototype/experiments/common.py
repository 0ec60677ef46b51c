"""Shared helpers of the issue-16 experiments: decks, MNA matrices, references, timing.

Run from the work tree; decks come from ``scripts/grids.py`` (written to ``DECKS``).
"""
from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "scripts"))
DECKS = os.environ.get("R16_DECKS", "/tmp/r16/decks")


@dataclass
class Case:
    name: str
    G: sp.csc_matrix
    C: sp.csc_matrix
    b: np.ndarray
    rows: np.ndarray  # probe rows in the unknown vector
    f: np.ndarray  # sweep frequencies, Hz
    lossless: bool
    circuit: object
    system: object


def load(name: str) -> Case:
    import grids
    from analyzer.mna import MnaSystem
    from analyzer.netlist import parse_file

    path = os.path.join(DECKS, f"{name}.cir")
    if not os.path.exists(path):
        os.makedirs(DECKS, exist_ok=True)
        with open(path, "w") as fh:
            fh.write(grids.BUILDERS[name]().text)
    net = grids.BUILDERS[name]()
    circuit = parse_file(path)
    s = MnaSystem.assemble(circuit)
    rows = np.array([s.index(p) for p in net.probes])
    return Case(name, s.G.tocsc(), s.C.tocsc(), s.b, rows, circuit.ac.frequencies(),
                net.lossless, circuit, s)


def sample(f: np.ndarray, k: int) -> np.ndarray:
    """k indices spread evenly over the sweep."""
    return np.unique(np.linspace(0, f.size - 1, k).round().astype(int))


def aligned(G: sp.spmatrix, C: sp.spmatrix):
    """CSC pattern of G + C with G's and C's values on it: (pattern, g, c), g/c (nnz,)."""
    G, C = G.tocoo(), C.tocoo()
    r = np.concatenate([G.row, C.row])
    k = np.concatenate([G.col, C.col])
    n = G.shape[0]
    gd = np.concatenate([G.data, np.zeros(C.nnz, G.dtype)])
    cd = np.concatenate([np.zeros(G.nnz, C.dtype), C.data])
    g = sp.csc_matrix((gd, (r, k)), shape=(n, n))
    c = sp.csc_matrix((cd, (r, k)), shape=(n, n))
    g.sum_duplicates(); c.sum_duplicates()
    assert np.array_equal(g.indices, c.indices) and np.array_equal(g.indptr, c.indptr)
    P = sp.csc_matrix((np.ones(g.nnz), g.indices, g.indptr), shape=(n, n))
    return P, g.data.copy(), c.data.copy()


def reference(case: Case, omega: float, x0: np.ndarray | None = None, steps: int = 4) -> np.ndarray:
    """Solution at omega refined with long-double residuals (independent of the solver tried)."""
    from scipy.sparse.linalg import splu

    A = (case.G + 1j * omega * case.C).tocoo()
    lu = splu(A.tocsc())
    x = lu.solve(case.b) if x0 is None else x0.copy()
    ai = A.row; aj = A.col
    av = A.data.astype(np.clongdouble)
    b = case.b.astype(np.clongdouble)
    for _ in range(steps):
        xl = x.astype(np.clongdouble)
        r = b.copy()
        np.subtract.at(r, ai, av * xl[aj])
        d = lu.solve(r.astype(complex))
        x = (xl + d.astype(np.clongdouble)).astype(complex)
    return x


def rel_err(x: np.ndarray, ref: np.ndarray) -> float:
    """Error relative to the largest probe: max_p |x_p − ref_p| / max_p |ref_p|.

    (Probes far beyond a grid's cut-off are 1e-50 .. 1e-180 of the drive node: no
    normwise-stable solver, ngspice included, resolves them relatively.)"""
    return float(np.max(np.abs(x - ref)) / np.max(np.abs(ref)))


class Timer:
    def __enter__(self):
        self.t = time.perf_counter()
        return self

    def __exit__(self, *a):
        self.s = time.perf_counter() - self.t
