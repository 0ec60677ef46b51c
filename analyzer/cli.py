"""Command-line front end: ``analyzer sweep|resonances|export-spice|build|modes|response|report``.

This is the only place where exceptions become messages. Library errors
(:class:`~analyzer.errors.AnalyzerError`) print as ``FILE:LINE: what is wrong`` on
stderr with exit status 2. Outputs are written atomically, only after every
computation has succeeded, so a failed run leaves nothing half-written.

Heavy modules (numpy, scipy, networkx, matplotlib) are imported inside the
command functions so that ``analyzer --help`` and error paths start fast.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Callable, Sequence

from .errors import AnalyzerError

EXIT_USAGE = 2


class CliError(AnalyzerError):
    """A bad command line (e.g. a probe that is not a node)."""


# ---- output helpers -----------------------------------------------------------

def _write_atomic(path: str, data: bytes | str) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same directory."""
    target = Path(path)
    if target.is_dir():
        raise CliError(f"{path}: is a directory")
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise CliError(f"{path}: directory {str(parent)!r} does not exist")
    mode = "wb" if isinstance(data, bytes) else "w"
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", dir=parent)
    try:
        with os.fdopen(fd, mode) as fh:
            fh.write(data)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _emit(text: str, output: str | None) -> None:
    if output is None:
        sys.stdout.write(text)
    else:
        _write_atomic(output, text)


def _png_bytes(fig) -> bytes:
    """Render a matplotlib figure to PNG bytes (and release it)."""
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def _save_figure(fig, path: str) -> None:
    """Render a matplotlib figure to PNG bytes, then write them atomically.

    ``fig`` may also be PNG bytes already rendered (render before writing any
    other output, so that a rendering failure leaves nothing written).
    """
    _write_atomic(path, fig if isinstance(fig, bytes) else _png_bytes(fig))


def _check_output_suffix(path: str | None, allowed: Sequence[str], option: str) -> None:
    if path is not None and Path(path).suffix.lower() not in allowed:
        raise CliError(f"{option} {path}: the file name must end in {' or '.join(allowed)}")


def _fmt(x: float) -> str:
    return repr(float(x))


# ---- netlist commands ---------------------------------------------------------

def _parse_nonempty(path: str):
    from .errors import Location
    from .netlist import parse_file

    circuit = parse_file(path)
    if len(circuit) == 0:  # an empty file, a title only, or everything commented out
        raise CliError("the netlist has no elements", Location(path))
    return circuit


def _load_circuit(path: str):
    from .topology import check

    circuit = _parse_nonempty(path)
    check(circuit)
    return circuit


def _load_solvable(path: str):
    """Parse and check a netlist; returns ``(circuit, reciprocal form or None)``.

    A lossless reciprocal circuit whose real symmetric form builds with triangular
    constraint pivots has a regular pencil (the form certifies it), so only the cheap
    graph checks run for it (floating
    parts, current-source cut-sets, with their messages); every other circuit gets the
    full topology check, matrix rank included.
    """
    from .topology import check

    circuit = _parse_nonempty(path)
    check(circuit, matrix=False)
    form = None
    if circuit.is_lossless():
        from .reciprocal import reciprocal_form

        form = reciprocal_form(circuit)
    if form is None or not form.certifies_regular:
        check(circuit)
    return circuit, form


def _csv_text(header: list[str], table) -> str:
    """CSV of a float table, every value with 17 significant digits (round-trips)."""
    fmt = ",".join(["%.17g"] * table.shape[1])
    lines = [",".join(header)]
    lines.extend(fmt % tuple(row) for row in table.tolist())
    return "\n".join(lines) + "\n"


def _frequency_axis(args, circuit):
    """Frequencies (Hz) from the command line, defaulting piecewise to ``.ac``."""
    from .sweep import frequency_points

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
        raise CliError(f"sweep {spacing} {points} {start:g} .. {stop:g} Hz: {exc.message}") from None


def _probes(args, circuit) -> list[str]:
    from .circuit import canonical_node

    nodes = circuit.nodes
    if not args.probe:
        return nodes
    known = set(nodes)
    probes = []
    for p in args.probe:
        name = canonical_node(p)
        if name != "0" and name not in known:
            raise CliError(f"--probe {p}: no node named {p!r} in {args.netlist}")
        probes.append(name)
    return probes


def cmd_sweep(args) -> None:
    import numpy as np

    from .sweep import sweep_voltages

    _check_output_suffix(args.output, (".csv", ".json"), "-o")
    _check_output_suffix(args.plot, (".png",), "--plot")
    circuit, form = _load_solvable(args.netlist)
    freqs = _frequency_axis(args, circuit)
    probes = _probes(args, circuit)
    volts = sweep_voltages(circuit, freqs, probes, form=form)  # (F, P)

    if args.output and args.output.lower().endswith(".json"):
        doc = {
            "frequency_hz": freqs.tolist(),
            "voltages": {p: {"re": volts[:, k].real.tolist(), "im": volts[:, k].imag.tolist()}
                         for k, p in enumerate(probes)},
        }
        text = json.dumps(doc) + "\n"
    else:
        cols = ["frequency_hz"] + [f"{p}_{part}" for p in probes for part in ("re", "im")]
        table = np.empty((freqs.size, 1 + 2 * len(probes)))
        table[:, 0] = freqs
        table[:, 1::2] = volts.real
        table[:, 2::2] = volts.imag
        text = _csv_text(cols, table)
    fig = None
    if args.plot:
        from . import plots
        from .resonance import find_resonances

        marks = None
        if freqs.size > 1 and freqs[-1] > freqs[0]:
            lo = max(freqs[0], 1e-12)
            marks = [r.frequency_hz for r in
                     find_resonances(circuit, lo, freqs[-1], form=form, check_topology=False).resonances]
        spacing = args.spacing or (circuit.ac.spacing if circuit.ac else "lin")
        fig = _png_bytes(plots.sweep_figure(freqs, {p: volts[:, k] for k, p in enumerate(probes)},
                                            title=circuit.title, log_x=spacing != "lin",
                                            resonances=marks))
    _emit(text, args.output)
    if fig is not None:
        _save_figure(fig, args.plot)


def _band(args, circuit) -> tuple[float, float]:
    ac = circuit.ac
    start = args.start if args.start is not None else (ac.fstart if ac else None)
    stop = args.stop if args.stop is not None else (ac.fstop if ac else None)
    if start is None or stop is None:
        raise CliError(f"{args.netlist}: no .ac line; give --start and --stop")
    if stop <= start:
        raise CliError(f"the band needs start < stop, got {start:g} .. {stop:g} Hz")
    return start, stop


def _voltage_json(v: complex):
    v = complex(v)
    return v.real if v.imag == 0 else {"re": v.real, "im": v.imag}


def cmd_resonances(args) -> None:
    from .resonance import find_resonances

    circuit, form = _load_solvable(args.netlist)
    start, stop = _band(args, circuit)
    result = find_resonances(circuit, start, stop, form=form, check_topology=False)
    if result.fmin_hz > start:  # fmin = 0: the library starts the band at 1e-6 × fmax
        print(f"{args.netlist}: warning: the band starts at {result.fmin_hz:g} Hz, not {start:g} Hz "
              "(0 Hz modes are never resonances); give --start to search lower", file=sys.stderr)
        start = result.fmin_hz
    for w in result.warnings:
        print(f"{args.netlist}: warning: {w}", file=sys.stderr)
    if args.json:
        doc = {"resonances": [
            {"frequency_hz": r.frequency_hz,
             **({"q": r.q} if r.q is not None and r.q != float("inf") else {}),
             "excited": r.excited,
             "voltages": {n: _voltage_json(v) for n, v in r.voltages.items()}}
            for r in result.resonances]}
        _emit(json.dumps(doc, indent=1) + "\n", args.output)
        return
    lossy = any(r.q is not None and r.q != float("inf") for r in result.resonances)
    lines = [f"{circuit.title or args.netlist}: {len(result.resonances)} resonances "
             f"in {start:g} .. {stop:g} Hz"]
    head = f"{'#':>3}  {'frequency (Hz)':>18}" + (f"  {'Q':>12}" if lossy else "") + "  excited"
    lines.append(head)
    for i, r in enumerate(result.resonances, 1):
        # an undamped mode of a lossy circuit (a part no resistor reaches) has q None
        q = (f"  {r.q:12.6g}" if r.q is not None else f"  {'inf':>12}") if lossy else ""
        lines.append(f"{i:>3}  {r.frequency_hz:18.10g}{q}  {'yes' if r.excited else 'no (source at a node)'}")
    if args.voltages:
        for i, r in enumerate(result.resonances, 1):
            lines.append(f"\nmode {i} at {r.frequency_hz:.10g} Hz: node voltages")
            for n, v in r.voltages.items():
                v = complex(v)
                lines.append(f"  {n:>12}  {v.real:+.6f}" + (f"{v.imag:+.6f}j" if v.imag else ""))
    _emit("\n".join(lines) + "\n", args.output)


def cmd_export_spice(args) -> None:
    from .spice import export_ngspice

    circuit = _load_circuit(args.netlist)
    _write_atomic(args.output, export_ngspice(circuit))


# ---- model commands -------------------------------------------------------------

def cmd_build(args) -> None:
    from .mechanics.compile import compile_model
    from .mechanics.modelfile import load_model
    from .netlist import write

    from .circuit import AcSpec
    from .mechanics.solve import analog_band_hz

    model = load_model(args.model)
    # the .ac line spans the model's elastic modes, so the netlist sweeps as it is
    fmin, fmax = analog_band_hz(model)
    compiled = compile_model(model, ac=AcSpec("lin", args.points, fmin, fmax))
    _emit(write(compiled.circuit), args.output)


def cmd_modes(args) -> None:
    from .mechanics.modelfile import load_model
    from .mechanics.solve import solve_modes

    _check_output_suffix(args.plot, (".png",), "--plot")
    if args.compare and not args.plot:
        raise CliError("--compare: overlays a second model on the --plot figure; give --plot FILE.png")
    model = load_model(args.model)
    modes = solve_modes(model, method=args.method, max_cpm=args.max_cpm)
    png = _modes_png(args, model, modes) if args.plot else None
    if args.json:
        doc = {"title": model.title, "method": args.method, "modes": [
            {"frequency_cpm": m.cpm, "frequency_hz": m.hz, "omega_rad_s": m.omega,
             "nodes": m.nodes, "shape": list(map(float, m.shape)),
             "sprung_displacements": list(map(float, m.sprung))}
            for m in modes]}
        text = json.dumps(doc, indent=1) + "\n"
    else:
        lines = [f"{model.title}: {len(modes)} modes ({args.method})",
                 f"{'mode':>4}  {'cpm':>12}  {'Hz':>10}  {'nodes':>5}"]
        for i, m in enumerate(modes, 1):
            lines.append(f"{i:>4}  {m.cpm:12.4f}  {m.hz:10.5f}  {m.nodes:>5}")
        text = "\n".join(lines) + "\n"
    _emit(text, args.output)
    if png is not None:
        _save_figure(png, args.plot)


def _modes_png(args, model, modes) -> bytes:
    """The mode-shape figure of ``cmd_modes`` (first ``--plot-modes`` modes), as PNG bytes.

    ``--compare``: the second model is solved by the same method up to 1.3 × the
    highest frequency drawn, and its modes are paired with these by shape
    (:func:`analyzer.mechanics.shapes.match_modes`).
    """
    from . import plots
    from .mechanics.modelfile import load_model
    from .mechanics.shapes import match_modes
    from .mechanics.solve import solve_modes

    shown = modes[: args.plot_modes]
    if not shown:
        raise CliError(f"--plot {args.plot}: no modes to draw"
                       + (f" below --max-cpm {args.max_cpm:g}" if args.max_cpm else ""))
    compare = None
    compare_label = ""
    compare_stations: list[int] = []
    if args.compare:
        other = load_model(args.compare)
        if other.beam.sections != model.beam.sections:
            raise CliError(f"--compare {args.compare}: has {other.beam.sections} sections, "
                           f"{args.model} has {model.beam.sections}; the shapes cannot be overlaid")
        other_modes = solve_modes(other, method=args.method, max_cpm=1.3 * shown[-1].cpm)
        pairs = match_modes(shown, other_modes)
        compare = [None if j is None else other_modes[j] for j in pairs]
        compare_label = f"{Path(args.compare).stem} ({args.method})"
        compare_stations = [s.station for s in other.sprung_masses]
    fig = plots.mode_shapes_figure(
        shown, title=f"{model.title}: mode shapes ({args.method})",
        label=f"{Path(args.model).stem} ({args.method})",
        sprung_stations=[s.station for s in model.sprung_masses],
        compare=compare, compare_label=compare_label, compare_sprung_stations=compare_stations)
    return _png_bytes(fig)


def _check_station(args, model) -> int:
    n = model.beam.sections
    if not 0 <= args.station <= n:
        raise CliError(f"--station {args.station}: {args.model} has stations 0..{n}")
    return args.station


def cmd_response(args) -> None:
    from .mechanics.modelfile import load_model
    from .mechanics.receptance import response_curves

    _check_output_suffix(args.plot, (".png",), "--plot")
    model = load_model(args.model)
    station = _check_station(args, model)
    if args.max_cpm is not None and not args.max_cpm > 0:
        raise CliError(f"--max-cpm {args.max_cpm:g}: must be positive")
    if args.points < 10:
        raise CliError(f"--points {args.points}: need at least 10")
    curves = response_curves(model, station, max_cpm=args.max_cpm, points=args.points)
    if not curves.sprung:
        print(f"{args.model}: note: no sprung mass at station {station}; "
              "showing the bare beam's receptance only", file=sys.stderr)
    if curves.other_sprung:
        where = ", ".join(str(model.sprung_masses[i].station) for i in curves.other_sprung)
        print(f"{args.model}: warning: sprung masses at station(s) {where} are left out of the bare "
              f"beam; the intersections are the natural frequencies of the beam with the sprung "
              f"masses at station {station} only", file=sys.stderr)
    png = None
    if args.plot:
        from . import plots

        png = _png_bytes(plots.response_figure(
            curves, title=f"{model.title}: point receptance at station {station}"))
    text = _response_json(args, model, curves) if args.json else _response_text(args, model, curves)
    _emit(text, args.output)
    if png is not None:
        _save_figure(png, args.plot)


def _response_json(args, model, curves) -> str:
    sc = model.scaling
    doc = {
        "title": model.title, "model": str(args.model), "station": curves.station,
        "x_ft": curves.station * model.beam.dx,
        "units": {"frequency": "cpm", "receptance": "ft/ton (y_p/F_p)",
                  "effective_mass": "ton-sec^2/ft", "mass": "ton-sec^2/ft", "K": "ton/ft"},
        "scaling": {"lambda": sc.lam, "nu": sc.nu, "tau": sc.tau, "alpha": sc.alpha, "beta": sc.beta},
        "frequency_cpm": curves.frequency_cpm.tolist(),
        "beam_receptance": curves.beam.tolist(),
        "beam_receptance_imag_max": curves.beam_imag_max,
        "sprung": [{"index": c.index, "name": c.name, "station": c.sprung.station, "mass": c.sprung.mass,
                    "K": c.sprung.K, "f0_cpm": c.sprung.f0_cpm, "receptance": c.receptance.tolist(),
                    "effective_mass": c.effective_mass.tolist()} for c in curves.sprung],
        "poles_cpm": curves.poles_cpm.tolist(),
        "intersections": [{"frequency_cpm": float(f), "receptance": float(r)}
                          for f, r in zip(curves.intersections_cpm, curves.intersections_receptance)],
        "unchanged_cpm": curves.unchanged_cpm.tolist(),
        "natural_frequencies_cpm": curves.natural_cpm.tolist(),
    }
    if curves.exact is not None:
        doc["exact_receptance"] = curves.exact.tolist()
    if curves.combined is not None:
        doc["combined_receptance"] = curves.combined.tolist()
    # JSON has no inf/nan: an effective mass exactly at its pole becomes null
    return json.dumps(_finite(doc), indent=1) + "\n"


def _finite(obj):
    if isinstance(obj, float):
        return obj if obj == obj and obj not in (float("inf"), float("-inf")) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj


def _response_text(args, model, curves) -> str:
    st = curves.station
    f = curves.frequency_cpm
    lines = [f"{model.title}: point receptance at station {st} (x = {st * model.beam.dx:g} ft), "
             f"{f[0]:.4g} .. {f[-1]:.6g} cpm, {f.size} points (from the analog)",
             "bare-beam resonances seen at the station (cpm): "
             + (" ".join(f"{p:.4f}" for p in curves.poles_cpm) or "none")]
    if not curves.sprung:
        lines.append(f"no sprung mass at station {st}: no intersections")
        return "\n".join(lines) + "\n"
    for c in curves.sprung:
        lines.append(f"{c.name}: m = {c.sprung.mass:.6g} ton-sec^2/ft, K = {c.sprung.K:.6g} ton/ft, "
                     f"f0 = {c.sprung.f0_cpm:.4f} cpm")
    lines.append(f"natural frequencies of the beam with the sprung mass(es) at station {st}:")
    lines.append(f"{'#':>3}  {'cpm':>12}  how found")
    rows = [(x, "intersection of the receptances") for x in curves.intersections_cpm]
    rows += [(x, f"unchanged bare-beam mode (node at station {st})") for x in curves.unchanged_cpm]
    for i, (x, how) in enumerate(sorted(rows), 1):
        lines.append(f"{i:>3}  {x:12.4f}  {how}")
    return "\n".join(lines) + "\n"


def cmd_report(args) -> None:
    from .report import build_report

    def progress(message: str) -> None:
        print(f"report: {message}", file=sys.stderr, flush=True)

    build_report([Path(p) for p in args.models], Path(args.output), n_modes=args.modes, progress=progress)
    progress(f"wrote {Path(args.output) / 'index.html'}")


# ---- parser -----------------------------------------------------------------------

class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own exit status is already 2
        # one line, like every other error (the usage is one --help away)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1: {text!r}")
    return value


def _point_count(text: str) -> int:
    """A number of frequency points: 1 .. MAX_POINTS."""
    from .circuit import MAX_POINTS

    value = _positive_int(text)
    if value > MAX_POINTS:
        raise argparse.ArgumentTypeError(f"at most {MAX_POINTS} frequency points: {text!r}")
    return value


def _frequency(text: str) -> float:
    from .netlist import parse_value

    try:
        value = parse_value(text)
    except AnalyzerError as exc:
        raise argparse.ArgumentTypeError(exc.message) from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"frequency must be >= 0: {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="analyzer", description="Network-analyzer emulator for beam / sprung-mass vibration.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("sweep", help="AC sweep of a netlist: complex node voltages against frequency")
    s.add_argument("netlist")
    s.add_argument("--start", type=_frequency, help="start frequency, Hz (default: the .ac line)")
    s.add_argument("--stop", type=_frequency, help="stop frequency, Hz")
    s.add_argument("--points", type=_positive_int, help="points (per decade/octave for dec/oct)")
    s.add_argument("--spacing", choices=("lin", "dec", "oct"))
    s.add_argument("--probe", action="append", metavar="NODE", help="node to report (repeatable; default all)")
    s.add_argument("-o", "--output", metavar="FILE", help="FILE.csv or FILE.json (default: CSV on stdout)")
    s.add_argument("--plot", metavar="FILE.png", help="magnitude/phase plot")
    s.set_defaults(func=cmd_sweep)

    r = sub.add_parser("resonances", help="every resonance of a netlist in a band, with its mode voltages")
    r.add_argument("netlist")
    r.add_argument("--start", type=_frequency, help="band start, Hz (default: the .ac line)")
    r.add_argument("--stop", type=_frequency, help="band stop, Hz")
    r.add_argument("--json", action="store_true", help="JSON output")
    r.add_argument("--voltages", action="store_true", help="also print each mode's node voltages")
    r.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of stdout")
    r.set_defaults(func=cmd_resonances)

    e = sub.add_parser("export-spice", help="write a deck that ngspice runs unchanged")
    e.add_argument("netlist")
    e.add_argument("-o", "--output", metavar="DECK", required=True)
    e.set_defaults(func=cmd_export_spice)

    b = sub.add_parser("build", help="compile a beam / sprung-mass model (TOML) into its analog netlist")
    b.add_argument("model")
    b.add_argument("-o", "--output", metavar="NETLIST", help="default: stdout")
    b.add_argument("--points", type=_point_count, default=2000,
                   help="points of the netlist's .ac lin line (default 2000)")
    b.set_defaults(func=cmd_build)

    m = sub.add_parser("modes", help="natural frequencies (cpm) and mode shapes of a model")
    m.add_argument("model")
    m.add_argument("--method", choices=("analog", "lumped", "exact"), default="analog")
    m.add_argument("--max-cpm", type=float, default=None, help="highest frequency to list, cpm")
    m.add_argument("--json", action="store_true")
    m.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of stdout")
    m.add_argument("--plot", metavar="FILE.png", help="mode-shape figure, one panel per mode")
    m.add_argument("--plot-modes", type=_positive_int, default=8, metavar="K",
                   help="draw the first K modes listed (default 8)")
    m.add_argument("--compare", metavar="OTHER.toml",
                   help="overlay a second model's modes on --plot, paired by shape (MAC)")
    m.set_defaults(func=cmd_modes)

    q = sub.add_parser("response", help="point receptance of the bare beam at a station (from the analog), "
                                        "sprung-mass receptances and their intersections")
    q.add_argument("model")
    q.add_argument("--station", type=int, required=True, metavar="N", help="station driven, 0..N")
    q.add_argument("--max-cpm", type=float, default=None,
                   help="top of the frequency axis, cpm (default: past the 6th bare-beam mode and every f0)")
    q.add_argument("--points", type=_point_count, default=2000, help="frequency points (default 2000)")
    q.add_argument("--json", action="store_true", help="JSON output: curves and intersections")
    q.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of stdout")
    q.add_argument("--plot", metavar="FILE.png", help="receptance and effective-mass figure")
    q.set_defaults(func=cmd_response)

    t = sub.add_parser("report", help="self-contained HTML report (index.html + PNG figures) of models")
    t.add_argument("models", nargs="+", metavar="MODEL.toml")
    t.add_argument("-o", "--output", metavar="DIR", required=True,
                   help="report folder (created; a previous analyzer report there is replaced)")
    t.add_argument("--modes", type=_positive_int, default=8, metavar="K",
                   help="modes per table (default 8)")
    t.set_defaults(func=cmd_report)
    return p


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return os.path.realpath(a) == os.path.realpath(b)


def _check_outputs(args) -> None:
    """No output may overwrite an input (``export-spice deck.cir -o deck.cir``) or
    another output."""
    inputs = [getattr(args, a) for a in ("netlist", "model", "compare") if getattr(args, a, None)]
    inputs += list(getattr(args, "models", None) or [])
    outputs = [(o, getattr(args, a)) for a, o in (("output", "-o"), ("plot", "--plot"))
               if getattr(args, a, None)]
    for option, path in outputs:
        for source in inputs:
            if _same_file(path, source):
                raise CliError(f"{option} {path}: is the input file {source}; "
                               "choose another output name")
    if len(outputs) == 2 and _same_file(outputs[0][1], outputs[1][1]):
        raise CliError(f"-o and --plot name the same file {outputs[0][1]}")


def _located(exc: AnalyzerError, args) -> str:
    """The message, prefixed with the input file when the error names no place itself."""
    text = str(exc)
    if exc.location is not None or isinstance(exc, CliError):
        return text
    source = getattr(args, "model", None) or getattr(args, "netlist", None)
    if source is None or text.startswith(f"{source}:"):
        return text
    return f"{source}: {text}"


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable = args.func
    try:
        _check_outputs(args)
        with warnings.catch_warnings():
            # numpy's floating-point RuntimeWarnings are not messages for a user: the
            # library checks its results and reports what matters in its own words
            warnings.simplefilter("ignore", RuntimeWarning)
            func(args)
    except AnalyzerError as exc:
        print(_located(exc, args), file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        name = exc.filename if exc.filename is not None else ""
        print(f"{name}: {exc.strerror or exc}" if name else str(exc), file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # e.g. `analyzer sweep deck.cir | head`
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        return 130
    return 0


def run() -> int:
    """The console entry point: :func:`main`, then the process ends.

    ``gc.freeze()`` moves every live object out of the cyclic collector's reach, so the
    interpreter's shutdown does not traverse them all once more (about 45 ms with
    scipy loaded, a tenth of a short command). Only here, never in :func:`main`, which
    may be called in-process (tests) where frozen objects would never be freed.
    """
    import gc

    rc = main()
    gc.freeze()
    return rc


if __name__ == "__main__":
    sys.exit(run())
