"""The deck's ``.meas ac`` lines in the ``sweep`` command: parsed and checked against the
circuit, evaluated on each run's sweep, printed as ngspice prints them and put in the
JSON.

Where the lines go: with ``-o FILE`` the sweep goes to the file and the measurements
to stdout (ngspice's batch-mode block); with the sweep on stdout they go to stderr, so
that the CSV stays a CSV. A measurement without a value on a sweep (no crossing, a
point outside it) is a ``FILE:LINE: warning:`` on stderr and ``{"value": null,
"error": ...}`` in the JSON, as ngspice reports it and goes on with the others.
"""
from __future__ import annotations

import sys

from ..errors import NetlistError
from .common import one_line


def measurements_of(circuit, path: str) -> list:
    """The ``.meas ac`` lines of ``circuit`` parsed (:class:`Measurement`), each probe
    checked against its nodes and branch currents; other analyses' ``.meas`` lines are
    named in one note on stderr. Raises :class:`NetlistError` at the line."""
    from ..analysis.measure_syntax import meas_analysis, parse_meas
    from ..analysis.probes import ProbeError, check_probe

    nodes = set(circuit.nodes)
    branches = [e.name for e in circuit if e.has_branch]
    out, names, noted = [], {}, False
    for loc, text in circuit.measures:
        analysis = meas_analysis(text)
        if analysis != "ac":
            if not noted:
                noted = True
                what = f"{text.split()[0]} {analysis or ''}".strip()
                print(one_line(f"{loc or path}: note: {what}: accepted and ignored (only .meas ac "
                               "is computed)", [path]), file=sys.stderr)
            continue
        m = parse_meas(text, loc)
        if m.name in names:
            raise NetlistError(f".meas ac {m.name}: a second measurement of that name (first at "
                               f"{names[m.name]})", loc)
        names[m.name] = loc
        for p in probes_of_measurement(m):
            try:
                check_probe(p, nodes, branches)
            except ProbeError as exc:
                raise NetlistError(f".meas ac {m.name}: {exc.message}", loc) from None
        out.append(m)
    return out


def probes_of_measurement(m) -> list:
    """Every probe a measurement reads (FIND / MAX ... the WHEN, TRIG and TARG ones)."""
    conds = [c for c in (m.when, m.trig, m.targ) if c is not None]
    return [p for p in [m.probe, *(c.probe for c in conds)] if p is not None]


def parameter_names(measures) -> set[str]:
    """Every name a measurement's values or PARAM expression may read (lower-case words
    of its expressions; a superset of the parameters it uses)."""
    import re

    from ..analysis.measure_syntax import Expr

    texts = [m.expr for m in measures if m.expr]
    for m in measures:
        conds = [c for c in (m.when, m.trig, m.targ) if c is not None]
        values = [m.at, m.start, m.stop] + [v for c in conds for v in (c.value, c.start, c.stop, c.at)]
        texts += [v.text for v in values if isinstance(v, Expr)]
    return {w.lower() for t in texts for w in re.findall(r"[A-Za-z_][A-Za-z0-9_]*", t)}


def evaluate(measures, freqs, source, params, degrees: bool):
    """The :class:`MeasureReport` of one run (``params``: the deck's top-level
    parameters with the run's stepped values)."""
    from ..analysis.measure import run_measures
    from ..circuit.expr import evaluate as evaluate_expr

    return run_measures(measures, freqs, source, degrees=degrees, evaluate=evaluate_expr, params=params)


def json_field(report, measures) -> dict:
    """``{name: {"value": v, extras...}}`` in deck order, failures ``{"value": null, "error"}``."""
    done = {r.name: r.as_dict() for r in report.results}
    done.update({exc.name: {"value": None, "error": exc.message} for exc in report.failures})
    return {m.name: done[m.name] for m in measures}


def warn_failures(report, path: str, label: str = "") -> None:
    for exc in report.failures:
        where = exc.location or path
        print(one_line(f"{where}: warning: .meas {exc.message}" + (f" ({label})" if label else ""),
                       [path]), file=sys.stderr)


def text_block(report, label: str = "") -> str:
    """ngspice's batch-mode block; a stepped run's begins with ``step NAME=value ...``."""
    from ..analysis.measure import format_report

    return (f"step {label}\n" if label else "") + format_report(report)
