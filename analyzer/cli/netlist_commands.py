"""The netlist commands: ``sweep`` (in :mod:`.sweep_command`), ``resonances`` and ``export-spice``."""
from __future__ import annotations

import json
import math
import sys

from ..errors import Location
from ..output.formats import resonances_json
from .common import (
    CliError, CommandIO, add_restrict_includes, frequency, load_circuit, load_solvable, one_line,
)


def _band(args, circuit) -> tuple[float, float]:
    ac = circuit.ac
    start = args.start if args.start is not None else (ac.fstart if ac else None)
    stop = args.stop if args.stop is not None else (ac.fstop if ac else None)
    if start is None or stop is None:
        raise CliError(f"{args.netlist}: no .ac line; give --start and --stop")
    if stop <= start and ac is not None and args.start is None and args.stop is None:
        raise CliError(f"{args.netlist}: the .ac line is the single frequency {ac.fstart:g} Hz; resonances "
                       f"are searched in a band: give --start and --stop (Hz), e.g. --start {ac.fstart / 100:g} "
                       f"--stop {ac.fstart * 100:g}")
    if stop <= start:
        given = [o for o, v in (("--start", args.start), ("--stop", args.stop)) if v is not None]
        where = " and ".join(given) if given else ""
        from_ac = len(given) < 2
        what = (f"{where} {'with ' if where else ''}the .ac line" if from_ac else where).strip()
        loc = ac.location if from_ac and ac is not None and ac.location is not None else Location(args.netlist)
        raise CliError(f"the band needs start < stop, got {start:g} .. {stop:g} Hz (from {what})", loc)
    return start, stop


def _reactive(circuit) -> bool:
    """True when the circuit stores energy (a capacitor or an inductor): without one,
    det(G + sC) does not depend on s and there are no natural frequencies at all."""
    from ..circuit.elements import Capacitor, Inductor

    return any(isinstance(e, (Capacitor, Inductor)) for e in circuit)


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def _mechanical_nu(circuit) -> float | None:
    """ν of a netlist written by ``analyzer build`` (its ``* analyzer:`` note), else None."""
    from ..mechanics.compile import note_values

    values = note_values(circuit.notes)
    return None if values is None else values["nu"]


def _resonance_record(r, nu: float | None) -> dict:
    """Every frequency of one resonance, with clear keys (JSON)."""
    s = complex(r.s) if r.s else complex(0.0, r.omega or 2 * math.pi * r.frequency_hz)
    f0 = abs(s) / (2 * math.pi)
    doc = {"frequency_hz": r.frequency_hz,
           "damped_natural_frequency_hz": r.frequency_hz,
           "undamped_natural_frequency_hz": f0 if r.q is not None else r.frequency_hz,
           "q": r.q, "damping_ratio": r.damping_ratio,
           "s": {"re": s.real, "im": s.imag},
           "peak_frequency_hz": r.peak_hz,
           "excited": r.excited}
    if nu is not None:
        doc["mechanical"] = {"nu": nu, "damped_natural_frequency_cpm": 60.0 * r.frequency_hz / nu,
                             "undamped_natural_frequency_cpm": 60.0 * doc["undamped_natural_frequency_hz"] / nu}
    return doc


def cmd_resonances(args) -> None:
    from ..circuit.netlist import restamp
    from .common import solvable_form
    from .sweep_command import command_line_steps, step_label

    io = CommandIO(args, [args.netlist])
    circuit, form = load_solvable(io, args.netlist, keep_statements=bool(args.step),
                                  uses=frozenset({"step"}))
    runs = command_line_steps(args, circuit)
    if not runs[0]:
        io.commit(_resonance_output(args, circuit, form))
        return
    # one block per run: circuits built one at a time
    if args.json:
        docs = []
        for params in runs:
            c = restamp(circuit, params)
            doc = json.loads("".join(_resonance_output(args, c, solvable_form(c))))
            docs.append({"params": params, **doc})
        io.commit(json.dumps({"steps": docs}, indent=1) + "\n")
        return

    def blocks():
        for k, params in enumerate(runs):
            c = restamp(circuit, params)
            yield ("\n" if k else "") + f"step {step_label(params)}\n"
            yield from _resonance_output(args, c, solvable_form(c))

    io.commit(blocks())


def _resonance_output(args, circuit, form):
    """The pieces of the ``resonances`` output (text, or JSON with ``--json``) of one circuit."""
    from ..analysis.resonance import find_resonances

    if not _reactive(circuit):  # whatever the band: say so rather than ask for one
        print(f"{args.netlist}: note: no capacitor or inductor: the circuit stores no energy and has "
              "no natural frequencies at any frequency", file=sys.stderr)
        if args.json:
            return [json.dumps({"resonances": []}, indent=1) + "\n"]
        return [f"{circuit.title or args.netlist}: 0 resonances (no capacitor or inductor)\n"]
    start, stop = _band(args, circuit)
    result = find_resonances(circuit, start, stop, form=form, check_topology=False)
    if result.fmin_hz > start:  # fmin = 0: the library starts the band at 1e-6 × fmax
        print(f"{args.netlist}: warning: the band starts at {result.fmin_hz:g} Hz, not {start:g} Hz "
              "(0 Hz modes are never resonances); give --start to search lower", file=sys.stderr)
        start = result.fmin_hz
    for w in result.warnings:
        print(one_line(f"{args.netlist}: warning: {w}", [args.netlist]), file=sys.stderr)
    nu = _mechanical_nu(circuit)
    if args.json:
        extra = ({"mechanical": {"nu": nu, "note": "from the deck's '* analyzer:' line: cpm = 60 Hz / nu"}}
                 if nu is not None else None)
        return resonances_json(result.resonances, record=lambda r: _resonance_record(r, nu), extra=extra)
    lossy = any(r.q is not None and r.q != float("inf") for r in result.resonances)
    title = (f"{circuit.title or args.netlist}: {_plural(len(result.resonances), 'resonance')} "
             f"in {start:g} .. {stop:g} Hz")
    if lossy:
        title += ("; fd = damped natural frequency Im(s)/2pi, Q = |s|/(2 sigma) = 1/(2 zeta), "
                  "f0 = undamped natural frequency |s|/2pi, peak = peak of the driven response (sum of |V|^2)")
    if nu is not None:
        title += f"; cpm = mechanical frequency (60 Hz / nu, nu = {nu:g} from the deck's analyzer note)"
    lines = [title]
    if lossy:
        head = (f"{'#':>3}  {'damped fd (Hz)':>18}  {'Q':>12}  {'zeta':>10}  {'undamped f0 (Hz)':>18}  "
                f"{'peak (Hz)':>16}")
        if nu is not None:
            head += f"  {'fd (cpm)':>12}  {'f0 (cpm)':>12}"
    else:
        head = f"{'#':>3}  {'frequency (Hz)':>18}" + (f"  {'cpm':>12}" if nu is not None else "")
    lines.append(head + "  excited")
    driven = _driven(circuit)
    for i, r in enumerate(result.resonances, 1):
        excited = _excited_label(r, driven)
        if lossy:
            rec = _resonance_record(r, nu)
            # an undamped mode of a lossy circuit (a part no resistor reaches) has q None
            q = f"{r.q:12.6g}" if r.q is not None else f"{'inf':>12}"
            peak = f"{r.peak_hz:16.10g}" if r.peak_hz is not None else f"{'-':>16}"
            row = (f"{i:>3}  {r.frequency_hz:18.10g}  {q}  {r.damping_ratio:10.4g}  "
                   f"{rec['undamped_natural_frequency_hz']:18.10g}  {peak}")
            if nu is not None:
                m = rec["mechanical"]
                row += f"  {m['damped_natural_frequency_cpm']:12.6f}  {m['undamped_natural_frequency_cpm']:12.6f}"
        else:
            row = f"{i:>3}  {r.frequency_hz:18.10g}" + (f"  {60.0 * r.frequency_hz / nu:12.6f}" if nu else "")
        lines.append(f"{row}  {excited}")
    head_text = "\n".join(lines) + "\n"
    if not args.voltages:
        return [head_text]

    def chunks():  # one mode at a time: 500,000 nodes × 20 modes are 10 million lines
        yield head_text
        for i, r in enumerate(result.resonances, 1):
            names = list(r.voltages)
            v = r.voltage_array()
            if v.dtype.kind == "c":
                body = "".join(f"  {n:>12}  {x.real:+.6f}" + (f"{x.imag:+.6f}j" if x.imag else "") + "\n"
                               for n, x in zip(names, v.tolist()))
            else:
                body = "".join(f"  {n:>12}  {x:+.6f}\n" for n, x in zip(names, v.tolist()))
            yield f"\nmode {i} at {r.frequency_hz:.10g} Hz: node voltages\n" + body

    return chunks()


def _driven(circuit) -> bool:
    """The circuit has an independent source with a non-zero AC value."""
    from ..circuit.elements import CurrentSource, VoltageSource

    return any(isinstance(e, (VoltageSource, CurrentSource)) and e.ac != 0 for e in circuit)


def _excited_label(r, driven: bool) -> str:
    """Why a mode is (not) excited, in the words of the warnings ``find_resonances``
    gives: a mode the sources drive (participation ≥ PARTICIPATION_WARN) without a
    response peak is warned about as "masked by a neighbour or heavily damped" (a Q
    near critical damping), never "source at a node"."""
    from ..analysis.resonance.find import PARTICIPATION_WARN

    if r.excited:
        return "yes"
    if not driven:
        return "no (no AC source)"
    if r.participation >= PARTICIPATION_WARN:
        return "no (driven, but no response peak)"
    return "no (source at a node)"


def cmd_export_spice(args) -> None:
    from ..circuit.spice import export_ngspice

    io = CommandIO(args, [args.netlist])
    circuit = load_circuit(io, args.netlist)
    deck = export_ngspice(circuit)  # (its refusals hold for both forms)
    if args.keep_hierarchy:
        deck = _hierarchical_deck(io, args.netlist)
    io.commit(deck)


def _hierarchical_deck(io, path: str) -> str:
    """``--keep-hierarchy``: the source's lines with .subckt, X and .param kept (the
    netlist was parsed already: this reads the same files again, under the same policy)."""
    from ..circuit.spice_hierarchy import export_hierarchical

    reader = io.reader(path)
    try:
        return export_hierarchical(path, inputs=reader)
    finally:
        io.protect(reader)


def add_parsers(sub) -> None:
    """Register the netlist commands on ``sub`` (an argparse subparsers action)."""
    from .sweep_command import add_parser

    add_parser(sub)

    r = sub.add_parser("resonances", help="every resonance of a netlist in a band, with its mode voltages")
    r.add_argument("netlist")
    r.add_argument("--start", type=frequency, help="band start, Hz (default: the .ac line)")
    r.add_argument("--stop", type=frequency, help="band stop, Hz")
    r.add_argument("--json", action="store_true", help="JSON output")
    r.add_argument("--voltages", action="store_true", help="also print each mode's node voltages")
    r.add_argument("--step", action="append", metavar="SPEC",
                   help="step a .param, as in sweep: one block of resonances per run")
    r.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of stdout")
    add_restrict_includes(r, ".include files")
    r.set_defaults(func=cmd_resonances)

    e = sub.add_parser("export-spice", help="write a deck that ngspice runs unchanged")
    e.add_argument("netlist")
    e.add_argument("-o", "--output", metavar="DECK", required=True)
    e.add_argument("--keep-hierarchy", action="store_true",
                   help="keep .subckt, X, .param and expressions as in the source (default: flat, numbers)")
    add_restrict_includes(e, ".include files")
    e.set_defaults(func=cmd_export_spice)
