"""Topology checks run before solving: every fault is a :class:`TopologyError` naming
the elements and nodes at fault (and the offending element's netlist location).

What AC analysis can and cannot solve decides what is checked. The MNA matrix is
``A(s) = G + sC`` (s = jω); a circuit is rejected only when ``A(s)`` is singular at
*every* frequency, never for SPICE's DC-path rule: a winding or a node whose
reference to ground comes through a capacitor, an inductor or a controlled source's
output is fine. The checks, in order:

1. references: duplicate element names (already refused by :meth:`Circuit.add`) and
   ``K``/``F``/``H`` elements naming an unknown element (:meth:`Circuit.resolve_references`,
   a :class:`~analyzer.errors.NetlistError`);
2. floating sub-networks: the galvanic connection graph joins the two terminals of
   every element (R, C, L, V, I, and the *output* pairs of E, F, G, H); an ideal
   transformer joins p1–p2 and s1–s2 as two separate windings; control pairs of E/G
   are not connections. A connected component without ground ``0`` has KCL rows that
   sum to zero identically, so the matrix is singular for certain;
3. cut-sets of independent current sources: a component of the graph without the
   current-defined branches (I, F and G outputs) that reaches the rest only through
   independent ``I`` sources (its KCL sum is again identically zero). When F or G
   outputs are in the cut-set the matrix may well be regular (a G sensing its own
   output is a conductance), so those are left to check 5;
4. structural rank: a maximum bipartite matching on the sparsity pattern of
   ``|G| + |C|`` (exact cancellations removed). Structural rank < size ⇒ singular at
   every s. The Dulmage–Mendelsohn decomposition of the matching names the
   over-determined equations and under-determined unknowns, e.g. a loop made only of
   voltage sources, E/H outputs and ideal windings;
5. numerical rank at two generic complex frequencies in the right half-plane (where
   a passive network has no natural frequency): singular at both ⇒ a singular pencil
   (e.g. two 1:1 transformers with primaries and secondaries in parallel: a loop of
   windings whose voltage constraints are dependent). The null vectors' supports
   name the dependent equations and the undetermined unknowns.

An all-inductor loop or an all-capacitor cut-set is singular only at ω = 0 and is
accepted (its s = 0 natural frequency is reported by the resonance finder, not here).

:func:`equilibrate` (row/column scaling of the pencil) is shared with
:mod:`analyzer.analysis.resonance`.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Iterable, Iterator

import numpy as np

from ..circuit.builder import Circuit
from ..circuit.elements import (
    CCCS, VCCS, Coupling, CurrentSource, Element, IdealTransformer, TwoTerminal,
)
from ..errors import TopologyError

if TYPE_CHECKING:  # pragma: no cover
    import scipy.sparse as sp

    from .mna import MnaSystem

# Dense SVD for the numerical check up to this many unknowns; sparse LU beyond.
NUMERIC_DENSE_LIMIT = 600
# σ_min/σ_max below this (on the equilibrated matrix) counts as singular.
SINGULAR_RTOL = 1e-13
# Rescalings of the unknowns by a solution's magnitudes before a matrix whose
# equilibrated LU has a tiny pivot counts as singular (see _check_numerical).
SOLUTION_SCALINGS = 4
# A null-vector component above this fraction of the largest is in its support.
SUPPORT_RTOL = 1e-6
# Names listed in one message before "…".
_MAX_LISTED = 12

_CURRENT_DEFINED = (CurrentSource, VCCS, CCCS)
#: R, L, C values and transformer ratios must lie within [1/VALUE_RANGE, VALUE_RANGE],
#: gains and AC source magnitudes at most VALUE_RANGE: with frequencies up to 1e100 Hz
#: every product the solvers form (ω·C, ω²·L·C, row scalings) stays a finite double
VALUE_RANGE = 1e100


def check(circuit: Circuit, *, numerical: bool = True, matrix: bool = True) -> None:
    """Raise :class:`TopologyError` if ``circuit`` cannot be solved at any frequency.

    Parameters
    ----------
    circuit : the circuit to check (not modified, apart from
        :meth:`Circuit.resolve_references` computing coupling mutual inductances).
    numerical : also run the numerical rank check (two dense SVDs, or sparse LUs for
        more than :data:`NUMERIC_DENSE_LIMIT` unknowns).
    matrix : run checks 4 and 5 on the assembled MNA matrices. Callers holding a
        certificate of regularity (a :mod:`analyzer.analysis.reciprocal` form: independent
        constraints, nonsingular mass and massless blocks) skip them.

    Raises
    ------
    NetlistError : a K/F/H element names an unknown element or one of the wrong kind.
    TopologyError : floating sub-network, current-source cut-set, or a structurally or
        numerically singular MNA system; the message names elements and nodes, the
        location is that of the first offending element (when it was parsed).
    """
    from .mna import MnaSystem

    _check_names(circuit)
    circuit.resolve_references()
    if len(circuit) == 0:
        return
    _check_ranges(circuit)
    grounded, grounded_without_currents = _grounded(circuit)
    if not grounded:
        _check_ground(circuit)
    if not grounded_without_currents:
        _check_current_cutsets(circuit)
    if not matrix:
        return
    system = MnaSystem.assemble(circuit)
    _check_structural(system)
    if numerical:
        _check_numerical(system)


def _check_ranges(circuit: Circuit) -> None:
    """Check 0: values a double-precision solve can handle (see :data:`VALUE_RANGE`)."""
    from ..circuit.elements import (
        CCVS, VCVS, Capacitor, Inductor, Resistor, VoltageSource,
    )

    lo, hi = 1.0 / VALUE_RANGE, VALUE_RANGE
    for e in circuit:
        if isinstance(e, (Resistor, Capacitor, Inductor)):
            what = {Resistor: "resistance", Capacitor: "capacitance", Inductor: "inductance"}[type(e)]
            v, positive = e.value, True
        elif isinstance(e, IdealTransformer):
            what, v, positive = "turns ratio", e.ratio, True
        elif isinstance(e, (VCVS, VCCS, CCCS, CCVS)):
            what, v, positive = "gain", e.gain, False
        elif isinstance(e, (VoltageSource, CurrentSource)):
            what, v, positive = "AC magnitude", e.ac, False
        else:
            continue
        a = abs(v)
        if a > hi or (positive and a < lo):
            span = f"{lo:g} .. {hi:g}" if positive else f"at most {hi:g}"
            raise TopologyError(f"{e.name}: {what} {v:g} is outside the range the solver "
                                f"handles in double precision ({span} in magnitude)", e.location)


# ---- graph helpers ------------------------------------------------------------------

def _edges(circuit: Circuit, *, current_defined: bool = True
           ) -> Iterator[tuple[str, str, str, Element]]:
    """Galvanic connections ``(node1, node2, label, element)``.

    ``current_defined=False`` leaves out I sources and F/G outputs.
    """
    for e in circuit:
        if isinstance(e, IdealTransformer):
            yield e.p1, e.p2, f"{e.name} primary", e
            yield e.s1, e.s2, f"{e.name} secondary", e
        elif isinstance(e, Coupling):
            continue
        elif isinstance(e, TwoTerminal):
            if not current_defined and isinstance(e, _CURRENT_DEFINED):
                continue
            yield e.n1, e.n2, e.name, e


def _grounded(circuit: Circuit) -> tuple[bool, bool]:
    """Fast test, both graphs at once: is every node in ground's connected component
    of the galvanic graph (``[0]``), and of the graph without the current-defined
    branches (``[1]``)?

    One pass over the elements with two union-finds: linear, and it needs no import
    (scipy's csgraph costs a fifth of a second of start-up). Only when one fails is
    the networkx graph built to name the floating parts (``_check_ground`` /
    ``_check_current_cutsets``).
    """
    pa: dict[str, str] = {}  # parents, every edge
    pb: dict[str, str] = {}  # parents, current-defined branches left out
    kinds: dict[type, int] = {}
    nodes: dict[str, None] = {}  # nodes only sensed (E/G control pairs) count too
    pairs: list[tuple[str, str, bool]] = []
    for e in circuit:
        t = type(e)
        kind = kinds.get(t)
        if kind is None:
            if issubclass(t, IdealTransformer):
                kind = 0
            elif issubclass(t, Coupling):
                kind = 1
            elif issubclass(t, TwoTerminal):
                plain = t.nodes is TwoTerminal.nodes
                kind = (2 if plain else 3) + (2 if issubclass(t, _CURRENT_DEFINED) else 0)
            else:
                kind = 6
            kinds[t] = kind
        if kind == 0:
            pairs.append((e.p1, e.p2, True))
            pairs.append((e.s1, e.s2, True))
        elif kind == 1:
            continue
        elif kind < 6:
            pairs.append((e.n1, e.n2, kind < 4))
            if kind == 2 or kind == 4:
                continue
        for n in e.nodes:
            nodes[n] = None
    for n1, n2, both in pairs:
        for p in ((pa, pb) if both else (pa,)):
            r1 = p.setdefault(n1, n1)
            while p[r1] != r1:
                p[r1] = p[p[r1]]
                r1 = p[r1]
            r2 = p.setdefault(n2, n2)
            while p[r2] != r2:
                p[r2] = p[p[r2]]
                r2 = p[r2]
            if r1 != r2:
                p[r1] = r2
        nodes[n1] = None
        nodes[n2] = None
    nodes.pop("0", None)
    a, b = ("0" in p and _all_in(p, _root(p, "0"), nodes) for p in (pa, pb))
    return a, b


def _all_in(parent: dict[str, str], ground: str, nodes: Iterable[str]) -> bool:
    return all(_root(parent, n) == ground for n in nodes)


def _root(parent: dict[str, str], n: str) -> str:
    parent.setdefault(n, n)
    while parent[n] != n:
        parent[n] = parent[parent[n]]  # path halving
        n = parent[n]
    return n


def _graph(circuit: Circuit, *, current_defined: bool = True):
    import networkx as nx

    g = nx.MultiGraph()
    g.add_nodes_from(circuit.nodes)
    for a, b, label, e in _edges(circuit, current_defined=current_defined):
        g.add_edge(a, b, label=label, element=e)
    return g


def _listing(names: Iterable[str]) -> str:
    names = list(names)
    if len(names) > _MAX_LISTED:
        return ", ".join(names[:_MAX_LISTED]) + f", … ({len(names)} in all)"
    return ", ".join(names)


def _ordered(nodes: Iterable[str], order: dict[str, int]) -> list[str]:
    return sorted(nodes, key=lambda n: order.get(n, -1))


def _check_names(circuit: Circuit) -> None:
    seen: dict[str, Element] = {}
    for e in circuit:
        if e.key in seen:  # Circuit.add refuses these; guard against hand-built ones
            raise TopologyError(f"duplicate element name {e.name!r}", e.location)
        seen[e.key] = e


def _controllers(circuit: Circuit, node: str) -> list[str]:
    return [e.name for e in circuit
            if isinstance(e, TwoTerminal) and node in e.nodes and node not in (e.n1, e.n2)]


def _check_ground(circuit: Circuit) -> None:
    """Floating components: no path to ground through any element."""
    import networkx as nx

    g = _graph(circuit)
    order = {n: i for i, n in enumerate(circuit.nodes)}
    if "0" not in g:
        first = next(iter(circuit))
        raise TopologyError(
            "no element is connected to ground (node 0): every node voltage is undetermined",
            first.location)
    comps = [c for c in nx.connected_components(g) if "0" not in c]
    if not comps:
        return
    comps.sort(key=lambda c: min(order[n] for n in c))
    messages, location = [], None
    for comp in comps:
        nodes = _ordered(comp, order)
        edges = list(g.subgraph(comp).edges(data=True))
        if not edges:
            (node,) = nodes
            ctl = _controllers(circuit, node)
            what = f" (it is only sensed by {_listing(ctl)})" if ctl else ""
            messages.append(f"node {node} is connected to no element{what}: "
                            "its voltage has no path to ground")
            if location is None and ctl:
                location = circuit[ctl[0]].location
            continue
        labels = list(dict.fromkeys(d["label"] for _, _, d in edges))
        elements = list(dict.fromkeys(d["element"].name for _, _, d in edges))
        winding = next((d for _, _, d in edges if isinstance(d["element"], IdealTransformer)), None)
        if winding is not None:
            t: IdealTransformer = winding["element"]
            side = winding["label"].rsplit(" ", 1)[1]
            ends = (t.p1, t.p2) if side == "primary" else (t.s1, t.s2)
            others = [x for x in labels if x != winding["label"]]
            via = f" (connected only to each other, through {_listing(others)})" if others else ""
            messages.append(
                f"transformer {t.name} {side} ({ends[0]}, {ends[1]}) is not referenced to ground: "
                f"nodes {_listing(nodes)} have no path to ground{via}")
            if location is None:
                location = t.location
        else:
            messages.append(f"nodes {_listing(nodes)} have no path to ground (node 0): they connect "
                            f"only to each other, through {_listing(labels)}")
            if location is None:
                location = circuit[elements[0]].location
    raise TopologyError("; ".join(messages), location)


def _check_current_cutsets(circuit: Circuit) -> None:
    """Groups of nodes reached from the rest only through independent current sources."""
    import networkx as nx

    g = _graph(circuit, current_defined=False)
    order = {n: i for i, n in enumerate(circuit.nodes)}
    currents = [(a, b, e) for a, b, _, e in _edges(circuit) if isinstance(e, _CURRENT_DEFINED)]
    comps = sorted((c for c in nx.connected_components(g) if "0" not in c),
                   key=lambda c: min(order.get(n, 0) for n in c))
    for comp in comps:
        bridging = [e for a, b, e in currents if (a in comp) != (b in comp)]
        if not bridging or not all(isinstance(e, CurrentSource) for e in bridging):
            continue  # F/G outputs in the cut-set: left to the numerical check
        nodes = _ordered(comp, order)
        names = _listing(dict.fromkeys(e.name for e in bridging))
        which = f"node {nodes[0]} connects" if len(nodes) == 1 else f"nodes {_listing(nodes)} connect"
        raise TopologyError(
            f"{which} to the rest of the circuit only through current source(s) {names} "
            "(a cut-set of current sources): the voltage of "
            f"{'that node' if len(nodes) == 1 else 'those nodes'} is undetermined and KCL "
            "around them cannot be satisfied", bridging[0].location)


# ---- structural rank ----------------------------------------------------------------

def _pattern(system: "MnaSystem") -> "sp.csr_matrix":
    import scipy.sparse as sp

    p = (abs(system.G) + abs(system.C)).tocsr()
    p.eliminate_zeros()  # stamps that cancel exactly (e.g. a winding shorted by itself)
    return sp.csr_matrix((np.ones(p.nnz), p.indices, p.indptr), shape=p.shape)


def dulmage_mendelsohn(pattern: "sp.csr_matrix") -> tuple[list[int], list[int]]:
    """Over-determined rows and under-determined columns of a square sparsity pattern.

    From a maximum bipartite matching: rows reachable from unmatched rows along
    alternating paths (row → its columns → their matched rows) are over-determined
    equations; columns reachable from unmatched columns (column → its rows → their
    matched columns) are undetermined unknowns. Both empty ⇔ structurally regular.
    """
    from scipy.sparse.csgraph import maximum_bipartite_matching

    n = pattern.shape[0]
    row_to_col = maximum_bipartite_matching(pattern, perm_type="column")
    col_to_row = np.full(n, -1)
    matched = row_to_col >= 0
    col_to_row[row_to_col[matched]] = np.nonzero(matched)[0]
    csc = pattern.tocsc()

    def reach(starts, out_of, back):
        seen_a, seen_b = set(starts), set()
        stack = list(starts)
        while stack:
            a = stack.pop()
            for b in out_of(a):
                if b in seen_b:
                    continue
                seen_b.add(b)
                a2 = back[b]
                if a2 >= 0 and a2 not in seen_a:
                    seen_a.add(a2)
                    stack.append(a2)
        return seen_a, seen_b

    rows, _ = reach(list(np.nonzero(row_to_col < 0)[0]),
                    lambda r: pattern.indices[pattern.indptr[r]:pattern.indptr[r + 1]], col_to_row)
    cols, _ = reach(list(np.nonzero(col_to_row < 0)[0]),
                    lambda c: csc.indices[csc.indptr[c]:csc.indptr[c + 1]], row_to_col)
    return sorted(int(r) for r in rows), sorted(int(c) for c in cols)


def _check_structural(system: "MnaSystem") -> None:
    if system.size == 0:
        return
    rows, cols = dulmage_mendelsohn(_pattern(system))
    if rows or cols:
        msg, loc = explain_singularity(system, rows, cols)
        raise TopologyError(f"the circuit equations are singular at every frequency: {msg}", loc)


# ---- numerical rank -----------------------------------------------------------------

def equilibrate(G: "sp.spmatrix", C: "sp.spmatrix", s: float = 1.0, iterations: int = 12
                ) -> tuple[np.ndarray, np.ndarray]:
    """Ruiz scaling ``(d1, d2)`` making ``diag(d1)·(|G| + s|C|)·diag(d2)`` have rows and
    columns of largest magnitude ≈ 1. Scaling leaves the pencil's eigenvalues unchanged
    (``x = d2·x_scaled``). Shapes ``(N,)``; empty rows/columns keep scale 1.
    """
    import scipy.sparse as sp

    b = (abs(sp.csr_matrix(G)) + s * abs(sp.csr_matrix(C))).tocoo()
    n = b.shape[0]
    rows, cols, vals = b.row, b.col, b.data.astype(float)
    d1, d2 = np.ones(n), np.ones(n)
    r, c = np.zeros(n), np.zeros(n)
    for _ in range(iterations):  # on the entries (one pass each), not by matrix products
        m = d1[rows] * vals * d2[cols]
        r[:] = 0.0
        c[:] = 0.0
        np.maximum.at(r, rows, m)
        np.maximum.at(c, cols, m)
        np.sqrt(r, out=r)
        np.sqrt(c, out=c)
        r[r == 0] = 1.0
        c[c == 0] = 1.0
        d1 /= r
        d2 /= c
        if np.all(np.abs(r - 1) < 1e-3) and np.all(np.abs(c - 1) < 1e-3):
            break
    return d1, d2


def balanced_scale(G: "sp.spmatrix", C: "sp.spmatrix") -> tuple[float, np.ndarray, np.ndarray]:
    """A frequency scale t (1/s) at which ``G`` and ``t·C`` weigh alike, with its scaling.

    Returns ``(t, d1, d2)``; for a circuit without reactive parts t = 1.
    """
    import scipy.sparse as sp

    def fro(A: "sp.coo_matrix", d1: np.ndarray, d2: np.ndarray) -> float:
        """Frobenius norm of diag(d1)·A·diag(d2), from the entries."""
        return float(np.sqrt(np.sum(np.abs(d1[A.row] * A.data * d2[A.col]) ** 2)))

    Gc, Cc = sp.coo_matrix(G), sp.coo_matrix(C)
    t = 1.0
    d1, d2 = equilibrate(G, C, t)
    for _ in range(4):
        ng = fro(Gc, d1, d2) if Gc.nnz else 0.0
        nc = fro(Cc, d1, d2) if Cc.nnz else 0.0
        if ng == 0 or nc == 0:
            break
        t_new = ng / nc
        if abs(math.log(t_new / t)) < 0.05:
            break
        t = t_new
        d1, d2 = equilibrate(G, C, t)
    return t, d1, d2


def _check_numerical(system: "MnaSystem") -> None:
    import scipy.sparse as sp

    n = system.size
    if n == 0:
        return
    G, C = sp.csr_matrix(system.G, dtype=complex), sp.csr_matrix(system.C, dtype=complex)
    with np.errstate(all="ignore"):
        t, d1, d2 = balanced_scale(G, C)
        Gs = sp.diags(d1) @ G @ sp.diags(d2)
        Cs = sp.diags(d1) @ C @ sp.diags(d2)
    if not (math.isfinite(t) and t > 0 and np.all(np.isfinite(Gs.data)) and np.all(np.isfinite(Cs.data))
            and np.all(np.isfinite(d1) & (d1 > 0)) and np.all(np.isfinite(d2) & (d2 > 0))):
        # (an overflow inside the scaling leaves an infinite entry or a zero scale factor)
        text, loc = _extremes(system.circuit)
        raise TopologyError(f"the element values span too wide a range to solve in double "
                            f"precision{text}", loc)
    # Two generic points in the right half-plane: no natural frequency of a passive
    # network lies there, so only a singular pencil is singular at both.
    points = (t * complex(math.cos(1.1), math.sin(1.1)), 3.7 * t * complex(math.cos(0.45), math.sin(0.45)))
    if _lu_regular(Gs + points[0] * Cs):
        return  # the common case: a clean LU at one generic point proves regularity
    # Row/column equilibration balances the entries, not the unknowns: a cascade of
    # controlled sources (V(m) = 1e9·V(in), V(out) = 1e9·V(m)) keeps unknowns of 1 V and
    # 1e18 V, and its equilibrated matrix a pivot of 4e-15 although it is exactly
    # regular. Scaling each unknown by its size in the solution for a generic right-hand
    # side (which leaves the rank alone: a singular matrix stays singular) removes that;
    # repeated, since the first solution is only as good as the scaling it came from
    # (five stages of 1e6: pivots 7e-27, then 9e-14, 3e-7, 6e-4 relative). A singular
    # matrix reaches a fixed point at once: its solutions all point along the null
    # vector, which the scaling makes all ±1, and its pivot stays at rounding level.
    scaled = []
    for s in points:
        a = Gs + s * Cs
        for _ in range(SOLUTION_SCALINGS):
            a = _solution_scaled(a)
            if a is None:
                break
            if _lu_regular(a):
                return
        scaled.append(a)
    if n <= NUMERIC_DENSE_LIMIT:
        for s, a_scaled in zip(points, scaled):
            a = (a_scaled if a_scaled is not None else Gs + s * Cs).toarray()
            u, sv, vh = np.linalg.svd(a)
            if sv[0] == 0 or sv[-1] > SINGULAR_RTOL * sv[0]:
                return
        null = sv <= SINGULAR_RTOL * sv[0]
        left = np.abs(u[:, null]).max(axis=1)
        right = np.abs(vh[null, :]).max(axis=0)
        rows = list(np.nonzero(left > SUPPORT_RTOL * left.max())[0])
        cols = list(np.nonzero(right > SUPPORT_RTOL * right.max())[0])
        msg, loc = explain_singularity(system, rows, cols)
        raise TopologyError(f"the circuit equations are singular at every frequency: {msg}", loc)
    if any(_lu_regular(Gs + s * Cs, exact=True) for s in points):
        return
    raise TopologyError("the circuit equations are singular at every frequency "
                        f"(the {n}×{n} MNA matrix has no LU factorisation at two generic "
                        "frequencies): part of the circuit is undetermined")


def _solution_scaled(a: "sp.spmatrix") -> "sp.csr_matrix | None":
    """``a`` with column j scaled by ``|x_j|``, x the solution for a fixed generic
    right-hand side, then rows and columns equilibrated (a few Ruiz sweeps); None when
    ``a`` has no LU factorisation (singular for certain) or the solution is not finite."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    n = a.shape[0]
    try:
        lu = splu(a.tocsc())
    except RuntimeError:
        return None
    rng = np.random.default_rng(20150)  # fixed: the check is deterministic
    with np.errstate(all="ignore"):
        x = lu.solve(rng.standard_normal(n) + 1j * rng.standard_normal(n))
    d = np.abs(x)
    if not np.all(np.isfinite(d)) or not d.max() > 0:
        return None
    d = np.where(d > 0, d, d.max())  # (an unknown exactly 0 keeps the largest scale)
    out = sp.csr_matrix(a @ sp.diags(d / d.max()))
    for _ in range(6):
        r = abs(out).max(axis=1).toarray().ravel()
        c = abs(out).max(axis=0).toarray().ravel()
        if not (np.all(r > 0) and np.all(c > 0)):
            return None
        out = sp.csr_matrix(sp.diags(1 / np.sqrt(r)) @ out @ sp.diags(1 / np.sqrt(c)))
    return out


def _extremes(circuit) -> tuple[str, object]:
    """`` (largest R/L/C value: C12 = 1e+308, smallest: …)`` and the location of the
    more extreme of the two (in decades from 1)."""
    from ..circuit.elements import Capacitor, Inductor, Resistor

    vals = [(abs(e.value), e) for e in circuit if isinstance(e, (Resistor, Capacitor, Inductor))]
    if not vals:
        return "", None
    hi, lo = max(vals, key=lambda v: v[0]), min(vals, key=lambda v: v[0])
    worst = max((hi, lo), key=lambda v: abs(math.log10(v[0])))
    return (f" (largest R/L/C value: {hi[1].name} = {hi[0]:g}, smallest: {lo[1].name} = {lo[0]:g})",
            worst[1].location)


def _lu_regular(a: "sp.spmatrix", exact: bool = False) -> bool:
    """True when a sparse LU of ``a`` has no pivot below 1e-8 of the largest (or, with
    ``exact``, merely exists).

    First in a symmetric fill-reducing order (minimum degree on A + Aᵀ, diagonal pivots
    preferred: the balanced MNA pattern is nearly symmetric; a random 1,000-node graph
    0.04 s instead of 0.42 s); a factor that is not clean there is tried again with
    SuperLU's default (COLAMD, partial pivoting) before the answer is no.
    """
    from scipy.sparse.linalg import splu

    a = a.tocsc()
    for kw in (dict(permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1, options=dict(SymmetricMode=True)), {}):
        try:
            lu = splu(a, **kw)
        except RuntimeError:
            continue
        if exact:
            return True
        d = np.abs(lu.U.diagonal())
        if d.size and d.min() > 1e-8 * d.max():
            return True
    return False


# ---- explaining a singular system -----------------------------------------------------

def _unknown_name(system: "MnaSystem", i: int) -> str:
    nn = len(system.nodes)
    return f"V({system.nodes[i]})" if i < nn else f"I({system.branches[i - nn]})"


def _equation_name(system: "MnaSystem", i: int) -> str:
    nn = len(system.nodes)
    return f"KCL at {system.nodes[i]}" if i < nn else f"the branch equation of {system.branches[i - nn]}"


def _loop_text(elements: list[Element]) -> str | None:
    """Nodes of a loop formed by the voltage-defined branches of ``elements``."""
    import networkx as nx

    g = nx.MultiGraph()
    for e in elements:
        if isinstance(e, IdealTransformer):
            g.add_edge(e.p1, e.p2, label=f"{e.name} primary")
            g.add_edge(e.s1, e.s2, label=f"{e.name} secondary")
        elif isinstance(e, TwoTerminal):
            g.add_edge(e.n1, e.n2, label=e.name)
    try:
        cycle = nx.find_cycle(g)
    except nx.NetworkXNoCycle:
        return None
    labels = [g.edges[u, v, k]["label"] for u, v, k in cycle]
    nodes = [cycle[0][0]] + [v for _, v, _ in cycle]
    return f"{_listing(labels)} (around nodes {' → '.join(nodes)})"


def explain_singularity(system: "MnaSystem", rows: list[int], cols: list[int]
                        ) -> tuple[str, object]:
    """Message and location explaining dependent equations ``rows`` and undetermined
    unknowns ``cols`` (MNA indices) in terms of the circuit's elements and nodes."""
    circuit = system.circuit
    nn = len(system.nodes)
    node_rows = [system.nodes[i] for i in rows if i < nn]
    branch_rows = [system.branches[i - nn] for i in rows if i >= nn]
    unknowns = _listing(_unknown_name(system, i) for i in cols)
    undetermined = f"; undetermined: {unknowns}" if cols else ""
    if branch_rows and not node_rows:
        elements = [circuit[name] for name in branch_rows]
        shorted = [e for e in elements if isinstance(e, TwoTerminal) and e.n1 == e.n2]
        if shorted:
            e = shorted[0]
            return (f"{e.name} has both terminals on node {e.n1}: a voltage-defined branch "
                    f"shorted by itself{undetermined}", e.location)
        loop = _loop_text(elements)
        names = _listing(e.name for e in elements)
        if loop is not None:
            return (f"a loop made only of voltage-defined branches (voltage sources, E/H outputs, "
                    f"ideal-transformer windings): {loop}; the branch equations of {names} "
                    f"over-determine its voltages and leave its current undetermined{undetermined}",
                    elements[0].location)
        return (f"the branch equations of {names} are dependent (voltage constraints that "
                f"fix the same voltages twice){undetermined}", elements[0].location)
    eqs = _listing(_equation_name(system, i) for i in rows)
    node_cols = [system.nodes[i] for i in cols if i < nn]
    if node_rows and not branch_rows and node_cols:
        # Nodes whose voltage nothing fixes: say what they hang on.
        group = set(node_cols)
        bridging = [e for a, b, _, e in _edges(circuit) if (a in group) != (b in group)]
        if bridging and all(isinstance(e, _CURRENT_DEFINED) for e in bridging):
            names = _listing(dict.fromkeys(e.name for e in bridging))
            which = (f"node {node_cols[0]} connects" if len(node_cols) == 1
                     else f"nodes {_listing(node_cols)} connect")
            return (f"{which} to the rest of the circuit only through the current-defined "
                    f"branches {names} (I sources, F/G outputs), which cannot fix "
                    f"{'its' if len(node_cols) == 1 else 'their'} voltage; dependent equations: "
                    f"{eqs}{undetermined}", bridging[0].location)
    loc = circuit[branch_rows[0]].location if branch_rows else None
    return f"dependent equations: {eqs}{undetermined}", loc
