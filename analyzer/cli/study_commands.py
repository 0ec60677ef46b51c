"""The ``study`` command: a parameter study of a model, streamed to CSV or Parquet, with its
veering diagram."""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

from ..errors import AnalyzerError
from .common import CliError, CommandIO, add_restrict_includes, check_output_suffix, int_at_least, positive_int

#: the library's key at the start of a message → the option that gave it
_OPTIONS = {"design": "--design", "samples": "--samples", "max_cpm": "--max-cpm", "method": "--method",
            "workers": "--workers", "scheduler": "--scheduler", "cross_check": "--cross-check",
            "vary": "--vary", "seed": "--seed", "beam": None}


def _vary(text: str) -> tuple[str, str]:
    path, sep, spec = text.partition("=")
    if not sep or not path.strip():
        raise CliError(f"--vary {text}: give PATH=SPEC (e.g. sprung_mass[0].f0_cpm=100:400:31)")
    return path.strip(), spec


class Progress:
    """``study: 4000/10000 configurations, 3500/s, ETA 1.7 s`` on stderr, for studies longer
    than a second (at most twice a second; on one line when stderr is a terminal)."""

    def __init__(self, stream=None, delay: float = 1.0):
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.last = -math.inf  # the first line as soon as the delay is over
        self.delay = delay
        self.shown = False
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def __call__(self, done: int, total: int) -> None:
        now = time.perf_counter() - self.t0
        # a terminal's line is rewritten twice a second; a log gets a line every 5 s
        if now < self.delay or (now - self.last < (0.5 if self.tty else 5.0) and done < total):
            return
        self.last = now
        rate = done / now if now > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else math.inf
        text = f"study: {done}/{total} configurations, {rate:.0f}/s, ETA {eta:.1f} s"
        self.stream.write(("\r" + text) if self.tty else text + "\n")
        self.shown = True
        self.stream.flush()

    def close(self) -> None:
        if self.shown and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _option_error(exc: AnalyzerError, args, vary: list[tuple[str, str]]) -> AnalyzerError:
    """A library message that names a path or an option key, re-phrased with the option."""
    msg = exc.message
    path = getattr(exc, "path", None)
    given = dict(vary)
    head = msg.split(":", 1)[0]
    if path is None and head in given:
        path = head
    if path is not None and path in given:
        if msg.startswith(f"{path}="):  # the spec's own message names PATH=SPEC already
            return CliError(f"--vary {msg}")
        rest = msg[len(path) + 1:].strip() if msg.startswith(path + ":") else msg
        return CliError(f"--vary {path}={given[path]}: {rest}")
    key = head.split(" ")[0]
    if key in _OPTIONS and _OPTIONS[key] is None:  # about the model file itself
        return CliError(f"{args.model}: {msg}")
    if key in _OPTIONS:
        return CliError(f"{_OPTIONS[key]}: {msg[len(key) + 1:].strip()}")
    return exc


def cmd_study(args) -> None:
    from ..mechanics.study.engine import prepare
    from ..output.study_files import TableWriter

    check_output_suffix(args.output, (".csv", ".parquet"), "-o")
    check_output_suffix(args.plot, (".png",), "--plot")
    if args.output and Path(args.output).suffix.lower() == ".parquet":
        from ..output.study_files import import_pyarrow

        import_pyarrow()
    io = CommandIO(args, [args.model])
    model = io.model(args.model)
    vary = [_vary(v) for v in args.vary]
    if args.design == "lhs" and args.samples is None:
        raise CliError("--design lhs: give --samples N")
    try:
        study = prepare(model, vary, design=args.design, samples=args.samples, seed=args.seed,
                        max_cpm=args.max_cpm, method=args.method, workers=args.workers,
                        scheduler=args.scheduler, cross_check=args.cross_check, model_name=args.model)
    except AnalyzerError as exc:
        raise _option_error(exc, args, vary) from None
    if args.design == "lhs":
        for (path, _), spec in zip(vary, study.design.specs):
            if spec.kind != "list" and spec.count is not None:
                print(f"{args.model}: note: --vary {path}: the count {spec.count} is not used by the lhs design "
                      f"(--samples {args.samples} points over {spec.start:g}..{spec.stop:g})", file=sys.stderr)
    plot = _PlotData(study) if args.plot else None
    # the table streams into a scratch file; the output writer commits it with the figure
    writer = TableWriter(args.output, study.columns) if (args.output or not args.plot) else None
    progress = Progress()
    try:
        for chunk in study.chunks(progress):
            if writer is not None:
                writer.write(chunk.columns)
            if plot is not None:
                plot.add(chunk)
        progress.close()
        png = plot.render(model, args) if plot is not None else None
        table = writer.finish(study.metadata) if writer is not None else None
        io.commit(table, png)
    except AnalyzerError as exc:
        progress.close()
        raise _option_error(exc, args, vary) from None
    finally:
        if writer is not None:
            writer.close()
    _summary(args, study.metadata)


def _summary(args, meta: dict) -> None:
    cc = meta["cross_check"]
    lines = [f"study: {meta['configurations']} configurations, {meta['rows']} modes"
             + (f" at or below {meta['max_cpm']:g} cpm" if meta["max_cpm"] else "")
             + f" ({meta['method']}), every list certified complete (an inertia count"
             + ("; damped configurations: the root count of their eigenproblem" if meta.get("damped") else "")
             + "); cross-check by "
             f"{cc['method']} of configurations {', '.join(map(str, cc['configurations']))}: worst relative "
             f"difference {cc['worst_relative_difference']:.2g}"]
    if meta["configurations_without_modes"]:
        lines.append(f"note: {meta['configurations_without_modes']} configuration(s) have no mode at or below "
                     f"--max-cpm (no rows)")
    if meta["overdamped_modes_left_out"]:
        lines.append(f"warning: {meta['overdamped_modes_left_out']} over-damped mode(s) (zeta >= 1, they do not "
                     "oscillate) have no natural frequency and are not listed")
    for d in cc["differences"]:
        lines.append(f"warning: cross-check: {d}")
    for n in meta["notes"]:
        lines.append(f"warning: {n}")
    for line in lines:
        print(f"{args.model}: {line}", file=sys.stderr)


class _PlotData:
    """What the veering diagram needs of each row, kept while the table streams past."""

    def __init__(self, study):
        self.study = study
        self.parts: list[dict] = []
        self.refs: list[dict] = []
        self._cache: dict = {}

    def add(self, chunk) -> None:
        from ..mechanics.study.references import config_references

        c = chunk.columns
        keep = ["config", "mode", "frequency_cpm", "nodes", "added"] + [p.text for p in self.study.ctx.paths[:2]]
        self.parts.append({k: c[k] for k in keep})
        values = self.study.design.values(chunk.start, chunk.start + chunk.size)
        self.refs.append(config_references(self.study.ctx, values, self._cache))

    def render(self, model, args) -> bytes:
        import numpy as np

        from ..output import study_plots
        from ..output.plots import png_bytes

        data = {k: np.concatenate([p[k] for p in self.parts]) for k in self.parts[0]} if self.parts else {}
        if not data or data["config"].size == 0:
            raise CliError(f"--plot {args.plot}: no modes to draw"
                           + (f" at or below --max-cpm {args.max_cpm:g}" if args.max_cpm else ""))
        refs = {k: np.concatenate([r[k] for r in self.refs]) for k in self.refs[0]}
        fig = study_plots.veering_figure(data, [p.text for p in self.study.ctx.paths], refs,
                                         title=f"{model.title}: {self.study.ctx.method} study",
                                         max_cpm=args.max_cpm, design=self.study.design.kind)
        return png_bytes(fig)


def _seed(text: str) -> int:
    return int_at_least(text, 0)


def add_parsers(sub) -> None:
    """Register ``study`` on ``sub`` (an argparse subparsers action)."""
    s = sub.add_parser("study", help="parameter study: the modes of many configurations of a model "
                                     "(CSV/Parquet table, veering diagram)")
    s.add_argument("model")
    s.add_argument("--vary", action="append", required=True, metavar="PATH=SPEC",
                   help="a model value and its values: sprung_mass[0].f0_cpm=100:400:31, "
                        "sprung_mass[0].mass=log:1:100:21, sprung_mass[0].station=2,6,10, "
                        "damping.loss_factor=0:0.05:6, beam.EI=1e10:2e10:5, beam.masses*=0.9,1,1.1 "
                        "(repeat for several)")
    s.add_argument("--design", choices=("grid", "lhs"), default="grid",
                   help="grid: every combination (default); lhs: a Latin hypercube of --samples points")
    s.add_argument("--samples", type=positive_int, default=None, metavar="N", help="points of the lhs design")
    s.add_argument("--seed", type=_seed, default=0, help="seed of the lhs design and of the cross-check sample")
    s.add_argument("--max-cpm", type=float, default=None, help="highest frequency listed, cpm (default: all)")
    s.add_argument("--method", choices=("lumped", "analog"), default="lumped",
                   help="lumped (batched, default) or analog (the circuit, one configuration at a time)")
    where = s.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_int, default=None, metavar="N",
                       help="solve the chunks on a local pool of N processes")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="solve the chunks on a Dask distributed cluster (tcp://HOST:PORT)")
    s.add_argument("--cross-check", type=int, default=3, metavar="K",
                   help="configurations cross-checked by the other method (at least 3, default 3)")
    s.add_argument("-o", "--output", metavar="FILE", help="FILE.csv or FILE.parquet (default: CSV on stdout)")
    s.add_argument("--plot", metavar="FILE.png", help="the veering diagram")
    add_restrict_includes(s, "a table = CSV")
    s.set_defaults(func=cmd_study)
