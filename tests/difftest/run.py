"""Compare the package with the oracle (and ngspice) on generated decks; collect statistics.

Checks per deck (each a *category* of the statistics):

- ``general``: the general MNA path (:func:`adapter.general_voltages`) vs the oracle;
- ``fast-long`` / ``fast-short`` (reciprocal decks): :func:`adapter.sweep_voltages`
  (the package picks the lossless fast path) on a long sweep (modal superposition for
  small networks) and a 3-point one (direct solves) vs the oracle;
- ``ngspice``: ngspice-39 on :func:`adapter.export_ngspice` of the parsed deck vs the
  oracle of the same deck *with* the exported leak resistors; ``general-vs-ngspice``
  the package's general path on the exported deck itself (leaks, E + V + F) vs ngspice;
- ``resonance``: :func:`adapter.find_resonances` over the deck's band vs the oracle's
  40-digit roots in the region the package says it counted (ω in the band, |Re s| ≤
  k·Im s with k = ``region_slope``: 1, i.e. Q ≥ 1/√2, or wider where its dense path
  took in heavily damped modes): missing / extra modes and the worst relative error of
  s; modes the package lists outside that region are counted apart (``outside``);
- ``edges``: the package's own lowest and highest reported frequencies as the band
  (closed interval): the same modes must come back.

Voltage errors are normwise per point, ``max_p |v − v_ref| / max_p |v_ref|`` (a point
where every reference voltage is 0 is scaled by the sweep's largest), then the worst
point of the deck. An exception of the package is a ``crash`` (AnalyzerError subclasses
are *refusals*, counted apart: the package may decline a deck, it may not raise
anything else or answer wrongly).

Large run: ``cd tests && python -m difftest.run --decks 600 --json out.json``.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
import traceback
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import adapter, generator, oracle

#: ngspice's leak resistors (adapter.export_ngspice's default), Ω
LEAK_OHMS = 1e12
#: points of the long fast-path sweep (> 2 per DOF: the package's modal superposition)
LONG_POINTS = 200
#: oracle roots closer than this (relative) to a band edge are not counted either way
EDGE_RTOL = 1e-6
#: a package mode matches an oracle root within this relative distance in s
MATCH_RTOL = 1e-6


def point_errors(v: np.ndarray, ref: np.ndarray, drive: float = 1.0) -> np.ndarray:
    """Normwise relative error at each point: (F,).

    Scaled by max_p |v_ref| at the point, but by at least 1e-12 of the sweep's largest
    and 1 mV per unit of ``drive`` (the sum of the source magnitudes, A or V): a response
    that is exactly 0 (transformer constraints holding every probe at 0 V, a
    transmission zero) is met by rounding-level volts, ~ε·|drive|·|Z| with |Z| up to
    ~1e5 Ω on these decks, which this floor puts at ≤ 1e-8 even for the worst deck.
    """
    scale = np.max(np.abs(ref), axis=1)
    floor = max(1e-12 * float(np.max(scale, initial=0.0)), 1e-3 * drive)
    return np.max(np.abs(v - ref), axis=1) / np.maximum(scale, floor)


def drive(deck) -> float:
    """Sum of the independent sources' AC magnitudes (A and V alike)."""
    return float(sum(abs(e.value) for e in deck.elements if e.kind in "VI")) or 1.0


@dataclass
class Outcome:
    """One check of one deck: ``error`` (worst point), or ``crash`` / ``refused`` text."""

    error: float | None = None
    crash: str | None = None
    refused: str | None = None
    extra: dict = field(default_factory=dict)


def _guard(fn) -> Outcome:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return fn()
    except adapter.AnalyzerError as exc:
        return Outcome(refused=f"{type(exc).__name__}: {str(exc)[:160]}")
    except Exception as exc:  # noqa: BLE001 — anything else is a bug of the package
        tb = traceback.extract_tb(exc.__traceback__)
        where = next((f"{fr.filename.rsplit('/', 1)[-1]}:{fr.name}:{fr.lineno}"
                      for fr in reversed(tb) if "/analyzer/" in fr.filename), "?")
        return Outcome(crash=f"{type(exc).__name__} at {where}: {str(exc)[:120]}")


def check_general(deck, circuit, m) -> Outcome:
    f = deck.frequencies()
    ref = oracle.solve(m, f, deck.probes)

    def go():
        v = adapter.general_voltages(circuit, f, deck.probes)
        e = point_errors(v, ref, drive(deck))
        return Outcome(error=float(e.max()), extra={"size": m.G.shape[0]})

    return _guard(go)


def check_fast(deck, circuit, m, points: int) -> Outcome:
    f = np.geomspace(deck.fstart * 1.0173, deck.fstop * 0.9871, points)
    ref = oracle.solve(m, f, deck.probes)

    def go():
        v = adapter.sweep_voltages(circuit, f, deck.probes)
        return Outcome(error=float(point_errors(v, ref, drive(deck)).max()))

    return _guard(go)


def check_ngspice(deck, circuit) -> tuple[Outcome, Outcome]:
    """(ngspice vs the oracle with leaks, the package's general path on the exported deck
    — leaks and E + V + F included — vs ngspice)."""
    exported = adapter.export_ngspice(circuit, leak_resistance=LEAK_OHMS)
    for _ in range(2):  # one large run met NaN in ngspice's raw file once (not reproduced)
        with np.errstate(invalid="ignore"):
            raw = adapter.ngspice.run_ac(exported)
        f = raw.frequency_hz
        vs = np.stack([raw.voltage(p) for p in deck.probes], axis=1)
        # the frequencies too: a run gave seed 89 a NaN error once (not reproduced), as a
        # non-finite frequency vector would
        if np.all(np.isfinite(vs)) and np.all(np.isfinite(f)) and f.size:
            break
    else:
        bad = Outcome(refused="ngspice wrote non-finite values (twice)")
        return bad, bad
    leaky = oracle.assemble(oracle.with_leaks(deck, LEAK_OHMS), deck.nodes)
    ng = Outcome(error=float(point_errors(vs, oracle.solve(leaky, f, deck.probes), drive(deck)).max()))

    def go():
        v = adapter.general_voltages(adapter.parse(exported), f, deck.probes)
        return Outcome(error=float(point_errors(v, vs, drive(deck)).max()))

    return ng, _guard(go)


def _match(found: list[complex], roots: list[complex]) -> tuple[int, int, list[tuple[int, float]]]:
    """Greedy matching of package modes with oracle roots (ascending): (missing, extra,
    [(root index, relative distance in s), ...] of the matched)."""
    free = list(range(len(found)))
    missing, matched = 0, []
    for i, r in enumerate(roots):
        j = min(free, key=lambda j: abs(found[j] - r)) if free else None
        d = abs(found[j] - r) / abs(r) if j is not None else math.inf
        if d <= MATCH_RTOL:
            free.remove(j)
            matched.append((i, d))
        else:
            missing += 1
    return missing, len(free), matched


#: the widest region the oracle's roots are collected in (the package's MAX_SLOPE)
ROOT_SLOPE = 1e3


def check_resonances(deck, circuit, roots) -> Outcome:
    """Completeness and accuracy of the package's list against the oracle's roots
    (collected with |Re s| ≤ ROOT_SLOPE·Im s, then cut to the package's region).
    ``error``: the worst relative error in s of a matched mode whose root converged to
    40 digits (simple roots); roots within EDGE_RTOL of the region's boundary are set
    aside together with any package mode that matches them."""
    lo, hi = 2 * math.pi * deck.fstart, 2 * math.pi * deck.fstop

    def go():
        res = adapter.find_resonances(circuit, deck.fstart, deck.fstop)
        k = float(getattr(res, "region_slope", 1.0))

        def on_edge(s: complex) -> bool:
            return (abs(s.imag - lo) <= EDGE_RTOL * lo or abs(s.imag - hi) <= EDGE_RTOL * hi
                    or abs(abs(s.real) - k * s.imag) <= EDGE_RTOL * abs(s))

        inside = [(s, ok) for s, ok in roots if abs(s.real) <= k * s.imag]
        found = [complex(r.s) for r in res.resonances]
        keep = [(s, ok) for s, ok in inside if not on_edge(s)]
        edge = [s for s, _ in roots if on_edge(s)]
        found = [z for z in found if not any(abs(z - s) <= MATCH_RTOL * abs(s) for s in edge)]
        # modes listed although outside the region the package counts
        outside = [z for z in found if abs(z.real) > k * z.imag * (1 + EDGE_RTOL)]
        found = [z for z in found if z not in outside]
        missing, extra, matched = _match(found, [s for s, _ in keep])
        worst = max((d for i, d in matched if keep[i][1]), default=0.0)
        return Outcome(error=worst, extra={
            "roots": len(keep), "found": len(found), "missing": missing, "extra": extra,
            "outside": len(outside), "low_q": sum(1 for s, _ in keep if abs(s.real) > s.imag),
            "undamped": sum(1 for s, _ in keep if abs(s.real) <= 1e-9 * abs(s)),
            "unrefined": sum(1 for i, _ in matched if not keep[i][1]), "warnings": len(res.warnings),
            "frequencies_hz": [r.frequency_hz for r in res.resonances]})

    return _guard(go)


def check_edges(deck, circuit, freqs: list[float]) -> Outcome:
    """The band [f_first, f_last] of the package's own frequencies must give them back."""
    if len(freqs) < 1:
        return Outcome(error=0.0, extra={"skipped": True})
    a, b = min(freqs), max(freqs)
    if b <= a:
        a, b = a * (1 - 1e-3), b  # a single mode: its frequency as the upper edge
    want = sum(1 for f in freqs if a <= f <= b)

    def go():
        res = adapter.find_resonances(circuit, a, b)
        got = len(res.resonances)
        return Outcome(error=float(abs(got - want)), extra={"want": want, "got": got,
                                                            "warnings": len(res.warnings)})

    return _guard(go)


def run_deck(deck, *, use_ngspice: bool, precise: bool) -> dict[str, Outcome]:
    """Every check of one deck: category name → Outcome."""
    out: dict[str, Outcome] = {}
    m = oracle.assemble(deck.elements, deck.nodes)
    try:
        circuit = adapter.parse(deck.text)
    except Exception as exc:  # noqa: BLE001
        out["parse"] = Outcome(crash=f"{type(exc).__name__}: {exc}")
        return out
    out["general"] = check_general(deck, circuit, m)
    if deck.category == "reciprocal":
        out["fast-long"] = check_fast(deck, adapter.parse(deck.text), m, LONG_POINTS)
        out["fast-short"] = check_fast(deck, adapter.parse(deck.text), m, 3)
    if use_ngspice:
        try:
            out["ngspice"], out["general-vs-ngspice"] = check_ngspice(deck, circuit)
        except Exception as exc:  # noqa: BLE001
            out["ngspice"] = Outcome(crash=f"{type(exc).__name__}: {str(exc)[:160]}")
    roots = oracle.natural_frequencies(deck, deck.fstart, deck.fstop, precise=precise, slope=ROOT_SLOPE)
    r = check_resonances(deck, adapter.parse(deck.text), roots)
    out["resonance"] = r
    if r.error is not None:
        out["edges"] = check_edges(deck, adapter.parse(deck.text), r.extra["frequencies_hz"])
    return out


def sample(seeds, *, use_ngspice: bool | None = None, precise: bool = True,
           max_nodes: int = 8, progress=None) -> list[tuple[generator.Deck, dict[str, Outcome]]]:
    """Run every check on the decks of ``seeds``; ngspice where installed (default)."""
    if use_ngspice is None:
        use_ngspice = adapter.ngspice.executable() is not None
    results = []
    for k, seed in enumerate(seeds):
        deck = generator.draw(seed, oracle.well_posed, max_nodes=max_nodes)
        results.append((deck, run_deck(deck, use_ngspice=use_ngspice, precise=precise)))
        if progress:
            progress(k, deck, results[-1][1])
    return results


def summarize(results) -> dict:
    """Per category: decks, crashes, refusals, errors beyond 1e-6 / 1e-9, worst and median
    error with the seed of the worst; resonance totals."""
    stats: dict[str, dict] = {}
    for deck, outs in results:
        for name, o in outs.items():
            key = f"{name}/{deck.category}"
            for k in (name, key):
                s = stats.setdefault(k, {"decks": 0, "crash": 0, "refused": 0, "errors": [],
                                         "seeds": [], "crashes": {}, "gt1e-6": 0, "gt1e-9": 0})
                s["decks"] += 1
                if o.crash:
                    s["crash"] += 1
                    s["crashes"].setdefault(o.crash.split(":")[0] + ":" + o.crash.split(":")[1]
                                            if ":" in o.crash else o.crash, []).append(deck.seed)
                elif o.refused:
                    s["refused"] += 1
                elif o.error is not None:
                    # a NaN error counts as the worst there is (it must not hide from the
                    # counts or poison the median)
                    s["errors"].append(o.error if o.error == o.error else math.inf)
                    s["seeds"].append(deck.seed)
                    s["gt1e-6"] += o.error > 1e-6
                    s["gt1e-9"] += o.error > 1e-9
                if name == "resonance" and o.error is not None:
                    for f in ("roots", "found", "missing", "extra", "outside", "low_q", "undamped", "unrefined"):
                        s[f] = s.get(f, 0) + o.extra[f]
                    for f in ("missing", "extra"):
                        if o.extra[f]:
                            s.setdefault(f + "_seeds", []).append(deck.seed)
                if name == "edges" and o.error is not None and not o.extra.get("skipped"):
                    s["short"] = s.get("short", 0) + int(o.extra["got"] < o.extra["want"])
                    s["empty"] = s.get("empty", 0) + int(o.extra["got"] == 0 < o.extra["want"])
                    if o.extra["got"] != o.extra["want"]:
                        s.setdefault("edge_seeds", []).append(deck.seed)
    for s in stats.values():
        e = np.asarray(s.pop("errors"))
        seeds = s.pop("seeds")
        if e.size:
            i = int(np.argmax(e))
            s["worst"], s["worst_seed"], s["median"] = float(e[i]), int(seeds[i]), float(np.median(e))
            s["bad_seeds_1e-6"] = [sd for sd, x in zip(seeds, e) if x > 1e-6][:20]
        s["crashes"] = {k: v[:10] + ([f"... {len(v)} in all"] if len(v) > 10 else [])
                        for k, v in s["crashes"].items()}
    return dict(sorted(stats.items()))


def table(stats: dict) -> str:
    """The statistics as a fixed-width text table (one row per category)."""
    rows = [f"{'check/category':32s} {'decks':>5s} {'crash':>5s} {'refuse':>6s} {'>1e-9':>5s} "
            f"{'>1e-6':>5s} {'median':>9s} {'worst':>9s} {'seed':>5s}  resonances / edges"]
    for k, s in stats.items():
        if k.startswith("_"):
            continue
        extra = ""
        if "roots" in s:
            extra = (f"roots {s['roots']} found {s['found']} missing {s['missing']} extra {s['extra']}"
                     f" (undamped {s['undamped']}, unrefined {s['unrefined']}; listed outside the"
                     f" declared region: {s['outside']}; heavily damped, |Q| < 0.707: {s.get('low_q', 0)})")
        if "short" in s:
            extra = f"short {s['short']} empty {s['empty']}"
        med = f"{s['median']:9.1e}" if "median" in s else f"{'-':>9s}"
        worst = f"{s['worst']:9.1e}" if "worst" in s else f"{'-':>9s}"
        seed = f"{s.get('worst_seed', '-'):>5}"
        rows.append(f"{k:32s} {s['decks']:5d} {s['crash']:5d} {s['refused']:6d} {s['gt1e-9']:5d} "
                    f"{s['gt1e-6']:5d} {med} {worst} {seed}  {extra}")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m difftest.run", description=__doc__.split("\n")[0])
    ap.add_argument("--decks", type=int, default=600, help="number of decks (seeds first..first+N-1)")
    ap.add_argument("--first", type=int, default=0, help="first seed")
    ap.add_argument("--max-nodes", type=int, default=8, help="most top-level nodes per deck")
    ap.add_argument("--no-ngspice", action="store_true")
    ap.add_argument("--no-mp", action="store_true", help="double-precision roots only")
    ap.add_argument("--json", help="write the statistics here")
    args = ap.parse_args(argv)
    t0 = time.time()

    def progress(k, deck, outs):
        if (k + 1) % 50 == 0:
            print(f"{k + 1} decks, {time.time() - t0:.0f} s", file=sys.stderr, flush=True)

    res = sample(range(args.first, args.first + args.decks), use_ngspice=False if args.no_ngspice else None,
                 precise=not args.no_mp, max_nodes=args.max_nodes, progress=progress)
    stats = summarize(res)
    stats["_run"] = {"decks": args.decks, "first": args.first, "max_nodes": args.max_nodes,
                     "seconds": round(time.time() - t0, 1),
                     "categories": {c: sum(1 for d, _ in res if d.category == c) for c in generator.CATEGORIES}}
    text = json.dumps(stats, indent=1, default=str)
    if args.json:
        with open(args.json, "w") as fh:
            fh.write(text + "\n")
    print(table(stats))
    for k, s in stats.items():
        if not k.startswith("_") and "/" not in k and s["crashes"]:
            print(f"crashes in {k}: {s['crashes']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
