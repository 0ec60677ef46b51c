"""Issue 17 item 6: a uniformly random RLC graph, the package's general path vs ngspice.

``cd tests && python -m difftest.bench_fill --nodes 1000 --points 20`` writes the deck,
sweeps it with :func:`adapter.general_voltages` and with ngspice (same ``.ac`` points),
checks that the two agree, and prints both wall times and the fill of SuperLU's
factorisation under its default ordering (COLAMD) and minimum degree on A + Aᵀ (the
ordering SuperLU is told to use by proposals/item6-ordering.patch).

The graph: a random spanning tree (each node attached to a uniformly chosen earlier
one) plus random chords, 2.2 branches per node in all, each R 0.5–2 kΩ, L 0.5–2 mH or
C 0.5–2 µF with equal odds; every 50th node has 10 kΩ to ground; a 1 A drive at n0.
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

from . import adapter


def random_graph_deck(nodes: int, seed: int = 1, branches_per_node: float = 2.2,
                      points: int = 20) -> str:
    """The deck text (see the module docstring); ``.ac dec points 10 10k``."""
    rng = np.random.default_rng(seed)
    base = {"R": 1e3, "L": 1e-3, "C": 1e-6}
    lines = [f"* random RLC graph: {nodes} nodes, seed {seed}"]
    count = 0

    def branch(a: int, b: int) -> None:
        nonlocal count
        k = str(rng.choice(list("RLC")))
        count += 1
        lines.append(f"{k}{count} n{a} {'0' if b < 0 else f'n{b}'} {base[k] * rng.uniform(0.5, 2.0)!r}")

    for i in range(1, nodes):
        branch(i, int(rng.integers(0, i)))
    for _ in range(int(branches_per_node * nodes) - (nodes - 1)):
        a, b = rng.choice(nodes, 2, replace=False)
        branch(int(a), int(b))
    for i in range(0, nodes, 50):
        lines.append(f"RG{i} n{i} 0 1e4")
    lines += ["I1 0 n0 AC 1", f".ac dec {points} 10 10000", ".end"]
    return "\n".join(lines) + "\n"


def fill(circuit, f_hz: float) -> dict[str, int]:
    """nnz(L + U) of SuperLU on the MNA matrix at ``f_hz`` under two orderings (this uses
    the package's MnaSystem only to get the matrix)."""
    from scipy.sparse.linalg import splu

    A = adapter.mna_matrix(circuit, 2 * math.pi * f_hz)
    out = {"nnz(A)": int(A.nnz)}
    for spec, kw in (("COLAMD", {}), ("MMD_AT_PLUS_A", dict(diag_pivot_thresh=0.1, options=dict(SymmetricMode=True)))):
        lu = splu(A, permc_spec=spec, **kw)
        out[spec] = int(lu.L.nnz + lu.U.nnz)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m difftest.bench_fill", description=__doc__.split("\n")[0])
    ap.add_argument("--nodes", type=int, default=1000)
    ap.add_argument("--points", type=int, default=10, help="points per decade, 10 Hz .. 10 kHz")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-ngspice", action="store_true")
    args = ap.parse_args(argv)
    text = random_graph_deck(args.nodes, args.seed, points=args.points)
    circuit = adapter.parse(text)
    f = circuit.ac.frequencies()
    probes = ["n0", f"n{args.nodes // 2}", f"n{args.nodes - 1}"]
    print("fill:", fill(circuit, 1e3))
    t = time.perf_counter()
    ours = adapter.general_voltages(circuit, f, probes)
    t_ours = time.perf_counter() - t
    print(f"package general path: {f.size} points, {t_ours:.1f} s")
    if not args.no_ngspice and adapter.ngspice.executable():
        deck = adapter.export_ngspice(circuit)  # 1e12 Ω leaks: without them the DC operating point fails (ngspice-39 then crashes)
        t = time.perf_counter()
        raw = adapter.ngspice.run_ac(deck, timeout=3600)
        t_ng = time.perf_counter() - t
        ng = np.stack([raw.voltage(p) for p in probes], axis=1)
        err = np.max(np.abs(ours - ng)) / np.max(np.abs(ng))
        print(f"ngspice: {raw.frequency_hz.size} points, {t_ng:.1f} s; largest difference {err:.1e} "
              "of the largest voltage")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
