"""solve_modes front end, the analog method (once the circuit core is there), the report script."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from analyzer.errors import ModelError
from analyzer.mechanics.model import Beam, Model, SprungMass, gopher_mariner_nonuniform, gopher_mariner_uniform
from analyzer.mechanics.modelfile import load_model
from analyzer.mechanics.solve import analog_band_hz, solve_modes

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
EI, MU, L = 1.5e10, 3.49, 525.0


def test_lumped_and_exact_on_shipped_models():
    u = load_model(MODELS / "gopher_uniform.toml")
    ex = solve_modes(u, "exact", max_cpm=1000)
    assert [round(m.cpm, 1) for m in ex] == [50.8, 140.1, 274.6, 454.0, 678.1, 947.1]
    lm = solve_modes(u, "lumped", max_cpm=1000)
    np.testing.assert_allclose([m.cpm for m in lm], [50.30, 136.98, 264.32, 428.42, 625.09, 849.45], atol=0.01)
    s = solve_modes(load_model(MODELS / "gopher_uniform_sprung.toml"), "exact", max_cpm=500)
    assert [m.nodes for m in s] == [2, 3, 4, 4, 5]
    with pytest.raises(ModelError, match="exact"):
        solve_modes(load_model(MODELS / "gopher_nonuniform.toml"), "exact")


def test_bad_method_and_max_cpm():
    m = Model("u", gopher_mariner_uniform())
    with pytest.raises(ModelError, match="^method"):
        solve_modes(m, "spice")
    with pytest.raises(ModelError, match="^max_cpm"):
        solve_modes(m, "lumped", max_cpm=-1)


def test_analog_band_brackets_the_elastic_modes():
    m = Model("u", gopher_mariner_uniform())
    fmin, fmax = analog_band_hz(m)
    lm = solve_modes(m, "lumped")
    assert 0 < fmin < lm[0].hz * 100 and fmax > lm[-1].hz * 100
    assert analog_band_hz(m, max_cpm=300)[1] == pytest.approx(1.05 * 300 / 60 * 100)


ANALOG_CASES = {
    "uniform": Model("u", gopher_mariner_uniform()),
    "uniform_sprung": Model("us", gopher_mariner_uniform(), (SprungMass.from_spec(10, mass=45.81, f0_cpm=370),)),
    "nonuniform": Model("n", gopher_mariner_nonuniform()),
    "nonuniform_sprung10": Model("n10", gopher_mariner_nonuniform(), (
        SprungMass.from_spec(10, beam=gopher_mariner_nonuniform(), fraction=0.1, f0_cpm=234),)),
    "nonuniform_sprung50": Model("n50", gopher_mariner_nonuniform(), (
        SprungMass.from_spec(10, beam=gopher_mariner_nonuniform(), fraction=0.5, f0_cpm=234),)),
    "rotary_shear_sprung": Model("r", Beam.uniform(L, EI, MU, 20, KAG=3e6, rotary_inertia_per_length=MU * 150),
                                 (SprungMass(4, 20.0, 5e4),)),
    "rotary_bending": Model("rb", Beam.uniform(L, EI, MU, 20, rotary_inertia_per_length=MU * 150)),
}


@pytest.mark.parametrize("name", ANALOG_CASES)
def test_analog_equals_lumped(name):
    model = ANALOG_CASES[name]
    top = 1500.0 if name.startswith("rotary_shear") else None  # 40 modes otherwise: keep it quick
    lm = solve_modes(model, "lumped", max_cpm=top)
    an = solve_modes(model, "analog", max_cpm=top)
    assert len(an) == len(lm)
    np.testing.assert_allclose([m.omega for m in an], [m.omega for m in lm], rtol=1e-6)
    assert [m.nodes for m in an] == [m.nodes for m in lm]
    for a, b in zip(an, lm):
        np.testing.assert_allclose(a.shape, b.shape, atol=1e-4)


def test_analog_is_the_default_and_honours_max_cpm():
    model = ANALOG_CASES["uniform_sprung"]
    an = solve_modes(model, max_cpm=500)
    assert [m.method for m in an] == ["analog"] * len(an)
    assert [round(m.cpm, 2) for m in an] == [round(m.cpm, 2) for m in solve_modes(model, "lumped", max_cpm=500)]


def test_max_cpm_below_the_first_mode_lists_nothing_by_every_method():
    model = ANALOG_CASES["uniform_sprung"]  # first mode ~49 cpm; the analog band was inverted
    for method in ("analog", "lumped", "exact"):
        assert solve_modes(model, method, max_cpm=10) == []


def test_report_script_runs():
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "report_tables.py")],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "Table 1a" in out.stdout and "Table 1b" in out.stdout and "Table 2" in out.stdout
    assert "50.82" in out.stdout and "51.6" in out.stdout and "78.0" in out.stdout


# ---- random beams whose natural frequencies span many decades (issue 10's finding) ------
def _wide_beam(seed: int, spread: float, n: int = 40) -> Beam:
    """Masses and flexibilities scattered by e^N(0, spread) (spread 4: ×55 per σ)."""
    rng = np.random.default_rng(seed)
    m = 45.0 * np.exp(rng.normal(0, spread, n + 1))
    f = 1.75e-9 * np.exp(rng.normal(0, spread, n - 1))
    s = 1e-5 * np.exp(rng.normal(0, spread, n))
    J = m[:-1] * 100.0 * np.exp(rng.normal(0, spread, n))
    return Beam.from_table(m, f, s, J, dx=26.25)


@pytest.mark.parametrize("seed, spread", [(3, 2.5), (8, 2.5), (3, 3.0), (0, 4.0)])
def test_analog_keeps_the_lowest_modes_of_a_wide_spectrum(seed, spread):
    """ω_max/ω_min = 1.2e6 … 1.1e7: the analog lost its lowest modes (the resonance finder
    raised a given fmin to 1e-6·fmax, and its count agreed with the cut band)."""
    model = Model("wide", _wide_beam(seed, spread))
    lm = [m.omega for m in solve_modes(model, "lumped")]
    assert lm[-1] / lm[0] > 1e6
    an = [m.omega for m in solve_modes(model, "analog")]
    assert len(an) == len(lm)
    np.testing.assert_allclose(an, lm, rtol=1e-9)


def test_analog_lowest_modes_against_high_precision_eigenvalues():
    """ω_max/ω_min = 8e9: the dense eigen route left the lowest mode 4e-6 off (a
    Rayleigh–Ritz step on a polluted subspace); refined by inverse iteration through the
    first-order form it is within 1e-12 of the 30-digit eigenvalues of the same lumped
    K, M (the lumped method's own SVD is 1.3e-9 off here: its error grows as ε·ω_max/ω)."""
    mp = pytest.importorskip("mpmath")
    from analyzer.mechanics.lumped import assemble

    beam = _wide_beam(8, 4.0)
    s = assemble(beam, ())
    assert np.count_nonzero(s.M - np.diag(np.diag(s.M))) == 0  # diagonal M: K̂ = D·K·D
    mp.mp.dps = 30
    A = mp.matrix(s.A.tolist())
    K = A.T * A
    d = [1 / mp.sqrt(mp.mpf(x)) for x in np.diag(s.M)]
    n = K.rows
    for i in range(n):
        for j in range(n):
            K[i, j] *= d[i] * d[j]
    ev = sorted(mp.eigsy(K, eigvals_only=True))
    ref = np.array([float(mp.sqrt(x)) for x in ev[2:]])  # the two rigid-body modes dropped
    an = np.array([m.omega for m in solve_modes(Model("wide", beam), "analog")])
    assert an.size == ref.size and ref[-1] / ref[0] > 1e9
    np.testing.assert_allclose(an, ref, rtol=1e-12)
