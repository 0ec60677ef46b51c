"""Building the real symmetric form of a lossless circuit: recognition and elimination.

:func:`reciprocal_form` classifies the elements (capacitors, inductors with ``K``
couplings, ideal transformers — ``N`` or the E / 0 V V / F triple ngspice decks use —,
current sources), factors the inductance matrix (Γ = GᵀG), eliminates the constraint
rows Bᵀ·φ = 0 of transformers and shorts by a sparse null basis φ = T·q (one pivot node
per constraint, chosen so B_P is triangular), and checks that the massless and massive
blocks are well posed. See :mod:`analyzer.analysis.reciprocal.form` for the mathematics.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ...circuit.builder import Circuit
from ...circuit.elements import (
    CCCS, VCVS, Capacitor, Coupling, CurrentSource, IdealTransformer, Inductor, VoltageSource,
)
from .band import _neg_pivots
from .form import ReciprocalForm

#: relative tolerance for matching the gains of an E/F/0 V transformer triple
_TRIPLE_RTOL = 1e-9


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
    ideal transformer (the way :mod:`analyzer.circuit.spice` exports ``N``): the E source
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
            if e.loss_factor:
                return None  # hysteretic: a complex inductance, not a real symmetric form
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


def _floating_references(caps: list[Capacitor], ix: dict[str, int], n_nodes: int) -> np.ndarray:
    """Reference node of each node's floating capacitor component, (n_nodes,) int, −1 if
    none.

    The capacitor graph's components that do not reach ground are exactly the null space
    of the nodal capacitance matrix C_n (a common potential on such a component stores no
    charge): "capacitors only between nodes". Each gets a reference node (its first
    node); a node touched by no capacitor is its own component (and its own reference:
    it is massless already). Structural, so no rounding decides whether C_n is singular.
    """
    from scipy.sparse.csgraph import connected_components

    g = n_nodes  # ground's index in the graph
    r = [ix.get(e.n1, g) for e in caps]
    c = [ix.get(e.n2, g) for e in caps]
    A = sp.csr_matrix((np.ones(len(r)), (r, c)), shape=(n_nodes + 1, n_nodes + 1))
    _, label = connected_components(A, directed=False)
    first: dict[int, int] = {}
    ref = np.full(n_nodes, -1)
    for i in range(n_nodes):
        if label[i] != label[g]:
            ref[i] = first.setdefault(int(label[i]), i)
    return ref


#: a mass matrix whose diagonally scaled condition number exceeds 1/MASS_RTOL is
#: deficient: its modal sums cannot be trusted (the form declines)
MASS_RTOL = 1e-12


def _mass_deficient(Mmm: sp.spmatrix, rtol: float = MASS_RTOL) -> bool:
    """Whether the (massive-DOF) mass matrix, symmetric positive semi-definite, is
    singular or so ill-conditioned (κ > 1/rtol after diagonal scaling) that modal sums
    through it cannot be trusted.

    Dense eigenvalues up to 2,000 DOFs; above, an LDLᵀ whose pivots must not fall below
    rtol of the (unit) diagonal: for a PSD matrix every pivot is ≥ λ_min, so a
    well-conditioned M always passes, and a tiny pivot is a near-dependent column.
    Never a sign test on a rounding-level pivot (issue 17, items 1 and 2: a singular M
    whose last pivot came out +2e-22 passed the old test).
    """
    d = Mmm.diagonal()
    if np.any(d <= 0):
        return True
    s = sp.diags(1.0 / np.sqrt(d))
    S = (s @ Mmm @ s).tocsr()
    if S.shape[0] <= 2000:
        ev = np.linalg.eigvalsh(S.toarray())
        return bool(ev[0] <= rtol * ev[-1])
    from scipy.sparse.linalg import splu

    try:
        lu = splu(S.tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0,
                  options=dict(SymmetricMode=True))
    except RuntimeError:
        return True
    piv = lu.U.diagonal()
    return bool(not np.all(np.isfinite(piv)) or np.min(piv) <= rtol)


def reciprocal_form(circuit: Circuit) -> ReciprocalForm | None:
    """The real symmetric form of ``circuit``, or ``None`` when it does not apply.

    ``None`` when the circuit has a resistor, a controlled source that is not half of
    an E/0 V V/F ideal-transformer triple, a voltage source with a non-zero AC value,
    an inductance matrix that is not positive definite, dependent constraints, a
    massless part held by nothing, or a mass matrix singular (or κ > 1e12) after the
    floating capacitor components have been given massless references.
    The general MNA path handles (and diagnoses) all of these.
    """
    circuit.resolve_references()
    parts = _split(circuit)
    if parts is None:
        return None
    nodes = circuit.nodes
    n_nodes = len(nodes)
    ix = {nd: i for i, nd in enumerate(nodes)}

    # Floating capacitor components (C_n singular): node fluxes φ = E·ψ with
    # φ_i = ψ_i + ψ_ref(i) (ψ_ref = φ_ref). Both ends of a capacitor lie in one
    # component, so its voltage is ψ_i − ψ_j with ψ_ref ≡ 0 there: C_n is stamped with
    # each reference as a local ground, and the references become massless DOFs (zero
    # rows, exactly), which the form condenses statically. Without this M = TᵀC_nT is
    # singular and the modal sum's eigenpairs through it are rounding noise (issue 17,
    # items 1 and 2: a wrong sweep, or eigh's "B is not positive definite").
    ref = _floating_references(parts.caps, ix, n_nodes)
    moved = np.flatnonzero((ref >= 0) & (ref != np.arange(n_nodes)))
    E = None
    if moved.size:
        E = (sp.identity(n_nodes, format="csr")
             + sp.csr_matrix((np.ones(moved.size), (moved, ref[moved])), shape=(n_nodes, n_nodes))).tocsr()

    # nodal capacitance matrix C_n (F) in ψ and injected currents i (A)
    r, c, v = [], [], []
    for e in parts.caps:
        i, j = ix.get(e.n1, -1), ix.get(e.n2, -1)
        i = -1 if i >= 0 and ref[i] == i else i  # a reference: its component's ground
        j = -1 if j >= 0 and ref[j] == j else j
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
    node_inj = inj
    if E is not None:
        Gn = (Gn @ E).tocsr()
        inj = E.T @ inj

    # constraints Bᵀ·φ = 0 eliminated by φ = T·q
    rows = [{ix[k]: val for k, val in row.items()} for _, row in parts.constraints]
    if E is not None:  # in ψ: the coefficient of ψ_ref collects its component's
        new_rows = []
        for row in rows:
            out: dict[int, float] = {}
            for j, val in row.items():
                out[j] = out.get(j, 0.0) + val
                if ref[j] >= 0 and ref[j] != j:
                    out[int(ref[j])] = out.get(int(ref[j]), 0.0) + val
            new_rows.append({j: val for j, val in out.items() if val != 0.0})
        rows = new_rows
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
    if E is not None:
        T = (E @ T).tocsr()  # node fluxes φ = E·ψ = E·T·q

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
        if offdiag and _mass_deficient(Mmm):
            return None  # singular / ill-conditioned mass matrix left after condensation
    form = ReciprocalForm(K, M, T, G, nodes, load)
    form.injection = node_inj
    # B_P permuted triangular with a nonzero diagonal: the constraints are independent,
    # so (with the checks above) the MNA pencil is regular and the MNA rank checks of
    # analyzer.analysis.topology can be skipped; a cycle level (dependent windings?) is not
    form.certifies_regular = bool(triangular and form.n > 0)
    return form
