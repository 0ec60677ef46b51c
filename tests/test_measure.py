"""``.meas ac`` against ngspice-39 on the same decks: the lines we print equal the
lines ngspice prints in batch mode, character for character (NGSPICE_MEAS_PRECISION=15
for its 15-digit fields), and a PARAM copy of every result agrees to 16 digits. The
vectors we evaluate come from ngspice's own raw file of the same deck."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from analyzer.errors import Location, NetlistError
from analyzer.circuit.expr import evaluate
from analyzer.analysis.measure import MeasureError, evaluate_measurement, format_report, run_measures
from analyzer.analysis.measure_syntax import meas_analysis, parse_meas
from analyzer.analysis.probes import Signals
import ngspice_run
from ngspice_run import read_binary_raw, run

CIRCUIT = """bandpass meas deck
V1 in 0 AC 1
R1 in out 50
L1 out 0 10m
C1 out 0 100n
R2 out 0 10k
.ac {ac}
.save all
"""

#: every form, on a dec sweep (trapezoids) and a lin sweep (Simpson's rules for RMS/INTEG)
MEASURES = """
.meas ac f_db FIND vdb(out) AT=1k
.meas ac f_p FIND vp(out) AT=2k
.meas ac f_re FIND v(out) AT=2k
.meas ac f_bare FIND out AT=2.5k
.meas ac f_vr FIND vr(out) AT=3k
.meas ac f_vi FIND vi(out) AT=3k
.meas ac f_vm FIND vm(out) AT=2k
.meas ac f_i FIND i(v1) AT=1k
.measure ac f_sp FIND vdb(out) AT = 1.5k
.meas ac mx MAX vdb(out)
.meas ac mn MIN vm(out) FROM=1k TO=10k
.meas ac mxw MAX vm(out) FROM=2k TO=3k
.meas ac mnp MIN vp(out) FROM=100 TO=100k
.meas ac mxa MAX_AT vm(out)
.meas ac mna MIN_AT vdb(out) FROM=600 TO=40k
.meas ac pp PP vp(out)
.meas ac ppw PP vdb(out) FROM=1k TO=10k
.meas ac av AVG vm(out)
.meas ac avw AVG vm(out) FROM=1k TO=10k
.meas ac avd AVG vdb(out) FROM=1.1k TO=9.9k
.meas ac rm RMS vm(out)
.meas ac rmw RMS vdb(out) FROM=1.05k TO=9.5k
.meas ac ig INTEG vm(out) FROM=1k TO=10k
.meas ac ig2 INTEG vr(out) FROM=1.234k
.meas ac w1 WHEN vdb(out)=-3 RISE=1
.meas ac w2 WHEN vdb(out)=-3 FALL=1
.meas ac w3 WHEN vdb(out)=-3 CROSS=2
.meas ac w4 WHEN vdb(out)=-3
.meas ac w5 WHEN vdb(out) = -3 CROSS=LAST
.meas ac w6 WHEN vdb(out)=-3 RISE=LAST
.meas ac w7 WHEN vm(out)=0.5 FALL=LAST
.meas ac w8 WHEN vp(out)=0 FROM=1k
.meas ac w9 WHEN vdb(out)=-3 FALL=1 TO=40k
.meas ac w10 WHEN vdb(out)=-6 RISE=1 FROM=300
.meas ac fw FIND vm(out) WHEN vdb(out)=-3 FALL=1 FROM=10k
.meas ac fw2 FIND vp(out) WHEN vm(out)=0.9 CROSS=2
.meas ac bw TRIG vdb(out) VAL=-3 RISE=1 TARG vdb(out) VAL=-3 FALL=1
.meas ac bw2 TRIG vdb(out) VAL=-3 CROSS=1 TARG vdb(out) VAL=-3 CROSS=2
.meas ac bw3 TRIG AT=500 TARG vdb(out) VAL=-3 FALL=1
.meas ac bw4 TRIG vm(out) VAL=0.9 RISE=1 FROM=1k TARG vm(out) VAL=0.9 FALL=1
.meas ac q param='mxa/bw'
"""

#: as ngspice-39 reads it for an AC sweep from 100 Hz (for the decks above)
SWEEPS = ["dec 20 100 100k", "lin 1000 100 100k", "oct 9 100 102.4k"]


def _split(measures: str) -> list[str]:
    return [l for l in measures.strip().splitlines() if l.strip()]


def _ngspice_block(out: str) -> list[str]:
    """The lines of ngspice's 'Measurements for AC Analysis' block."""
    lines = out.split("Measurements for AC Analysis\n", 1)[1].lstrip("\n").splitlines()
    return lines[:lines.index("")] if "" in lines else lines


def _with_param_copies(lines: list[str]) -> list[str]:
    """Each measurement once more as ``NAME__p PARAM='NAME'``: ngspice prints PARAM
    results with NGSPICE_MEAS_PRECISION digits, so the value is compared to 16 digits."""
    names = [l.split()[2] for l in lines if "param=" not in l.lower()]
    return lines + [f".meas ac {n}__p param='{n}'" for n in names]


def _vectors(tmp: Path, ac: str) -> tuple[np.ndarray, Signals]:
    run(CIRCUIT.format(ac=ac) + ".end\n", tmp, "-r", "v.raw", name="vectors.cir")
    names, data = read_binary_raw((tmp / "v.raw").read_bytes())
    f = data[:, 0].real
    volts = {n[2:-1]: data[:, k] for k, n in enumerate(names) if n.startswith("v(")}
    amps = {n[2:-1]: data[:, k] for k, n in enumerate(names) if n.startswith("i(")}
    return f, Signals(f.size, volts, amps)


def _compare(tmp: Path, ac: str, measures: list[str]) -> tuple[list[str], list[str]]:
    """(our lines, ngspice's lines) for ``measures`` on the deck swept by ``ac``."""
    ngspice_run.require_ngspice()
    lines = _with_param_copies(measures)
    out = run(CIRCUIT.format(ac=ac) + "\n".join(lines) + "\n.end\n", tmp,
              env={"NGSPICE_MEAS_PRECISION": "15"})
    assert "failed" not in out, out
    theirs = _ngspice_block(out)
    f, source = _vectors(tmp, ac)
    report = run_measures([parse_meas(l) for l in lines], f, source, evaluate=evaluate)
    assert not report.failures, report.failures
    ours = format_report(report, precision=15).strip("\n").splitlines()[2:]
    return ours, theirs


def _assert_lines_equal(ours: list[str], theirs: list[str]) -> None:
    """Every line character for character, but PARAM lines: ngspice substitutes the
    results into the PARAM expression as 16-digit text ("% 23.15e") and reads that
    back with its own (not correctly rounded) number parser, so there the last digit
    may differ by one."""
    assert len(ours) == len(theirs)
    for mine, ng in zip(ours, theirs):
        name = mine.split()[0]
        if name.endswith("__p") or name == "q":
            assert name == ng.split()[0]
            assert float(mine.split()[2]) == pytest.approx(float(ng.split()[2]), rel=1.5e-15, abs=0)
        else:
            assert mine == ng


@pytest.mark.parametrize("ac", SWEEPS)
def test_every_form_prints_what_ngspice_prints(tmp_path: Path, ac: str):
    ours, theirs = _compare(tmp_path, ac, _split(MEASURES))
    assert len(ours) == 2 * len(_split(MEASURES)) - 1
    _assert_lines_equal(ours, theirs)


def test_phase_in_degrees_like_units_degrees(tmp_path: Path):
    ngspice_run.require_ngspice()
    ac = "dec 20 100 100k"
    lines = [".meas ac p1 FIND vp(out) AT=2k", ".meas ac p2 WHEN vp(out)=-45 FALL=1",
             ".meas ac p3 MAX vp(out)"]
    deck = CIRCUIT.format(ac=ac) + "\n".join(_with_param_copies(lines)) + "\n"
    # .meas runs inside "run" in a control block, after "set units=degrees"
    out = run(deck + ".control\nset units=degrees\nrun\nquit\n.endc\n.end\n", tmp_path,
              env={"NGSPICE_MEAS_PRECISION": "15"})
    theirs = _ngspice_block(out)
    f, source = _vectors(tmp_path, ac)
    report = run_measures([parse_meas(l) for l in _with_param_copies(lines)], f, source,
                          degrees=True, evaluate=evaluate)
    _assert_lines_equal(format_report(report, 15).strip("\n").splitlines()[2:], theirs)
    assert 44 < abs(report.results[1].value) < 1e5  # a frequency, found on a phase in degrees


# ---- where ngspice-39 is wrong and we are not --------------------------------------

def _linear_crossing(f, y, val, a):
    """The crossing of ``val`` between points a and a+1, by linear interpolation."""
    return f[a] + (val - y[a]) * (f[a + 1] - f[a]) / (y[a + 1] - y[a])


def test_crossing_in_the_first_interval_of_the_window(tmp_path: Path):
    """FROM=700 puts the -3 dB rise (783 Hz) between the window's first two points,
    707.9 and 794.3 Hz: we find it; ngspice-39 misses it (reporting the fall at 32 kHz)
    or, with RISE=1, extrapolates from the next interval to 780.66 Hz."""
    ngspice_run.require_ngspice()
    ac = "dec 20 100 100k"
    f, source = _vectors(tmp_path, ac)
    db = 20 * np.log10(np.hypot(source.voltages["out"].real, source.voltages["out"].imag))
    a = int(np.nonzero(f > 700)[0][0])
    assert db[a] < -3 < db[a + 1]
    expected = _linear_crossing(f, db, -3.0, a)
    lines = [".meas ac q1 WHEN vdb(out)=-3 FROM=700", ".meas ac q2 WHEN vdb(out)=-3 RISE=1 FROM=700"]
    for line in lines:
        got = evaluate_measurement(parse_meas(line), f, source).value
        assert got == pytest.approx(expected, rel=1e-15)
    out = run(CIRCUIT.format(ac=ac) + "\n".join(lines) + "\n.end\n", tmp_path,
              env={"NGSPICE_MEAS_PRECISION": "15"})
    ng = {l.split()[0]: float(l.split()[2]) for l in _ngspice_block(out)}
    assert ng["q1"] > 3e4  # the fall crossing, not the rise at 783 Hz
    assert abs(ng["q2"] - expected) > 1.0  # 780.66 Hz, extrapolated


def test_empty_window_is_an_error_not_zero():
    f = np.array([100.0, 200.0, 400.0])
    s = Signals(3, {"out": np.array([1.0, 2.0, 3.0]) + 0j}, {})
    with pytest.raises(MeasureError, match="no point in"):
        evaluate_measurement(parse_meas(".meas ac m MAX vm(out) FROM=250 TO=300"), f, s)
    with pytest.raises(MeasureError, match="fewer than two points"):
        evaluate_measurement(parse_meas(".meas ac m AVG vm(out) FROM=150 TO=300"), f, s)
    with pytest.raises(MeasureError, match="fewer than two points"):
        evaluate_measurement(parse_meas(".meas ac m RMS vm(out) FROM=450"), f, s)


# ---- closed forms --------------------------------------------------------------------

def test_closed_forms_on_a_line():
    """On y = 2 + 3f (real, linear) every ngspice rule is exact: FIND = the line, WHEN =
    its inverse, AVG = its mean, INTEG = its integral, RMS = sqrt(mean of y²)."""
    f = np.linspace(0.0, 10.0, 11)
    y = 2 + 3 * f
    s = Signals(f.size, {"x": y + 0j}, {})

    def value(line):
        return evaluate_measurement(parse_meas(line), f, s).value

    assert value(".meas ac a FIND v(x) AT=2.5") == pytest.approx(9.5, rel=1e-15)
    assert value(".meas ac a WHEN v(x)=20") == pytest.approx(6.0, rel=1e-15)
    assert value(".meas ac a AVG vr(x) FROM=2 TO=8") == pytest.approx(17.0, rel=1e-15)
    assert value(".meas ac a INTEG vr(x) FROM=1.5 TO=7.5") == pytest.approx(
        (2 * 7.5 + 1.5 * 7.5**2) - (2 * 1.5 + 1.5 * 1.5**2), rel=1e-14)
    # 9 equal steps: three Simpson 3/8 panels, exact for the quadratic y² (the mean of
    # y² over [0, 9] is ((2 + 27)³ - 2³) / (9·9) = 301); the 10th step alone is a
    # trapezoid, exact only for the linear y
    assert value(".meas ac a RMS vr(x) TO=9") == pytest.approx(np.sqrt(301.0), rel=1e-14)
    assert value(".meas ac a INTEG vr(x)") == pytest.approx(2 * 10 + 1.5 * 100, rel=1e-14)
    # 2 equal steps: Simpson's 1/3 rule, also exact for y²: mean over [0, 2] = (8³ - 2³)/(9·2) = 28
    assert value(".meas ac a RMS vr(x) TO=2") == pytest.approx(np.sqrt(28.0), rel=1e-14)
    assert value(".meas ac a MAX vm(x) FROM=3 TO=7") == 23.0
    assert value(".meas ac a PP vr(x)") == 30.0
    r = evaluate_measurement(parse_meas(".meas ac a MIN vr(x) FROM=3"), f, s)
    assert (r.value, dict(r.extras)["at"]) == (11.0, 3.0)


def test_ties_report_the_last_extreme():
    f = np.array([1.0, 2.0, 3.0, 4.0])
    s = Signals(4, {"x": np.array([1.0, 5.0, 5.0, 0.0]) + 0j}, {})
    r = evaluate_measurement(parse_meas(".meas ac m MAX vr(x)"), f, s)
    assert dict(r.extras)["at"] == 3.0


def test_counts_and_last():
    f = np.arange(1.0, 10.0)
    y = np.array([0, 2, 0, 2, 0, 2, 0, 2, 0], float)  # rises at 1.5, 3.5, 5.5, 7.5; falls at 2.5 ...
    s = Signals(f.size, {"x": y + 0j}, {})

    def when(cond):
        return evaluate_measurement(parse_meas(f".meas ac w WHEN vr(x)=1 {cond}"), f, s).value

    assert when("") == 1.5
    assert when("RISE=2") == 3.5
    assert when("FALL=2") == 4.5
    assert when("CROSS=3") == 3.5
    assert when("RISE=LAST") == 7.5
    assert when("FALL=LAST") == 8.5
    assert when("CROSS=LAST") == 8.5
    assert when("FROM=3 RISE=1") == 3.5
    assert when("TO=5 CROSS=LAST") == 4.5
    with pytest.raises(MeasureError, match="no RISE=5"):
        when("RISE=5")


def test_param_sees_results_and_parameters_and_runs_after_the_others():
    f = np.linspace(1.0, 5.0, 5)
    s = Signals(5, {"x": f + 0j}, {})
    lines = [".meas ac q param='a*k'", ".meas ac a FIND vr(x) AT=2.5", ".meas ac w WHEN vr(x)={k}"]
    rep = run_measures([parse_meas(l) for l in lines], f, s, evaluate=evaluate, params={"K": 3.0})
    assert [(r.name, r.value) for r in rep.results] == [("q", 7.5), ("a", 2.5), ("w", 3.0)]
    rep = run_measures([parse_meas(".meas ac q param='nope*2'")], f, s, evaluate=evaluate)
    assert not rep.results and "nope" in rep.failures[0].message
    with pytest.raises(MeasureError, match="evaluator"):
        evaluate_measurement(parse_meas(".meas ac w WHEN vr(x)={k}"), f, s)


def test_failures_name_the_measurement_and_location():
    f = np.array([100.0, 200.0])
    s = Signals(2, {"x": np.array([1.0, 2.0]) + 0j}, {})
    loc = Location("deck.cir", 7)
    rep = run_measures([parse_meas(".meas ac far FIND vr(x) AT=1k", loc),
                        parse_meas(".meas ac ok FIND vr(x) AT=150", loc)], f, s)
    assert [r.name for r in rep.results] == ["ok"]
    assert str(rep.failures[0]).startswith("deck.cir:7: far: FIND vr(x) AT=1000: outside the sweep 100 .. 200 Hz")
    with pytest.raises(MeasureError, match="no node named 'y'"):
        evaluate_measurement(parse_meas(".meas ac m MAX vm(y)"), f, s)
    with pytest.raises(MeasureError, match="dB is undefined"):
        evaluate_measurement(parse_meas(".meas ac m MAX vdb(0)"), f, s)


def test_lines_and_json():
    f = np.linspace(1.0, 5.0, 5)
    s = Signals(5, {"x": f + 0j}, {})
    r = evaluate_measurement(parse_meas(".meas ac Peak MAX vr(x)"), f, s)
    assert r.line() == "peak                =  5.000000e+00 at=  5.000000e+00"
    assert r.as_dict() == {"value": 5.0, "at": 5.0}
    r = evaluate_measurement(parse_meas(".meas ac w WHEN vr(x)=2.5"), f, s)
    assert r.line() == "w                   =   2.50000e+00"
    assert format_report(run_measures([parse_meas(".meas ac w WHEN vr(x)=2.5")], f, s)) == \
        "\n  Measurements for AC Analysis\n\nw                   =   2.50000e+00\n\n"


# ---- the parser ---------------------------------------------------------------------------

def test_meas_analysis():
    assert meas_analysis(".meas TRAN t1 FIND v(out) AT=1m") == "tran"
    assert meas_analysis(".measure ac x MAX vm(out)") == "ac"
    assert meas_analysis(".meas") is None


@pytest.mark.parametrize("line, match", [
    (".meas tran t FIND v(out) AT=1m", "only .meas ac"),
    (".meas ac", "result name"),
    (".meas ac x", "expected FIND"),
    (".meas ac x FIND vdb(out) AT 1k", "write AT=f"),
    (".meas ac x FIND vdb(out)", "expected AT=f or WHEN"),
    (".meas ac x FIND vdb(out) AT=1k FROM=1", "AT= excludes FROM="),
    (".meas ac x WHEN vdb(out)=-3 RISE=1 FALL=2", "only one of RISE"),
    (".meas ac x WHEN vdb(out)=-3 RISE=0", "positive integer"),
    (".meas ac x WHEN vdb(out)=-3 RISE=1.5", "positive integer"),
    (".meas ac x WHEN vdb(out)=-3 TD=1", "TD="),
    (".meas ac x WHEN vdb(out)=-3 TO=0", "TO= must be > 0"),
    (".meas ac x WHEN vdb(out)=-3 FROM=2k TO=1k", "above TO"),
    (".meas ac x WHEN vdb(out)=v(in)", "two vectors"),
    (".meas ac x WHEN vdb(out)=-3 LAST", "CROSS=LAST"),
    (".meas ac x WHEN vdb(out)=-3 RISE=1 RISE=2", "given twice"),
    (".meas ac x WHEN vdb(out)=-3 FOO=2", "unknown FOO="),
    (".meas ac x WHEN vdb(out)", "expected WHEN P=value"),
    (".meas ac x MAX vdb(out) RISE=1", "do not apply"),
    (".meas ac x MAX vdb(out) VAL=1", "VAL= belongs"),
    (".meas ac x MAX im(v1)", "unknown function 'im'"),
    (".meas ac x DERIV vdb(out) AT=1k", "not supported"),
    (".meas ac x FOO vdb(out)", "unknown function"),
    (".meas ac x TRIG vdb(out) VAL=-3 RISE=1", "TRIG without TARG"),
    (".meas ac x TRIG vdb(out) RISE=1 TARG vdb(out) VAL=-3 FALL=1", "VAL= is missing"),
    (".meas ac x TRIG vdb(out) VAL=-3 TARG vdb(out) VAL=-3 FALL=1", "RISE=, FALL= or CROSS= must"),
    (".meas ac x TRIG vdb(out) VAL=-3 RISE=1 TARG AT=20k", "crashes"),
    (".meas ac x TRIG AT=1k VAL=2 TARG vdb(out) VAL=-3 FALL=1", "AT= takes no VAL="),
    (".meas ac x FIND vdb(out) AT=1k junk", "unexpected 'junk'"),
    (".meas ac x TRIG AT=1k FROM=2 TARG vdb(out) VAL=-3 FALL=1", "AT= excludes FROM="),
    (".meas ac x WHEN vdb(out)=-3 FROM=abc+", "expected a number"),
    (".meas ac x param='a", "unterminated"),
])
def test_refused_lines(line, match):
    with pytest.raises(NetlistError, match=match) as info:
        parse_meas(line, Location("d.cir", 3))
    assert info.value.location == Location("d.cir", 3)


def test_values_with_suffixes_and_expressions():
    m = parse_meas(".meas ac x WHEN vdb(out)={g-3} FROM=1.5kHz TO=thr")
    assert m.when.start == 1500.0 and m.when.value.text == "g-3" and m.when.stop.text == "thr"
    f = np.linspace(1000.0, 5000.0, 5)
    s = Signals(5, {"out": 10 ** (np.linspace(0, -1, 5) / 20 * 10) + 0j}, {})
    r = evaluate_measurement(m, f, s, evaluate=evaluate, params={"g": -1.0, "thr": 4e3})
    db = np.linspace(0, -10, 5)
    assert r.value == pytest.approx(_linear_crossing(f, db, -4.0, 1), rel=1e-12)
