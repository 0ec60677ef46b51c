"""Driven responses of the form: v(ω) = jω·T·(K − ω²M)⁻¹·Tᵀ·i, point by point through
the first-order matrix H(ω) (banded LAPACK, batched dense or sparse LU), or by the full
modal sum for small networks. The modal split for long sweeps of big ones is :mod:`.modal`.

Functions of a :class:`~analyzer.analysis.reciprocal.form.ReciprocalForm` (``form``).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from ...circuit.elements import canonical_node
from ...errors import SingularCircuitError
from .band import _band_storage
from .spectrum import dense_modes

if TYPE_CHECKING:  # pragma: no cover
    from .form import ReciprocalForm

#: below this many unknowns of H a sweep is one batched dense solve
DENSE_SWEEP_N = 120
#: largest half-bandwidth of H for which the LAPACK banded solver is used per point
BAND_MAX = 64
#: memory budget for one batch of dense (F, N, N) matrices or (F, n) solutions, bytes
_BATCH_BYTES = 64 * 2**20


def probe_matrix(form: "ReciprocalForm", probes: list[str] | None) -> sp.csr_matrix:
    if probes is None:
        return form.T
    rows, keep = [], []
    for p in probes:
        name = canonical_node(p)
        if name == "0":
            rows.append(0)
            keep.append(0.0)
            continue
        if name not in form.node_index:
            raise KeyError(f"no node named {p!r}")
        rows.append(form.node_index[name])
        keep.append(1.0)
    Sel = sp.csr_matrix((keep, (np.arange(len(rows)), rows)), shape=(len(rows), len(form.nodes)))
    return (Sel @ form.T).tocsr()


def check_finite(out: np.ndarray, f: np.ndarray) -> np.ndarray:
    if not np.all(np.isfinite(out)):
        bad = np.argmax(~np.all(np.isfinite(out), axis=1))
        raise SingularCircuitError(f"the circuit is singular at {f[bad]:.6g} Hz (a resonance)")
    return out


def check_dc(form: "ReciprocalForm") -> None:
    """Raise :class:`SingularCircuitError` if K has a null space (a rigid-body mode): then
    the response at 0 Hz is undetermined. Decided by :meth:`ReciprocalForm.zero_mode_count`
    (structure, or an inertia count), never by whether an LU happens to hit a zero pivot."""
    zeros = form.zero_mode_count()
    if zeros:
        raise SingularCircuitError(
            f"the circuit is singular at 0 Hz ({zeros} free, rigid-body mode"
            f"{'s' if zeros > 1 else ''} of the network)")


def rhs(form: "ReciprocalForm", f: np.ndarray | None = None) -> np.ndarray:
    """Right-hand side [0; −f] in H order (f: DOF forces (n,), default Tᵀi), as two
    real columns (re, im): (N_H, 2)."""
    f = form.load if f is None else f
    b = np.zeros((form.n + form.n_l, 2))
    b[form._q_pos, 0] = -f.real
    b[form._q_pos, 1] = -np.imag(f)
    return b


def sweep_direct(form: "ReciprocalForm", omega: np.ndarray, Tp: sp.csr_matrix) -> np.ndarray:
    """Solve H(ω)·[y; z] = [0; −Tᵀi] at every ω; z = ω·q, v = j·T·z.  (F, P) complex."""
    F = omega.size
    b = rhs(form)
    TpT = Tp.T.tocsr()  # (n, P)
    out = np.empty((F, Tp.shape[0]), dtype=complex)
    nh = form.n + form.n_l
    per_point = 8 * nh * nh if nh <= DENSE_SWEEP_N else 16 * form.n
    batch = max(1, _BATCH_BYTES // per_point)
    for s in range(0, F, batch):
        w = omega[s:s + batch]
        z = z_rows(form, w, b)
        out[s:s + w.size] = 1j * np.asarray(z @ TpT)
    return out


def z_rows(form: "ReciprocalForm", omega: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z = ω·(K − ω²M)⁻¹·f at each ω of ``omega`` (f,) rad/s: (f, n), real or complex.

    ``b`` is the right-hand side [0; −f] in H order as two real columns (re, im),
    (N_H, 2). Small H: one batched dense solve; narrow band: LAPACK ``dgbsv`` per
    point (one real column for a real drive); else a sparse LU per point.
    """
    nh, n = form.n + form.n_l, form.n
    qpos = form._q_pos
    real = not np.any(b[:, 1])  # the usual drive: real phasors, one right-hand side
    if nh <= DENSE_SWEEP_N:
        z = _dense_solve(form._H0.toarray(), form._H1.toarray(), omega, b)
        return z[:, qpos, 0] if real else z[:, qpos, 0] + 1j * z[:, qpos, 1]
    out = np.empty((omega.size, n), dtype=float if real else complex)
    if form._hbw <= BAND_MAX:
        from scipy.linalg.lapack import dgbsv

        if form._ab is None:
            form._ab = (_band_storage(form._H0, form._hbw), _band_storage(form._H1, form._hbw))
        ab0, ab1 = form._ab
        kl = form._hbw
        buf = np.empty_like(ab0, order="F")
        rhs = np.ascontiguousarray(b[:, 0]) if real else np.asfortranarray(b)
        for i, wi in enumerate(omega):
            np.multiply(ab1, wi, out=buf)
            buf += ab0
            _, _, x, info = dgbsv(kl, kl, buf, rhs, overwrite_ab=1)
            if info != 0:
                raise SingularCircuitError(
                    f"the circuit is singular at {wi / (2 * math.pi):.6g} Hz (exactly a resonance)")
            out[i] = x[qpos] if real else x[qpos, 0] + 1j * x[qpos, 1]
        return out
    from scipy.sparse.linalg import splu

    for i, wi in enumerate(omega):
        try:
            x = splu(form._H(wi)).solve(b)
        except RuntimeError:
            raise SingularCircuitError(
                f"the circuit is singular at {wi / (2 * math.pi):.6g} Hz (exactly a resonance)") from None
        out[i] = x[qpos, 0] if real else x[qpos, 0] + 1j * x[qpos, 1]
    return out


def _dense_solve(H0: np.ndarray, H1: np.ndarray, omega: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x = (H0 + ω·H1)⁻¹·b at each ω: (F, N_H, 2). A batched dense LU of the equilibrated
    matrices (powers-of-two row and column scaling), each point refined while its
    componentwise backward error is above 4ε and halves (LAPACK ?gerfs's rule), as the
    general path does: at low ω the inductor rows (≈ 1/L) and mass rows (≈ ω·C) of an
    unscaled H differ by many orders and a plain LU lost ~1e-7 (issue 17, 40-node decks)."""
    from ..sparse_sweep import REFINE_BERR, REFINE_STEPS, equilibration_factors

    F = omega.size
    A = H0[None] + omega[:, None, None] * H1[None]
    absA = np.abs(H0)[None] + np.abs(omega)[:, None, None] * np.abs(H1)[None]
    r, c = equilibration_factors(absA)
    As = r[:, :, None] * A * c[:, None, :]
    bb = np.broadcast_to(b, (F,) + b.shape)

    def solve(rhs: np.ndarray) -> np.ndarray:
        return c[:, :, None] * np.linalg.solve(As, r[:, :, None] * rhs)

    def berr(x: np.ndarray) -> np.ndarray:
        res = np.abs(bb - A @ x)
        den = absA @ np.abs(x) + np.abs(bb)
        with np.errstate(divide="ignore", invalid="ignore"):
            q = np.where(den > 0, res / den, np.where(res > 0, np.inf, 0.0))
        return q.max(axis=(1, 2))

    try:
        x = solve(bb)
    except np.linalg.LinAlgError:
        raise SingularCircuitError("the circuit is singular at a sweep frequency "
                                   "(exactly a resonance)") from None
    be = berr(x)
    for _ in range(REFINE_STEPS):
        if not np.any(be > REFINE_BERR):
            break
        xn = x + solve(bb - A @ x)
        bn = berr(xn)
        better = (bn <= 0.5 * be) & (be > REFINE_BERR)
        if not better.any():
            break
        x[better], be[better] = xn[better], bn[better]
    return x


def sweep_modal(form: "ReciprocalForm", omega: np.ndarray, Tp: sp.csr_matrix) -> np.ndarray:
    """v(ω) = jω·[Σ_i T_P·q_i·(q_iᵀ·Tᵀi)/(λ_i − ω²) + T_P·x_static].  (F, P) complex.

    All modes (rigid ones at λ = 0 included) with M-orthonormal q_i make this exact;
    x_static = K_ww⁻¹·f_w is the frequency-independent response of massless DOFs.
    """
    if form._modal_cache is None:
        lam, Q = dense_modes(form)
        xs = np.zeros(form.n, dtype=complex)
        w = form.massless
        if w.any():
            from scipy.linalg import solve

            Kww = form.K.toarray()[np.ix_(w, w)]
            xs[w] = solve(Kww, form.load[w], assume_a="pos")
        form._modal_cache = (lam, Q, Q.T @ form.load, xs)
    lam, Q, part, xs = form._modal_cache
    S = np.asarray((Tp @ Q))  # (P, k) real
    st = Tp @ xs  # (P,)
    with np.errstate(divide="ignore", invalid="ignore"):
        R = 1.0 / (lam[None, :] - (omega ** 2)[:, None])  # (F, k)
    return (1j * omega)[:, None] * ((R * part[None, :]) @ S.T + st[None, :])


def modal_verified(form: "ReciprocalForm", omega: np.ndarray, v: np.ndarray, Tp: sp.csr_matrix,
                   rtol: float) -> bool:
    """Whether a modal sweep ``v`` (F, P) at ``omega`` (F,) rad/s agrees with direct solves
    of H(ω) at (up to) three of its points — in each third of the list, the one farthest
    (relatively) from every mode — to ``rtol`` of the largest probe voltage there (the
    modal split's check). A wrong modal sum cannot be returned unnoticed."""
    lam = form._modal_cache[0] if form._modal_cache is not None else np.zeros(0)
    s = omega * omega
    if lam.size:
        gap = np.min(np.abs(s[:, None] - lam[None, :]) / np.maximum(lam[None, :], s[:, None]), axis=1)
    else:
        gap = np.ones(s.size)
    picks = [int(part[np.argmax(gap[part])]) for part in np.array_split(np.arange(s.size), 3) if part.size]
    try:
        direct = sweep_direct(form, omega[picks], Tp)
    except SingularCircuitError:
        return False
    scale = np.max(np.abs(direct), axis=1)
    err = np.max(np.abs(v[picks] - direct), axis=1)
    return bool(np.all(err <= rtol * np.maximum(scale, np.finfo(float).tiny)))
