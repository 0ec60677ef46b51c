"""The band-form lumped solver against the dense one (the oracle) and its own certificates."""
import math

import numpy as np
import pytest

import analyzer.mechanics.banded as banded
from analyzer.errors import AnalyzerError
from analyzer.mechanics.banded import assemble_banded, banded_modes, count_below
from analyzer.mechanics.lumped import lumped_modes
from analyzer.mechanics.model import Beam, SprungMass, gopher_mariner_nonuniform
from analyzer.mechanics.refine import refine_beam

EI, MU, L, KAG, RI = 1.5e10, 3.49, 525.0, 3.4e6, 349.0
CPM = 2 * math.pi / 60


def _nonuniform(rotary: bool = True, shear: bool = True) -> Beam:
    base = gopher_mariner_nonuniform(shear=shear)
    rot = None
    if rotary:  # radius of gyration 10 ft over the segment masses
        rot = 100.0 * 0.5 * (base.masses[1:] + base.masses[:-1])
    return Beam.from_table(base.masses, base.bending_flexibility, base.shear_flexibility, rot, length=L)


CASES = {
    "euler-bernoulli": (Beam.uniform(L, EI, MU, 20), ()),
    "eb + rotary + sprung": (Beam.uniform(L, EI, MU, 20, rotary_inertia_per_length=RI),
                             (SprungMass(10, 45.81, 68715.0),)),
    "shear (massless rotations) + sprung": (Beam.uniform(L, EI, MU, 20, KAG=KAG), (SprungMass(10, 45.81, 68715.0),)),
    "timoshenko + 3 sprung": (Beam.uniform(L, EI, MU, 24, KAG=KAG, rotary_inertia_per_length=RI),
                              (SprungMass(12, 45.81, 68715.0), SprungMass(12, 10.0, 1e4), SprungMass(0, 5.0, 1e5))),
    "nonuniform shear + end sprung": (_nonuniform(rotary=False), (SprungMass(20, 20.0, 5e4),)),
    "nonuniform, some J = 0": (Beam.from_table(*(lambda b: (b.masses, b.bending_flexibility, b.shear_flexibility,
                                                             np.where(np.arange(20) % 3 == 0, 0.0, 3e3)))(
        gopher_mariner_nonuniform()), length=L), (SprungMass(7, 9.0, 2e4),)),
    "timoshenko 60 (Lanczos path)": (Beam.uniform(L, EI, MU, 60, KAG=KAG, rotary_inertia_per_length=RI),
                                     (SprungMass(30, 45.81, 68715.0),)),
    "nonuniform 200 (Lanczos path)": (refine_beam(_nonuniform(), 200), (SprungMass(100, 5.0, 3e4),
                                                                        SprungMass(40, 2.0, 1e5))),
}


def _compare(mine, ref, rtol=1e-12, atol_shape=1e-9):
    assert len(mine) == len(ref)
    np.testing.assert_allclose([m.omega for m in mine], [m.omega for m in ref], rtol=rtol)
    for a, b in zip(mine, ref):
        np.testing.assert_allclose(a.shape, b.shape, atol=atol_shape)
        np.testing.assert_allclose(a.sprung, b.sprung, atol=atol_shape * max(1.0, np.abs(b.sprung).max(initial=0)))
        assert a.nodes == b.nodes and a.method == "lumped"


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("max_cpm", [600.0, 3000.0])
def test_equals_dense_solver(name, max_cpm):
    beam, sprung = CASES[name]
    _compare(banded_modes(beam, sprung, max_cpm=max_cpm), lumped_modes(beam, sprung, max_cpm=max_cpm))


@pytest.mark.parametrize("name", ["euler-bernoulli", "timoshenko + 3 sprung", "timoshenko 60 (Lanczos path)"])
def test_whole_spectrum_equals_dense_solver(name):
    beam, sprung = CASES[name]
    _compare(banded_modes(beam, sprung), lumped_modes(beam, sprung), rtol=1e-11)


def test_slices_equal_dense_solver(monkeypatch):
    monkeypatch.setattr(banded, "SLICE_MAX", 5)  # many slices, cut by count bisection
    beam, sprung = CASES["nonuniform 200 (Lanczos path)"]
    _compare(banded_modes(beam, sprung, max_cpm=4000), lumped_modes(beam, sprung, max_cpm=4000))


@pytest.mark.parametrize("name", ["eb + rotary + sprung", "shear (massless rotations) + sprung",
                                  "nonuniform 200 (Lanczos path)"])
def test_count_is_the_dense_count(name):
    beam, sprung = CASES[name]
    system = assemble_banded(beam, sprung)
    dense = np.array([m.omega for m in lumped_modes(beam, sprung)])
    for w in np.concatenate([np.geomspace(0.1, dense[-1] * 1.5, 40), dense * (1 - 1e-9), dense * (1 + 1e-9)]):
        assert count_below(system, w) == 2 + int(np.count_nonzero(dense < w))
    assert count_below(system, math.inf) == system.n_massive == dense.size + 2


@pytest.mark.parametrize("shift", [+1, -1])
def test_a_wrong_count_is_an_error_not_a_silent_answer(monkeypatch, shift):
    beam, sprung = CASES["nonuniform 200 (Lanczos path)"]
    real = banded.count_below
    monkeypatch.setattr(banded, "count_below", lambda s, w: real(s, w) + (shift if w < math.inf else 0))
    with pytest.raises(AnalyzerError, match="inertia count"):
        banded_modes(beam, sprung, max_cpm=1500)


def test_band_is_narrow_and_storage_linear():
    small = assemble_banded(refine_beam(_nonuniform(), 50), (SprungMass(25, 5.0, 3e4),))
    big = assemble_banded(refine_beam(_nonuniform(), 5000), (SprungMass(2500, 5.0, 3e4),))
    assert small.bw == big.bw <= 6
    nnz = lambda s: s.G.nnz + s.M.nnz + s.h_rows.size
    assert nnz(big) / nnz(small) == pytest.approx(100.0, rel=0.03)


def test_many_sections_match_refinement_trend():
    # the same beam at 2,000 and 4,000 sections: frequencies converge as 1/N² (a
    # check that big models are solved consistently, beyond the dense oracle's reach)
    base = _nonuniform()
    sprung = lambda n: (SprungMass(n // 2, 5.0, 3e4),)
    w = {n: np.array([m.omega for m in banded_modes(refine_beam(base, n), sprung(n), max_cpm=700)])
         for n in (1000, 2000, 4000)}
    assert w[1000].size == w[2000].size == w[4000].size
    ratio = (w[2000] - w[1000]) / (w[4000] - w[2000])
    np.testing.assert_allclose(ratio, 4.0, rtol=0.02)


@pytest.mark.parametrize("name", ["euler-bernoulli", "shear (massless rotations) + sprung",
                                  "nonuniform 200 (Lanczos path)"])
def test_band_edges_are_the_dense_extremes(name):
    from analyzer.mechanics.banded import band_edges

    beam, sprung = CASES[name]
    dense = [m.omega for m in lumped_modes(beam, sprung)]
    low, high = band_edges(beam, sprung)
    assert low == pytest.approx(dense[0], rel=1e-12) and high == pytest.approx(dense[-1], rel=1e-12)
    assert band_edges(beam, sprung, omega_max=0.5 * dense[-1]) == (pytest.approx(dense[0], rel=1e-12),
                                                                   0.5 * dense[-1])


def test_refined_uniform_table_is_the_uniform_beam():
    for kw in ({}, {"KAG": KAG}, {"KAG": KAG, "rotary_inertia_per_length": RI}):
        coarse = Beam.uniform(L, EI, MU, 20, **kw)
        table = Beam.from_table(coarse.masses, coarse.bending_flexibility, coarse.shear_flexibility,
                                coarse.rotary_inertia, length=L)
        fine, ref = refine_beam(table, 137), Beam.uniform(L, EI, MU, 137, **kw)
        np.testing.assert_allclose(fine.masses, ref.masses, rtol=1e-13)
        np.testing.assert_allclose(fine.bending_flexibility, ref.bending_flexibility, rtol=1e-13)
        for a, b in ((fine.shear_flexibility, ref.shear_flexibility), (fine.rotary_inertia, ref.rotary_inertia)):
            assert (a is None) == (b is None)
            if a is not None:
                np.testing.assert_allclose(a, b, rtol=1e-13)


def test_refined_table_at_its_own_size_is_the_table():
    table = _nonuniform()
    same = refine_beam(table, table.sections)
    for a, b in ((same.masses, table.masses), (same.bending_flexibility, table.bending_flexibility),
                 (same.shear_flexibility, table.shear_flexibility), (same.rotary_inertia, table.rotary_inertia)):
        np.testing.assert_allclose(a, b, rtol=1e-15)


@pytest.mark.parametrize("name", ["eb + rotary + sprung", "timoshenko + 3 sprung", "nonuniform 200 (Lanczos path)"])
def test_first_n_modes_and_energy_shares_equal_the_dense_solver(name):
    beam, sprung = CASES[name]
    dense = lumped_modes(beam, sprung)
    for n in (1, 7, 30):
        mine = banded_modes(beam, sprung, n_modes=n)
        _compare(mine, dense[:n])
        np.testing.assert_allclose([m.sprung_energy_fraction for m in mine],
                                   [m.sprung_energy_fraction for m in dense[:n]], atol=1e-12)


@pytest.mark.parametrize("name", ["eb + rotary + sprung", "shear (massless rotations) + sprung",
                                  "nonuniform 200 (Lanczos path)"])
def test_inertia_is_certain_away_from_eigenvalues_only(name):
    from analyzer.mechanics.bandform import count_resolution, inertia

    beam, sprung = CASES[name]
    system = assemble_banded(beam, sprung)
    dense = np.array([m.omega for m in lumped_modes(beam, sprung)])
    top = dense[-1] * 1.01
    between = np.sqrt(dense[:-1] * dense[1:])
    for w in between[::5]:
        assert inertia(system, w, top) == (2 + int(np.count_nonzero(dense < w)), True)
    for w in dense[::7]:  # on an eigenvalue (to its rounding) the count cannot be sure
        assert inertia(system, w * (1 + 0.1 * count_resolution(w, top)), top)[1] is False


@pytest.mark.parametrize("name", ["euler-bernoulli", "shear (massless rotations) + sprung", "timoshenko + 3 sprung"])
def test_point_receptance_is_the_dense_solve(name):
    from analyzer.mechanics.bandform import point_receptance
    from analyzer.mechanics.lumped import assemble

    beam, sprung = CASES[name]
    dense = assemble(beam, sprung)
    system = assemble_banded(beam, sprung)
    w = np.array([3.0, 17.0, 41.0, 77.0])
    for st in (0, 5, beam.sections // 2):
        e = np.zeros(dense.n_dof)
        e[dense.y[st]] = 1.0
        ref = [np.linalg.solve(dense.K - x * x * dense.M, e)[dense.y[st]] for x in w]
        np.testing.assert_allclose(point_receptance(system, st, w), ref, rtol=1e-9)
