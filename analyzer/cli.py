"""Command-line front end: ``analyzer sweep|resonances|export-spice|build|modes ...``.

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


def _save_figure(fig, path: str) -> None:
    """Render a matplotlib figure to PNG bytes, then write them atomically."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    _write_atomic(path, buf.getvalue())


def _check_output_suffix(path: str | None, allowed: Sequence[str], option: str) -> None:
    if path is not None and Path(path).suffix.lower() not in allowed:
        raise CliError(f"{option} {path}: the file name must end in {' or '.join(allowed)}")


def _fmt(x: float) -> str:
    return repr(float(x))


# ---- netlist commands ---------------------------------------------------------

def _load_circuit(path: str):
    from .netlist import parse_file
    from .topology import check

    circuit = parse_file(path)
    check(circuit)
    return circuit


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
    return frequency_points(spacing, points, start, stop)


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
    circuit = _load_circuit(args.netlist)
    freqs = _frequency_axis(args, circuit)
    probes = _probes(args, circuit)
    volts = sweep_voltages(circuit, freqs, probes)  # (F, P)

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
        lines = [",".join(cols)]
        lines.extend(",".join(map(repr, row)) for row in table.tolist())
        text = "\n".join(lines) + "\n"
    fig = None
    if args.plot:
        from . import plots
        from .resonance import find_resonances

        marks = None
        if freqs.size > 1 and freqs[-1] > freqs[0]:
            lo = max(freqs[0], 1e-12)
            marks = [r.frequency_hz for r in find_resonances(circuit, lo, freqs[-1]).resonances]
        spacing = args.spacing or (circuit.ac.spacing if circuit.ac else "lin")
        fig = plots.sweep_figure(freqs, {p: volts[:, k] for k, p in enumerate(probes)},
                                 title=circuit.title, log_x=spacing != "lin", resonances=marks)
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

    circuit = _load_circuit(args.netlist)
    start, stop = _band(args, circuit)
    result = find_resonances(circuit, start, stop)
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
        q = f"  {r.q:12.6g}" if lossy else ""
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

    model = load_model(args.model)
    compiled = compile_model(model)
    _emit(write(compiled.circuit), args.output)


def cmd_modes(args) -> None:
    from .mechanics.modelfile import load_model
    from .mechanics.solve import solve_modes

    model = load_model(args.model)
    modes = solve_modes(model, method=args.method, max_cpm=args.max_cpm)
    if args.json:
        doc = {"title": model.title, "method": args.method, "modes": [
            {"frequency_cpm": m.cpm, "frequency_hz": m.hz, "omega_rad_s": m.omega,
             "nodes": m.nodes, "shape": list(map(float, m.shape)),
             "sprung_displacements": list(map(float, m.sprung))}
            for m in modes]}
        _emit(json.dumps(doc, indent=1) + "\n", args.output)
        return
    lines = [f"{model.title}: {len(modes)} modes ({args.method})",
             f"{'mode':>4}  {'cpm':>12}  {'Hz':>10}  {'nodes':>5}"]
    for i, m in enumerate(modes, 1):
        lines.append(f"{i:>4}  {m.cpm:12.4f}  {m.hz:10.5f}  {m.nodes:>5}")
    _emit("\n".join(lines) + "\n", args.output)


# ---- parser -----------------------------------------------------------------------

class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own exit status is already 2
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1: {text!r}")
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
    b.set_defaults(func=cmd_build)

    m = sub.add_parser("modes", help="natural frequencies (cpm) and mode shapes of a model")
    m.add_argument("model")
    m.add_argument("--method", choices=("analog", "lumped", "exact"), default="analog")
    m.add_argument("--max-cpm", type=float, default=None, help="highest frequency to list, cpm")
    m.add_argument("--json", action="store_true")
    m.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of stdout")
    m.set_defaults(func=cmd_modes)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable = args.func
    try:
        func(args)
    except AnalyzerError as exc:
        print(str(exc), file=sys.stderr)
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


if __name__ == "__main__":
    sys.exit(main())
