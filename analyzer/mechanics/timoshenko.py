"""Exact theory of a uniform free-free Timoshenko beam carrying sprung masses.

The beam has bending stiffness EI (ton-ft²), mass per length μ (ton-sec²/ft²),
shear stiffness KAG (ton, the shear coefficient included) and rotary inertia per
length ρI (ton-sec², i.e. μ·r²). These are the continuous parameters of the lumped
model of :meth:`~analyzer.mechanics.model.Beam.uniform` (masses μΔx, bending
flexibility Δx/EI per interior station, shear flexibility Δx/KAG and rotary inertia
J_k = ρI·Δx per segment), which converges to this theory as 1/N².

Equations (w deflection, ψ rotation of the cross-section, V = KAG·(w' − ψ) shear
force, M = EI·ψ' bending moment, harmonic motion at ω)::

    w' = ψ + V/KAG      ψ' = M/EI      V' = −μω²·w      M' = −V − ρIω²·ψ

- Element dynamic stiffness: the transfer matrix of a piece of length h is the
  matrix exponential exp(A·h) of this constant-coefficient system (computed in
  dimensionless form; it covers both spectra, the cut-off ω_c = √(KAG/ρI) itself
  and the Euler–Bernoulli limit 1/KAG = ρI = 0 without any case split), and the
  4×4 dynamic stiffness of (w₁, ψ₁, w₂, ψ₂) follows from its blocks.
- Wittrick–Williams count: the number of natural frequencies below ω is
  J(ω) = Σ J0_e(ω) + s{D(ω)}, J0_e the clamped-clamped frequencies of element e
  below ω and s{D} the negative eigenvalues of the assembled dynamic stiffness
  (a sprung mass is one more DOF with stiffness K and mass m). J0 is found by the
  member-subdivision rule: a clamped-clamped piece of length h has its lowest
  natural frequency above ω when ω² < min((EIπ²/h²)/(2μh²/π² + ρI), KAG·π²/(2μh²))
  (a Rayleigh-quotient bound, see :func:`piece_length`), so an element cut into
  pieces no longer than :func:`piece_length` has J0 = s{D_interior}, the negative
  eigenvalues of the dynamic stiffness of its interior nodes with its ends held
  (:func:`clamped_count`; Sylvester's law makes this exact, above and below ω_c).
  The solver assembles all pieces at once, so J(ω) = s{D_pieces(ω)}: the element
  counts J0 are carried by the interior nodes.

The natural modes (roots of the count, shapes) and the point receptance are in
:mod:`analyzer.mechanics.continuous`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import ModelError

TWO_PI = 2.0 * math.pi

#: pieces are cut so that ω² is at most this fraction of the clamped-clamped bound
PIECE_MARGIN = 0.9


@dataclass(frozen=True)
class TimoshenkoBeam:
    """A uniform free-free beam (continuous).

    Attributes:
        EI: bending stiffness, ton-ft².
        mu: mass per unit length, ton-sec²/ft².
        length: ft.
        KAG: shear stiffness, ton (shear coefficient included); ``None``: no shear
            flexibility (Euler–Bernoulli in shear).
        rotary_inertia: ρI, rotary inertia per unit length, ton-sec²; 0: none.
    """

    EI: float
    mu: float
    length: float
    KAG: float | None = None
    rotary_inertia: float = 0.0

    def __post_init__(self) -> None:
        for name in ("EI", "mu", "length"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float, np.floating, np.integer)) and math.isfinite(v) and v > 0):
                raise ModelError(f"{name}: must be a positive number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.KAG is not None:
            if not (math.isfinite(self.KAG) and self.KAG > 0):
                raise ModelError(f"KAG: must be a positive number, got {self.KAG!r}")
            object.__setattr__(self, "KAG", float(self.KAG))
        r = self.rotary_inertia
        if r is None or not (math.isfinite(r) and r >= 0):
            raise ModelError(f"rotary_inertia: must be a non-negative number, got {r!r}")
        object.__setattr__(self, "rotary_inertia", float(r))

    @property
    def cutoff_omega(self) -> float:
        """ω_c = √(KAG/ρI), rad/s: the second spectrum starts here (inf without one)."""
        if self.KAG is None or self.rotary_inertia == 0.0:
            return math.inf
        return math.sqrt(self.KAG / self.rotary_inertia)


@dataclass(frozen=True)
class Attachment:
    """A sprung mass on the continuous beam: position x (ft), mass m (ton-sec²/ft), spring K (ton/ft)."""

    x: float
    mass: float
    K: float


# ---------------------------------------------------------------------------
# one piece: transfer matrix and dynamic stiffness
# ---------------------------------------------------------------------------
def transfer_matrix(beam: TimoshenkoBeam, h: float | np.ndarray, omega: float) -> np.ndarray:
    """Field transfer matrices of pieces of length ``h`` (ft) at ``omega`` (rad/s) [P, 4, 4]
    (or [4, 4] for a scalar ``h``).

    Maps the state (w/h, ψ, V·h²/EI, M·h/EI) at x to the state at x + h
    (dimensionless), = exp(Â) with Â the system of the module docstring in ξ = x/h
    (:func:`_expm_small`, all pieces at once). Accurate to rounding for the pieces
    :func:`piece_length` allows; a long piece at a high frequency grows like exp(αh)
    and loses digits (use :func:`element`).
    """
    scalar = np.ndim(h) == 0
    h = np.atleast_1d(np.asarray(h, dtype=float))
    EI = beam.EI
    w2 = float(omega) ** 2
    A = np.zeros((h.size, 4, 4))
    A[:, 0, 1] = 1.0
    A[:, 0, 2] = 0.0 if beam.KAG is None else EI / (beam.KAG * h * h)
    A[:, 1, 3] = 1.0
    A[:, 2, 0] = -beam.mu * w2 * h**4 / EI
    A[:, 3, 1] = -beam.rotary_inertia * w2 * h * h / EI
    A[:, 3, 2] = -1.0
    T = _expm_small(A)
    return T[0] if scalar else T


def _matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("pij,pjk->pik", a, b)


def _expm_small(A: np.ndarray) -> np.ndarray:
    """exp(A) for a stack of small matrices A [P, n, n].

    Taylor series of A/2^s, summed until the terms drop below 1e-18 of the sum, then
    squared s times, with s from η = max(‖A²‖^½, ‖A⁴‖^¼) (1-norms) rather than ‖A‖:
    the piece matrices are far from normal (the shear entry EI/(KAG·h²) dwarfs their
    eigenvalues), and scaling by ‖A‖ would square away accuracy (Al-Mohy & Higham's
    observation). Products by einsum, not BLAS: for 4×4 matrices the BLAS call
    overhead (and thread start-up on a busy machine) is what scipy.linalg.expm spends
    its time on. Relative error ~1e-14 against 40-digit arithmetic over the pieces
    :func:`piece_length` allows, both spectra.
    """
    n = A.shape[-1]
    A2 = _matmul(A, A)
    A4 = _matmul(A2, A2)
    eta = max(float(np.max(np.abs(A2).sum(axis=1))) ** 0.5, float(np.max(np.abs(A4).sum(axis=1))) ** 0.25)
    s = max(0, int(math.ceil(math.log2(eta)))) if eta > 1.0 else 0
    X = A / 2.0**s
    E = np.broadcast_to(np.eye(n), A.shape).copy()
    term = E.copy()
    for k in range(1, 60):
        term = _matmul(term, X) / k
        E += term
        if np.max(np.abs(term)) <= 1e-18 * np.max(np.abs(E)):
            break
    for _ in range(s):
        E = _matmul(E, E)
    return E


def piece_stiffness(beam: TimoshenkoBeam, h: float | np.ndarray, omega: float,
                    h_ref: float | None = None) -> np.ndarray:
    """Exact dynamic stiffness of pieces of length ``h`` (ft) at ``omega`` (rad/s) [P, 4, 4]
    (or [4, 4] for a scalar ``h``).

    DOFs (w₁, ψ₁·h_ref, w₂, ψ₂·h_ref) — rotations scaled by ``h_ref`` (ft, default h),
    a congruence that balances the matrix and leaves its inertia alone — and the
    conjugate forces, divided by EI/h_ref³ (so entries are O(1)). Symmetric; at ω = 0
    it is the static Timoshenko stiffness.
    """
    scalar = np.ndim(h) == 0
    h = np.atleast_1d(np.asarray(h, dtype=float))
    T = transfer_matrix(beam, h, omega)
    T11, T12, T21, T22 = T[:, :2, :2], T[:, :2, 2:], T[:, 2:, :2], T[:, 2:, 2:]
    rhs = np.concatenate([T11, np.broadcast_to(np.eye(2), T11.shape)], axis=2)
    X = np.linalg.solve(T12, rhs)  # T12⁻¹·[T11, I]
    P, Q = X[:, :, :2], X[:, :, 2:]
    # end forces conjugate to (w, ψ): (−V, −M) at the start, (V, M) at the end
    D = np.concatenate([np.concatenate([P, -Q], axis=2),
                        np.concatenate([T21 - T22 @ P, T22 @ Q], axis=2)], axis=1)
    D = 0.5 * (D + np.swapaxes(D, 1, 2))
    D = _rescale(D, h, h if h_ref is None else h_ref)
    return D[0] if scalar else D


def _rescale(D_hat: np.ndarray, h: np.ndarray, h_ref: float | np.ndarray) -> np.ndarray:
    """D̂ [P, 4, 4] (dimensionless in (w/h, ψ), forces (V·h²/EI, M·h/EI)) → scaled physical form.

    Physical: D_ww = EI/h³·D̂_ww, D_wψ = EI/h²·D̂_wψ, D_ψψ = EI/h·D̂_ψψ. With ψ
    DOFs multiplied by h_ref and everything divided by EI/h_ref³:
    D̃_ww = (h_ref/h)³·D̂_ww, D̃_wψ̃ = (h_ref/h)²·D̂_wψ, D̃_ψ̃ψ̃ = (h_ref/h)·D̂_ψψ.
    """
    c = np.asarray(h_ref / h, dtype=float).reshape(-1, 1)
    S = np.sqrt(c ** np.array([3.0, 1.0, 3.0, 1.0]))  # S_i·S_j gives c³, c², c
    return S[:, :, None] * D_hat * S[:, None, :]


def piece_length(beam: TimoshenkoBeam, omega: float) -> float:
    """Longest piece (ft) whose clamped-clamped natural frequencies all lie above ``omega``.

    Rayleigh-quotient bound for a piece [0, h] with w = ψ = 0 at both ends: with
    γ = w' − ψ, Poincaré's inequality ∫f² ≤ (h/π)²∫f'² gives ∫ψ² ≤ (h/π)²∫ψ'² and
    ∫w² ≤ 2(h/π)²(∫ψ² + ∫γ²), so the quotient (∫EIψ'² + KAG·γ²)/(∫μw² + ρIψ²) is at
    least min((EIπ²/h²)/(2μh²/π² + ρI), KAG·π²/(2μh²)). The piece returned keeps ω²
    below :data:`PIECE_MARGIN` times that bound (``inf`` at ω = 0).
    """
    w2 = float(omega) ** 2 / PIECE_MARGIN
    if w2 == 0.0:
        return math.inf
    mu, EI, rI = beam.mu, beam.EI, beam.rotary_inertia
    pi2 = math.pi**2
    a = 2.0 * mu * w2 / pi2  # a·u² + b·u < EI·π²,  u = h²
    b = rI * w2
    C = EI * pi2
    u = 2.0 * C / (b + math.sqrt(b * b + 4.0 * a * C))
    if beam.KAG is not None:
        u = min(u, beam.KAG * pi2 / (2.0 * mu * w2))
    return math.sqrt(u)


# ---------------------------------------------------------------------------
# assembled dynamic stiffness on a mesh of pieces
# ---------------------------------------------------------------------------
class _Mesh:
    """Nodes at the ends, the attachment points and the sample points; pieces between.

    ``count``/``matrix`` cut every element (between consecutive nodes) into equal
    pieces no longer than :func:`piece_length` at the frequency of interest, so no
    piece has a clamped-clamped frequency below it. DOFs: per node (w, ψ·h_ref),
    each sprung mass's displacement right after its node's DOFs (narrow band).
    """

    def __init__(self, beam: TimoshenkoBeam, attachments: Sequence[Attachment], sample_x: np.ndarray):
        self.beam = beam
        length = beam.length
        pts = np.sort(np.concatenate([[0.0, length], np.asarray(sample_x, dtype=float),
                                      [a.x for a in attachments]]))
        tol = 1e-9 * length
        # merge points closer than tol (a run of them becomes its first point)
        keep = np.concatenate([[True], np.diff(pts) > tol])
        nodes = pts[keep]
        nodes[-1] = length
        if nodes.size >= 2 and nodes[-1] - nodes[-2] <= tol:  # pragma: no cover - merged above
            nodes = np.delete(nodes, -2)
        self.nodes = nodes
        self.L = np.diff(self.nodes)
        self.attach_node = self.nodes_of(np.array([a.x for a in attachments], dtype=float))
        self.sample_node = self.nodes_of(np.asarray(sample_x, dtype=float))
        self.m = np.array([a.mass for a in attachments], dtype=float)
        self.K = np.array([a.K for a in attachments], dtype=float)
        self.h_ref = float(np.mean(self.L))
        self._cache: dict = {}

    def nodes_of(self, x: np.ndarray) -> np.ndarray:
        """Index of the node at each position ``x`` (ft) [k] (within 1e-9·l)."""
        x = np.asarray(x, dtype=float)
        i = np.clip(np.searchsorted(self.nodes, x), 1, self.nodes.size - 1)
        i = np.where(np.abs(self.nodes[i - 1] - x) <= np.abs(self.nodes[i] - x), i - 1, i)
        if x.size and np.max(np.abs(self.nodes[i] - x)) > 1e-9 * self.beam.length:  # pragma: no cover
            raise ValueError("a point without a node")
        return i.astype(int)

    def pieces(self, omega_mesh: float) -> np.ndarray:
        """Pieces per element [E] for frequencies up to ``omega_mesh``."""
        h = piece_length(self.beam, omega_mesh)
        return np.maximum(1, np.ceil(self.L / h * (1 + 1e-12)).astype(int)) if math.isfinite(h) else \
            np.ones(self.L.size, dtype=int)

    def layout(self, n_pieces: np.ndarray):
        """DOF layout for ``n_pieces`` [E]: ``(starts, base, z, size)`` — the piece-node
        index of each mesh node [E + 1], the DOF of w at each piece node (ψ follows it),
        the DOF of each sprung mass [S] and the matrix size."""
        key = tuple(int(v) for v in n_pieces)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        starts = np.concatenate([[0], np.cumsum(n_pieces)])  # piece-node index of mesh node i
        n_pn = int(starts[-1]) + 1
        extra = np.zeros(n_pn, dtype=int)  # sprung DOFs after piece node j
        for node in self.attach_node:
            extra[starts[node]] += 1
        base = np.concatenate([[0], np.cumsum(2 + extra)[:-1]])  # DOF of w at piece node j
        z = np.empty(self.m.size, dtype=int)
        used = np.zeros(n_pn, dtype=int)
        for i, node in enumerate(self.attach_node):
            j = starts[node]
            z[i] = base[j] + 2 + used[j]
            used[j] += 1
        size = int(base[-1] + 2 + extra[-1])
        out = (starts, base, z, size)
        self._cache[key] = out
        return out

    def entries(self, omega: float, n_pieces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """(rows, cols, values, size) of the scaled dynamic stiffness D̃(ω) (duplicates add)."""
        starts, base, z, size = self.layout(n_pieces)
        rows, cols, vals = [], [], []
        h = self.L / n_pieces
        uniq, which = np.unique(h, return_inverse=True)
        Dp = piece_stiffness(self.beam, uniq, omega, self.h_ref)  # one per distinct length
        j = np.arange(int(starts[-1]))  # every piece, by its first piece node
        d = np.stack([base[j], base[j] + 1, base[j + 1], base[j + 1] + 1], axis=1)  # [P, 4]
        rows.append(np.repeat(d, 4, axis=1).ravel())
        cols.append(np.tile(d, (1, 4)).ravel())
        vals.append(Dp[np.repeat(which, n_pieces)].reshape(-1))
        if self.m.size:
            s = self.beam.EI / self.h_ref**3
            k, mw = self.K / s, omega * omega * self.m / s
            w = base[starts[self.attach_node]]
            rows += [w, w, z, z]
            cols += [w, z, w, z]
            vals += [k, -k, -k, k - mw]
        return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), size

    def matrix(self, omega: float, n_pieces: np.ndarray) -> np.ndarray:
        """Scaled dense dynamic stiffness D̃(ω) on the pieces ``n_pieces`` [size, size]."""
        r, c, v, size = self.entries(omega, n_pieces)
        D = np.zeros((size, size))
        np.add.at(D, (r, c), v)
        return D

    def banded(self, omega: float, n_pieces: np.ndarray) -> tuple[np.ndarray, int]:
        """D̃(ω) in LAPACK general-band storage for ``solve_banded((bw, bw), ...)``: (ab, bw)."""
        r, c, v, size = self.entries(omega, n_pieces)
        bw = int(np.max(np.abs(r - c)))
        ab = np.zeros((2 * bw + 1, size))
        np.add.at(ab, (bw + r - c, c), v)
        return ab, bw

    def sparse(self, omega: float, n_pieces: np.ndarray):
        """D̃(ω) on the pieces ``n_pieces`` as a sparse (CSR) matrix."""
        import scipy.sparse as sp

        r, c, v, size = self.entries(omega, n_pieces)
        return sp.csr_matrix((v, (r, c)), shape=(size, size))

    def sprung_energy_fractions(self, omega: float, V: np.ndarray) -> np.ndarray:
        """The sprung masses' share of the kinetic energy of the modes ``V`` [size, k] at ``omega``.

        The kinetic energy's mass form is −∂D̃/∂(ω²) (for a piece ∫μw² + ρIψ² exactly,
        for a sprung mass m/s in these units): a central difference in ω² with step
        1e-4·ω² on the pieces of ``omega`` (error ~1e-8 relative, far below what the
        share is used for). Returns [k].
        """
        if not self.m.size:
            return np.zeros(V.shape[1])
        n_pieces = self.pieces(omega)
        h = 1e-4
        lo, hi = omega * math.sqrt(1.0 - h), omega * math.sqrt(1.0 + h)
        dD = (self.sparse(hi, n_pieces) - self.sparse(lo, n_pieces)) / (hi * hi - lo * lo)
        total = -np.einsum("ij,ij->j", V, dD @ V)
        _, _, z, _ = self.layout(n_pieces)
        part = (self.m / (self.beam.EI / self.h_ref**3)) @ (V[z] ** 2)
        return np.where(total > 0, part / np.where(total > 0, total, 1.0), 0.0)

    def count(self, omega: float, omega_mesh: float | None = None) -> int:
        """J(ω): natural frequencies below ω, the two rigid-body modes included.

        The pieces are those valid up to ``omega_mesh`` (default ω; must be ≥ ω).
        """
        if omega <= 0:
            return 0
        n_pieces = self.pieces(omega if omega_mesh is None else omega_mesh)
        ev = np.linalg.eigvalsh(self.matrix(omega, n_pieces))
        return int(np.count_nonzero(ev < 0))


def element(beam: TimoshenkoBeam, L: float, omega: float) -> tuple[np.ndarray, int]:
    """Dynamic stiffness of an element of any length and its clamped-clamped count.

    Returns ``(D, J0)``: D [4, 4] in physical units for (w₁, ψ₁, w₂, ψ₂) (ton/ft,
    ton, ton-ft) — the pieces' interior nodes condensed exactly (a Schur complement;
    D has poles at the clamped-clamped frequencies) — and J0, the number of
    clamped-clamped natural frequencies below ``omega`` (:func:`clamped_count`).
    """
    n = max(1, math.ceil(L / piece_length(beam, omega) * (1 + 1e-12))) if omega > 0 else 1
    h = L / n
    De = piece_stiffness(beam, h, omega, h)  # scaled by EI/h³, ψ·h
    size = 2 * (n + 1)
    D = np.zeros((size, size))
    for p in range(n):
        D[2 * p:2 * p + 4, 2 * p:2 * p + 4] += De
    ends = np.array([0, 1, size - 2, size - 1])
    inner = np.arange(2, size - 2)
    j0 = 0
    Dc = D[np.ix_(ends, ends)]
    if inner.size:
        Dii = D[np.ix_(inner, inner)]
        j0 = int(np.count_nonzero(np.linalg.eigvalsh(Dii) < 0))
        Dc = Dc - D[np.ix_(ends, inner)] @ np.linalg.solve(Dii, D[np.ix_(inner, ends)])
    S = np.array([1.0, h, 1.0, h])  # back from ψ·h to ψ
    return beam.EI / h**3 * (S[:, None] * Dc * S[None, :]), j0


def clamped_count(beam: TimoshenkoBeam, L: float, omega: float) -> int:
    """J0: clamped-clamped natural frequencies of an element of length ``L`` below ``omega``.

    Both spectra (below and above ω_c). The element is cut into n pieces no longer
    than :func:`piece_length` (none of which has a clamped-clamped frequency below ω)
    and J0 = s{D_ii(ω)}, the number of negative eigenvalues of the dynamic stiffness
    of the 2(n − 1) interior DOFs with both ends held (Wittrick–Williams applied to
    the element itself).
    """
    if omega <= 0:
        return 0
    return element(beam, L, omega)[1]
