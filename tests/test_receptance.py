"""Point receptance from the analog: scalings, references, intersections (docs/theory.md §3-§5)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from analyzer.mechanics.exact import point_receptance
from analyzer.mechanics.lumped import lumped_modes
from analyzer.mechanics.model import Beam, Model, SprungMass, gopher_mariner_nonuniform, gopher_mariner_uniform
from analyzer.mechanics.modelfile import load_model
from analyzer.mechanics.receptance import (
    AnalogReceptance, analog_point_receptance, bare_model, combined_sprung_receptance, cpm_to_omega,
    effective_mass, exact_point_receptance, lumped_point_receptance, receptance_from_voltage,
    response_curves, sprung_receptance,
)

MODELS = Path(__file__).resolve().parent.parent / "models"
EI, MU, L = 1.5e10, 3.49, 525.0


def _away_from_poles(model: Model, station: int, cpm: np.ndarray, rel: float = 0.02) -> np.ndarray:
    """Frequencies (cpm) farther than ``rel`` from every bare-beam natural frequency."""
    f = np.array([m.cpm for m in lumped_modes(model.beam, model.sprung_masses)])
    return np.array([c for c in cpm if np.all(np.abs(c - f) > rel * f)])


@pytest.mark.parametrize("beam_fn", [gopher_mariner_uniform, gopher_mariner_nonuniform])
@pytest.mark.parametrize("station", [0, 7, 10, 20])
def test_analog_receptance_equals_lumped(beam_fn, station):
    model = Model("bare", beam_fn())
    cpm = _away_from_poles(model, station, np.linspace(10.0, 900.0, 60))
    w = cpm_to_omega(cpm)
    analog = analog_point_receptance(model, station, w)
    lumped = lumped_point_receptance(model, station, w)
    assert np.max(np.abs(analog.imag)) <= 1e-9 * np.max(np.abs(lumped))  # lossless: y/F is real
    np.testing.assert_allclose(analog.real, lumped, rtol=1e-6)
    # in practice it agrees to round-off
    np.testing.assert_allclose(analog.real, lumped, rtol=1e-9)


def test_analog_receptance_with_sprung_mass_equals_lumped():
    model = load_model(MODELS / "gopher_nonuniform_sprung50.toml")
    cpm = _away_from_poles(model, 10, np.linspace(20.0, 600.0, 40))
    w = cpm_to_omega(cpm)
    np.testing.assert_allclose(analog_point_receptance(model, 10, w).real,
                               lumped_point_receptance(model, 10, w), rtol=1e-9)


def test_scaling_of_voltage_to_receptance_by_rigid_body_limit():
    """Far below the first mode the free-free beam is rigid: y/F = −(1/M + d²/I)/ω².

    d is the station's distance from the centre of mass, I = Σ m (x − x_c)². This
    checks the conversion y/F = λν·V/(jω·I') independently of the lumped code.
    """
    beam = gopher_mariner_nonuniform()
    model = Model("bare", beam)
    x, m = beam.x, beam.masses
    M = m.sum()
    xc = float((m * x).sum() / M)
    inertia = float((m * (x - xc) ** 2).sum())
    w = cpm_to_omega(np.array([0.05, 0.1]))  # first mode ~80 cpm
    for station in (0, 5, 10, 20):
        d = x[station] - xc
        expected = -(1.0 / M + d * d / inertia) / w**2
        got = analog_point_receptance(model, station, w).real
        np.testing.assert_allclose(got, expected, rtol=1e-5)


def test_receptance_from_voltage_of_a_capacitor_is_a_free_mass():
    # a mass m as the capacitor λm driven by 1 A: V = 1/(jω'λm) → y/F = −1/(mω²)
    lam, nu, m = 2e-9, 100.0, 45.8
    w = np.array([1.0, 10.0, 40.0])
    v = 1.0 / (1j * nu * w * lam * m)
    np.testing.assert_allclose(receptance_from_voltage(v, w, lam, nu).real, -1.0 / (m * w**2), rtol=1e-14)
    # a spring K as the inductor 1/(λν²K): V = jω'L·I' → y/F = 1/K
    K = 6.9e4
    v = 1j * nu * w / (lam * nu**2 * K)
    np.testing.assert_allclose(receptance_from_voltage(v, w, lam, nu).real, 1.0 / K, rtol=1e-14)


def test_exact_receptance_is_the_domain_formula():
    model = Model("u", gopher_mariner_uniform())
    w = cpm_to_omega(np.array([30.0, 100.0, 333.0]))
    b, EI, mu, l = 262.5, 1.5e10, 3.49, 525.0
    k = (mu * w**2 / EI) ** 0.25
    a, kb, kl = k * (l - b), k * b, k * l
    num = (np.cos(a) * np.sinh(a) - np.sin(a) * np.cosh(a) + np.cos(a) * np.cos(kb) * np.sinh(kl)
           - np.sin(kl) * np.cosh(kb) * np.cosh(a) + np.cos(kb) * np.sinh(kb) - np.sin(kb) * np.cosh(kb))
    den = 2 * k**3 * EI * (1 - np.cos(kl) * np.cosh(kl))
    np.testing.assert_allclose(exact_point_receptance(model, 10, w), num / den, rtol=1e-12)
    assert exact_point_receptance(model, 10, w[:1])[0] < 0  # mass-like at low frequency


def test_analog_receptance_converges_to_the_continuous_beam():
    """Finer lumping approaches the closed form of docs/theory.md §5 roughly as 1/N²."""
    cpm = np.array([15.0, 75.0, 170.0])  # at the free end, away from poles and zeros
    errors = []
    for n in (20, 40, 80):
        beam = Beam.uniform(525.0, 1.5e10, 3.49, n)
        w = cpm_to_omega(cpm)
        analog = analog_point_receptance(Model("u", beam), 0, w).real
        exact = point_receptance(0.0, w, 1.5e10, 3.49, 525.0)
        errors.append(np.max(np.abs(analog - exact) / np.abs(exact)))
    assert errors[0] < 0.15  # 20 sections: only approximately the continuous beam
    assert errors[1] < errors[0] / 3.5 and errors[2] < errors[1] / 3.5
    assert errors[2] < 0.01


def test_sprung_receptance_and_effective_mass():
    s = SprungMass(station=10, mass=45.81, K=45.81 * 38.73**2)
    w = np.array([5.0, 20.0, 38.0, 39.5, 80.0])
    me = effective_mass(s, w)
    w0 = s.omega0
    np.testing.assert_allclose(sprung_receptance(s, w), (w0**2 - w**2) / (s.mass * w0**2 * w**2), rtol=1e-14)
    # the force on the beam is F = m_e·ω²·y: the required receptance is 1/(m_e ω²)
    np.testing.assert_allclose(sprung_receptance(s, w), 1.0 / (me * w**2), rtol=1e-12)
    assert me[0] == pytest.approx(s.mass, rel=0.02)  # a rigid mass well below ω0
    assert np.all(me[w < w0] > s.mass) and np.all(me[w > w0] < 0)  # negative above ω0
    np.testing.assert_allclose(combined_sprung_receptance([s], w), sprung_receptance(s, w), rtol=1e-12)


@pytest.mark.parametrize("name", ["gopher_uniform_sprung", "gopher_nonuniform_sprung10",
                                  "gopher_nonuniform_sprung50"])
def test_intersections_are_the_natural_frequencies_of_the_full_model(name):
    model = load_model(MODELS / f"{name}.toml")
    (s,) = model.sprung_masses
    curves = response_curves(model, s.station)
    top = curves.frequency_cpm[-1]
    full = np.array([m.cpm for m in lumped_modes(model.beam, model.sprung_masses, max_cpm=top)])
    np.testing.assert_allclose(curves.natural_cpm, full, rtol=1e-9)
    # the intersections lie on both curves
    for f, r in zip(curves.intersections_cpm, curves.intersections_receptance):
        w = cpm_to_omega(np.array([f]))
        beam = analog_point_receptance(bare_model(model), s.station, w).real[0]
        assert beam == pytest.approx(r, rel=1e-6)
        assert sprung_receptance(s, w)[0] == pytest.approx(r, rel=1e-12)


def test_intersections_agree_with_analyzer_modes_of_the_full_model():
    """`analyzer modes` (the analog method, through the resonance finder) gives the same."""
    from analyzer.mechanics.solve import solve_modes

    for name in ("gopher_uniform_sprung", "gopher_nonuniform_sprung50"):
        model = load_model(MODELS / f"{name}.toml")
        curves = response_curves(model, 10)
        analog = np.array([m.cpm for m in solve_modes(model, "analog", max_cpm=curves.frequency_cpm[-1])])
        np.testing.assert_allclose(curves.natural_cpm, analog, rtol=1e-7)


def test_midship_sprung_mass_leaves_antisymmetric_modes_unchanged():
    model = load_model(MODELS / "gopher_uniform_sprung.toml")
    curves = response_curves(model, 10, max_cpm=900.0)
    bare = [m for m in lumped_modes(model.beam, max_cpm=900.0)]
    anti = [m.cpm for m in bare if m.nodes % 2 == 1]  # modes 2, 4, 6: node at midship
    np.testing.assert_allclose(curves.unchanged_cpm, anti, rtol=1e-12)
    # they are not poles of the midship receptance; the symmetric modes are
    sym = [m.cpm for m in bare if m.nodes % 2 == 0]
    np.testing.assert_allclose(curves.poles_cpm, sym, rtol=1e-9)
    # one more mode than the bare beam in the band, between the bare modes that bracket f0
    assert curves.natural_cpm.size == len(bare) + 1
    new = [f for f in curves.intersections_cpm if 264.3 < f < 625.1]
    assert len(new) == 1


def test_two_sprung_masses_at_one_station_use_the_combined_curve():
    beam = gopher_mariner_uniform()
    s1 = SprungMass.from_spec(10, mass=30.0, f0_cpm=200.0)
    s2 = SprungMass.from_spec(10, mass=20.0, f0_cpm=500.0)
    model = Model("two", beam, (s1, s2))
    curves = response_curves(model, 10, max_cpm=900.0)
    assert curves.combined is not None and len(curves.sprung) == 2
    full = [m.cpm for m in lumped_modes(beam, (s1, s2), max_cpm=900.0)]
    np.testing.assert_allclose(curves.natural_cpm, full, rtol=1e-9)


def test_sprung_masses_elsewhere_are_reported():
    beam = gopher_mariner_uniform()
    model = Model("m", beam, (SprungMass.from_spec(10, mass=30.0, f0_cpm=200.0),
                              SprungMass.from_spec(4, mass=20.0, f0_cpm=300.0)))
    curves = response_curves(model, 10, max_cpm=600.0)
    assert curves.other_sprung == (1,)
    assert [c.index for c in curves.sprung] == [0]
    # the intersections are beam + the station's own sprung mass only
    only = [m.cpm for m in lumped_modes(beam, model.sprung_masses[:1], max_cpm=600.0)]
    np.testing.assert_allclose(curves.natural_cpm, only, rtol=1e-9)


def test_no_sprung_mass_no_intersections():
    curves = response_curves(Model("bare", gopher_mariner_uniform()), 0, max_cpm=500.0)
    assert curves.sprung == () and curves.intersections_cpm.size == 0 and curves.unchanged_cpm.size == 0
    np.testing.assert_allclose(curves.poles_cpm, [m.cpm for m in lumped_modes(gopher_mariner_uniform(),
                                                                                max_cpm=500.0)], rtol=1e-9)


def test_analog_receptance_object_reuses_one_assembly():
    model = Model("bare", gopher_mariner_uniform())
    rec = AnalogReceptance(model, 3)
    w = cpm_to_omega(np.array([70.0, 333.0]))
    np.testing.assert_allclose(rec(w), analog_point_receptance(model, 3, w), rtol=1e-14)
    assert rec.real(float(w[0])) == pytest.approx(rec(w[:1]).real[0], rel=1e-14)
    assert math.isfinite(rec.real(float(w[1])))


def test_exact_receptance_of_a_timoshenko_beam():
    """Without shear and rotary inertia the Timoshenko dynamic stiffness gives Equation 2; with
    them, the lumped model's receptance converges to it as 1/N² (a factor 4 per doubling)."""
    from analyzer.mechanics.exact import point_receptance as eq2
    from analyzer.mechanics.continuous import point_receptance
    from analyzer.mechanics.timoshenko import TimoshenkoBeam

    w = np.array([2.0, 9.0, 20.0, 33.0, 61.0, 90.0])
    for x in (0.0, 100.0, 262.5):
        np.testing.assert_allclose(point_receptance(TimoshenkoBeam(EI, MU, L), x, w), eq2(x, w, EI, MU, L),
                                   rtol=1e-11)
    kw = dict(KAG=3.4e6, rotary_inertia_per_length=349.0)
    ex = exact_point_receptance(Model("t", Beam.uniform(L, EI, MU, 20, **kw)), 5, w)
    err = {n: lumped_point_receptance(Model("t", Beam.uniform(L, EI, MU, n, **kw)), 5 * n // 20, w) - ex
           for n in (640, 1280)}
    np.testing.assert_allclose(err[640] / err[1280], 4.0, rtol=0.02)
