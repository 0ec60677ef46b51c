"""Appendix F (the report's Figure 13) against constructions written out here.

For the shipped uniform sprung model everything has a closed form: Curve A is Equation 2
(analyzer.mechanics.exact.point_receptance), the sprung mass's curve Equation 1, the exact
root Equation 3, and the analog intersection is the lumped model's added mode (the dense
oracle); the corrected frequency is recomputed by Brent's method on the line. Station
tables: Curve A from very fine lumped models of the refined table, extrapolated here.
"""
import json
import math
from pathlib import Path

import pytest
import scipy.optimize as so

from analyzer.cli.main import main
from analyzer.errors import ModelError
from analyzer.mechanics.appendix_f import appendix_f
from analyzer.mechanics.bandform import assemble_banded, point_receptance as band_receptance
from analyzer.mechanics.converged import converged_modes
from analyzer.mechanics.exact import equation3_frequencies, free_free_omegas, point_receptance as eq2
from analyzer.mechanics.exact import sprung_receptance as eq1
from analyzer.mechanics.lumped import lumped_modes
from analyzer.mechanics.model import Beam, Model, SprungMass
from analyzer.mechanics.modelfile import load_model
from analyzer.mechanics.refine import refine_beam
from analyzer.mechanics.continuous import point_receptance, timoshenko_modes
from analyzer.mechanics.timoshenko import Attachment, TimoshenkoBeam

MODELS = Path(__file__).resolve().parents[1] / "models"
EI, MU, L, KAG, RI = 1.5e10, 3.49, 525.0, 3.4e6, 349.0
CPM = 2 * math.pi / 60


def _line_root(curve_a, f0, fb, rb, lo, hi):
    """Where the line through (f0, 0) and (fb, rb) (cpm, ft/ton) meets Curve A in (lo, hi) cpm."""
    g = lambda f: curve_a(f * CPM) - rb * (f - f0) / (fb - f0)  # noqa: E731
    return so.brentq(g, lo + 1e-6 * (hi - lo), hi - 1e-6 * (hi - lo), xtol=1e-12)


def test_uniform_sprung_reproduces_the_reports_reasoning():
    model = load_model(MODELS / "gopher_uniform_sprung.toml")
    sm = model.sprung_masses[0]
    r = appendix_f(model, 10)
    assert r.reference == "exact" and r.f0_cpm == pytest.approx(370.0, rel=1e-12)
    # the analog intersection: the lumped (= analog) added mode, mode 4
    added = lumped_modes(model.beam, model.sprung_masses)[3]
    assert added.added and r.analog_cpm == pytest.approx(added.cpm, rel=1e-10)
    rb = float(eq1(r.analog_cpm * CPM, sm.mass, sm.K))
    assert r.analog_receptance == pytest.approx(rb, rel=1e-8)
    # Equation 3 on the continuous beam
    exact = equation3_frequencies(EI, MU, L, 262.5, sm.mass, sm.K, 4)[3] / CPM
    assert r.exact_cpm == pytest.approx(exact, rel=1e-11)
    # the line, extended to Equation 2, between the bare beam's modes 3 and 5 (4 has a node)
    bare = free_free_omegas(EI, MU, L, 5) / CPM
    assert r.branch_reference_cpm == pytest.approx((bare[2], bare[4]), rel=1e-11)
    corrected = _line_root(lambda w: eq2(262.5, w, EI, MU, L), r.f0_cpm, r.analog_cpm, rb, bare[2], bare[4])
    assert r.corrected_cpm == pytest.approx(corrected, rel=1e-10)
    # the report's reasoning: the corrected value is much closer to Equation 3 than the analog
    assert abs(r.corrected_cpm - exact) < abs(r.analog_cpm - exact) / 10
    assert r.corrected_cpm < exact and r.analog_cpm < exact


def test_timoshenko_beam_curve_a_is_exact_theory():
    beam = Beam.uniform(L, EI, MU, 20, KAG=KAG, rotary_inertia_per_length=RI)
    sm = SprungMass.from_spec(6, mass=30.0, f0_cpm=300)
    r = appendix_f(Model("t", beam, (sm,)), 6)
    tb = TimoshenkoBeam(EI, MU, L, KAG=KAG, rotary_inertia=RI)
    with_mass = [m.cpm for m in timoshenko_modes(tb, [Attachment(6 * L / 20, sm.mass, sm.K)], n_modes=12)]
    lo, hi = r.branch_reference_cpm
    inside = [f for f in with_mass if lo < f < hi]
    assert len(inside) == 1 and r.exact_cpm == pytest.approx(inside[0], rel=1e-10)
    rb = float(eq1(r.analog_cpm * CPM, sm.mass, sm.K))
    corrected = _line_root(lambda w: point_receptance(tb, 6 * L / 20, [w])[0], r.f0_cpm, r.analog_cpm, rb, lo, hi)
    assert r.corrected_cpm == pytest.approx(corrected, rel=1e-9)
    assert abs(r.corrected_cpm - r.exact_cpm) < abs(r.analog_cpm - r.exact_cpm)


def test_station_table_curve_a_is_the_converged_receptance():
    model = load_model(MODELS / "gopher_nonuniform_sprung10.toml")
    r = appendix_f(model, 10)
    assert r.reference == "converged" and r.sections[0] == 20
    # Equation 3 on the converged beam: the converged method's added mode
    conv = converged_modes(model, max_cpm=300)
    mode = next(m for m in conv.modes if m.added)
    assert abs(r.exact_cpm - mode.cpm) <= r.exact_error_cpm + mode.error_estimate_cpm
    # the corrected frequency from two very fine lumped receptances, extrapolated
    sm = model.sprung_masses[0]
    rb = float(eq1(r.analog_cpm * CPM, sm.mass, sm.K))
    roots = []
    for n in (5120, 10240):
        system = assemble_banded(refine_beam(model.beam, n), ())
        lo, hi = (x * 1.0 for x in r.branch_reference_cpm)
        roots.append(_line_root(lambda w: float(band_receptance(system, 10 * n // 20, [w])[0]),
                                r.f0_cpm, r.analog_cpm, rb, lo * 1.001, hi * 0.999))
    ref = (4 * roots[1] - roots[0]) / 3
    assert abs(r.corrected_cpm - ref) <= r.corrected_error_cpm + 1e-9 * ref
    assert abs(r.corrected_cpm - r.exact_cpm) < abs(r.analog_cpm - r.exact_cpm) / 10


def test_refusals():
    model = load_model(MODELS / "gopher_uniform_sprung.toml")
    with pytest.raises(ModelError, match="exactly one sprung mass at station 9"):
        appendix_f(model, 9)
    twin = Model("tw", model.beam, model.sprung_masses * 2, model.scaling)
    with pytest.raises(ModelError, match="the model has 2 there"):
        appendix_f(twin, 10)
    high = Model("h", model.beam, (SprungMass.from_spec(10, mass=1.0, f0_cpm=5000),), model.scaling)
    with pytest.raises(ModelError, match="above every bare-beam resonance"):
        appendix_f(high, 10)


def test_cli_appendix_f(tmp_path, capsys):
    model = str(MODELS / "gopher_uniform_sprung.toml")
    png = tmp_path / "fig13.png"
    assert main(["response", model, "--station", "10", "--appendix-f", "--json", "--plot", str(png)]) == 0
    doc = json.loads(capsys.readouterr().out)["appendix_f"]
    assert set(doc) >= {"corrected_cpm", "analog_cpm", "exact_cpm"} and doc["reference"] == "exact"
    assert abs(doc["corrected_cpm"] - doc["exact_cpm"]) < abs(doc["analog_cpm"] - doc["exact_cpm"])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["response", model, "--station", "10", "--appendix-f"]) == 0
    out = capsys.readouterr().out
    assert "Appendix F" in out and "corrected: line from (f0, 0)" in out and "392.7567" in out
    assert main(["response", model, "--station", "3", "--appendix-f"]) == 2
    err = capsys.readouterr().err
    assert "appendix F: needs exactly one sprung mass at station 3" in err and "Traceback" not in err
