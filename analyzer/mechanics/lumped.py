"""The lumped (finite-difference) beam of docs/theory.md §2 solved directly as K − ω²M.

Degrees of freedom ``q``:

- y_0..y_N: station displacements (mass m_n);
- θ_0..θ_{N-1}: segment rotations, only when the beam has shear flexibility
  (mass J_k, zero without rotary inertia). Bending-only beams have no θ unknowns:
  θ_k = (y_{k+1} − y_k)/Δx exactly, and rotary inertia then adds Dᵀ·diag(J)·D to M
  (D the slope operator);
- z_1..z_S: sprung-mass displacements (mass m_s).

The stiffness is written in factored form K = AᵀA, A = W^½·C, where C maps q to
the "strains" and W holds their stiffnesses:

- curvature at interior station n: θ_n − θ_{n-1}, stiffness 1/(Δx/EI)_n;
- shear strain of segment k: y_{k+1} − y_k − Δx·θ_k, stiffness 1/(Δx/KAG)_k;
- spring i: z_i − y_{n_i}, stiffness K_i.

This is the energy of the kinematics/equilibrium of §2, so K is symmetric and
positive semi-definite; its null space is exactly the two rigid-body motions
(y = a + b·x, θ = b, z = y at the attachment): zero strain forces θ constant, then
y linear, then z equal to the beam's motion.

Massless DOFs (θ without rotary inertia) are condensed statically by projecting A
onto the orthogonal complement of its massless columns (a QR factorisation), which
is the same as K_eff = K_mm − K_m0·K_00⁻¹·K_0m. Then, with M = L·Lᵀ (Cholesky),
the natural frequencies ω are the singular values of B = A_eff·L⁻ᵀ. B has exactly
(number of massive DOFs − 2) rows, so the two rigid-body modes are left out *by
construction* (they are the two extra right-singular directions). Working with
the singular values of B rather than the eigenvalues of K (= BᵀB after scaling)
gives ω with relative error ~ε·ω_max/ω rather than ε·(ω_max/ω)², which keeps the
1/N² convergence measurable up to N of several hundred.

Dense linear algebra is used throughout: a beam of N = 400 sections with shear is
an 800-column SVD (a fraction of a second). The ``lumped`` method solves undamped
models in band form (:mod:`analyzer.mechanics.banded`, O(N)); this module is its test
oracle, and the solver of damped models, at most :data:`DAMPED_MAX_DOF` massive
degrees of freedom (:func:`check_damped_size`).

Dampers (``SprungMass.damping``, between a sprung mass and its station) and a hull loss
factor η (the hull's strains, not the springs, times 1 + iη) make the model
M·q̈ + C·q̇ + (K_hull·(1 + iη) + K_springs)·q = 0: :func:`lumped_modes` then returns its
complex modes (:func:`analyzer.mechanics.damped.complex_modes`, the same K = AᵀA and M):
damped natural frequency ω_d, ζ and Q, as the analog's circuit reports them.

:func:`sparse_parts` builds the same A, M, C in sparse form (O(N)), which the forced
response (:mod:`analyzer.mechanics.forced`) solves at many frequencies; :func:`assemble`
is its dense copy.

:func:`count_below` is the independent check of any list of these frequencies: the
number of natural frequencies below ω (rigid-body modes included) is the number of
negative eigenvalues of K − ω²M (Sylvester's law of inertia; the massless rotations'
block of K is positive definite and adds none), computed on a banded reordering of
the DOFs.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg as sla

from ..errors import ModelError
from .model import Beam, SprungMass
from .modes import Mode, make_mode, real_mode_vector


@dataclass(frozen=True, eq=False)
class LumpedSystem:
    """The assembled lumped model.

    Attributes:
        A: factor of the stiffness, K = AᵀA [n_strain, n_dof] (√(ton/ft)).
        M: mass matrix [n_dof, n_dof], ton-sec²/ft (ton-ft-sec² on θ rows).
        y: indices of y_0..y_N in q [N+1]; theta: indices of θ_k [N] or empty;
        z: indices of the sprung-mass displacements [S].
        labels: a name per DOF (``y3``, ``theta2``, ``z0``).
        C: damping matrix [n_dof, n_dof], ton-sec/ft (the sprung masses' dampers).
        order: a permutation of the DOFs along the beam (each sprung mass after its
            station) that makes K, M and C banded [n_dof].
    """

    A: np.ndarray
    M: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    z: np.ndarray
    labels: tuple[str, ...]
    C: np.ndarray | None = None
    order: np.ndarray | None = None

    @property
    def damped(self) -> bool:
        """True when a damper is present."""
        return self.C is not None and bool(np.any(self.C))

    @cached_property
    def K(self) -> np.ndarray:
        """Stiffness matrix AᵀA [n_dof, n_dof] (computed once)."""
        return self.A.T @ self.A

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def hull_rows(self) -> np.ndarray:
        """Boolean mask of the rows of A that are hull strains (bending, shear), not springs:
        the rows a hull loss factor η multiplies, K = A_hᵀA_h·(1 + jη) + A_kᵀA_k."""
        mask = np.ones(self.A.shape[0], dtype=bool)
        mask[self.A.shape[0] - self.z.size:] = False
        return mask


@dataclass(frozen=True, eq=False)
class SparseParts:
    """The lumped model's matrices in sparse (CSR) form, as :func:`sparse_parts` builds them.

    Attributes:
        A: the stiffness factor [n_strain, n_dof]: the hull's strains first (bending, then
            shear), the sprung masses' springs in the last ``z.size`` rows.
        M, C: mass and damping matrices [n_dof, n_dof].
        y, theta, z, labels, order: as in :class:`LumpedSystem`.
    """

    A: "sp.csr_matrix"
    M: "sp.csr_matrix"
    C: "sp.csr_matrix"
    y: np.ndarray
    theta: np.ndarray
    z: np.ndarray
    labels: tuple[str, ...]
    order: np.ndarray

    @property
    def hull_rows(self) -> int:
        """Number of hull strains (the rows of A before the springs'): bending and shear."""
        return self.A.shape[0] - self.z.size


def sparse_parts(beam: Beam, sprung: tuple[SprungMass, ...] | list[SprungMass] = ()) -> SparseParts:
    """The factored stiffness A, the mass M and the damping C of beam + sprung masses, sparse.

    O(N) memory and time: the form the forced response (:mod:`analyzer.mechanics.forced`)
    solves at many frequencies; :func:`assemble` gives the same matrices dense.
    """
    import scipy.sparse as sp

    n = beam.sections
    dx = beam.dx
    shear = beam.has_shear
    for i, s in enumerate(sprung):
        if not 0 <= s.station <= n:
            raise ModelError(f"sprung_mass[{i}].station: {s.station} is out of range 0..{n}")
    ny = n + 1
    nt = n if shear else 0
    ns = len(sprung)
    ndof = ny + nt + ns
    y = np.arange(ny)
    th = ny + np.arange(nt)
    z = ny + nt + np.arange(ns)

    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    vals: list[np.ndarray] = []

    def put(r, c, v) -> None:
        rows.append(np.asarray(r))
        cols.append(np.asarray(c))
        vals.append(np.broadcast_to(np.asarray(v, dtype=float), np.shape(r)))

    interior = np.arange(1, n)  # stations with bending flexibility
    # curvature rows, weight 1/f_n
    r = np.arange(n - 1)
    wb = 1.0 / np.sqrt(beam.bending_flexibility)
    if shear:
        put(r, th[interior], wb)
        put(r, th[interior - 1], -wb)
    else:  # θ_k = (y_{k+1} - y_k)/dx  →  θ_n − θ_{n-1} = (y_{n+1} − 2y_n + y_{n-1})/dx
        put(r, y[interior + 1], wb / dx)
        put(r, y[interior], -2.0 * wb / dx)
        put(r, y[interior - 1], wb / dx)
    n_strain = n - 1
    if shear:
        k = np.arange(n)
        ws = 1.0 / np.sqrt(beam.shear_flexibility)
        put(n_strain + k, y[k + 1], ws)
        put(n_strain + k, y[k], -ws)
        put(n_strain + k, th[k], -dx * ws)
        n_strain += n
    if ns:
        st = np.array([s.station for s in sprung])
        wk = np.sqrt([s.K for s in sprung])
        put(n_strain + np.arange(ns), z, wk)
        put(n_strain + np.arange(ns), y[st], -wk)
        n_strain += ns
    A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(n_strain, ndof))

    diag = np.zeros(ndof)
    diag[y] = beam.masses
    if ns:
        diag[z] = [s.mass for s in sprung]
    M = sp.diags(diag, format="csr")
    if beam.rotary_inertia is not None:
        J = beam.rotary_inertia
        if shear:
            M = M + sp.csr_matrix((J, (th, th)), shape=(ndof, ndof))
        else:
            k = np.arange(n)
            D = sp.csr_matrix((np.concatenate([np.full(n, 1.0 / dx), np.full(n, -1.0 / dx)]),
                               (np.concatenate([k, k]), np.concatenate([y[1:], y[:-1]]))), shape=(n, ndof))
            M = M + D.T @ sp.diags(J) @ D
    ci, cj, cv = [], [], []
    for i, s in enumerate(sprung):
        if s.damping is not None:
            a, b = y[s.station], z[i]
            ci += [a, b, a, b]
            cj += [a, b, b, a]
            cv += [s.damping, s.damping, -s.damping, -s.damping]
    C = sp.csr_matrix((cv, (ci, cj)), shape=(ndof, ndof))
    labels = tuple([f"y{i}" for i in range(ny)] + [f"theta{i}" for i in range(nt)]
                   + [f"z{i}" for i in range(ns)])
    # position along the beam: y_n at n, θ_k at k + ½, z_i just after its station
    pos = np.concatenate([np.arange(ny, dtype=float), np.arange(nt) + 0.5,
                          [s.station + 0.25 for s in sprung]])
    order = np.argsort(pos, kind="stable")
    return SparseParts(A=A, M=M.tocsr(), C=C, y=y, theta=th, z=z, labels=labels, order=order)


def assemble(beam: Beam, sprung: tuple[SprungMass, ...] | list[SprungMass] = ()) -> LumpedSystem:
    """Assemble the factored stiffness and the mass matrix of beam + sprung masses (dense)."""
    p = sparse_parts(beam, sprung)
    return LumpedSystem(A=p.A.toarray(), M=p.M.toarray(), y=p.y, theta=p.theta, z=p.z,
                        labels=p.labels, C=p.C.toarray(), order=p.order)


def count_below(system: LumpedSystem, omega: float) -> int:
    """Natural frequencies strictly below ``omega`` (rad/s), the two rigid-body modes included.

    The number of negative eigenvalues of K − ω²M (dampers ignored: undamped
    frequencies), by Sylvester's law of inertia; see :func:`inertia`.
    """
    return inertia(system, omega)[0]


def _bands(system: LumpedSystem) -> tuple[np.ndarray, np.ndarray]:
    """K and M reordered along the beam, in LAPACK lower band storage (computed once):
    ``band[k, j] = A[j + k, j]``, each [bw + 1, n_dof]."""
    cached = getattr(system, "_band_cache", None)
    if cached is not None:
        return cached
    order = system.order if system.order is not None else np.arange(system.n_dof)
    K = system.K[np.ix_(order, order)]
    M = system.M[np.ix_(order, order)]
    rows, cols = np.nonzero((K != 0) | (M != 0))
    bw = int(np.max(np.abs(rows - cols), initial=0))
    n = K.shape[0]
    Kb, Mb = np.zeros((bw + 1, n)), np.zeros((bw + 1, n))
    for k in range(bw + 1):
        Kb[k, : n - k] = np.diagonal(K, -k)
        Mb[k, : n - k] = np.diagonal(M, -k)
    object.__setattr__(system, "_band_cache", (Kb, Mb))  # a cache on a frozen dataclass
    return Kb, Mb


def inertia(system: LumpedSystem, omega: float) -> tuple[int, bool]:
    """``(count, certain)``: :func:`count_below` and whether round-off can have changed it.

    K − ω²M is reordered along the beam (half-bandwidth ~3) and scaled by a congruence
    D·H·D (D = diag(1/sqrt(K_ii + ω²M_ii)): the inertia is unchanged, the matrix
    balanced); LAPACK's banded symmetric eigensolver gives its eigenvalues λ̂, each
    within c·ε·‖H‖ of an exact one (Weyl), where H itself carries the rounding of
    forming K − ω²M. ``certain`` is True when every |λ̂| exceeds that bound
    (64·n·ε·‖H‖₁): no sign can have flipped, the count is exact. It is False only
    within about that much of a natural frequency. Cost O(n) per count.
    """
    Kb, Mb = _bands(system)
    w2 = float(omega) ** 2
    band = Kb - w2 * Mb
    d = np.sqrt(Kb[0] + w2 * Mb[0])
    d[d == 0] = 1.0
    n = band.shape[1]
    inv = 1.0 / d
    for k in range(band.shape[0]):
        band[k, : n - k] *= inv[: n - k] * inv[k:]
    ev = sla.eigvals_banded(band, lower=True)
    absband = np.abs(band)
    rowsum = absband[0].copy()
    for k in range(1, band.shape[0]):  # each off-diagonal entry in two rows
        rowsum[: n - k] += absband[k, : n - k]
        rowsum[k:] += absband[k, : n - k]
    norm = float(rowsum.max(initial=0.0))
    certain = bool(np.min(np.abs(ev), initial=np.inf) > 64.0 * n * np.finfo(float).eps * norm)
    return int(np.count_nonzero(ev < 0)), certain


def _massless(M: np.ndarray) -> np.ndarray:
    """Boolean mask of DOFs with no mass at all (zero row and column)."""
    return ~np.any(M != 0.0, axis=1)


def condensed(system: LumpedSystem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Static condensation of the massless DOFs.

    Returns ``(A_eff, M_mm, keep)``: K_eff = A_effᵀA_eff and M_mm over the massive
    DOFs ``keep`` (indices into q).
    """
    zero = _massless(system.M)
    keep = np.flatnonzero(~zero)
    drop = np.flatnonzero(zero)
    A_m = system.A[:, keep]
    if drop.size:
        A_0 = system.A[:, drop]
        Q, R = sla.qr(A_0, mode="full")
        d = np.abs(np.diag(R))
        if d.size and d.min() <= 1e-12 * d.max():
            raise ModelError("beam: massless rotations are not restrained (singular condensation)")
        A_m = Q[:, drop.size:].T @ A_m
    return A_m, system.M[np.ix_(keep, keep)], keep


def mass_whitened(system: LumpedSystem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(B, L, keep)``: the condensed strain matrix in mass-whitened coordinates,
    B = A_eff·L⁻ᵀ with M_mm = L·Lᵀ (Cholesky), so that K − ω²M ~ BᵀB − ω²I; ``keep``: the
    massive DOFs (see :func:`condensed`). The singular values of B are the ω of the modes."""
    A_eff, M_mm, keep = condensed(system)
    try:
        L = np.linalg.cholesky(M_mm)
    except np.linalg.LinAlgError:
        raise ModelError("beam: mass matrix is not positive definite") from None
    return sla.solve_triangular(L, A_eff.T, lower=True).T, L, keep


def lumped_frequencies_and_vectors(system: LumpedSystem) -> tuple[np.ndarray, np.ndarray]:
    """Elastic natural frequencies ω [E] (rad/s, ascending) and mode vectors q [n_dof, E].

    Massless DOFs in the vectors are recovered from the condensation. The two
    rigid-body modes are not included (see the module docstring).
    """
    B, L, keep = mass_whitened(system)
    _, s, Vt = sla.svd(B, full_matrices=False, lapack_driver="gesvd")
    n_el = min(B.shape[0], B.shape[1] - 2)
    s, Vt = s[:n_el], Vt[:n_el]
    if n_el and s[-1] <= 1e-13 * s[0]:
        raise ModelError("beam: a zero-frequency elastic mode (mechanism); check the flexibilities")
    order = np.argsort(s)
    omega = s[order]
    psi = Vt[order].T
    phi_m = sla.solve_triangular(L, psi, lower=True, trans="T")
    vec = np.zeros((system.n_dof, omega.size))
    vec[keep] = phi_m
    drop = np.flatnonzero(_massless(system.M))
    if drop.size:  # minimise |A_0 q_0 + A_m q_m|: q_0 = −A_0⁺ A_m q_m
        A_0 = system.A[:, drop]
        vec[drop] = -np.linalg.lstsq(A_0, system.A[:, keep] @ phi_m, rcond=None)[0]
    return omega, vec


def sprung_energy_fractions(system: LumpedSystem, vectors: np.ndarray) -> np.ndarray:
    """The sprung masses' share of each mode's kinetic energy [E] (0..1).

    ``vectors`` [n_dof, E] (real or complex): Σ_z M|q_z|² / qᴴMq, rotary inertia included.
    """
    V = np.asarray(vectors)
    total = np.real(np.einsum("ij,ik,kj->j", V.conj(), system.M, V))
    z = system.z
    if z.size == 0:
        return np.zeros(V.shape[1])
    part = np.real(np.einsum("ij,ik,kj->j", V[z].conj(), system.M[np.ix_(z, z)], V[z]))
    return np.where(total > 0, part / np.where(total > 0, total, 1.0), 0.0)


#: most massive degrees of freedom (stations, rotations with rotary inertia, sprung
#: masses) of a damped model: its complex modes are computed densely (an SVD of that
#: size and an eigenproblem of twice it: ~10 s at the limit on a loaded machine)
DAMPED_MAX_DOF = 1000


def massive_dof_count(beam: Beam, sprung: tuple[SprungMass, ...] | list[SprungMass] = ()) -> int:
    """Degrees of freedom with mass: the stations, the rotations when the beam has shear
    and rotary inertia, the sprung masses (without assembling anything)."""
    n = beam.sections
    rot = n if beam.has_shear and beam.rotary_inertia is not None else 0
    return n + 1 + rot + len(sprung)


def check_damped_size(beam: Beam, sprung: tuple[SprungMass, ...] | list[SprungMass] = (),
                      loss_factor: float = 0.0) -> None:
    """Raise :class:`ModelError` when a damped model (dampers, hull loss factor) is too big
    for the dense complex modes."""
    n = massive_dof_count(beam, sprung)
    if n > DAMPED_MAX_DOF:
        i = next((i for i, s in enumerate(sprung) if s.damping is not None), None)
        what = f"sprung_mass[{i}].damping" if i is not None else f"damping.loss_factor = {loss_factor:g}"
        raise ModelError(
            f"{what}: the damped (complex) modes are computed densely, for at most "
            f"{DAMPED_MAX_DOF} degrees of freedom with mass; this model has {n} ({beam.sections} sections"
            f"{', rotations with rotary inertia' if n - len(sprung) > beam.sections + 1 else ''}, "
            f"{len(sprung)} sprung mass(es)): use fewer sections, or remove the damping for the "
            "undamped modes (any size)")


def lumped_modes(
    beam: Beam,
    sprung: tuple[SprungMass, ...] | list[SprungMass] = (),
    max_cpm: float | None = None,
    *,
    damped: bool | None = None,
    loss_factor: float = 0.0,
) -> list[Mode]:
    """Elastic modes of the lumped model, ascending; ``max_cpm`` drops higher ones.

    With dampers on the sprung masses or a hull ``loss_factor`` η > 0 (or
    ``damped=True``) the complex modes of M·q̈ + C·q̇ + (K_hull·(1 + jη) + K_springs)·q = 0:
    ``omega`` is the damped natural frequency ω_d, ``s`` the eigenvalue; every
    oscillating mode (Im s > 0) is returned, over-damped ones (real s) cannot be (see
    :func:`overdamped_count`). ``damped=False`` ignores the dampers and the loss factor
    (undamped modes).
    """
    if damped or (damped is None and (loss_factor > 0 or any(s.damping is not None for s in sprung))):
        check_damped_size(beam, sprung, loss_factor)
    system = assemble(beam, sprung)
    if damped is None:
        damped = system.damped or loss_factor > 0
    if damped:
        return _damped_modes(system, max_cpm, loss_factor)
    omega, vec = lumped_frequencies_and_vectors(system)
    frac = sprung_energy_fractions(system, vec)
    modes = []
    for j, w in enumerate(omega):
        if max_cpm is not None and w * 60.0 / (2.0 * np.pi) > max_cpm:
            break
        modes.append(make_mode(w, vec[system.y, j], vec[system.z, j], "lumped",
                               sprung_energy_fraction=frac[j]))
    return modes


def damped_system_modes(system: LumpedSystem, loss_factor: float = 0.0):
    """:class:`~analyzer.mechanics.damped.ComplexModes` of an assembled lumped system,
    the hull's strains (not the springs) carrying the loss factor η."""
    from .damped import complex_modes

    C = system.C if system.C is not None else np.zeros_like(system.M)
    return complex_modes(system.K, C, system.M, factor=system.A, loss_factor=loss_factor,
                         lossy=system.hull_rows if loss_factor else None)


def _damped_modes(system: LumpedSystem, max_cpm: float | None, loss_factor: float = 0.0) -> list[Mode]:
    cm = damped_system_modes(system, loss_factor)
    frac = sprung_energy_fractions(system, cm.vectors)
    ny = system.y.size
    modes = []
    for j, s in enumerate(cm.s):
        w = float(s.imag)
        if max_cpm is not None and w * 60.0 / (2.0 * np.pi) > max_cpm:
            break
        v = real_mode_vector(np.concatenate([cm.vectors[system.y, j], cm.vectors[system.z, j]]))
        modes.append(make_mode(w, v[:ny], v[ny:], "lumped", sprung_energy_fraction=frac[j], s=complex(s)))
    return modes


def overdamped_count(beam: Beam, sprung: tuple[SprungMass, ...] | list[SprungMass] = (),
                     loss_factor: float = 0.0) -> int:
    """How many modes of the damped model do not oscillate (real eigenvalue pairs, ζ ≥ 1)."""
    if not any(s.damping is not None for s in sprung):
        return 0
    check_damped_size(beam, sprung, loss_factor)
    system = assemble(beam, sprung)
    if not system.damped:
        return 0
    return damped_system_modes(system, loss_factor).overdamped.size // 2
