"""The lumped beam of :mod:`analyzer.mechanics.lumped` solved in band form, O(N).

The band form itself — DOFs ordered along the beam, K = GᵀG kept factored, the
inertia counts of H(ω, ω) = [[ω·I, G], [Gᵀ, ω·M]] and the shifted band solves — is
:mod:`analyzer.mechanics.bandform`. Here: only the modes below a frequency are
computed, complete by count.

- **Eigenpairs.** Shift-invert Lanczos on OP = (K − σM)⁻¹M (full
  reorthogonalisation in the M inner product, locking), each solve a banded LU
  with partial pivoting (LAPACK ?gbtrf/?gbtrs) of H(a, b) with ab = σ
  (a = √|σ|, b = ±√|σ|); systems of at most :data:`DENSE_N` DOFs are solved
  densely. The lowest slice is solved at σ = −δ < 0 with the two rigid-body modes
  (known exactly) projected out, so it finds the lowest elastic modes; a band
  holding more than :data:`SLICE_MAX` modes is cut into slices at count-bisected
  frequencies and each solved around its midpoint. Every slice is certified: the
  converged eigenvalues found in it must be as many as the difference of the
  counts at its ends. A mismatch raises.
- **Refinement.** Each ω² is the Rayleigh quotient ‖G·q‖²/(qᵀMq) through the
  factor (a sum of squares: no cancellation), each residual is checked.

Memory and time are linear in N for a fixed band of modes; a 100,000-section
nonuniform beam with shear, rotary inertia and a sprung mass takes ~4 s and
~360 MB for its 12 modes below 1,000 cpm (one BLAS thread, on a shared machine;
docs/benchmarks.md). The dense solver (:func:`analyzer.mechanics.lumped.lumped_modes`)
is the test oracle.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import AnalyzerError, ModelError
from .bandform import BandedSystem, ShiftSolve, assemble_banded, count_below, spectrum_top, \
    sprung_energy_fractions
from .model import Beam, SprungMass
from .modes import Mode, make_mode

TWO_PI = 2.0 * math.pi

#: most modes one shift-invert Lanczos run is asked for; bands with more are sliced
SLICE_MAX = 48
#: a Ritz pair is kept when its residual ‖OP·x − θx‖_M is below this × |θ|
LANCZOS_RTOL = 1e-12
#: a residual ‖Kq − λMq‖ above this × ‖|G|ᵀ|G||q|‖ + λ‖|M||q|‖ (its rounding level) is an error.
#: Not 1e-10: LAPACK's own eigenvectors (scipy eigh of the condensed K, M) of a made-up 40-section
#: beam whose properties scatter by e^N(0, 2.5) reach 2.2e-10 by this measure, and the band
#: solver's 5.6e-10 there (a spectrum spanning 1e6) was refused although it agrees with the
#: analog to 1e-9; a Ritz pair that has not converged is orders of magnitude above either
RESIDUAL_RTOL = 1e-8

def _lanczos(system: BandedSystem, sigma: float, lo: float, hi: float, want: int
             ) -> tuple[np.ndarray, np.ndarray]:
    """Eigenpairs of K − λM with λ in [lo, hi) by shift-invert Lanczos around σ.

    OP = (K − σM)⁻¹·M is self-adjoint in the M inner product; the Krylov basis is
    reorthogonalised in full (two Gram–Schmidt passes as matrix products) against
    itself and against the locked vectors — the two rigid-body modes (so they are
    never found) and what earlier runs found. A run of m steps keeps the Ritz pairs
    whose residual ‖OP·x − θx‖_M = |β_m·s_mi| is below :data:`LANCZOS_RTOL`·|θ|; if fewer than
    ``want`` lie in [lo, hi), a longer run follows, M-orthogonal to those kept.
    Returns λ [k] (ascending) and Q [n, k] (M-orthonormal), k ≤ want + the ones
    found outside that the caller may use as a check.
    """
    from scipy.linalg import eigh_tridiagonal

    n = system.n_dof
    for attempt in range(4):
        try:
            solve = ShiftSolve(system, sigma * (1.0 + 1e-12 * attempt) + (1e-300 if sigma == 0 else 0.0))
            break
        except ZeroDivisionError:
            continue
    else:  # pragma: no cover
        raise AnalyzerError(f"lumped band solver: H is singular at the shift {sigma:.6g}")
    M = system.M
    rng = np.random.default_rng(20240613)
    lams: list[float] = []
    vecs: list[np.ndarray] = []
    m = want + 25
    for _attempt in range(8):
        L = np.hstack([system.rigid] + [v[:, None] for v in vecs])
        avail = system.n_massive - L.shape[1]  # dimension left to explore
        if sum(1 for l in lams if lo <= l < hi) >= want or avail <= 0:
            break
        ML = M @ L
        steps_max = max(1, min(m, avail))
        V = np.zeros((steps_max + 1, n))  # basis vectors as contiguous rows
        alpha = np.zeros(steps_max)
        beta = np.zeros(steps_max)
        v = solve(M @ rng.standard_normal(n))  # in the range of OP (massless DOFs consistent)
        for _ in range(2):
            v -= L @ (ML.T @ v)
        v /= math.sqrt(v @ (M @ v))
        V[0] = v
        steps = steps_max
        for j in range(steps_max):
            Mv = M @ V[j]
            w = solve(Mv)
            alpha[j] = w @ Mv
            for _ in range(2):  # full reorthogonalization (M inner product)
                Mw = M @ w
                w -= (V[:j + 1] @ Mw) @ V[:j + 1]
                w -= L @ (ML.T @ w)
            bnorm = math.sqrt(max(w @ (M @ w), 0.0))
            beta[j] = bnorm
            if bnorm <= 1e-14 * abs(alpha[j]) or j == steps_max - 1:
                steps = j + 1
                break
            V[j + 1] = w / bnorm
        theta, S = eigh_tridiagonal(alpha[:steps], beta[:steps - 1])
        resid = np.abs(beta[steps - 1] * S[-1, :])
        ok = (resid <= LANCZOS_RTOL * np.abs(theta)) & (theta != 0)
        with np.errstate(divide="ignore"):
            lam = sigma + 1.0 / theta
        for i in np.flatnonzero(ok):
            x = S[:, i] @ V[:steps]
            x -= L @ (ML.T @ x)
            x /= math.sqrt(x @ (M @ x))
            lams.append(float(lam[i]))
            vecs.append(x)
        if steps_max == avail:  # the whole space was spanned: nothing more to find
            break
        m = 2 * m
    lam = np.asarray(lams)
    Q = np.column_stack(vecs) if vecs else np.zeros((n, 0))
    o = np.argsort(lam)
    return lam[o], Q[:, o]


#: at most this many DOFs: the eigenpairs come from a dense solve (too small for Lanczos)
DENSE_N = 80


def _eigs(system: BandedSystem, sigma: float, lo: float, hi: float, want: int, k: int
          ) -> tuple[np.ndarray, np.ndarray]:
    """Elastic eigenpairs of K − λM: Lanczos until ``want`` lie in [lo, hi) (maybe
    with some beyond), or the k nearest σ (dense, small systems); λ ascending,
    Q [n_dof, ·] (q̂)."""
    if system.n_dof > DENSE_N:
        return _lanczos(system, sigma, lo, hi, want)
    import scipy.linalg as sla

    K = (system.G.T @ system.G).toarray()
    M = system.M.toarray()
    zero = ~np.any(M != 0.0, axis=1)
    keep, drop = np.flatnonzero(~zero), np.flatnonzero(zero)
    Kmm = K[np.ix_(keep, keep)]
    if drop.size:  # static condensation of the massless rotations
        X = np.linalg.solve(K[np.ix_(drop, drop)], K[np.ix_(drop, keep)])
        Kmm = Kmm - K[np.ix_(keep, drop)] @ X
    lam, V = sla.eigh(0.5 * (Kmm + Kmm.T), M[np.ix_(keep, keep)])
    Q = np.zeros((system.n_dof, lam.size))
    Q[keep] = V
    if drop.size:
        Q[drop] = -X @ V
    R = system.rigid
    Q = Q - R @ (system.Mx(R).T @ Q)  # the two lowest are the rigid pair: gone
    lam, Q = lam[2:], Q[:, 2:]
    near = np.argsort(np.abs(lam - sigma), kind="stable")[:k]
    near = np.sort(near)
    return lam[near], Q[:, near]


def _condense_massless(system: BandedSystem, Q: np.ndarray) -> np.ndarray:
    """``Q`` [n_dof, k] with its massless components made exactly consistent:
    q_0 = −K_00⁻¹·K_0m·q_m (static condensation; the M inner product of the Lanczos
    run does not see them, so they carry its convergence error otherwise)."""
    import scipy.sparse.linalg as sla

    massless = np.flatnonzero(np.diff(system.M.indptr) == 0)  # empty rows of M (CSR)
    if massless.size == 0 or Q.shape[1] == 0:
        return Q
    massive = np.setdiff1d(np.arange(system.n_dof), massless)
    K = (system.G.T @ system.G).tocsr()
    K0 = K[massless]
    Q = Q.copy()
    Q[massless] = -sla.splu(K0[:, massless].tocsc()).solve(np.asarray(K0[:, massive] @ Q[massive]))
    return Q


def _refine(system: BandedSystem, lam: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rayleigh quotients through the factor, M-normalised vectors; residuals checked."""
    Q = _condense_massless(system, Q)
    GQ = system.G @ Q
    MQ = system.Mx(Q)
    qmq = np.einsum("ij,ij->j", Q, MQ)
    lam_rq = np.einsum("ij,ij->j", GQ, GQ) / qmq
    Q = Q / np.sqrt(qmq)
    KQ = system.G.T @ (GQ / np.sqrt(qmq))
    MQ = MQ / np.sqrt(qmq)
    res = np.linalg.norm(KQ - MQ * lam_rq, axis=0)
    # componentwise backward-error scale: what rounding leaves in Gᵀ(G·q) − λM·q
    absG = abs(system.G)
    scale = (np.linalg.norm(absG.T @ (absG @ np.abs(Q)), axis=0)
             + lam_rq * np.linalg.norm(abs(system.M) @ np.abs(Q), axis=0))
    bad = ~(res <= RESIDUAL_RTOL * scale)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise AnalyzerError(f"lumped band solver: mode at {math.sqrt(max(lam_rq[i], 0)):.6g} rad/s did "
                            f"not converge (relative residual {res[i] / scale[i]:.2e})")
    return lam_rq, Q


def _slice_bounds(system: BandedSystem, lam_hi: float, c_hi: int) -> list[tuple[float, float, int, int]]:
    """Cut [0, λ_hi) into slices holding at most :data:`SLICE_MAX` modes each.

    Returns ``(λ_lo, λ_hi, count_lo, count_hi)`` per slice (counts include the two
    rigid-body modes; the first slice starts at 0 with count 2). Cuts are bisected
    geometrically on counts; a cluster tighter than 1e-12 relative stays in one slice.
    """
    out = []
    lo, c_lo = 0.0, 2
    while c_hi - c_lo > SLICE_MAX:
        a, ca = (lo, c_lo) if lo > 0 else (lam_hi * 1e-24, 2)
        b, cb = lam_hi, c_hi
        while True:
            m = math.sqrt(a * b)
            cm = count_below(system, math.sqrt(m))
            if cm - c_lo > SLICE_MAX:
                b, cb = m, cm
            elif cm - c_lo < SLICE_MAX // 2:
                a, ca = m, cm
            else:
                cut, c_cut = m, cm
                break
            if b - a <= 1e-12 * b:
                cut, c_cut = (a, ca) if ca > c_lo else (b, cb)
                break
        out.append((lo, cut, c_lo, c_cut))
        lo, c_lo = cut, c_cut
    out.append((lo, lam_hi, c_lo, c_hi))
    return out


def banded_eigenpairs(system: BandedSystem, omega_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Every elastic ω² < omega_max² with its M-orthonormal vector (in q̂), ascending.

    Returns ``(λ [k], Q [n_dof, k])``; k is certified by inertia counts.
    """
    lam_hi = float(omega_max) ** 2
    c_hi = count_below(system, omega_max)
    if c_hi <= 2:
        return np.zeros(0), np.zeros((system.n_dof, 0))
    lams, vecs = [], []
    for lo, hi, c_lo, c_cut in _slice_bounds(system, lam_hi, c_hi):
        want = c_cut - c_lo
        if want == 0:
            continue
        avail = system.n_massive - 2  # elastic modes in all
        k = want + 1 if want + 1 <= avail else want  # dense: one more, to see the slice's edge
        # the lowest slice: below every elastic mode (the rigid pair is projected out)
        sigma = -0.25 * _lowest_bound(system, hi) if lo == 0.0 else 0.5 * (lo + hi)
        lam, Q = _eigs(system, sigma, lo, hi, want, k)
        inside = (lam >= lo) & (lam < hi)
        # the count and Lanczos must agree (and the dense k-th must lie outside)
        if int(np.count_nonzero(inside)) != want or (system.n_dof <= DENSE_N and k > want and inside.all()):
            raise AnalyzerError(
                f"lumped band solver: {int(np.count_nonzero(inside))} modes found between "
                f"{math.sqrt(lo):.6g} and {math.sqrt(hi):.6g} rad/s where the inertia count says {want}")
        lams.append(lam[inside])
        vecs.append(Q[:, inside])
    lam = np.concatenate(lams)
    Q = np.hstack(vecs)
    lam, Q = _refine(system, lam, Q)
    o = np.argsort(lam)
    return lam[o], Q[:, o]


def _lowest_bound(system: BandedSystem, lam_hi: float) -> float:
    """A positive λ at most about the lowest elastic eigenvalue (a shift scale).

    The Rayleigh quotient of the smoothest non-rigid shape (a quadratic in x, made
    M-orthogonal to the rigid-body modes) bounds the lowest beam mode from above;
    a sprung mass can sit lower, at most at its own K/m. Clipped to λ_hi.
    """
    n = system.y.size
    x = np.arange(n) * system.dx
    yv = (x - x.mean()) ** 2
    v = np.zeros(system.n_dof)
    v[system.y] = yv
    if system.theta.size:  # the rotations follow the slope (no shear strain to speak of)
        v[system.theta] = np.diff(yv) / system.dx
    if system.z.size:
        v[system.z] = yv[system.sprung_station]
    v = v / system.d  # into q̂
    v -= system.rigid @ (system.Mx(system.rigid).T @ v)
    gv = system.G @ v
    rq = float(gv @ gv) / float(v @ system.Mx(v))
    bound = min(rq, lam_hi)
    if system.z.size:
        K_over_m = (system.G.multiply(system.G).sum(axis=0).A1)[system.z]  # = K·d_z² = K/m
        bound = min(bound, float(np.min(K_over_m)))
    return max(bound, 1e-300)


def banded_modes(beam: Beam, sprung: tuple[SprungMass, ...] | list[SprungMass] = (),
                 max_cpm: float | None = None, *, n_modes: int | None = None,
                 method: str = "lumped") -> list[Mode]:
    """Elastic modes of the lumped model below ``max_cpm`` and/or the first ``n_modes``.

    The band-form solver of this module: memory and time O(N) for a given band of
    modes, every mode below ``max_cpm`` found and counted (neither given: the whole
    spectrum, in slices — O(N²) then). Shapes and sprung displacements are
    normalised as in :mod:`analyzer.mechanics.modes`, with each mode's
    ``sprung_energy_fraction``; ``method`` names them (default ``"lumped"``).
    """
    system = assemble_banded(beam, sprung)
    lam, Q = system_eigenpairs(system, max_cpm, n_modes)
    return modes_of(system, lam, Q, method)


def system_eigenpairs(system: BandedSystem, max_cpm: float | None = None, n_modes: int | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``(λ [k], Q [n_dof, k])`` of :func:`banded_eigenpairs` below ``max_cpm`` (cpm) and/or the
    first ``n_modes`` (ascending; Q in q̂, M-orthonormal); neither: the whole spectrum."""
    if n_modes is not None and (isinstance(n_modes, bool) or int(n_modes) != n_modes or n_modes < 0):
        raise ModelError(f"n_modes: must be a non-negative integer, got {n_modes!r}")
    omega_max = math.inf if max_cpm is None else float(max_cpm) * TWO_PI / 60.0
    if n_modes is not None:
        omega_max = min(omega_max, omega_for_count(system, int(n_modes) + 2))
    if math.isinf(omega_max):
        omega_max = math.sqrt(spectrum_top(system)) * 1.01
    lam, Q = banded_eigenpairs(system, omega_max)
    if n_modes is not None:
        lam, Q = lam[:n_modes], Q[:, :n_modes]
    return lam, Q


def omega_for_count(system: BandedSystem, count: int) -> float:
    """An ω (rad/s) with at least ``count`` natural frequencies below it (rigid ones included),
    and not many more: doubled from below the lowest mode, then bisected on the count
    (at most 40 halvings) towards exactly ``count``; ``inf`` past the whole spectrum."""
    if count > system.n_massive:
        return math.inf
    hi = math.sqrt(_lowest_bound(system, math.inf))
    lo = 0.0
    while count_below(system, hi) < count:
        lo, hi = hi, 2.0 * hi
    for _ in range(40):
        if count_below(system, hi) == count or hi - lo <= 1e-3 * hi:
            break
        mid = 0.5 * (lo + hi)
        if count_below(system, mid) >= count:
            hi = mid
        else:
            lo = mid
    return hi


def modes_of(system: BandedSystem, lam: np.ndarray, Q: np.ndarray, method: str = "lumped") -> list[Mode]:
    """:class:`Mode` objects of eigenpairs ``lam`` [k], ``Q`` [n_dof, k] (q̂) of ``system``."""
    q = Q * system.d[:, None]
    frac = sprung_energy_fractions(system, Q)
    return [make_mode(math.sqrt(l), q[system.y, j], q[system.z, j], method, sprung_energy_fraction=frac[j])
            for j, l in enumerate(lam)]


def band_edges(beam: Beam, sprung: tuple[SprungMass, ...] | list[SprungMass] = (),
               omega_max: float | None = None) -> tuple[float, float]:
    """(lowest elastic ω, min(highest ω, ``omega_max``)) of the lumped model, rad/s.

    What the ``analog`` method needs to place its band, without solving the whole
    spectrum: the lowest mode by shift-invert Lanczos below the spectrum (checked
    by a count just below it), the highest by Lanczos at a shift above the
    spectrum — skipped when a count shows modes above ``omega_max``.
    """
    system = assemble_banded(beam, sprung)
    if system.n_massive <= 2:  # pragma: no cover - a beam has at least one elastic mode
        raise ModelError("beam: the model has no elastic modes")
    lam, _ = _eigs(system, -0.25 * _lowest_bound(system, math.inf), 0.0, math.inf, 1, 1)
    low = float(lam[0])
    if count_below(system, math.sqrt(low) * (1 - 1e-9)) != 2:  # pragma: no cover - certificate
        raise AnalyzerError("lumped band solver: the lowest mode found is not the lowest")
    if omega_max is not None and count_below(system, omega_max) < system.n_massive:
        return math.sqrt(low), float(omega_max)
    lam, _ = _eigs(system, 2.0 * spectrum_top(system), 0.0, math.inf, 1, 1)
    high = float(lam[-1])
    if count_below(system, math.sqrt(high) * (1 + 1e-9)) != system.n_massive:  # pragma: no cover
        raise AnalyzerError("lumped band solver: the highest mode found is not the highest")
    return math.sqrt(low), math.sqrt(high) if omega_max is None else min(math.sqrt(high), float(omega_max))
