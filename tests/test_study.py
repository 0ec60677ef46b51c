"""Parameter studies (issue 12): specs and designs, model values by path, the batched lumped
solver against the per-model lumped method, its inertia certificate against Sylvester counts,
damped and hysteretic configurations against closed forms, the cross-check, and the Python API.
The executors (process pool, Dask cluster) and the command are in tests/test_study_run.py."""
from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import analyzer
from analyzer.errors import ModelError
from analyzer.mechanics.lumped import assemble, count_below, lumped_modes
from analyzer.mechanics.model import Beam, Model, SprungMass, gopher_mariner_nonuniform
from analyzer.mechanics.modes import count_nodes
from analyzer.mechanics.paths import apply, parse_path, parse_paths, sprung_arrays
from analyzer.mechanics.solve import solve_modes
from analyzer.mechanics.study.batch import BeamBasis, _certify, count_nodes_many
from analyzer.mechanics.study.design import make_design, parse_spec
from analyzer.mechanics.study.engine import prepare, study
from analyzer.mechanics.study.solve import StudyError

MODELS = Path(__file__).resolve().parent.parent / "models"
SPRUNG10 = MODELS / "gopher_nonuniform_sprung10.toml"


def random_beam(seed: int, n: int = 12, shear: bool = True, rotary: bool = True) -> Beam:
    rng = np.random.default_rng(seed)
    m = 45.0 * np.exp(rng.normal(0, 0.5, n + 1))
    f = 1.75e-9 * np.exp(rng.normal(0, 0.5, n - 1))
    s = 1e-5 * np.exp(rng.normal(0, 0.5, n)) if shear else None
    J = m[:-1] * 100.0 * np.exp(rng.normal(0, 0.5, n)) if rotary else None
    return Beam.from_table(m, f, s, J, dx=26.25)


def two_sprung(beam: Beam) -> Model:
    n = beam.sections
    return Model("made up", beam, (SprungMass.from_spec(2, mass=30.0, f0_cpm=180.0),
                                   SprungMass.from_spec(n - 3, mass=8.0, f0_cpm=420.0)))


# ---- specs and designs ------------------------------------------------------------------------

def test_specs_give_the_values_they_name():
    p = parse_path("sprung_mass[0].f0_cpm", two_sprung(random_beam(1)))
    np.testing.assert_array_equal(parse_spec("100:400:4").grid_values(p), [100.0, 200.0, 300.0, 400.0])
    np.testing.assert_allclose(parse_spec("log:1:1000:4").grid_values(p), [1.0, 10.0, 100.0, 1000.0], rtol=1e-15)
    np.testing.assert_array_equal(parse_spec("3, 1.5,2e2").grid_values(p), [3.0, 1.5, 200.0])
    np.testing.assert_array_equal(parse_spec("7").grid_values(p), [7.0])
    assert parse_spec("5:5:1").grid_values(p).tolist() == [5.0]


@pytest.mark.parametrize("spec, words", [
    ("", "empty spec"), ("1:2:0", "at least 1"), ("1:2:x", "not an integer"), ("log:0:5:3", "> 0"),
    ("1:2:3:4", "start:stop:count"), ("a,b", "not a number"), ("1,,2", "empty item"), ("nan:1:3", "finite"),
    ("1:2:1", "ambiguous"), ("1:2:1000000000000", "more than"),
])
def test_bad_specs_are_refused(spec, words):
    with pytest.raises(ModelError, match=words):
        parse_spec(spec, "sprung_mass[0].mass")


def test_grid_is_the_product_first_path_slowest():
    model = two_sprung(random_beam(1))
    paths = parse_paths(["sprung_mass[0].f0_cpm", "sprung_mass[1].mass"], model)
    d = make_design(paths, [parse_spec("100:300:3"), parse_spec("1,2")])
    assert d.size == 6
    np.testing.assert_array_equal(d.values(), [[100, 1], [100, 2], [200, 1], [200, 2], [300, 1], [300, 2]])
    np.testing.assert_array_equal(d.values(3, 5), [[200, 2], [300, 1]])


def test_lhs_is_a_latin_hypercube_and_reproducible():
    model = two_sprung(random_beam(1))
    paths = parse_paths(["sprung_mass[0].f0_cpm", "sprung_mass[1].mass", "sprung_mass[1].station"], model)
    specs = [parse_spec("100:300"), parse_spec("log:1:100:9"), parse_spec("0:12")]
    d = make_design(paths, specs, "lhs", samples=13, seed=7)
    v = d.values()
    # one sample in each of the 13 equal strata of every coordinate (linear, log, the 13 stations)
    assert sorted(np.floor((v[:, 0] - 100) / 200 * 13).astype(int).tolist()) == list(range(13))
    assert sorted(np.floor(np.log(v[:, 1]) / np.log(100) * 13).astype(int).tolist()) == list(range(13))
    assert sorted(v[:, 2].astype(int).tolist()) == list(range(13))
    np.testing.assert_array_equal(make_design(paths, specs, "lhs", samples=13, seed=7).values(), v)
    assert not np.array_equal(make_design(paths, specs, "lhs", samples=13, seed=8).values(), v)
    with pytest.raises(ModelError, match="samples"):
        make_design(paths, specs, "lhs")
    with pytest.raises(ModelError, match="only for the lhs"):
        make_design(paths, [parse_spec("1,2")] * 3, "grid", samples=4)
    with pytest.raises(ModelError, match="more than"):  # refused before any value is generated
        make_design(paths, [parse_spec("1:2:100000")] * 3)


# ---- model values by path ---------------------------------------------------------------------

def test_paths_set_the_values_they_name():
    beam = random_beam(2)
    model = two_sprung(beam)
    s0 = model.sprung_masses[0]
    w = lambda cpm: cpm * 2 * math.pi / 60  # noqa: E731
    m = apply(model, parse_paths(["sprung_mass[0].f0_cpm"], model), [250.0]).sprung_masses[0]
    assert m.mass == s0.mass and m.K == pytest.approx(w(250.0) ** 2 * s0.mass, rel=1e-15)
    # a new mass keeps the tuning f0 (K scales with it)
    m = apply(model, parse_paths(["sprung_mass[0].mass"], model), [60.0]).sprung_masses[0]
    assert m.mass == 60.0 and m.f0_cpm == pytest.approx(180.0, rel=1e-14)
    # a new station keeps the mass; a fraction is of the new station's mass
    m = apply(model, parse_paths(["sprung_mass[0].station"], model), [5.0]).sprung_masses[0]
    assert (m.station, m.mass) == (5, 30.0)
    m = apply(model, parse_paths(["sprung_mass[0].station", "sprung_mass[0].fraction"], model),
              [5.0, 0.25]).sprung_masses[0]
    assert m.mass == pytest.approx(0.25 * beam.masses[5], rel=1e-15) and m.f0_cpm == pytest.approx(180.0)
    m = apply(model, parse_paths(["sprung_mass[1].K", "sprung_mass[1].mass"], model), [1e4, 2.0]).sprung_masses[1]
    assert (m.K, m.mass) == (1e4, 2.0)
    # damping: 0 is no damper
    d = apply(model, parse_paths(["sprung_mass[1].damping"], model), [40.0])
    assert d.sprung_masses[1].damping == 40.0 and d.damped
    assert apply(d, parse_paths(["sprung_mass[1].damping"], d), [0.0]).sprung_masses[1].damping is None
    assert apply(model, parse_paths(["damping.loss_factor"], model), [0.03]).loss_factor == 0.03
    # station-table columns by a factor
    b = apply(model, parse_paths(["beam.masses*", "beam.shear_flexibility*"], model), [1.1, 0.5]).beam
    np.testing.assert_array_equal(b.masses, beam.masses * 1.1)
    np.testing.assert_array_equal(b.shear_flexibility, beam.shear_flexibility * 0.5)
    np.testing.assert_array_equal(b.bending_flexibility, beam.bending_flexibility)


def test_uniform_beam_paths_lump_the_beam_again():
    model = Model("u", Beam.uniform(525.0, 1.5e10, 3.49, 20), (SprungMass.from_spec(10, mass=40.0, f0_cpm=300),))
    b = apply(model, parse_paths(["beam.EI", "beam.mu"], model), [3e10, 2.0]).beam
    ref = Beam.uniform(525.0, 3e10, 2.0, 20)
    np.testing.assert_array_equal(b.masses, ref.masses)
    np.testing.assert_array_equal(b.bending_flexibility, ref.bending_flexibility)
    assert b.EI == 3e10
    scaled = apply(model, parse_paths(["beam.masses*"], model), [2.0]).beam
    assert scaled.mu is None and scaled.EI is None  # no longer the uniform beam it described


@pytest.mark.parametrize("text, words", [
    ("sprung_mass[0].f0", "did you mean"),
    ("sprung_mass[2].mass", "has 2 sprung mass"),
    ("beam.EI", "station table, not uniform"),
    ("beam.masses", "beam.masses\\*"),
    ("beam.KAG", "unknown path"),
    ("loss_factor", "damping.loss_factor"),
])
def test_unknown_paths_name_the_closest_valid_one(text, words):
    with pytest.raises(ModelError, match=words):
        parse_path(text, two_sprung(random_beam(1)))


def test_conflicting_paths_are_refused():
    model = two_sprung(random_beam(1))
    for pair in (["sprung_mass[0].mass", "sprung_mass[0].fraction"], ["sprung_mass[1].K", "sprung_mass[1].f0_hz"],
                 ["sprung_mass[0].mass", "sprung_mass[0].mass"]):
        with pytest.raises(ModelError):
            parse_paths(pair, model)


@pytest.mark.parametrize("path, value, words", [
    ("sprung_mass[0].station", 13.0, "out of range 0..12"),
    ("sprung_mass[0].mass", -1.0, "positive"),
    ("sprung_mass[0].f0_cpm", 0.0, "positive"),
    ("damping.loss_factor", -0.1, "non-negative"),
    ("beam.masses*", 0.0, "positive"),
])
def test_values_the_model_rejects_name_the_configuration(path, value, words):
    model = two_sprung(random_beam(1))
    with pytest.raises(StudyError, match=rf"configuration 1 \({re.escape(path)} = .*{words}"):
        prepare(model, [(path, [1.0 if "station" not in path else 3.0, value])])


def test_a_station_spec_must_give_integers():
    model = two_sprung(random_beam(1))
    with pytest.raises(StudyError, match="station must be an integer, the spec gives 2.5"):
        prepare(model, [("sprung_mass[0].station", "1:4:3")])



def test_vectorised_sprung_values_equal_apply():
    beam = random_beam(3)
    model = two_sprung(beam)
    paths = parse_paths(["sprung_mass[0].station", "sprung_mass[0].fraction", "sprung_mass[1].f0_hz",
                         "sprung_mass[1].damping"], model)
    rng = np.random.default_rng(0)
    values = np.column_stack([rng.integers(0, 13, 20), rng.uniform(0.1, 2, 20), rng.uniform(1, 9, 20),
                              rng.choice([0.0, 50.0], 20)])
    sp = sprung_arrays(model, beam, paths, values)
    for k in range(20):
        ref = apply(model, paths, values[k]).sprung_masses
        for i, s in enumerate(ref):
            assert (sp.station[k, i], sp.mass[k, i]) == (s.station, pytest.approx(s.mass, rel=1e-15))
            assert sp.K[k, i] == pytest.approx(s.K, rel=1e-14)
            assert sp.damping[k, i] == (s.damping or 0.0)


# ---- the batch against the per-model lumped method ----------------------------------------------

@pytest.mark.parametrize("shear, rotary", [(True, True), (True, False), (False, True), (False, False)])
def test_batch_equals_lumped_modes_on_made_up_beams(shear, rotary):
    """The stacked modal-coordinate eigh against lumped_modes (the SVD of the assembled K = AᵀA),
    two sprung masses moved, re-massed and re-tuned; every mode, node count and added flag."""
    beam = random_beam(4 + 2 * shear + rotary, n=12, shear=shear, rotary=rotary)
    model = two_sprung(beam)
    vary = {"sprung_mass[0].station": "0,3,6,12", "sprung_mass[1].f0_cpm": "log:60:2000:4",
            "sprung_mass[1].mass": "0.5,40"}
    df = study(model, vary)
    paths = parse_paths(list(vary), model)
    for c, g in df.groupby("config"):
        cfg = apply(model, paths, g.iloc[0][list(vary)].to_numpy(dtype=float))
        ref = lumped_modes(cfg.beam, cfg.sprung_masses)
        assert len(ref) == len(g) == g.certified_modes.iloc[0]
        np.testing.assert_allclose(g.frequency_cpm, [m.cpm for m in ref], rtol=1e-9)
        np.testing.assert_allclose(g.sprung_energy_fraction, [m.sprung_energy_fraction for m in ref],
                                   rtol=1e-6, atol=1e-10)
        assert g.nodes.tolist() == [m.nodes if m.nodes is not None else pd_na() for m in ref]
        assert g.added.tolist() == [m.added for m in ref]
        assert g["mode"].tolist() == list(range(1, len(ref) + 1))


@pytest.mark.parametrize("case", ["uniform midship", "random beam"])
def test_one_sprung_mass_closed_form_vectors_equal_lumped_modes(case, monkeypatch):
    """One sprung mass: eigenvalues by eigvalsh, vectors (D − λI)⁻¹v; at midship of a uniform
    beam the antisymmetric modes do not feel the mass (λ = d_j, 0/0): those configurations
    are solved by eigh instead, and every mode still equals the per-model method's."""
    if case == "uniform midship":
        beam = Beam.uniform(525.0, 1.5e10, 3.49, 20)
        vary = {"sprung_mass[0].f0_cpm": "log:30:3000:7", "sprung_mass[0].mass": "1,40,400"}
        station = 10
    else:
        beam = random_beam(13, n=15)
        vary = {"sprung_mass[0].station": "0,4,9,15", "sprung_mass[0].f0_cpm": "log:30:3000:5"}
        station = 3
    model = Model("one", beam, (SprungMass.from_spec(station, mass=40.0, f0_cpm=300.0),))
    import analyzer.mechanics.study.batch as batch

    calls = []
    real = np.linalg.eigh
    monkeypatch.setattr(batch.np.linalg, "eigh", lambda a, *k, **kw: calls.append(a.shape) or real(a, *k, **kw))
    df = study(model, vary)
    if case == "uniform midship":
        assert calls  # the fallback ran
    paths = parse_paths(list(vary), model)
    for c, g in df.groupby("config"):
        cfg = apply(model, paths, g.iloc[0][list(vary)].to_numpy(dtype=float))
        ref = lumped_modes(cfg.beam, cfg.sprung_masses)
        np.testing.assert_allclose(g.frequency_cpm, [m.cpm for m in ref], rtol=1e-9)
        np.testing.assert_allclose(g.sprung_energy_fraction, [m.sprung_energy_fraction for m in ref],
                                   rtol=1e-6, atol=1e-10)
        assert g.nodes.tolist() == [m.nodes if m.nodes is not None else pd_na() for m in ref]
        assert g.added.tolist() == [m.added for m in ref]


def pd_na():
    import pandas as pd

    return pd.NA


def test_max_cpm_cuts_and_certifies():
    model = two_sprung(random_beam(5))
    df = study(model, {"sprung_mass[0].f0_cpm": "100:900:5"}, max_cpm=700)
    paths = parse_paths(["sprung_mass[0].f0_cpm"], model)
    for c, g in df.groupby("config"):
        cfg = apply(model, paths, [g.iloc[0]["sprung_mass[0].f0_cpm"]])
        expected = count_below(assemble(cfg.beam, cfg.sprung_masses), 700 * 2 * math.pi / 60) - 2
        assert len(g) == expected == g.certified_modes.iloc[0]
        assert g.frequency_cpm.max() <= 700


def test_certificate_equals_sylvester_counts():
    """The receptance (Schur-complement) count against the banded inertia of each assembled
    K − ω²M, at many ω, stations shared and not, including ω near f0."""
    beam = random_beam(6)
    basis = BeamBasis.of(beam)
    model = two_sprung(beam)
    paths = parse_paths(["sprung_mass[0].station", "sprung_mass[1].station", "sprung_mass[1].f0_cpm"], model)
    values = np.array([[2, 9, 420.0], [4, 4, 200.0], [0, 12, 1500.0], [7, 3, 90.0]])
    sp = sprung_arrays(model, beam, paths, values)
    for cpm in (30.0, 95.0, 199.9, 400.0, 900.0, 2500.0):
        w = cpm * 2 * math.pi / 60
        truth = np.array([count_below(assemble(beam, sp.sprung_masses(k)), w) for k in range(4)])
        np.testing.assert_array_equal(_certify(basis, sp, w, truth - 2), truth - 2)
        with pytest.raises(Exception, match="incomplete"):
            _certify(basis, sp, w, truth - 1)


def test_node_count_of_many_shapes_equals_count_nodes():
    rng = np.random.default_rng(3)
    y = rng.normal(size=(200, 15)) * np.where(rng.random((200, 15)) < 0.3, 1e-8, 1.0)
    y[5] = 0.0
    scale = np.abs(y).max(axis=1) * rng.choice([1.0, 1e3], 200)
    got = count_nodes_many(y, scale)
    for k in range(200):
        expected = count_nodes(y[k], scale=scale[k]) if np.any(np.abs(y[k]) > 1e-6 * scale[k]) else -1
        assert got[k] == expected


def test_hull_at_rest_mode_has_no_node_count():
    """Two equal sprung masses at one station with one f0: a mode at exactly f0 with the hull at rest."""
    beam = random_beam(7)
    model = Model("pair", beam, (SprungMass.from_spec(5, mass=20.0, f0_cpm=300.0),
                                 SprungMass.from_spec(5, mass=20.0, f0_cpm=300.0)))
    # any two masses with one f0 (a new mass keeps its tuning); another f0: the hull moves
    df = study(model, {"sprung_mass[1].mass": "20,5", "sprung_mass[1].f0_cpm": "300,350"}, max_cpm=400)
    for c in (0, 2):
        g = df[df.config == c]
        at_rest = g[g.nodes.isna()]
        assert len(at_rest) == 1 and at_rest.frequency_cpm.iloc[0] == pytest.approx(300.0, rel=1e-9)
        assert at_rest.added.iloc[0] and at_rest.sprung_energy_fraction.iloc[0] == pytest.approx(1.0, abs=1e-9)
    assert not df[df.config.isin([1, 3])].nodes.isna().any()


# ---- damping --------------------------------------------------------------------------------------

def test_loss_factor_gives_the_closed_form_complex_modes():
    """A hull loss factor on a beam without sprung masses: every stiffness is K(1 + jη), every
    mode keeps its undamped shape and s_r = jω_r·sqrt(1 + jη), so ζ = sin(atan(η)/2) and
    ω_d = ω_r·(1 + η²)^¼·cos(atan(η)/2), by the batch and by the analog."""
    model = Model("loss", gopher_mariner_nonuniform())
    eta = 0.06
    undamped = lumped_modes(model.beam)
    df = study(model, {"damping.loss_factor": [0.0, eta]}, max_cpm=500)
    zeta = math.sin(math.atan(eta) / 2)
    factor = (1 + eta * eta) ** 0.25 * math.cos(math.atan(eta) / 2)
    lossy = df[df.config == 1]
    expected = np.array([m.cpm for m in undamped]) * factor
    expected = expected[expected <= 500]
    np.testing.assert_allclose(lossy.frequency_cpm, expected, rtol=1e-10)
    np.testing.assert_allclose(lossy.zeta, zeta, rtol=1e-9)
    assert lossy.nodes.tolist() == [m.nodes for m in undamped][: len(lossy)]
    plain = df[df.config == 0]
    assert (plain.zeta == 0).all()
    np.testing.assert_allclose(plain.frequency_cpm, [m.cpm for m in undamped if m.cpm <= 500], rtol=1e-9)
    an = solve_modes(replace(model, loss_factor=eta), "analog", max_cpm=500)
    np.testing.assert_allclose([m.cpm for m in an], expected, rtol=1e-9)
    np.testing.assert_allclose([m.damping_ratio for m in an], zeta, rtol=1e-8)


def test_loss_factor_batch_equals_the_complex_modes_one_by_one():
    """Loss-factor configurations go through the undamped batch (s = jω·sqrt(1 + iη)); the
    complex-mode solver of each assembled model (damped.complex_modes) agrees, cut included."""
    model = two_sprung(random_beam(14))
    vary = {"damping.loss_factor": "0,0.01,0.3", "sprung_mass[1].f0_cpm": "150,700"}
    df = study(model, vary, max_cpm=900)
    paths = parse_paths(list(vary), model)
    for c, g in df.groupby("config"):
        cfg = apply(model, paths, g.iloc[0][list(vary)].to_numpy(dtype=float))
        ref = solve_modes(cfg, "lumped", max_cpm=900)
        assert len(ref) == len(g) == g.certified_modes.iloc[0]
        np.testing.assert_allclose(g.frequency_cpm, [m.cpm for m in ref], rtol=1e-9)
        np.testing.assert_allclose(g.zeta, [m.damping_ratio or 0.0 for m in ref], rtol=1e-9, atol=1e-15)
        assert g.nodes.tolist() == [m.nodes if m.nodes is not None else pd_na() for m in ref]
        assert g.added.tolist() == [m.added for m in ref]


def test_damper_study_equals_the_damped_lumped_method():
    """Dampers (batched complex modes in modal coordinates) against the per-model complex modes
    of the assembled K, C, M: frequencies, ζ, shares, node counts, added flags; dampers heavy
    enough to over-damp some modes (left out, counted), with and without a loss factor."""
    import warnings

    from analyzer.mechanics.lumped import overdamped_count

    model = two_sprung(random_beam(8))
    vary = {"sprung_mass[0].damping": "0,200,5000", "sprung_mass[1].damping": "0,30",
            "damping.loss_factor": "0,0.02"}
    df = study(model, vary, max_cpm=900)
    assert "zeta" in df.columns
    paths = parse_paths(list(vary), model)
    over = 0
    for c, g in df.groupby("config"):
        cfg = apply(model, paths, g.iloc[0][list(vary)].to_numpy(dtype=float))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = solve_modes(cfg, "lumped", max_cpm=900)
        over += overdamped_count(cfg.beam, cfg.sprung_masses, cfg.loss_factor)
        assert len(ref) == len(g) == g.certified_modes.iloc[0]
        np.testing.assert_allclose(g.frequency_cpm, [m.cpm for m in ref], rtol=1e-9)
        np.testing.assert_allclose(g.zeta, [m.damping_ratio or 0.0 for m in ref], atol=1e-12, rtol=1e-8)
        np.testing.assert_allclose(g.sprung_energy_fraction, [m.sprung_energy_fraction for m in ref],
                                   rtol=1e-6, atol=1e-10)
        assert g.nodes.tolist() == [m.nodes if m.nodes is not None else pd_na() for m in ref]
        assert g.added.tolist() == [m.added for m in ref]
    assert (df[df.config == 0].zeta == 0).all() and (df[df.config == 11].zeta > 0).any()
    assert over > 0 and df.attrs["study"]["overdamped_modes_left_out"] == over
    assert df.attrs["study"]["cross_check"]["worst_relative_difference"] < 1e-9


# ---- methods and the cross-check --------------------------------------------------------------------

def test_analog_study_equals_lumped_study():
    model = two_sprung(random_beam(9, n=8))
    vary = {"sprung_mass[0].f0_cpm": "150,450", "sprung_mass[1].station": "1,7"}
    a = study(model, vary, method="analog", max_cpm=1500)
    b = study(model, vary, max_cpm=1500)
    assert a.shape == b.shape
    np.testing.assert_allclose(a.frequency_cpm, b.frequency_cpm, rtol=1e-9)
    for col in ("config", "mode", "nodes", "added", "certified_modes"):
        assert a[col].tolist() == b[col].tolist()
    assert a.attrs["study"]["cross_check"]["method"] == "lumped"
    assert b.attrs["study"]["cross_check"]["method"] == "analog"
    assert b.attrs["study"]["cross_check"]["worst_relative_difference"] < 1e-9


def test_the_cross_check_fails_loudly(monkeypatch):
    """An analog that disagrees by 1e-5 on the sample makes the study an error."""
    import analyzer.mechanics.solve as solve_mod

    real = solve_mod.analog_modes

    def off(model, max_cpm=None, drive_station=0):
        return [replace(m, omega=m.omega * (1 + 1e-5)) for m in real(model, max_cpm, drive_station)]

    monkeypatch.setattr(solve_mod, "analog_modes", off)
    with pytest.raises(StudyError, match="cross-check.*1e-05.*cannot be trusted"):
        study(two_sprung(random_beam(10, n=8)), {"sprung_mass[0].f0_cpm": "100:500:4"}, max_cpm=1000)


def test_cross_check_sample_is_seeded_and_at_least_three():
    model = two_sprung(random_beam(11, n=8))
    a = study(model, {"sprung_mass[0].f0_cpm": "100:500:9"}, seed=1).attrs["study"]["cross_check"]
    b = study(model, {"sprung_mass[0].f0_cpm": "100:500:9"}, seed=1).attrs["study"]["cross_check"]
    assert a["configurations"] == b["configurations"] and len(a["configurations"]) == 3
    with pytest.raises(StudyError, match="at least 3"):
        prepare(model, [("sprung_mass[0].f0_cpm", "100:500:9")], cross_check=2)


def test_python_api_on_the_shipped_model():
    df = analyzer.study(str(SPRUNG10), {"sprung_mass[0].f0_cpm": "200:260:4"}, max_cpm=300)
    meta = df.attrs["study"]
    assert meta["model"] == str(SPRUNG10) and meta["method"] == "lumped" and meta["design"] == "grid"
    assert meta["paths"] == ["sprung_mass[0].f0_cpm"] and meta["analyzer_version"] == analyzer.__version__
    assert list(df.columns) == ["config", "sprung_mass[0].f0_cpm", "mode", "frequency_cpm", "nodes", "added",
                                "sprung_energy_fraction", "certified_modes"]
    base = solve_modes(analyzer.load_model(SPRUNG10), "lumped", max_cpm=300)  # f0 = 234 is not on the grid
    assert len(base) == 4 and (df.groupby("config").size() == 4).all()


def test_max_cpm_on_a_natural_frequency_is_an_error():
    """A natural frequency exactly at max_cpm: the edge is ambiguous, said, not guessed."""
    beam = random_beam(12, n=8)
    model = Model("bare", beam)
    top = lumped_modes(beam)[2].cpm
    with pytest.raises(StudyError, match="within round-off"):
        study(model, {"beam.masses*": [1.0]}, max_cpm=top)
    assert len(study(model, {"beam.masses*": [1.0]}, max_cpm=top * (1 + 1e-6))) == 3


def test_given_alpha_is_cross_checked_like_with_like():
    """With the report's rounded α the analog represents a beam 1.32 % more flexible in bending
    (docs/theory.md §7.5 item 5): a lumped study (the beam as given) is checked by the analog
    built with the derived α, an analog study by the lumped model of the represented beam."""
    import warnings

    from analyzer.mechanics.modelfile import loads_model
    from analyzer.mechanics.solve import represented_beam

    text = (MODELS / "gopher_uniform_sprung.toml").read_text().replace("tau = 26.25", "tau = 26.25\nalpha = 3.4e7")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = loads_model(text, "alpha.toml")
    vary = {"sprung_mass[0].f0_cpm": "200,370,450"}
    lumped = study(model, vary, max_cpm=600)
    analog = study(model, vary, max_cpm=600, method="analog")
    for df in (lumped, analog):
        assert df.attrs["study"]["cross_check"]["worst_relative_difference"] < 1e-9
        assert "represents another beam" in df.attrs["study"]["notes"][-1]
    paths = parse_paths(list(vary), model)
    cfg = apply(model, paths, [200.0])
    nominal = lumped_modes(cfg.beam, cfg.sprung_masses, 600)
    represented = lumped_modes(represented_beam(cfg), cfg.sprung_masses, 600)
    np.testing.assert_allclose(lumped[lumped.config == 0].frequency_cpm, [m.cpm for m in nominal], rtol=1e-9)
    np.testing.assert_allclose(analog[analog.config == 0].frequency_cpm, [m.cpm for m in represented], rtol=1e-9)
    assert analog.frequency_cpm.iloc[0] > lumped.frequency_cpm.iloc[0] * 1.005  # bending modes ~0.66 % higher


def test_a_model_too_big_for_the_dense_batch_is_refused():
    """Each configuration is a dense eigenproblem of the massive DOFs: past the limit, a clear
    error before anything is solved; below it, chunks shrink so a chunk stays a few hundred MB."""
    from analyzer.mechanics.study.engine import CHUNK_ENTRIES, STUDY_MAX_DOF

    big = Model("big", Beam.uniform(525.0, 1.5e10, 3.49, STUDY_MAX_DOF), (SprungMass.from_spec(3, mass=5.0, f0_cpm=300),))
    with pytest.raises(StudyError, match=f"at most {STUDY_MAX_DOF}; this model has {STUDY_MAX_DOF + 2}"):
        prepare(big, [("sprung_mass[0].f0_cpm", "100,200")])
    mid = Model("mid", Beam.uniform(525.0, 1.5e10, 3.49, 400), (SprungMass.from_spec(3, mass=5.0, f0_cpm=300),))
    s = prepare(mid, [("sprung_mass[0].f0_cpm", "100,200")])
    assert s.chunk_size == CHUNK_ENTRIES // 402 ** 2


def test_a_study_scratch_file_is_one_the_output_writer_cleans_up(tmp_path):
    """The table streams into a scratch file beside the target, named as the output writer's
    temporary files: one a killed study leaves (its pid gone) is removed by the next commit."""
    import os

    from analyzer.output.atomic import clean_leftovers, is_leftover
    from analyzer.output.study_files import TableWriter

    w = TableWriter(str(tmp_path / "t.csv"), ["config", "frequency_cpm"])
    w.write({"config": np.array([0]), "frequency_cpm": np.array([1.5])})
    (scratch,) = [p for p in tmp_path.iterdir()]
    assert is_leftover(scratch.name) == os.getpid()
    assert clean_leftovers(str(tmp_path)) == []  # a live study's scratch file is left alone
    assert b"".join(w.finish()) == b"config,frequency_cpm\n0,1.5\n"
    w.close()
    assert list(tmp_path.iterdir()) == []
    dead = tmp_path / scratch.name.replace(f"-{os.getpid()}-", "-999999999-")
    dead.write_text("left by a killed study\n")
    assert clean_leftovers(str(tmp_path)) == [dead.name]
