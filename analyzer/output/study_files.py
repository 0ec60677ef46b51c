"""Streamed study tables: CSV or Parquet written chunk by chunk into a scratch file (in the
target's folder, or the temporary folder for standard output); once the study has succeeded
its chunks are the content the command commits through the one output writer
(:mod:`analyzer.output.files`: checks, permissions, links, inputs protected). A failed or
interrupted study leaves no half-written table.

Columns are numpy arrays: integers, booleans and floats; ``nodes`` (−1: the hull at rest,
no node count) is written as an empty CSV field / a Parquet null. Floats are written in
the shortest form that reads back to the same float (``repr``), as every CSV of the package.
Parquet (``pyarrow``, an optional dependency) carries the study's metadata as JSON under the
key ``analyzer.study`` of the file's key-value metadata.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Iterator

import numpy as np

from .atomic import _temp_name
from .files import OutputError
from .formats import json_safe

#: columns whose negative integers mean "no value"
NULLABLE = ("nodes",)
METADATA_KEY = "analyzer.study"
SUFFIXES = (".csv", ".parquet")


def _scratch_beside(path: str | None) -> tuple[int, str]:
    """A private scratch file in the folder of ``path`` (the system's temporary folder
    for standard output): the same file system as the target, so its size is known to fit.
    Named as the output writer's temporary files (:func:`~analyzer.output.atomic._temp_name`),
    so one a killed study leaves is removed by the next commit in that folder."""
    folder = tempfile.gettempdir() if path is None else (os.path.dirname(os.path.abspath(path)) or ".")
    name = "study-" + (os.path.basename(path) if path is not None else "stdout.csv")
    flags = os.O_RDWR | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        scratch = os.path.join(folder, _temp_name(name))
        try:
            return os.open(scratch, flags, 0o600), scratch
        except FileExistsError:  # (8 random hex digits: all but impossible)
            continue
    raise OutputError(path or "-", f"cannot create a scratch file in {folder}")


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
    """``write(data)`` per chunk, then ``finish(metadata)``: the table's bytes, as chunks read
    from the scratch file (content for :meth:`~analyzer.output.files.FileTarget.set`);
    ``close()`` removes the scratch file (always call it). ``path`` ``None``: CSV (for
    standard output)."""

    def __init__(self, path: str | None, columns: list[str]):
        self.path = path
        self.columns = list(columns)
        self.kind = "csv" if path is None or Path(path).suffix.lower() == ".csv" else "parquet"
        if path is not None and Path(path).suffix.lower() not in SUFFIXES:
            raise OutputError(path, "a study table is .csv or .parquet")
        self._fh = None
        self._pq = None
        if self.kind == "parquet":
            self._pa, self._pqmod = import_pyarrow()
        fd, self._tmp = _scratch_beside(path)
        if self.kind == "csv":
            self._fh = os.fdopen(fd, "w", newline="")
            self._fh.write(",".join(self.columns) + "\n")
        else:
            os.close(fd)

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

    def finish(self, metadata: dict | None = None) -> Iterator[bytes]:
        """Complete the table; its content, read in 1 MiB chunks at commit."""
        if self.kind == "csv":
            self._fh.close()
            self._fh = None
        else:
            if self._pq is None:  # no rows at all: an empty table with the schema
                empty = {c: np.zeros(0, dtype=bool if c == "added" else
                                     np.int64 if c in ("config", "mode", "nodes", "certified_modes") else float)
                         for c in self.columns}
                self._pq = self._pqmod.ParquetWriter(self._tmp, self._arrow(empty).schema)
            if metadata is not None:
                self._pq.add_key_value_metadata({METADATA_KEY: json.dumps(json_safe(metadata))})
            self._pq.close()
            self._pq = None
        return self._chunks(self._tmp)

    @staticmethod
    def _chunks(path: str) -> Iterator[bytes]:
        with open(path, "rb") as fh:
            while chunk := fh.read(1 << 20):
                yield chunk

    def close(self) -> None:
        """Remove the scratch file (after the commit, or on failure)."""
        try:
            if self._pq is not None:
                self._pq.close()
            if self._fh is not None:
                self._fh.close()
        finally:
            if self._tmp is not None and os.path.exists(self._tmp):
                os.unlink(self._tmp)
            self._tmp = self._pq = self._fh = None


def import_pyarrow():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise OutputError("-o", "Parquet output needs pyarrow (pip install 'analyzer[study]'); or write .csv") from None
    return pyarrow, pyarrow.parquet


def read_metadata(path: str) -> dict:
    """The study metadata of a Parquet table written here."""
    _, pq = import_pyarrow()
    meta = pq.read_metadata(path).metadata or {}
    raw = meta.get(METADATA_KEY.encode())
    if raw is None:
        raise OutputError(path, f"no {METADATA_KEY} metadata (not written by analyzer study)")
    return json.loads(raw)
