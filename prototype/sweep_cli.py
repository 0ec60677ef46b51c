#!/usr/bin/env python3
"""``analyzer sweep`` as it would run with the prototype solver plugged in (issue 16).

    python prototype/sweep_cli.py DECK --probe N1 --probe N2 ... -o out.csv [--stats]

Does what ``analyzer.cli.cmd_sweep`` does — parse, topology checks, the ladder fast
path for banded lossless networks, CSV with 17 significant digits — with two changes,
the ones proposed for ``analyzer/analysis/``:

- the general path (and lossless networks whose first-order form is not banded, e.g.
  2-D grids) is :func:`prototype.fastsweep.SweepPlan` instead of one ``splu`` per point;
- the numerical regularity check (check 5 of :mod:`analyzer.topology`) factors its
  generic point in the plan's fill-reducing order instead of a fresh COLAMD order; only
  if that LU is not clean does the full check run (and produce its diagnostic).

Only for measurement: the ``.ac`` line of the deck gives the frequencies.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))


#: first-order forms of at most this half-bandwidth keep today's banded / modal-split path
#: (beam ladders have 2); wider ones (2-D grids: ~the grid side) take the sparse plan
LADDER_BAND = 8


def regular_in_plan_order(system, plan) -> bool:
    """Check 5's fast case with the plan's order: a clean LU of the balanced pencil at
    the first generic right-half-plane point of :func:`analyzer.topology._check_numerical`."""
    import numpy as np
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    from analyzer.topology import balanced_scale

    G, C = sp.csr_matrix(system.G, dtype=complex), sp.csr_matrix(system.C, dtype=complex)
    with np.errstate(all="ignore"):
        t, d1, d2 = balanced_scale(G, C)
    if not (math.isfinite(t) and t > 0):
        return False
    s = t * complex(math.cos(1.1), math.sin(1.1))
    A = (sp.diags(d1) @ (G + s * C) @ sp.diags(d2)).tocsc()
    p = plan.full_order()
    try:
        lu = splu(A[p][:, p].tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.1,
                  options=dict(SymmetricMode=True))
    except RuntimeError:
        return False
    d = np.abs(lu.U.diagonal())
    return bool(d.size and d.min() > 1e-8 * d.max())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("netlist")
    ap.add_argument("--probe", action="append", required=True)
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--stats", action="store_true", help="print the solver's statistics (JSON) on stderr")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--refine", type=int, default=1)
    a = ap.parse_args(argv)

    import numpy as np

    from analyzer.circuit import canonical_node
    from analyzer.mna import MnaSystem
    from analyzer.netlist import parse_file
    from analyzer.topology import check

    circuit = parse_file(a.netlist)
    check(circuit, matrix=False)  # checks 1-3 (references, floating parts, cut-sets)
    freqs = circuit.ac.frequencies()
    probes = [canonical_node(p) for p in a.probe]
    form = None
    certified = False  # a reciprocal form with independent constraints proves the pencil regular
    if circuit.is_lossless():
        from analyzer.reciprocal import reciprocal_form

        form = reciprocal_form(circuit)
        certified = form is not None and form.certifies_regular
        if form is not None and form._hbw > LADDER_BAND and form.n + form.n_l > 120:
            form = None  # not a ladder: a banded LU of half-bandwidth 58 (lc30) costs 10 ms a point
    info = {}
    if form is not None:  # a ladder: the banded / modal-split path of today
        volts = form.sweep(freqs, probes)
        info["path"] = f"reciprocal ({form.last_sweep_method})"
    else:
        from fastsweep import SweepPlan, SweepStats

        system = MnaSystem.assemble(circuit)
        rows = np.array([system.index(p) for p in probes])
        if not certified:
            from analyzer.topology import _check_structural

            _check_structural(system)  # check 4, structural rank (as today for these)
        plan = SweepPlan(system.G, system.C, system.b, rows)
        if not certified and not regular_in_plan_order(system, plan):
            check(circuit)  # the full check 5: raises its diagnostic for a singular pencil
        st = SweepStats()
        w = 2 * np.pi * freqs
        dc = w == 0
        volts = np.zeros((freqs.size, rows.size), dtype=complex)
        if dc.any():
            volts[dc] = system.solve(np.zeros(1))[:, rows]
        volts[~dc] = plan.solve(w[~dc], refine=a.refine, threads=a.threads, stats=st)
        info.update(path="fastsweep", **{k: v for k, v in st.__dict__.items() if k != "extra"}, **st.extra)
    cols = ["frequency_hz"] + [f"{p}_{part}" for p in probes for part in ("re", "im")]
    table = np.empty((freqs.size, 1 + 2 * len(probes)))
    table[:, 0] = freqs
    table[:, 1::2] = volts.real
    table[:, 2::2] = volts.imag
    fmt = ",".join(["%.17g"] * table.shape[1])
    with open(a.output, "w") as fh:
        fh.write(",".join(cols) + "\n")
        fh.write("\n".join(fmt % tuple(r) for r in table.tolist()) + "\n")
    if a.stats:
        print(json.dumps(info, default=str), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
