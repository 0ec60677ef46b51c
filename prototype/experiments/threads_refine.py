#!/usr/bin/env python3
"""Issue 16 experiment: frequency blocks on 1 vs 2 threads, and the cost of refinement.

For each network, the prototype's whole in-process sweep (plan excluded) with
threads=1 and 2 and refine=0 (residual-driven only) and 1 (one forced step):
minimum wall and CPU over ``--reps`` runs, the largest backward error, and the error
against the long-double reference at 8 points.
"""
import json
import os
import resource
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from common import load, reference, rel_err, sample  # noqa: E402
from fastsweep import SweepPlan, SweepStats  # noqa: E402


def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


reps = int(os.environ.get("REPS", "2"))
for name in sys.argv[1:]:
    case = load(name)
    w = 2 * np.pi * case.f
    plan = SweepPlan(case.G, case.C, case.b, case.rows)
    idx = sample(case.f, 8)
    refs = {k: reference(case, w[k])[case.rows] for k in idx}
    for threads, refine in ((1, 0), (2, 0), (1, 1), (2, 1)):
        walls, cpus = [], []
        for _ in range(reps):
            st = SweepStats()
            t, c = time.perf_counter(), cpu()
            V = plan.solve(w, refine=refine, threads=threads, stats=st)
            walls.append(time.perf_counter() - t)
            cpus.append(cpu() - c)
        err = max(rel_err(V[k], refs[k]) for k in idx)
        print(json.dumps(dict(network=name, threads=st.threads, refine=refine, wall=min(walls), cpu=min(cpus),
                              steps=st.refine_steps, repivoted=st.repivoted, backward=st.backward_error,
                              err=err, n=st.n, fill=st.fill, real=st.real)), flush=True)
