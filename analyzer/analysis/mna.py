"""Modified nodal analysis: assemble ``(G + jωC)·x = b`` once, solve at many ω.

Each element writes its own entries through :meth:`Element.stamp`; this module
only owns the bookkeeping (unknown numbering, sparse triplets) and the solvers.
No conductance is added anywhere: a lossless network stays lossless.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..circuit.builder import Circuit
from ..circuit.elements import canonical_node
from ..errors import SingularCircuitError

# Dense batched solves beat per-point sparse LU only for small systems (measured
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

    def solve(self, omega: np.ndarray, rhs: np.ndarray | None = None,
              rows: np.ndarray | None = None) -> np.ndarray:
        """Solve at each angular frequency.

        Parameters
        ----------
        omega : (F,) rad/s
        rhs : (N,) or None (the circuit's own sources)
        rows : (R,) indices of the unknowns wanted, or None for all of them. Only those
            are kept, so memory is (F, R), never (F, N): a 4,001-node ladder swept at
            1e6 points for one probe needs 16 MB, not 60 GiB.

        Returns
        -------
        (F, N) complex, or (F, R) with ``rows``: the unknowns at each frequency.
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        b = self.b if rhs is None else np.asarray(rhs, dtype=complex)
        n = self.size
        keep = np.arange(n) if rows is None else np.asarray(rows, dtype=int)
        out = np.empty((omega.size, keep.size), dtype=complex)
        if n == 0:
            return out
        if n <= DENSE_LIMIT:
            Gd, Cd = self.G.toarray(), self.C.toarray()
            batch = max(1, DENSE_BATCH_BYTES // (16 * n * n))
            for s in range(0, omega.size, batch):
                w = omega[s:s + batch]
                A = Gd[None, :, :] + (1j * w)[:, None, None] * Cd[None, :, :]
                try:
                    x = np.linalg.solve(A, np.broadcast_to(b, (w.size, n))[..., None])[..., 0]
                except np.linalg.LinAlgError:
                    x = np.array([self._solve_sparse(wk, b) for wk in w])
                self._check_finite(w, x)
                out[s:s + batch] = x[:, keep]
            return out
        for k, wk in enumerate(omega):
            x = self._solve_sparse(wk, b)
            self._check_finite(omega[k:k + 1], x[None, :])
            out[k] = x[keep]
        return out

    def _solve_sparse(self, omega: float, b: np.ndarray) -> np.ndarray:
        from scipy.sparse.linalg import splu

        try:
            return splu(self.matrix(omega)).solve(b)
        except RuntimeError as exc:  # "Factor is exactly singular"
            raise SingularCircuitError(
                f"the MNA matrix is singular at {omega / (2 * np.pi):.6g} Hz ({exc}); "
                "the frequency is exactly a resonance of a lossless network, "
                "or part of the circuit is undetermined"
            ) from None

    @staticmethod
    def _check_finite(omega: np.ndarray, x: np.ndarray) -> None:
        bad = ~np.all(np.isfinite(x), axis=1)
        if np.any(bad):
            f = omega[np.argmax(bad)] / (2 * np.pi)
            raise SingularCircuitError(f"the MNA matrix is singular at {f:.6g} Hz")


def assemble(circuit: Circuit) -> MnaSystem:
    """Assemble the MNA system of ``circuit`` (see :class:`MnaSystem`)."""
    return MnaSystem.assemble(circuit)

