"""``.meas ac`` measurements on a swept AC result, evaluated as ngspice-39 evaluates them
(the lines are parsed by :mod:`analyzer.analysis.measure_syntax`).

What ngspice-39 computes (``src/frontend/com_measure2.c``), and so do we:

* The measured value of a probe is real: ``vm`` = hypot(re, im), ``vdb`` = 20·log10 of
  it, ``vp`` = atan2(im, re) in radians (degrees with ``degrees=True``, ngspice's
  ``set units=degrees``), ``vr``/``vi`` the parts — and a plain ``v(x)`` or ``i(V1)``
  is its **real part**.
* Interpolation is linear in frequency (not in log f) on that real quantity:
  ``FIND AT`` and the ``WHEN`` crossings alike.
* Window: points with f < FROM are skipped, the scan stops at the first f > TO;
  MAX/MIN/PP/AVG use the points in the window without interpolating at its edges.
  MAX and MIN report the last of equal extremes. ``AVG`` is the trapezoidal
  integral over the window's points divided by their span. ``RMS``/``INTEG``
  interpolate the ends at FROM and TO and integrate with Simpson's 3/8 and 1/3 rules
  where consecutive steps are equal (within 100 ulps), trapezoids elsewhere
  (so log sweeps are trapezoids); RMS = sqrt(integral of value² / span).
* Crossings: a point at or above ``val`` is *above*; rising = below → above,
  falling = above → at-or-below; ``CROSS`` counts both; without RISE/FALL/CROSS the
  first crossing of either kind; ``LAST`` the last one of its kind. TRIG and TARG
  share a FROM given on one of them only.
* Printed lines (ngspice's batch format, :meth:`MeasResult.line`)::

      name                =  %e                         FIND
      name                =   %.{p}e                    WHEN (p = 5, NGSPICE_MEAS_PRECISION)
      name                =  %e at=  %e                 MAX, MIN: the frequency of the extreme
      name                =  %e with=  %e               MAX_AT, MIN_AT: the frequency, then the extreme
      name                =  %e from=  %e to=  %e       PP: FROM and TO as given (0 if absent);
                                                        AVG: FROM (0 if absent) and the frequency
                                                        where the scan stopped (the first point
                                                        beyond TO, or the last point)
      name                =   %.{p}e from=  %.{p}e to=  %.{p}e   RMS, INTEG: the integration span
      name                =  %e targ=  %e trig=  %e     TRIG/TARG: targ − trig, targ, trig
      name                =  %.{p}e                     PARAM

Where we differ from ngspice-39, on purpose (its answer there is wrong or missing):

* A crossing between the first two points of the window is found. ngspice-39 sets
  up its above/below state only at the second point, so it misses such a crossing
  (without RISE/FALL/CROSS, and for FALL=1), or, for RISE=1/CROSS=1, reports a value
  extrapolated from the next interval (e.g. 780.66 Hz for a crossing at 783.45 Hz).
* An empty window (or one point for AVG/RMS/INTEG) is an error; ngspice-39 prints
  0 for MAX/MIN/AVG of an empty window.
* ``v(a,b)`` and its ``vdb(a,b)`` … work; ngspice-39's ``.meas`` says "no such vector".
* ``vdb`` of a zero magnitude is an error; ngspice-39's ``.meas`` computes with -inf.
* Refused rather than guessed: ``TD=`` (transient only), two of RISE/FALL/CROSS,
  RISE/FALL/CROSS=0 or non-integers, ``TO<=0`` (ngspice reads TO=0 as "no limit"),
  FROM > TO, ``AT`` without ``=`` (ngspice refuses it too), ``TARG AT=`` (ngspice-39
  crashes on it), ``WHEN v(a)=v(b)`` (two vectors), ``DERIV``/``ERR*`` (ngspice has
  none), and any measurement other than ``.meas ac``.

Also note that ngspice-39 saves only the vectors that its ``.meas`` lines name
plainly (``v(out)``, ``i(v1)``): a deck whose measurements all use ``vdb(out)`` and
the like stops with "no data saved" unless it has ``.save all`` (or a plain
``v(out)`` somewhere).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

from ..errors import AnalyzerError
from .measure_syntax import Crossing, Expr, Kind, Measurement, Num
from .probes import Probe, ProbeError, Source, probe_signal, quantity_values

__all__ = ["MeasResult", "MeasureError", "MeasureReport", "evaluate_measurement", "format_report",
           "run_measures"]


class MeasureError(AnalyzerError):
    """A measurement that has no value on this sweep (out of the sweep, no crossing, ...).
    ``name``: the measurement's (set by :func:`run_measures`)."""

    name: str | None = None


@dataclass(frozen=True)
class MeasResult:
    """A measured ``value`` and ngspice's extra fields (``("at", f)``, ``("from", …)`` …)."""

    name: str
    kind: Kind
    value: float
    extras: tuple[tuple[str, float], ...] = ()

    def line(self, precision: int = 5) -> str:
        """The line ngspice-39 prints for it in batch mode (without the newline);
        ``precision``: NGSPICE_MEAS_PRECISION (default 5), used by WHEN, RMS, INTEG and PARAM."""
        p, name = precision, f"{self.name:<20}"
        ex = dict(self.extras)
        if self.kind == "when":
            return f"{name}=   {self.value:.{p}e}"
        if self.kind in ("rms", "integ"):
            return f"{name}=   {self.value:.{p}e} from=  {ex['from']:.{p}e} to=  {ex['to']:.{p}e}"
        if self.kind == "param":
            return f"{name}=  {self.value:.{p}e}"
        if self.kind == "max_at" or self.kind == "min_at":
            return f"{name}=  {self.value:e} with=  {ex['with']:e}"
        return f"{name}=  {self.value:e}" + "".join(f" {k}=  {v:e}" for k, v in self.extras)

    def as_dict(self) -> dict[str, float]:
        """JSON form: ``{"value": v, **extras}``."""
        return {"value": self.value, **dict(self.extras)}


@dataclass
class MeasureReport:
    """Results in deck order and the measurements that failed (with their errors)."""

    results: list[MeasResult] = field(default_factory=list)
    failures: list[MeasureError] = field(default_factory=list)



# ---------------------------------------------------------------------------
# evaluation

Evaluator = Callable[[str, Mapping[str, float]], float]


class _Run:
    """One evaluation: the sweep, the probe values (cached), the parameters."""

    def __init__(self, frequency_hz: np.ndarray, source: Source, degrees: bool,
                 evaluate: Evaluator | None, params: Mapping[str, float]):
        f = np.asarray(frequency_hz, dtype=float)
        if f.ndim != 1 or f.size < 1:
            raise ValueError(f"frequency_hz must have shape (F,), F >= 1, got {f.shape}")
        if f.size > 1 and not np.all(np.diff(f) > 0):
            raise ValueError("frequency_hz must be strictly increasing")
        self.f = f
        self.source = source
        self.degrees = degrees
        self.evaluate = evaluate
        self.params = params
        self._cache: dict[str, np.ndarray] = {}

    def values(self, m: Measurement, probe: Probe) -> np.ndarray:
        """The real values ngspice's ``.meas`` takes of ``probe``, ``(F,)``."""
        key = probe.key
        if key not in self._cache:
            quantity = "real" if probe.quantity == "complex" else probe.quantity
            try:
                z = probe_signal(probe, self.source)
                y = quantity_values(quantity, z, self.degrees, probe.text)
            except ProbeError as exc:
                raise MeasureError(f"{m.name}: {exc.message}", m.location) from None
            if y.shape != self.f.shape:
                raise ValueError(f"{probe.text}: {y.shape} values for {self.f.shape} frequencies")
            self._cache[key] = y
        return self._cache[key]

    def num(self, m: Measurement, v: Num | None, what: str) -> float | None:
        if v is None or isinstance(v, float):
            return v
        if self.evaluate is None:
            raise MeasureError(f"{m.name}: {what}={{{v.text}}} needs an expression evaluator", m.location)
        try:
            return float(self.evaluate(v.text, self.params))
        except AnalyzerError as exc:
            raise MeasureError(f"{m.name}: {what}={{{v.text}}}: {exc.message}", m.location) from None

    def span(self) -> str:
        return f"{self.f[0]:.17g} .. {self.f[-1]:.17g} Hz"


def _at(f: np.ndarray, y: np.ndarray, at: float) -> float | None:
    """ngspice's measure_at: linear interpolation in the first interval [f[i-1], f[i]]
    holding ``at`` (None when there is none: outside the sweep, or one point)."""
    for i in range(1, f.size):
        if f[i - 1] <= at <= f[i]:
            return float(y[i - 1] + (at - f[i - 1]) * (y[i] - y[i - 1]) / (f[i] - f[i - 1]))
    return None


def _window(f: np.ndarray, start: float | None, stop: float | None) -> np.ndarray:
    """Indices of the window: f >= FROM, up to (excluding) the first f > TO."""
    idx = np.arange(f.size)
    keep = f >= (start if start is not None else 0.0)
    idx = idx[keep & (f >= 0)]
    if stop is not None:
        beyond = np.nonzero(f > stop)[0]
        if beyond.size:
            idx = idx[idx < beyond[0]]
    return idx


def _crossing(f: np.ndarray, y: np.ndarray, val: float, cond: Crossing,
              start: float | None, stop: float | None) -> float | None:
    """The frequency where ``y`` crosses ``val`` as ``cond`` asks (None: no such crossing).

    ngspice's com_measure_when, but with the above/below state taken from the
    window's first point, so that a crossing in its first interval counts.
    """
    idx = _window(f, start, stop)
    if idx.size < 2:
        return None
    want, count = cond.event, cond.count
    above = y[idx[0]] >= val
    rises = falls = 0
    last: float | None = None
    for a, b in zip(idx[:-1], idx[1:]):
        v = y[b]
        if not above and v >= val:
            above, kind = True, "rise"
            rises += 1
        elif above and v <= val:
            above, kind = False, "fall"
            falls += 1
        else:
            continue
        # ngspice's interpolation, operation for operation
        x = float(f[a] + (val - y[a]) * (f[b] - f[a]) / (v - y[a]))
        if want is None:
            return x
        if want != "cross" and kind != want:
            continue
        n = rises + falls if want == "cross" else (rises if want == "rise" else falls)
        if count == "last":
            last = x
        elif n == count:
            return x
    return last


def _minmax(y: np.ndarray, f: np.ndarray, idx: np.ndarray, largest: bool) -> tuple[float, float]:
    """(extreme, its frequency) over ``idx``; the last of equal extremes, as ngspice."""
    sub = y[idx]
    k = sub.size - 1 - int(np.argmax(sub[::-1]) if largest else np.argmin(sub[::-1]))
    return float(sub[k]), float(f[idx[k]])


def _ulps_key(x: float) -> int:
    i = struct.unpack("<q", struct.pack("<d", x))[0]
    return -(2**63) - i if i < 0 else i


def _almost_equal_ulps(a: float, b: float, max_ulps: int = 100) -> bool:
    """ngspice's AlmostEqualUlps (two's-complement ordering of the bit patterns)."""
    return a == b or abs(_ulps_key(a) - _ulps_key(b)) <= max_ulps


def _interpolate(f: np.ndarray, y: np.ndarray, i: int, j: int, x: float) -> float:
    """ngspice's measure_interpolate (slope and intercept), for RMS/INTEG ends."""
    slope = (y[j] - y[i]) / (f[j] - f[i])
    yint = y[i] - slope * f[i]
    return float(slope * x + yint)


def _rms_integ(f: np.ndarray, y: np.ndarray, start: float | None, stop: float | None,
               rms: bool) -> tuple[float, float, float] | None:
    """ngspice's measure_rms_integral: (value, from, to), None for fewer than 2 points."""
    lo = start if start is not None else 0.0
    xs: list[float] = []
    ys: list[float] = []
    first_x: float | None = None
    to_val: float | None = None
    for i in range(f.size):
        value, x = float(y[i]), float(f[i])
        if x < lo:
            continue
        if stop is not None and x > stop:
            if first_x is None:  # nothing of the sweep inside the window
                return None
            if not _almost_equal_ulps(x, stop):
                value, x = _interpolate(f, y, i - 1, i, stop), stop
            xs.append(x)
            ys.append(value * value if rms else value)
            to_val = x
            break
        if first_x is None:
            if lo != 0.0 and i > 0 and not _almost_equal_ulps(x, lo):
                value, x = _interpolate(f, y, i - 1, i, lo), lo
            first_x = x
        xs.append(x)
        ys.append(value * value if rms else value)
    if first_x is None or len(xs) < 2:
        return None
    if to_val is None:
        to_val = float(f[-1])
    m = len(xs)
    width = [xs[k + 1] - xs[k] for k in range(m - 1)] + [0.0, 0.0]
    ys_padded = ys + [0.0, 0.0, 0.0]  # only ever multiplied by a zero width
    s38 = s13 = trap = 0.0
    i = 0
    while i < m - 1:
        if _almost_equal_ulps(width[i], width[i + 1]) and _almost_equal_ulps(width[i], width[i + 2]):
            s38 += 3 * width[i] * (ys_padded[i] + 3 * (ys_padded[i + 1] + ys_padded[i + 2])
                                   + ys_padded[i + 3]) / 8.0
            i += 3
        elif _almost_equal_ulps(width[i], width[i + 1]):
            s13 += width[i] * (ys_padded[i] + 4 * ys_padded[i + 1] + ys_padded[i + 2]) / 3.0
            i += 2
        else:
            trap += width[i] * (ys_padded[i] + ys_padded[i + 1]) / 2
            i += 1
    total = s38 + s13 + trap
    if rms:
        span = to_val - first_x
        if span <= 0:
            return None
        return math.sqrt(total / span), first_x, to_val
    return total, first_x, to_val


def _crossing_or_at(run: _Run, m: Measurement, cond: Crossing, what: str) -> float:
    if cond.probe is None:
        at = run.num(m, cond.at, f"{what} AT")
        assert at is not None
        return at
    y = run.values(m, cond.probe)
    val = run.num(m, cond.value, f"{what} value")
    start, stop = run.num(m, cond.start, f"{what} FROM"), run.num(m, cond.stop, f"{what} TO")
    _check_window(m, start, stop)
    assert val is not None
    x = _crossing(run.f, y, val, cond, start, stop)
    if x is None:
        which = "crossing" if cond.event is None else \
            f"{cond.event.upper()}={cond.count if cond.count != 'last' else 'LAST'}"
        window = _describe_window(run, start, stop)
        raise MeasureError(f"{m.name}: {what} {cond.probe.text}={val:g}: no {which} in {window}",
                           m.location)
    return x


def _check_window(m: Measurement, start: float | None, stop: float | None) -> None:
    if stop is not None and stop <= 0:
        raise MeasureError(f"{m.name}: TO={stop:g} must be > 0 Hz", m.location)
    if start is not None and stop is not None and start > stop:
        raise MeasureError(f"{m.name}: FROM={start:g} is above TO={stop:g}", m.location)


def _describe_window(run: _Run, start: float | None, stop: float | None) -> str:
    parts = [f"the sweep {run.span()}"]
    if start is not None:
        parts.append(f"FROM={start:g}")
    if stop is not None:
        parts.append(f"TO={stop:g}")
    return ", ".join(parts)


def evaluate_measurement(m: Measurement, frequency_hz: np.ndarray, source: Source, *,
                         degrees: bool = False, evaluate: Evaluator | None = None,
                         params: Mapping[str, float] | None = None,
                         _run: _Run | None = None) -> MeasResult:
    """Evaluate one measurement on a sweep.

    ``frequency_hz``: ``(F,)`` Hz, strictly increasing. ``source``: the sweep's
    phasors (``voltage(node)``, ``current(element)``, e.g. the sweep result or
    :class:`analyzer.analysis.probes.Signals`). ``degrees``: ``vp`` in degrees. ``evaluate``:
    ``(expression, params) -> float`` for values written as expressions and for
    PARAM= (e.g. :func:`analyzer.circuit.expr.evaluate`); ``params``: the parameters (and,
    for PARAM=, the earlier results), lower-case names. Raises
    :class:`MeasureError` when the measurement has no value on this sweep.
    """
    run = _run or _Run(frequency_hz, source, degrees, evaluate, params or {})
    f = run.f
    k = m.kind
    if k == "param":
        assert m.expr is not None
        value = run.num(m, Expr(m.expr), "PARAM")
        assert value is not None
        return MeasResult(m.name, k, value)
    if k == "trig_targ":
        assert m.trig is not None and m.targ is not None
        trig, targ = m.trig, m.targ
        # ngspice: a FROM given on one of TRIG/TARG only applies to both
        t_from = run.num(m, trig.start, "TRIG FROM") or 0.0
        g_from = run.num(m, targ.start, "TARG FROM") or 0.0
        if t_from != 0.0 and g_from == 0.0:
            targ = _replace_start(targ, t_from)
        elif g_from != 0.0 and t_from == 0.0 and trig.probe is not None:
            trig = _replace_start(trig, g_from)
        x_trig = _crossing_or_at(run, m, trig, "TRIG")
        x_targ = _crossing_or_at(run, m, targ, "TARG")
        return MeasResult(m.name, k, x_targ - x_trig, (("targ", x_targ), ("trig", x_trig)))
    if k == "when":
        assert m.when is not None
        return MeasResult(m.name, k, _crossing_or_at(run, m, m.when, "WHEN"))
    assert m.probe is not None
    y = run.values(m, m.probe)
    if k in ("find_at", "find_when"):
        if k == "find_at":
            at = run.num(m, m.at, "AT")
        else:
            assert m.when is not None
            at = _crossing_or_at(run, m, m.when, "WHEN")
        assert at is not None
        value = _at(f, y, at)
        if value is None:
            raise MeasureError(f"{m.name}: FIND {m.probe.text} AT={at:.17g}: outside the sweep {run.span()}"
                               + (" (a single point)" if f.size == 1 else ""), m.location)
        return MeasResult(m.name, k, value)
    start, stop = run.num(m, m.start, "FROM"), run.num(m, m.stop, "TO")
    _check_window(m, start, stop)
    if k in ("rms", "integ"):
        got = _rms_integ(f, y, start, stop, k == "rms")
        if got is None:
            raise MeasureError(f"{m.name}: {k.upper()} {m.probe.text}: fewer than two points in "
                               f"{_describe_window(run, start, stop)}", m.location)
        value, lo, hi = got
        return MeasResult(m.name, k, value, (("from", lo), ("to", hi)))
    idx = _window(f, start, stop)
    need = 2 if k == "avg" else 1
    if idx.size < need:
        raise MeasureError(f"{m.name}: {k.upper()} {m.probe.text}: "
                           f"{'no point' if need == 1 else 'fewer than two points'} in "
                           f"{_describe_window(run, start, stop)}", m.location)
    if k in ("max", "min", "max_at", "min_at"):
        value, at = _minmax(y, f, idx, k.startswith("max"))
        if k in ("max", "min"):
            return MeasResult(m.name, k, value, (("at", at),))
        return MeasResult(m.name, k, at, (("with", value),))
    if k == "pp":
        hi_v, _ = _minmax(y, f, idx, True)
        lo_v, _ = _minmax(y, f, idx, False)
        return MeasResult(m.name, k, hi_v - lo_v, (("from", start or 0.0), ("to", stop or 0.0)))
    if k == "avg":
        ys, xs = y[idx], f[idx]
        # sequential sums in ngspice's order (np.add.accumulate does not reorder)
        area = np.add.accumulate(0.5 * (ys[1:] + ys[:-1]) * (xs[1:] - xs[:-1]))[-1]
        span = np.add.accumulate(xs[1:] - xs[:-1])[-1]
        # ngspice prints FROM (0 if absent) and the frequency where its scan stopped
        stopped = idx[-1] + 1 if stop is not None and idx[-1] + 1 < f.size else f.size - 1
        return MeasResult(m.name, k, float(area / span), (("from", start or 0.0), ("to", float(f[stopped]))))
    raise AssertionError(k)


def _replace_start(c: Crossing, start: float) -> Crossing:
    return Crossing(c.probe, c.value, c.event, c.count, start, c.stop, c.at)


def run_measures(measures: Sequence[Measurement], frequency_hz: np.ndarray, source: Source, *,
                 degrees: bool = False, evaluate: Evaluator | None = None,
                 params: Mapping[str, float] | None = None) -> MeasureReport:
    """Evaluate a deck's measurements as ngspice does: every non-PARAM one in deck order,
    then the PARAM ones in deck order, each seeing ``params`` and the results so far
    (by lower-case name). ``results`` come back in deck order; a failed measurement is
    in ``failures`` instead (and a PARAM using it fails in turn)."""
    env = {k.lower(): float(v) for k, v in (params or {}).items()}
    run = _Run(frequency_hz, source, degrees, evaluate, env)
    done: dict[int, MeasResult] = {}
    failures: list[tuple[int, MeasureError]] = []
    order = [k for k, m in enumerate(measures) if m.kind != "param"] + \
            [k for k, m in enumerate(measures) if m.kind == "param"]
    for k in order:
        m = measures[k]
        try:
            res = evaluate_measurement(m, run.f, source, _run=run)
        except MeasureError as exc:
            exc.name = m.name
            failures.append((k, exc))
            continue
        done[k] = res
        env[m.name] = res.value
    return MeasureReport([done[k] for k in sorted(done)], [e for _, e in sorted(failures, key=lambda t: t[0])])


def format_report(report: MeasureReport, precision: int = 5) -> str:
    """ngspice-39's batch-mode block for the results (failures are not in it; ngspice
    reports them on stderr)."""
    lines = ["", "  Measurements for AC Analysis", ""]
    lines += [r.line(precision) for r in report.results]
    return "\n".join(lines) + "\n\n"
