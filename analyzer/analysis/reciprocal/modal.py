"""Long sweeps of big lossless networks by a modal split with an interpolated remainder.

For a lossless reciprocal network (:mod:`analyzer.analysis.reciprocal`) the DOF response to the
forces f = Tᵀi is, with M-orthonormal eigenpairs (λ_i, q_i) of K − λM and s = ω²::

    q(s) = Σ_near q_i·(q_iᵀf)/(λ_i − s)  +  R(s),     R(s) = (K − sM)⁻¹·Pᵀf

where "near" are the modes whose λ lies in a window around the swept interval
[a, b] of s, and P = I − Q·Qᵀ·M removes them (the massless DOFs' static response stays
in R). R has poles only at the excluded eigenvalues, all outside the window, so on
[a, b] it is analytic inside the Bernstein ellipse through the nearest window edge:
Chebyshev interpolation in s converges like ρ⁻ᵐ with ρ = x + √(x² − 1), x the window
half-width in units of the interval half-width. ``m`` nodes are solved exactly
(first-order form H(ω), one banded LU each, re-projected against Q so that
round-off along the near modes cannot be amplified by a nearby pole), every other
point is a small matrix product.

The window's eigenpairs come from :meth:`ReciprocalForm.eigenpairs` (spectrum slicing)
and their number is certified by inertia counts at both window edges; a few points
between the nodes are then solved directly and must agree with the split to
:data:`CHECK_RTOL`. If anything fails (count mismatch, too many modes for the split to
pay, a check point off) :func:`split_sweep` returns ``None`` and the caller solves
every point directly.

Units: ω in rad/s, s = ω² in rad²/s²; arrays over frequency have frequency first.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from .spectrum import refine_pairs

__all__ = ["split_sweep", "WINDOW", "CHECK_RTOL"]

#: window half-width around [a, b] in s, in units of the interval's half-width
WINDOW = 3.0
#: target relative accuracy of the interpolated remainder (sets the node count)
INTERP_TOL = 1e-13
#: largest allowed disagreement of split and direct solutions at the check points,
#: relative to the probe response there
CHECK_RTOL = 1e-9
#: points solved directly to check the split
CHECK_POINTS = 3
#: cost model in units of one point solve: the split is used when
#: FIXED + PER_MODE·modes + nodes + checks <= GAIN·points
FIXED_COST, PER_MODE_COST, GAIN = 40.0, 3.0, 0.5
#: at most this many window modes (their vectors are kept, (n, k))
MAX_MODES = 400
#: frequencies evaluated per block (bounds the (block, k) and (block, m) temporaries)
_BLOCK = 2048


def _cheb_nodes(a: float, b: float, m: int) -> np.ndarray:
    """Chebyshev points of the second kind on [a, b], ascending, (m,)."""
    c, h = 0.5 * (a + b), 0.5 * (b - a)
    return c - h * np.cos(np.pi * np.arange(m) / (m - 1))


def _bary_matrix(nodes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(len(x), m) matrix of the barycentric interpolant through Chebyshev points."""
    m = nodes.size
    w = np.where(np.arange(m) % 2 == 0, 1.0, -1.0)
    w[0] *= 0.5
    w[-1] *= 0.5
    d = x[:, None] - nodes[None, :]
    exact = d == 0
    with np.errstate(divide="ignore", invalid="ignore"):
        W = w[None, :] / d
    hit = exact.any(axis=1)
    W[hit] = exact[hit].astype(float)
    return W / W.sum(axis=1, keepdims=True)


def node_count(window: float, tol: float) -> int:
    """Chebyshev nodes for ``tol`` when the nearest pole is ``window`` half-widths out."""
    rho = window + math.sqrt(window * window - 1.0)
    return int(math.ceil(math.log(1.0 / tol) / math.log(rho))) + 2


#: Chebyshev nodes of the remainder (19 for the default window and tolerance)
NODES = node_count(WINDOW, INTERP_TOL)


def split_sweep(form, omega: np.ndarray, Tp) -> np.ndarray | None:
    """Probe responses q_P(ω) = Tp·(K − ω²M)⁻¹·Tᵀi at ``omega`` (F,) rad/s, all > 0.

    Returns (F, P) complex flux responses (the caller multiplies by jω for volts), or
    ``None`` when the split does not pay or does not verify (solve directly then).
    """
    s = omega * omega
    F = s.size
    a, b = float(s.min()), float(s.max())
    if not (F >= 2 and b > a):
        return None
    m = NODES
    budget = GAIN * F - FIXED_COST - m - CHECK_POINTS
    if budget <= 0:
        return None
    c, h = 0.5 * (a + b), 0.5 * (b - a)
    s_lo, s_hi = c - WINDOW * h, c + WINDOW * h
    f_lo = math.sqrt(s_lo) / (2 * math.pi) if s_lo > 0 else 0.0
    f_hi = math.sqrt(s_hi) / (2 * math.pi)
    counts = (form.count_below(f_lo), form.count_below(f_hi))
    k = counts[1] - counts[0]
    if PER_MODE_COST * k > budget or k > MAX_MODES:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lam, Q = form.eigenpairs(f_lo, f_hi, counts=counts)
    found, expected = form.last_certificate
    if found != expected:
        return None
    lam, Q = refine_pairs(form, lam, Q, s_hi)
    f = form.load
    Tp = Tp.tocsr()
    modal_force = Q.T @ f  # (k,) complex
    TQ = np.asarray(Tp @ Q)  # (P, k)
    MQ = form.M @ Q  # (n, k)
    f_high = f - MQ @ modal_force  # Pᵀf: the near modes removed

    def remainder(points: np.ndarray) -> np.ndarray:
        """R(s) at ``points`` (s values): (len, n), re-projected against Q."""
        x = form.solve(np.sqrt(points), f_high)
        x -= (x @ MQ) @ Q.T  # x ← P·x (round-off along near modes)
        return x

    nodes = _cheb_nodes(a, b, m)
    nodes = np.clip(nodes, a, b)
    R_nodes = np.asarray(remainder(nodes) @ Tp.T)  # (m, P)

    def evaluate(points: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            D = 1.0 / (lam[None, :] - points[:, None])  # (f, k)
        return (D * modal_force[None, :]) @ TQ.T + _bary_matrix(nodes, points) @ R_nodes

    # check points: midway (in the Chebyshev angle) between nodes, one in each third
    # of the list, the one farthest (relatively) from every window eigenvalue
    theta = np.pi * (np.arange(m - 1) + 0.5) / (m - 1)
    mids = c - h * np.cos(theta)
    if lam.size:
        gap = np.min(np.abs(mids[:, None] - lam[None, :]) / np.maximum(lam[None, :], mids[:, None]), axis=1)
    else:
        gap = np.ones(mids.size)
    checks = np.array([part[np.argmax(gap[part])] for part in
                       np.array_split(np.arange(mids.size), CHECK_POINTS) if part.size])
    checks = mids[checks]
    direct = np.asarray(form.solve(np.sqrt(checks), f) @ Tp.T)
    split = evaluate(checks)
    scale = np.max(np.abs(direct), axis=1)
    err = np.max(np.abs(split - direct), axis=1)
    if not np.all(err <= CHECK_RTOL * np.maximum(scale, np.finfo(float).tiny)):
        return None
    out = np.empty((F, TQ.shape[0]), dtype=complex)
    for i in range(0, F, _BLOCK):
        out[i:i + _BLOCK] = evaluate(s[i:i + _BLOCK])
    return out
