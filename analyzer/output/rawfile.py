"""AC results as an ngspice raw file (binary or ASCII), one or several plots.

The layout is the one ngspice-39 writes with ``ngspice -b -r out.raw deck.cir``
(``src/frontend/outitf.c``; ASCII with ``.options filetype=ascii``), checked byte for
byte against ngspice-39 (``tests/test_rawfile.py``)::

    Title: <title>
    Date: Wed Dec 16 12:16:21  2026            asctime() with two blanks before the year
    Plotname: AC Analysis
    Flags: complex
    No. Variables: 6
    No. Points: 11                             the count, left-justified in 8 columns
    Variables:
    \\t0\\tfrequency\\tfrequency\\tgrid=3          "\\tgrid=3" only for a logarithmic sweep
    \\t1\\tv(in)\\tvoltage
    \\t4\\ti(l1)\\tcurrent
    Binary:                                    then, per point, (re, im) little-endian
                                               float64 pairs of every variable
    Values:                                    (ASCII instead) per point k:
    0\\t\\t1.000000000000000e+03,0.000000000000000e+00
    \\t1.000000000000000e+00,0.000000000000000e+00

Several plots are written one after another into one file, as ngspice does for
several analyses; its ``load`` names them ``ac1``, ``ac2``, … and spicelib's
``RawRead`` reads them as its ``plots``.

One deliberate difference: ngspice-39 writes uninitialised memory as the imaginary
part of the frequency (a union field its AC analysis never sets); we write 0, as
ngspice's own ``write`` command does.

Names are written lower-case, as ngspice writes them (its parser lower-cases the
deck, and its ``print v(OUT)`` looks the vector up lower-cased).
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from datetime import datetime
from typing import Sequence

import numpy as np

from ..errors import AnalyzerError

__all__ = ["RawVector", "RawPlot", "raw_bytes", "raw_date", "RawFileError"]

_DAYS = ("Mon", "Tue", "Wed", "Thu", "Fri", "Sat", "Sun")
_MONTHS = ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec")
#: a name readers can split back out of "v(NAME)" and the tab-separated header
_NAME_RE = re.compile(r"[^\s()]+\Z")
_KINDS = {"voltage": "v", "current": "i"}


class RawFileError(AnalyzerError):
    """A plot the raw format cannot carry (a name with blanks or parentheses, two names
    equal once lower-cased)."""


@dataclass(frozen=True)
class RawVector:
    """One vector of a plot: ``name`` a node (``kind="voltage"``, written ``v(name)``) or
    an element with a branch current (``kind="current"``, written ``i(name)``);
    ``values`` ``(F,)`` complex volts or amperes."""

    name: str
    kind: str
    values: np.ndarray


@dataclass(frozen=True)
class RawPlot:
    """One AC analysis: ``frequency_hz`` ``(F,)`` Hz (F >= 1, finite, real), then
    ``vectors`` in the order written. ``log_scale`` marks the frequency axis
    logarithmic (``grid=3``, as ngspice does for ``dec``/``oct`` sweeps). A title with
    line breaks is written as one line."""

    title: str
    frequency_hz: np.ndarray
    vectors: Sequence[RawVector]
    log_scale: bool = False
    plotname: str = "AC Analysis"


def raw_date(when: datetime) -> str:
    """``when`` as ngspice's ``datestring()``: asctime() with the year moved one blank right
    (asctime() is locale-independent, hence the fixed English names)."""
    return (f"{_DAYS[when.weekday()]} {_MONTHS[when.month - 1]} {when.day:2d} "
            f"{when.hour:02d}:{when.minute:02d}:{when.second:02d}  {when.year}")


def _written_name(v: RawVector) -> str:
    if v.kind not in _KINDS:
        raise ValueError(f"{v.name}: kind must be 'voltage' or 'current', got {v.kind!r}")
    if not isinstance(v.name, str) or not _NAME_RE.match(v.name) or not v.name.isprintable():
        raise RawFileError(f"a raw file cannot carry the name {v.name!r} "
                           "(blanks, parentheses or control characters)")
    return f"{_KINDS[v.kind]}({v.name.lower()})"


def _plot_bytes(plot: RawPlot, binary: bool, when: datetime) -> bytes:
    f = np.asarray(plot.frequency_hz)
    if f.ndim != 1 or f.size < 1 or np.iscomplexobj(f) or not np.all(np.isfinite(f)):
        raise ValueError(f"frequency_hz must be (F,) finite real with F >= 1, got {f.shape} {f.dtype}")
    if not plot.vectors:
        raise ValueError("a raw plot needs at least one vector besides the frequency")
    names, columns = [], [f.astype(float).astype(complex)]
    for v in plot.vectors:
        written = _written_name(v)
        if written in names:
            raise RawFileError(f"two vectors would both be written as {written} "
                               "(raw files are lower-case, as ngspice)")
        values = np.asarray(v.values)
        if values.shape != f.shape:
            raise ValueError(f"{written}: shape {values.shape} does not match frequency_hz {f.shape}")
        names.append(written)
        columns.append(values.astype(complex))
    nvars = 1 + len(names)
    lines = [
        f"Title: {' '.join(str(plot.title).splitlines())}",
        f"Date: {raw_date(when)}",
        f"Plotname: {plot.plotname}",
        "Flags: complex",
        f"No. Variables: {nvars}",
        f"No. Points: {f.size:<8d}",  # ngspice reserves 8 columns and fills the count in later
        "Variables:",
        "\t0\tfrequency\tfrequency" + ("\tgrid=3" if plot.log_scale else ""),
    ]
    lines += [f"\t{k}\t{name}\t{'voltage' if name[0] == 'v' else 'current'}"
              for k, name in enumerate(names, start=1)]
    lines.append("Binary:" if binary else "Values:")
    head = ("\n".join(lines) + "\n").encode("utf-8")

    parts = np.empty((f.size, nvars, 2), dtype="<f8")  # (F, variables, re/im)
    data = np.stack(columns, axis=1)
    parts[..., 0], parts[..., 1] = data.real, data.imag
    if binary:
        return head + parts.tobytes()
    row = "%d\t" + "\t%.15e,%.15e\n" * nvars
    flat = parts.reshape(f.size, 2 * nvars).tolist()
    return head + "".join(row % (k, *vals) for k, vals in enumerate(flat)).encode("ascii")


def raw_bytes(plots: Sequence[RawPlot], binary: bool = True, *, date: datetime | None = None) -> bytes:
    """The raw file of ``plots`` (at least one), one after another, as bytes: float64
    data (``Binary:``) or 16-digit text (``Values:``). ``date``: the ``Date:`` line of
    every plot (default: now, local time).

    Raises :class:`RawFileError` for names the format cannot carry, ``ValueError`` for
    inconsistent arguments (shapes, kinds, no plot or no vector)."""
    if not plots:
        raise ValueError("a raw file needs at least one plot")
    when = date if date is not None else datetime.now()
    return b"".join(_plot_bytes(p, binary, when) for p in plots)
