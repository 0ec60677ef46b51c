"""The lumped beam of :mod:`analyzer.mechanics.lumped` in band form: assembly, counts, solves.

Same model, same degrees of freedom (y_n, the segment rotations θ_k when the beam
has shear — massless without rotary inertia, they are *kept*, not condensed —,
the sprung masses' z_i) and the same factored stiffness K = GᵀG (G: bending,
shear and spring strains, each row scaled by √stiffness), but ordered along the
beam so that every matrix is banded: per station y_n, the sprung masses attached
there, then θ_n; each strain row right after the first unknown it involves. A
sprung mass's z sits next to its station, so it widens the band by one. DOFs are
scaled to unit mass (massless ones like their neighbours), a congruence.

- **Counts** (:func:`count_below`). With a = b = ω the symmetric first-order matrix
  H(a, b) = [[a·I, G], [Gᵀ, b·M]] has the Schur complement −(K − ab·M)/a, so by
  Sylvester's law the number of natural frequencies below ω (rigid-body modes
  included) is n_dof − #neg H(ω, ω), #neg from an LDLᵀ without pivoting (SuperLU
  in natural order, diagonal pivots only). H is conditioned like N², where K − ω²M
  is like N⁴ (a fourth difference) — the form the circuit core's reciprocal path
  uses for the same reason. :func:`inertia` adds whether the count can have been
  changed by rounding (an eigenvalue within the count's resolution of ω).
- **Solves** (:class:`ShiftSolve`): x = (K − σM)⁻¹·r by a banded LU with partial
  pivoting (LAPACK ?gbtrf/?gbtrs) of H(a, b), ab = σ; the point receptance
  ((K − ω²M)⁻¹)_pp of a station (:func:`point_receptance`) is one such solve.

Memory and time are linear in N (H's half-bandwidth is 5 with shear and a sprung
mass). The eigenpairs are in :mod:`analyzer.mechanics.banded`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import AnalyzerError, ModelError
from .model import Beam, SprungMass

#: relative resolution of a count at ω (× ω_max/ω): rounding in the LDLᵀ of H(ω, ω)
#: moves an eigenvalue by ~ε·ω_max, so one closer than this to ω may be counted on
#: the wrong side (the accuracy model of the lumped eigenvalues, docs/theory.md §2.3)
COUNT_RESOLUTION = 100.0 * np.finfo(float).eps


@dataclass(frozen=True, eq=False)
class BandedSystem:
    """The lumped model in band order.

    Attributes (DOF order = band order of the unknowns):
        G: strain factor [n_strain, n_dof] (CSR), K = GᵀG; ton/ft per unit DOF squared
            after the scaling ``d`` (q = d·q̂, every matrix here is in q̂).
        M: mass matrix [n_dof, n_dof] (CSR), in q̂ (1 on massive diagonal DOFs).
        d: scaling of each DOF [n_dof] (q = d·q̂).
        y: DOF index of y_0..y_N [N+1]; theta: of θ_k [N] or empty; z: of each sprung mass [S].
        rigid: the two rigid-body modes in q̂, M-orthonormal [n_dof, 2].
        h_rows, h_cols: sparsity of H in band order (strains and DOFs interleaved);
        h_off, h_a, h_b: H(a, b) data = h_off + a·h_a + b·h_b on that pattern.
        dof_pos: position of each DOF in H order [n_dof]; bw: half-bandwidth of H.
        dx: station spacing, ft; sprung_station: station of each sprung mass [S].
    """

    G: sp.csr_matrix
    M: sp.csr_matrix
    d: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    z: np.ndarray
    rigid: np.ndarray
    h_rows: np.ndarray
    h_cols: np.ndarray
    h_off: np.ndarray
    h_a: np.ndarray
    h_b: np.ndarray
    dof_pos: np.ndarray
    bw: int
    dx: float
    sprung_station: np.ndarray

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def n_h(self) -> int:
        return self.G.shape[0] + self.M.shape[0]

    @property
    def n_massive(self) -> int:
        """DOFs with mass: the number of finite natural frequencies (rigid included)."""
        return int(np.count_nonzero(self.M.diagonal() > 0))

    def H(self, a: float, b: float) -> sp.csc_matrix:
        """H(a, b) = [[a·I, G], [Gᵀ, b·M]] in band order (CSC)."""
        data = self.h_off + a * self.h_a + b * self.h_b
        n = self.n_h
        return sp.csc_matrix((data, (self.h_rows, self.h_cols)), shape=(n, n))

    def Kx(self, X: np.ndarray) -> np.ndarray:
        return self.G.T @ (self.G @ X)

    def Mx(self, X: np.ndarray) -> np.ndarray:
        return self.M @ X


def assemble_banded(beam: Beam, sprung: tuple[SprungMass, ...] | list[SprungMass] = ()) -> BandedSystem:
    """The lumped K = GᵀG and M of ``beam`` + ``sprung`` in band order (O(N))."""
    n = beam.sections
    dx = beam.dx
    shear = beam.has_shear
    sprung = tuple(sprung)
    for i, s in enumerate(sprung):
        if not 0 <= s.station <= n:
            raise ModelError(f"sprung_mass[{i}].station: {s.station} is out of range 0..{n}")
    ns = len(sprung)
    st = np.array([s.station for s in sprung], dtype=int)
    # ---- DOF order: y_n, its sprung masses, θ_n -------------------------------------
    key_y = np.arange(n + 1, dtype=float)
    key_z = st + 0.25 + 1e-6 * np.arange(ns)
    key_t = np.arange(n, dtype=float) + 0.5 if shear else np.zeros(0)
    keys = np.concatenate([key_y, key_z, key_t])
    order = np.argsort(keys, kind="stable")
    pos = np.empty_like(order)
    pos[order] = np.arange(order.size)
    y = pos[:n + 1]
    z = pos[n + 1:n + 1 + ns]
    th = pos[n + 1 + ns:]
    ndof = order.size
    # ---- strains: rows (strain index, dof, coefficient) ----------------------------------
    r_list, c_list, v_list = [], [], []
    nrow = 0
    interior = np.arange(1, n)
    wb = 1.0 / np.sqrt(beam.bending_flexibility)  # bending rows, stations 1..N-1
    rows_b = nrow + np.arange(n - 1)
    nrow += n - 1
    if shear:
        r_list += [rows_b, rows_b]
        c_list += [th[interior], th[interior - 1]]
        v_list += [wb, -wb]
        k = np.arange(n)
        ws = 1.0 / np.sqrt(beam.shear_flexibility)
        rows_s = nrow + k
        nrow += n
        r_list += [rows_s, rows_s, rows_s]
        c_list += [y[k + 1], y[k], th[k]]
        v_list += [ws, -ws, -dx * ws]
    else:
        r_list += [rows_b, rows_b, rows_b]
        c_list += [y[interior + 1], y[interior], y[interior - 1]]
        v_list += [wb / dx, -2.0 * wb / dx, wb / dx]
    if ns:
        wk = np.sqrt([s.K for s in sprung])
        rows_k = nrow + np.arange(ns)
        nrow += ns
        r_list += [rows_k, rows_k]
        c_list += [z, y[st]]
        v_list += [wk, -wk]
    gr, gc, gv = (np.concatenate(a) for a in (r_list, c_list, v_list))
    # ---- masses --------------------------------------------------------------------------
    mr, mc, mv = [y], [y], [np.asarray(beam.masses, dtype=float)]
    if ns:
        mr.append(z)
        mc.append(z)
        mv.append(np.array([s.mass for s in sprung]))
    if beam.rotary_inertia is not None:
        J = np.asarray(beam.rotary_inertia, dtype=float)
        if shear:
            mr.append(th)
            mc.append(th)
            mv.append(J)
        else:  # θ_k = (y_{k+1} − y_k)/Δx: J_k·θ_k² adds Dᵀ·diag(J)·D
            a, b = y[1:], y[:-1]
            c = J / dx**2
            mr += [a, b, a, b]
            mc += [a, b, b, a]
            mv += [c, c, -c, -c]
    mr, mc, mv = (np.concatenate(a) for a in (mr, mc, mv))
    keep = mv != 0.0
    mr, mc, mv = mr[keep], mc[keep], mv[keep]
    Mraw = sp.csr_matrix((mv, (mr, mc)), shape=(ndof, ndof))
    Graw = sp.csr_matrix((gv, (gr, gc)), shape=(nrow, ndof))
    # ---- scaling: unit mass on massive DOFs, massless ones like their neighbours --------
    mdiag = Mraw.diagonal()
    colnorm = np.sqrt(np.asarray(Graw.multiply(Graw).sum(axis=0)).ravel())
    d = np.ones(ndof)
    massive = mdiag > 0
    d[massive] = 1.0 / np.sqrt(mdiag[massive])
    if (~massive).any():
        ref = float(np.median(colnorm[massive] * d[massive]))
        if not np.all(colnorm[~massive] > 0):
            raise ModelError("beam: a massless rotation is restrained by nothing")
        d[~massive] = ref / colnorm[~massive]
    Dg = sp.diags(d)
    G = (Graw @ Dg).tocsr()
    M = (Dg @ Mraw @ Dg).tocsr()
    # ---- rigid-body modes: y = 1 (z = 1), y = x (θ = 1, z = x_station) -------------------
    x = beam.x
    R = np.zeros((ndof, 2))
    R[y, 0] = 1.0
    R[y, 1] = x - x.mean()
    if ns:
        R[z, 0] = 1.0
        R[z, 1] = x[st] - x.mean()
    if shear:
        R[th, 1] = 1.0
    R = R / d[:, None]  # into q̂
    MR = M @ R
    Lc = np.linalg.cholesky(R.T @ MR)
    R = np.linalg.solve(Lc, R.T).T  # M-orthonormal
    # ---- H order: each strain right after the first DOF it involves -----------------------
    first = np.full(nrow, ndof, dtype=int)
    np.minimum.at(first, gr, gc)
    hkey = np.concatenate([np.arange(ndof) * 2.0, first * 2.0 + 1.0 + 1e-7 * np.arange(nrow) / max(nrow, 1)])
    horder = np.argsort(hkey, kind="stable")  # H index -> (dof j | strain ndof + r)
    hpos = np.empty_like(horder)
    hpos[horder] = np.arange(horder.size)
    dof_pos, strain_pos = hpos[:ndof], hpos[ndof:]
    Gc = G.tocoo()
    Mc = M.tocoo()
    nnz_s = nrow
    rows = np.concatenate([strain_pos, strain_pos[Gc.row], dof_pos[Gc.col], dof_pos[Mc.row]])
    cols = np.concatenate([strain_pos, dof_pos[Gc.col], strain_pos[Gc.row], dof_pos[Mc.col]])
    off = np.concatenate([np.zeros(nnz_s), Gc.data, Gc.data, np.zeros(Mc.nnz)])
    ha = np.concatenate([np.ones(nnz_s), np.zeros(2 * Gc.nnz + Mc.nnz)])
    hb = np.concatenate([np.zeros(nnz_s + 2 * Gc.nnz), Mc.data])
    bw = int(np.max(np.abs(rows - cols))) if rows.size else 0
    return BandedSystem(G=G, M=M, d=d, y=y, theta=th, z=z, rigid=R, h_rows=rows, h_cols=cols,
                        h_off=off, h_a=ha, h_b=hb, dof_pos=dof_pos, bw=bw, dx=float(dx),
                        sprung_station=st)


# ---------------------------------------------------------------------------
# counts
# ---------------------------------------------------------------------------
def _neg_pivots(A: sp.csc_matrix) -> int | None:
    """#negative eigenvalues of symmetric ``A`` by an LDLᵀ without pivoting (SuperLU,
    natural order, diagonal pivots); ``None`` if it pivoted or met a zero pivot."""
    from scipy.sparse.linalg import splu

    try:
        lu = splu(A, permc_spec="NATURAL", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
    except RuntimeError:
        return None
    ident = np.arange(A.shape[0])
    if not (np.array_equal(lu.perm_r, ident) and np.array_equal(lu.perm_c, ident)):
        return None
    dg = lu.U.diagonal()
    if np.any(dg == 0) or not np.all(np.isfinite(dg)):
        return None
    return int(np.count_nonzero(dg < 0))


def count_below(system: BandedSystem, omega: float) -> int:
    """Natural frequencies below ``omega`` (rad/s), the two rigid-body modes included."""
    w = float(omega)
    if not w > 0:
        return 0
    if math.isinf(w):
        return system.n_massive
    for k in range(6):  # nudge off an exact eigenvalue / a zero pivot
        wk = w * (1.0 + 1e-13 * k * (k + 1))
        neg = _neg_pivots(system.H(wk, wk))
        if neg is not None:
            return system.n_dof - neg
    raise AnalyzerError(f"lumped band solver: the inertia count failed at {w:.6g} rad/s")


# ---------------------------------------------------------------------------
# shift-invert Lanczos on band LU solves of H
# ---------------------------------------------------------------------------
class ShiftSolve:
    """x = (K − σM)⁻¹·r through the band LU of H(a, b), ab = σ."""

    def __init__(self, system: BandedSystem, sigma: float):
        from scipy.linalg.lapack import dgbtrf

        self.system = system
        a = math.sqrt(abs(sigma))
        b = a if sigma >= 0 else -a
        self.a = a
        bw = system.bw
        n = system.n_h
        ab = np.zeros((3 * bw + 1, n), order="F")
        data = system.h_off + a * system.h_a + b * system.h_b
        ab[2 * bw + system.h_rows - system.h_cols, system.h_cols] = data  # no duplicates
        lu, piv, info = dgbtrf(ab, bw, bw, overwrite_ab=1)
        if info != 0:  # exactly singular at the shift (an eigenvalue on it)
            raise ZeroDivisionError
        self.lu, self.piv = lu, piv
        self.pos = system.dof_pos

    def __call__(self, r: np.ndarray) -> np.ndarray:
        from scipy.linalg.lapack import dgbtrs

        r2 = r.reshape(r.shape[0], -1)
        rhs = np.zeros((self.system.n_h, r2.shape[1]), order="F")
        rhs[self.pos] = -r2 / self.a  # H·[u; x] = [0; c] gives x = −a·(K − σM)⁻¹·c
        bw = self.system.bw
        x, info = dgbtrs(self.lu, bw, bw, rhs, self.piv, overwrite_b=1)
        if info != 0:  # pragma: no cover - argument errors only
            raise AnalyzerError(f"lumped band solver: band solve failed (info {info})")
        return x[self.pos].reshape(r.shape)


def spectrum_top(system: BandedSystem) -> float:
    """A λ = ω² above every finite eigenvalue (rad²/s², doubling with counts)."""
    G = system.G
    colsq = G.multiply(G).sum(axis=0).A1
    lam = float(np.max(colsq)) * 4.0
    for _ in range(200):
        if count_below(system, math.sqrt(lam)) >= system.n_massive:
            return lam
        lam *= 4.0
    raise AnalyzerError("lumped band solver: could not bound the spectrum")  # pragma: no cover


def count_resolution(omega: float, omega_max: float) -> float:
    """Relative distance from ω (rad/s) within which an eigenvalue may be miscounted."""
    return max(1e-13, COUNT_RESOLUTION * omega_max / omega)


def inertia(system: BandedSystem, omega: float, omega_max: float | None = None) -> tuple[int, bool]:
    """``(count, certain)``: :func:`count_below` at ``omega`` (rad/s) and whether it is sure.

    ``certain`` is False when an eigenvalue may lie within the count's resolution
    ρ = :func:`count_resolution` of ω, seen as the counts at ω(1 − ρ), ω and ω(1 + ρ)
    not all agreeing: an eigenvalue closer than ρ/2 to ω lies between ω(1 − ρ) and
    ω(1 + ρ), both of which are farther than ρ/2 from it and so counted right.
    ``omega_max``: an upper bound of the highest natural frequency (default: from
    :func:`spectrum_top`, computed once). Three O(n) factorisations.
    """
    w = float(omega)
    if omega_max is None:
        omega_max = _top_omega(system)
    rho = count_resolution(w, omega_max)
    c = count_below(system, w)
    certain = count_below(system, w * (1.0 - rho)) == c == count_below(system, w * (1.0 + rho))
    return c, certain


def _top_omega(system: BandedSystem) -> float:
    cached = getattr(system, "_top_omega_cache", None)
    if cached is None:
        cached = math.sqrt(spectrum_top(system))
        object.__setattr__(system, "_top_omega_cache", cached)  # a cache on a frozen dataclass
    return cached


def point_receptance(system: BandedSystem, station: int, omega: float | np.ndarray) -> np.ndarray:
    """y/F (ft/ton) at ``station`` for a force there: ((K − ω²M)⁻¹)_pp at ω (rad/s) [F].

    One banded LU of H(ω, ω) per frequency; dampers are not part of the band form.
    Exactly on a natural frequency (a singular factorisation) the value is ±inf.
    """
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    p = int(system.y[station])
    out = np.empty(w.size)
    e = np.zeros(system.n_dof)
    e[p] = 1.0
    for i, wi in enumerate(w):
        try:
            x = ShiftSolve(system, wi * wi)(e)
        except ZeroDivisionError:
            out[i] = math.inf
            continue
        out[i] = system.d[p] ** 2 * x[p]  # q = d·q̂: (K − ω²M)⁻¹ = D(K̂ − ω²M̂)⁻¹D
    return out


def sprung_energy_fractions(system: BandedSystem, Q: np.ndarray) -> np.ndarray:
    """The sprung masses' share of each mode's kinetic energy [k] (0..1); ``Q`` [n_dof, k] in q̂.

    Σ_z M_zz·q̂_z² / q̂ᵀMq̂ (rotary inertia included in the total, as in
    :func:`analyzer.mechanics.lumped.sprung_energy_fractions`).
    """
    MQ = system.M @ Q
    total = np.einsum("ij,ij->j", Q, MQ)
    if system.z.size == 0:
        return np.zeros(Q.shape[1])
    part = np.einsum("ij,ij->j", Q[system.z], MQ[system.z])
    return np.where(total > 0, part / np.where(total > 0, total, 1.0), 0.0)
