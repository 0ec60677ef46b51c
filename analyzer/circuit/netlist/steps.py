"""``.step`` parameter sweeps, as LTspice defines them (ngspice has no ``.step``).

Grammar (keywords case-insensitive; numbers take SPICE suffixes; blanks or commas
separate)::

    .step param NAME start stop incr            lin (the default)
    .step lin param NAME start stop incr
    .step dec param NAME start stop n           n points per decade
    .step oct param NAME start stop n           n points per octave
    .step param NAME list v1 [v2 ...]

and on the command line the same without ``.step`` (``param`` optional):
``--step "R 1k 10k 1k"``, ``--step "dec param C 1n 1u 5"``, ``--step "R list 1k 2k"``.

Rules (LTspice's help, ".STEP -- Parameter Sweeps", and its logs):

* lin: ``start, start+incr, …`` up to ``stop`` *inclusive*; ``stop`` counts as reached
  when it is within 1e-9 (relative, in steps) of a step, so that ``100 100.001 .1m``
  has the 11 values LTspice gives, and the last value is then ``stop`` exactly. The
  steps are summed in decimal on the numbers as written, so they land on the
  decimal values people expect (``-1 1 0.1`` gives -0.4 and 0, not
  -0.3999999999999999 and 2.2e-16). A negative ``incr`` steps down from a larger
  ``start``.
* dec/oct: ``start·10^(k/n)`` (``2^(k/n)``), k = 0, 1, …, up to ``stop`` inclusive
  (same tolerance); positive start ≤ stop, n a positive integer. Whole decades
  (octaves) are multiplied in decimal on ``start`` as written (``1u 100u``: 1e-05, not
  9.999999999999999e-06).
* Several ``.step`` lines nest (at most three, LTspice's limit) as a Cartesian
  product; the *first* ``.step`` varies fastest (LTspice's log: ``.step vin=1
  r1=1000``, ``.step vin=10 r1=1000``, ``.step vin=1 r1=10000`` …), and its values are
  sorted ascending ("the first .step dimension is sorted to be in increasing
  order so as not to confuse the waveform viewer"); the others run as written.

Refused: stepping anything but a parameter (``.step temp``, a source ``V1``, a model
parameter, ``file=``), ``incr`` = 0 or pointing away from ``stop``, the same
parameter stepped twice, more than three ``.step`` lines, expressions as values,
and more than ``max_runs`` runs in all.
"""
from __future__ import annotations

import math
import re
from decimal import Decimal
from dataclasses import dataclass
from typing import Literal, Sequence

from ...errors import Location, NetlistError
from ..expr import RESERVED_NAMES
from .lexer import parse_value

__all__ = ["Step", "MAX_NESTING", "MAX_RUNS", "parse_step", "step_values", "step_runs"]

#: LTspice nests .step at most three deep
MAX_NESTING = 3
#: default bound on the number of runs of a whole product (each is one AC sweep)
MAX_RUNS = 100_000
_TOL = 1e-9
_IDENT_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")

Spacing = Literal["lin", "dec", "oct", "list"]


@dataclass(frozen=True)
class Step:
    """One ``.step``: parameter ``name`` (lower-case) takes ``values`` (in the order
    written; :func:`step_runs` sorts the first dimension). ``text``: the line."""

    name: str
    spacing: Spacing
    values: tuple[float, ...]
    text: str
    location: Location | None = None


def step_values(spacing: str, start: float, stop: float, incr: float,
                location: Location | None = None, max_values: int = MAX_RUNS) -> tuple[float, ...]:
    """The values of a ``lin`` (``incr`` = step), ``dec`` or ``oct`` (``incr`` = points
    per decade / octave) sweep from ``start`` to ``stop`` inclusive; see the module
    docstring. Raises :class:`NetlistError` for a sweep that does not reach ``stop``
    or has more than ``max_values`` values."""
    for v, what in ((start, "start"), (stop, "stop"), (incr, "increment")):
        if not math.isfinite(v):
            raise NetlistError(f".step: {what} must be finite, got {v!r}", location)
    if spacing == "lin":
        if start == stop:
            return (float(start),)
        if incr == 0:
            raise NetlistError(".step: the increment must not be 0", location)
        # in decimal, on the shortest spellings of the numbers, so that the steps land on
        # the decimal values written (100 100.001 .1m: 11 values, 100.0002 not 100.00019999999999)
        d0, d1, di = Decimal(repr(start)), Decimal(repr(stop)), Decimal(repr(incr))
        q = (d1 - d0) / di
        if q < 0:
            raise NetlistError(f".step: increment {incr:g} goes away from stop ({start:g} to {stop:g})",
                               location)
        n = _count(float(q))
        if n + 1 > max_values:
            raise NetlistError(f".step: {n + 1} values, more than {max_values}", location)
        values = [float(d0 + k * di) for k in range(n + 1)]
        if abs(float(q) - n) <= _TOL * max(1.0, float(q)):
            values[-1] = float(stop)  # stop counts as reached: end on it exactly
        return tuple(values)
    if spacing in ("dec", "oct"):
        if not (start > 0 and stop > 0):
            raise NetlistError(f".step {spacing}: start and stop must be > 0, got {start:g} and {stop:g}",
                               location)
        if stop < start:
            raise NetlistError(f".step {spacing}: stop ({stop:g}) is below start ({start:g})", location)
        if incr != int(incr) or incr < 1:
            raise NetlistError(f".step {spacing}: points per {'decade' if spacing == 'dec' else 'octave'} "
                               f"must be a positive integer, got {incr:g}", location)
        base = 10.0 if spacing == "dec" else 2.0
        q = math.log(stop / start, base) * incr  # steps from start to stop
        n = _count(q)
        if n + 1 > max_values:
            raise NetlistError(f".step {spacing}: {n + 1} values, more than {max_values}", location)
        # whole decades (octaves) in decimal, so that 1u 100u lands on 1e-05, not 9.999999999999999e-06
        per, d0 = int(incr), Decimal(repr(start))
        values = [float(d0 * Decimal(int(base)) ** (k // per)) * (base ** ((k % per) / per) if k % per else 1.0)
                  for k in range(n + 1)]
        if n > 0 and abs(q - n) <= _TOL * max(1.0, q):
            values[-1] = stop
        return tuple(float(v) for v in values)
    raise ValueError(f"unknown spacing {spacing!r}")


def _count(q: float) -> int:
    """Whole steps in ``q`` (>= 0), counting one that falls within the tolerance."""
    r = round(q)
    return int(r) if abs(q - r) <= _TOL * max(1.0, q) else int(math.floor(q))


def _words(text: str) -> list[str]:
    return [w for w in re.split(r"[\s,]+", text.strip()) if w]


def parse_step(text: str, location: Location | None = None, *, command_line: bool = False) -> Step:
    """Parse one ``.step`` line (or, with ``command_line``, a ``--step`` argument:
    the same without ``.step``, ``param`` optional). Raises :class:`NetlistError`."""
    loc = location
    words = _words(text)
    head = "--step" if command_line else ".step"
    if words and words[0].lower() == ".step":
        words = words[1:]
    elif not command_line:
        raise NetlistError("not a .step line", loc)
    if any(w.startswith(("{", "'")) for w in words):
        raise NetlistError(f"{head}: expressions are not supported as .step values (write numbers)", loc)
    spacing = "lin"
    if words and words[0].lower() in ("lin", "dec", "oct"):
        spacing = words[0].lower()
        words = words[1:]
    if words and words[0].lower() == "param":
        words = words[1:]
    elif not command_line:
        what = f".step {words[0]}" if words else ".step"
        if words and words[0].lower() == "temp":
            raise NetlistError(f"{what}: temperature is not modelled; only .step param is supported", loc)
        raise NetlistError(f"{what}: only '.step [lin|dec|oct] param NAME ...' is supported "
                           "(not sources, model parameters or temperature)", loc)
    if not words:
        raise NetlistError(f"{head}: expected a parameter name", loc)
    raw_name = words[0]
    if "=" in raw_name.lower() or raw_name.lower().startswith("file"):
        raise NetlistError(f"{head}: file= is not supported (use list)", loc)
    if not _IDENT_RE.match(raw_name):
        raise NetlistError(f"{head}: invalid parameter name {raw_name!r}", loc)
    name = raw_name.lower()
    if name in RESERVED_NAMES:
        raise NetlistError(f"{head}: {raw_name!r} is a built-in constant and cannot be stepped", loc)
    if name == "temp":
        raise NetlistError(f"{head} temp: temperature is not modelled", loc)
    rest = words[1:]

    def number(w: str) -> float:
        try:
            return parse_value(w)
        except NetlistError:
            raise NetlistError(f"{head} {raw_name}: expected a number, got {w!r}", loc) from None

    if rest and rest[0].lower() == "list":
        if spacing != "lin":
            raise NetlistError(f"{head} {spacing}: 'list' takes no dec/oct/lin", loc)
        if len(rest) < 2:
            raise NetlistError(f"{head} {raw_name} list: expected at least one value", loc)
        values = tuple(number(w) for w in rest[1:])
        return Step(name, "list", values, text.strip(), loc)
    if len(rest) != 3:
        usage = "start stop n" if spacing in ("dec", "oct") else "start stop increment"
        raise NetlistError(f"{head} {raw_name}: expected '{usage}' or 'list v1 v2 ...', got {' '.join(rest)!r}",
                           loc)
    start, stop, incr = (number(w) for w in rest)
    return Step(name, spacing, step_values(spacing, start, stop, incr, loc), text.strip(), loc)  # type: ignore[arg-type]


def step_runs(steps: Sequence[Step], max_runs: int = MAX_RUNS) -> list[dict[str, float]]:
    """The runs of nested ``steps``: one ``{name: value}`` per run (keys in the order of
    ``steps``), the first step varying fastest and its values sorted ascending, as
    LTspice does. No steps: one run with no parameters."""
    if len(steps) > MAX_NESTING:
        raise NetlistError(f".step: more than {MAX_NESTING} nested .step lines (LTspice's limit)",
                           steps[MAX_NESTING].location)
    seen: dict[str, Step] = {}
    for s in steps:
        if s.name in seen:
            first = seen[s.name].location
            raise NetlistError(f".step: parameter {s.name!r} is stepped twice"
                               + (f" (first at {first})" if first else ""), s.location)
        seen[s.name] = s
    total = math.prod(len(s.values) for s in steps)
    if total > max_runs:
        raise NetlistError(f".step: {total} runs in all, more than {max_runs}",
                           steps[-1].location if steps else None)
    dims = [sorted(s.values) if k == 0 else list(s.values) for k, s in enumerate(steps)]
    runs: list[dict[str, float]] = [{}]
    for s, values in zip(steps, dims):  # the first dimension innermost
        runs = [{**r, s.name: v} for v in values for r in runs]
    order = [s.name for s in steps]
    return [{n: r[n] for n in order} for r in runs]
