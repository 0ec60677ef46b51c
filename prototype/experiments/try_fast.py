"""Quick check of prototype.fastsweep on one network: time (wall, CPU), error vs reference."""
import resource, sys, time
import numpy as np
from common import load, reference, rel_err, sample
sys.path.insert(0, __import__('os').path.dirname(__import__('os').path.dirname(__import__('os').path.abspath(__file__))))
from fastsweep import SweepPlan, SweepStats

def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF); return r.ru_utime + r.ru_stime

name = sys.argv[1]; threads = int(sys.argv[2]) if len(sys.argv) > 2 else 1
refine = int(sys.argv[3]) if len(sys.argv) > 3 else 1
real = None if len(sys.argv) <= 4 else {'auto': None, 'no': False}[sys.argv[4]]
cond = len(sys.argv) <= 5 or sys.argv[5] != 'nocond'
case = load(name)
w = 2 * np.pi * case.f
t, c = time.perf_counter(), cpu()
plan = SweepPlan(case.G, case.C, case.b, case.rows, real=real, condense=cond)
tp, cp = time.perf_counter() - t, cpu() - c
st = SweepStats()
t, c = time.perf_counter(), cpu()
V = plan.solve(w, refine=refine, threads=threads, stats=st)
ts, cs = time.perf_counter() - t, cpu() - c
idx = sample(case.f, 10)
err = max(rel_err(V[k], reference(case, w[k])[case.rows]) for k in idx)
print(f"{name}: plan {tp:.3f}s wall/{cp:.3f}s cpu; sweep {ts:.3f}s wall/{cs:.3f}s cpu ({1e3*cs/w.size:.2f} ms cpu/pt); "
      f"err {err:.1e}; real={st.real} fill={st.fill} nnz={st.nnz} n={st.n} threads={st.threads} "
      f"cond={st.extra} steps={st.refine_steps} repiv={st.repivoted} be={st.backward_error:.1e}")
