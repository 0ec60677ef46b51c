"""The real symmetric form K − ω²M of a lossless reciprocal network: :class:`ReciprocalForm`.

A network of capacitors, inductors (with ``K`` couplings), ideal transformers and
independent current sources is lossless and reciprocal. Written in *flux* node
variables φ (volt-seconds, v = jω·φ) its nodal equations are real and symmetric::

    (Γ − ω²·C_n)·φ + B·I_x = i          Bᵀ·φ = 0

with C_n the nodal capacitance matrix (F), Γ = A_L·L⁻¹·A_Lᵀ (1/H, mutuals included),
B the transformer / short constraint columns and I_x their currents (Lagrange
multipliers). The constraints are eliminated by a congruence φ = T·q with T a
sparse basis of null(Bᵀ): one *pivot* node per constraint is expressed through the
others. What is left is ``(K − ω²M)·q = Tᵀ·i`` with K = TᵀΓT = GᵀG and M = TᵀC_nT,
real symmetric positive semi-definite; for the beam analog the pivots are the
rotation nodes a_k and K is the pentadiagonal stiffness of the station nodes.

Accuracy. Forming K squares the conditioning (a fourth difference for a beam: κ ~ N⁴,
so ε·κ ≈ 1e-5 for the lowest mode at 2,000 sections and O(1) at 20,000). K and M are
therefore exported, but every solve and every inertia count here works with the
*first-order* form, the symmetric matrix (size n_L + n)::

    H(ω) = [[ω·I, G], [Gᵀ, ω·M]]         G = R⁻¹·A_Lᵀ·T, L = R·Rᵀ,

whose Schur complement is −(K − ω²M)/ω; its conditioning is ~N² like the MNA
system's. Sylvester's law gives the eigenvalue count: #neg H(ω) = #{λ > ω²}.

Massless degrees of freedom (rows of M that are zero, e.g. the node between a
shear inductor and a transformer winding) are allowed: H(ω) handles them directly,
and the small dense eigen path condenses them statically (Schur complement). A
component of capacitors that does not reach ground (capacitors only between nodes)
would make C_n singular without zero rows; :func:`reciprocal_form` gives each such
component a reference node of its own, which is a massless DOF. A massless block that
is singular (a node held by nothing) or a mass matrix still singular or
ill-conditioned after that (κ > 1e12 diagonally scaled) makes it return ``None``.

Conventions: frequencies in Hz on the API (ω = 2πf rad/s inside); arrays over
frequency have frequency as the leading axis.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.sparse as sp

from ...errors import AnalyzerError
from .band import _neg_pivots, _symmetric_band
from .spectrum import dense_modes, dense_with_sliced_bottom, lambda_upper, slice_spectrum
from .sweeps import (
    DENSE_SWEEP_N, check_dc, check_finite, modal_verified, probe_matrix, rhs, sweep_direct, sweep_modal,
    z_rows,
)

#: below this many DOFs the eigenproblem is solved densely
DENSE_EIG_N = 200
#: up to this many DOFs, a band holding at least DENSE_ALL_FRACTION of the spectrum is
#: solved densely too (one O(n³) LAPACK call beats n/SLICE_MAX shift-invert slices)
DENSE_ALL_N = 6000
DENSE_ALL_FRACTION = 0.25
#: modal superposition for sweeps when n <= MODAL_N and points >= MODAL_POINTS_PER_DOF * n
MODAL_N = 200
MODAL_POINTS_PER_DOF = 2
#: a modal sweep must agree with direct solves at its check points to this (relative to
#: the largest probe voltage there), else every point is solved directly
MODAL_CHECK_RTOL = 1e-9
#: sweeps of at least this many points of a big network try the modal split
SPLIT_MIN_POINTS = 200


class ReciprocalForm:
    """Real symmetric form ``(K − ω²M)·q = Tᵀ·i`` of a lossless reciprocal circuit.

    Attributes
    ----------
    K, M : scipy.sparse (n, n) real symmetric positive semi-definite.
        K in 1/H (= GᵀG), M in F; banded after reverse Cuthill–McKee ordering.
    T : scipy.sparse (n_nodes, n), dimensionless: node flux φ = T·q.
    G : scipy.sparse (n_L, n), 1/√H: the inductive factor, K = GᵀG.
    nodes : list[str], the circuit's non-ground nodes (rows of T).
    load : (n,) complex, Tᵀ·i in A: the circuit's own current sources.
    massless : (n,) bool, DOFs with a zero row in M.
    """

    def __init__(self, K, M, T, G, nodes, load):
        self.K: sp.csr_matrix = K
        self.M: sp.csr_matrix = M
        self.T: sp.csr_matrix = T
        self.G: sp.csr_matrix = G
        self.nodes: list[str] = nodes
        self.load: np.ndarray = load
        self.n: int = K.shape[0]
        self.n_l: int = G.shape[0]
        self.node_index = {nd: i for i, nd in enumerate(nodes)}
        self.massless = M.diagonal() == 0
        self.n_massive = int(np.count_nonzero(~self.massless))
        self.m_diagonal = (M - sp.diags(M.diagonal())).count_nonzero() == 0
        self._build_h()
        self._modal_cache = None
        self._dense_cache = None
        self._last_residuals = None  # (λ, Q, res) of the last eigenpairs call, if computed
        #: the sweep method the last :meth:`sweep` call used ("direct", "modal", "split")
        self.last_sweep_method: str | None = None
        #: injected node currents i (A), (n_nodes,) complex (set by reciprocal_form)
        self.injection: np.ndarray | None = None
        #: the form proves the circuit's MNA pencil regular (set by reciprocal_form)
        self.certifies_regular: bool = False
        #: (found, expected) eigenvalue counts of the last :meth:`eigen` call
        self.last_certificate: tuple[int, int] | None = None

    # ---- H(ω) = H0 + ω·H1 --------------------------------------------------------------
    def _build_h(self) -> None:
        from scipy.sparse.csgraph import reverse_cuthill_mckee

        nl, n = self.n_l, self.n
        H0 = sp.bmat([[sp.csr_matrix((nl, nl)), self.G], [self.G.T, sp.csr_matrix((n, n))]], format="csr")
        H1 = sp.block_diag([sp.identity(nl), self.M], format="csr")
        pattern = (abs(H0) + abs(H1)).tocsr()
        perm = reverse_cuthill_mckee(pattern, symmetric_mode=True) if pattern.shape[0] else np.arange(0)
        self._hperm = perm  # H-ordered position -> [y; q] index
        self._H0 = H0[perm][:, perm].tocsc()
        self._H1 = H1[perm][:, perm].tocsc()
        self._hbw = max(_symmetric_band(self._H0), _symmetric_band(self._H1))
        inv = np.empty_like(perm)
        inv[perm] = np.arange(perm.size)
        self._q_pos = inv[nl:]  # position of q_j in H order
        self._ab = None

    def _H(self, omega: float) -> sp.csc_matrix:
        return (self._H0 + omega * self._H1).tocsc()

    # ---- counts ------------------------------------------------------------------------
    def count_below(self, f_hz: float) -> int:
        """Number of eigenvalues of K − ω²M with frequency below ``f_hz`` (Hz), exactly.

        Sylvester's law on the first-order matrix H(ω): #neg = #{λ > ω²}, so the
        count is n − #neg(H(ω)). Rigid-body modes (0 Hz) count for any f > 0.
        """
        f = float(f_hz)
        if not f > 0:
            return 0
        if math.isinf(f):
            return self.n_massive
        omega = 2 * math.pi * f
        for k in range(4):  # nudge off an exact eigenvalue / zero pivot
            neg = _neg_pivots(self._H_scaled(omega * (1 + 1e-12 * k * (k + 1))))
            if neg is not None:
                return self.n - neg
        if self.n + self.n_l <= 3000:
            from scipy.linalg import eigvalsh

            return self.n - int(np.count_nonzero(eigvalsh(self._H_scaled(omega).toarray()) < 0))
        raise AnalyzerError(f"inertia count failed at {f:.6g} Hz")

    def _H_scaled(self, omega: float) -> sp.csc_matrix:
        """S·H(ω)·S with S diagonal, S_ii = |H_ii|^-½ (the column norm^-½ where H_ii = 0,
        i.e. on massless DOFs): a congruence, so the inertia is H's.

        H(ω)'s diagonal is ω on the inductor block and ω·m on the DOFs. With m ~ 1e-9 F
        and ω ~ 1e6 rad/s the identity block outweighs the mass block a millionfold, and
        rounding (ε·‖H‖) in the LDLᵀ, or in eigvalsh, swamps the eigenvalue of H that
        changes sign at a resonance until ω is ~1e-8…1e-4 (relative) away from it:
        counts on the wrong side of a mode, a band edge dropping it (issue 17, item 4).
        Likewise the masses or inductances of one network spread over many decades (a
        random beam whose frequencies span 1e6 lost its lowest modes). Scaled, every
        diagonal entry is ±1 and the counts are right to ~1e-13 of a mode.
        """
        H = self._H(omega)
        d = np.abs(H.diagonal())
        zero = d == 0
        if zero.any():
            col = np.sqrt(np.asarray(H.multiply(H).sum(axis=0)).ravel())
            d[zero] = col[zero]
        d[d == 0] = 1.0
        s = sp.diags(1.0 / np.sqrt(d))
        return (s @ H @ s).tocsc()

    def zero_mode_count(self) -> int:
        """Number of zero eigenvalues of K − ω²M (rigid-body modes): n − rank(G).

        Decided by structure where it can be (structural rank ≥ rank, so a structural
        deficit is exact: a free beam's G has n − 2 rows), else by an inertia count of
        the first-order form at ω0 = 1e-11·√λ_max: H(ω0)'s eigenvalue along a null vector
        of G is ~ω0·m against rounding ~ε·‖G‖ ~ 1e-16·√λ_max (a margin of 1e5), and an
        elastic mode is counted as zero only if λ < 1e-22·λ_max. Not an LU of K, whose
        exact-zero pivot (or not) is decided by rounding, i.e. by the BLAS kernel.
        """
        from scipy.sparse.csgraph import structural_rank

        if self.n == 0:
            return 0
        G = self.G
        rank = G.shape[0] if G.shape[0] < self.n else structural_rank(G.tocsr())
        if rank < self.n:
            return self.n - int(rank)
        omega0 = 1e-11 * math.sqrt(lambda_upper(self))
        return self.count_below(omega0 / (2 * math.pi))

    # ---- eigen -------------------------------------------------------------------------
    def eigenpairs(self, fmin_hz: float, fmax_hz: float, *,
                   counts: tuple[int, int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Eigenpairs of K − ω²M with frequency in ``[fmin_hz, fmax_hz)`` (Hz), ascending.

        Returns ``(λ (k,) rad²/s², Q (n, k))``, Q's columns M-orthonormal. The number found
        is checked against :meth:`count_below` at both ends (``last_certificate``; a
        mismatch is a RuntimeWarning); ``counts``: those two counts, when the caller has
        them already. :meth:`residual_norms` of the returned pair comes free where the
        route computed the residuals (inverse iteration).
        """
        self._last_residuals = None
        if not fmax_hz >= fmin_hz:
            raise ValueError(f"need fmin <= fmax, got {fmin_hz!r}, {fmax_hz!r}")
        lo = (2 * math.pi * max(fmin_hz, 0.0)) ** 2
        if counts is None:
            counts = (self.count_below(fmin_hz), self.count_below(fmax_hz))
        c_lo, c_hi = counts
        expected = c_hi - c_lo
        if expected == 0:
            self.last_certificate = (0, 0)
            return np.zeros(0), np.zeros((self.n, 0))
        hi = (2 * math.pi * fmax_hz) ** 2 if math.isfinite(fmax_hz) else math.inf
        if self.n <= DENSE_EIG_N:
            lam, Q = dense_modes(self)
            keep = (lam >= lo) & (lam < hi)
            lam, Q = lam[keep], Q[:, keep]
        elif self.n <= DENSE_ALL_N and expected >= DENSE_ALL_FRACTION * self.n_massive:
            lam, Q, res = dense_with_sliced_bottom(self, lo, hi, c_lo, c_hi)
            self._last_residuals = (lam, Q, res)
        else:
            if not math.isfinite(hi):
                hi = lambda_upper(self)
            lam, Q = slice_spectrum(self, lo, hi, c_lo, c_hi, True, depth=0)
            o = np.argsort(lam)
            lam, Q = lam[o], Q[:, o]
        self.last_certificate = (lam.size, expected)
        if lam.size != expected:
            warnings.warn(
                f"eigenvalue count {lam.size} differs from the inertia count {expected} "
                f"in [{fmin_hz:g}, {fmax_hz:g}) Hz (an eigenvalue at a band edge?)",
                RuntimeWarning, stacklevel=2,
            )
        return lam, Q

    def residual_norms(self, lam: np.ndarray, Q: np.ndarray) -> np.ndarray:
        """``‖(K − λ_j·M)·q_j‖ / ‖q_j‖`` for eigenpairs (λ (k,), Q (n, k)): (k,).

        Through the factor (K·q = Gᵀ·(G·q)); for the arrays the last :meth:`eigenpairs`
        returned, the values its route computed on the way where it did (inverse
        iteration: from row blocks of K̂ = D·K·D).
        """
        k = lam.size
        res = np.full(k, np.nan)
        last = self._last_residuals
        if last is not None and last[0] is lam and last[1] is Q:
            res[:] = last[2]
        todo = np.flatnonzero(np.isnan(res))
        if todo.size:
            X = Q[:, todo]
            R = np.asarray(self.G.T @ np.asarray(self.G @ X))
            if self.m_diagonal:
                R -= self.M.diagonal()[:, None] * X * lam[todo][None, :]
            else:
                R -= np.asarray(self.M @ X) * lam[todo][None, :]
            with np.errstate(divide="ignore", invalid="ignore"):
                res[todo] = np.sqrt(np.einsum("ij,ij->j", R, R) / np.einsum("ij,ij->j", X, X))
        return res

    def eigen(self, fmin_hz: float, fmax_hz: float, *, vectors: bool = True,
              normalize: str = "max") -> tuple[np.ndarray, np.ndarray | None]:
        """All natural frequencies in ``[fmin_hz, fmax_hz)`` (Hz) and their node shapes.

        Returns ``(freq_hz (k,), node_shapes (k, n_nodes))``, ascending. A node shape is
        the real vector T·q; the node voltages of the mode are jω·T·q, i.e. ∝ T·q.
        ``normalize="max"``: each row scaled to max |entry| = 1, largest entry positive;
        ``"mass"``: qᵀMq = 1 (shapes in V·s per √F). Rigid-body modes come out at
        (numerically) 0 Hz. Completeness: the number found is checked against
        :meth:`count_below` at both ends (stored in ``last_certificate``).
        """
        if normalize not in ("max", "mass"):
            raise ValueError(f"normalize must be 'max' or 'mass', got {normalize!r}")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            lam, Q = self.eigenpairs(fmin_hz, fmax_hz)
        found, expected = self.last_certificate
        if found != expected:
            warnings.warn(
                f"eigenvalue count {found} differs from the inertia count {expected} "
                f"in [{fmin_hz:g}, {fmax_hz:g}) Hz (an eigenvalue at a band edge?)",
                RuntimeWarning, stacklevel=2,
            )
        freq = np.sqrt(np.maximum(lam, 0.0)) / (2 * math.pi)
        if not vectors:
            return freq, None
        shapes = np.asarray((self.T @ Q).T) if Q.size else np.zeros((0, len(self.nodes)))
        if normalize == "max":
            idx = np.argmax(np.abs(shapes), axis=1)
            peak = shapes[np.arange(shapes.shape[0]), idx]
            peak[peak == 0] = 1.0
            shapes = shapes / peak[:, None]
        return freq, shapes

    # ---- sweep -------------------------------------------------------------------------
    def sweep(self, freq_hz: np.ndarray, probes: list[str] | None = None,
              method: str = "auto") -> np.ndarray:
        """Node voltages (V) driven by the circuit's own current sources.

        v(ω) = jω·T·(K − ω²M)⁻¹·Tᵀ·i at each frequency of ``freq_hz`` (F,) Hz.
        Returns (F, P) complex for ``probes`` (node names; default every node, in
        ``nodes`` order). ``method``: ``"direct"`` solves H(ω) at each point (LAPACK
        banded LU, or one batched dense solve for small circuits), ``"modal"``
        superposes the full set of modes (exact, O(F·modes·P); checked against direct
        solves at three of its points, and replaced by ``"direct"`` if any is off by
        more than :data:`MODAL_CHECK_RTOL`), ``"split"`` the modes
        near the band plus an interpolated remainder (:mod:`.modal`; it falls
        back to direct when it would not pay or does not verify), ``"auto"`` picks
        modal for long sweeps of small circuits, split for long sweeps of big ones.
        ``last_sweep_method`` records what ran.
        """
        f = np.atleast_1d(np.asarray(freq_hz, dtype=float))
        omega = 2 * math.pi * f
        Tp = probe_matrix(self, probes)
        out = np.zeros((f.size, Tp.shape[0]), dtype=complex)
        if f.size == 0:
            return out
        if np.any(omega < 0) or not np.all(np.isfinite(omega)):
            raise ValueError("frequencies must be finite and >= 0")
        dc = omega == 0
        if dc.any():
            check_dc(self)  # v = jω·x = 0 when K is nonsingular
        ac = ~dc
        if method not in ("auto", "direct", "modal", "split"):
            raise ValueError(f"method must be 'auto', 'direct', 'modal' or 'split', got {method!r}")
        if method == "auto":
            if self.n <= MODAL_N and f.size >= MODAL_POINTS_PER_DOF * self.n:
                method = "modal"
            elif self.n + self.n_l > DENSE_SWEEP_N and f.size >= SPLIT_MIN_POINTS:
                method = "split"
            else:
                method = "direct"
        self.last_sweep_method = method
        if self.n == 0:  # every node held at 0 V by the constraints: v = jω·T·q = 0
            return out
        if method == "split":
            from .modal import split_sweep

            w = omega[ac]
            q = split_sweep(self, w, Tp) if w.size else None
            if q is not None:
                out[ac] = (1j * w)[:, None] * q
                return check_finite(out, f)
            method = self.last_sweep_method = "direct"
        if method == "modal":
            try:
                v = sweep_modal(self, omega[ac], Tp)
            except np.linalg.LinAlgError:
                v = None
            if v is not None and modal_verified(self, omega[ac], v, Tp, MODAL_CHECK_RTOL):
                out[ac] = v
                return check_finite(out, f)
            method = self.last_sweep_method = "direct"
        out[ac] = sweep_direct(self, omega[ac], Tp)
        return check_finite(out, f)

    def solve(self, omega: np.ndarray, f: np.ndarray) -> np.ndarray:
        """DOF response q = (K − ω²M)⁻¹·f at each ω of ``omega`` (F,) rad/s, all > 0.

        ``f`` (n,) DOF forces (A, real or complex); returns (F, n), solved through the
        first-order form H(ω) (its accuracy, not K's squared conditioning).
        """
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        return z_rows(self, w, rhs(self, f)) / w[:, None]

    def __repr__(self) -> str:
        return (f"ReciprocalForm(n={self.n}, n_l={self.n_l}, nodes={len(self.nodes)}, "
                f"massless={int(self.massless.sum())}, H bandwidth={self._hbw})")
