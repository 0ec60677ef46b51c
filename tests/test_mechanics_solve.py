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


def test_exact_covers_uniform_timoshenko_beams_with_sprung_masses():
    """Was refused (Euler-Bernoulli only). Reference: the lumped model at 1,280 and 2,560
    sections, Richardson-extrapolated (the 1/N² term removed): frequencies and energy shares."""
    from analyzer.mechanics.banded import banded_modes

    kw = dict(KAG=3.4e6, rotary_inertia_per_length=349.0)
    att = lambda n: (SprungMass(n // 2, 45.81, 68715.0), SprungMass(3 * n // 10, 12.0, 3e4))  # noqa: E731
    ex = solve_modes(Model("t", Beam.uniform(L, EI, MU, 20, **kw), att(20)), "exact", max_cpm=700)
    fine = {n: banded_modes(Beam.uniform(L, EI, MU, n, **kw), att(n), max_cpm=800) for n in (1280, 2560)}
    ref = [(4 * b.omega - a.omega) / 3 for a, b in zip(fine[1280], fine[2560])]
    np.testing.assert_allclose([m.omega for m in ex], ref[:len(ex)], rtol=1e-9)
    share = [(4 * b.sprung_energy_fraction - a.sprung_energy_fraction) / 3 for a, b in zip(fine[1280], fine[2560])]
    np.testing.assert_allclose([m.sprung_energy_fraction for m in ex], share[:len(ex)], atol=1e-6)
    # the same continuous shapes sampled at the 21 stations: the converged method's (finest level)
    conv = solve_modes(Model("t", Beam.uniform(L, EI, MU, 20, **kw), att(20)), "converged", max_cpm=700)
    assert [m.nodes for m in ex] == [m.nodes for m in conv]
    for a, b in zip(ex, conv):
        np.testing.assert_allclose(a.shape, b.shape, atol=5e-4)  # the finest level: ~1/N² off
    assert all(m.method == "exact" for m in ex) and len(ex) >= 10


def test_exact_without_a_band_lists_at_most_default_modes_and_says_so(monkeypatch):
    import analyzer.mechanics.continuous as continuous
    from analyzer.errors import AnalyzerWarning
    from analyzer.mechanics.exact import free_free_omegas

    assert continuous.DEFAULT_MODES == 50
    monkeypatch.setattr(continuous, "DEFAULT_MODES", 8)  # (50 takes ~10 s on a busy machine)
    with pytest.warns(AnalyzerWarning, match="first 8 modes .the 20-section lumped model has 19"):
        ex = solve_modes(Model("u", Beam.uniform(L, EI, MU, 20)), "exact")
    np.testing.assert_allclose([m.omega for m in ex], free_free_omegas(EI, MU, L, 8), rtol=1e-11)


def test_damped_models_have_a_size_limit_with_a_clear_message():
    from analyzer.mechanics.lumped import DAMPED_MAX_DOF

    damped = (SprungMass(10, 45.81, 68715.0, damping=300.0),)
    big = Model("big", Beam.uniform(L, EI, MU, DAMPED_MAX_DOF), damped)  # N + 1 + 1 DOFs with mass
    for method in ("lumped", "analog"):
        with pytest.raises(ModelError, match=rf"sprung_mass\[0\]\.damping: the damped .* at most {DAMPED_MAX_DOF}"):
            solve_modes(big, method, max_cpm=100)
    lossy = Model("big", Beam.uniform(L, EI, MU, DAMPED_MAX_DOF), loss_factor=0.02)
    with pytest.raises(ModelError, match=rf"damping\.loss_factor = 0\.02: the damped .* at most {DAMPED_MAX_DOF}"):
        solve_modes(lossy, "lumped", max_cpm=100)
    small = Model("u", Beam.uniform(L, EI, MU, 20), loss_factor=0.02)
    for method, what in (("exact", "method exact: damping.loss_factor"), ("converged", "method converged: damping")):
        with pytest.raises(ModelError, match=what):
            solve_modes(small, method, max_cpm=300)
    undamped = Model("big", Beam.uniform(L, EI, MU, DAMPED_MAX_DOF), (SprungMass(10, 45.81, 68715.0),))
    assert len(solve_modes(undamped, "lumped", max_cpm=100)) == 1  # any size without dampers


def test_past_the_old_cap_analog_and_lumped_agree(tmp_path):
    """The old 2,000-section cap is gone: 2,500 sections with shear and a sprung mass load from
    a file and both methods agree (the analog's list is also checked by an inertia count)."""
    n = 2500
    p = tmp_path / "big.toml"
    p.write_text(f"[beam]\nsections = {n}\nlength = 525.0\nEI = 1.5e10\nmu = 3.49\nKAG = 3.4e6\n"
                 f"[[sprung_mass]]\nstation = {n // 2}\nmass = 45.81\nf0_cpm = 370\n")
    model = load_model(p)
    lm = solve_modes(model, "lumped", max_cpm=400)
    an = solve_modes(model, "analog", max_cpm=400)
    assert len(an) == len(lm) == 7  # 6 beam modes and the added one
    np.testing.assert_allclose([m.omega for m in an], [m.omega for m in lm], rtol=1e-9)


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
