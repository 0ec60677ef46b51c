"""Station tables: the CSV files of a nonuniform beam, one row per station.

The columns (:data:`STATION_COLUMNS`) are named as the model file's keys (``masses``,
``bending_flexibility``, ``shear_flexibility``, ``rotary_inertia``), with the short names
of the shipped table (``mass``, ``bending_flex``, ``shear_flex``) as aliases; any other
column is an error naming it, the accepted names and the closest one. Every value is
read at the station or segment of its row (docs/theory.md §6.3).
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import ModelError
from ..inputs import InputError, InputReader, quote


@dataclass(frozen=True)
class StationTable:
    """Columns of a station-table CSV (see analyzer/data/gopher_mariner_nonuniform.csv).

    ``*_electrical`` are the analyzer settings printed in the report (µF, H), or
    ``None`` when the file has no such column.
    """

    masses: np.ndarray
    bending_flexibility: np.ndarray
    shear_flexibility: np.ndarray | None
    dx: float | None
    mass_electrical_uF: np.ndarray | None = None
    bending_flex_electrical_H: np.ndarray | None = None
    shear_flex_electrical_H: np.ndarray | None = None
    source: str | None = None
    rotary_inertia: np.ndarray | None = None


#: station-table columns: canonical name → (accepted aliases, where its values belong).
#: The mechanical columns are named as the model file's keys; the short names of the
#: shipped table (mass, bending_flex, shear_flex) are aliases.
STATION_COLUMNS: dict[str, tuple[tuple[str, ...], str]] = {
    "station": ((), "station"),
    "segment": ((), "segment"),
    "masses": (("mass",), "station"),
    "bending_flexibility": (("bending_flex",), "interior"),
    "shear_flexibility": (("shear_flex",), "segment"),
    "rotary_inertia": ((), "segment"),
    "mass_electrical_uF": ((), "station"),
    "bending_flex_electrical_H": ((), "interior"),
    "shear_flex_electrical_H": ((), "segment"),
}


def did_you_mean(name: str, accepted) -> str:
    """`` (did you mean 'x'?)`` for the accepted name closest to ``name`` (difflib), or ''."""
    import difflib

    accepted = list(accepted)
    low = {a.lower(): a for a in accepted}
    if name.lower() in low:
        return f" (did you mean {low[name.lower()]!r}?)"
    close = difflib.get_close_matches(name.lower(), list(low), n=1, cutoff=0.6)
    return f" (did you mean {low[close[0]]!r}?)" if close else ""


def _station_header(header: list[str], source: str, lineno: int) -> dict[str, int]:
    """Canonical column name → position; unknown, empty and repeated columns are errors."""
    alias = {a: c for c, (aliases, _) in STATION_COLUMNS.items() for a in (c, *aliases)}
    cols: dict[str, int] = {}
    seen: dict[str, str] = {}
    for i, h in enumerate(header):
        if h == "":
            raise ModelError(f"table: {source}:{lineno}: column {i + 1} has no name")
        if h not in alias:
            names = ", ".join(f"{c}" + (f" (or {', '.join(a)})" if a else "")
                              for c, (a, _) in STATION_COLUMNS.items())
            raise ModelError(f"table: {source}:{lineno}: unknown column {quote(h)}{did_you_mean(h, alias)}; "
                             f"the columns are {names}")
        c = alias[h]
        if c in cols:
            raise ModelError(f"table: {source}:{lineno}: columns {seen[c]!r} and {h!r} both give {c}")
        cols[c], seen[c] = i, h
    return cols


def _parse_station_csv(text: str, source: str) -> StationTable:
    """Parse a station table, reading every value at the station or segment of its row.

    Columns (:data:`STATION_COLUMNS`; any other column is an error naming it): row n is
    station n (column ``station``, numbered 0..N in order). Per-station columns
    (``masses`` alias ``mass``, ``mass_electrical_uF``) need a value on every row;
    bending columns (``bending_flexibility`` alias ``bending_flex``,
    ``bending_flex_electrical_H``) one on each interior station 1..N-1 and none (blank)
    at the free ends 0 and N; segment columns (``shear_flexibility`` alias
    ``shear_flex``, ``rotary_inertia``, ``shear_flex_electrical_H``) belong to the
    segment of their row (column ``segment`` when present, numbered 0..N-1 on rows
    0..N-1, else segment k on row k) and need one on every segment or none at all. A
    value in the wrong place is an error, never silently shifted to another station.
    """
    import re

    dx = None
    lines: list[tuple[int, str]] = []
    for lineno, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if s.startswith("#"):
            m = re.search(r"dx\s*=\s*([0-9.eE+-]+)", s)
            if m and dx is None:
                try:
                    dx = float(m.group(1))
                except ValueError:
                    dx = None
            continue
        if s:
            lines.append((lineno, line))
    if not lines:
        raise ModelError(f"table: {source} has no data rows")
    parsed = list(csv.reader([ln for _, ln in lines]))
    header = [h.strip() for h in parsed[0]]
    body = [(lineno, [c.strip() for c in row]) for (lineno, _), row in zip(lines[1:], parsed[1:])]
    if not body:
        raise ModelError(f"table: {source} has no data rows")
    cols = _station_header(header, source, lines[0][0])
    written = {c: header[i] for c, i in cols.items()}  # the names as the file spells them
    for need in ("station", "masses", "bending_flexibility"):
        if need not in cols:
            raise ModelError(f"table: {source} has no column {need!r}"
                             + (f" (or {STATION_COLUMNS[need][0][0]!r})" if STATION_COLUMNS[need][0] else ""))
    for lineno, row in body:
        if len(row) != len(header):
            raise ModelError(f"table: {source}:{lineno}: {len(row)} fields, the header has {len(header)}")
    n = len(body) - 1

    def cell(name: str, r: int) -> str:
        return body[r][1][cols[name]]

    def number(name: str, r: int) -> float:
        text = cell(name, r)
        try:
            return float(text)
        except ValueError:
            raise ModelError(f"table: {source}:{body[r][0]}: column {written[name]!r}: "
                             f"not a number: {quote(text)}") from None

    try:
        stations = [number("station", r) for r in range(n + 1)]
    except ModelError:
        stations = None
    if stations is None or stations != list(range(n + 1)):
        raise ModelError(f"table: {source}: stations must be numbered 0..N in order")

    def per_station(name: str) -> np.ndarray | None:
        if name not in cols:
            return None
        for r in range(n + 1):
            if cell(name, r) == "":
                raise ModelError(f"table: {source}:{body[r][0]}: column {written[name]!r}: no value at station {r}")
        return np.array([number(name, r) for r in range(n + 1)])

    def interior(name: str) -> np.ndarray | None:
        if name not in cols:
            return None
        for r in (0, n):
            if cell(name, r) != "":
                raise ModelError(f"table: {source}:{body[r][0]}: column {written[name]!r}: station {r} is a free "
                                 f"end and takes no bending flexibility (leave it blank), got {quote(cell(name, r))}")
        for r in range(1, n):
            if cell(name, r) == "":
                raise ModelError(f"table: {source}:{body[r][0]}: column {written[name]!r}: no value at "
                                 f"interior station {r}")
        return np.array([number(name, r) for r in range(1, n)])

    def segment_rows() -> list[int]:
        """Row of segment k, k = 0..N-1."""
        if "segment" not in cols:
            return list(range(n))
        for r in range(n + 1):
            text = cell("segment", r)
            want = str(r) if r < n else ""
            if text == want:
                continue
            try:
                ok = r < n and float(text) == r
            except ValueError:
                ok = False
            if not ok:
                raise ModelError(f"table: {source}:{body[r][0]}: column 'segment': row of station {r} must "
                                 + (f"hold segment {r} (stations {r}..{r + 1})" if r < n else
                                    "leave it blank (no segment beyond the last station)")
                                 + f", got {quote(text)}")
        return list(range(n))

    seg_rows = segment_rows()

    def per_segment(name: str) -> np.ndarray | None:
        if name not in cols:
            return None
        given = [cell(name, r) != "" for r in seg_rows]
        if cell(name, n) != "":
            raise ModelError(f"table: {source}:{body[n][0]}: column {written[name]!r}: the last station {n} "
                             f"starts no segment (leave it blank), got {quote(cell(name, n))}")
        if not any(given):
            return None
        if not all(given):
            k = given.index(False)
            raise ModelError(f"table: {source}:{body[seg_rows[k]][0]}: column {written[name]!r}: "
                             f"no value for segment {k}")
        return np.array([number(name, r) for r in seg_rows])

    return StationTable(
        masses=per_station("masses"), bending_flexibility=interior("bending_flexibility"),  # type: ignore[arg-type]
        shear_flexibility=per_segment("shear_flexibility"), dx=dx,
        mass_electrical_uF=per_station("mass_electrical_uF"),
        bending_flex_electrical_H=interior("bending_flex_electrical_H"),
        shear_flex_electrical_H=per_segment("shear_flex_electrical_H"),
        source=source, rotary_inertia=per_segment("rotary_inertia"),
    )


def read_station_table(source: str | Path, *, inputs: InputReader | None = None) -> StationTable:
    """Read a station table: a path to a CSV file, or the name of a shipped data set.

    Shipped data sets live in ``analyzer/data`` (``"gopher_mariner_nonuniform"``). A
    file is read through ``inputs`` (:class:`~analyzer.inputs.InputReader`: regular UTF-8
    files of bounded size, its path policy; a new one if None).
    """
    s = str(source)
    path = Path(s)
    if path.suffix.lower() != ".csv" and "/" not in s and "\\" not in s:
        res = resources.files("analyzer").joinpath("data", f"{s}.csv")
        if not res.is_file():
            raise ModelError(f"data: no shipped data set named {quote(s)}")
        return _parse_station_csv(res.read_text(encoding="utf-8"), s)
    try:
        text = (inputs if inputs is not None else InputReader()).read(s).text
    except InputError as exc:  # "table: t.csv: cannot read: ...", "table: t.csv:3: holds a NUL byte ..."
        raise ModelError(f"table: {exc}") from None
    return _parse_station_csv(text, s)
