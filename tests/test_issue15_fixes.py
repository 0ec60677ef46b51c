"""Correctness fixes of issue 15: a given --start is the band; the singular-circuit
test is not fooled by a high-gain cascade (and still catches singular circuits);
two K on one inductor pair are an error naming both lines."""
from __future__ import annotations

import math

import pytest

from analyzer.cli import main
from analyzer.errors import AnalyzerError, NetlistError, TopologyError
from analyzer.circuit.netlist import parse
from analyzer.analysis.resonance import find_resonances
from analyzer.analysis.sweep import sweep_voltages
from analyzer.analysis.topology import check

L, F0 = 1e-3, 5000.0
C = 1.0 / ((2 * math.pi * F0) ** 2 * L)


@pytest.mark.parametrize("loss", ["", "R1 a 0 1e6\n"])
def test_a_given_start_is_the_band(loss):
    # issue 15: --start 1 --stop 1e10 of a 5 kHz tank searched 1e4 .. 1e10 Hz only
    c = parse(f"tank\nI1 0 a AC 1\nL1 a 0 {L!r}\nC1 a 0 {C!r}\n{loss}")
    r = find_resonances(c, 1.0, 1e10)
    assert r.fmin_hz == 1.0
    assert len(r.resonances) == 1
    q = 1e6 * math.sqrt(C / L) if loss else math.inf  # parallel RLC: Q = R·sqrt(C/L)
    f = F0 * math.sqrt(1 - 1 / (4 * q * q))  # the damped natural frequency
    assert r.resonances[0].frequency_hz == pytest.approx(f, rel=1e-9)


def test_no_start_still_starts_at_a_millionth_of_the_stop():
    c = parse(f"tank\nI1 0 a AC 1\nL1 a 0 {L!r}\nC1 a 0 {C!r}\n")
    r = find_resonances(c, 0.0, 1e10)
    assert r.fmin_hz == 1e4 and r.resonances == []
    assert find_resonances(c, 0.0, 1e9).resonances[0].frequency_hz == pytest.approx(F0, rel=1e-12)


def test_the_cli_reports_the_band_it_was_given(tmp_path, capsys):
    p = tmp_path / "tank.cir"
    p.write_text(f"tank\nI1 0 a AC 1\nL1 a 0 {L!r}\nC1 a 0 {C!r}\n")
    assert main(["resonances", str(p), "--start", "1", "--stop", "1e10"]) == 0
    out, err = capsys.readouterr()
    assert out.splitlines()[0] == "tank: 1 resonance in 1 .. 1e+10 Hz" and err == ""


CASCADES = {
    # V(out) = g1·g2·V(in): unknowns of 1 V and 1e18 V (equilibrated pivot 4e-15)
    "two stages of 1e9": ("V1 in 0 AC 1\nE1 m 0 in 0 1e9\nE2 out 0 m 0 1e9\nR9 out 0 1\nC9 out 0 1n\n",
                          lambda w: 1e18),
    "three stages of 1e9": ("V1 in 0 AC 1\nE1 m 0 in 0 1e9\nE2 n 0 m 0 1e9\nE3 out 0 n 0 1e9\n"
                            "R9 out 0 1\nC9 out 0 1n\n", lambda w: 1e27),
    "five stages of 1e6": ("I1 0 in AC 1\nR1 in 0 1k\nC1 in 0 1u\nE1 a 0 in 0 1e6\nE2 b 0 a 0 1e6\n"
                           "E3 c 0 b 0 1e6\nE4 d 0 c 0 1e6\nE5 out 0 d 0 1e6\nL9 out y 1m\nR9 y 0 1\n",
                           lambda w: 1e30 / (1e-3 + 1j * w * 1e-6)),  # (R1 ∥ C1) · 1e30
}


@pytest.mark.parametrize("name", list(CASCADES))
def test_a_high_gain_cascade_is_regular(name):
    # issue 15: two stages of 1e9 were "singular at every frequency"
    text, closed_form = CASCADES[name]
    c = parse("cascade\n" + text)
    check(c)
    f = [10.0, 1000.0]
    v = sweep_voltages(c, f, ["out"])[:, 0]
    for fk, vk in zip(f, v):
        assert vk == pytest.approx(closed_form(2 * math.pi * fk), rel=1e-12)


SINGULAR = {
    "identical transformers in parallel": "I1 0 a AC 1\nR a 0 1\nN1 a 0 s 0 2.0\nN2 a 0 t 0 2.0\nVst s t 0\nRs s 0 1\n",
    # 0.1 · 3 is 0.30000000000000004 in floating point: singular only to rounding
    "a ratio that rounds": ("I1 0 a AC 1\nR a 0 1\nN1 a 0 s 0 0.3\nNa a 0 u 0 0.1\nNb u 0 t 0 3.0\n"
                            "Vst s t 0\nRs s 0 1\nRu u 0 1\n"),
    "1/3 through 1/7 and 7/3": ("I1 0 a AC 1\nR a 0 1\nN1 a 0 s 0 {1/3}\nNa a 0 u 0 {1/7}\n"
                                "Nb u 0 t 0 {7/3}\nVst s t 0\nRs s 0 1\nRu u 0 1\n"),
    "a cascade driving a singular part": ("V1 in 0 AC 1\nE1 m 0 in 0 1e9\nE2 a 0 m 0 1e9\nR9 a 0 1\n"
                                          "C9 a 0 1n\nN1 a 0 s 0 0.3\nNa a 0 u 0 0.1\nNb u 0 t 0 3.0\n"
                                          "Vst s t 0\nRs s 0 1\nRu u 0 1\n"),
}


@pytest.mark.parametrize("name", list(SINGULAR))
def test_a_singular_circuit_is_still_caught(name):
    with pytest.raises(TopologyError, match="singular at every frequency"):
        check(parse("singular\n" + SINGULAR[name]))


def test_singular_only_to_rounding_is_caught_whatever_the_ratios():
    # N1 = a·b in parallel with Na (a) then Nb (b): singular in exact arithmetic, and
    # for about half of the ratios the rounded matrix still has an LU (a pivot at
    # rounding level): those go through the solution scaling, which must not hide them
    import random

    rng = random.Random(7)
    for _ in range(60):
        a, b = rng.uniform(0.05, 20), rng.uniform(0.05, 20)
        text = (f"t\nI1 0 a AC 1\nR a 0 1\nN1 a 0 s 0 {a * b!r}\nNa a 0 u 0 {a!r}\nNb u 0 t 0 {b!r}\n"
                "Vst s t 0\nRs s 0 1\nRu u 0 1\n")
        with pytest.raises(TopologyError, match="singular at every frequency"):
            check(parse(text))


def test_random_cascades_are_regular():
    import random

    rng = random.Random(11)
    for _ in range(40):
        stages = rng.randint(2, 5)
        gains = [10 ** rng.uniform(3, 9) * rng.choice((1, -1)) for _ in range(stages)]
        nodes = ["in"] + [f"n{k}" for k in range(stages)]
        text = "cascade\nV1 in 0 AC 1\n" + "".join(
            f"E{k} {nodes[k + 1]} 0 {nodes[k]} 0 {g!r}\n" for k, g in enumerate(gains))
        text += f"R9 {nodes[-1]} 0 1\nC9 {nodes[-1]} 0 1n\n"
        c = parse(text)
        check(c)
        v = sweep_voltages(c, [50.0], [nodes[-1]])[0, 0]
        assert v == pytest.approx(math.prod(gains), rel=1e-12)


def test_two_couplings_of_one_pair_are_an_error():
    # issue 15: K1 and K2 on L1, L2 added up to a coupling of 1.8
    with pytest.raises(NetlistError) as err:
        parse("kk\nI1 0 a AC 1\nL1 a 0 1m\nL2 b 0 1m\nR2 b 0 1\nK1 L1 L2 0.9\nK2 l2 l1 0.9\n", "kk.cir")
    assert str(err.value) == ("kk.cir:7: K2: couples l2 and l1, which K1 (at kk.cir:6) couples "
                              "already; give one K per pair of inductors")


def test_couplings_of_different_pairs_are_fine():
    c = parse("kk\nI1 0 a AC 1\nL1 a 0 1m\nL2 b 0 4m\nL3 c 0 9m\nR2 b 0 1\nR3 c 0 1\n"
              "K1 L1 L2 0.5\nK2 L2 L3 0.5\nK3 L1 L3 0.25\n")
    c.resolve_references()
    assert [c[k].mutual for k in ("K1", "K2", "K3")] == pytest.approx(
        [0.5 * math.sqrt(1e-3 * 4e-3), 0.5 * math.sqrt(4e-3 * 9e-3), 0.25 * math.sqrt(1e-3 * 9e-3)])


# ---- modes --method exact: bounded ------------------------------------------------------------

def _bare_beam_count(omega: float, EI: float, mu: float, length: float) -> int:
    """Elastic free-free modes below ω from β_r·l ≈ (r + ½)π (ω taken half-way between
    two of them, where the approximation cannot tip the count)."""
    x = length * (omega ** 2 * mu / EI) ** 0.25  # β·l at ω
    return int(math.floor(x / math.pi - 0.5))


def test_exact_modes_below_the_cap_are_all_listed(monkeypatch):
    from analyzer.mechanics import exact

    EI, mu, length = 1.5e10, 3.49, 525.0
    r = 30
    omega = ((r + 1.0) * math.pi / length) ** 2 * math.sqrt(EI / mu)  # between modes 30 and 31
    assert _bare_beam_count(omega, EI, mu, length) == r
    monkeypatch.setattr(exact, "MAX_EXACT_MODES", r)
    modes = exact.exact_modes(EI, mu, length, omega_max=omega)
    assert len(modes) == r
    assert modes[-1].omega == pytest.approx(((r + 0.5) * math.pi / length) ** 2 * math.sqrt(EI / mu), rel=1e-12)
    monkeypatch.setattr(exact, "MAX_EXACT_MODES", r - 1)
    with pytest.raises(Exception) as err:
        exact.exact_modes(EI, mu, length, omega_max=omega)
    assert f"would list {r:,} modes below it; it computes at most {r - 1:,}" in str(err.value)


@pytest.mark.parametrize("cpm, shown", [(1e10, "about 21,121"), (1e300, "about 2.11e+149")])
def test_a_huge_max_cpm_is_refused_at_once(tmp_path, capsys, cpm, shown):
    # issue 15: --max-cpm 1e10 ran without end; 1e300 gave an OverflowError traceback
    import time

    model = tmp_path / "beam.toml"
    model.write_text('title = "uniform"\n[beam]\nsections = 20\nlength = 525.0\nEI = 1.5e10\nmu = 3.49\n'
                     '[scaling]\nlambda = 2e-9\nnu = 100\ntau = 26.25\n')
    t = time.process_time()
    assert main(["modes", str(model), "--method", "exact", "--max-cpm", repr(cpm)]) == 2
    assert time.process_time() - t < 5
    err = capsys.readouterr().err
    assert err == (f"{model}: max_cpm {cpm:g}: the exact method would list {shown} modes below it; "
                   "it computes at most 2,000 (MAX_EXACT_MODES): give a lower --max-cpm\n")


@pytest.mark.parametrize("command", [["modes", "--method", "exact"], ["response", "--station", "10"]])
@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "0", "-5"])
def test_a_max_cpm_that_is_not_positive_and_finite_is_refused(tmp_path, capsys, command, value):
    model = tmp_path / "beam.toml"
    model.write_text('title = "uniform"\n[beam]\nsections = 20\nlength = 525.0\nEI = 1.5e10\nmu = 3.49\n'
                     '[scaling]\nlambda = 2e-9\nnu = 100\ntau = 26.25\n')
    with pytest.raises(SystemExit) as exit_:
        main([command[0], str(model), *command[1:], f"--max-cpm={value}"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.endswith(f"argument --max-cpm: must be a positive finite number of cpm: '{value}' "
                        f"(see analyzer {command[0]} --help)\n")


# ---- near critical damping: what is listed, how it is labelled --------------------------------

def series_rlc(r: float, ac: str = "AC 1") -> str:
    return f"rlc\nV1 in 0 {ac}\nR1 in a {r!r}\nL1 a b 1m\nC1 b 0 1u\n"


def damped_pole(r: float) -> tuple[float, float]:
    """(ω_d/2π, Q) of the series RLC above: s = −R/2L ± j·sqrt(1/LC − (R/2L)²), Q = ω0·L/R."""
    sigma, w0 = r / 2e-3, 1 / math.sqrt(1e-9)
    return math.sqrt(w0 * w0 - sigma * sigma) / (2 * math.pi), w0 * 1e-3 / r


@pytest.mark.parametrize("r", [52.0, 60.0, 63.0])
def test_a_mode_damped_past_q_0707_is_counted_listed_and_said(r):
    # 1/2 < Q < 1/sqrt(2): an eigenvalue in the band outside T = {|Re s| <= Im s}, without a
    # response peak; it was listed (and labelled "source at a node") though the count never
    # covered it. Now the dense search widens its region to every oscillating mode QZ finds,
    # so list, count and region are one set, and the warnings say it shows no peak.
    f, q = damped_pole(r)
    assert 0.5 < q < 1 / math.sqrt(2)
    res = find_resonances(parse(series_rlc(r)), 1.0, 1e5)
    assert res.count == res.eigen_count == len(res.resonances) == 1 and res.region_slope > 1
    (m,) = res.resonances
    assert m.frequency_hz == pytest.approx(f, rel=1e-9) and m.q == pytest.approx(q, rel=1e-9)
    assert not m.excited
    assert res.warnings == [f"bench sweep: 1 mode(s) driven by the sources show no response peak (masked by a "
                            f"neighbour or heavily damped): {f:.10g} Hz"]


@pytest.mark.parametrize("r", [10.0, 40.0, 44.0, 44.6, 44.7, 44.72])
def test_the_excited_label_agrees_with_the_warnings(tmp_path, capsys, r):
    p = tmp_path / "rlc.cir"
    p.write_text(series_rlc(r))
    assert main(["resonances", str(p), "--start", "1", "--stop", "1e5"]) == 0
    out, err = capsys.readouterr()
    rows = out.splitlines()[2:]
    f, q = damped_pole(r)
    assert len(rows) == 1 and float(rows[0].split()[1]) == pytest.approx(f, rel=1e-9)
    assert float(rows[0].split()[2]) == pytest.approx(q, rel=1e-5)
    warned = "show no response peak" in err and f"{f:.10g} Hz" in err
    label = rows[0].split(None, 6)[6]  # (#, fd, Q, zeta, f0, peak, excited)
    assert label == ("no (driven, but no response peak)" if warned else "yes")
    if q > 1.0:  # a clear peak
        assert label == "yes" and err == ""


def test_without_an_ac_source_no_mode_is_said_to_have_its_source_at_a_node(tmp_path, capsys):
    p = tmp_path / "rlc.cir"
    p.write_text(series_rlc(10.0, ac="DC 1"))
    assert main(["resonances", str(p), "--start", "1", "--stop", "1e5"]) == 0
    out, err = capsys.readouterr()
    assert out.splitlines()[2].endswith("no (no AC source)")
    assert "no independent source with a non-zero AC value" in err


# ---- how wide a band one search takes ---------------------------------------------------------

def test_a_band_of_twelve_decades_is_searched_as_given():
    from analyzer.analysis.resonance.find import MAX_BAND_RATIO

    for loss in ("", "R1 a 0 1k\n"):
        c = parse(f"tank\nI1 0 a AC 1\nL1 a 0 {L!r}\nC1 a 0 {C!r}\n{loss}")
        r = find_resonances(c, 1e5 / MAX_BAND_RATIO, 1e5)
        q = 1e3 * math.sqrt(C / L) if loss else math.inf
        assert r.fmin_hz == 1e-7 and len(r.resonances) == 1 and r.warnings == []
        assert r.resonances[0].frequency_hz == pytest.approx(F0 * math.sqrt(1 - 1 / (4 * q * q)), rel=1e-9)


@pytest.mark.parametrize("start, stop, message", [
    (1e-30, 1e5, "resonance band 1e-30 .. 100000 Hz spans 35 decades; one search resolves at most 12"),
    (1e-300, 1e10, "resonance band: 1e-300 Hz is below the supported 1e-100 Hz"),
    (0.0, 1e-95, "resonance band: 1e-101 Hz is below the supported 1e-100 Hz"),
])
def test_a_band_no_search_resolves_is_refused(start, stop, message):
    # with the 1e-6 x stop floor gone, such a band gave a traceback (a lossless tank at
    # 1e-300 Hz), or missed the resonance with only a warning (a lossy one at 1e-30 Hz)
    for loss in ("", "R1 a 0 1k\n"):
        c = parse(f"tank\nI1 0 a AC 1\nL1 a 0 {L!r}\nC1 a 0 {C!r}\n{loss}")
        with pytest.raises(AnalyzerError) as err:
            find_resonances(c, start, stop)
        assert str(err.value).startswith(message)
