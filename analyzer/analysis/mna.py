"""Modified nodal analysis: assemble ``(G + jωC)·x = b`` once, solve at many ω.

Each element writes its own entries through :meth:`Element.stamp`; this module
only owns the bookkeeping (unknown numbering, sparse triplets) and the choice of solver:
batched dense LU for small systems, the planned sparse sweep
(:mod:`analyzer.analysis.sparse_sweep`) above.
No conductance is added anywhere: a lossless network stays lossless.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..circuit.builder import Circuit
from ..circuit.elements import canonical_node
from ..errors import SingularCircuitError
from .sparse_sweep import REFINE_BERR, REFINE_STEPS, SweepPlan, SweepStats, equilibration_factors

# Dense batched solves beat the planned sparse sweep only for small systems (measured
# crossover near 60 unknowns on a 2-core machine).
DENSE_LIMIT = 48
# Memory budget for one batch of dense (F, N, N) complex matrices, bytes.
DENSE_BATCH_BYTES = 64 * 2**20


class _Triplets:
    """Collects COO entries for G, C and the right-hand side b."""

    def __init__(self, node_index: dict[str, int], branch_index: dict[str, int], size: int):
        self._node_index = node_index
        self._branch_index = branch_index
        self.size = size
        self.gi: list[int] = []
        self.gj: list[int] = []
        self.gv: list[complex] = []
        self.ci: list[int] = []
        self.cj: list[int] = []
        self.cv: list[complex] = []
        self.b = np.zeros(size, dtype=complex)

    def node(self, name: str) -> int:
        return -1 if name == "0" else self._node_index[name]

    def branch(self, element_name: str) -> int:
        return self._branch_index[element_name.lower()]

    def g(self, i: int, j: int, value: complex) -> None:
        if i >= 0 and j >= 0 and value != 0:
            self.gi.append(i)
            self.gj.append(j)
            self.gv.append(value)

    def c(self, i: int, j: int, value: complex) -> None:
        if i >= 0 and j >= 0 and value != 0:
            self.ci.append(i)
            self.cj.append(j)
            self.cv.append(value)

    def rhs(self, i: int, value: complex) -> None:
        if i >= 0:
            self.b[i] += value

    def matrices(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        def build(i, j, v):
            v = np.asarray(v, dtype=complex) if v else np.zeros(0)
            if v.size and not np.any(v.imag):
                v = v.real
            return sp.csr_matrix((v, (i, j)), shape=(self.size, self.size), dtype=v.dtype if v.size else float)

        return build(self.gi, self.gj, self.gv), build(self.ci, self.cj, self.cv)


@dataclass
class MnaSystem:
    """The assembled MNA system of a circuit.

    Unknowns: ``nodes`` voltages (V) first, then ``branches`` currents (A).
    ``G`` and ``C`` are sparse ``(N, N)``; ``b`` is ``(N,)`` complex.
    """

    circuit: Circuit
    nodes: list[str]
    branches: list[str]
    G: sp.csr_matrix
    C: sp.csr_matrix
    b: np.ndarray
    node_index: dict[str, int] = field(repr=False)
    branch_index: dict[str, int] = field(repr=False)
    _plans: dict = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def assemble(cls, circuit: Circuit) -> "MnaSystem":
        circuit.resolve_references()
        nodes = circuit.nodes
        node_index = {n: i for i, n in enumerate(nodes)}
        branch_elems = [e for e in circuit if e.has_branch]
        branch_index = {e.key: len(nodes) + k for k, e in enumerate(branch_elems)}
        t = _Triplets(node_index, branch_index, len(nodes) + len(branch_elems))
        for e in circuit:
            e.stamp(t)
        G, C = t.matrices()
        return cls(circuit, nodes, [e.name for e in branch_elems], G, C, t.b, node_index, branch_index)

    @property
    def size(self) -> int:
        return self.G.shape[0]

    def index(self, node: str) -> int:
        """Row of a node voltage in the unknown vector."""
        name = canonical_node(node)
        if name == "0":
            raise KeyError("ground has no unknown (its voltage is 0)")
        try:
            return self.node_index[name]
        except KeyError:
            raise KeyError(f"no node named {node!r}") from None

    def branch_row(self, element: str) -> int:
        try:
            return self.branch_index[element.lower()]
        except KeyError:
            raise KeyError(f"element {element!r} has no branch current") from None

    def matrix(self, omega: float) -> sp.csc_matrix:
        """``G + jωC`` at one angular frequency (rad/s)."""
        return (self.G + (1j * omega) * self.C).tocsc()

    def solve(self, omega: np.ndarray, rhs: np.ndarray | None = None, *, rows=None,
              stats: SweepStats | None = None) -> np.ndarray:
        """Solve at each angular frequency.

        Parameters
        ----------
        omega : (F,) rad/s, ≥ 0
        rhs : (N,) or None (the circuit's own sources)
        rows : the unknowns wanted, (P,) indices (default every unknown); only these are
            returned, and the sparse path may eliminate the others it can (inductor
            branch currents) instead of solving for them.
        stats : a :class:`~analyzer.analysis.sparse_sweep.SweepStats` to fill in: the
            method, the componentwise backward error of every point, …

        Returns
        -------
        (F, P) complex (P = N without ``rows``): the unknowns at each frequency.

        Up to :data:`DENSE_LIMIT` unknowns: batched dense LU (LAPACK) of the equilibrated
        matrices with iterative refinement of the points that need it; above, the
        planned sparse sweep of :mod:`analyzer.analysis.sparse_sweep` (one fill-reducing
        order, real arithmetic for lossless structures, equilibration, refinement).
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        b = self.b if rhs is None else np.asarray(rhs, dtype=complex)
        n = self.size
        rows = np.arange(n) if rows is None else np.asarray(rows, dtype=np.int64)
        st = stats if stats is not None else SweepStats()
        st.n = st.n_full = n
        st.points = omega.size
        if n == 0:
            st.point_errors = np.zeros(omega.size)
            return np.zeros((omega.size, rows.size), dtype=complex)
        if n <= DENSE_LIMIT:
            out = self._solve_dense(omega, b, st)[:, rows]
        else:
            out = self._solve_planned(omega, b, rows, st, rhs is None)
        self._check_finite(omega, out)
        return out

    def _solve_planned(self, omega: np.ndarray, b: np.ndarray, rows: np.ndarray, st: SweepStats,
                       own: bool) -> np.ndarray:
        """The sparse path: a :class:`SweepPlan` (cached per ``rows`` for the circuit's own
        sources), its DC points by a plan without condensation."""
        key = rows.tobytes()
        plan = self._plans.get(key) if own else None
        if plan is None:
            plan = SweepPlan(self.G, self.C, b, rows)
            if own:
                self._plans = {key: plan}  # one plan kept: a sweep's probes
        out = np.empty((omega.size, rows.size), dtype=complex)
        dc = omega == 0
        if np.any(~dc):
            out[~dc] = plan.solve(omega[~dc], stats=st)
        if np.any(dc):
            st_dc = SweepStats()
            out[dc] = SweepPlan(self.G, self.C, b, rows, condense=False).solve(omega[dc], stats=st_dc)
            errs = np.zeros(omega.size)
            errs[~dc] = st.point_errors if np.any(~dc) else 0.0
            errs[dc] = st_dc.point_errors
            st.point_errors = errs
            st.backward_error = float(errs.max(initial=0.0))
            st.repivoted += st_dc.repivoted
            st.refine_steps += st_dc.refine_steps
            if not np.any(~dc):
                st.n, st.nnz, st.fill, st.order = st_dc.n, st_dc.nnz, st_dc.fill, st_dc.order
        st.points = omega.size
        st.n_full = self.size
        return out

    def _solve_dense(self, omega: np.ndarray, b: np.ndarray, st: SweepStats) -> np.ndarray:
        """Batched dense LU of the equilibrated matrices; each point refined (?gerfs's
        rule) while its componentwise backward error is above 4ε and halves. (F, N)."""
        n = self.size
        out = np.empty((omega.size, n), dtype=complex)
        berrs = np.zeros(omega.size)
        Gd, Cd = self.G.toarray(), self.C.toarray()
        aG, aC = np.abs(Gd), np.abs(Cd)
        batch = max(1, DENSE_BATCH_BYTES // (48 * n * n))
        steps_total = 0
        for s in range(0, omega.size, batch):
            w = omega[s:s + batch]
            A = Gd[None, :, :] + (1j * w)[:, None, None] * Cd[None, :, :]
            absA = aG[None] + np.abs(w)[:, None, None] * aC[None]  # ≥ |A|, cheap
            r, c = equilibration_factors(absA)
            As = r[:, :, None] * A * c[:, None, :]
            bb = np.broadcast_to(b, (w.size, n))
            try:
                x = c * np.linalg.solve(As, (r * bb)[..., None])[..., 0]
            except np.linalg.LinAlgError:  # an exactly singular point: find which
                for k, wk in enumerate(w):
                    try:
                        np.linalg.solve(As[k], r[k] * b)
                    except np.linalg.LinAlgError:
                        raise SingularCircuitError(
                            f"the MNA matrix is singular at {wk / (2 * np.pi):.6g} Hz; the frequency is "
                            "exactly a resonance of a lossless network, or part of the circuit is "
                            "undetermined") from None
                raise  # pragma: no cover - the batch failed but no single point did
            berr = _berr_batch(A, absA, x, bb)
            live = np.ones(w.size, dtype=bool)
            for _ in range(REFINE_STEPS):  # refine only the points that need it
                todo = np.flatnonzero(live & (berr > REFINE_BERR))
                if not todo.size:
                    break
                res = bb[todo] - np.einsum("fij,fj->fi", A[todo], x[todo])
                dx = c[todo] * np.linalg.solve(As[todo], (r[todo] * res)[..., None])[..., 0]
                xn = x[todo] + dx
                bn = _berr_batch(A[todo], absA[todo], xn, bb[todo])
                steps_total += todo.size
                better = bn <= 0.5 * berr[todo]
                x[todo[better]] = xn[better]
                berr[todo[better]] = bn[better]
                live[todo[~better]] = False  # stalled: stop refining it
            out[s:s + w.size] = x
            berrs[s:s + w.size] = berr
        st.method, st.order, st.real, st.condensed = "dense", "", False, False
        st.nnz = int(self.G.nnz + self.C.nnz)
        st.refine_steps = steps_total
        st.point_errors = berrs
        st.backward_error = float(berrs.max(initial=0.0))
        return out

    @staticmethod
    def _check_finite(omega: np.ndarray, x: np.ndarray) -> None:
        bad = ~np.all(np.isfinite(x), axis=1)
        if np.any(bad):
            f = omega[np.argmax(bad)] / (2 * np.pi)
            raise SingularCircuitError(f"the MNA matrix is singular at {f:.6g} Hz")


def _berr_batch(A: np.ndarray, absA: np.ndarray, x: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Componentwise backward errors of a batch: A, absA (F, N, N), x, b (F, N) → (F,)."""
    r = np.abs(b - np.einsum("fij,fj->fi", A, x))
    den = np.einsum("fij,fj->fi", absA, np.abs(x)) + np.abs(b)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(den > 0, r / den, np.where(r > 0, np.inf, 0.0))
    return q.max(axis=1)


def assemble(circuit: Circuit) -> MnaSystem:
    """Assemble the MNA system of ``circuit`` (see :class:`MnaSystem`)."""
    return MnaSystem.assemble(circuit)

