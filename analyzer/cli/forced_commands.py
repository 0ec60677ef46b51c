"""The forced-vibration command: ``analyzer forced``.

``analyzer forced MODEL [--station S --force TONS ...] (--rpm R1,R2,... | --band LO:HI:POINTS)
[--method analog|lumped] [--quantity displacement|velocity|acceleration]
[--units ft|in|mm|mils] [--json | -o FILE.csv|FILE.json] [--plot FILE.png]``

The steady response of the hull to the model's ``[[force]]`` entries and the constant
forces given here (:mod:`analyzer.mechanics.forced`), at the forcing frequencies in cpm
(a generator or shaft at R rpm drives at R cpm), phase measured from the first force.
"""
from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys

from .common import CliError, CommandIO, add_restrict_includes, check_output_suffix

#: largest --band POINTS (each point is one solve)
MAX_BAND_POINTS = 100_000


def rpm_list(text: str) -> list[float]:
    """``--rpm 165,237,285``: positive speeds, rpm."""
    out = []
    for item in text.split(","):
        item = item.strip()
        try:
            v = float(item)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {item!r} (give R1,R2,... in rpm)") from None
        if not (math.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"speeds must be positive (rpm), got {item}")
        out.append(v)
    return out


def band_spec(text: str) -> tuple[float, float, int]:
    """``--band LO:HI:POINTS``: LO < HI in cpm (LO > 0), POINTS ≥ 2, linear spacing."""
    parts = text.split(":")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected LO:HI:POINTS (cpm, cpm, count), got {text!r}")
    try:
        lo, hi = float(parts[0]), float(parts[1])
        points = int(parts[2])
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LO:HI:POINTS (cpm, cpm, count), got {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo <= 0:
        raise argparse.ArgumentTypeError(f"LO must be a positive frequency (cpm), got {parts[0]}")
    if hi <= lo:
        raise argparse.ArgumentTypeError(f"HI must be above LO, got {parts[0]}:{parts[1]}")
    if not 2 <= points <= MAX_BAND_POINTS:
        raise argparse.ArgumentTypeError(f"POINTS must be 2 .. {MAX_BAND_POINTS}, got {parts[2]}")
    return lo, hi, points


def tons(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of tons: {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"a force amplitude must be positive (tons; give its sign as a phase "
                                         f"in the model file), got {text}")
    return v


def _forces(args, model):
    from ..mechanics.model import Force

    stations, amps = args.station or [], args.force or []
    if len(stations) != len(amps):
        raise CliError(f"--station/--force: give them in pairs (--station S --force TONS), got "
                       f"{len(stations)} --station and {len(amps)} --force")
    n = model.beam.sections
    extra = []
    for s, a in zip(stations, amps):
        if not 0 <= s <= n:
            raise CliError(f"--station {s}: {args.model} has stations 0..{n}")
        extra.append(Force(s, amplitude=a))
    forces = tuple(model.forces) + tuple(extra)
    if not forces:
        raise CliError(f"{args.model}: no force: the model has no [[force]] entries and no --station S "
                       "--force TONS was given")
    return forces


def _frequencies(args):
    import numpy as np

    if args.rpm is not None:
        return np.array(args.rpm, dtype=float)
    lo, hi, points = args.band
    return np.linspace(lo, hi, points)


def cmd_forced(args) -> None:
    from ..mechanics.forced import forced_response, unit_label

    check_output_suffix(args.output, (".csv", ".json"), "-o")
    check_output_suffix(args.plot, (".png",), "--plot")
    if args.json and args.output and not args.output.lower().endswith(".json"):
        raise CliError(f"--json and -o {args.output}: -o FILE.csv writes CSV; give one of them")
    files = CommandIO(args, [args.model])
    model = files.model(args.model)
    forces = _forces(args, model)
    freqs = _frequencies(args)
    response = forced_response(model, freqs, forces=forces, method=args.method)
    unit = unit_label(args.quantity, args.units)
    png = _figure(args, response) if args.plot else None
    if args.json or (args.output and args.output.lower().endswith(".json")):
        text = _json(args, response)
    elif args.output:
        text = _csv(args, response)
    else:
        text = _text(args, response, unit)
    files.commit(text, png)


def _json(args, response) -> str:
    from ..mechanics.forced import sprung_names, unit_label

    hull, sprung = response.values(args.quantity, args.units)
    model = response.model
    doc = {
        "frequency_cpm": response.frequency_cpm.tolist(),
        "stations": list(range(model.beam.sections + 1)),
        "x_ft": model.beam.x.tolist(),
        "quantity": args.quantity,
        "units": unit_label(args.quantity, args.units),
        "hull": {"re": hull.real.tolist(), "im": hull.imag.tolist()},
        "sprung": {name: {"re": sprung[:, i].real.tolist(), "im": sprung[:, i].imag.tolist()}
                   for i, name in enumerate(sprung_names(model))},
    }
    return json.dumps(doc) + "\n"


def _csv(args, response) -> str:
    import numpy as np

    from ..mechanics.forced import sprung_names

    hull, sprung = response.values(args.quantity, args.units)
    model = response.model
    x = model.beam.x
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["frequency_cpm", "station", "x_ft", "amplitude", "phase_deg", "point"])

    def num(v: float) -> str:
        return repr(float(v) + 0.0)

    names = sprung_names(model)
    for k, f in enumerate(response.frequency_cpm):
        for n in range(hull.shape[1]):
            v = hull[k, n]
            w.writerow([num(f), n, num(x[n]), num(abs(v)), num(np.degrees(np.angle(v))), "hull"])
        for i, s in enumerate(model.sprung_masses):
            v = sprung[k, i]
            w.writerow([num(f), s.station, num(x[s.station]), num(abs(v)), num(np.degrees(np.angle(v))),
                        names[i]])
    return buf.getvalue()


def _text(args, response, unit: str) -> str:
    import numpy as np

    from ..mechanics.forced import sprung_names

    model = response.model
    hull, sprung = response.values(args.quantity, args.units)
    names = sprung_names(model)
    lines = [f"{model.title}: forced response ({args.method}), {args.quantity} in {unit}, phase from force 1"]
    for j, f in enumerate(response.forces, 1):
        lines.append(f"  force {j}: {f.description}")
    damping = [f"hull loss factor {model.loss_factor:g}" if model.loss_factor else "no hull damping"]
    dampers = [f"#{i + 1}" for i, s in enumerate(model.sprung_masses) if s.damping is not None]
    if dampers:
        damping.append(f"dampers on sprung mass {', '.join(dampers)}")
    lines.append("  damping: " + "; ".join(damping)
                 + ("" if model.damped else " (the response is unbounded at each natural frequency)"))
    widths = [max(12, len(name) + 2) for name in names]
    head = f"{'cpm':>10}  {'peak':>12}  {'station':>7}  {'x (ft)':>8}  {'phase':>7}"
    for name, w in zip(names, widths):
        head += f"  {'|' + name + '|':>{w}}"
    lines.append(head)
    for k, f in enumerate(response.frequency_cpm):
        amp = np.abs(hull[k])
        i = int(np.argmax(amp))
        row = (f"{f:10.4f}  {amp[i]:12.6g}  {i:>7d}  {model.beam.x[i]:8.2f}  "
               f"{np.degrees(np.angle(hull[k, i])):7.1f}")
        for s, w in enumerate(widths):
            row += f"  {abs(sprung[k, s]):{w}.6g}"
        lines.append(row)
    lines.append(f"peak: the largest |{args.quantity}| ({unit}) over the hull's stations, where, and its phase "
                 "(degrees from force 1)" + ("; |name|: each sprung mass's amplitude" if names else ""))
    return "\n".join(lines) + "\n"


def _figure(args, response) -> bytes:
    from ..mechanics.forced import response_peaks
    from ..output.forced_plots import forced_figure
    from ..output.plots import png_bytes

    model = response.model
    title = (f"{model.title}: forced {args.quantity} ({args.method})")
    if args.band is None:
        return png_bytes(forced_figure(response, quantity=args.quantity, units=args.units, title=title))
    lo, hi, _ = args.band
    natural, which = _natural_marks(args, model, hi)
    peaks = response_peaks(response.hull)
    return png_bytes(forced_figure(response, quantity=args.quantity, units=args.units, title=title, band=True,
                                   natural_cpm=[f for f in natural if f >= lo], natural_label=which,
                                   profiles=peaks))


#: lumped DOFs up to which the band figure marks the damped natural frequencies (the complex
#: modes are a dense eigenproblem of twice the DOFs); above, the undamped ones of the analog
MARK_DAMPED_DOFS = 600


def _natural_marks(args, model, hi: float) -> tuple[list[float], str]:
    """The natural frequencies (cpm) up to ``hi`` marked on the band figure, and their label."""
    from dataclasses import replace

    from ..mechanics.lumped import lumped_modes
    from ..mechanics.solve import solve_modes

    beam = model.beam
    dofs = beam.sections + 1 + (beam.sections if beam.has_shear else 0) + len(model.sprung_masses)
    if not model.damped:  # the band solver: any size
        from ..mechanics.banded import banded_modes

        return [m.cpm for m in banded_modes(beam, model.sprung_masses, max_cpm=hi)], "natural frequency (lumped)"
    if dofs <= MARK_DAMPED_DOFS:
        modes = lumped_modes(beam, model.sprung_masses, max_cpm=hi, loss_factor=model.loss_factor)
        return [m.cpm for m in modes], "damped natural frequency (lumped)"
    # a big damped model: its undamped natural frequencies, from the lossless analog's fast
    # (reciprocal, inertia-certified) path
    undamped = replace(model, loss_factor=0.0,
                       sprung_masses=tuple(replace(s, damping=None) for s in model.sprung_masses))
    print(f"{args.model}: note: --plot marks the undamped natural frequencies ({dofs} degrees of freedom: the "
          "damped ones are a dense eigenproblem); the response is the damped one", file=sys.stderr)
    return [m.cpm for m in solve_modes(undamped, "analog", max_cpm=hi)], "undamped natural frequency (analog)"


def add_parsers(sub) -> None:
    """Register ``forced`` on ``sub`` (an argparse subparsers action)."""
    f = sub.add_parser("forced", help="forced vibration: the hull's steady response to harmonic forces "
                                      "(vibration generator, propeller), with hull damping")
    f.add_argument("model")
    f.add_argument("--station", type=int, action="append", metavar="S",
                   help="station of an extra constant force (pairs with --force; repeatable)")
    f.add_argument("--force", type=tons, action="append", metavar="TONS",
                   help="amplitude of that force, tons (phase 0)")
    g = f.add_mutually_exclusive_group(required=True)
    g.add_argument("--rpm", type=rpm_list, metavar="R1,R2,...",
                   help="forcing speeds, rpm (= cpm of the force)")
    g.add_argument("--band", type=band_spec, metavar="LO:HI:POINTS",
                   help="a linear band of forcing frequencies, cpm")
    f.add_argument("--method", choices=("analog", "lumped"), default="analog",
                   help="analog: the circuit driven by current sources (default); lumped: the dynamic "
                        "stiffness solved directly")
    f.add_argument("--quantity", choices=("displacement", "velocity", "acceleration"), default="displacement")
    f.add_argument("--units", choices=("ft", "in", "mm", "mils"), default="ft",
                   help="length unit (velocity per s, acceleration per s^2); mils = 0.001 in")
    f.add_argument("--json", action="store_true", help="JSON on stdout")
    f.add_argument("-o", "--output", metavar="FILE", help="FILE.csv (long form) or FILE.json")
    f.add_argument("--plot", metavar="FILE.png", help="the amplitude profiles (the report's Figure 6)")
    add_restrict_includes(f, "a table = CSV")
    f.set_defaults(func=cmd_forced)


__all__ = ["add_parsers", "cmd_forced"]
