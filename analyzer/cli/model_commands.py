"""The model commands: ``build``, ``modes``, ``response`` and ``report``."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..output.formats import json_safe
from .common import (
    CliError, CommandIO, add_restrict_includes, check_output_suffix, point_count, positive_cpm,
    positive_int,
)


def cmd_build(args) -> None:
    from ..mechanics.compile import compile_model
    from ..circuit.netlist import write

    from ..circuit.frequencies import AcSpec
    from ..mechanics.solve import analog_band_hz

    io = CommandIO(args, [args.model])
    model = io.model(args.model)
    # the .ac line spans the model's elastic modes, so the netlist sweeps as it is
    fmin, fmax = analog_band_hz(model)
    compiled = compile_model(model, ac=AcSpec("lin", args.points, fmin, fmax))
    io.commit(write(compiled.circuit))


def cmd_modes(args) -> None:
    from ..mechanics.solve import solve_modes

    check_output_suffix(args.plot, (".png",), "--plot")
    if args.compare and not args.plot:
        raise CliError("--compare: overlays a second model on the --plot figure; give --plot FILE.png")
    io = CommandIO(args, [args.model] + ([args.compare] if args.compare else []))
    model = io.model(args.model)
    modes = solve_modes(model, method=args.method, max_cpm=args.max_cpm)
    png = _modes_png(args, model, modes, io) if args.plot else None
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
    io.commit(text, png)


def _modes_png(args, model, modes, io: CommandIO) -> bytes:
    """The mode-shape figure of ``cmd_modes`` (first ``--plot-modes`` modes), as PNG bytes.

    ``--compare``: the second model is solved by the same method up to 1.3 × the
    highest frequency drawn, and its modes are paired with these by shape
    (:func:`analyzer.mechanics.shapes.match_modes`).
    """
    from ..output import plots
    from ..mechanics.shapes import match_modes
    from ..mechanics.solve import solve_modes

    shown = modes[: args.plot_modes]
    if not shown:
        raise CliError(f"--plot {args.plot}: no modes to draw"
                       + (f" below --max-cpm {args.max_cpm:g}" if args.max_cpm else ""))
    compare = None
    compare_label = ""
    compare_stations: list[int] = []
    if args.compare:
        other = io.model(args.compare)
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
    return plots.png_bytes(fig)


def _check_station(args, model) -> int:
    n = model.beam.sections
    if not 0 <= args.station <= n:
        raise CliError(f"--station {args.station}: {args.model} has stations 0..{n}")
    return args.station


def cmd_response(args) -> None:
    from ..mechanics.receptance import response_curves

    check_output_suffix(args.plot, (".png",), "--plot")
    io = CommandIO(args, [args.model])
    model = io.model(args.model)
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
        from ..output import plots

        png = plots.png_bytes(plots.response_figure(
            curves, title=f"{model.title}: point receptance at station {station}"))
    text = _response_json(args, model, curves) if args.json else _response_text(args, model, curves)
    io.commit(text, png)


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
    return json.dumps(json_safe(doc), indent=1) + "\n"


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
    from ..output.report import adopt_legacy_report, report_files

    def progress(message: str) -> None:
        print(f"report: {message}", file=sys.stderr, flush=True)

    io = CommandIO(args, args.models, folder=adopt_legacy_report)
    loaded = [(Path(p), io.model(p), io.text(p)) for p in args.models]  # every input before any work
    io.commit(files=report_files(loaded, n_modes=args.modes, progress=progress))
    progress(f"wrote {Path(args.output) / 'index.html'}")


def add_parsers(sub) -> None:
    """Register the model commands on ``sub`` (an argparse subparsers action)."""
    b = sub.add_parser("build", help="compile a beam / sprung-mass model (TOML) into its analog netlist")
    b.add_argument("model")
    b.add_argument("-o", "--output", metavar="NETLIST", help="default: stdout")
    b.add_argument("--points", type=point_count, default=2000,
                   help="points of the netlist's .ac lin line (default 2000)")
    add_restrict_includes(b, "a table = CSV")
    b.set_defaults(func=cmd_build)

    m = sub.add_parser("modes", help="natural frequencies (cpm) and mode shapes of a model")
    m.add_argument("model")
    m.add_argument("--method", choices=("analog", "lumped", "exact"), default="analog")
    m.add_argument("--max-cpm", type=positive_cpm, default=None,
                   help="highest frequency to list, cpm (method exact: at most 2,000 modes below it)")
    m.add_argument("--json", action="store_true")
    m.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of stdout")
    m.add_argument("--plot", metavar="FILE.png", help="mode-shape figure, one panel per mode")
    m.add_argument("--plot-modes", type=positive_int, default=8, metavar="K",
                   help="draw the first K modes listed (default 8)")
    m.add_argument("--compare", metavar="OTHER.toml",
                   help="overlay a second model's modes on --plot, paired by shape (MAC)")
    add_restrict_includes(m, "a table = CSV")
    m.set_defaults(func=cmd_modes)

    q = sub.add_parser("response", help="point receptance of the bare beam at a station (from the analog), "
                                        "sprung-mass receptances and their intersections")
    q.add_argument("model")
    q.add_argument("--station", type=int, required=True, metavar="N", help="station driven, 0..N")
    q.add_argument("--max-cpm", type=positive_cpm, default=None,
                   help="top of the frequency axis, cpm (default: past the 6th bare-beam mode and every f0)")
    q.add_argument("--points", type=point_count, default=2000, help="frequency points (default 2000)")
    q.add_argument("--json", action="store_true", help="JSON output: curves and intersections")
    q.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of stdout")
    q.add_argument("--plot", metavar="FILE.png", help="receptance and effective-mass figure")
    add_restrict_includes(q, "a table = CSV")
    q.set_defaults(func=cmd_response)

    t = sub.add_parser("report", help="self-contained HTML report (index.html + PNG figures) of models")
    t.add_argument("models", nargs="+", metavar="MODEL.toml")
    t.add_argument("-o", "--output", metavar="DIR", required=True,
                   help="report folder (created; a previous analyzer report there is replaced)")
    t.add_argument("--modes", type=positive_int, default=8, metavar="K",
                   help="modes per table (default 8)")
    add_restrict_includes(t, "a table = CSV")
    t.set_defaults(func=cmd_report)
