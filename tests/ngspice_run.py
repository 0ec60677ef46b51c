"""Run ngspice-39 in batch mode for the tests (an independent simulator and reader).

A test that runs ngspice is skipped when ngspice is not installed, except under
``CI=true``, where a missing ngspice fails (as ``tests/test_ngspice.py`` does).
"""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

EXE = shutil.which(os.environ.get("NGSPICE", "ngspice"))


def require_ngspice() -> None:
    if EXE is None:
        if os.environ.get("CI") == "true":
            pytest.fail("ngspice is required in CI (apt-get install ngspice)", pytrace=False)
        pytest.skip("ngspice not installed", allow_module_level=True)


def run(deck: str, workdir: Path, *args: str, env: dict[str, str] | None = None,
        name: str = "deck.cir") -> str:
    """Write ``deck`` to ``workdir/name``, run ``ngspice -b [args] name`` there; stdout+stderr.
    Skips the calling test when ngspice is missing (fails under CI=true)."""
    require_ngspice()
    assert EXE is not None
    path = workdir / name
    path.write_text(deck)
    full_env = dict(os.environ)
    full_env.pop("NGSPICE_MEAS_PRECISION", None)
    full_env.update(env or {})
    proc = subprocess.run([EXE, "-b", *args, name], cwd=workdir, capture_output=True,
                          text=True, timeout=120, env=full_env)
    out = proc.stdout + proc.stderr
    if proc.returncode != 0:
        raise AssertionError(f"ngspice failed (exit {proc.returncode}):\n{out[-2000:]}")
    return out


def read_binary_raw(data: bytes) -> tuple[list[str], np.ndarray]:
    """(variable names as written, ``(F, N)`` complex data) of a one-plot binary AC raw file,
    read with numpy alone (a reader independent of the code under test)."""
    at = data.index(b"Binary:\n") + len(b"Binary:\n")
    header = data[:at].decode("latin-1").splitlines()
    nvars = int(next(l for l in header if l.startswith("No. Variables:")).split(":")[1])
    npoints = int(next(l for l in header if l.startswith("No. Points:")).split(":")[1])
    start = header.index("Variables:") + 1
    names = [header[start + k].split("\t")[2] for k in range(nvars)]
    body = np.frombuffer(data, dtype="<f8", count=npoints * nvars * 2, offset=at)
    values = body.reshape(npoints, nvars, 2)
    out = np.empty((npoints, nvars), dtype=complex)
    out.real = values[..., 0]
    out.imag = values[..., 1]
    # ngspice-39 leaves the frequency's imaginary part uninitialised (CKTacDump): garbage,
    # now and then an inf or NaN bit pattern, which `re + 1j * im` would spread into the real
    # part (the package's reader, analyzer.analysis.ngspice, reads the real part only too)
    out[:, 0] = values[:, 0, 0]
    return names, out


def wrdata_columns(path: Path) -> np.ndarray:
    """The numbers of an ngspice ``wrdata`` file, ``(rows, columns)``."""
    return np.loadtxt(path, ndmin=2)


def against_ngspice(workdir: Path, deck: str, nodes: list[str], rtol: float = 1e-12) -> dict[str, np.ndarray]:
    """Run ``deck`` (written to ``workdir/deck.cir``, beside any files it reads) in ngspice
    (``-r``) and through the package's parser and sweep at ngspice's frequencies; assert
    the voltages of ``nodes`` agree; return ours, ``(F,)`` complex each."""
    from analyzer.analysis.sweep import sweep
    from analyzer.circuit.netlist import parse_file

    run(deck, workdir, "-r", "ng.raw")
    names, data = read_binary_raw((workdir / "ng.raw").read_bytes())
    result = sweep(parse_file(workdir / "deck.cir"), data[:, 0].real)
    out = {}
    for n in nodes:
        theirs = data[:, names.index(f"v({n})")]
        np.testing.assert_allclose(result.voltage(n), theirs, rtol=rtol, atol=rtol * np.abs(theirs).max(),
                                   err_msg=n)
        out[n] = result.voltage(n)
    return out
