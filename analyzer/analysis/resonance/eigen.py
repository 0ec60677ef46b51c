"""Eigen-analysis of the general MNA pencil: dense QZ or sparse shift-invert Arnoldi in
counted sub-regions, every eigenvalue refined by two-sided (block) Rayleigh-quotient
iteration, degenerate groups kept together, and the normalised mode vectors.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ...errors import AnalyzerError
from .contour import _clip, _inside, _region
from .pencil import _TWO_PI, _Pencil, _Singular, _Unreliable, la

#: eigenvalues closer than this (relative) are refined and reported as one degenerate group
CLUSTER_RTOL = 1e-9
#: sparse path: regions holding more eigenvalues than this are split before Arnoldi
SLICE_MAX = 24


def _orth(x: np.ndarray) -> np.ndarray:
    if x.shape[1] == 1:
        return x / np.linalg.norm(x)
    q, _ = np.linalg.qr(x)
    return q


def _refine(p: _Pencil, z: complex, X: np.ndarray, Y: np.ndarray, *, fixed: int = 0,
            maxit: int = 12) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two-sided block Rayleigh-quotient iteration for the ``m`` eigenvalues near ``z``.

    ``X``, ``Y``: ``(N, m)`` starting right/left vectors (scaled coordinates). The first
    ``fixed`` iterations keep the shift (plain inverse iteration, for random starts).
    Returns ``(zs (m,), X (N, m), Y (N, m))``: eigenvalues and right/left eigenvectors
    of the projected pencil, ``Yᴴ(Gs + zs·Cs)X ≈ 0``.
    """
    X = np.asarray(X, dtype=complex)
    Y = np.asarray(Y, dtype=complex)
    zs = None
    for it in range(maxit):
        f, z = p.factor_near(z)
        X = _orth(f.solve(p.Cs @ X))
        Y = _orth(f.solve(p.CsH @ Y, "H"))
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
            raise _Singular
        gp = Y.conj().T @ (p.Gs @ X)
        cp = Y.conj().T @ (p.Cs @ X)
        new = np.sort_complex(la.eigvals(gp, -cp))
        if it < fixed or not np.all(np.isfinite(new)):
            continue
        done = zs is not None and np.max(np.abs(new - zs)) <= 4e-15 * max(abs(z), 1e-300)
        zs = new
        z_new = complex(np.mean(new))
        if done or abs(z_new - z) <= 1e-15 * abs(z_new):
            break
        z = z_new
    gp = Y.conj().T @ (p.Gs @ X)
    cp = Y.conj().T @ (p.Cs @ X)
    w, vl, vr = la.eig(gp, -cp, left=True, right=True)
    order = np.lexsort((w.real, w.imag))
    return w[order], X @ vr[:, order], Y @ vl[:, order]


@dataclass
class _Cluster:
    """Refined eigenvalues of one (possibly degenerate) group, scaled coordinates."""

    z: np.ndarray  # (m,)
    X: np.ndarray  # (N, m) right
    Y: np.ndarray  # (N, m) left
    residual: np.ndarray  # (m,)


def _clusters(z: np.ndarray) -> list[np.ndarray]:
    """Groups of indices of ``z`` within CLUSTER_RTOL of each other (single linkage)."""
    order = np.lexsort((z.real, z.imag))
    groups: list[list[int]] = []
    for i in order:
        if groups and abs(z[i] - z[groups[-1][-1]]) <= CLUSTER_RTOL * abs(z[i]):
            groups[-1].append(int(i))
        else:
            groups.append([int(i)])
    return [np.array(g) for g in groups]


def _collide(a: _Cluster, b: _Cluster) -> bool:
    """Did two separately refined groups converge onto a common eigenvalue?"""
    d = np.abs(a.z[:, None] - b.z[None, :])
    return bool(np.any(d <= 1e-12 * np.abs(b.z)[None, :]))


def _refine_group(p: _Pencil, z0: np.ndarray, X0: np.ndarray, Y0: np.ndarray,
                  fixed: int = 0) -> _Cluster | None:
    """Refine a group; None if it does not converge to eigenvalues near its start."""
    try:
        zs, X, Y = _refine(p, complex(np.mean(z0)), X0, Y0, fixed=fixed)
    except (_Singular, la.LinAlgError):
        return None
    if not np.all(np.isfinite(zs)):
        return None
    scale = max(float(np.max(np.abs(z0))), 1e-300)
    if np.max(np.abs(np.sort_complex(zs) - np.sort_complex(z0))) > 1e-6 * scale:
        return None  # wandered off: the start was not an eigenvalue (spurious QZ value)
    res = np.array([p.residual(zs[i], X[:, i]) for i in range(zs.size)])
    if np.any(res > 1e-8):
        return None
    return _Cluster(zs, X, Y, res)


def _dense_eigen(p: _Pencil, lo: float, hi: float, notes: list[str]
                 ) -> tuple[list[_Cluster], int, list[complex], np.ndarray]:
    """All eigenvalues with lo ≤ Im z ≤ hi by QZ, refined.

    Also returns the number of zero eigenvalues, the (refined) eigenvalues with
    Re z > 0 anywhere (1/s), and every finite eigenvalue (z units; the refined values
    where refined) for deflating the independent count."""
    a, b = p.Gs.toarray(), -p.Cs.toarray()
    try:
        (alpha, beta), vl, vr = la.eig(a, b, left=True, right=True, homogeneous_eigvals=True)
    except (la.LinAlgError, ValueError) as exc:  # QZ did not converge / non-finite entries
        raise AnalyzerError(f"the eigen-analysis failed ({exc}): the element values are too "
                            "extreme for this band") from None
    finite = np.abs(beta) > 1e-12 * np.abs(alpha)
    z = np.full(alpha.shape, np.inf + 0j)
    z[finite] = alpha[finite] / beta[finite]
    zf = z[finite]
    zero = int(np.count_nonzero(np.abs(zf) < 1e-6 * min(lo, 1.0)))
    pick = finite & (z.imag >= lo * (1 - 1e-6)) & (z.imag <= hi * (1 + 1e-6))
    idx = np.nonzero(pick)[0]
    clusters: list[_Cluster] = []
    chosen: list[np.ndarray] = []  # the QZ indices behind each cluster
    for g in _clusters(z[idx]):
        sel = idx[g]
        c = _refine_group(p, z[sel], vr[:, sel], vl[:, sel])
        if c is None:
            notes.append(f"discarded a spurious eigenvalue estimate near "
                         f"{abs(z[sel][0].imag) * p.s0 / _TWO_PI:.6g} Hz (QZ value that does "
                         "not refine to an eigenvalue: ill-conditioned infinite eigenvalues)")
            continue
        if clusters and _collide(clusters[-1], c):
            # two groups converged onto one eigenvalue: refine them together as a block
            both = np.concatenate([chosen[-1], sel])
            merged = _refine_group(p, z[both], vr[:, both], vl[:, both])
            if merged is None:
                notes.append(f"two eigenvalue estimates near {c.z[0].imag * p.s0 / _TWO_PI:.6g} Hz "
                             "refine to one value; kept once")
                continue
            clusters.pop()
            chosen.pop()
            c, sel = merged, both
        if c is not None:
            clusters.append(c)
            chosen.append(sel)
            z[sel] = c.z  # (same multiset, refined) for the deflated count
    # growing modes anywhere in the spectrum (active elements, wrong polarities)
    growing = finite & (z.real > 1e-8 * np.abs(z)) & (np.abs(z) >= 1e-6 * min(lo, 1.0)) \
        & (np.abs(z) < 1e8)
    unstable: list[complex] = []
    for i in np.nonzero(growing)[0]:
        c = _refine_group(p, z[i:i + 1], vr[:, i:i + 1], vl[:, i:i + 1])
        zi = complex(c.z[0]) if c is not None else complex(z[i])
        if abs(zi.imag) <= 1e-12 * abs(zi):  # a real eigenvalue (rounding may leave −0.0 or −1e-17j)
            zi = complex(zi.real, 0.0)
        if zi.real > 1e-9 * abs(zi) and zi.imag >= 0:  # one of each conjugate pair
            unstable.append(zi * p.s0)
    return clusters, zero, unstable, z[finite]


def _arnoldi_near(p: _Pencil, centre: complex, k: int) -> np.ndarray:
    """The ``k`` eigenvalues nearest ``centre`` by shift-invert Arnoldi (z units)."""
    from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigs

    f, centre = p.factor_near(centre)
    op = LinearOperator((p.n, p.n), matvec=lambda x: f.solve(p.Cs @ x), dtype=complex)
    v0 = np.random.default_rng(3).standard_normal(p.n) + 0j
    k = int(min(k, p.n - 2))
    try:
        theta = eigs(op, k=k, which="LM", v0=v0, return_eigenvectors=False,
                     maxiter=max(300, 20 * k))
    except ArpackNoConvergence as exc:
        theta = exc.eigenvalues
    theta = np.asarray(theta)
    theta = theta[np.abs(theta) > 0]
    return centre - 1.0 / theta


def _null_basis(p: _Pencil, z: complex, m: int) -> _Cluster | None:
    """Refine an ``m``-fold eigenvalue from random starts (block inverse iteration)."""
    rng = np.random.default_rng(5)
    X0 = rng.standard_normal((p.n, m)) + 1j * rng.standard_normal((p.n, m))
    Y0 = rng.standard_normal((p.n, m)) + 1j * rng.standard_normal((p.n, m))
    return _refine_group(p, np.full(m, z), X0, Y0, fixed=3)


def _sparse_eigen(p: _Pencil, lo: float, hi: float, count: Callable[[list[complex]], int],
                  notes: list[str]) -> tuple[list[_Cluster], int | None]:
    """Eigenvalues in the trapezoid T by shift-invert Arnoldi in sub-regions whose
    eigenvalue count is known; a region not fully accounted for is split in two."""
    top = _region(lo, hi)
    try:
        total = count(top)
    except _Unreliable as exc:
        notes.append(f"independent count failed ({exc}); sparse search not certified")
        total = None
    found: list[_Cluster] = []
    queue: list[tuple[list[complex], int | None]] = [(top, total)]
    budget = 400
    while queue and budget > 0:
        budget -= 1
        poly, n = queue.pop()
        if n == 0:
            continue
        zs = np.array(poly)
        xmin, xmax, ymin, ymax = zs.real.min(), zs.real.max(), zs.imag.min(), zs.imag.max()
        centre = complex(0.5 * (xmin + xmax), 0.5 * (ymin + ymax))
        if n is None:
            want = 30
        else:
            want = max(2 * n + 4, n + 8)
        got: list[_Cluster] = []
        for _ in range(3 if n is None or n <= SLICE_MAX else 0):  # big regions: split first
            cand = _arnoldi_near(p, centre, want)
            cand = cand[[_inside(poly, complex(c), 1e-12) for c in cand]]
            got = []
            for g in _clusters(cand):
                # a fresh random block of the group's size; the Arnoldi values seed the shift
                c = _null_basis(p, complex(np.mean(cand[g])), len(g))
                if c is not None:
                    got.append(c)
            have = sum(c.z.size for c in got)
            if n is None or have >= n or want >= p.n - 2:
                break
            want = min(2 * want, p.n - 2)
        have = sum(c.z.size for c in got)
        if n is None or have == n:
            found.extend(got)
            continue
        size = max(xmax - xmin, ymax - ymin)
        if size <= 1e-9 * abs(centre) and len(got) == 1:
            # one distinct eigenvalue whose multiplicity Arnoldi did not resolve
            c = _null_basis(p, complex(np.mean(got[0].z)), n)
            if c is not None:
                found.append(c)
                continue
        # split across the band (or, for a very flat box, across its width), slightly off
        # centre so that the cut never runs along the imaginary axis
        for frac in (0.5123, 0.4871, 0.5377):
            if xmax - xmin > 50 * (ymax - ymin):
                v, axis = xmin + frac * (xmax - xmin), "x"
            else:
                v, axis = ymin + frac * (ymax - ymin), "y"
            a_poly = _clip(poly, axis, v, True)
            b_poly = _clip(poly, axis, v, False)
            try:
                na = count(a_poly)
            except _Unreliable:
                continue
            if not 0 <= na <= n:  # winding numbers that do not add up: not this cut
                continue
            queue.append((a_poly, na))
            queue.append((b_poly, n - na))
            break
        else:
            notes.append("sparse search: could not split a region around "
                         f"{abs(centre.imag) * p.s0 / _TWO_PI:.6g} Hz")
            found.extend(got)
    if queue:
        notes.append("sparse search stopped on its region budget; some modes may be missing")
    # the same eigenvalue seen from two regions (on a shared edge) counts once
    merged: list[_Cluster] = []
    for c in sorted(found, key=lambda c: (c.z[0].imag, c.z[0].real)):
        if merged and abs(merged[-1].z[0] - c.z[0]) <= CLUSTER_RTOL * abs(c.z[0]) \
                and merged[-1].z.size == c.z.size:
            continue
        merged.append(c)
    return merged, total


@dataclass
class _Mode:
    z: complex
    x: np.ndarray  # (N,) circuit units, normalised
    participation: float
    residual: float
    group: int
    multiplicity: int


def _modes(p: _Pencil, clusters: list[_Cluster]) -> list[_Mode]:
    """Normalised mode vectors (see the module docstring for the rule)."""
    out: list[_Mode] = []
    nn = p.nn
    bnorm = np.linalg.norm(p.bs)
    for gi, c in enumerate(clusters):
        m = c.z.size
        X, Y, zs = c.X, c.Y, c.z
        spread = float(np.max(np.abs(zs - np.mean(zs)))) if m > 1 else 0.0
        if m > 1 and spread <= 1e-12 * abs(np.mean(zs)) and nn >= m:
            # degenerate: a deterministic basis, identity at m pivot nodes
            V = (p.d2[:, None] * X)[:nn]
            _, _, piv = la.qr(V.T, pivoting=True, mode="economic")
            pivots = np.sort(piv[:m])
            T = np.linalg.inv(V[pivots])
            X = X @ T
            zs = np.full(m, complex(np.mean(zs)))
        M = Y.conj().T @ (p.Cs @ X)
        try:
            Yhat = Y @ np.linalg.inv(M).conj().T  # biorthogonal: Ŷᴴ·Cs·X = I
        except np.linalg.LinAlgError:
            Yhat = Y
        for i in range(m):
            x = p.d2 * X[:, i]
            v = x[:nn]
            if nn:
                mags = np.abs(v)
                big = mags.max()
                ref = int(np.argmax(mags >= (1 - 1e-9) * big))
                x = x / (v[ref] / abs(v[ref]) * big)
            yh = Yhat[:, i]
            part = float(abs(np.vdot(yh, p.bs)) / (np.linalg.norm(yh) * bnorm)) if bnorm > 0 else 0.0
            out.append(_Mode(complex(zs[i]), x, part, float(c.residual[min(i, c.residual.size - 1)]),
                             gi, m))
    return out
