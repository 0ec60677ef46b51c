"""Differential tests of the circuit core (issue 17): the package against an independent
dense MNA oracle, 40-digit natural frequencies and ngspice (tests/difftest).

Three parts:

1. the harness itself against closed forms (the oracle must be right for the rest to mean
   anything);
2. a bounded random sample (seeds 0 … DIFFTEST_DECKS − 1, default 40). Set
   ``DIFFTEST_DECKS=600`` for a large run, or run ``cd tests && python -m difftest.run``
   for the statistics table. The 40-digit roots need mpmath (``pip install mpmath``);
   without it the roots stay double precision and the accuracy tests are skipped;
3. the minimised decks of every item of issue 17 as regression tests (item 5's, the dialect,
   compared with what ngspice-39 does on the same decks).
"""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from difftest import adapter, generator, oracle, run

try:  # the 40-digit roots need mpmath, a test-only dependency (in the [test] extra)
    import mpmath
except ImportError:  # pragma: no cover - then the roots stay double precision
    mpmath = None
HAS_MP = mpmath is not None
needs_mp = pytest.mark.skipif(not HAS_MP, reason="mpmath is not installed (pip install mpmath)")

DECKS = int(os.environ.get("DIFFTEST_DECKS", "40"))
HAS_NGSPICE = adapter.ngspice.executable() is not None
#: normwise tolerances of the sample (see difftest.run.point_errors)
GENERAL_RTOL = 1e-8  # conditioning reaches ~1e7 on these decks at 10 MHz
FAST_RTOL = 1e-6
NGSPICE_RTOL = 1e-6
RESONANCE_RTOL = 1e-9  # what find_resonances promises


# ---- 1. the harness against closed forms ------------------------------------------------
def _deck(text: str, elements: list[generator.Elem], probes: list[str]) -> generator.Deck:
    return generator.Deck(0, "test", text, elements, probes)


E = generator.Elem
A1_TEXT = "* A1\nI1 0 a AC 1\nL1 a b 1m\nC1 b c 1u\nC2 c d 10u\nL2 d 0 1m\n.ac dec 10 10 100k\n.end\n"
A1_ELEMENTS = [E("I", "I1", ("0", "a"), 1.0), E("L", "L1", ("a", "b"), 1e-3), E("C", "C1", ("b", "c"), 1e-6),
               E("C", "C2", ("c", "d"), 10e-6), E("L", "L2", ("d", "0"), 1e-3)]


def a1_exact(f: np.ndarray) -> np.ndarray:
    """V(a) of deck A1: 1 A through L1 + C1 + C2 + L2 in series."""
    s = 2j * np.pi * f
    return s * 2e-3 + 1 / (s * 1e-6) + 1 / (s * 10e-6)


@needs_mp
def test_oracle_series_chain_closed_form():
    """Deck A1 against its formula in 40 digits, also at the series resonance (3732.5 Hz,
    a transmission zero of V(a) where the double-precision formula itself keeps 4
    digits fewer): the oracle solves the circuit, not a double-rounded copy of it."""
    mp = mpmath
    mp.mp.dps = 40
    f = np.array([10.0, 3732.5, 1e5])
    want = []
    for fk in f:
        s = mp.mpc(0, 2 * math.pi * fk)
        want.append(complex(s * mp.mpf(2e-3) + 1 / (s * mp.mpf(1e-6)) + 1 / (s * mp.mpf(10e-6))))
    m = oracle.assemble(A1_ELEMENTS)
    np.testing.assert_allclose(oracle.solve(m, f, ["a"])[:, 0], want, rtol=4e-15)


@pytest.mark.parametrize("spelling", ["N", "EVF"])
def test_oracle_transformer_reflects_n_squared_r(spelling):
    """A 1 A drive into the primary of a 1:n transformer loaded by R sees n²R, and the
    secondary voltage is V/n; the E + 0 V V + F spelling is the same transformer."""
    n, R = 3.0, 50.0
    if spelling == "N":
        els = [E("N", "N1", ("p", "0", "s", "0"), n)]
    else:
        els = [E("E", "E1", ("p", "m", "s", "0"), n), E("V", "V1", ("m", "0"), 0.0),
               E("F", "F1", ("s", "0"), -n, ref=("V1",))]
    els += [E("R", "R1", ("s", "0"), R), E("I", "I1", ("0", "p"), 1.0)]
    v = oracle.solve(oracle.assemble(els), np.array([1e3]), ["p", "s"])[0]
    np.testing.assert_allclose(v, [n * n * R, n * R], rtol=1e-14)


def test_oracle_controlled_sources_closed_form():
    """E, G, F, H by hand: a 1 A drive into R1 = 1 kΩ; E doubles V(a) onto b (load 1 kΩ),
    G = 1 mS pulls −V(a)·1 mS into c… each one a one-line formula."""
    els = [E("I", "I1", ("0", "a"), 1.0), E("R", "R1", ("a", "0"), 1e3),
           E("E", "E1", ("b", "0", "a", "0"), 2.0), E("R", "R2", ("b", "0"), 1e3),
           E("G", "G1", ("c", "0", "a", "0"), 1e-3), E("R", "R3", ("c", "0"), 1e3),
           E("V", "VS", ("b", "d"), 0.0), E("R", "R4", ("d", "0"), 500.0),
           E("F", "F1", ("e", "0"), 3.0, ref=("VS",)), E("R", "R5", ("e", "0"), 10.0),
           E("H", "H1", ("g", "0"), 7.0, ref=("VS",)), E("R", "R6", ("g", "0"), 1e3)]
    v = oracle.solve(oracle.assemble(els), np.array([50.0]), ["a", "b", "c", "d", "e", "g"])[0]
    va = 1e3
    vb = 2 * va
    i_vs = vb / 500.0  # through VS from b to d, into R4
    np.testing.assert_allclose(v, [va, vb, -1e-3 * va * 1e3, vb, -3 * i_vs * 10, 7 * i_vs], rtol=1e-13)


@needs_mp
def test_oracle_roots_of_a_coupled_pair_to_30_digits():
    """Two equal LC tanks coupled by k: ω = 1/√(L(1 ± k)C) exactly."""
    L, C, k = 1e-3, 1e-6, 0.3
    els = [E("L", "L1", ("a", "0"), L), E("C", "C1", ("a", "0"), C),
           E("L", "L2", ("b", "0"), L), E("C", "C2", ("b", "0"), C), E("K", "K1", (), k, ref=("L1", "L2"))]
    d = _deck("", els, ["a", "b"])
    roots = oracle.natural_frequencies(d, 100.0, 1e5)
    assert [ok for _, ok in roots] == [True, True]
    mp = mpmath
    mp.mp.dps = 40
    want = sorted(float(1 / mp.sqrt(mp.mpf(L) * (1 + s * mp.mpf(k)) * mp.mpf(C))) for s in (1, -1))
    got = [s.imag for s, _ in roots]
    np.testing.assert_allclose(got, want, rtol=1e-15)
    assert all(abs(s.real) <= 1e-30 * abs(s) for s, _ in roots)


def test_generator_is_deterministic_and_covers_every_kind():
    assert generator.generate(7).text == generator.generate(7).text
    kinds, features, cats = set(), set(), set()
    for seed in range(120):
        d = generator.generate(seed)
        cats.add(d.category)
        features |= d.features
        kinds |= {e.kind for e in d.elements}
    assert kinds == set("RLCKVIEFGHN")
    assert {"N", "EVF", "subckt", "param-expr", "V-drive", "K", "E", "F", "G", "H"} <= features
    assert cats == set(generator.CATEGORIES)


def test_generator_text_is_the_flattened_circuit():
    """The package's parse of each text has the generator's elements (names, values)."""
    for seed in range(30):
        d = generator.draw(seed, oracle.well_posed)
        c = adapter.parse(d.text)
        assert sorted(e.name.lower() for e in c) == sorted(e.name.lower() for e in d.elements)


# ---- 2. the bounded random sample ---------------------------------------------------------
@pytest.fixture(scope="module")
def sample():
    return run.sample(range(DECKS), use_ngspice=HAS_NGSPICE, precise=HAS_MP)


def _failures(sample, check: str, limit: float) -> list[str]:
    bad = []
    for deck, outs in sample:
        o = outs.get(check)
        if o is None:
            continue
        if o.crash or o.refused or o.error is None or not o.error <= limit:
            bad.append(f"seed {deck.seed} ({deck.category}): {o.crash or o.refused or o.error}")
    return bad


def test_sample_general_path_matches_oracle(sample):
    assert _failures(sample, "general", GENERAL_RTOL) == []


def test_sample_fast_path_matches_oracle(sample):
    assert _failures(sample, "fast-long", FAST_RTOL) == []
    assert _failures(sample, "fast-short", FAST_RTOL) == []


@pytest.mark.skipif(not HAS_NGSPICE, reason="ngspice is not installed")
def test_sample_ngspice_matches_oracle(sample):
    assert _failures(sample, "ngspice", NGSPICE_RTOL) == []
    assert _failures(sample, "general-vs-ngspice", NGSPICE_RTOL) == []


def test_sample_resonances_complete(sample):
    """Every oracle root in the counted region is listed, nothing else (no mode with
    |Q| < 1/√2 either: the harness counts those apart as "outside")."""
    for deck, outs in sample:
        assert outs["resonance"].crash is None, f"seed {deck.seed}: {outs['resonance'].crash}"
        x = outs["resonance"].extra
        assert (x["missing"], x["extra"], x["outside"]) == (0, 0, 0), f"seed {deck.seed}: {x}"


@needs_mp
def test_sample_resonances_accurate(sample):
    """Within the promised 1e-9 of the 40-digit roots (simple roots)."""
    assert _failures(sample, "resonance", RESONANCE_RTOL) == []


def test_sample_band_edges_keep_their_modes(sample):
    assert _failures(sample, "edges", 0.0) == []


# ---- 3. regression decks of issue 17 -------------------------------------------------------

def test_item1_fast_path_with_capacitors_only_between_nodes():
    """A1: M singular (C1, C2 only between nodes, node a without capacitance). 8 points
    take the modal sum, which was wrong by ~2x at 100 kHz; 7 points were right."""
    f = np.linspace(1e4, 1e5, 8)
    v = adapter.sweep_voltages(adapter.parse(A1_TEXT), f, ["a"])[:, 0]
    np.testing.assert_allclose(v, a1_exact(f), rtol=1e-9)


@pytest.mark.parametrize("seed", [146, 166, 552])  # 0.99, 3.9e21, 8.9e21 on this code
def test_item1_random_lossless_decks_fast_path(seed):
    d = generator.draw(seed, oracle.well_posed)
    o = run.check_fast(d, adapter.parse(d.text), oracle.assemble(d.elements, d.nodes), run.LONG_POINTS)
    assert o.crash is None and o.error <= FAST_RTOL, (o.crash, o.error)


def test_item1_floating_capacitor_component_becomes_a_massless_reference():
    """The root cause, not the fallback: A1's capacitors C1, C2 form a component (b, c, d)
    that does not reach ground, so C_n is singular. The form gives it a reference DOF
    with an exactly zero mass row, its massive block is positive definite, and the
    full modal sum (8 points on 4 DOFs) is taken and verified, not replaced."""
    from analyzer.analysis.reciprocal import reciprocal_form

    form = reciprocal_form(adapter.parse(A1_TEXT))
    assert form is not None
    assert int(form.massless.sum()) == 2  # node a (no capacitor) and the component's reference
    mm = form.M.toarray()[np.ix_(~form.massless, ~form.massless)]
    assert np.linalg.eigvalsh(mm).min() > 0
    f = np.linspace(1e4, 1e5, 8)
    v = form.sweep(f, ["a"])[:, 0]
    assert form.last_sweep_method == "modal"
    np.testing.assert_allclose(v, a1_exact(f), rtol=1e-9)


def test_item1_a_modal_sum_that_fails_its_check_points_is_not_returned(monkeypatch):
    """Whatever goes wrong in a modal sum (here: its eigenvalues perturbed by 1e-6), the
    direct solves at the check points catch it and every point is solved directly."""
    from analyzer.analysis.reciprocal import reciprocal_form, sweeps

    form = reciprocal_form(adapter.parse(A1_TEXT))
    real = sweeps.dense_modes

    def off(form_):
        lam, Q = real(form_)
        return lam, Q * (1 + 1e-6)

    monkeypatch.setattr(sweeps, "dense_modes", off)
    f = np.linspace(1e4, 1e5, 8)
    v = form.sweep(f, ["a"])[:, 0]
    assert form.last_sweep_method == "direct"
    np.testing.assert_allclose(v, a1_exact(f), rtol=1e-9)


TANK = "tank\nI1 0 a AC 1\nC1 a 0 1u\nL1 a b 1m\nC2 b c 1n\n.ac dec 100 1 1e6\n.end\n"


def test_item2_capacitor_hanging_off_an_inductor_sweeps():
    """C2 to a node touched by nothing else: no current in L1, V(a) = 1/(jωC1) (no
    LinAlgError from eigh)."""
    f = np.geomspace(1.0, 1e6, 601)
    v = adapter.sweep_voltages(adapter.parse(TANK), f, ["a"])[:, 0]
    np.testing.assert_allclose(v, 1 / (2j * np.pi * f * 1e-6), rtol=1e-9)


@pytest.mark.parametrize("seed", [130, 436])  # LinAlgError in sweep and in find_resonances
def test_item2_random_lossless_decks_do_not_crash(seed):
    d = generator.draw(seed, oracle.well_posed)
    roots = oracle.natural_frequencies(d, d.fstart, d.fstop, precise=HAS_MP)
    o = run.check_resonances(d, adapter.parse(d.text), roots)
    assert o.crash is None and o.extra["missing"] == o.extra["extra"] == 0, (o.crash, o.extra)
    o = run.check_fast(d, adapter.parse(d.text), oracle.assemble(d.elements, d.nodes), run.LONG_POINTS)
    assert o.crash is None and o.error <= FAST_RTOL, (o.crash, o.error)


@pytest.mark.parametrize("seed, size, limit", [(1070, 51, 3e-10), (1043, 76, 1e-10)])
def test_item3_general_path_is_equilibrated_and_refined(seed, size, limit):
    """Decks of up to 40 nodes solved by SuperLU per point (> 48 unknowns). Without
    equilibration / refinement the componentwise backward error is O(1) and the error
    2.9e-9 (1070) / 8.7e-10 (1043); with them 3.7e-11 / 2.8e-12 (κ of the equilibrated
    matrices 7e6 / 2e4): the limits sit ~10x from both sides."""
    d = generator.draw(seed, oracle.well_posed, max_nodes=40)
    m = oracle.assemble(d.elements, d.nodes)
    assert m.G.shape[0] == size
    o = run.check_general(d, adapter.parse(d.text), m)
    assert o.error <= limit, o.error


def test_item3_reciprocal_dense_solves_are_equilibrated_and_refined():
    """The lossless path's batched dense solve of H(ω) (a 23-DOF reciprocal deck, 3
    points): unscaled, its inductor rows (≈ 1/L) and mass rows (≈ ω·C) differ by many
    orders at 10 Hz and the plain LU was 1.2e-7 off the oracle (the general path 3e-14);
    equilibrated and refined 4e-13. The limit sits ≥ 100x from both sides."""
    from analyzer.analysis.sparse_sweep import SweepStats

    d = generator.draw(1071, oracle.well_posed, max_nodes=40)
    m = oracle.assemble(d.elements, d.nodes)
    f = np.geomspace(d.fstart * 1.0173, d.fstop * 0.9871, 3)
    st = SweepStats()
    v = adapter.sweep_voltages(adapter.parse(d.text), f, d.probes, stats=st)
    assert st.method == "reciprocal-direct"
    assert run.point_errors(v, oracle.solve(m, f, d.probes), run.drive(d)).max() <= 1e-10


@pytest.mark.parametrize("seed", [179, 231, 326, 531])
def test_item4_inertia_count_is_right_next_to_a_mode(seed):
    """The count below f·(1 ∓ δ), f the deck's one root (40 digits where mpmath is
    installed), changes by exactly 1 for every δ down to 1e-12. Unscaled, H(ω)'s
    inductor block (diagonal ω) swamped the mass block (ω·m, m ~ 1e-9 F): counts were on
    the wrong side at δ = 1e-12 … 1e-8."""
    from analyzer.analysis.reciprocal import reciprocal_form

    d = generator.draw(seed, oracle.well_posed)
    (root, _), = oracle.natural_frequencies(d, d.fstart, d.fstop, precise=HAS_MP)
    f0 = root.imag / (2 * math.pi)
    form = reciprocal_form(adapter.parse(d.text))
    below = form.count_below(0.5 * f0)
    for delta in (1e-12, 1e-11, 1e-10, 1e-8, 1e-6):
        assert (form.count_below(f0 * (1 - delta)) - below, form.count_below(f0 * (1 + delta)) - below) == (0, 1)


@pytest.mark.parametrize("seed", [179, 231, 326, 531])
def test_item4_mode_on_the_upper_band_edge_is_listed(seed):
    """A closed band [f(1 − 1e-3), f] with f the deck's one resonance, as the package
    reports it (and as the 40-digit root has it, to the last bit): the mode must be in
    the list. The unscaled inertia count of H(ω) put it on the wrong side."""
    d = generator.draw(seed, oracle.well_posed)
    res = adapter.find_resonances(adapter.parse(d.text), d.fstart, d.fstop)
    assert len(res.resonances) == 1
    f = res.resonances[0].frequency_hz
    (root, ok), = oracle.natural_frequencies(d, d.fstart, d.fstop, precise=HAS_MP)
    assert ok == HAS_MP and abs(root.imag / (2 * math.pi) - f) <= (1e-12 if HAS_MP else 1e-9) * f
    edge = adapter.find_resonances(adapter.parse(d.text), f * (1 - 1e-3), f)
    assert [r.frequency_hz for r in edge.resonances] == [f]


def test_listed_modes_are_the_counted_region():
    """Found by the harness: modes in the band with |Q| < 1/√2 (here s = ∓11400 + 2907j,
    one of them growing) were listed although the search region T and the independent
    count excluded them (5 listed, count 3, no warning). Now the dense path widens the
    region to take them in: list = count = eigen_count = every oracle root in the band."""
    d = generator.draw(3031, oracle.well_posed, category="lossless", max_nodes=16)
    res = adapter.find_resonances(adapter.parse(d.text), d.fstart, d.fstop)
    every = oracle.natural_frequencies(d, d.fstart, d.fstop, precise=False, slope=1e3)
    assert len(res.resonances) == res.count == res.eigen_count == len(every) == 5
    assert 11399.5 / 2906.61 < res.region_slope < 1.01 * 11399.5 / 2906.61
    got = sorted((r.s for r in res.resonances), key=lambda z: (z.imag, z.real))
    want = sorted((s for s, _ in every), key=lambda z: (z.imag, z.real))
    np.testing.assert_allclose(got, want, rtol=1e-9)


def test_a_mode_outside_the_widest_region_is_said(monkeypatch):
    """With the region capped at |Re s| ≤ Im s, the two heavily damped modes are
    neither listed nor counted, and a warning names them."""
    from analyzer.analysis.resonance import find

    monkeypatch.setattr(find, "MAX_SLOPE", 1.0)
    d = generator.draw(3031, oracle.well_posed, category="lossless", max_nodes=16)
    res = adapter.find_resonances(adapter.parse(d.text), d.fstart, d.fstop)
    assert len(res.resonances) == res.count == res.eigen_count == 3 and res.region_slope == 1.0
    note = [w for w in res.warnings if "outside the searched region" in w]
    assert len(note) == 1 and note[0].startswith("2 natural frequencies") and "11399.5+2906.61j" in note[0]


@pytest.mark.parametrize("expr", ["2^3^2", "2**3**2"])
def test_item5_power_is_left_associative_as_in_ngspice(expr):
    """ngspice-39: {2^3^2} = {2**3**2} = 64 (checked by running it)."""
    c = adapter.parse(f"t\nI1 0 a AC 1\nR1 a 0 {{{expr}}}\n.end\n")
    assert c["R1"].value == 64.0


def test_item5_instance_parameter_overrides_the_body_param():
    """ngspice-39: X1 (rv=2k) gets 2 kΩ, X2 (no override) the body's 1 kΩ over the
    header default 5k."""
    c = adapter.parse("t\n.subckt cell a params: rv=5k\n.param rv=1k\nR1 a 0 {rv}\n.ends cell\n"
                      "I1 0 n1 AC 1\nX1 n1 cell rv=2k\nI2 0 n2 AC 1\nX2 n2 cell\n.end\n")
    assert (c["R.X1.R1"].value, c["R.X2.R1"].value) == (2e3, 1e3)


def test_item5_options_rshunt_adds_a_resistor_at_every_node():
    """ngspice-39 with .options rshunt=1k: v(n1) = 358.478 − 225.082j at 100 Hz (the
    closed form below, with 1 kΩ from n1 and n2 to ground)."""
    text = ("rshunt\n.options rshunt=1k\nI1 0 n1 AC 1\nC1 n1 0 1u\nL1 n1 n2 1m\nC2 n2 0 1u\n"
            ".ac lin 1 100 100\n.end\n")
    v = adapter.general_voltages(adapter.parse(text), np.array([100.0]), ["n1"])[0, 0]
    w, R, C, L = 2 * math.pi * 100, 1e3, 1e-6, 1e-3
    y2 = 1j * w * C + 1 / R
    v1 = 1 / (1j * w * C + 1 / R + 1 / (1j * w * L + 1 / y2))
    np.testing.assert_allclose(v, v1, rtol=1e-12)


def test_item5_control_alter_is_refused_naming_its_line():
    """ngspice-39 runs `alter R1 = 2k` (v(n1) = 2000); ignoring it is a wrong answer."""
    text = "t\nI1 0 n1 AC 1\nR1 n1 0 1k\n.ac lin 1 100 100\n.control\nalter R1 = 2k\nrun\n.endc\n.end\n"
    with pytest.raises(adapter.AnalyzerError) as exc:
        adapter.parse(text)
    assert exc.value.location is not None and exc.value.location.line == 6
    assert "alter" in exc.value.message
