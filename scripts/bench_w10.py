"""W10 of ``scripts/bench.py`` (issue 16, issue 17 item 6): AC sweeps of networks that are
not ladders — 2-D LC / RLC grids and random sparse RLC graphs from ``scripts/grids.py``.

Per network, on the same deck (401-point ``dec`` sweep, three probes; lc30: 500 ``lin``
points):

- ``analyzer sweep DECK --probe ... -o out.csv`` as a whole process (what the user waits
  for: start-up, parse, checks, sweep, CSV);
- ``ngspice -b`` on the deck :func:`analyzer.circuit.spice.export_ngspice` writes (1 TΩ
  leaks so that ngspice's operating point exists), with ``.save`` of the three probes and,
  on lossless decks, ``.options noopac``;
- the naive per-point ``splu`` loop on the same MNA matrices, in-process (sampled points,
  scaled to the sweep unless ``--full-baselines``).

Wall *and* CPU seconds (user + sys of the child, ``os.wait4``) are recorded: the machine
is shared and wall time swings with other load far more than CPU time. Accuracy: the
CSV against ngspice's raw file, relative to the largest probe voltage at each point; on
lossless decks also restricted to the points away from sharp resonances, i.e. where the
1 TΩ leaks change the answer by < 1e-7 (measured by sweeping the leaky deck with the
analyzer too; that comparison is solver against solver).
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from typing import Callable

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

import grids  # noqa: E402  (scripts/grids.py, beside this file)

FULL = ("lc30", "lc40", "rlc40", "lc70", "rlc70", "rand5k", "er1k")
BIG = {"lc70", "rlc70", "rand5k", "er1k"}  # one run each (--repeat applies to the others)
# the targets: issue 16 asks ratio <= 0.2 of ngspice on its W10 networks; issue 17 item 6
# asks the uniformly random graph to be no slower than ngspice
TARGET = {"er1k": 1.0}
TARGET_DEFAULT = 0.2


def smoke_networks() -> list[grids.Network]:
    """Small versions of every kind (seconds in all, ngspice included): CI's ``--smoke``."""
    return [grids.grid(8, False), grids.grid(8, True), grids.random_sparse(300),
            grids.random_uniform(100, 200)]


def run_process(cmd: list[str], env: dict, cwd: str | None, timeout: float) -> dict:
    """One child: wall s, CPU s (user + sys), peak RSS MB, exit code, stderr tail."""
    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as errf:
        proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=errf, env=env)
        while True:
            pid, status, ru = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() - t0 > timeout:
                proc.kill()
                pid, status, ru = os.wait4(proc.pid, 0)
                errf.write(b" timeout")
                break
            time.sleep(0.005)
        wall = time.perf_counter() - t0
        errf.seek(0)
        err = errf.read().decode(errors="replace")[-400:]
    return dict(wall=wall, cpu=ru.ru_utime + ru.ru_stime, peak_mb=ru.ru_maxrss / 1024.0,
                rc=os.waitstatus_to_exitcode(status), err=err)


def measure(cmd: list[str], env: dict, cwd: str | None, timeout: float, repeat: int) -> dict:
    """:func:`run_process` ``repeat`` times: median wall and median CPU seconds, largest peak;
    the first failure is returned as it is."""
    runs = []
    for _ in range(max(1, repeat)):
        r = run_process(cmd, env, cwd, timeout)
        if r["rc"] != 0:
            return r
        runs.append(r)
    med = lambda key: sorted(x[key] for x in runs)[len(runs) // 2]  # noqa: E731
    return dict(wall=med("wall"), cpu=med("cpu"), peak_mb=max(x["peak_mb"] for x in runs), rc=0, err="",
                walls=[round(x["wall"], 3) for x in runs], cpus=[round(x["cpu"], 3) for x in runs])


def _read_csv(path: str):
    import numpy as np

    t = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return t[:, 0], t[:, 1::2] + 1j * t[:, 2::2]


def accuracy(csv: str, leaky_csv: str | None, raw: str, probes: list[str]) -> dict:
    """The analyzer's sweep against ngspice's, relative to the largest probe at each point."""
    import numpy as np

    from analyzer.analysis.ngspice import parse_raw

    f, v = _read_csv(csv)
    with open(raw, "rb") as fh:
        r = parse_raw(fh.read())
    vn = np.column_stack([r.voltage(p) for p in probes])
    if vn.shape != v.shape or np.abs(r.frequency_hz - f).max() > 1e-9 * f.max():
        return dict(error=f"ngspice's grid differs: {vn.shape} against {v.shape}")
    scale = np.abs(vn).max(axis=1)
    err = np.abs(v - vn).max(axis=1) / scale
    out = dict(max=float(err.max()), median=float(np.median(err)), points_above_1e6=int((err > 1e-6).sum()))
    if leaky_csv:
        _, vl = _read_csv(leaky_csv)
        leak = np.abs(vl - v).max(axis=1) / scale
        away = leak < 1e-7
        out.update(solver_vs_solver_max=float((np.abs(vl - vn).max(axis=1) / scale).max()),
                   leak_effect_max=float(leak.max()), away_points=int(away.sum()),
                   max_away=float(err[away].max()) if away.any() else None)
    return out


def w10(smoke: bool, cli: list[str] | None, ngspice: str | None, tmp: str, env: dict, repeat: int,
        timeout: float, naive: Callable[[str, str], object], row: Callable[..., object],
        only: set[str] | None = None) -> tuple[list, list[str]]:
    """The W10 rows. ``naive(deck, workload)`` returns the naive-loop row (bench.py's child
    runner); ``row(workload, variant, seconds, points, per_point_ms, peak_mb, note, extra)``
    makes a row. ``only``: network names to run (default all)."""
    from analyzer.circuit.netlist import parse
    from analyzer.circuit.spice import export_ngspice

    nets = smoke_networks() if smoke else [grids.BUILDERS[k]() for k in FULL]
    if only:
        nets = [n for n in nets if n.name in only]
    rows, notes = [], []
    for net in nets:
        wl = f"W10 {net.name}"
        deck = os.path.join(tmp, f"{net.name}.cir")
        with open(deck, "w") as fh:
            fh.write(net.text)
        reps = 1 if net.name in BIG else repeat
        probes = sum((["--probe", p] for p in net.probes), [])
        csv = os.path.join(tmp, f"{net.name}.csv")
        an = None
        if cli is None:
            rows.append(row(wl, "analyzer sweep (process)", None, note="skipped: no CLI"))
        else:
            an = measure(cli + ["sweep", deck, *probes, "-o", csv], env, tmp, timeout, reps)
            if an["rc"] != 0:
                rows.append(row(wl, "analyzer sweep (process)", None,
                                note=f"failed (exit {an['rc']}): {an['err'].strip()[-160:]}"))
                an = None
        spice = export_ngspice(parse(net.text))
        leaky = os.path.join(tmp, f"{net.name}_leaky.cir")
        with open(leaky, "w") as fh:
            fh.write(spice)
        ng = None
        raw = os.path.join(tmp, f"{net.name}.raw")
        if ngspice:
            extra = ".save " + " ".join(f"v({p})" for p in net.probes) + "\n"
            extra += ".options noopac\n" if net.lossless else ""
            ngdeck = os.path.join(tmp, f"{net.name}_ng.cir")
            with open(ngdeck, "w") as fh:
                fh.write(spice.replace("\n.end\n", "\n" + extra + ".end\n"))
            ng = measure([ngspice, "-b", "-r", raw, ngdeck], env, tmp, timeout, reps)
            if ng["rc"] != 0 or not os.path.exists(raw):
                notes.append(f"{wl}: ngspice failed (exit {ng['rc']}): {ng['err'].strip()[-160:]}")
                ng = None
        acc = None
        if an is not None and ng is not None:
            leaky_csv = None
            if net.lossless:  # the leak effect, so that points away from sharp resonances are known
                leaky_csv = os.path.join(tmp, f"{net.name}_leaky.csv")
                r = run_process(cli + ["sweep", leaky, *probes, "-o", leaky_csv], env, tmp, timeout)
                leaky_csv = leaky_csv if r["rc"] == 0 else None
            try:
                acc = accuracy(csv, leaky_csv, raw, net.probes)
            except (OSError, ValueError, KeyError) as exc:  # a benchmark row, not library code
                acc = dict(error=f"{type(exc).__name__}: {exc}")
        if an is not None:
            extra = dict(cpu_s=an["cpu"], walls=an["walls"], cpus=an["cpus"], lossless=net.lossless)
            note = f"cpu {an['cpu']:.3f} s"
            if acc is not None:
                extra["vs_ngspice"] = acc
                if "max" in acc:
                    note += f"; vs ngspice max {acc['max']:.1e}"
                    if acc.get("max_away") is not None:
                        note += f", {acc['max_away']:.1e} at {acc['away_points']}/{net.points} points " \
                                "away from sharp resonances"
            rows.append(row(wl, "analyzer sweep (process)", an["wall"], net.points,
                            1e3 * an["wall"] / net.points, an["peak_mb"], note, extra))
        if ng is not None:
            rows.append(row(wl, "ngspice -b (process)", ng["wall"], net.points, 1e3 * ng["wall"] / net.points,
                            ng["peak_mb"], f"cpu {ng['cpu']:.3f} s",
                            dict(cpu_s=ng["cpu"], walls=ng["walls"], cpus=ng["cpus"])))
        rows.append(naive(deck, wl))
    return rows, notes


def ratios(rows: list) -> dict:
    """analyzer / ngspice per W10 network, wall and CPU, with the issue's target."""
    out = {}
    by: dict[str, dict] = {}
    for r in rows:
        if r.workload.startswith("W10") and r.seconds is not None:
            by.setdefault(r.workload, {})[r.variant.split()[0]] = r
    for wl, d in by.items():
        a, n = d.get("analyzer"), d.get("ngspice")
        if a is None or n is None:
            continue
        t = TARGET.get(wl.split()[1], TARGET_DEFAULT)
        out[f"{wl} analyzer / ngspice, wall (target <= {t:g})"] = a.seconds / n.seconds
        out[f"{wl} analyzer / ngspice, cpu (target <= {t:g})"] = a.extra["cpu_s"] / n.extra["cpu_s"]
    return out
