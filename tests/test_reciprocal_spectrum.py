"""Whole-spectrum eigen route of the reciprocal form (banded eigenvalues, inverse
iteration, sliced bottom) against the dense solver, and the sweep's CSV round trip."""
from __future__ import annotations

import numpy as np
import pytest

from analyzer import reciprocal as rec
from analyzer.circuit import Circuit
from analyzer.reciprocal import reciprocal_form


def beam(n: int) -> Circuit:
    """Uniform free-free bending-only beam analog of n sections (scripts/bench.py's deck)."""
    lam, nu, length, ei, mu = 2e-9, 100.0, 525.0, 1.5e10, 3.49
    dx = length / n
    alpha = dx**2 / (lam * nu**2)
    ckt = Circuit(f"beam {n}")
    for k in range(n + 1):
        ckt.capacitor(f"CM{k}", f"v{k}", "0", lam * mu * dx * (0.5 if k in (0, n) else 1.0))
    for k in range(n):
        ckt.transformer(f"NT{k}", f"v{k + 1}", f"v{k}", f"a{k}", "0", 1.0)
    for k in range(1, n):
        ckt.inductor(f"LB{k}", f"a{k - 1}", f"a{k}", alpha * dx / ei)
    ckt.current_source("I1", "0", "v0", ac=1.0)
    return ckt


@pytest.mark.parametrize("n", [300, 600])
def test_whole_band_banded_route_matches_dense(n, monkeypatch):
    form = reciprocal_form(beam(n))
    assert form.n > rec.DENSE_EIG_N and form.m_diagonal
    lam, Q = form.eigenpairs(0.5, 1e12)
    assert form.last_certificate == (n - 1, n - 1)  # every elastic mode, certified
    monkeypatch.setattr(rec, "DENSE_EIG_N", 10**6)
    dense = reciprocal_form(beam(n))
    lam_d, Q_d = dense.eigenpairs(0.5, 1e12)
    assert np.max(np.abs(lam / lam_d - 1)) < 1e-9
    m = form.M.diagonal()
    np.testing.assert_allclose((Q.T * m) @ Q, np.eye(lam.size), atol=1e-7)
    overlap = np.abs(np.einsum("ij,ij->j", Q * m[:, None], Q_d))
    assert np.max(1 - overlap) < 1e-9
    # the lowest modes came from slicing (accurate), the rest from inverse iteration
    f = np.sqrt(lam) / (2 * np.pi)
    f_slice, _ = reciprocal_form(beam(n)).eigen(0.5, 1.01 * f[3])
    assert np.max(np.abs(f[:4] / f_slice[:4] - 1)) < 1e-10


def test_inverse_iteration_refuses_clusters():
    form = reciprocal_form(beam(300))
    banded = form._banded_scaled_k()
    vals = form._banded_values(banded)
    assert form._inverse_iteration(banded, np.array([vals[10], vals[10] * (1 + 1e-12)])) is None
