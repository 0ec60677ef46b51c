#!/usr/bin/env python3
"""W10 of issue 16: sweeps of 2-D and random networks, prototype vs today vs ngspice.

For each network of ``scripts/grids.py`` (401-point ``dec`` sweep, 3 probes; lc30: 500
``lin`` points), as whole processes on the same deck:

- ``ngspice -b`` on the deck ``analyzer.spice.export_ngspice`` writes (1 TΩ leaks), with
  ``.save`` of the three probes and, on lossless decks, ``.options noopac``;
- ``analyzer sweep`` as it is today;
- ``prototype/sweep_cli.py``: the same command with :mod:`prototype.fastsweep`;

and in-process the naive per-point ``splu`` loop (sampled points, extrapolated).
Wall *and* CPU seconds (user + sys of the child, ``os.wait4``) are recorded; the
minimum over ``--reps`` runs is reported (the machine is shared: wall time swings 2-5x
with other load, CPU time much less). Accuracy: the prototype's CSV against
ngspice's raw file, relative to the largest probe voltage at each point; on
lossless decks also restricted to points away from sharp resonances, i.e. where the
1 TΩ leaks ngspice needs change the answer by < 1e-7 (measured by solving the leaky
deck with the prototype too: that comparison is solver against solver).

    python prototype/bench_w10.py --reps 3 --json /tmp/w10.json [--only lc40,rlc40]
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "scripts"))
PY = sys.executable


def run(cmd, cwd=None, timeout=3600):
    """(wall s, cpu s, peak MB, returncode, stderr tail) of one child process."""
    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as err, tempfile.TemporaryFile() as out:
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([ROOT] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
        p = subprocess.Popen(cmd, cwd=cwd, stdout=out, stderr=err, env=env)
        _, status, ru = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
        err.seek(0)
        tail = err.read().decode(errors="replace")[-2000:]
    return wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss / 1024, os.waitstatus_to_exitcode(status), tail


def best(cmd, reps, cwd=None):
    runs = [run(cmd, cwd) for _ in range(reps)]
    bad = [r for r in runs if r[3] != 0]
    if bad:
        return dict(error=f"exit {bad[0][3]}: {bad[0][4][-300:]}")
    return dict(wall=min(r[0] for r in runs), cpu=min(r[1] for r in runs), peak_mb=max(r[2] for r in runs),
                walls=[round(r[0], 3) for r in runs], cpus=[round(r[1], 3) for r in runs], stderr=runs[0][4][-600:])


def read_csv(path):
    import numpy as np

    t = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return t[:, 0], t[:, 1::2] + 1j * t[:, 2::2]


def naive_child(deck, probes, sample):
    """In-process naive loop: one splu per point on sampled points; prints JSON."""
    import resource

    import numpy as np
    from scipy.sparse.linalg import splu

    from analyzer.mna import MnaSystem
    from analyzer.netlist import parse_file

    c = parse_file(deck)
    s = MnaSystem.assemble(c)
    f = c.ac.frequencies()
    idx = np.unique(np.linspace(0, f.size - 1, min(sample, f.size)).round().astype(int))
    G, C = s.G.tocsc(), s.C.tocsc()
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    fill = 0
    for k in idx:
        lu = splu((G + (2j * np.pi * f[k]) * C).tocsc())
        lu.solve(s.b)
        fill = max(fill, lu.L.nnz + lu.U.nnz)
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    wall = time.perf_counter() - t0
    cpu = (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)
    print(json.dumps(dict(points=int(f.size), sampled=int(idx.size), wall=wall * f.size / idx.size,
                          cpu=cpu * f.size / idx.size, max_fill=int(fill))))


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--big-reps", type=int, default=1, help="runs of ngspice / today on the big decks")
    ap.add_argument("--only", default="")
    ap.add_argument("--json", default=None)
    ap.add_argument("--skip-today", default="", help="networks whose today-run is skipped (too slow)")
    ap.add_argument("--ngspice-cache", default=None, help="JSON of earlier ngspice rows to reuse")
    ap.add_argument("--naive-points", type=int, default=20)
    ap.add_argument("--child-naive", nargs=3, metavar=("DECK", "PROBES", "SAMPLE"))
    a = ap.parse_args(argv)
    if a.child_naive:
        naive_child(a.child_naive[0], a.child_naive[1].split(","), int(a.child_naive[2]))
        return 0

    import numpy as np

    import grids
    from analyzer.netlist import parse
    from analyzer.ngspice import parse_raw
    from analyzer.spice import export_ngspice

    names = [n for n in grids.BUILDERS if not a.only or n in a.only.split(",")]
    big = {"lc70", "rlc70", "rand5k", "er1k"}
    cache = json.load(open(a.ngspice_cache)) if a.ngspice_cache and os.path.exists(a.ngspice_cache) else {}
    tmp = tempfile.mkdtemp(prefix="w10-")
    ng = shutil.which("ngspice")
    analyzer_cmd = [PY, "-m", "analyzer"]
    rows = {}
    floor = best([PY, "-c", "import numpy, scipy.sparse, scipy.sparse.linalg"], a.reps)
    rows["import_floor"] = floor
    print("import floor", json.dumps(floor), flush=True)
    for name in names:
        net = grids.BUILDERS[name]()
        deck = os.path.join(tmp, f"{name}.cir")
        with open(deck, "w") as fh:
            fh.write(net.text)
        circuit = parse(net.text)
        spice = export_ngspice(circuit)
        leaky = os.path.join(tmp, f"{name}_leaky.cir")
        with open(leaky, "w") as fh:
            fh.write(spice)
        extra = ".save " + " ".join(f"v({p})" for p in net.probes) + "\n" + (".options noopac\n" if net.lossless else "")
        ngdeck = os.path.join(tmp, f"{name}_ng.cir")
        with open(ngdeck, "w") as fh:
            fh.write(spice.replace("\n.end\n", "\n" + extra + ".end\n"))
        probes = sum((["--probe", p] for p in net.probes), [])
        reps = a.big_reps if name in big else a.reps
        row = dict(network=name, lossless=net.lossless, points=net.points)
        raw = os.path.join(tmp, f"{name}.raw")
        if name in cache:
            row["ngspice"] = dict(cache[name]["ngspice"], note="cached from an earlier run of the same deck")
            cached_raw = os.path.join(os.path.dirname(os.path.abspath(a.ngspice_cache)), f"ng_{name}.raw")
            if os.path.exists(cached_raw):
                shutil.copy(cached_raw, raw)
        elif ng:
            row["ngspice"] = best([ng, "-b", "-r", raw, ngdeck], reps, cwd=tmp)
        out_p = os.path.join(tmp, f"{name}_proto.csv")
        row["prototype"] = best([PY, os.path.join(ROOT, "prototype", "sweep_cli.py"), deck, *probes,
                                 "-o", out_p, "--stats"], a.reps)
        stats_line = [ln for ln in row["prototype"].get("stderr", "").splitlines() if ln.startswith("{")]
        row["prototype_stats"] = json.loads(stats_line[-1]) if stats_line else None
        if name not in a.skip_today.split(","):
            row["today"] = best(analyzer_cmd + ["sweep", deck, *probes, "-o", os.path.join(tmp, f"{name}_today.csv")],
                                reps)
        p = subprocess.run([PY, os.path.abspath(__file__), "--child-naive", deck, ",".join(net.probes),
                            str(a.naive_points)], capture_output=True, text=True,
                           env=dict(os.environ, PYTHONPATH=ROOT))
        row["naive_inprocess_extrapolated"] = json.loads(p.stdout.strip().splitlines()[-1]) if p.returncode == 0 else p.stderr[-300:]
        # accuracy
        f_p, v_p = read_csv(out_p)
        if ng or os.path.exists(raw):
            try:
                if not os.path.exists(raw):
                    run([ng, "-b", "-r", raw, ngdeck], cwd=tmp)
                r = parse_raw(open(raw, "rb").read())
                v_n = np.column_stack([r.voltage(p) for p in net.probes])
                scale = np.abs(v_n).max(axis=1)
                err = np.abs(v_p - v_n).max(axis=1) / scale
                acc = dict(freq_match=float(np.abs(r.frequency_hz - f_p).max() / f_p.max()),
                           max=float(err.max()), median=float(np.median(err)),
                           points_above_1e6=int((err > 1e-6).sum()))
                # the leaky deck through the prototype: solver vs solver, and the leak effect
                out_l = os.path.join(tmp, f"{name}_proto_leaky.csv")
                run([PY, os.path.join(ROOT, "prototype", "sweep_cli.py"), leaky, *probes, "-o", out_l])
                _, v_l = read_csv(out_l)
                e_solver = np.abs(v_l - v_n).max(axis=1) / scale
                leak = np.abs(v_l - v_p).max(axis=1) / scale
                away = leak < 1e-7
                acc.update(solver_vs_solver_max=float(e_solver.max()), leak_effect_max=float(leak.max()),
                           away_points=int(away.sum()),
                           max_away=float(err[away].max()) if away.any() else None)
                row["accuracy_vs_ngspice"] = acc
            except Exception as exc:  # noqa: BLE001 (a benchmark row, not library code)
                row["accuracy_vs_ngspice"] = f"{type(exc).__name__}: {exc}"
        for k in ("prototype", "today"):
            if k in row and "cpu" in row.get("ngspice", {}) and "cpu" in row[k]:
                row[f"ratio_{k}_wall"] = row[k]["wall"] / row["ngspice"]["wall"]
                row[f"ratio_{k}_cpu"] = row[k]["cpu"] / row["ngspice"]["cpu"]
        rows[name] = row
        print(json.dumps(row, default=str), flush=True)
        if a.json:
            with open(a.json, "w") as fh:
                json.dump(rows, fh, indent=1, default=str)
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
