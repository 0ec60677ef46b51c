"""The general (MNA) sweep keeps only the probed unknowns (issue 15: a 4,001-node
ladder at 1e6 points for one probe tried to allocate 59.6 GiB)."""
from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest

from analyzer.circuit import Circuit
from analyzer.analysis.sweep import sweep_voltages


def test_probes_of_a_lossy_circuit_match_the_closed_form():
    c = Circuit("rc")
    c.voltage_source("V1", "in", "0", ac=1.0)
    c.resistor("R1", "in", "out", 1e3)
    c.capacitor("C1", "out", "0", 1e-6)
    f = np.array([1.0, 159.15494309189535, 1e4])
    v = sweep_voltages(c, f, ["out", "0", "in"])
    w = 2 * math.pi * f
    np.testing.assert_allclose(v[:, 0], 1 / (1 + 1j * w * 1e-3), rtol=1e-13)
    assert np.all(v[:, 1] == 0) and np.allclose(v[:, 2], 1.0, rtol=1e-15)


@pytest.mark.parametrize("n", [20, 1500])  # the dense batched path and the sparse one
def test_memory_is_probes_times_points(n):
    c = Circuit("rc ladder")
    c.current_source("I1", "0", "v1", ac=1.0)
    for k in range(1, n + 1):
        c.capacitor(f"C{k}", f"v{k}", "0", 1e-6)
        c.resistor(f"R{k}", f"v{k}", f"v{k + 1}" if k < n else "0", 1.0)
    f = np.linspace(1.0, 1e3, 1000)
    tracemalloc.start()
    try:
        v = sweep_voltages(c, f, ["v1"])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    full = f.size * n * 16  # every node at every point: what the sweep used to keep
    assert v.shape == (f.size, 1)
    if n > 1000:
        assert peak < full / 4, (peak, full)
    # the input impedance of the RC ladder from its continued fraction, at each point
    w = 2 * math.pi * f
    z = np.zeros_like(w, dtype=complex)
    for k in range(n, 0, -1):  # from the far end: (R + z) ∥ C
        z = 1.0 / (1j * w * 1e-6 + 1.0 / (1.0 + z))
    np.testing.assert_allclose(v[:, 0], z, rtol=1e-9)
