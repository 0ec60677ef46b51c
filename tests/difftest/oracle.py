"""An independent dense MNA solver for the generator's flattened decks (numpy only).

Written from the SPICE conventions, sharing nothing with :mod:`analyzer.analysis.mna`:
unknowns are the node voltages (``Deck.nodes`` order) then one branch current for each
V, L, E, H and N (primary), in element order; rows are KCL (currents leaving a node =
current injected by the independent sources) then one branch equation per branch::

    (G + s·C)·x = b,   s = jω (rad/s)

Solutions are refined in extended precision (residual in ``np.clongdouble``, 80-bit on
x86: ε ≈ 1e-19), so they are accurate to ~κ·1e-19 rather than κ·1e-16.

Natural frequencies: the finite eigenvalues of the pencil by a shift-and-invert
reduction to a standard eigenproblem (``numpy.linalg.eig``), each then polished by
Newton's method on the bordered system [A(s)·x = 0, cᴴx = 1] in 40-digit arithmetic
(:func:`roots_mp`, mpmath: a test-only dependency, imported lazily).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .generator import Deck, Elem

#: condition number above which a deck is rejected as (nearly) singular
COND_MAX = 1e12
#: frequencies (Hz) of the well-posedness check: odd values, away from round numbers
CHECK_HZ = np.geomspace(13.7, 7.3e6, 9)


@dataclass
class Mna:
    """Dense ``G``, ``C`` (N, N) real, ``b`` (N,) complex, stamped in extended precision
    (``np.longdouble``: a node's C1 + C2 is not rounded to double, which alone moves
    the solution by κ·1e-16 — the oracle must solve the circuit, not a rounded copy);
    ``index`` node → row. :meth:`matrix` is the double-precision A(jω)."""

    G: np.ndarray
    C: np.ndarray
    b: np.ndarray
    index: dict[str, int]
    nodes: list[str]

    def matrix(self, omega: float) -> np.ndarray:
        return self.G.astype(float) + (1j * omega) * self.C.astype(float)


def assemble(elements: list[Elem], nodes: list[str] | None = None) -> Mna:
    """The MNA matrices of a flattened element list (see the module docstring)."""
    if nodes is None:
        seen: dict[str, None] = {}
        for e in elements:
            for n in e.nodes:
                if n != "0":
                    seen.setdefault(n, None)
        nodes = list(seen)
    index = {n: i for i, n in enumerate(nodes)}
    branch: dict[str, int] = {}
    for e in elements:
        if e.kind in "VLEHN":
            branch[e.name.lower()] = len(nodes) + len(branch)
    n = len(nodes) + len(branch)
    G = np.zeros((n, n), dtype=np.longdouble)
    C = np.zeros((n, n), dtype=np.longdouble)
    b = np.zeros(n, dtype=np.clongdouble)
    ind = {e.name.lower(): e for e in elements if e.kind == "L"}

    def row(node: str) -> int:
        return -1 if node == "0" else index[node]

    def put(M: np.ndarray, i: int, j: int, v: float) -> None:
        if i >= 0 and j >= 0:
            M[i, j] += v

    def incidence(k: int, a: str, c: str) -> None:
        """Branch current k leaves node a, enters node c; row k gets V(a) − V(c)."""
        put(G, row(a), k, 1.0)
        put(G, row(c), k, -1.0)
        put(G, k, row(a), 1.0)
        put(G, k, row(c), -1.0)

    for e in elements:
        kind = e.kind
        if kind in "RC":
            y = np.longdouble(1) / np.longdouble(e.value) if kind == "R" else e.value
            M = G if kind == "R" else C
            a, c = row(e.nodes[0]), row(e.nodes[1])
            put(M, a, a, y)
            put(M, c, c, y)
            put(M, a, c, -y)
            put(M, c, a, -y)
        elif kind == "L":
            k = branch[e.name.lower()]
            incidence(k, *e.nodes)
            C[k, k] -= e.value  # V(a) − V(c) − sL·I = 0
        elif kind == "K":
            l1, l2 = (ind[r.lower()] for r in e.ref)
            m = np.longdouble(e.value) * np.sqrt(np.longdouble(l1.value) * np.longdouble(l2.value))
            k1, k2 = branch[l1.name.lower()], branch[l2.name.lower()]
            C[k1, k2] -= m
            C[k2, k1] -= m
        elif kind == "V":
            k = branch[e.name.lower()]
            incidence(k, *e.nodes)
            b[k] += _phasor(e)
        elif kind == "I":
            ph = _phasor(e)
            a, c = row(e.nodes[0]), row(e.nodes[1])
            if a >= 0:
                b[a] -= ph  # drawn from n1 ...
            if c >= 0:
                b[c] += ph  # ... delivered into n2
        elif kind == "E":
            k = branch[e.name.lower()]
            incidence(k, e.nodes[0], e.nodes[1])
            put(G, k, row(e.nodes[2]), -e.value)
            put(G, k, row(e.nodes[3]), e.value)
        elif kind == "G":
            a, c, p, q = (row(x) for x in e.nodes)
            for r_, sgn in ((a, 1.0), (c, -1.0)):
                put(G, r_, p, sgn * e.value)
                put(G, r_, q, -sgn * e.value)
        elif kind == "F":
            kv = branch[e.ref[0].lower()]
            put(G, row(e.nodes[0]), kv, e.value)
            put(G, row(e.nodes[1]), kv, -e.value)
        elif kind == "H":
            k = branch[e.name.lower()]
            incidence(k, *e.nodes)
            G[k, branch[e.ref[0].lower()]] -= e.value
        elif kind == "N":
            k = branch[e.name.lower()]
            p1, p2, s1, s2 = (row(x) for x in e.nodes)
            r = e.value
            for nd, coef in ((p1, 1.0), (p2, -1.0), (s1, -r), (s2, r)):
                put(G, nd, k, coef)  # I_p into p+, −r·I_p into s+
                put(G, k, nd, coef)  # V(p+,p−) − r·V(s+,s−) = 0
        else:
            raise ValueError(f"unknown element kind {kind!r}")
    return Mna(G, C, b, index, nodes)


def _phasor(e: Elem) -> np.clongdouble:
    """mag·exp(j·phase) in extended precision (phase 0: exactly mag)."""
    if e.phase == 0:
        return np.clongdouble(e.value)
    a = np.longdouble(e.phase) * np.longdouble(np.pi) / 180  # π to double only: ~1e-16·phase
    return np.longdouble(e.value) * (np.cos(a) + 1j * np.sin(a))


def with_leaks(deck: Deck, ohms: float) -> list[Elem]:
    """The deck's elements plus a resistor ``ohms`` from every node to ground (what
    :func:`analyzer.circuit.spice.export_ngspice` adds for ngspice's DC operating point)."""
    return list(deck.elements) + [Elem("R", f"Rleak_{n}", (n, "0"), ohms) for n in deck.nodes]


def condition(m: Mna, freq_hz: np.ndarray = CHECK_HZ) -> float:
    """Largest 2-norm condition number of the row/column-equilibrated A(jω) over ``freq_hz``."""
    worst = 0.0
    for f in freq_hz:
        A = m.matrix(2 * math.pi * f)
        r = np.max(np.abs(A), axis=1)
        r[r == 0] = 1.0
        A = A / r[:, None]
        c = np.max(np.abs(A), axis=0)
        c[c == 0] = 1.0
        A = A / c[None, :]
        worst = max(worst, float(np.linalg.cond(A)))
    return worst


def well_posed(deck: Deck) -> bool:
    """The deck's pencil is regular and not nearly singular anywhere it is checked."""
    m = assemble(deck.elements, deck.nodes)
    with np.errstate(all="ignore"):
        c = condition(m)
    return bool(np.isfinite(c) and c < COND_MAX)


def solve(m: Mna, freq_hz: np.ndarray, probes: list[str], refine: int = 3) -> np.ndarray:
    """Probe voltages (F, P) complex, V, each point refined in extended precision."""
    f = np.atleast_1d(np.asarray(freq_hz, dtype=float))
    Gl, Cl, bl = m.G, m.C, m.b
    b = bl.astype(complex)
    cols = [m.index[p] for p in probes]
    out = np.empty((f.size, len(cols)), dtype=complex)
    for i, fk in enumerate(f):
        w = 2 * math.pi * fk  # the package's ω = 2πf in double, exactly as it forms it
        A = m.matrix(w)
        x = np.linalg.solve(A, b).astype(np.clongdouble)
        Al = Gl + (1j * np.longdouble(w)) * Cl
        for _ in range(refine):
            r = bl - Al @ x
            x = x + np.linalg.solve(A, r.astype(complex)).astype(np.clongdouble)
        out[i] = x[cols].astype(complex)
    return out


def eigenvalues(m: Mna, scale: float) -> np.ndarray:
    """Finite eigenvalues s of det(G + s·C) = 0 (1/s), double precision, unsorted.

    Shift-and-invert: with A = G + σC (σ = scale·(0.37 + 0.93j), a point no eigenvalue
    sits on in practice), G + sC = A·(I + (s − σ)·A⁻¹C), so s = σ − 1/μ for the eigenvalues
    μ of A⁻¹C; μ ≈ 0 are the infinite eigenvalues (dropped: |s| > 1e8·scale).
    """
    sigma = scale * (0.37 + 0.93j)
    G, C = m.G.astype(float), m.C.astype(float)
    A = G + sigma * C
    mu = np.linalg.eigvals(np.linalg.solve(A, C))
    keep = np.abs(mu) > 1e-8 / scale
    s = sigma - 1.0 / mu[keep]
    return s[np.abs(s) < 1e8 * scale]


def roots_mp(m: Mna, s0: np.ndarray, dps: int = 40, iterations: int = 4
             ) -> list[tuple[complex, bool]]:
    """Each eigenvalue ``s0`` polished by bordered Newton in ``dps`` digits.

    Returns ``[(s, converged), ...]`` rounded to complex128: ``converged`` when the
    last step was below 1e-25·|s| (a simple eigenvalue); a multiple one (singular
    bordered Jacobian) or a spurious one keeps its double value with False.
    """
    import mpmath as mp

    mp.mp.dps = dps
    n = m.G.shape[0]
    # each long double entry as the sum of two doubles: exact in mpmath
    def exact(M):
        hi = M.astype(float)
        lo = (M - hi.astype(np.longdouble)).astype(float)
        return mp.matrix(hi.tolist()) + mp.matrix(lo.tolist())
    Gm, Cm = exact(m.G), exact(m.C)
    out = []
    for s_init in s0:
        A0 = m.G.astype(float) + s_init * m.C.astype(float)
        _, _, Vh = np.linalg.svd(A0)
        x0 = Vh[-1].conj()
        c = x0.conj() / (x0.conj() @ x0)
        s = mp.mpc(s_init.real, s_init.imag)
        x = mp.matrix([mp.mpc(v.real, v.imag) for v in x0])
        cm = [mp.mpc(v.real, v.imag) for v in c]
        ok = False
        try:
            for _ in range(iterations):
                A = Gm + s * Cm
                J = mp.matrix(n + 1, n + 1)
                Ax = A * x
                Cx = Cm * x
                for i in range(n):
                    for j in range(n):
                        J[i, j] = A[i, j]
                    J[i, n] = Cx[i]
                for j in range(n):
                    J[n, j] = cm[j]
                F = mp.matrix(n + 1, 1)
                for i in range(n):
                    F[i] = -Ax[i]
                F[n] = 1 - mp.fsum(cm[j] * x[j] for j in range(n))
                d = mp.lu_solve(J, F)
                for i in range(n):
                    x[i] += d[i]
                s += d[n]
                if abs(d[n]) <= mp.mpf(10) ** (-25) * abs(s):
                    ok = True
                    break
        except ZeroDivisionError:
            ok = False
        out.append((complex(s) if ok else complex(s_init), ok))
    return out


def natural_frequencies(deck: Deck, fmin: float, fmax: float, *, precise: bool = True,
                        slope: float = 1.0) -> list[tuple[complex, bool]]:
    """Eigenvalues s (1/s) with 2π·fmin·(1 − 1e-6) ≤ Im s ≤ 2π·fmax·(1 + 1e-6) and
    |Re s| ≤ slope·Im s (slope 1: the region T that
    :func:`analyzer.analysis.resonance.find_resonances` always searches; its dense path
    widens it, see ``ResonanceResult.region_slope``), ascending in Im s, each with its
    ``converged`` flag (see :func:`roots_mp`)."""
    m = assemble(deck.elements, deck.nodes)
    scale = 2 * math.pi * math.sqrt(fmin * fmax)
    s = eigenvalues(m, scale)
    lo, hi = 2 * math.pi * fmin * (1 - 1e-6), 2 * math.pi * fmax * (1 + 1e-6)
    s = s[(s.imag >= lo) & (s.imag <= hi) & (np.abs(s.real) <= slope * s.imag * (1 + 1e-6))]
    s = s[np.argsort(s.imag)]
    if not precise:
        return [(complex(z), False) for z in s]
    return roots_mp(m, s)
