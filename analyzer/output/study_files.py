"""Streamed study tables: CSV or Parquet written chunk by chunk into a temporary file in the
target's folder, renamed onto the target only when the study has succeeded (a failed or
interrupted study leaves no half-written table).

Columns are numpy arrays: integers, booleans and floats; ``nodes`` (−1: the hull at rest,
no node count) is written as an empty CSV field / a Parquet null. Floats are written in
the shortest form that reads back to the same float (``repr``), as every CSV of the package.
Parquet (``pyarrow``, an optional dependency) carries the study's metadata as JSON under the
key ``analyzer.study`` of the file's key-value metadata.
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path
from typing import IO

import numpy as np

from .files import OutputError
from .formats import json_safe

#: columns whose negative integers mean "no value"
NULLABLE = ("nodes",)
METADATA_KEY = "analyzer.study"
SUFFIXES = (".csv", ".parquet")


def _temp_beside(path: str) -> tuple[int, str]:
    target = Path(path)
    if target.is_dir():
        raise OutputError(f"{path}: is a directory")
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"{path}: directory {str(parent)!r} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", dir=parent)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # as an ordinary new file (mkstemp's are private)
    return fd, tmp


#: columns with a new value on (nearly) every row: formatted value by value
PER_ROW = ("frequency_cpm", "sprung_energy_fraction", "zeta")


def _csv_column(name: str, v: np.ndarray) -> list[str]:
    if v.dtype == bool:
        return np.where(v, "true", "false").tolist()
    fmt = str if np.issubdtype(v.dtype, np.integer) else repr
    if not np.issubdtype(v.dtype, np.integer):
        v = v + 0.0  # x + 0.0 is +0.0 for x = -0.0
    if name in PER_ROW:
        return list(map(fmt, v.tolist()))
    # a configuration's values repeat on each of its modes: format each distinct value once
    u, inv = np.unique(v, return_inverse=True)
    text = list(map(fmt, u.tolist()))
    if name in NULLABLE:
        text = ["" if x < 0 else t for x, t in zip(u.tolist(), text)]
    return np.array(text, dtype=object)[inv.reshape(-1)].tolist()


def csv_lines(columns: list[str], data: dict) -> str:
    """The CSV rows (no header) of ``data`` (column name → array), ``columns`` in order."""
    if not data or data[columns[0]].size == 0:
        return ""
    cols = [_csv_column(c, np.asarray(data[c])) for c in columns]
    return "\n".join(map(",".join, zip(*cols))) + "\n"


class TableWriter:
    """``write(data)`` per chunk, then ``commit(metadata)`` (rename onto the target) or
    ``abort()``. ``path`` ``None``: CSV to stdout (nothing to rename)."""

    def __init__(self, path: str | None, columns: list[str], stream: IO[str] | None = None):
        self.path = path
        self.columns = list(columns)
        self.kind = "csv" if path is None or Path(path).suffix.lower() == ".csv" else "parquet"
        if path is not None and Path(path).suffix.lower() not in SUFFIXES:
            raise OutputError(f"{path}: a study table is .csv or .parquet")
        self._tmp = None
        self._fh = None
        self._pq = None
        if self.kind == "parquet":
            self._pa, self._pqmod = import_pyarrow()
        if path is None:
            self._fh = stream or sys.stdout
        else:
            fd, self._tmp = _temp_beside(path)
            if self.kind == "csv":
                self._fh = os.fdopen(fd, "w", newline="")
            else:
                os.close(fd)
        if self.kind == "csv":
            self._fh.write(",".join(self.columns) + "\n")

    def write(self, data: dict) -> None:
        if self.kind == "csv":
            self._fh.write(csv_lines(self.columns, data))
            return
        table = self._arrow(data)
        if self._pq is None:
            self._pq = self._pqmod.ParquetWriter(self._tmp, table.schema)
        self._pq.write_table(table)

    def _arrow(self, data: dict):
        pa = self._pa
        arrays = []
        for c in self.columns:
            v = np.asarray(data[c])
            if c in NULLABLE:
                arrays.append(pa.array(v, mask=v < 0, type=pa.int64()))
            else:
                arrays.append(pa.array(v))
        return pa.table(arrays, names=self.columns)

    def commit(self, metadata: dict | None = None) -> None:
        if self.kind == "csv":
            if self._tmp is None:
                self._fh.flush()
                return
            self._fh.close()
        else:
            if self._pq is None:  # no rows at all: an empty table with the schema
                empty = {c: np.zeros(0, dtype=bool if c == "added" else
                                     np.int64 if c in ("config", "mode", "nodes", "certified_modes") else float)
                         for c in self.columns}
                self._pq = self._pqmod.ParquetWriter(self._tmp, self._arrow(empty).schema)
            if metadata is not None:
                self._pq.add_key_value_metadata({METADATA_KEY: json.dumps(json_safe(metadata))})
            self._pq.close()
        os.replace(self._tmp, self.path)
        self._tmp = None

    def abort(self) -> None:
        try:
            if self._pq is not None:
                self._pq.close()
            if self._fh is not None and self._tmp is not None:
                self._fh.close()
        finally:
            if self._tmp is not None and os.path.exists(self._tmp):
                os.unlink(self._tmp)
            self._tmp = None


def import_pyarrow():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise OutputError("Parquet output needs pyarrow (pip install 'analyzer[study]'); or write .csv") from None
    return pyarrow, pyarrow.parquet


def read_metadata(path: str) -> dict:
    """The study metadata of a Parquet table written here."""
    _, pq = import_pyarrow()
    meta = pq.read_metadata(path).metadata or {}
    raw = meta.get(METADATA_KEY.encode())
    if raw is None:
        raise OutputError(f"{path}: no {METADATA_KEY} metadata (not written by analyzer study)")
    return json.loads(raw)
