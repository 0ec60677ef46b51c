"""Eigenpairs of K − ω²M: the dense solver with its Rayleigh–Ritz refinement, and
spectrum slicing (inertia counts + shift-invert Lanczos) for big networks.

Functions of a :class:`~analyzer.analysis.reciprocal.form.ReciprocalForm` (``form``);
its public :meth:`~ReciprocalForm.eigenpairs` chooses among them.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ...errors import AnalyzerError
from .invit import banded_scaled_k, banded_values, inverse_iteration

if TYPE_CHECKING:  # pragma: no cover
    from .form import ReciprocalForm

#: dense eigenvalues below this fraction of the largest are refined together by
#: Rayleigh–Ritz through the factor G (forming K loses them to rounding)
LOW_BLOCK_RTOL = 1e-8
#: at most this many eigenvalues per shift-invert Lanczos run (spectrum slicing)
SLICE_MAX = 32
#: eigenvalues below this fraction of the scale are rigid-body (zero) modes in refinement
ZERO_RTOL = 1e-10
#: :func:`refine_pairs` iterates until no positive eigenvalue moves by more than this
#: (relative), at most REFINE_STEPS times
REFINE_RTOL = 1e-13
REFINE_STEPS = 4


def lambda_upper(form: "ReciprocalForm") -> float:
    """An ω² above every finite eigenvalue (found by doubling with counts)."""
    d = form.M.diagonal()
    kd = form.K.diagonal()
    mass = d > 0
    lam = float(np.max(kd[mass] / d[mass], initial=1.0)) if mass.any() else 1.0
    lam = max(lam, 1e-300)
    for _ in range(200):
        if form.count_below(math.sqrt(lam) / (2 * math.pi)) >= form.n_massive:
            return lam
        lam *= 4.0
    raise AnalyzerError("could not bound the spectrum")


def dense_with_sliced_bottom(form: "ReciprocalForm", lo: float, hi: float, c_lo: int, c_hi: int
                              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Most of the spectrum of a big network: dense, with the bottom by slicing.

    Dense eigenvalues are Rayleigh quotients through G, whose relative error grows
    like ε·(λ_max/λ)^½; below ``LOW_BLOCK_RTOL·λ_max`` (the lowest dozen modes of a
    2,000-section beam) they are replaced by shift-invert Lanczos on H(ω), which
    keeps ~1e-12. The cut lies midway (geometrically) in a gap of the dense values
    and is certified by an inertia count like the band edges. Returns
    ``(λ, Q, res)`` with ``res = ‖(K − λM)q‖/‖q‖`` where the route computed it
    (inverse iteration), NaN elsewhere.
    """
    banded = banded_scaled_k(form)
    if banded is not None:
        lamD = banded_values(banded)
        QD = None
    else:
        lamD, QD = dense_modes(form)
    top = float(lamD[-1]) if lamD.size else 0.0
    j = int(np.searchsorted(lamD, LOW_BLOCK_RTOL * top))  # lamD[:j] below the threshold
    while j < lamD.size and lamD[j] <= 0:
        j += 1
    if j >= lamD.size or lamD[j] >= hi or j == 0:
        if QD is None:
            lamD, QD = dense_modes(form)
        keep = (lamD >= lo) & (lamD < hi)
        return lamD[keep], QD[:, keep], np.full(int(keep.sum()), np.nan)
    cut = math.sqrt(lamD[j - 1] * lamD[j]) if lamD[j - 1] > 0 else 0.5 * lamD[j]
    lead = (np.zeros(0), np.zeros((form.n, 0)))
    if cut > lo:
        c_cut = form.count_below(math.sqrt(cut) / (2 * math.pi))
        lamL, QL = slice_spectrum(form, lo, cut, c_lo, c_cut, True, depth=0)
        o = np.argsort(lamL)
        lead = (lamL[o], QL[:, o])
    a = int(np.searchsorted(lamD, max(lo, cut)))
    b = int(np.searchsorted(lamD, hi))
    if QD is None:
        # the bottom goes in front of the inverse iteration's columns (no copy after)
        out = inverse_iteration(form, banded, lamD[a:b], lead=lead)
        if out is not None:
            return out
        lamD, QD = dense_modes(form)  # a cluster: the dense solver's orthogonal vectors
        a = int(np.searchsorted(lamD, max(lo, cut)))
        b = int(np.searchsorted(lamD, hi))
    lam = np.concatenate([lead[0], lamD[a:b]])
    return lam, np.hstack([lead[1], QD[:, a:b]]), np.full(lam.size, np.nan)


def dense_modes(form: "ReciprocalForm") -> tuple[np.ndarray, np.ndarray]:
    """Every finite eigenpair, densely: λ (k,) rad²/s², Q (n, k) M-orthonormal, ascending.

    Massless DOFs are condensed statically: Kc = K_mm − K_mw·K_ww⁻¹·K_wm. With a
    diagonal mass matrix the problem is scaled to the standard one
    D·Kc·D (D = M^-1/2). Forming K squares the conditioning, so the eigenvalues are
    then recomputed as Rayleigh quotients through the factor, λ = ‖G·q‖²/(qᵀMq):
    the error of a Rayleigh quotient is quadratic in the vector's, which brings the
    lowest modes of a long beam from ~1e-5 back to ~1e-11 relative.
    """
    from scipy.linalg import eigh, solve

    if form._dense_cache is not None:
        return form._dense_cache
    m, w = ~form.massless, form.massless
    if w.any():
        K, M = form.K.toarray(), form.M.toarray()
        Kc = K[np.ix_(m, m)]
        S = -solve(K[np.ix_(w, w)], K[np.ix_(w, m)], assume_a="pos")
        Kc = Kc + K[np.ix_(m, w)] @ S
        Mm = M[np.ix_(m, m)]
    else:
        S = None
        Kc = form.K.toarray()
        Mm = None
    if form.m_diagonal:
        d = 1.0 / np.sqrt(form.M.diagonal()[m])
        lam, psi = eigh(d[:, None] * Kc * d[None, :], overwrite_a=True, check_finite=False)
        psi *= d[:, None]
    else:
        lam, psi = eigh(Kc, Mm if Mm is not None else form.M.toarray(), check_finite=False)
    Q = np.zeros((form.n, lam.size))
    Q[m] = psi
    if S is not None:
        Q[w] = S @ psi
    top = max(float(np.max(np.abs(lam), initial=0.0)), 1e-300)
    # the bottom of the spectrum (rigid-body modes and the modes within ~1e8·ε·top of
    # them, which the dense solve mixes): its vectors are only an approximate invariant
    # subspace (a Rayleigh–Ritz step in it left the lowest mode of a random beam whose
    # frequencies span 8e9 off by 4e-6), so each is refined by inverse iteration
    # through H(ω) and a Rayleigh–Ritz step through the factor, to convergence
    p = int(np.searchsorted(lam, LOW_BLOCK_RTOL * top, side="right"))
    low = slice(0, p)  # eigh's values are ascending
    if p:
        X = Q[:, low]
        GX = np.asarray(form.G @ X)
        theta, Y = eigh(GX.T @ GX, X.T @ np.asarray(form.M @ X), check_finite=False)
        theta = np.where(theta <= 1e-15 * max(float(theta.max()), 1e-300), 0.0, theta)
        zeros = min(form.zero_mode_count(), p)
        Xr = X @ Y
        if zeros < p:  # (only rigid-body modes: nothing to refine)
            theta, Xr = refine_pairs(form, np.maximum(theta, 0.0), Xr, LOW_BLOCK_RTOL * top,
                                     steps=REFINE_STEPS, zeros=zeros)
        theta[:zeros] = 0.0
        Q[:, low] = Xr
        lam[low] = theta
    rest = slice(p, lam.size)
    if p < lam.size:
        X = Q[:, rest]
        GX = np.asarray(form.G @ X)
        lam[rest] = np.einsum("ij,ij->j", GX, GX) / np.einsum("ij,ij->j", X, np.asarray(form.M @ X))
    lam = np.maximum(lam, 0.0)
    o = np.argsort(lam, kind="stable")
    form._dense_cache = (lam[o], Q[:, o])
    return form._dense_cache


def refine_pairs(form: "ReciprocalForm", lam: np.ndarray, Q: np.ndarray, top: float, *,
                 steps: int = 1, rtol: float = REFINE_RTOL, zeros: int | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Sharpen eigenpairs (λ (k,) rad²/s², Q (n, k) M-orthonormal): inverse iteration at
    each λ, then Rayleigh–Ritz, ``steps`` times at most (stopping once no positive
    eigenvalue moves by more than ``rtol``, relative).

    Spectrum slicing leaves relative eigenvalue errors ~1e-10 for modes far from a
    slice's shift (and rigid-body vectors with elastic content ~1e-7); the dense solver
    through the formed K leaves the bottom of a wide spectrum off by far more. One step
    x = (K − σM)⁻¹·M·q per mode through H(ω) (the first-order form's accuracy): σ = λ
    for an elastic mode, and for a zero eigenvalue a shift a millionth of the lowest
    positive one (or of ``top``, rad²/s², when there is none), which damps the elastic
    content a millionfold. Then Rayleigh–Ritz on the span of all the vectors with K
    through its factor, which keeps close or repeated modes M-orthonormal: X is made
    M-orthonormal (Y = X·R⁻¹, XᵀMX = RᵀR) and the Ritz pairs come from the SVD
    G·Y = U·Σ·Vᵀ, λ = σ², vectors Y·V. Forming (G·X)ᵀ(G·X) instead puts an absolute
    error ~ε·λ_max(window) (~1e-7 rad²/s² on a 2 kHz window) on every Ritz value, the
    rigid-body zeros included: 3e-9 relative at 1 Hz, and whether it shows depends on
    the BLAS kernel's rounding. The SVD's error in σ is ε·‖G·Y‖, i.e. ~ε²·λ_max on a
    zero λ. If a refined basis is degenerate the pairs of the step before are kept.
    Returns ``(λ (k,), Q (n, k))``, ascending.
    """
    from scipy.linalg import LinAlgError, cholesky, solve_triangular, svd

    for _ in range(max(int(steps), 1)):
        scale = max(float(lam.max(initial=0.0)), top)
        if zeros is None:
            zero = lam <= ZERO_RTOL * scale
        else:
            zero = np.arange(lam.size) < zeros
        positive = lam[~zero]
        sigma0 = 1e-6 * (float(positive.min()) if positive.size else top)
        X = Q.copy()
        for i in range(lam.size):
            w = math.sqrt(sigma0) if zero[i] else math.sqrt(lam[i]) * (1 + 1e-13)
            try:
                x = np.real(form.solve(np.array([w]), form.M @ Q[:, i])[0])
            except AnalyzerError:  # exactly singular at the shift: keep the vector
                continue
            xmx = float(x @ (form.M @ x))
            if xmx > 0 and math.isfinite(xmx):  # (else keep the vector)
                X[:, i] = x / math.sqrt(xmx)
        try:
            R = cholesky(X.T @ np.asarray(form.M @ X))  # upper, XᵀMX = RᵀR
            Y = solve_triangular(R, X.T, trans="T").T  # Y = X·R⁻¹: YᵀMY = I
            GY = np.asarray(form.G @ Y)
            # fewer rows than columns (rigid-body modes): the missing singular values are 0
            _, sv, Vt = svd(GY, full_matrices=GY.shape[0] < GY.shape[1])
        except (LinAlgError, ValueError):
            return lam, Q
        sv = np.concatenate([sv, np.zeros(Vt.shape[0] - sv.size)])
        o = np.argsort(sv)  # ascending λ
        new, Q = sv[o] ** 2, Y @ Vt[o].T
        moved = np.abs(new - lam) > rtol * np.maximum(new, 0.0)
        moved &= ~zero if zeros is not None else new > ZERO_RTOL * max(float(new.max(initial=0.0)), top)
        lam = new
        if not moved.any():
            break
    return lam, Q


def shift_solver(form: "ReciprocalForm", sigma: float):
    """x ↦ (K − σM)⁻¹·x through one sparse LU of H(√σ) (σ > 0); x (n,) or (n, k)."""
    from scipy.sparse.linalg import splu

    omega = math.sqrt(sigma)
    lu = splu(form._H(omega))
    nh, qpos = form.n + form.n_l, form._q_pos

    def solve(x: np.ndarray) -> np.ndarray:
        rhs = np.zeros((nh,) + x.shape[1:])
        rhs[qpos] = -x
        return lu.solve(rhs)[qpos] / omega

    return solve


def lanczos(form: "ReciprocalForm", sigma: float, lo: float, hi: float, want: int,
             locked: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenpairs with λ in [lo, hi) by shift-invert Lanczos around σ.

    Operator OP = (K − σM)⁻¹·M, self-adjoint in the M inner product, with full
    reorthogonalization (two Gram–Schmidt passes as matrix products) and locking:
    a rerun starts M-orthogonal to what was found, which also finds the second
    copy of an exactly repeated eigenvalue (the two rigid-body modes).
    ``locked`` (n, j): vectors already found. Returns λ (k,), Q (n, k).
    """
    from scipy.linalg import eigh_tridiagonal

    solve = shift_solver(form, sigma)
    n = form.n
    if form.m_diagonal:  # the usual case: M·x is a scaling
        mdiag = form.M.diagonal()

        def Mx(x: np.ndarray) -> np.ndarray:
            return mdiag * x if x.ndim == 1 else mdiag[:, None] * x
    else:
        Mx = form.M.__matmul__
    rng = np.random.default_rng(20260101)
    lams: list[float] = []
    vecs: list[np.ndarray] = []
    m = min(n, (3 * want) // 2 + 24)
    for _attempt in range(6):
        if len(lams) >= want:
            break
        L = np.hstack([locked] + [v[:, None] for v in vecs]) if (locked.size or vecs) else np.zeros((n, 0))
        ML = Mx(L)
        V = np.zeros((m + 1, n))  # basis vectors as contiguous rows
        alpha = np.zeros(m)
        beta = np.zeros(m)
        v = rng.standard_normal(n)
        for _ in range(2):
            v -= L @ (ML.T @ v)
        v /= math.sqrt(v @ Mx(v))
        V[0] = v
        steps = m
        for j in range(m):
            Mv = Mx(V[j])
            w = solve(Mv)
            alpha[j] = w @ Mv
            for _ in range(2):  # full reorthogonalization against basis and locked vectors
                Mw = Mx(w)
                w -= (V[:j + 1] @ Mw) @ V[:j + 1]
                if L.shape[1]:
                    w -= L @ (ML.T @ w)
            bnorm = math.sqrt(max(w @ Mx(w), 0.0))
            beta[j] = bnorm
            if bnorm <= 1e-13 * abs(alpha[j]) or j == m - 1:
                steps = j + 1
                break
            V[j + 1] = w / bnorm
        theta, S = eigh_tridiagonal(alpha[:steps], beta[:steps - 1])
        resid = np.abs(beta[steps - 1] * S[-1, :])
        with np.errstate(divide="ignore"):
            lam = sigma + 1.0 / theta
        ok = (resid <= 1e-10 * np.abs(theta)) & (theta != 0)
        lam = np.where(np.abs(lam) <= 1e-10 * sigma, 0.0, lam)  # rigid-body modes
        ok &= (lam >= lo) & (lam < hi)
        for i in np.flatnonzero(ok):
            x = S[:, i] @ V[:steps]
            x /= math.sqrt(x @ Mx(x))
            lams.append(float(lam[i]))
            vecs.append(x)
        m = min(n, 2 * m)
    Q = np.column_stack(vecs) if vecs else np.zeros((n, 0))
    return np.asarray(lams), Q


def slice_spectrum(form: "ReciprocalForm", lo: float, hi: float, c_lo: int, c_hi: int, vectors: bool, depth: int):
    """Eigenpairs with λ in [lo, hi), split by inertia counts into Lanczos-sized slices.

    Returns (λ (k,), Q (n, k)), Q's columns M-orthonormal.
    """
    lams: list[np.ndarray] = []
    vecs: list[np.ndarray] = []
    stack = [(lo, hi, c_lo, c_hi, depth)]
    while stack:
        a, b, ca, cb, d = stack.pop()
        cnt = cb - ca
        if cnt <= 0:
            continue
        if cnt > SLICE_MAX and d < 60:
            mid = 0.5 * (a + b)
            cm = form.count_below(math.sqrt(mid) / (2 * math.pi))
            stack += [(mid, b, cm, cb, d + 1), (a, mid, ca, cm, d + 1)]
            continue
        lam, Q = lanczos(form, 0.5 * (a + b), a, b, cnt, np.zeros((form.n, 0)))
        if lam.size != cnt and d < 60 and (b - a) > 1e-13 * b:
            mid = 0.5 * (a + b)
            cm = form.count_below(math.sqrt(mid) / (2 * math.pi))
            stack += [(mid, b, cm, cb, d + 1), (a, mid, ca, cm, d + 1)]
            continue
        lams.append(lam)
        vecs.append(Q)
    if not lams:
        return np.zeros(0), np.zeros((form.n, 0))
    return np.concatenate(lams), np.hstack(vecs)
