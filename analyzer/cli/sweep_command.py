"""The ``sweep`` command: probe expressions (``vdb(out)``, ``i(V1)`` ...) against frequency,
as CSV, JSON or a plot."""
from __future__ import annotations

import json

from ..errors import AnalyzerError, Location
from . import sweep_measures
from .common import CliError, CommandIO, check_output_suffix, load_solvable


def frequency_axis(args, circuit):
    """Frequencies (Hz) from the command line, defaulting piecewise to ``.ac``."""
    from ..circuit.frequencies import frequency_points

    ac = circuit.ac
    spacing = args.spacing or (ac.spacing if ac else "lin")
    points = args.points if args.points is not None else (ac.points if ac else 101)
    start = args.start if args.start is not None else (ac.fstart if ac else None)
    stop = args.stop if args.stop is not None else (ac.fstop if ac else None)
    if start is None or stop is None:
        raise CliError(f"{args.netlist}: no .ac line; give --start and --stop")
    try:
        return frequency_points(spacing, points, start, stop)
    except AnalyzerError as exc:
        if exc.location is not None:
            raise
        raise CliError(f"sweep {spacing} {points} {start:g} .. {stop:g} Hz: {exc.message}",
                       Location(args.netlist)) from None


def probes_of(args, circuit) -> list:
    """The ``--probe`` expressions parsed and checked against the circuit (every node
    voltage, bare, when none is given). A bad or unknown one is a :class:`CliError`."""
    from ..analysis.probes import Probe, ProbeError, check_probe, parse_probe

    if not args.probe:
        return [Probe(n, "voltage", (n,), None, "complex", bare=True) for n in circuit.nodes]
    nodes = set(circuit.nodes)
    branches = [e.name for e in circuit if e.has_branch]
    probes, seen = [], {}
    for text in args.probe:
        try:
            p = parse_probe(text)
            check_probe(p, nodes, branches)
        except ProbeError as exc:
            msg = exc.message.removeprefix(f"probe {text.strip()!r}: ")
            raise CliError(f"--probe {text}: {msg} in {args.netlist}") from None
        name = p.text if not p.bare else p.nodes[0]
        if name in seen:
            raise CliError(f"--probe {text}: given twice (as --probe {seen[name]})")
        seen[name] = text
        probes.append(p)
    return probes


def signals(circuit, freqs, probes, form, stats=None):
    """What the probes read, as an object with ``voltage(node)`` / ``current(element)``:
    only the probed node voltages (the fast path for lossless networks) unless a probe
    reads a branch current, which needs the general MNA solution (every unknown)."""
    from ..analysis.probes import Signals
    from ..analysis.sweep import sweep, sweep_voltages

    if any(p.kind == "current" for p in probes):
        return sweep(circuit, freqs, stats=stats)
    nodes = list(dict.fromkeys(n for p in probes for n in p.nodes if n != "0"))
    volts = sweep_voltages(circuit, freqs, nodes, form=form, stats=stats) if nodes else None  # (F, P)
    return Signals(freqs.size, {n: volts[:, k] for k, n in enumerate(nodes)}, {})


def probe_columns(probes, source, degrees: bool) -> list[tuple[object, object]]:
    """``[(probe, (F,) values)]``: complex for a bare node, ``v()`` and ``i()``, float otherwise."""
    from ..analysis.probes import ProbeError, probe_values

    try:
        return [(p, probe_values(p, source, degrees=degrees)) for p in probes]
    except ProbeError as exc:
        raise CliError(exc.message) from None


def csv_columns(columns) -> tuple[list[str], list]:
    """CSV header names and ``(F,)`` float columns: ``NODE_re, NODE_im`` for a bare node,
    ``EXPR_re, EXPR_im`` for a complex expression, ``EXPR`` for a real one."""
    names, data = [], []
    for p, values in columns:
        label = p.nodes[0] if p.bare else p.text
        if p.is_complex:
            names += [f"{label}_re", f"{label}_im"]
            data += [values.real, values.imag]
        else:
            names.append(label)
            data.append(values)
    return names, data


def json_fields(columns) -> dict:
    """``voltages`` (bare nodes, ``{"re", "im"}``) and ``probes`` (expressions: a list of
    numbers for a real quantity, ``{"re", "im"}`` for a complex one)."""
    volts, exprs = {}, {}
    for p, v in columns:
        if p.bare:
            volts[p.nodes[0]] = {"re": v.real.tolist(), "im": v.imag.tolist()}
        elif p.is_complex:
            exprs[p.text] = {"re": v.real.tolist(), "im": v.imag.tolist()}
        else:
            exprs[p.text] = v.tolist()
    doc = {"voltages": volts}
    if exprs:
        doc["probes"] = exprs
    return doc


def _resonance_marks(circuit, freqs, form):
    from ..analysis.resonance import find_resonances
    from ..analysis.resonance.find import MAX_BAND_RATIO, MIN_BAND_HZ

    if freqs.size > 1 and freqs[-1] > freqs[0] and freqs[-1] > MIN_BAND_HZ * MAX_BAND_RATIO:
        lo = max(freqs[0], freqs[-1] / MAX_BAND_RATIO)  # the part of the axis one search resolves
        return [r.frequency_hz for r in
                find_resonances(circuit, lo, freqs[-1], form=form, check_topology=False).resonances]
    return None


def command_line_steps(args, circuit, used_elsewhere=()) -> list:
    """The runs of the deck's ``.step`` lines merged with ``--step`` (``[{}]``: no step);
    ``used_elsewhere``: see :func:`~analyzer.analysis.stepping.step_runs_checked`."""
    from ..analysis.stepping import merge_steps, step_runs_checked
    from ..circuit.netlist.steps import parse_step

    extra = []
    for text in getattr(args, "step", None) or ():
        try:
            extra.append(parse_step(text, command_line=True))
        except AnalyzerError as exc:
            raise CliError(exc.message) from None
    steps = merge_steps(circuit.steps, extra)
    if not steps:
        return [{}]
    try:
        return step_runs_checked(circuit, steps, used_elsewhere=used_elsewhere)
    except AnalyzerError as exc:
        if exc.location is None:
            raise CliError(exc.message) from None
        raise


def step_label(params: dict) -> str:
    """``rv=1000 cv=1e-06``: a run's parameters (``%g``-free: exact floats)."""
    return " ".join(f"{k}={v!r}" for k, v in params.items())


def _check_rows(runs: int, points: int) -> None:
    """Every run's sweep is kept until the output is written: at most MAX_POINTS rows in
    all, the bound of one sweep."""
    from ..circuit.frequencies import MAX_POINTS

    if runs > 1 and runs * points > MAX_POINTS:
        raise CliError(f".step: {runs:,} runs x {points:,} frequency points are {runs * points:,} rows; "
                       f"at most {MAX_POINTS:,} are written (fewer steps or points)")


#: element letters whose branch current ngspice writes to its raw file (our N has none in ngspice)
_RAW_BRANCH_LETTERS = ("V", "L", "E", "H")


def raw_vectors(args, circuit, probes) -> tuple[list[str], list[str]]:
    """``(nodes, elements)`` written to a raw file: what ngspice writes for ``.ac`` (every
    node voltage, every V / L / E / H branch current) without ``--probe``; with it, the
    node voltages and branch currents the probes read, in the order named (a reader
    forms ``vdb()``, ``v(a,b)`` ... from them, as from ngspice's raw files)."""
    if not args.probe:
        return ([n for n in circuit.nodes if n != "0"],
                [e.name for e in circuit if e.has_branch and e.letter in _RAW_BRANCH_LETTERS])
    nodes = [n for p in probes if p.kind == "voltage" for n in p.nodes if n != "0"]
    elements = [p.element for p in probes if p.kind == "current"]
    return list(dict.fromkeys(nodes)), list(dict.fromkeys(elements))


def _commit_raw(io, args, circuit, runs, freqs, probes, measures) -> None:
    """``-o FILE.raw``: one AC plot per run (binary, ``--ascii`` text; a ``.step`` run's
    plot titled with its parameters, as ngspice's loops write one plot each) and the
    ``--plot`` (one run only)."""
    import sys

    from ..analysis.sweep import sweep
    from ..circuit.netlist import restamp
    from ..output.rawfile import RawFileError, RawPlot, RawVector, raw_bytes

    stepped = bool(runs[0])
    if stepped and args.plot:
        raise CliError("--plot with a stepped sweep to a raw file: plot from -o FILE.csv or FILE.json")
    if measures:
        print(f"{args.netlist}: note: the .meas lines are not evaluated for a raw-file output "
              "(-o FILE.csv or FILE.json prints them)", file=sys.stderr)
    derived = [p.text for p in probes if p.quantity != "complex" or len(p.nodes) == 2]
    if derived:
        print(f"{args.netlist}: note: the raw file holds the vectors {', '.join(derived)} are "
              "formed from (as ngspice's raw files do)", file=sys.stderr)
    spacing = args.spacing or (circuit.ac.spacing if circuit.ac else "lin")
    plots, result = [], None
    for params in runs:
        c = restamp(circuit, params) if params else circuit
        nodes, elements = raw_vectors(args, c, probes)
        result = sweep(c, freqs)
        vectors = ([RawVector(n, "voltage", result.voltage(n)) for n in nodes]
                   + [RawVector(e, "current", result.current(e)) for e in elements])
        title = f"{c.title} ({step_label(params)})" if params else c.title
        plots.append(RawPlot(title, freqs, vectors, log_scale=spacing != "lin"))
    try:
        data = raw_bytes(plots, binary=not args.ascii)
    except RawFileError as exc:
        raise CliError(exc.message, Location(args.netlist)) from None
    fig = None
    if args.plot:
        fig = _figure(args, circuit, freqs, [({}, probe_columns(probes, result, args.degrees))], None)
    io.commit(data, fig)


def _figure(args, circuit, freqs, runs, form) -> bytes:
    """The ``--plot`` of the probed quantities: ``runs`` is ``[(params, columns)]``, one per
    ``.step`` run (``params`` empty when not stepped: then the resonances are marked)."""
    from ..output import plots

    spacing = args.spacing or (circuit.ac.spacing if circuit.ac else "lin")
    stepped = bool(runs[0][0])
    series = []
    for params, cols in runs:
        tag = f" {step_label(params)}" if params else ""
        series += [((f"v({p.nodes[0]})" if p.bare and tag else p.nodes[0] if p.bare else p.text) + tag,
                    p.quantity, v) for p, v in cols]
    return plots.png_bytes(plots.probe_figure(
        freqs, series, title=circuit.title, log_x=spacing != "lin", degrees=args.degrees,
        resonances=None if stepped else _resonance_marks(circuit, freqs, form)))


def cmd_sweep(args) -> None:
    import numpy as np

    from ..analysis.sparse_sweep import SweepStats
    from ..circuit.netlist import restamp
    from ..output.formats import csv_text
    from .common import solvable_form

    check_output_suffix(args.output, (".csv", ".json", ".raw"), "-o")
    check_output_suffix(args.plot, (".png",), "--plot")
    raw = bool(args.output) and args.output.lower().endswith(".raw")
    if args.ascii and not raw:
        raise CliError("--ascii: only for a raw file (-o FILE.raw)")
    io = CommandIO(args, [args.netlist])
    circuit, form = load_solvable(io, args.netlist, keep_statements=bool(args.step),
                                  uses=frozenset({"step", "meas"}))
    measures = sweep_measures.measurements_of(circuit, args.netlist)
    runs = command_line_steps(args, circuit, sweep_measures.parameter_names(measures))
    freqs = frequency_axis(args, circuit)
    _check_rows(len(runs), freqs.size)
    probes = probes_of(args, circuit)
    if raw:
        return _commit_raw(io, args, circuit, runs, freqs, probes, measures)
    needed = probes + [p for m in measures for p in sweep_measures.probes_of_measurement(m)]
    results = []  # (params, columns, measurement report or None) per run
    for params in runs:
        c, f = (restamp(circuit, params), None) if params else (circuit, form)
        if params:
            if c.ac != circuit.ac:
                raise CliError(f".ac depends on the stepped parameters ({step_label(params)}): "
                               "one frequency axis is swept for every run", circuit.ac.location)
            f = solvable_form(c)
        stats = SweepStats()
        source = signals(c, freqs, needed, f, stats)
        report = (sweep_measures.evaluate(measures, freqs, source, c.params, args.degrees)
                  if measures else None)
        results.append((params, probe_columns(probes, source, args.degrees), report, stats))

    stepped = bool(runs[0])
    if args.output and args.output.lower().endswith(".json"):
        docs = []
        for params, cols, report, stats in results:
            doc = {"frequency_hz": freqs.tolist(), **json_fields(cols)}
            if report is not None:
                doc["measurements"] = sweep_measures.json_field(report, measures)
            doc["solver"] = stats.as_dict()  # method, the componentwise backward error
            docs.append({"params": params, **doc} if stepped else doc)
        text = json.dumps({"steps": docs} if stepped else docs[0]) + "\n"
    else:
        names = list(runs[0])
        blocks = []
        for params, cols, _, _ in results:
            probe_names, data = csv_columns(cols)
            table = np.empty((freqs.size, len(names) + 1 + len(data)))
            table[:, :len(names)] = [params[n] for n in names] if names else 0.0
            table[:, len(names)] = freqs
            for k, col in enumerate(data, len(names) + 1):
                table[:, k] = col
            blocks.append(table)
        text = csv_text(names + ["frequency_hz"] + probe_names, np.vstack(blocks))
    measured = ""
    for params, _, report, _ in results:
        if report is not None:
            sweep_measures.warn_failures(report, args.netlist, step_label(params))
            measured += sweep_measures.text_block(report, step_label(params))
    fig = None
    if args.plot:
        fig = _figure(args, circuit, freqs, [(params, cols) for params, cols, _, _ in results], form)
    io.commit(text, fig, report=measured)


def add_parser(sub) -> None:
    """Register ``sweep`` on ``sub`` (an argparse subparsers action)."""
    from .common import add_restrict_includes, frequency, positive_int

    s = sub.add_parser("sweep", help="AC sweep of a netlist: node voltages, branch currents, "
                                     "magnitude / dB / phase against frequency")
    s.add_argument("netlist")
    s.add_argument("--start", type=frequency, help="start frequency, Hz (default: the .ac line)")
    s.add_argument("--stop", type=frequency, help="stop frequency, Hz")
    s.add_argument("--points", type=positive_int, help="points (per decade/octave for dec/oct)")
    s.add_argument("--spacing", choices=("lin", "dec", "oct"))
    s.add_argument("--probe", action="append", metavar="EXPR",
                   help="what to report (repeatable; default every node voltage): NODE, v(NODE), "
                        "v(A,B), vm() vdb() vp() vr() vi() of those, i(VNAME) / i(LNAME)")
    s.add_argument("--step", action="append", metavar="SPEC",
                   help="step a .param (repeatable, nested; as a .step line without '.step'): "
                        "'NAME start stop incr', '[param] NAME list v1 v2 ...', "
                        "'dec|oct NAME start stop n'; replaces the deck's .step of NAME")
    s.add_argument("--degrees", action="store_true", help="vp() in degrees (default radians, as ngspice)")
    s.add_argument("-o", "--output", metavar="FILE",
                   help="FILE.csv, FILE.json or FILE.raw (an ngspice raw file; default: CSV on stdout)")
    s.add_argument("--ascii", action="store_true", help="the raw file as text (default binary, as ngspice)")
    s.add_argument("--plot", metavar="FILE.png", help="plot of the probed quantities")
    add_restrict_includes(s, ".include files")
    s.set_defaults(func=cmd_sweep)
