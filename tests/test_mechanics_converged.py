"""Method converged: the extrapolated frequencies and their error estimates against beams whose
continuous solution is known independently.

References (none from analyzer.mechanics.converged or refine):

- uniform beams: exact theory (analyzer.mechanics.timoshenko, itself checked against closed
  forms in tests/test_mechanics_timoshenko.py) and Equation 3 / the free-free roots
  (analyzer.mechanics.exact);
- a smoothly tapered beam: a very fine lumped model built here straight from the continuous
  distributions (40,960 sections), Richardson-extrapolated once.

The claim under test: every estimate brackets the true error, |ω − ω_true| ≤ error_estimate.
"""
import json
import math

import numpy as np
import pytest

import analyzer.mechanics.converged as converged
from analyzer.cli.main import main
from analyzer.errors import AnalyzerWarning, ModelError
from analyzer.mechanics.banded import banded_modes
from analyzer.mechanics.converged import converged_model_modes, converged_modes
from analyzer.mechanics.exact import equation3_frequencies, free_free_omegas
from analyzer.mechanics.model import Beam, Model, SprungMass
from analyzer.mechanics.continuous import timoshenko_modes
from analyzer.mechanics.timoshenko import Attachment, TimoshenkoBeam

EI, MU, L, KAG, RI = 1.5e10, 3.49, 525.0, 3.4e6, 349.0
CPM = 2 * math.pi / 60


def _check_brackets(modes, reference, rel_cap=1e-6):
    assert len(modes) == len(reference)
    for m, ref in zip(modes, reference):
        true = abs(m.omega - ref)
        assert true <= m.error_estimate, (m.cpm, true, m.error_estimate)
        assert m.error_estimate <= rel_cap * ref  # and the estimate is small: a useful answer
        assert m.method == "converged" and m.error_estimate_cpm == pytest.approx(m.error_estimate / CPM)


@pytest.mark.parametrize("kw, att", [
    ({}, ()),
    ({"KAG": KAG, "rotary_inertia_per_length": RI}, ()),
    ({"KAG": KAG, "rotary_inertia_per_length": RI}, ((10, 45.81, 68715.0),)),
    ({"KAG": KAG}, ((7, 20.0, 5e4), (7, 10.0, 1e5), (20, 5.0, 2e4))),
])
def test_uniform_beams_bracket_the_exact_theory(kw, att):
    """The issue's Timoshenko beam (both spectra below 1,000 cpm), with and without sprung masses."""
    beam = Beam.uniform(L, EI, MU, 20, **kw)
    sprung = tuple(SprungMass(s, m, K) for s, m, K in att)
    result = converged_modes(Model("u", beam, sprung), max_cpm=1000)
    tb = TimoshenkoBeam(EI, MU, L, KAG=kw.get("KAG"), rotary_inertia=kw.get("rotary_inertia_per_length", 0.0))
    ref = [m.omega for m in timoshenko_modes(tb, [Attachment(s * L / 20, m, K) for s, m, K in att],
                                             omega_max=1000 * CPM)]
    _check_brackets(result.modes, ref)
    assert not result.not_asymptotic
    # the model's own 20-section error, as the lumped method sees it
    lumped = [m.omega for m in banded_modes(beam, sprung, max_cpm=1200)][:len(ref)]
    np.testing.assert_allclose(result.base_error, np.array(lumped) - ref, rtol=1e-6)


def test_uniform_sprung_against_equation3():
    """The shipped uniform sprung case: Equation 3's roots (closed form) are bracketed."""
    sm = SprungMass.from_spec(10, mass=45.81, f0_cpm=370)
    modes = converged_model_modes(Model("us", Beam.uniform(L, EI, MU, 20), (sm,)), max_cpm=1000)
    ref = equation3_frequencies(EI, MU, L, 262.5, sm.mass, sm.K, 7)
    _check_brackets(modes, ref)
    assert [m.added for m in modes] == [False, False, False, True, False, False, False]


def _tapered(n: int):
    """The continuous tapered beam sampled at n sections, as refine.py reads a 20-section
    table of it: μ, 1/EI, 1/KAG, ρI linear in x, 1/EI held constant outside the interior
    stations of the 20-section table and 1/KAG, ρI outside its first and last midpoints."""
    d20 = L / 20
    mu = lambda x: MU * (0.7 + 0.6 * x / L)  # noqa: E731
    flex = lambda x: (1.4 - 0.8 * np.clip(x, d20, L - d20) / L) / EI  # noqa: E731
    shear = lambda x: (0.8 + 0.5 * np.clip(x, d20 / 2, L - d20 / 2) / L) / KAG  # noqa: E731
    rot = lambda x: RI * (0.7 + 0.6 * np.clip(x, d20 / 2, L - d20 / 2) / L)  # noqa: E731
    dx = L / n
    xs = np.arange(n + 1) * dx
    xm = xs[:-1] + dx / 2
    m = mu(xs) * dx
    m[[0, -1]] *= 0.5
    return Beam.from_table(m, flex(xs[1:-1]) * dx, shear(xm) * dx, rot(xm) * dx, length=L)


def test_tapered_beam_brackets_a_very_fine_lumped_model():
    sprung = lambda n: (SprungMass(7 * n // 20, 15.0, 4e4),)  # noqa: E731
    table = _tapered(20)
    result = converged_modes(Model("taper", table, sprung(20)), max_cpm=600)
    assert not table.is_uniform and len(result.modes) >= 8
    fine = {n: np.array([m.omega for m in banded_modes(_tapered(n), sprung(n), max_cpm=700)])
            for n in (20480, 40960)}
    ref = (4 * fine[40960] - fine[20480]) / 3
    _check_brackets(result.modes, ref[:len(result.modes)])


def test_too_few_levels_warns_and_still_bounds(monkeypatch):
    """Capped at 20, 40, 80 sections the high modes of a 20-section beam are pre-asymptotic:
    said, with the last change as the estimate (which still bounds the true error here)."""
    monkeypatch.setattr(converged, "MAX_LEVEL_SECTIONS", 80)
    model = Model("u", Beam.uniform(L, EI, MU, 20))
    with pytest.warns(AnalyzerWarning, match=r"mode\(s\) 12, 13, .*19 did not reach"):
        modes = converged_model_modes(model, n_modes=19)
    ref = free_free_omegas(EI, MU, L, 19)
    for m, w in zip(modes, ref):
        assert abs(m.omega - w) <= m.error_estimate


def test_refusals_and_defaults():
    damped = Model("d", Beam.uniform(L, EI, MU, 20), (SprungMass(10, 45.81, 68715.0, damping=300.0),))
    with pytest.raises(ModelError, match=r"converged: sprung_mass\[0\]\.damping"):
        converged_modes(damped)
    with pytest.raises(ModelError, match="converged: refines the model to at least 4x"):
        converged_modes(Model("big", Beam.uniform(L, EI, MU, 10_001)))
    with pytest.warns(AnalyzerWarning, match="first 20 modes .of the 29"):
        modes = converged_model_modes(Model("30", Beam.uniform(L, EI, MU, 30)))
    assert len(modes) == 20
    assert converged_modes(Model("u", Beam.uniform(L, EI, MU, 20)), max_cpm=10).modes == []


def test_cli_converged_text_and_json(tmp_path, capsys):
    p = tmp_path / "u.toml"
    p.write_text('[beam]\nsections = 20\nlength = 525.0\nEI = 1.5e10\nmu = 3.49\n')
    assert main(["modes", str(p), "--method", "converged", "--max-cpm", "300", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    exact = free_free_omegas(EI, MU, L, 3) / CPM
    got = [m["frequency_cpm"] for m in doc["modes"]]
    assert all(abs(g - e) <= m["error_estimate_cpm"] for g, e, m in zip(got, exact, doc["modes"]))
    assert doc["converged"]["sections"][:3] == [20, 40, 80]
    np.testing.assert_allclose(doc["converged"]["levels_cpm"][0], [50.3004, 136.9789, 264.3223], atol=1e-4)
    assert main(["modes", str(p), "--method", "lumped", "--max-cpm", "300", "--json"]) == 0
    assert all(m["error_estimate_cpm"] is None for m in json.loads(capsys.readouterr().out)["modes"])
    assert main(["modes", str(p), "--method", "converged", "--max-cpm", "100"]) == 0
    out = capsys.readouterr().out
    row = next(ln for ln in out.splitlines() if ln.strip().startswith("1 "))
    assert "50.8178" in row and row.split()[-1] == "-1.018"  # the 20-section model is 1.018 % low
