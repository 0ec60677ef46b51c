"""The binary raw-file reader (no ngspice needed). ngspice-39 leaves the imaginary part
of an AC run's frequency column uninitialised (stack contents, the same in every row):
the reader must not let it reach the frequencies. That garbage being an inf or a NaN
made test_ac_points_are_ngspices[dec 10 1 999.5] fail with all-NaN frequencies."""
from __future__ import annotations

import numpy as np
import pytest

from analyzer.analysis.ngspice import NgspiceError, parse_raw


def raw_file(freq: np.ndarray, volts: np.ndarray, scale_imag: float) -> bytes:
    header = ("Title: t\nDate: Wed Dec 16 13:17:46  2026\nPlotname: AC Analysis\nFlags: complex\n"
              f"No. Variables: 2\nNo. Points: {freq.size}\nVariables:\n"
              "\t0\tfrequency\tfrequency\tgrid=3\n\t1\tv(a)\tvoltage\nBinary:\n").encode()
    body = np.empty((freq.size, 2, 2))
    body[:, 0, 0], body[:, 0, 1] = freq, scale_imag
    body[:, 1, 0], body[:, 1, 1] = volts.real, volts.imag
    return header + body.astype("<f8").tobytes()


F = 10.0 ** (np.arange(30) / 10 * np.log10(999.5) / 2.9)  # any increasing grid
V = 1.0 / (1.0 + 1j * F / 100.0)


@pytest.mark.parametrize("garbage", [0.0, 5.245455799165564e-310, 2.85e235, np.inf, -np.inf, np.nan])
def test_the_frequency_columns_imaginary_part_is_ignored(garbage):
    r = parse_raw(raw_file(F, V, garbage))
    assert r.frequency_hz.tolist() == F.tolist()
    assert r.voltage("a").tolist() == V.tolist()


def test_a_truncated_raw_file_is_an_error():
    data = raw_file(F, V, 0.0)
    with pytest.raises(NgspiceError, match="truncated"):
        parse_raw(data[:-8])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -1.0])
def test_frequencies_that_cannot_be_are_an_error(bad):
    f = F.copy()
    f[3] = bad
    with pytest.raises(NgspiceError, match="frequencies are not finite"):
        parse_raw(raw_file(f, V, 0.0))
