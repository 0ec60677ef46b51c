"""The model commands: ``build``, ``modes``, ``response`` and ``report``."""
from __future__ import annotations

import json
import math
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
    drives = _drive_stations(args, model)
    # the .ac line spans the model's elastic modes, so the netlist sweeps as it is
    fmin, fmax = analog_band_hz(model)
    compiled = compile_model(model, ac=AcSpec("lin", args.points, fmin, fmax), drives=drives)
    text = write(compiled.circuit)
    if model.forces:
        left = [f"force[{j}] (station {f.station})" for j, f in enumerate(model.forces)
                if drives is None or f.station not in drives]
        if left:
            how = "give --drive STATIONS to write them" if drives is None else "not a --drive station"
            print(f"{args.model}: note: {', '.join(left)} not written as sources ({how}); "
                  "analyzer forced applies every force", file=sys.stderr)
    io.commit(text)


def _drive_stations(args, model) -> list[int] | None:
    """``--drive 0,10``: the stations (checked against the beam), or None."""
    if args.drive is None:
        return None
    n = model.beam.sections
    out = []
    for item in args.drive.split(","):
        try:
            s = int(item)
        except ValueError:
            raise CliError(f"--drive {args.drive}: {item.strip()!r} is not a station number") from None
        if not 0 <= s <= n:
            raise CliError(f"--drive {args.drive}: station {s} does not exist; the model has stations 0..{n}")
        out.append(s)
    return out


def cmd_modes(args) -> None:
    from ..mechanics.solve import solve_modes

    check_output_suffix(args.plot, (".png",), "--plot")
    if args.compare and not args.plot:
        raise CliError("--compare: overlays a second model on the --plot figure; give --plot FILE.png")
    io = CommandIO(args, [args.model] + ([args.compare] if args.compare else []))
    model = io.model(args.model)
    conv = None
    if args.method == "converged":  # the levels too, for the output
        from ..mechanics.converged import converged_modes, warn_not_asymptotic

        conv = converged_modes(model, max_cpm=args.max_cpm)
        warn_not_asymptotic(conv)
        modes = conv.modes
    else:
        modes = solve_modes(model, method=args.method, max_cpm=args.max_cpm)
    png = _modes_png(args, model, modes, io) if args.plot else None
    text = _modes_json(args, model, modes, conv) if args.json else _modes_text(args, model, modes, conv)
    io.commit(text, png)


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def _damped(model) -> bool:
    return model.damped


def _modes_json(args, model, modes, conv=None) -> str:
    damped = _damped(model)
    rows = []
    for m in modes:
        row = {"frequency_cpm": m.cpm, "frequency_hz": m.hz, "omega_rad_s": m.omega,
               "error_estimate_cpm": m.error_estimate_cpm,
               "nodes": m.nodes, "hull_at_rest": m.hull_at_rest, "added": m.added,
               "sprung_energy_fraction": m.sprung_energy_fraction,
               "shape": list(map(float, m.shape)), "sprung_displacements": list(map(float, m.sprung))}
        if damped:
            row.update(damping_ratio=m.damping_ratio, q=m.q,
                       undamped_natural_frequency_cpm=m.omega_undamped * 60.0 / (2.0 * math.pi))
        rows.append(row)
    doc = {"title": model.title, "method": args.method,
           "frequency": "damped natural frequency (Im s)" if damped else "undamped natural frequency",
           "damped": damped, "modes": rows}
    if conv is not None:
        cpm = 60.0 / (2.0 * math.pi)
        n = len(modes)
        doc["converged"] = {
            "sections": list(conv.sections),
            "levels_cpm": [[float(w) * cpm for w in level[:n]] for level in conv.omega],
            "base_error_cpm": [float(e) * cpm for e in conv.base_error],
            "observed_order": [e.order for e in conv.estimates[:n]],
            "asymptotic": [e.asymptotic for e in conv.estimates[:n]],
            "method": "levels N*2^k sections, Richardson extrapolation of the 1/N^2 term; error estimate "
                      "|R_k - R_(k-1)|"}
    # q of a mode the dampers do not move is infinite: null in JSON (damping_ratio 0)
    return json.dumps(json_safe(doc), indent=1) + "\n"


def _modes_text(args, model, modes, conv=None) -> str:
    damped = _damped(model)
    sprung = bool(model.sprung_masses)
    kind = "damped natural frequencies" if damped else "undamped natural frequencies"
    lines = [f"{model.title}: {_plural(len(modes), 'mode')} ({args.method}; {kind})"]
    head = f"{'mode':>4}  {'cpm':>12}  {'Hz':>10}  {'nodes':>5}"
    n0 = model.beam.sections
    if conv is not None:
        head += f"  {'+- cpm':>9}  {f'N={n0} %':>9}"
    if damped:
        head += f"  {'zeta':>10}  {'Q':>10}"
    if sprung:
        head += f"  {'sprung KE':>9}  added"
    lines.append(head)
    for i, m in enumerate(modes, 1):
        row = f"{i:>4}  {m.cpm:12.4f}  {m.hz:10.5f}  {'-' if m.nodes is None else m.nodes:>5}"
        if conv is not None:
            row += f"  {m.error_estimate_cpm:9.2g}  {100 * conv.base_error[i - 1] / m.omega:+9.3f}"
        if damped:
            q = m.q
            row += f"  {m.damping_ratio:10.4g}  {'inf' if q == math.inf else f'{q:.4g}':>10}"
        if sprung:
            row += f"  {100 * m.sprung_energy_fraction:7.1f} %"
            if m.hull_at_rest:
                row += "  added (hull at rest)"
            elif m.added:
                row += "  added"
        lines.append(row.rstrip())
    if sprung:
        lines.append("sprung KE: the sprung masses' share of the mode's kinetic energy; added: more than "
                     "half of it (the mode a sprung mass adds to the beam's)")
        if any(m.hull_at_rest for m in modes):
            lines.append("nodes '-': the hull is at rest (a mode of the sprung masses alone)")
    if damped:
        lines.append("cpm, Hz: damped natural frequency Im(s)/2pi; zeta = sigma/|s|, Q = 1/(2 zeta) "
                     "(inf: the dampers do not move in that mode)")
    if conv is not None:
        lines.append(f"converged: the lumped model refined to {', '.join(map(str, conv.sections))} sections and "
                     "Richardson-extrapolated (error ~1/N^2); +- cpm: estimated error; "
                     f"N={n0} %: the model's own {n0}-section lumped (= analog) frequency minus the converged one")
    return "\n".join(lines) + "\n"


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
    corr = None
    if args.appendix_f:
        from ..mechanics.appendix_f import appendix_f

        corr = appendix_f(model, station, curves)
    if not curves.sprung:
        print(f"{args.model}: note: no sprung mass at station {station}; "
              "showing the bare beam's receptance only", file=sys.stderr)
    if model.loss_factor:
        print(f"{args.model}: warning: the hull loss factor {model.loss_factor:g} is ignored: the receptances "
              "and Equation 3 are undamped (use modes --method lumped for the damped modes, analyzer forced "
              "for the damped response)", file=sys.stderr)
    if curves.damped_ignored:
        which = ", ".join(f"#{i + 1}" for i in curves.damped_ignored)
        print(f"{args.model}: warning: the damper of sprung mass {which} is ignored: Equation 3 gives the "
              "undamped natural frequencies (use modes --method lumped for the damped ones)", file=sys.stderr)
    if curves.other_sprung:
        where = ", ".join(str(model.sprung_masses[i].station) for i in curves.other_sprung)
        print(f"{args.model}: warning: sprung masses at station(s) {where} are left out of the bare "
              f"beam; the intersections are the natural frequencies of the beam with the sprung "
              f"masses at station {station} only", file=sys.stderr)
    png = None
    if args.plot:
        from ..output import plots

        if corr is not None:
            png = plots.png_bytes(plots.appendix_f_figure(
                corr, title=f"{model.title}: Appendix F at station {station} (the report's Figure 13)"))
        else:
            png = plots.png_bytes(plots.response_figure(
                curves, title=f"{model.title}: point receptance at station {station}"))
    text = _response_json(args, model, curves, corr) if args.json else _response_text(args, model, curves, corr)
    io.commit(text, png)


def _appendix_f_doc(corr) -> dict:
    return {
        "corrected_cpm": corr.corrected_cpm, "analog_cpm": corr.analog_cpm, "exact_cpm": corr.exact_cpm,
        "f0_cpm": corr.f0_cpm, "sprung_index": corr.sprung_index, "reference": corr.reference,
        "corrected_error_estimate_cpm": corr.corrected_error_cpm,
        "exact_error_estimate_cpm": corr.exact_error_cpm,
        "analog_receptance": corr.analog_receptance, "corrected_receptance": corr.corrected_receptance,
        "exact_receptance": corr.exact_receptance,
        "branch_analog_cpm": list(corr.branch_analog_cpm), "branch_reference_cpm": list(corr.branch_reference_cpm),
        "sections": list(corr.sections),
        "method": "the line through (f0, 0) and the analog intersection, extended to Curve A (the reference "
                  "bare beam); exact_cpm: Equation 3 on Curve A"}


def _response_json(args, model, curves, corr=None) -> str:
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
        "sprung_only_cpm": curves.sprung_only_cpm.tolist(),
        "added_cpm": curves.added_cpm.tolist(),
        "natural_frequencies_cpm": curves.natural_cpm.tolist(),
        "count": curves.count,
        "count_method": "inertia count of K - w^2 M, lumped model of the beam with the station's sprung masses",
    }
    if curves.exact is not None:
        doc["exact_receptance"] = curves.exact.tolist()
    if curves.combined is not None:
        doc["combined_receptance"] = curves.combined.tolist()
    if corr is not None:
        doc["appendix_f"] = _appendix_f_doc(corr)
    # JSON has no inf/nan: an effective mass exactly at its pole becomes null
    return json.dumps(json_safe(doc), indent=1) + "\n"


def _appendix_f_text(corr) -> list[str]:
    ref = ("the continuous beam (exact theory)" if corr.reference == "exact" else
           f"the converged lumped model ({', '.join(map(str, corr.sections))} sections, extrapolated)")
    ex = corr.exact_cpm

    def row(label: str, value: float, err: float | None = None, diff: bool = True) -> str:
        pm = f" +- {err:.1g}" if err is not None and corr.reference == "converged" else ""
        out = f"  {label:<52} {value:12.4f} cpm{pm}"
        if diff:
            out += f"   {value - ex:+.4f} cpm ({100 * (value - ex) / ex:+.3f} %) from Equation 3"
        return out

    return [f"Appendix F (the report's Figure 13), sprung mass #{corr.sprung_index + 1}, "
            f"f0 = {corr.f0_cpm:.4f} cpm: Curve A = {ref}, Curve B = the analog",
            row("analog intersection (Curve B)", corr.analog_cpm),
            row("corrected: line from (f0, 0) through it, to Curve A", corr.corrected_cpm, corr.corrected_error_cpm),
            row("Equation 3 on Curve A", ex, corr.exact_error_cpm, diff=False)]


def _response_text(args, model, curves, corr=None) -> str:
    import numpy as np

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
    lines.append(f"natural frequencies of the beam with the sprung mass(es) at station {st}, "
                 f"0 .. {f[-1]:.6g} cpm: {curves.count}, the inertia count of K - w^2 M (lumped model "
                 "of the same beam with these sprung masses); every one listed:")
    lines.append(f"{'#':>3}  {'cpm':>12}  how found")
    rows = [(x, "intersection of the receptances") for x in curves.intersections_cpm]
    rows += [(x, f"unchanged bare-beam mode (node at station {st})") for x in curves.unchanged_cpm]
    rows += [(x, "the sprung masses alone, hull at rest (equal f0 in antiphase)") for x in curves.sprung_only_cpm]
    added = set(np.round(curves.added_cpm, 9).tolist())
    for i, (x, how) in enumerate(sorted(rows), 1):
        mark = "; added (the sprung masses hold most of its kinetic energy)" if round(x, 9) in added else ""
        lines.append(f"{i:>3}  {x:12.4f}  {how}{mark}")
    if corr is not None:
        lines += _appendix_f_text(corr)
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
    b.add_argument("--drive", metavar="S[,S...]",
                   help="drive these stations with the model's [[force]] entries there (current = "
                        "lambda*nu x force; a 1 A unit drive where the model has none) instead of the "
                        "default 1 A Idrive at station 0")
    add_restrict_includes(b, "a table = CSV")
    b.set_defaults(func=cmd_build)

    m = sub.add_parser("modes", help="natural frequencies (cpm) and mode shapes of a model")
    m.add_argument("model")
    m.add_argument("--method", choices=("analog", "lumped", "exact", "converged"), default="analog",
                   help="analog (default): the circuit emulation; lumped: the same model as K - w^2 M; exact: "
                        "continuous theory (uniform beams); converged: the lumped model refined and "
                        "extrapolated, with error estimates")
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
    q.add_argument("--plot", metavar="FILE.png",
                   help="receptance and effective-mass figure (with --appendix-f: the report's Figure 13)")
    q.add_argument("--appendix-f", action="store_true",
                   help="the report's Appendix F: correct the analog's added-mode frequency with the exact "
                        "(or converged) bare-beam receptance; needs one sprung mass at the station")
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
