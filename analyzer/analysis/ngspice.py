"""Run ngspice (if installed) on a deck and read its AC results.

Used to cross-check the project's solver against an independent simulator
(tests, benchmarks). Results come from ngspice's binary raw file, so they keep
full double precision.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass

import numpy as np

from ..errors import AnalyzerError


class NgspiceError(AnalyzerError):
    """ngspice is missing, failed, or wrote something unreadable."""


@dataclass
class RawAc:
    """AC results of one ngspice run: ``frequency_hz`` ``(F,)``, vectors ``name -> (F,)`` complex."""

    frequency_hz: np.ndarray
    vectors: dict[str, np.ndarray]

    def voltage(self, node: str) -> np.ndarray:
        return self.vectors[f"v({node.lower()})"]


def executable() -> str | None:
    """Path of the ngspice executable, or None."""
    return shutil.which(os.environ.get("NGSPICE", "ngspice"))


def run_ac(deck: str, timeout: float = 600.0) -> RawAc:
    """Run ``deck`` (which must contain an ``.ac`` line) in batch mode; return its AC vectors."""
    exe = executable()
    if exe is None:
        raise NgspiceError("ngspice is not installed (Debian: apt-get install ngspice)")
    with tempfile.TemporaryDirectory(prefix="analyzer-ngspice-") as tmp:
        deck_path = os.path.join(tmp, "deck.cir")
        raw_path = os.path.join(tmp, "out.raw")
        with open(deck_path, "w") as fh:
            fh.write(deck)
        proc = subprocess.run([exe, "-b", "-r", raw_path, deck_path], cwd=tmp,
                              capture_output=True, text=True, timeout=timeout)
        if proc.returncode != 0 or not os.path.exists(raw_path):
            tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-10:])
            raise NgspiceError(f"ngspice failed (exit {proc.returncode}):\n{tail}")
        with open(raw_path, "rb") as fh:
            return parse_raw(fh.read())


def parse_raw(data: bytes) -> RawAc:
    """Parse the first plot of a binary ngspice raw file with complex AC data."""
    marker = b"Binary:\n"
    at = data.find(marker)
    if at < 0:
        raise NgspiceError("raw file has no binary section")
    header = data[:at].decode("latin-1")
    if "complex" not in header.split("Flags:", 1)[-1].splitlines()[0]:
        raise NgspiceError("raw file does not hold complex (AC) data")
    nvars = int(re.search(r"No\. Variables:\s*(\d+)", header).group(1))
    npoints = int(re.search(r"No\. Points:\s*(\d+)", header).group(1))
    names = []
    in_vars = False
    for line in header.splitlines():
        if line.startswith("Variables:"):
            in_vars = True
            continue
        if in_vars and line.strip():
            names.append(line.split()[1].lower())
    names = names[:nvars]
    # Read the pairs as complex numbers, never as re + 1j·im: ngspice (39 at least) leaves
    # the imaginary part of the frequency column uninitialised (CKTacDump sets only the
    # union's rValue, outitf.c writes its cValue) - it is whatever the stack held, the
    # same in every row, and when that bit pattern is an inf or a NaN (exponent all
    # ones: about 1 run in 2,000), 1j·im is nan + inf·j and every frequency became NaN.
    need = npoints * nvars * 16
    if len(data) - (at + len(marker)) < need:
        raise NgspiceError(f"raw file is truncated: {npoints} points × {nvars} vectors need "
                           f"{need} bytes of data")
    cplx = np.frombuffer(data, dtype="<c16", count=npoints * nvars, offset=at + len(marker))
    cplx = cplx.reshape(npoints, nvars)
    freq = cplx[:, 0].real.copy()  # its imaginary part is garbage: ignored
    if not (np.all(np.isfinite(freq)) and np.all(freq >= 0) and np.all(np.diff(freq) > 0)):
        raise NgspiceError("raw file: the frequencies are not finite, non-negative and increasing")
    return RawAc(freq, {n: cplx[:, k].copy() for k, n in enumerate(names) if k})
