"""The lumped K − ω²M model: structure, agreement with eigh, convergence to exact theory."""
import numpy as np
import pytest
import scipy.linalg as sla

from analyzer.mechanics.exact import free_free_omegas
from analyzer.mechanics.lumped import assemble, condensed, lumped_frequencies_and_vectors, lumped_modes
from analyzer.mechanics.model import Beam, SprungMass, gopher_mariner_nonuniform, gopher_mariner_uniform
from analyzer.mechanics.modes import count_nodes, normalise

EI, MU, L = 1.5e10, 3.49, 525.0

CASES = {
    "uniform": (gopher_mariner_uniform(), ()),
    "uniform_sprung": (gopher_mariner_uniform(), (SprungMass.from_spec(10, mass=45.81, f0_cpm=370),)),
    "nonuniform": (gopher_mariner_nonuniform(), ()),
    "nonuniform_two_sprung": (gopher_mariner_nonuniform(), (SprungMass.from_spec(10, mass=9.161, f0_cpm=234),
                                                            SprungMass.from_spec(3, mass=5.0, K=2e4))),
    "shear_rotary": (Beam.uniform(L, EI, MU, 20, KAG=3e6, rotary_inertia_per_length=MU * 150.0), ()),
    "bending_rotary_sprung": (Beam.uniform(L, EI, MU, 20, rotary_inertia_per_length=MU * 150.0),
                              (SprungMass.from_spec(0, mass=10.0, f0_cpm=200),)),
    "partial_rotary": (Beam.from_table(gopher_mariner_nonuniform().masses,
                                       gopher_mariner_nonuniform().bending_flexibility,
                                       gopher_mariner_nonuniform().shear_flexibility,
                                       np.r_[np.zeros(10), np.full(10, 3e4)], dx=26.25), ()),
}


@pytest.mark.parametrize("name", CASES)
def test_stiffness_symmetric_psd_with_two_rigid_modes(name):
    beam, sprung = CASES[name]
    sysm = assemble(beam, sprung)
    K = sysm.K
    np.testing.assert_allclose(K, K.T, atol=0)
    A_eff, M_mm, keep = condensed(sysm)
    Ke = A_eff.T @ A_eff
    ev = sla.eigvalsh(Ke, M_mm)
    assert ev.min() > -1e-9 * ev.max()
    # exactly two zero eigenvalues: the rigid-body modes
    assert np.count_nonzero(np.abs(ev) < 1e-8 * ev.max()) == 2
    # the rigid motions are in the null space of K
    x = beam.x
    q = np.zeros(sysm.n_dof)
    q[sysm.y] = 1.0 + 0.01 * x
    q[sysm.theta] = 0.01
    q[sysm.z] = [1.0 + 0.01 * x[s.station] for s in sprung]
    assert np.abs(sysm.A @ q).max() < 1e-9 * np.abs(sysm.A).max()


@pytest.mark.parametrize("name", CASES)
def test_svd_frequencies_equal_eigh(name):
    beam, sprung = CASES[name]
    sysm = assemble(beam, sprung)
    A_eff, M_mm, _ = condensed(sysm)
    ev = sla.eigh(A_eff.T @ A_eff, M_mm, eigvals_only=True)
    w_eigh = np.sqrt(ev[2:])
    w = np.array([m.omega for m in lumped_modes(beam, sprung)])
    assert w.size == w_eigh.size
    np.testing.assert_allclose(w, w_eigh, rtol=1e-9)


@pytest.mark.parametrize("name", CASES)
def test_modes_satisfy_the_eigenproblem_and_normalisation(name):
    beam, sprung = CASES[name]
    modes = lumped_modes(beam, sprung)
    sysm = assemble(beam, sprung)
    omega, vec = lumped_frequencies_and_vectors(sysm)
    K, M = sysm.K, sysm.M
    for j, m in enumerate(modes[:8]):
        assert np.max(np.abs(m.shape)) == pytest.approx(1.0)
        first = np.flatnonzero(np.abs(m.shape) > 1e-3)[0]
        assert m.shape[first] > 0
        assert m.nodes == count_nodes(m.shape)
        assert m.cpm == pytest.approx(60 * m.hz) and m.hz == pytest.approx(m.omega / (2 * np.pi))
        q = vec[:, j]
        # the full vector (massless rotations recovered) solves K q = ω² M q
        r = K @ q - omega[j] ** 2 * (M @ q)
        assert np.abs(r).max() < 1e-7 * np.abs(K @ q).max()
        scale = q[sysm.y][np.argmax(np.abs(q[sysm.y]))]
        np.testing.assert_allclose(np.abs(m.shape), np.abs(q[sysm.y] / scale), atol=1e-12)
        np.testing.assert_allclose(np.abs(m.sprung), np.abs(q[sysm.z] / scale), atol=1e-12)


def test_bare_uniform_mode_count_and_nodes():
    modes = lumped_modes(gopher_mariner_uniform())
    assert len(modes) == 19
    assert [m.nodes for m in modes[:6]] == [2, 3, 4, 5, 6, 7]
    # symmetric beam: odd modes symmetric, even modes antisymmetric
    for i, m in enumerate(modes[:6]):
        sign = 1 if i % 2 == 0 else -1
        np.testing.assert_allclose(m.shape[::-1], sign * m.shape, atol=1e-9)


def test_max_cpm_filters():
    modes = lumped_modes(gopher_mariner_uniform(), max_cpm=300)
    assert [round(m.cpm) for m in modes] == [50, 137, 264]


def test_convergence_to_exact_is_second_order():
    exact = free_free_omegas(EI, MU, L, 4)
    errs = []
    for n in (20, 80, 320):
        w = np.array([m.omega for m in lumped_modes(Beam.uniform(L, EI, MU, n))[:4]])
        errs.append(np.abs(w / exact - 1))
    errs = np.array(errs)
    assert np.all(errs[0] < 0.06) and np.all(errs[2] < 3e-4)
    ratios = errs[:-1] / errs[1:]
    # error ∝ 1/N²: a factor 16 per 4× N
    np.testing.assert_allclose(ratios, 16.0, rtol=0.05)
    assert np.all(np.abs(ratios[1] - 16.0) < 0.1)


def test_stiff_shear_tends_to_bending_only():
    bare = np.array([m.omega for m in lumped_modes(gopher_mariner_uniform())[:6]])
    stiff = np.array([m.omega for m in lumped_modes(Beam.uniform(L, EI, MU, 20, KAG=1e15))[:6]])
    np.testing.assert_allclose(stiff, bare, rtol=1e-6)
    soft = np.array([m.omega for m in lumped_modes(Beam.uniform(L, EI, MU, 20, KAG=3e6))[:6]])
    assert np.all(soft < bare)


def test_rotary_inertia_lowers_frequencies():
    bare = np.array([m.omega for m in lumped_modes(gopher_mariner_uniform())[:6]])
    rot = np.array([m.omega for m in lumped_modes(Beam.uniform(L, EI, MU, 20, rotary_inertia_per_length=MU * 150))[:6]])
    assert np.all(rot < bare)


def test_normalise_sign_rule():
    y, z = normalise(np.array([-1e-5, -2.0, 1.0]), np.array([4.0]))
    np.testing.assert_allclose(y, [5e-6, 1.0, -0.5])
    np.testing.assert_allclose(z, [-2.0])
    assert count_nodes(np.array([1.0, 0.5, 1e-14, -0.5, -1.0, 0.2])) == 2
