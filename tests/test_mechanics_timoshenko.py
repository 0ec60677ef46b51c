"""Exact Timoshenko theory (analyzer.mechanics.timoshenko, .continuous) against independent solutions.

References, none of them from the module under test:

- closed-form fundamental solutions e^{sx} of the Timoshenko equations (s from the
  characteristic quartic), written out here: element dynamic stiffness, the
  clamped-clamped frequency determinant, and a transfer-matrix solution of the
  free-free beam with sprung masses (field matrices and the sprung mass's point
  matrix, meeting at the attachment);
- the free-free frequency equations of the bare beam split into symmetric and
  antisymmetric modes, below and above the cut-off (derived by hand, closed form);
- Euler–Bernoulli: analyzer.mechanics.exact (closed-form element, Equation 3);
- the static Timoshenko element stiffness (textbook closed form);
- the lumped model (analyzer.mechanics.lumped), Richardson-extrapolated.
"""
import math

import numpy as np
import pytest
import scipy.optimize as so

from analyzer.errors import ModelError
from analyzer.mechanics.exact import (
    Attachment as EBAttachment, element_dynamic_stiffness as eb_element, equation3_frequencies, exact_modes,
    free_free_omegas,
)
from analyzer.mechanics.lumped import lumped_modes
from analyzer.mechanics.model import Beam, Model, SprungMass
from analyzer.mechanics.continuous import timoshenko_model_modes, timoshenko_modes
from analyzer.mechanics.timoshenko import Attachment, TimoshenkoBeam, _Mesh, clamped_count, element, piece_length

# the beam: GOPHER MARINER midship section with shear and rotary inertia
EI, MU, L, KAG, RI = 1.5e10, 3.49, 525.0, 3.4e6, 349.0
CPM = 2 * math.pi / 60
BEAM = TimoshenkoBeam(EI, MU, L, KAG=KAG, rotary_inertia=RI)


# ---------------------------------------------------------------------------
# independent closed-form machinery
# ---------------------------------------------------------------------------
def _exponents(w, EI_, mu, KAG_, rI):
    """The four s of w = e^{sx}: EI·KAG·s⁴ + ω²(EI·μ + ρI·KAG)s² + μω²(ρIω² − KAG) = 0."""
    w2 = w * w
    p = np.roots([EI_ * KAG_, w2 * (EI_ * mu + rI * KAG_), mu * w2 * (rI * w2 - KAG_)]).astype(complex)
    r = np.sqrt(p)
    return np.array([r[0], -r[0], r[1], -r[1]])


def _basis(s, x, w, EI_, mu, KAG_):
    """State (w, ψ, V, M) of the solutions e^{s x} at x: columns [4, 4] (complex)."""
    g = s + mu * w * w / (KAG_ * s)  # ψ = g·w for w = e^{sx}
    e = np.exp(s * x)
    return np.array([e, g * e, KAG_ * (s - g) * e, EI_ * g * s * e])


def _transfer(x, w, EI_=EI, mu=MU, KAG_=KAG, rI=RI):
    s = _exponents(w, EI_, mu, KAG_, rI)
    return (_basis(s, x, w, EI_, mu, KAG_) @ np.linalg.inv(_basis(s, 0.0, w, EI_, mu, KAG_))).real


def _dsm_closed_form(Le, w, EI_=EI, mu=MU, KAG_=KAG, rI=RI):
    """Dynamic stiffness of (w1, ψ1, w2, ψ2) from the fundamental solutions, D = F·B⁻¹."""
    s = _exponents(w, EI_, mu, KAG_, rI)
    u0, u1 = _basis(s, 0.0, w, EI_, mu, KAG_), _basis(s, Le, w, EI_, mu, KAG_)
    B = np.vstack([u0[:2], u1[:2]])
    F = np.vstack([-u0[2:], u1[2:]])  # (−V, −M) at the start, (V, M) at the end
    return (F @ np.linalg.inv(B)).real


def _sign_change_roots(f, lo, hi, n):
    ws = np.linspace(lo, hi, n + 1)[1:-1]
    v = np.array([f(x) for x in ws])
    idx = np.flatnonzero(np.sign(v[:-1]) != np.sign(v[1:]))
    return [so.brentq(f, ws[i], ws[i + 1], xtol=1e-13, rtol=1e-15) for i in idx]


def _clamped_roots(Le, wmax, n=6000, EI_=EI, mu=MU, KAG_=KAG, rI=RI):
    """Clamped-clamped frequencies of an element below wmax: det of T(L)'s (w, ψ)←(V, M) block."""
    wc = math.sqrt(KAG_ / rI)

    def f(w):
        T = _transfer(Le, w, EI_, mu, KAG_, rI)
        return np.linalg.det(T[:2, 2:]) / np.abs(T[:2, 2:]).max() ** 2

    out = []
    for lo, hi in ((0.0, min(wc, wmax)), (wc, wmax)):  # the basis degenerates at ω_c
        if hi > lo:
            out += _sign_change_roots(f, lo, hi, n)
    return np.sort(out)


def _free_free_roots(wmax, grid=20000, EI_=EI, mu=MU, KAG_=KAG, rI=RI, length=L):
    """Bare free-free beam by its closed-form symmetric / antisymmetric frequency equations.

    Half-length h from midspan, free end (V = M = 0) at x = h. Below the cut-off the
    exponents are ±α, ±iβ; above it ±iα', ±iβ. Symmetric: w = A·cosh αx + C·cos βx,
    antisymmetric: w = B·sinh αx + D·sin βx (and their trigonometric forms above).
    """
    h = length / 2
    wc = math.sqrt(KAG_ / rI)

    def ab(w):
        w2 = w * w
        B = w2 * (mu / KAG_ + rI / EI_)
        C = mu * w2 * (rI * w2 - KAG_) / (EI_ * KAG_)
        disc = math.sqrt(B * B - 4 * C)
        return (-B + disc) / 2, math.sqrt((B + disc) / 2)

    def fs(w):
        pp, be = ab(w)
        gb = be - mu * w * w / (KAG_ * be)
        if pp > 0:
            al = math.sqrt(pp)
            ga = al + mu * w * w / (KAG_ * al)
            return ga * al * math.sin(be * h) / be + gb * be * math.cos(be * h) * math.tanh(al * h) / al
        ap = math.sqrt(-pp)
        ha = mu * w * w / (KAG_ * ap) - ap
        return ha * ap * math.cos(ap * h) * math.sin(be * h) / be + gb * be * math.cos(be * h) * math.sin(ap * h) / ap

    def fa(w):
        pp, be = ab(w)
        gb = be - mu * w * w / (KAG_ * be)
        if pp > 0:
            al = math.sqrt(pp)
            ga = al + mu * w * w / (KAG_ * al)
            return -ga * al * math.tanh(al * h) * math.cos(be * h) / be + gb * be * math.sin(be * h) / al
        ap = math.sqrt(-pp)
        ha = mu * w * w / (KAG_ * ap) - ap
        return ha * ap * math.sin(ap * h) * math.cos(be * h) / be + gb * be * math.sin(be * h) * math.cos(ap * h) / ap

    out = []
    for lo, hi in ((0.0, min(wc, wmax)), (wc, wmax)):
        if hi > lo:
            out += _sign_change_roots(fs, lo, hi, grid) + _sign_change_roots(fa, lo, hi, grid)
    return np.sort(out)


def _sprung_roots(atts, wmax, grid=2500):
    """Free-free beam with sprung masses by transfer matrices (field + point matrices).

    u = (w, ψ, V, M); a sprung mass (m, K) at b is the point matrix V⁺ = V⁻ − m_e·ω²·w,
    m_e = m·K/(K − mω²). Free ends: u(0) = (w0, ψ0, 0, 0), u(L) = (wL, ψL, 0, 0); the
    left and right solutions meet at the middle attachment. The determinant is
    multiplied by Π(K − mω²) (no poles). Below the cut-off only.
    """
    atts = sorted(atts, key=lambda a: a.x)
    xs = [0.0] + [a.x for a in atts] + [L]

    def point(w, a):
        P = np.eye(4)
        P[2, 0] = -a.mass * a.K * w * w / (a.K - a.mass * w * w)
        return P

    def f(w):
        k = len(atts) // 2  # meet at attachment k
        left = np.eye(4)
        for i in range(k + 1):
            left = _transfer(xs[i + 1] - xs[i], w) @ left
            if i < k:
                left = point(w, atts[i]) @ left
        left = point(w, atts[k]) @ left  # state just right of attachment k
        right = np.eye(4)  # maps u(L) back to just right of attachment k (T(−d) = T(d)⁻¹)
        for i in range(len(atts), k, -1):
            right = _transfer(xs[i] - xs[i + 1], w) @ right
            if i - 1 > k:
                right = np.linalg.inv(point(w, atts[i - 1])) @ right
        Mx = np.hstack([left[:, :2], -right[:, :2]])
        Mx = Mx / np.abs(Mx).max(axis=0)
        return np.linalg.det(Mx) * np.prod([a.K - a.mass * w * w for a in atts])

    return np.array(_sign_change_roots(f, 0.05, wmax, grid))


# ---------------------------------------------------------------------------
# element level
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("w", [0.5, 5.0, 40.0, 98.0, 99.5, 150.0, 300.0])
def test_element_stiffness_equals_fundamental_solutions(w):
    # both spectra (ω_c = 98.7 rad/s); lengths short enough for the closed form's basis
    for Le in (5.0, 26.25, 60.0):
        D, j0 = element(BEAM, Le, w)
        Dc = _dsm_closed_form(Le, w)
        scale = np.array([1.0, 1.0 / Le, 1.0, 1.0 / Le])  # compare in balanced units
        np.testing.assert_allclose(D / scale[:, None] / scale[None, :], Dc / scale[:, None] / scale[None, :],
                                   rtol=0, atol=2e-8 * np.abs(Dc / scale[:, None] / scale[None, :]).max())
        np.testing.assert_allclose(D, D.T, rtol=1e-12, atol=1e-14 * np.abs(D).max())


def test_element_static_limit_is_the_timoshenko_stiffness():
    Le = 40.0
    phi = 12 * EI / (KAG * Le**2)
    k = EI / (Le**3 * (1 + phi))
    ref = k * np.array([[12, 6 * Le, -12, 6 * Le],
                        [6 * Le, (4 + phi) * Le**2, -6 * Le, (2 - phi) * Le**2],
                        [-12, -6 * Le, 12, -6 * Le],
                        [6 * Le, (2 - phi) * Le**2, -6 * Le, (4 + phi) * Le**2]])
    D, j0 = element(BEAM, Le, 0.0)
    np.testing.assert_allclose(D, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    assert j0 == 0


@pytest.mark.parametrize("Le", [26.25, 131.25, 525.0])
@pytest.mark.parametrize("w", [0.7, 5.0, 33.0, 90.0, 160.0])
def test_element_reduces_to_euler_bernoulli_at_any_length(Le, w):
    # long elements are cut into pieces and condensed: still the closed-form EB element
    eb = TimoshenkoBeam(EI, MU, L)
    D, _ = element(eb, Le, w)
    ref = eb_element(EI, MU, Le, w)
    scale = np.array([1.0, 1.0 / Le, 1.0, 1.0 / Le])
    np.testing.assert_allclose(D / np.outer(scale, scale), ref / np.outer(scale, scale), rtol=0,
                               atol=1e-9 * np.abs(ref / np.outer(scale, scale)).max())


@pytest.mark.parametrize("Le", [26.25, 80.0, 200.0])
def test_clamped_count_counts_clamped_clamped_frequencies_in_both_spectra(Le):
    wmax = 3000 * CPM  # ω_c = 942.5 cpm: both spectra
    roots = _clamped_roots(Le, wmax, n=3000 if Le < 100 else 6000)
    assert roots.size >= (1 if Le < 100 else 4)
    probes = np.concatenate([np.linspace(1.0, wmax, 157), roots * (1 - 1e-7), roots * (1 + 1e-7),
                             [BEAM.cutoff_omega * (1 - 1e-9), BEAM.cutoff_omega * (1 + 1e-9)]])
    for w in probes:
        assert clamped_count(BEAM, Le, w) == int(np.count_nonzero(roots < w)), (Le, w)


@pytest.mark.parametrize("w", [3.0, 30.0, 98.0, 120.0, 400.0])
def test_piece_length_has_no_clamped_frequency_below(w):
    for beam in (BEAM, TimoshenkoBeam(EI, MU, L), TimoshenkoBeam(EI, MU, L, KAG=KAG),
                 TimoshenkoBeam(EI, MU, L, KAG=3e5, rotary_inertia=5000.0)):
        h = piece_length(beam, w)
        kag = beam.KAG if beam.KAG is not None else 1e14
        ri = beam.rotary_inertia if beam.rotary_inertia > 0 else 1e-9
        first = _clamped_roots(h, 1.2 * w, n=400, KAG_=kag, rI=ri)
        assert first.size == 0 or first[0] > w


# ---------------------------------------------------------------------------
# free-free beam
# ---------------------------------------------------------------------------
def test_bare_beam_both_spectra_against_closed_form():
    wmax = 3000 * CPM
    ref = _free_free_roots(wmax, grid=6000)
    modes = timoshenko_modes(BEAM, omega_max=wmax)
    assert len(modes) == ref.size == 60
    np.testing.assert_allclose([m.omega for m in modes], ref, rtol=1e-12)
    above = [m for m in modes if m.omega > BEAM.cutoff_omega]
    assert len(above) > 10  # the second spectrum is in there


def test_count_is_monotone_across_the_cutoff():
    mesh = _Mesh(BEAM, [], np.zeros(0))
    wc = BEAM.cutoff_omega
    counts = [mesh.count(wc * f) for f in (1 - 1e-6, 1 - 1e-12, 1.0, 1 + 1e-12, 1 + 1e-6)]
    assert counts == sorted(counts)
    ref = _free_free_roots(wc * 1.01)
    assert counts[0] - 2 == np.count_nonzero(ref < wc * (1 - 1e-6))


def test_euler_bernoulli_limit_equals_exact_module():
    eb = TimoshenkoBeam(EI, MU, L)
    modes = timoshenko_modes(eb, n_modes=10)
    np.testing.assert_allclose([m.omega for m in modes], free_free_omegas(EI, MU, L, 10), rtol=1e-13)
    att = [(262.5, 45.81, 68715.0), (100.0, 20.0, 5e4)]
    mine = timoshenko_modes(eb, [Attachment(*a) for a in att], n_modes=10)
    ref = exact_modes(EI, MU, L, [EBAttachment(*a) for a in att], n_modes=10)
    np.testing.assert_allclose([m.omega for m in mine], [m.omega for m in ref], rtol=5e-12)
    for a, b in zip(mine, ref):
        np.testing.assert_allclose(a.shape, b.shape, atol=1e-9)
        np.testing.assert_allclose(a.sprung, b.sprung, atol=1e-9)
        assert a.nodes == b.nodes
    for b_, m_, K_ in ((262.5, 45.81, 68715.0), (0.0, 20.0, 5e3), (400.0, 200.0, 7.9e5)):
        eq3 = equation3_frequencies(EI, MU, L, b_, m_, K_, 8)
        mine = timoshenko_modes(eb, [Attachment(b_, m_, K_)], n_modes=8)
        np.testing.assert_allclose([m.omega for m in mine], eq3, rtol=1e-13)


def test_tends_to_euler_bernoulli_as_shear_and_rotary_inertia_vanish():
    ref = free_free_omegas(EI, MU, L, 6)
    prev = None
    for scale in (1e2, 1e4, 1e6):
        beam = TimoshenkoBeam(EI, MU, L, KAG=KAG * scale, rotary_inertia=RI / scale)
        err = np.max(np.abs(np.array([m.omega for m in timoshenko_modes(beam, n_modes=6)]) / ref - 1))
        if prev is not None:
            assert err < prev / 50  # first order in the shear flexibility and in ρI
        prev = err
    assert prev < 1e-5


@pytest.mark.parametrize("atts", [
    [(262.5, 45.81, 68715.0)],
    [(131.25, 30.0, 2.0e5), (420.0, 80.0, 3.0e4)],
    [(0.0, 20.0, 1.0e4)],
    [(262.5, 45.81, 68715.0), (262.5, 10.0, 1.0e4), (525.0, 5.0, 2.0e5)],  # two at one station, one at an end
])
def test_sprung_masses_against_transfer_matrices(atts):
    wmax = 600 * CPM  # below the cut-off
    ref = _sprung_roots([Attachment(*a) for a in atts], wmax)
    modes = timoshenko_modes(BEAM, [Attachment(*a) for a in atts], omega_max=wmax)
    assert len(modes) == ref.size
    np.testing.assert_allclose([m.omega for m in modes], ref, rtol=1e-10)


def test_shapes_against_transfer_matrices():
    atts = [Attachment(262.5, 45.81, 68715.0)]
    x = np.linspace(0, L, 21)
    for m in timoshenko_modes(BEAM, atts, n_modes=4, sample_x=x):
        w = m.omega
        T1 = _transfer(262.5, w)
        # free start (w0, ψ0, 0, 0): V(L) = M(L) = 0 fixes the direction of (w0, ψ0)
        P = np.eye(4)
        P[2, 0] = -45.81 * 68715.0 * w * w / (68715.0 - 45.81 * w * w)
        T = _transfer(L - 262.5, w) @ P @ T1
        _, _, vt = np.linalg.svd(T[2:, :2])
        u0 = np.concatenate([vt[-1], [0, 0]])
        ys = [(_transfer(xi, w) @ u0)[0] if xi <= 262.5 else (_transfer(xi - 262.5, w) @ P @ T1 @ u0)[0]
              for xi in x]
        ys = np.array(ys) / ys[int(np.argmax(np.abs(ys)))]
        ys *= np.sign(ys[0])
        np.testing.assert_allclose(m.shape, ys, atol=1e-8)


# ---------------------------------------------------------------------------
# the lumped model converges to it as 1/N²
# ---------------------------------------------------------------------------
def test_lumped_model_converges_as_one_over_n_squared():
    exact = np.array([m.omega for m in timoshenko_modes(BEAM, n_modes=6)])
    err = {}
    for n in (20, 40, 80):
        lm = lumped_modes(Beam.uniform(L, EI, MU, n, KAG=KAG, rotary_inertia_per_length=RI))
        err[n] = np.array([m.omega for m in lm[:6]]) / exact - 1
    # the measurement: 20 sections are -0.9 % (mode 1) to -5.9 % (mode 6) off
    assert err[20][0] == pytest.approx(-0.0089, abs=5e-5)
    assert err[20][5] == pytest.approx(-0.0587, abs=5e-5)
    ratio = err[40] / err[80]
    np.testing.assert_allclose(ratio, 4.0, rtol=0.005)
    # measured constants of e ≈ C/N², C = −3.58 (mode 1) ... −23.9 (mode 6)
    np.testing.assert_allclose(err[80] * 80**2, [-3.58, -6.64, -9.92, -13.85, -18.47, -23.87], rtol=2e-3)


def test_richardson_lumped_with_sprung_mass_agrees():
    model_att = [(10, 45.81, 68715.0)]
    exact = np.array([m.omega for m in timoshenko_modes(
        BEAM, [Attachment(st * L / 20, m, K) for st, m, K in model_att], n_modes=5)])
    vals = {}
    for n in (40, 80):
        beam = Beam.uniform(L, EI, MU, n, KAG=KAG, rotary_inertia_per_length=RI)
        sp = [SprungMass(st * n // 20, m, K) for st, m, K in model_att]
        vals[n] = np.array([m.omega for m in lumped_modes(beam, sp)[:5]])
    rich = (4 * vals[80] - vals[40]) / 3
    np.testing.assert_allclose(rich, exact, rtol=2e-5)
    assert np.max(np.abs(vals[80] / exact - 1)) > 1e-4  # the extrapolation did the work


# ---------------------------------------------------------------------------
# the model entry point
# ---------------------------------------------------------------------------
def _model(sections=20, damping=None, **kw):
    beam = Beam.uniform(L, EI, MU, sections, **kw)
    return Model("t", beam, (SprungMass(10 * sections // 20, 45.81, 68715.0, damping=damping),))


def test_model_modes_accept_shear_and_rotary_inertia():
    modes = timoshenko_model_modes(_model(KAG=KAG, rotary_inertia_per_length=RI), max_cpm=600)
    ref = _sprung_roots([Attachment(262.5, 45.81, 68715.0)], 600 * CPM)
    np.testing.assert_allclose([m.omega for m in modes], ref, rtol=1e-10)
    assert all(m.shape.size == 21 and m.sprung.size == 1 and m.method == "exact" for m in modes)
    # default: as many modes as the lumped model (massive DOFs less the rigid pair)
    n = len(timoshenko_model_modes(_model(sections=6, KAG=KAG, rotary_inertia_per_length=RI)))
    assert n == len(lumped_modes(Beam.uniform(L, EI, MU, 6, KAG=KAG, rotary_inertia_per_length=RI),
                                 [SprungMass(3, 45.81, 68715.0)]))


def test_model_modes_refuse_what_they_do_not_cover():
    with pytest.raises(ModelError, match="damping"):
        timoshenko_model_modes(_model(damping=10.0, KAG=KAG), max_cpm=300)
    table = Beam.from_table([1.0, 2.0, 2.0, 1.0], [1e-9, 1e-9], [1e-6] * 3, length=30.0)
    with pytest.raises(ModelError, match="uniform"):
        timoshenko_model_modes(Model("t", table), max_cpm=300)


def test_invalid_beam_parameters():
    with pytest.raises(ModelError, match="EI"):
        TimoshenkoBeam(-1.0, MU, L)
    with pytest.raises(ModelError, match="KAG"):
        TimoshenkoBeam(EI, MU, L, KAG=0.0)
    with pytest.raises(ModelError, match="rotary_inertia"):
        TimoshenkoBeam(EI, MU, L, rotary_inertia=-1.0)
    with pytest.raises(ModelError, match="outside"):
        timoshenko_modes(BEAM, [Attachment(600.0, 1.0, 1.0)], n_modes=2)


def test_fine_lumped_models_converge_to_it_in_both_spectra():
    # the band solver reaches N where the dense one cannot: N²·error settles to the
    # constants measured above, also for the modes around and above the cut-off
    from analyzer.mechanics.banded import banded_modes

    wmax = 1000 * CPM
    exact = np.array([m.omega for m in timoshenko_modes(BEAM, omega_max=wmax)])
    assert exact.size == 18 and exact[-2] > BEAM.cutoff_omega
    err = {}
    for n in (640, 1280):
        lm = banded_modes(Beam.uniform(L, EI, MU, n, KAG=KAG, rotary_inertia_per_length=RI), max_cpm=1100)
        err[n] = np.array([m.omega for m in lm[:exact.size]]) / exact - 1
    np.testing.assert_allclose(err[640] / err[1280], 4.0, rtol=2e-3)
    np.testing.assert_allclose(err[1280][:6] * 1280**2, [-3.5806, -6.6414, -9.9215, -13.8512, -18.4762, -23.8835],
                               rtol=1e-4)
