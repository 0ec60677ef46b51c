"""Fast path for lossless reciprocal networks: the real symmetric pencil K − ω²M.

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
massless block that is singular (a node held by nothing) or a mass matrix that is
singular without zero rows makes :func:`reciprocal_form` return ``None``.

Conventions: frequencies in Hz on the API (ω = 2πf rad/s inside); arrays over
frequency have frequency as the leading axis.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .circuit import (
    CCCS,
    VCVS,
    Capacitor,
    Circuit,
    Coupling,
    CurrentSource,
    IdealTransformer,
    Inductor,
    VoltageSource,
    canonical_node,
)
from .errors import AnalyzerError, SingularCircuitError

__all__ = ["ReciprocalForm", "reciprocal_form"]

#: relative tolerance for matching the gains of an E/F/0 V transformer triple
_TRIPLE_RTOL = 1e-9
#: below this many DOFs the eigenproblem is solved densely
DENSE_EIG_N = 200
#: up to this many DOFs, a band holding at least DENSE_ALL_FRACTION of the spectrum is
#: solved densely too (one O(n³) LAPACK call beats n/SLICE_MAX shift-invert slices)
DENSE_ALL_N = 6000
DENSE_ALL_FRACTION = 0.25
#: whole-spectrum route, narrow K (half-bandwidth ≤ this) with a diagonal M: eigenvalues
#: by LAPACK's banded solver without vectors, vectors by inverse iteration
BAND_EIG_MAX = 8
#: inverse iteration needs eigenvalues at least this far apart (relative to the largest)
INVIT_GAP_RTOL = 1e-9
#: residual ‖K̂x − σx‖ above this × the largest eigenvalue gets a second iteration
INVIT_RESID_RTOL = 1e-13
#: scratch memory of one batch of the vectorised inverse iteration, bytes
INVIT_BATCH_BYTES = 64 * 2**20
#: row blocks of (rows, k) products sized to stay in cache
_CACHE_BLOCK_BYTES = 2**20
#: dense eigenvalues below this fraction of the largest are refined together by
#: Rayleigh–Ritz through the factor G (forming K loses them to rounding)
LOW_BLOCK_RTOL = 1e-8
#: below this many unknowns of H a sweep is one batched dense solve
DENSE_SWEEP_N = 120
#: modal superposition for sweeps when n <= MODAL_N and points >= MODAL_POINTS_PER_DOF * n
MODAL_N = 200
MODAL_POINTS_PER_DOF = 2
#: sweeps of at least this many points of a big network try the modal split
SPLIT_MIN_POINTS = 200
#: largest half-bandwidth of H for which the LAPACK banded solver is used per point
BAND_MAX = 64
#: at most this many eigenvalues per shift-invert Lanczos run (spectrum slicing)
SLICE_MAX = 32
#: memory budget for one batch of dense (F, N, N) matrices or (F, n) solutions, bytes
_BATCH_BYTES = 64 * 2**20


# --------------------------------------------------------------------------------------
# recognition of the circuit
# --------------------------------------------------------------------------------------
@dataclass
class _Parts:
    """The circuit split into the pieces the reciprocal form is built from."""

    caps: list[Capacitor] = field(default_factory=list)
    inductors: list[Inductor] = field(default_factory=list)
    couplings: list[Coupling] = field(default_factory=list)
    # constraint rows: (name, {node: coefficient}) meaning Σ coeff·φ(node) = 0
    constraints: list[tuple[str, dict[str, float]]] = field(default_factory=list)
    sources: list[CurrentSource] = field(default_factory=list)


def _current_terminals(e) -> tuple[str, ...]:
    """Terminals through which ``e`` carries current (control nodes excluded)."""
    if isinstance(e, IdealTransformer):
        return (e.p1, e.p2, e.s1, e.s2)
    return (e.n1, e.n2)


def _transformer_row(p1: str, p2: str, s1: str, s2: str, n: float) -> dict[str, float]:
    """Constraint V(p1,p2) − n·V(s1,s2) = 0; also the KCL column of the primary current."""
    row: dict[str, float] = {}
    for node, c in ((p1, 1.0), (p2, -1.0), (s1, -n), (s2, n)):
        if node != "0":
            row[node] = row.get(node, 0.0) + c
    if 0.0 in row.values():  # terminals shared with cancelling coefficients
        row = {k: v for k, v in row.items() if v != 0.0}
    return row


def _split(circuit: Circuit) -> _Parts | None:
    """Classify the elements; ``None`` if any is lossy or not reciprocal.

    E sources are accepted only as part of an ``E``/0 V ``V``/``F`` triple that is an
    ideal transformer (the way :mod:`analyzer.spice` exports ``N``): the E source
    is in series with the 0 V source through a node ``mid`` touched by nothing else,
    and the F source drives −ratio × the primary current into the E's control pair.
    """
    parts = _Parts()
    vsrc: dict[str, VoltageSource] = {}
    es: list[VCVS] = []
    fs: list[CCCS] = []
    count: dict[str, int] = {}
    for e in circuit:
        t = type(e)
        if t is Coupling:
            parts.couplings.append(e)
            continue
        for node in _current_terminals(e):
            count[node] = count.get(node, 0) + 1
        if t is Capacitor:
            parts.caps.append(e)
        elif t is Inductor:
            parts.inductors.append(e)
        elif t is IdealTransformer:
            parts.constraints.append((e.name, _transformer_row(e.p1, e.p2, e.s1, e.s2, e.ratio)))
        elif t is CurrentSource:
            parts.sources.append(e)
        elif t is VoltageSource:
            if e.phasor != 0:
                return None  # a voltage drive: not handled by the fast path
            vsrc[e.key] = e
        elif t is VCVS:
            es.append(e)
        elif t is CCCS:
            fs.append(e)
        else:  # resistors, G, H, anything unknown
            return None

    sensed: dict[str, int] = {}
    for f in fs:
        sensed[f.vsense.lower()] = sensed.get(f.vsense.lower(), 0) + 1
    used_e: set[str] = set()
    by_node: dict[str, list[VCVS]] = {}  # E sources by output node (a linear search)
    for e in es:
        for nd in {e.n1, e.n2}:
            by_node.setdefault(nd, []).append(e)
    for f in fs:
        v = vsrc.get(f.vsense.lower())
        if v is None or sensed[v.key] != 1 or v.n1 == v.n2:
            return None
        match = None
        near = {id(e): e for nd in (v.n1, v.n2) if nd != "0" for e in by_node.get(nd, ())}
        for e in near.values():
            if e.key in used_e or e.n1 == e.n2 or e.nc1 == e.nc2:
                continue
            for mid in {e.n1, e.n2} & {v.n1, v.n2}:
                if mid == "0" or count.get(mid, 0) != 2:
                    continue
                # s: I_E = s·I_V through the series pair (both currents flow n1 → n2)
                s = 1.0 if (mid == e.n2) == (mid == v.n1) else -1.0
                if (f.n1, f.n2) == (e.nc1, e.nc2):
                    want = -e.gain
                elif (f.n1, f.n2) == (e.nc2, e.nc1):
                    want = e.gain
                else:
                    continue
                if abs(f.gain * s - want) <= _TRIPLE_RTOL * abs(e.gain):
                    match = e
                    break
            if match is not None:
                break
        if match is None:
            return None
        used_e.add(match.key)
        # the E becomes the transformer constraint; its branch current carries the
        # secondary current −ratio·I_E that the F source delivers
        parts.constraints.append(
            (match.name, _transformer_row(match.n1, match.n2, match.nc1, match.nc2, match.gain))
        )
    if len(used_e) != len(es):
        return None  # an E that is not half of a transformer
    for v in vsrc.values():  # 0 V sources (sensing or not) are shorts
        row: dict[str, float] = {}
        for node, c in ((v.n1, 1.0), (v.n2, -1.0)):
            if node != "0":
                row[node] = row.get(node, 0.0) + c
        parts.constraints.append((v.name, row))
    return parts


# --------------------------------------------------------------------------------------
# elimination of the constraints
# --------------------------------------------------------------------------------------
#: set by :func:`_choose_pivots` when a level had no private node (B_P not triangular)
_CYCLE_SEEN = [False]


def _choose_pivots(rows: list[dict[int, float]], n_nodes: int, has_mass: np.ndarray,
                   degree: np.ndarray) -> list[int] | None:
    """One pivot node per constraint row, chosen level by level so B_P is triangular.

    Level 1 takes every row that owns a *private* node (one that occurs in no other
    row); eliminating it creates no dependency between rows. Later levels repeat this
    among the rows left, so a row's expression only refers to pivots of later levels
    (back substitution). Among a row's private nodes a massless one is preferred (M
    stays diagonal), then one touching fewer elements (less fill), then the largest
    coefficient. A level with no private node at all (a cycle) takes one row and the
    node in fewest rows. Returns the pivot of each row (same order as ``rows``).
    """
    m = len(rows)
    cnt = np.zeros(n_nodes, dtype=int)
    for row in rows:
        for j in row:
            cnt[j] += 1
    alive = list(range(m))
    chosen = np.zeros(n_nodes, bool)
    pivot = [-1] * m
    while alive:
        picks = []
        for r in alive:
            cands = [j for j in rows[r] if cnt[j] == 1 and not chosen[j]]
            if cands:
                j = min(cands, key=lambda j: (bool(has_mass[j]), degree[j], -abs(rows[r][j])))
                picks.append((r, j))
        if not picks:  # a cycle: no row owns a private node
            _CYCLE_SEEN[0] = True
            r = min(alive, key=lambda r: len(rows[r]))
            cands = [j for j in rows[r] if not chosen[j]]
            if not cands:
                return None
            picks = [(r, min(cands, key=lambda j: (cnt[j], bool(has_mass[j]), -abs(rows[r][j]))))]
        done = set()
        for r, j in picks:
            pivot[r] = j
            chosen[j] = True
            done.add(r)
            for k in rows[r]:
                cnt[k] -= 1
        alive = [r for r in alive if r not in done]
    return pivot


def _null_basis(Bt: sp.csr_matrix, pivot: list[int], n_nodes: int) -> tuple[sp.csr_matrix, np.ndarray] | None:
    """Sparse T (n_nodes, n_free) with Bᵀ·T = 0, and the free node indices.

    φ_P = X·φ_F with X = −B_P⁻¹·B_F. With the pivot order of :func:`_choose_pivots`
    B_P is a permuted triangular matrix, so the fixed-point iteration
    X ← D⁻¹·(−B_F − N·X) (D its diagonal, N the rest) is exact after as many sweeps
    as the dependency chain is long; a general sparse solve is the fallback.
    """
    m = Bt.shape[0]
    P = np.asarray(pivot)
    free = np.setdiff1d(np.arange(n_nodes), P)
    Bp = Bt[:, P].tocsr()
    Bf = Bt[:, free].tocsr()
    d = Bp.diagonal()
    if np.any(d == 0):
        return None
    Dinv = sp.diags(1.0 / d)
    N = (Bp - sp.diags(d)).tocsr()
    N.eliminate_zeros()
    X = (-(Dinv @ Bf)).tocsr()
    if N.nnz:
        rhs = X
        for _ in range(64):
            Xn = (rhs - Dinv @ (N @ X)).tocsr()
            Xn.eliminate_zeros()
            diff = Xn - X
            X = Xn
            if diff.nnz == 0 or not np.any(diff.data):
                break
        else:
            from scipy.sparse.linalg import splu

            try:
                lu = splu(Bp.tocsc())
            except RuntimeError:
                return None
            if m * free.size > 2e7:
                return None
            X = sp.csr_matrix(lu.solve(-Bf.toarray()))
            X.data[np.abs(X.data) < 1e-15 * max(1.0, np.abs(X.data).max(initial=0))] = 0
            X.eliminate_zeros()
    Tc = sp.vstack([X, sp.identity(free.size, format="csr")]).tocoo()
    rows_map = np.concatenate([P, free])
    T = sp.csr_matrix((Tc.data, (rows_map[Tc.row], Tc.col)), shape=(n_nodes, free.size))
    return T, free


def _inductance_factor(parts: _Parts, node_index: dict[str, int], n_nodes: int) -> sp.csr_matrix | None:
    """G_node = R⁻¹·A_Lᵀ with L = R·Rᵀ (Cholesky of the inductance matrix), (n_L, n_nodes).

    Γ = A_L·L⁻¹·A_Lᵀ = G_nodeᵀ·G_node. ``None`` when L is not positive definite
    (|k| = 1 or an inconsistent set of couplings).
    """
    inds = parts.inductors
    nl = len(inds)
    idx = {e.key: k for k, e in enumerate(inds)}
    r, c, v = [], [], []
    for k, e in enumerate(inds):
        for node, s in ((e.n1, 1.0), (e.n2, -1.0)):
            if node != "0":
                r.append(k)
                c.append(node_index[node])
                v.append(s)
    At = sp.csr_matrix((v, (r, c)), shape=(nl, n_nodes))  # A_Lᵀ; repeated entries add up
    Lval = np.array([e.value for e in inds], dtype=float)
    if not parts.couplings:
        return (sp.diags(1.0 / np.sqrt(Lval)) @ At).tocsr()
    # coupled groups: connected components of the coupling graph
    from scipy.sparse.csgraph import connected_components

    ci = [idx[k.inductor1.lower()] for k in parts.couplings]
    cj = [idx[k.inductor2.lower()] for k in parts.couplings]
    mv = [k.mutual for k in parts.couplings]
    Lm = sp.csr_matrix((mv, (ci, cj)), shape=(nl, nl))
    Lm = (Lm + Lm.T + sp.diags(Lval)).tocsr()
    ncomp, label = connected_components(Lm, directed=False)
    order = np.argsort(label, kind="stable")
    bounds = np.searchsorted(label[order], np.arange(ncomp + 1))
    ri, rj, rv = [], [], []
    for g in range(ncomp):
        members = order[bounds[g]:bounds[g + 1]]
        if members.size == 1:
            k = members[0]
            ri.append(k)
            rj.append(k)
            rv.append(1.0 / math.sqrt(Lval[k]))
            continue
        blk = Lm[members][:, members].toarray()
        try:
            R = np.linalg.cholesky(blk)
        except np.linalg.LinAlgError:
            return None
        if np.min(np.abs(np.diag(R))) <= 1e-12 * np.max(np.abs(np.diag(R))):
            return None
        Rinv = np.linalg.inv(R)
        a, b = np.meshgrid(members, members, indexing="ij")
        ri.extend(a.ravel())
        rj.extend(b.ravel())
        rv.extend(Rinv.ravel())
    Rinv = sp.csr_matrix((rv, (ri, rj)), shape=(nl, nl))
    return (Rinv @ At).tocsr()


def _symmetric_band(A: sp.spmatrix) -> int:
    A = A.tocoo()
    return int(np.max(np.abs(A.row - A.col), initial=0))


def _neg_pivots(A: sp.spmatrix) -> int | None:
    """Negative eigenvalue count of symmetric ``A`` by an LDLᵀ without pivoting.

    Sylvester's law of inertia: the signs of the pivots of A = L·D·Lᵀ are the signs
    of A's eigenvalues. SuperLU is run in natural order with diagonal pivots only, so
    its U has D on the diagonal; ``None`` when it had to pivot off the diagonal or a
    pivot is exactly zero (A singular).
    """
    from scipy.sparse.linalg import splu

    n = A.shape[0]
    if n == 0:
        return 0
    try:
        lu = splu(sp.csc_matrix(A), permc_spec="NATURAL", diag_pivot_thresh=0.0,
                  options=dict(SymmetricMode=True))
    except RuntimeError:
        return None
    ident = np.arange(n)
    if not (np.array_equal(lu.perm_r, ident) and np.array_equal(lu.perm_c, ident)):
        return None
    d = lu.U.diagonal()
    if np.any(d == 0) or not np.all(np.isfinite(d)):
        return None
    return int(np.count_nonzero(d < 0))


def _band_storage(A: sp.spmatrix, bw: int) -> np.ndarray:
    """LAPACK general-band storage for ?gbsv with kl = ku = bw: (3·bw + 1, N)."""
    A = A.tocoo()
    ab = np.zeros((3 * bw + 1, A.shape[0]))
    np.add.at(ab, (2 * bw + A.row - A.col, A.col), A.data)
    return ab


def _row_blocks(A: sp.spmatrix, rows: int) -> list[tuple[int, sp.csr_matrix]]:
    """``A`` as CSR row blocks of ``rows`` rows each: ``[(first row, block), ...]``."""
    A = A.tocsr()
    return [(r0, A[r0:r0 + rows]) for r0 in range(0, A.shape[0], max(rows, 1))]


def _block_rows(k: int) -> int:
    """Rows per block so that a (rows, k) float block stays in cache (~1 MB)."""
    return max(8, _CACHE_BLOCK_BYTES // (8 * max(k, 1)))


def col_sq_norms(A: sp.spmatrix, Q: np.ndarray) -> np.ndarray:
    """``‖A·q_j‖²`` for every column q_j of ``Q`` (n, k), without forming A·Q: (k,)."""
    k = Q.shape[1]
    out = np.zeros(k)
    if k == 0 or A.shape[0] == 0:
        return out
    Q = np.ascontiguousarray(Q)
    for _, B in _row_blocks(A, _block_rows(k)):
        P = B @ Q
        out += np.einsum("ij,ij->j", P, P)
    return out


def quadratic_norms(A: sp.spmatrix, Q: np.ndarray) -> np.ndarray:
    """``q_jᵀ·A·q_j`` for every column of ``Q`` (n, k), A symmetric sparse: (k,).

    In cache-sized row blocks, the (n, k) product A·Q never formed: for a narrow band
    Σ_p (2 − δ_p0)·a_pᵀ·(Q[p:] ∘ Q[:−p]) over the diagonals a_p, else CSR row blocks.
    """
    n, k = Q.shape
    out = np.zeros(k)
    if k == 0 or n == 0:
        return out
    Q = np.ascontiguousarray(Q)
    rows = _block_rows(k)
    bw = _symmetric_band(A)
    if bw > BAND_EIG_MAX:
        for r0, B in _row_blocks(A, rows):
            out += np.einsum("ij,ij->j", np.asarray(B @ Q), Q[r0:r0 + rows])
        return out
    A = A.tocsr()
    diags = [(1.0 if p == 0 else 2.0) * A.diagonal(-p) for p in range(bw + 1)]
    T = np.empty((min(rows, n), k))
    for r0 in range(0, n, rows):
        r1 = min(n, r0 + rows)
        for p, a in enumerate(diags):
            e = min(r1, n - p)
            if e > r0:
                Tb = T[:e - r0]
                np.multiply(Q[r0 + p:e + p], Q[r0:e], out=Tb)
                out += a[r0:e] @ Tb
    return out


def _shifted_ldl_solve(sym: np.ndarray, shifts: np.ndarray, rhs: np.ndarray | None,
                       out: np.ndarray) -> np.ndarray:
    """Solve ``(A − σ_j·I)·x_j = r_j`` for every shift σ_j at once, A symmetric banded.

    ``sym`` (bw + 1, n): ``sym[p, i] = A[i + p, i]``; ``shifts`` (k,); ``rhs`` (n,) shared
    by every shift, (n, k), or None: then ``Lᵀ·x = e_{n−1}``, i.e. x ∝ (A − σI)⁻¹·e_{n−1}
    (the right-hand side that makes the forward substitution trivial, x_{n−1} = 1);
    ``out`` (n, k) receives X (a view whose rows are contiguous is fine).

    An LDLᵀ without pivoting, one row at a time, each step a few numpy operations
    across all the shifts (instead of one LAPACK band LU per shift, whose cost is the
    per-column BLAS calls). Without pivoting a small pivot can spoil a solution (a
    zero one gives inf/nan): the caller checks every residual.
    """
    bw = sym.shape[0] - 1
    n, k = sym.shape[1], shifts.size
    s = shifts
    sy = [row.tolist() for row in sym]
    X = list(out)  # row views, made once
    U0, L, tmp = np.empty(k), np.empty(k), np.empty(k)
    mul, sub, div = np.multiply, np.subtract, np.divide
    if rhs is None:
        # factor only, keeping nl[t][j] = −L[j + t, j] (bw (n, k) arrays, the first one in
        # ``out`` itself: its row i is read just before x_i is written there); U and 1/D
        # in rings of bw + 1 rows
        nl = [None, X] + [list(np.empty((n, k))) for _ in range(1, bw)]
        ring = bw + 1
        iD = [np.empty(k) for _ in range(ring)]
        nu = [None] + [[np.empty(k) for _ in range(ring)] for _ in range(1, bw)]  # −U[i, i + p]
        if bw == 2:  # the usual case (a beam), written out: 10 + 3 operations per row
            a, b, c = sy
            nl1, nl2, nu1 = nl[1], nl[2], nu[1]
            for i in range(n):
                if i >= 2:  # row i − 2: −L = −c_{i−2}/D_{i−2}
                    j = i - 2
                    cj = c[j]
                    mul(iD[j % 3], -cj, out=nl2[j])
                    mul(nl2[j], cj, out=U0)
                    U0 += a[i]
                    U0 -= s
                else:
                    sub(a[i], s, out=U0)
                if i >= 1:  # row i − 1: −L = −U_{i−1,i}/D_{i−1}
                    j = i - 1
                    Uj = nu1[j % 3]
                    mul(Uj, iD[j % 3], out=nl1[j])
                    mul(nl1[j], Uj, out=tmp)
                    U0 -= tmp
                    if i < n - 1:
                        Ui = nu1[i % 3]
                        mul(nl1[j], -c[j], out=Ui)
                        Ui -= b[i]
                elif n > 1:
                    nu1[0].fill(-b[0])
                div(1.0, U0, out=iD[i % 3])
        else:
            for i in range(n):
                sub(sy[0][i], s, out=U0)
                for p in range(1, bw):
                    if i + p < n:
                        nu[p][i % ring].fill(-sy[p][i])
                for t in range(min(bw, i), 0, -1):  # eliminate with row j = i − t
                    j = i - t
                    if t == bw:
                        mul(iD[j % ring], -sy[bw][j], out=nl[t][j])
                    else:
                        mul(nu[t][j % ring], iD[j % ring], out=nl[t][j])
                    Lj = nl[t][j]
                    for p in range(0, bw - t + 1):  # U[i, i + p] −= L·U[j, i + p]
                        q = p + t
                        if p > 0 and i + p >= n:
                            break
                        if q == bw:
                            mul(Lj, -sy[bw][j], out=tmp)  # (−L)(−U)
                        else:
                            mul(Lj, nu[q][j % ring], out=tmp)
                        if p == 0:
                            U0 -= tmp
                        else:
                            nu[p][i % ring] += tmp
                div(1.0, U0, out=iD[i % ring])
        X[n - 1].fill(1.0)
        for i in range(n - 2, -1, -1):
            Xi = X[i]  # holds −L[i + 1, i]
            Xi *= X[i + 1]
            for t in range(2, min(bw, n - 1 - i) + 1):
                mul(nl[t][i], X[i + t], out=tmp)
                Xi += tmp
        return out
    shared = rhs.ndim == 1
    r = rhs.tolist() if shared else rhs
    iD_a = np.empty((n, k))  # 1 / D_i
    U_a = [np.empty((n, k)) for _ in range(1, bw)]  # U_a[p - 1][i] = U[i, i + p], 0 < p < bw
    iD = list(iD_a)
    U = [None] + [list(u) for u in U_a]
    if bw == 2:  # written out: 14 + 5 operations per row
        a, b, c = sy
        U1 = U[1]
        for i in range(n):
            Xi = X[i]
            if i >= 2:  # row i − 2: L = c_{i−2}/D_{i−2}
                cj = c[i - 2]
                mul(iD[i - 2], cj, out=L)
                mul(L, cj, out=U0)
                U0 += s
                sub(a[i], U0, out=U0)
                mul(L, X[i - 2], out=tmp)
                sub(r[i], tmp, out=Xi)
            else:
                sub(a[i], s, out=U0)
                Xi[...] = r[i]
            if i >= 1:  # row i − 1: L = U_{i−1,i}/D_{i−1}
                Uj = U1[i - 1]
                mul(Uj, iD[i - 1], out=L)
                mul(L, Uj, out=tmp)
                U0 -= tmp
                mul(L, X[i - 1], out=tmp)
                Xi -= tmp
                if i < n - 1:
                    mul(L, c[i - 1], out=tmp)
                    sub(b[i], tmp, out=U1[i])
            elif n > 1:
                U1[0].fill(b[0])
            div(1.0, U0, out=iD[i])
        X[n - 1] *= iD[n - 1]
        for i in range(n - 2, -1, -1):
            Xi = X[i]
            mul(U1[i], X[i + 1], out=tmp)
            Xi -= tmp
            if i + 2 < n:
                mul(X[i + 2], c[i], out=tmp)
                Xi -= tmp
            Xi *= iD[i]
        return out
    for i in range(n):
        Xi = X[i]
        sub(sy[0][i], s, out=U0)
        Xi[...] = r[i]
        for p in range(1, bw):
            if i + p < n:
                U[p][i].fill(sy[p][i])
        for t in range(min(bw, i), 0, -1):  # eliminate with row j = i − t
            j = i - t
            if t == bw:
                mul(iD[j], sy[bw][j], out=L)
            else:
                mul(U[t][j], iD[j], out=L)
            for p in range(0, bw - t + 1):  # U[i, i + p] −= L·U[j, i + p]
                q = p + t
                if p > 0 and i + p >= n:
                    break
                if q == bw:
                    mul(L, sy[bw][j], out=tmp)
                else:
                    mul(L, U[q][j], out=tmp)
                if p == 0:
                    U0 -= tmp
                else:
                    U[p][i] -= tmp
            mul(L, X[j], out=tmp)
            Xi -= tmp
        div(1.0, U0, out=iD[i])
    for i in range(n - 1, -1, -1):
        Xi = X[i]
        for p in range(1, min(bw, n - 1 - i) + 1):
            if p == bw:
                mul(X[i + p], sy[bw][i], out=tmp)
            else:
                mul(U[p][i], X[i + p], out=tmp)
            Xi -= tmp
        Xi *= iD[i]
    return out


# --------------------------------------------------------------------------------------
# the form
# --------------------------------------------------------------------------------------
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
            neg = _neg_pivots(self._H(omega * (1 + 1e-12 * k * (k + 1))))
            if neg is not None:
                return self.n - neg
        if self.n + self.n_l <= 3000:
            from scipy.linalg import eigvalsh

            return self.n - int(np.count_nonzero(eigvalsh(self._H(omega).toarray()) < 0))
        raise AnalyzerError(f"inertia count failed at {f:.6g} Hz")

    def _lambda_upper(self) -> float:
        """An ω² above every finite eigenvalue (found by doubling with counts)."""
        d = self.M.diagonal()
        kd = self.K.diagonal()
        mass = d > 0
        lam = float(np.max(kd[mass] / d[mass], initial=1.0)) if mass.any() else 1.0
        lam = max(lam, 1e-300)
        for _ in range(200):
            if self.count_below(math.sqrt(lam) / (2 * math.pi)) >= self.n_massive:
                return lam
            lam *= 4.0
        raise AnalyzerError("could not bound the spectrum")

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
            lam, Q = self._dense_modes()
            keep = (lam >= lo) & (lam < hi)
            lam, Q = lam[keep], Q[:, keep]
        elif self.n <= DENSE_ALL_N and expected >= DENSE_ALL_FRACTION * self.n_massive:
            lam, Q, res = self._dense_with_sliced_bottom(lo, hi, c_lo, c_hi)
            self._last_residuals = (lam, Q, res)
        else:
            if not math.isfinite(hi):
                hi = self._lambda_upper()
            lam, Q = self._slice(lo, hi, c_lo, c_hi, True, depth=0)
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

    def _dense_with_sliced_bottom(self, lo: float, hi: float, c_lo: int, c_hi: int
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
        banded = self._banded_scaled_k()
        if banded is not None:
            lamD = self._banded_values(banded)
            QD = None
        else:
            lamD, QD = self._dense_modes()
        top = float(lamD[-1]) if lamD.size else 0.0
        j = int(np.searchsorted(lamD, LOW_BLOCK_RTOL * top))  # lamD[:j] below the threshold
        while j < lamD.size and lamD[j] <= 0:
            j += 1
        if j >= lamD.size or lamD[j] >= hi or j == 0:
            if QD is None:
                lamD, QD = self._dense_modes()
            keep = (lamD >= lo) & (lamD < hi)
            return lamD[keep], QD[:, keep], np.full(int(keep.sum()), np.nan)
        cut = math.sqrt(lamD[j - 1] * lamD[j]) if lamD[j - 1] > 0 else 0.5 * lamD[j]
        lead = (np.zeros(0), np.zeros((self.n, 0)))
        if cut > lo:
            c_cut = self.count_below(math.sqrt(cut) / (2 * math.pi))
            lamL, QL = self._slice(lo, cut, c_lo, c_cut, True, depth=0)
            o = np.argsort(lamL)
            lead = (lamL[o], QL[:, o])
        a = int(np.searchsorted(lamD, max(lo, cut)))
        b = int(np.searchsorted(lamD, hi))
        if QD is None:
            # the bottom goes in front of the inverse iteration's columns (no copy after)
            out = self._inverse_iteration(banded, lamD[a:b], lead=lead)
            if out is not None:
                return out
            lamD, QD = self._dense_modes()  # a cluster: the dense solver's orthogonal vectors
            a = int(np.searchsorted(lamD, max(lo, cut)))
            b = int(np.searchsorted(lamD, hi))
        lam = np.concatenate([lead[0], lamD[a:b]])
        return lam, np.hstack([lead[1], QD[:, a:b]]), np.full(lam.size, np.nan)

    def _banded_scaled_k(self):
        """``(K̂ in LAPACK symmetric-band storage, in general-band storage, bandwidth,
        D = M^-1/2, K̂ as CSR)`` for a diagonal, nonsingular M and a narrow K; else None."""
        if not self.m_diagonal or self.massless.any() or self.n < 2:
            return None
        bw = _symmetric_band(self.K)
        if bw > BAND_EIG_MAX:
            return None
        d = 1.0 / np.sqrt(self.M.diagonal())
        Kh = (sp.diags(d) @ self.K @ sp.diags(d)).tocsr()
        n = self.n
        upper = np.zeros((bw + 1, n))
        for k in range(bw + 1):
            upper[bw - k, k:] = Kh.diagonal(k)
        return upper, _band_storage(Kh, bw), bw, d, Kh

    def _banded_values(self, banded) -> np.ndarray:
        """Every eigenvalue of K̂ (ascending), O(n²·bw) without vectors."""
        from scipy.linalg import eig_banded

        return eig_banded(banded[0], eigvals_only=True, check_finite=False)

    def _inverse_iteration(self, banded, shifts: np.ndarray, lead=None):
        """Eigenpairs at the eigenvalues ``shifts`` of K̂ by inverse iteration, O(n·bw²) each.

        All shifts at once by :func:`_shifted_ldl_solve` (an LDLᵀ of K̂ − σ·I without
        pivoting, vectorised over the shifts, started from the last unit vector), then
        λ = ‖Ĝ·x‖² (Rayleigh quotient through the factor) and every residual
        ‖K̂x − σx‖ from row blocks of K̂. A vector whose residual is not at rounding
        level gets a second pass (from itself); one that still fails, or whose
        factorisation broke down, is computed by pivoted band LUs (LAPACK ?gbsv, two
        passes from a fixed random start). ``lead = (λ, Q)``: eigenpairs found
        otherwise, put first in the result as they are. Returns ``(λ (k,), Q (n, k),
        res (k,))``, Q M-orthonormal and ``res = ‖(K − λM)q‖/‖q‖``, or None when two
        shifts are too close for vectors computed independently to be orthogonal (the
        caller goes dense).
        """
        _, gb, bw, d, Kh = banded
        k, n = shifts.size, self.n
        if lead is None:
            lead = (np.zeros(0), np.zeros((n, 0)))
        j0 = lead[0].size  # columns of X before the shifts' ones
        if k > 1 and float(np.min(np.diff(shifts))) <= INVIT_GAP_RTOL * max(
                float(np.max(np.abs(shifts))), 1e-300):
            return None
        sym = np.ascontiguousarray(gb[2 * bw:])  # sym[p, i] = K̂[i + p, i]
        X = np.empty((n, j0 + k))  # one vector per column, row-major (for the sparse products)
        X[:, :j0] = lead[1] / d[:, None]
        if k == 0:
            with np.errstate(all="ignore"):
                _, res, _ = self._invit_finish(X, Kh, d, lead[0].copy(), j0)
            return lead[0].copy(), X, res
        scale = max(float(np.max(np.abs(shifts))), 1e-300)
        tol = INVIT_RESID_RTOL * scale
        x0 = np.random.default_rng(20260101).standard_normal(n)
        step = max(1, INVIT_BATCH_BYTES // (8 * n * max(bw, 1)))  # shifts per batch
        with np.errstate(all="ignore"):
            for c0 in range(0, k, step):
                _shifted_ldl_solve(sym, shifts[c0:c0 + step], None, X[:, j0 + c0:j0 + c0 + step])
            lam, res, dres = self._invit_finish(X, Kh, d, np.concatenate([lead[0], shifts]), j0)
        bad = j0 + np.flatnonzero(~(dres[j0:] <= tol))  # (nan fails too)
        if bad.size:  # second pass from the vector itself, vectorised again
            Y = X[:, bad] / d[:, None]
            fin = np.all(np.isfinite(Y), axis=0)
            again = bad[fin]
            if again.size:
                Z = np.empty((n, again.size))
                with np.errstate(all="ignore"):
                    _shifted_ldl_solve(sym, shifts[again - j0], np.ascontiguousarray(Y[:, fin]), Z)
                    lz, rz, dz = self._invit_finish(Z, Kh, d, shifts[again - j0])
                X[:, again], lam[again], res[again], dres[again] = Z, lz, rz, dz
            del Y
            bad = j0 + np.flatnonzero(~(dres[j0:] <= tol))
        if bad.size:  # the pivoted band LU, two passes
            from scipy.linalg.lapack import dgbsv

            buf = np.empty_like(gb, order="F")
            row = 2 * bw

            def solve(i: int, rhs: np.ndarray) -> np.ndarray:
                buf[:] = gb
                buf[row] -= shifts[i]
                _, _, x, info = dgbsv(bw, bw, buf, rhs, overwrite_ab=1)
                if info != 0:  # exactly singular at the shift: nudge it
                    buf[:] = gb
                    buf[row] -= shifts[i] * (1 + 1e-14) + 1e-300
                    _, _, x, info = dgbsv(bw, bw, buf, rhs, overwrite_ab=1)
                return x / np.linalg.norm(x)

            Z = np.empty((n, bad.size))
            for c, i in enumerate(bad - j0):
                Z[:, c] = solve(i, solve(i, x0))
            with np.errstate(all="ignore"):
                lz, rz, _ = self._invit_finish(Z, Kh, d, shifts[bad - j0])
            X[:, bad], lam[bad], res[bad] = Z, lz, rz
        return lam, X, res

    def _invit_finish(self, X: np.ndarray, Kh: sp.csr_matrix, d: np.ndarray, sigma: np.ndarray,
                      lead: int = 0):
        """Solutions X (n, k) for K̂ = D·K·D at the shifts ``sigma`` (k,) → in place
        M-orthonormal q = D·x/‖x‖ (diagonal M = D⁻²), and per column ``(λ,
        ‖(K − λM)q‖/‖q‖, ‖K̂x − σx‖/‖x‖)`` with λ = ‖G·q‖², except the first ``lead``
        columns, whose λ is σ.

        One pass over cache-sized row blocks forms r = K̂x − σx; the residual at λ
        follows from ‖D⁻¹(r − (λ − σ)x)‖² expanded (r is at rounding level, so nothing
        cancels); the weighted column sums are small matrix products.
        """
        n, k = X.shape
        rows = _block_rows(k)
        m = d ** -2
        W3 = np.vstack([np.ones(n), m, d * d])  # Σx², Σm·x², Σd²·x² (= ‖q‖²)
        W2 = W3[:2]
        xx, rr, rx = np.zeros((3, k)), np.zeros((2, k)), np.zeros(k)
        inv = 1.0 / np.sqrt(np.einsum("ij,ij->j", X, X))
        T, S = np.empty((min(rows, n), k)), np.empty((min(rows, n), k))
        reach = _symmetric_band(Kh)
        done = 0  # rows below this are scaled to q already
        for r0, B in _row_blocks(Kh, rows):
            r1 = min(n, r0 + rows)
            Xb, Tb, Sb = X[r0:r1], T[:r1 - r0], S[:r1 - r0]
            Rb = B @ X
            np.multiply(Xb, sigma, out=Tb)
            Rb -= Tb
            np.multiply(Xb, Xb, out=Sb)
            xx += W3[:, r0:r1] @ Sb
            np.multiply(Rb, Xb, out=Tb)
            rx += m[r0:r1] @ Tb
            np.multiply(Rb, Rb, out=Sb)
            rr += W2[:, r0:r1] @ Sb
            # rows no later block reads any more: scale them to q = D·x/‖x‖
            upto = max(done, r1 - reach) if r1 < n else n
            if upto > done:
                Xs = X[done:upto]
                Xs *= d[done:upto, None]
                Xs *= inv
                done = upto
        lam = col_sq_norms(self.G, X)
        lam[:lead] = sigma[:lead]
        delta = lam - sigma
        res = np.sqrt(np.maximum(rr[1] - 2 * delta * rx + delta * delta * xx[1], 0.0) / xx[2])
        return lam, res, np.sqrt(rr[0] / xx[0])

    def _dense_modes(self) -> tuple[np.ndarray, np.ndarray]:
        """Every finite eigenpair, densely: λ (k,) rad²/s², Q (n, k) M-orthonormal, ascending.

        Massless DOFs are condensed statically: Kc = K_mm − K_mw·K_ww⁻¹·K_wm. With a
        diagonal mass matrix the problem is scaled to the standard one
        D·Kc·D (D = M^-1/2). Forming K squares the conditioning, so the eigenvalues are
        then recomputed as Rayleigh quotients through the factor, λ = ‖G·q‖²/(qᵀMq):
        the error of a Rayleigh quotient is quadratic in the vector's, which brings the
        lowest modes of a long beam from ~1e-5 back to ~1e-11 relative.
        """
        from scipy.linalg import eigh, solve

        if self._dense_cache is not None:
            return self._dense_cache
        m, w = ~self.massless, self.massless
        if w.any():
            K, M = self.K.toarray(), self.M.toarray()
            Kc = K[np.ix_(m, m)]
            S = -solve(K[np.ix_(w, w)], K[np.ix_(w, m)], assume_a="pos")
            Kc = Kc + K[np.ix_(m, w)] @ S
            Mm = M[np.ix_(m, m)]
        else:
            S = None
            Kc = self.K.toarray()
            Mm = None
        if self.m_diagonal:
            d = 1.0 / np.sqrt(self.M.diagonal()[m])
            lam, psi = eigh(d[:, None] * Kc * d[None, :], overwrite_a=True, check_finite=False)
            psi *= d[:, None]
        else:
            lam, psi = eigh(Kc, Mm if Mm is not None else self.M.toarray(), check_finite=False)
        Q = np.zeros((self.n, lam.size))
        Q[m] = psi
        if S is not None:
            Q[w] = S @ psi
        top = max(float(np.max(np.abs(lam), initial=0.0)), 1e-300)
        # the bottom of the spectrum (rigid-body modes and the modes within ~1e8·ε·top
        # of them, which the dense solve mixes): Rayleigh–Ritz through the factor
        p = int(np.searchsorted(lam, LOW_BLOCK_RTOL * top, side="right"))
        low = slice(0, p)  # eigh's values are ascending
        if p:
            X = Q[:, low]
            GX = np.asarray(self.G @ X)
            theta, Y = eigh(GX.T @ GX, X.T @ np.asarray(self.M @ X), check_finite=False)
            theta = np.where(theta <= 1e-15 * max(float(theta.max()), 1e-300), 0.0, theta)
            Q[:, low] = X @ Y
            lam[low] = theta
        rest = slice(p, lam.size)
        if p < lam.size:
            X = Q[:, rest]
            GX = np.asarray(self.G @ X)
            lam[rest] = np.einsum("ij,ij->j", GX, GX) / np.einsum("ij,ij->j", X, np.asarray(self.M @ X))
        lam = np.maximum(lam, 0.0)
        o = np.argsort(lam, kind="stable")
        self._dense_cache = (lam[o], Q[:, o])
        return self._dense_cache

    def _shift_solver(self, sigma: float):
        """x ↦ (K − σM)⁻¹·x through one sparse LU of H(√σ) (σ > 0); x (n,) or (n, k)."""
        from scipy.sparse.linalg import splu

        omega = math.sqrt(sigma)
        lu = splu(self._H(omega))
        nh, qpos = self.n + self.n_l, self._q_pos

        def solve(x: np.ndarray) -> np.ndarray:
            rhs = np.zeros((nh,) + x.shape[1:])
            rhs[qpos] = -x
            return lu.solve(rhs)[qpos] / omega

        return solve

    def _lanczos(self, sigma: float, lo: float, hi: float, want: int,
                 locked: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Eigenpairs with λ in [lo, hi) by shift-invert Lanczos around σ.

        Operator OP = (K − σM)⁻¹·M, self-adjoint in the M inner product, with full
        reorthogonalization (two Gram–Schmidt passes as matrix products) and locking:
        a rerun starts M-orthogonal to what was found, which also finds the second
        copy of an exactly repeated eigenvalue (the two rigid-body modes).
        ``locked`` (n, j): vectors already found. Returns λ (k,), Q (n, k).
        """
        from scipy.linalg import eigh_tridiagonal

        solve = self._shift_solver(sigma)
        n = self.n
        if self.m_diagonal:  # the usual case: M·x is a scaling
            mdiag = self.M.diagonal()

            def Mx(x: np.ndarray) -> np.ndarray:
                return mdiag * x if x.ndim == 1 else mdiag[:, None] * x
        else:
            Mx = self.M.__matmul__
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

    def _slice(self, lo: float, hi: float, c_lo: int, c_hi: int, vectors: bool, depth: int):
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
                cm = self.count_below(math.sqrt(mid) / (2 * math.pi))
                stack += [(mid, b, cm, cb, d + 1), (a, mid, ca, cm, d + 1)]
                continue
            lam, Q = self._lanczos(0.5 * (a + b), a, b, cnt, np.zeros((self.n, 0)))
            if lam.size != cnt and d < 60 and (b - a) > 1e-13 * b:
                mid = 0.5 * (a + b)
                cm = self.count_below(math.sqrt(mid) / (2 * math.pi))
                stack += [(mid, b, cm, cb, d + 1), (a, mid, ca, cm, d + 1)]
                continue
            lams.append(lam)
            vecs.append(Q)
        if not lams:
            return np.zeros(0), np.zeros((self.n, 0))
        return np.concatenate(lams), np.hstack(vecs)

    # ---- sweep -------------------------------------------------------------------------
    def _probe_matrix(self, probes: list[str] | None) -> sp.csr_matrix:
        if probes is None:
            return self.T
        rows, keep = [], []
        for p in probes:
            name = canonical_node(p)
            if name == "0":
                rows.append(0)
                keep.append(0.0)
                continue
            if name not in self.node_index:
                raise KeyError(f"no node named {p!r}")
            rows.append(self.node_index[name])
            keep.append(1.0)
        Sel = sp.csr_matrix((keep, (np.arange(len(rows)), rows)), shape=(len(rows), len(self.nodes)))
        return (Sel @ self.T).tocsr()

    def sweep(self, freq_hz: np.ndarray, probes: list[str] | None = None,
              method: str = "auto") -> np.ndarray:
        """Node voltages (V) driven by the circuit's own current sources.

        v(ω) = jω·T·(K − ω²M)⁻¹·Tᵀ·i at each frequency of ``freq_hz`` (F,) Hz.
        Returns (F, P) complex for ``probes`` (node names; default every node, in
        ``nodes`` order). ``method``: ``"direct"`` solves H(ω) at each point (LAPACK
        banded LU, or one batched dense solve for small circuits), ``"modal"``
        superposes the full set of modes (exact, O(F·modes·P)), ``"split"`` the modes
        near the band plus an interpolated remainder (:mod:`analyzer.modal`; it falls
        back to direct when it would not pay or does not verify), ``"auto"`` picks
        modal for long sweeps of small circuits, split for long sweeps of big ones.
        ``last_sweep_method`` records what ran.
        """
        f = np.atleast_1d(np.asarray(freq_hz, dtype=float))
        omega = 2 * math.pi * f
        Tp = self._probe_matrix(probes)
        out = np.zeros((f.size, Tp.shape[0]), dtype=complex)
        if f.size == 0:
            return out
        if np.any(omega < 0) or not np.all(np.isfinite(omega)):
            raise ValueError("frequencies must be finite and >= 0")
        dc = omega == 0
        if dc.any():
            self._check_dc()  # v = jω·x = 0 when K is nonsingular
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
        if method == "split":
            from .modal import split_sweep

            w = omega[ac]
            q = split_sweep(self, w, Tp) if w.size else None
            if q is not None:
                out[ac] = (1j * w)[:, None] * q
                return self._finite(out, f)
            method = self.last_sweep_method = "direct"
        if method == "modal":
            out[ac] = self._sweep_modal(omega[ac], Tp)
        else:
            out[ac] = self._sweep_direct(omega[ac], Tp)
        return self._finite(out, f)

    @staticmethod
    def _finite(out: np.ndarray, f: np.ndarray) -> np.ndarray:
        if not np.all(np.isfinite(out)):
            bad = np.argmax(~np.all(np.isfinite(out), axis=1))
            raise SingularCircuitError(f"the circuit is singular at {f[bad]:.6g} Hz (a resonance)")
        return out

    def _check_dc(self) -> None:
        from scipy.sparse.linalg import splu

        try:
            splu(self.K.tocsc())
        except RuntimeError:
            raise SingularCircuitError(
                "the circuit is singular at 0 Hz (a free, rigid-body mode of the network)"
            ) from None

    def _rhs(self, f: np.ndarray | None = None) -> np.ndarray:
        """Right-hand side [0; −f] in H order (f: DOF forces (n,), default Tᵀi), as two
        real columns (re, im): (N_H, 2)."""
        f = self.load if f is None else f
        b = np.zeros((self.n + self.n_l, 2))
        b[self._q_pos, 0] = -f.real
        b[self._q_pos, 1] = -np.imag(f)
        return b

    def solve(self, omega: np.ndarray, f: np.ndarray) -> np.ndarray:
        """DOF response q = (K − ω²M)⁻¹·f at each ω of ``omega`` (F,) rad/s, all > 0.

        ``f`` (n,) DOF forces (A, real or complex); returns (F, n), solved through the
        first-order form H(ω) (its accuracy, not K's squared conditioning).
        """
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        return self._z_rows(w, self._rhs(f)) / w[:, None]

    def _sweep_direct(self, omega: np.ndarray, Tp: sp.csr_matrix) -> np.ndarray:
        """Solve H(ω)·[y; z] = [0; −Tᵀi] at every ω; z = ω·q, v = j·T·z.  (F, P) complex."""
        F = omega.size
        b = self._rhs()
        TpT = Tp.T.tocsr()  # (n, P)
        out = np.empty((F, Tp.shape[0]), dtype=complex)
        nh = self.n + self.n_l
        per_point = 8 * nh * nh if nh <= DENSE_SWEEP_N else 16 * self.n
        batch = max(1, _BATCH_BYTES // per_point)
        for s in range(0, F, batch):
            w = omega[s:s + batch]
            z = self._z_rows(w, b)
            out[s:s + w.size] = 1j * np.asarray(z @ TpT)
        return out

    def _z_rows(self, omega: np.ndarray, b: np.ndarray) -> np.ndarray:
        """z = ω·(K − ω²M)⁻¹·f at each ω of ``omega`` (f,) rad/s: (f, n), real or complex.

        ``b`` is the right-hand side [0; −f] in H order as two real columns (re, im),
        (N_H, 2). Small H: one batched dense solve; narrow band: LAPACK ``dgbsv`` per
        point (one real column for a real drive); else a sparse LU per point.
        """
        nh, n = self.n + self.n_l, self.n
        qpos = self._q_pos
        real = not np.any(b[:, 1])  # the usual drive: real phasors, one right-hand side
        if nh <= DENSE_SWEEP_N:
            H0, H1 = self._H0.toarray(), self._H1.toarray()
            A = H0[None] + omega[:, None, None] * H1[None]
            try:
                z = np.linalg.solve(A, np.broadcast_to(b, (omega.size,) + b.shape))
            except np.linalg.LinAlgError:
                raise SingularCircuitError("the circuit is singular at a sweep frequency "
                                           "(exactly a resonance)") from None
            return z[:, qpos, 0] if real else z[:, qpos, 0] + 1j * z[:, qpos, 1]
        out = np.empty((omega.size, n), dtype=float if real else complex)
        if self._hbw <= BAND_MAX:
            from scipy.linalg.lapack import dgbsv

            if self._ab is None:
                self._ab = (_band_storage(self._H0, self._hbw), _band_storage(self._H1, self._hbw))
            ab0, ab1 = self._ab
            kl = self._hbw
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
                x = splu(self._H(wi)).solve(b)
            except RuntimeError:
                raise SingularCircuitError(
                    f"the circuit is singular at {wi / (2 * math.pi):.6g} Hz (exactly a resonance)") from None
            out[i] = x[qpos, 0] if real else x[qpos, 0] + 1j * x[qpos, 1]
        return out

    def _sweep_modal(self, omega: np.ndarray, Tp: sp.csr_matrix) -> np.ndarray:
        """v(ω) = jω·[Σ_i T_P·q_i·(q_iᵀ·Tᵀi)/(λ_i − ω²) + T_P·x_static].  (F, P) complex.

        All modes (rigid ones at λ = 0 included) with M-orthonormal q_i make this exact;
        x_static = K_ww⁻¹·f_w is the frequency-independent response of massless DOFs.
        """
        if self._modal_cache is None:
            lam, Q = self._dense_modes()
            xs = np.zeros(self.n, dtype=complex)
            w = self.massless
            if w.any():
                from scipy.linalg import solve

                Kww = self.K.toarray()[np.ix_(w, w)]
                xs[w] = solve(Kww, self.load[w], assume_a="pos")
            self._modal_cache = (lam, Q, Q.T @ self.load, xs)
        lam, Q, part, xs = self._modal_cache
        S = np.asarray((Tp @ Q))  # (P, k) real
        st = Tp @ xs  # (P,)
        with np.errstate(divide="ignore", invalid="ignore"):
            R = 1.0 / (lam[None, :] - (omega ** 2)[:, None])  # (F, k)
        return (1j * omega)[:, None] * ((R * part[None, :]) @ S.T + st[None, :])

    def __repr__(self) -> str:
        return (f"ReciprocalForm(n={self.n}, n_l={self.n_l}, nodes={len(self.nodes)}, "
                f"massless={int(self.massless.sum())}, H bandwidth={self._hbw})")


def reciprocal_form(circuit: Circuit) -> ReciprocalForm | None:
    """The real symmetric form of ``circuit``, or ``None`` when it does not apply.

    ``None`` when the circuit has a resistor, a controlled source that is not half of
    an E/0 V V/F ideal-transformer triple, a voltage source with a non-zero AC value,
    an inductance matrix that is not positive definite, dependent constraints, a
    massless part held by nothing, or a mass matrix singular other than by zero rows.
    The general MNA path handles (and diagnoses) all of these.
    """
    circuit.resolve_references()
    parts = _split(circuit)
    if parts is None:
        return None
    nodes = circuit.nodes
    n_nodes = len(nodes)
    ix = {nd: i for i, nd in enumerate(nodes)}

    # nodal capacitance matrix C_n (F) and injected currents i (A)
    r, c, v = [], [], []
    for e in parts.caps:
        i, j = ix.get(e.n1, -1), ix.get(e.n2, -1)
        for a, b_, s in ((i, i, 1.0), (j, j, 1.0), (i, j, -1.0), (j, i, -1.0)):
            if a >= 0 and b_ >= 0:
                r.append(a)
                c.append(b_)
                v.append(s * e.value)
    Cn = sp.csr_matrix((v, (r, c)), shape=(n_nodes, n_nodes))
    inj = np.zeros(n_nodes, dtype=complex)
    for e in parts.sources:
        if e.n2 != "0":
            inj[ix[e.n2]] += e.phasor
        if e.n1 != "0":
            inj[ix[e.n1]] -= e.phasor

    Gn = _inductance_factor(parts, ix, n_nodes)
    if Gn is None:
        return None

    # constraints Bᵀ·φ = 0 eliminated by φ = T·q
    rows = [{ix[k]: val for k, val in row.items()} for _, row in parts.constraints]
    if any(not row for row in rows):
        return None  # a constraint with nothing in it: a shorted or grounded winding
    if rows:
        has_mass = np.asarray(Cn.diagonal() > 0)
        degree = np.zeros(n_nodes, dtype=int)  # element terminals at each node
        for e in parts.caps + parts.inductors:
            for nd in (e.n1, e.n2):
                if nd != "0":
                    degree[ix[nd]] += 1
        for row in rows:
            for j in row:
                degree[j] += 1
        _CYCLE_SEEN[0] = False
        pivot = _choose_pivots(rows, n_nodes, has_mass, degree)
        triangular = not _CYCLE_SEEN[0]
        if pivot is None:
            return None
        br = [k for k, row in enumerate(rows) for _ in row]
        bc = [j for row in rows for j in row]
        bv = [x for row in rows for x in row.values()]
        Bt = sp.csr_matrix((bv, (br, bc)), shape=(len(rows), n_nodes))
        res = _null_basis(Bt, pivot, n_nodes)
        if res is None:
            return None
        T, _ = res
    else:
        T = sp.identity(n_nodes, format="csr")
        triangular = True

    G = (Gn @ T).tocsr()
    G.eliminate_zeros()
    G = G[np.diff(G.indptr) > 0]  # inductors that no longer see any DOF carry nothing
    M = (T.T @ Cn @ T).tocsr()
    K = (G.T @ G).tocsr()
    load = T.T @ inj

    # band-limiting order of the DOFs
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    n = K.shape[0]
    if n:
        perm = reverse_cuthill_mckee((abs(K) + abs(M)).tocsr(), symmetric_mode=True)
        K, M = K[perm][:, perm].tocsr(), M[perm][:, perm].tocsr()
        T, G, load = T[:, perm].tocsr(), G[:, perm].tocsr(), load[perm]

    # well-posedness checks of massless / massive blocks
    w = M.diagonal() == 0
    if w.any():
        Kww = K[w][:, w]
        if _neg_pivots(Kww) != 0:  # singular (None) or indefinite: nothing holds it
            if not (Kww.shape[0] <= 2000 and np.linalg.eigvalsh(Kww.toarray()).min() > 0):
                return None
    if not w.all():
        Mmm = M[~w][:, ~w]
        offdiag = (Mmm - sp.diags(Mmm.diagonal())).count_nonzero()
        if offdiag and _neg_pivots(Mmm) != 0:
            return None  # singular mass matrix without zero rows
    form = ReciprocalForm(K, M, T, G, nodes, load)
    form.injection = inj
    # B_P permuted triangular with a nonzero diagonal: the constraints are independent,
    # so (with the checks above) the MNA pencil is regular and the MNA rank checks of
    # analyzer.topology can be skipped; a cycle level (dependent windings?) is not
    form.certifies_regular = bool(triangular and form.n > 0)
    return form
