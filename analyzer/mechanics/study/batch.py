"""The lumped method for many configurations of one beam at once, each list certified by inertia.

Configurations of one beam differ only in their sprung masses, so the beam is solved once:
its modes Φ (mass-normalised over the massive DOFs, the two rigid-body modes included) and
frequencies Ω from the factored form of :mod:`analyzer.mechanics.lumped` (the SVD of
A_eff·L⁻ᵀ). In the coordinates q = Φ·a (beam) and ζ_i = √m_i·z_i (sprung masses) the mass
matrix is I and the stiffness of a configuration is

    H = diag(Ω², 0) + Σ_i K_i·v_i·v_iᵀ,   v_i = [−Φ(P_i); e_i/√m_i]

(the spring energy ½K_i(z_i − y_{P_i})², Φ(P_i) the row of Φ at sprung mass i's station):
exactly the lumped K − ω²M of :func:`~analyzer.mechanics.lumped.assemble`, with no modal
truncation. The H of every configuration are stacked and solved by one batched ``eigh``
[C, n, n], n = (massive beam DOFs) + S; the two smallest eigenvalues are the rigid-body
modes. Mode shapes: y = Φ_y·a at the stations, z = ζ/√m; the sprung masses' share of the
kinetic energy is |ζ|² (a unit vector in mass-normalised coordinates).

**Certificate** (independent of the ``eigh``): the number of natural frequencies below ω
(rigid-body modes included) is the number of negative eigenvalues of K − ω²M (Sylvester).
Eliminating the sprung masses (Haynsworth's inertia additivity, twice) gives

    n₋(K − ω²M) = n₋(K_b − ω²M_b) + n₋(diag(S_i(ω)) − R(ω)),

where K_b − ω²M_b is the bare beam (its count from :func:`~analyzer.mechanics.lumped.inertia`,
a banded LDLᵀ-equivalent of the physical matrices, once per beam), R(ω) [S, S] the bare beam's
receptance (K_b − ω²M_b)⁻¹ between the sprung masses' stations (one dense solve per beam),
and S_i(ω) = 1/(m_i ω²) − 1/K_i each sprung mass's own receptance (docs/theory.md §1, the
picture of Equation 3). So each configuration's count costs an S × S eigenvalue problem. When
a sign is within round-off (a natural frequency or an f0 at the count's ω) the configuration
is counted again on its own assembled K − ω²M (:func:`~analyzer.mechanics.lumped.inertia`),
and a count that is still uncertain is an error: the listed modes' edge is ambiguous there.

Configurations with dampers or a hull loss factor are batched the same way
(:func:`solve_damped`: the method of :func:`analyzer.mechanics.damped.complex_modes` on stacked
modal-coordinate matrices; the dampers' C = Σ c_i·v_i·v_iᵀ, the hull's K·(1 + jη) =
diag((1 + jη)Ω², 0) with the springs real), complete when every configuration's quadratic
eigenproblem has its 2E roots accounted for.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..lumped import assemble, inertia, mass_whitened
from ..model import Beam, SprungMass
from ..modes import ADDED_FRACTION, NODE_THRESHOLD
from ..paths import SprungArrays

TWO_PI = 2.0 * math.pi
#: a count's sign closer to zero than this (relative) is re-counted on the assembled matrix
COUNT_RTOL = 1e-10
#: eigenvalues of H below this × the largest are the rigid-body modes
RIGID_RTOL = 1e-12


def cpm_to_omega(cpm: float) -> float:
    return cpm * TWO_PI / 60.0


@dataclass(frozen=True, eq=False)
class BeamBasis:
    """A bare beam's modes in the form the batch needs.

    ``omega2`` [n_m]: Ω² (the two rigid-body modes last, exactly 0); ``phi_y`` [N+1, n_m]:
    the mass-normalised modes at the stations; ``beam``; ``system``: its assembled
    :class:`~analyzer.mechanics.lumped.LumpedSystem`.
    """

    beam: Beam
    omega2: np.ndarray
    phi_y: np.ndarray
    system: object

    @classmethod
    def of(cls, beam: Beam) -> "BeamBasis":
        system = assemble(beam, ())
        B, L, keep = mass_whitened(system)
        _, s, Vt = sla.svd(B, full_matrices=True, lapack_driver="gesvd")
        n_m = keep.size
        omega2 = np.zeros(n_m)
        n_el = min(s.size, n_m - 2)
        omega2[:n_el] = s[:n_el] ** 2  # rows past n_el of Vt: the null space (rigid-body modes)
        phi = sla.solve_triangular(L, Vt.T, lower=True, trans="T")  # L⁻ᵀ·Ψ: M-orthonormal
        ypos = np.searchsorted(keep, system.y)
        return cls(beam=beam, omega2=omega2, phi_y=phi[ypos], system=system)

    def receptance(self, omega: float, stations: np.ndarray) -> tuple[np.ndarray, int, bool]:
        """``(R, n_neg, certain)`` at ω (rad/s): R = (K_b − ω²M_b)⁻¹ between ``stations``
        [k, k] from a dense solve of the bare beam's physical matrices, and the bare beam's
        inertia count."""
        count, certain = inertia(self.system, omega)
        sys_ = self.system
        H = sys_.K - omega * omega * sys_.M
        rhs = np.zeros((H.shape[0], stations.size))
        rhs[sys_.y[stations], np.arange(stations.size)] = 1.0
        try:
            X = sla.solve(H, rhs, assume_a="sym")
        except (np.linalg.LinAlgError, sla.LinAlgError):
            return np.zeros((stations.size, stations.size)), count, False
        return X[sys_.y[stations]], count, certain


@dataclass
class Rows:
    """Long-form result columns of some configurations (one entry per mode).

    ``config`` [R] (index into the batch), ``mode`` [R] (1-based), ``cpm`` [R], ``nodes`` [R]
    (−1: the hull at rest), ``added`` [R], ``fraction`` [R], ``zeta`` [R] (0 when undamped);
    ``certified`` [C]: each configuration's certified mode count; ``overdamped`` [C].
    """

    config: np.ndarray
    mode: np.ndarray
    cpm: np.ndarray
    nodes: np.ndarray
    added: np.ndarray
    fraction: np.ndarray
    zeta: np.ndarray
    certified: np.ndarray
    overdamped: np.ndarray


def count_nodes_many(y: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """:func:`analyzer.mechanics.modes.count_nodes` of many shapes: ``y`` [..., N+1],
    ``scale`` [...] (each mode's amplitude over every DOF). −1 where every station is at
    or below the threshold (the hull at rest)."""
    mask = np.abs(y) > NODE_THRESHOLD * scale[..., None]
    sign = np.where(mask, np.sign(y), 0.0)
    idx = np.where(mask, np.arange(y.shape[-1]), 0)
    np.maximum.accumulate(idx, axis=-1, out=idx)
    filled = np.take_along_axis(sign, idx, axis=-1)  # each station's last nonzero sign so far
    changes = np.count_nonzero((filled[..., 1:] != filled[..., :-1]) & (filled[..., :-1] != 0), axis=-1)
    return np.where(mask.any(axis=-1), changes, -1)


def solve_undamped(basis: BeamBasis, sp: SprungArrays, omega_max: float | None) -> Rows:
    """Modes with ω ≤ ``omega_max`` (rad/s; ``None``: all) of C undamped configurations
    (``sp`` [C, S]), certified (see the module docstring)."""
    C, S = sp.mass.shape
    n_m = basis.omega2.size
    n = n_m + S
    P = basis.phi_y[sp.station]  # [C, S, n_m]
    H = np.zeros((C, n, n))
    H[:, np.arange(n_m), np.arange(n_m)] = basis.omega2
    if S:
        KP = sp.K[:, :, None] * P
        H[:, :n_m, :n_m] += np.einsum("csj,csk->cjk", KP, P)
        coupling = -KP / np.sqrt(sp.mass)[:, :, None]  # [C, S, n_m]
        H[:, n_m:, :n_m] = coupling
        H[:, :n_m, n_m:] = coupling.transpose(0, 2, 1)
        H[:, np.arange(n_m, n), np.arange(n_m, n)] = sp.K / sp.mass
    one = S == 1
    if one:  # eigenvalues only; the vectors in closed form below (a third of eigh's time)
        w = np.linalg.eigvalsh(H)
        V = None
    else:
        w, V = np.linalg.eigh(H)
    top = _check_two_rigid(w)
    w = w[:, 2:]
    omega = np.sqrt(w)
    keep = np.ones(omega.shape, dtype=bool) if omega_max is None else omega <= omega_max
    listed = keep.sum(axis=1)
    omega_c = omega_max if omega_max is not None else math.sqrt(2.0) * float(omega.max(initial=1.0))
    certified = _certify(basis, sp, omega_c, listed)
    ci, mi = np.nonzero(keep)
    Vs = _secular_vectors(basis, sp, H, w, top, ci, mi) if one else V[ci, :, mi + 2]  # [R, n]
    y = Vs[:, :n_m] @ basis.phi_y.T  # [R, N+1]
    zeta_sc = Vs[:, n_m:]
    z = zeta_sc / np.sqrt(sp.mass[ci])
    amp = np.maximum(np.abs(y).max(axis=1), np.abs(z).max(axis=1, initial=0.0))
    nodes = count_nodes_many(y, amp)
    frac = np.sum(zeta_sc ** 2, axis=1) / np.sum(Vs ** 2, axis=1)
    return Rows(config=ci.astype(np.int64), mode=(mi + 1).astype(np.int64), cpm=omega[ci, mi] * 60.0 / TWO_PI,
                nodes=nodes.astype(np.int64), added=frac > ADDED_FRACTION, fraction=frac,
                zeta=np.zeros(ci.size), certified=certified, overdamped=np.zeros(C, dtype=np.int64))


#: a closed-form vector is used only when every |d_j − λ| exceeds this × ‖H‖ (then each of its
#: components carries a relative error below ~ε/VECTOR_GAP ≈ 2e-9)
VECTOR_GAP = 1e-7


def _secular_vectors(basis: BeamBasis, sp: SprungArrays, H: np.ndarray, w: np.ndarray, top: np.ndarray,
                     ci: np.ndarray, mi: np.ndarray) -> np.ndarray:
    """Unit eigenvectors [R, n] of one-sprung-mass configurations for the eigenvalues
    ``w[ci, mi]``: H = D + K·v·vᵀ (D = diag(Ω², 0)), so (D − λI)·x = −K·v·(vᵀx) and x ∝ (D − λI)⁻¹·v.
    Where λ comes within :data:`VECTOR_GAP`·‖H‖ of a d_j (a beam mode the sprung mass barely
    touches, e.g. at its node, where the formula is 0/0) that configuration is solved by
    ``eigh`` instead."""
    lam = w[ci, mi]
    d = np.concatenate([basis.omega2, [0.0]])
    v = np.concatenate([-basis.phi_y[sp.station[:, 0]], 1.0 / np.sqrt(sp.mass)], axis=1)  # [C, n]
    gap = d[None, :] - lam[:, None]
    near = np.any(np.abs(gap) <= VECTOR_GAP * top[ci][:, None], axis=1)
    gap[near] = 1.0
    x = v[ci] / gap
    x /= np.linalg.norm(x, axis=1)[:, None]
    if near.any():
        redo = np.unique(ci[near])
        _, V = np.linalg.eigh(H[redo])
        pos = np.searchsorted(redo, ci[near])
        x[near] = V[pos, :, mi[near] + 2]
    return x


class _ConfigError(Exception):
    """A problem of configuration ``index`` of a batch (the caller names its values)."""

    def __init__(self, index: int, message: str):
        super().__init__(message)
        self.index = index
        self.message = message


def _check_two_rigid(w: np.ndarray) -> np.ndarray:
    """Eigenvalues ``w`` [C, n] (ascending per configuration) hold exactly two rigid-body
    zeros, below RIGID_RTOL of the largest, and nothing else there: else the first
    configuration that fails raises. Returns the largest eigenvalue of each [C]."""
    top = w[:, -1]
    bad = (np.abs(w[:, :2]) > RIGID_RTOL * top[:, None]).any(axis=1) | (w[:, 2] <= RIGID_RTOL * top)
    if np.any(bad):
        raise _ConfigError(int(np.flatnonzero(bad)[0]), "the batch solve did not find exactly two rigid-body "
                                                        "modes (a mechanism, or a badly conditioned model)")
    return top


def _certify(basis: BeamBasis, sp: SprungArrays, omega: float, listed: np.ndarray) -> np.ndarray:
    """Each configuration's count of elastic frequencies below ``omega`` [C], checked against
    ``listed`` (a difference raises: the list would be incomplete)."""
    C, S = sp.mass.shape
    stations = np.unique(sp.station) if S else np.zeros(0, dtype=np.int64)
    R_all, n_beam, certain_beam = basis.receptance(omega, stations)
    count = np.full(C, n_beam, dtype=np.int64)
    # ω at a bare-beam frequency: R is singular there, every configuration is counted on its own
    uncertain = np.full(C, not certain_beam)
    if S and certain_beam:
        pos = np.searchsorted(stations, sp.station)  # [C, S]
        R = R_all[pos[:, :, None], pos[:, None, :]]  # [C, S, S]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            Si = 1.0 / (sp.mass * omega * omega) - 1.0 / sp.K
        X = -R
        X[:, np.arange(S), np.arange(S)] += Si
        lam = np.linalg.eigvalsh(X) if S > 1 else X[:, :, 0]
        scale = np.abs(Si).max(axis=1) + np.abs(R).max(axis=(1, 2))
        count += np.count_nonzero(lam < 0, axis=1)
        uncertain |= ~np.isfinite(lam).all(axis=1) | (np.abs(lam).min(axis=1) <= COUNT_RTOL * scale)
    for k in np.flatnonzero(uncertain):  # count this one on its own assembled K − ω²M
        sprung = [SprungMass(int(sp.station[k, i]), float(sp.mass[k, i]), float(sp.K[k, i])) for i in range(S)]
        c, certain = inertia(assemble(basis.beam, sprung), omega)
        if not certain:
            raise _ConfigError(int(k), f"a natural frequency is within round-off of {omega * 60 / TWO_PI:.10g} "
                                       "cpm: the count there is ambiguous; move --max-cpm")
        count[k] = c
    elastic = count - 2
    bad = np.flatnonzero(elastic != listed)
    if bad.size:
        k = int(bad[0])
        raise _ConfigError(k, f"the inertia count gives {elastic[k]} natural frequencies below "
                              f"{omega * 60 / TWO_PI:.10g} cpm, the solver listed {listed[k]}: the list would be "
                              "incomplete (please report this model)")
    return elastic


def _stiffness(basis: BeamBasis, sp: SprungArrays, coef: np.ndarray) -> np.ndarray:
    """diag(Ω², 0)·[coef is K] + Σ_i coef_i·v_i·v_iᵀ in modal coordinates [C, n, n]; with
    ``coef`` the dampers c_i (and no Ω²) it is the damping matrix (a damper acts along the
    spring's own v_i: its energy is ½c_i(ż_i − ẏ_P)²)."""
    C, S = sp.mass.shape
    n_m = basis.omega2.size
    n = n_m + S
    P = basis.phi_y[sp.station]  # [C, S, n_m]
    out = np.zeros((C, n, n))
    cP = coef[:, :, None] * P
    out[:, :n_m, :n_m] = np.einsum("csj,csk->cjk", cP, P)
    coupling = -cP / np.sqrt(sp.mass)[:, :, None]
    out[:, n_m:, :n_m] = coupling
    out[:, :n_m, n_m:] = coupling.transpose(0, 2, 1)
    out[:, np.arange(n_m, n), np.arange(n_m, n)] = coef / sp.mass
    return out


def solve_damped(basis: BeamBasis, sp: SprungArrays, omega_max: float | None) -> Rows:
    """The complex modes (ω_d ≤ ``omega_max``) of C configurations with dampers and/or a hull
    loss factor, batched: M = I, H and the dampers' C in the modal coordinates above, then the
    method of :func:`analyzer.mechanics.damped.complex_modes` on the stack — the elastic basis
    of H (``eigh``), C_e = VᵀCV, the hull's hysteretic part jη·G (G = Vᵀ·diag(Ω², 0)·V: the
    springs are not lossy) and the linearisation s·x = [[0, Ω], [−(Ω + jη·G·Ω⁻¹), −C_e]]·x
    (``eig``). Complete when every configuration's 2E roots are accounted for (oscillating
    roots, over-damped real pairs; with η > 0 the non-causal twins, Im s < 0, are not modes)."""
    from ..damped import REAL_RTOL
    from ..modes import UNDAMPED_RTOL

    C, S = sp.mass.shape
    n_m = basis.omega2.size
    H = _stiffness(basis, sp, sp.K)
    H[:, np.arange(n_m), np.arange(n_m)] += basis.omega2
    Cm = _stiffness(basis, sp, sp.damping)
    w, V = np.linalg.eigh(H)
    _check_two_rigid(w)
    V = V[:, :, 2:]  # the elastic basis: the dampers do not move the rigid-body modes (C·r = 0)
    Om = np.sqrt(w[:, 2:])
    E = Om.shape[1]
    Ce = np.einsum("cji,cjk,ckl->cil", V, Cm, V)
    lossy = bool(np.any(sp.loss_factor > 0))
    A = np.zeros((C, 2 * E, 2 * E), dtype=complex if lossy else float)
    idx = np.arange(E)
    A[:, idx, E + idx] = Om
    A[:, E + idx, idx] = -Om
    if lossy:
        # the hull's stiffness is diag(Ω², 0) in these coordinates (Φ are the bare beam's modes),
        # the springs are not lossy: K_e = Ω_e² + jη·G, G = Vᵀ·diag(Ω², 0)·V; in the state
        # [Ω_e·η, s·η] that is the block −(Ω_e + jη·G·Ω_e⁻¹)
        hull = np.concatenate([basis.omega2, np.zeros(S)])
        G = np.einsum("cji,j,cjk->cik", V, hull, V)
        A[:, E:, :E] -= 1j * sp.loss_factor[:, None, None] * G / Om[:, None, :]
    A[:, E:, E:] = -Ce
    lam, X = np.linalg.eig(A)
    real = np.abs(lam.imag) <= REAL_RTOL * np.abs(lam)
    osc = ~real & (lam.imag > 0)
    over = np.count_nonzero(real & (lam.real < 0), axis=1) // 2
    found = osc.sum(axis=1) + over
    if np.any(found != E):
        k = int(np.flatnonzero(found != E)[0])
        raise _ConfigError(k, f"the complex eigenproblem accounts for {found[k]} of its {E} modes")
    key = np.where(osc, lam.imag, np.inf)
    order = np.argsort(key, axis=1, kind="stable")
    s_sorted = np.take_along_axis(lam, order, axis=1)
    keep = np.arange(2 * E)[None, :] < osc.sum(axis=1)[:, None]
    if omega_max is not None:
        keep &= s_sorted.imag <= omega_max
    ci, ji = np.nonzero(keep)
    col = order[ci, ji]
    s = s_sorted[ci, ji]
    eta = X[ci, E:, col] / s[:, None]  # the velocity half s·η, [R, E]
    x = np.einsum("rij,rj->ri", V[ci], eta)  # modal coordinates [R, n]
    frac = np.sum(np.abs(x[:, n_m:]) ** 2, axis=1) / np.sum(np.abs(x) ** 2, axis=1)
    y = x[:, :n_m] @ basis.phi_y.T
    z = x[:, n_m:] / np.sqrt(sp.mass[ci])
    u = np.concatenate([y, z], axis=1)  # rotated so that the largest entry is real (real_mode_vector)
    big = u[np.arange(u.shape[0]), np.argmax(np.abs(u), axis=1)]
    u = (u * (np.abs(big) / np.where(big == 0, 1.0, big))[:, None]).real
    yr, zr = u[:, : y.shape[1]], u[:, y.shape[1]:]
    amp = np.maximum(np.abs(yr).max(axis=1), np.abs(zr).max(axis=1, initial=0.0))
    nodes = count_nodes_many(yr, amp)
    mag = np.abs(s)
    zeta = np.where(-s.real <= UNDAMPED_RTOL * mag, 0.0, -s.real / mag)
    listed = np.bincount(ci, minlength=C)
    return Rows(config=ci.astype(np.int64), mode=(ji + 1).astype(np.int64), cpm=s.imag * 60.0 / TWO_PI,
                nodes=nodes.astype(np.int64), added=frac > ADDED_FRACTION, fraction=frac, zeta=zeta,
                certified=listed.astype(np.int64), overdamped=over.astype(np.int64))
