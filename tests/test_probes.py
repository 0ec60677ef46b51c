"""Probe expressions: the grammar, and the quantities against ngspice-39's own
``vdb() vp() vm() vr() vi()``, ``v(a,b)`` and ``i()`` of the same vectors, bit for bit."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import ngspice_run
from analyzer.analysis.probes import (
    Probe, ProbeError, Signals, check_probe, parse_probe, probe_values, quantity_values,
)
from analyzer.cli import main
from ngspice_run import read_binary_raw, run, wrdata_columns


@pytest.mark.parametrize("text, kind, nodes, element, quantity, bare", [
    ("out", "voltage", ("out",), None, "complex", True),
    ("  OUT ", "voltage", ("out",), None, "complex", True),
    ("gnd", "voltage", ("0",), None, "complex", True),
    ("x1.n", "voltage", ("x1.n",), None, "complex", True),
    ("vdb", "voltage", ("vdb",), None, "complex", True),  # a node that happens to be called vdb
    ("v(out)", "voltage", ("out",), None, "complex", False),
    ("V(Out)", "voltage", ("out",), None, "complex", False),
    ("v( a , B )", "voltage", ("a", "b"), None, "complex", False),
    ("v(a,GND)", "voltage", ("a", "0"), None, "complex", False),
    ("vm(out)", "voltage", ("out",), None, "mag", False),
    ("VDB(out)", "voltage", ("out",), None, "db", False),
    ("vp(a,b)", "voltage", ("a", "b"), None, "phase", False),
    ("vr(out)", "voltage", ("out",), None, "real", False),
    ("Vi(out)", "voltage", ("out",), None, "imag", False),
    ("i(V1)", "current", (), "v1", "complex", False),
    ("I( lsh )", "current", (), "lsh", "complex", False),
    ("i(L.X1.L2)", "current", (), "l.x1.l2", "complex", False),
])
def test_grammar(text, kind, nodes, element, quantity, bare):
    p = parse_probe(text)
    assert (p.kind, p.nodes, p.element, p.quantity, p.bare) == (kind, nodes, element, quantity, bare)
    assert p.text == text.strip()


def test_canonical_keys():
    assert parse_probe("VDB( Out )").key == "vdb(out)"
    assert parse_probe("v(A,b)").key == "v(a,b)"
    assert parse_probe("out").key == "v(out)"
    assert parse_probe("I(V1)").key == "i(v1)"
    assert parse_probe("vdb(out)").is_complex is False
    assert parse_probe("v(out)").is_complex and parse_probe("i(v1)").is_complex


@pytest.mark.parametrize("text, match", [
    ("", "empty"),
    ("v()", "empty node"),
    ("v(a,)", "empty node"),
    ("v(a,b,c)", "one node or two"),
    ("i(a,b)", "one element"),
    ("i()", "invalid element"),
    ("im(v1)", "unknown function 'im'"),
    ("idb(v1)", "unknown function"),
    ("ip(v1)", "unknown function"),
    ("mag(v(out))", "unknown function"),
    ("v(out", "expected NODE"),
    ("a,b", "expected NODE"),
    ("v(a b)", "invalid node name"),
    ("v(a=b)", "invalid node name"),
])
def test_bad_probes_are_refused(text, match):
    with pytest.raises(ProbeError, match=match):
        parse_probe(text)


def test_check_probe_names_what_is_missing():
    nodes, branches = {"in", "out"}, {"V1", "L1"}
    for ok in ("out", "v(in,out)", "vdb(0,out)", "i(v1)", "I(l1)"):
        check_probe(parse_probe(ok), nodes, branches)
    with pytest.raises(ProbeError, match="no node named 'mid'"):
        check_probe(parse_probe("vdb(mid)"), nodes, branches)
    with pytest.raises(ProbeError, match="no element 'r1' with a branch current"):
        check_probe(parse_probe("i(R1)"), nodes, branches)


def test_quantities_closed_form():
    z = np.array([3 + 4j, -1 + 0j, -1e-300j, 1j])
    np.testing.assert_array_equal(quantity_values("mag", z), [5, 1, 1e-300, 1])
    np.testing.assert_array_equal(quantity_values("real", z), z.real)
    np.testing.assert_array_equal(quantity_values("imag", z), z.imag)
    np.testing.assert_allclose(quantity_values("db", z), [20 * np.log10(5), 0, -6000, 0], rtol=1e-15)
    # atan2: (-pi, pi], the negative real axis is +pi
    np.testing.assert_array_equal(quantity_values("phase", z),
                                  [np.arctan2(4, 3), np.pi, -np.pi / 2, np.pi / 2])
    np.testing.assert_allclose(quantity_values("phase", z, degrees=True), [53.13010235415598, 180, -90, 90],
                               rtol=1e-15)
    with pytest.raises(ProbeError, match="vdb\\(x\\): magnitude 0 at point 1"):
        quantity_values("db", np.array([1, 0j]), what="vdb(x)")


def test_signals_ground_and_unknown_names():
    s = Signals(2, {"a": np.array([1 + 1j, 2])}, {"V1": np.array([1j, 1j])})
    np.testing.assert_array_equal(probe_values(parse_probe("v(0,a)"), s), [-1 - 1j, -2])
    np.testing.assert_array_equal(probe_values(parse_probe("i(v1)"), s), [1j, 1j])
    with pytest.raises(ProbeError, match="no node named 'b'"):
        probe_values(parse_probe("vm(b)"), s)
    with pytest.raises(ProbeError, match="'l1' has no branch current"):
        probe_values(parse_probe("i(L1)"), s)


# ---- against ngspice ------------------------------------------------------------

DECK = """probe test: RLC low-pass and an RC after it (phase beyond -pi)
V1 in 0 AC 1
R1 in mid 10
L1 mid out 1m
C1 out 0 1u
R2 out 0 1k
R3 out o3 100
C3 o3 0 1u
.ac dec 7 100 1meg
{control}
.end
"""
EXPRESSIONS = ["vdb(out)", "vp(out)", "vm(out)", "vr(out)", "vi(out)", "v(mid,out)", "vdb(mid,out)",
               "vp(o3)", "vp(in,o3)", "vm(mid,in)", "i(v1)", "i(l1)"]


@pytest.fixture(scope="module")
def ngspice_results(tmp_path_factory):
    ngspice_run.require_ngspice()
    tmp = tmp_path_factory.mktemp("probes")
    control = "\n".join([
        ".control", "run", "set numdgt=17", "set wr_singlescale", "write vectors.raw",
        f"wrdata rad.txt {' '.join(EXPRESSIONS)}",
        "set units=degrees", "wrdata deg.txt vp(out) vp(o3) vp(in,o3)", "quit", ".endc"])
    run(DECK.format(control=control), tmp)
    names, data = read_binary_raw((tmp / "vectors.raw").read_bytes())
    vectors = {n: data[:, k] for k, n in enumerate(names)}
    return vectors, wrdata_columns(tmp / "rad.txt"), wrdata_columns(tmp / "deg.txt")


def _columns(table: np.ndarray, probes: list[Probe]) -> list[np.ndarray]:
    """Split wrdata's single-scale columns: one per real vector, re+im per complex one."""
    out, k = [], 1
    for p in probes:
        if p.is_complex:
            out.append(table[:, k] + 1j * table[:, k + 1])
            k += 2
        else:
            out.append(table[:, k])
            k += 1
    assert k == table.shape[1]
    return out


def _signals(vectors: dict[str, np.ndarray]) -> Signals:
    f = vectors["frequency"]
    volts = {n[2:-1]: v for n, v in vectors.items() if n.startswith("v(")}
    amps = {n[2:-1]: v for n, v in vectors.items() if n.startswith("i(")}
    return Signals(f.size, volts, amps)


def test_quantities_equal_ngspice(ngspice_results):
    vectors, rad, _ = ngspice_results
    probes = [parse_probe(e) for e in EXPRESSIONS]
    source = _signals(vectors)
    for p, theirs in zip(probes, _columns(rad, probes)):
        mine = probe_values(p, source)
        assert mine.dtype == (complex if p.is_complex else float)
        np.testing.assert_allclose(mine, theirs, rtol=0, atol=0, err_msg=p.text)
    # the test covers a phase that wraps: v(o3) goes past -pi and comes back near +pi/2,
    # and ngspice does not unwrap it either
    phase = probe_values(parse_probe("vp(o3)"), source)
    assert np.abs(np.diff(phase)).max() > np.pi and np.all(np.abs(phase) <= np.pi)


def test_phase_in_degrees_equals_ngspice_units_degrees(ngspice_results):
    vectors, _, deg = ngspice_results
    source = _signals(vectors)
    for k, text in enumerate(["vp(out)", "vp(o3)", "vp(in,o3)"], start=1):
        np.testing.assert_allclose(probe_values(parse_probe(text), source, degrees=True), deg[:, k],
                                   rtol=0, atol=0, err_msg=text)


# ---- the command line against ngspice on the same deck --------------------------------

def test_sweep_probes_equal_ngspice(ngspice_results, tmp_path, capsys):
    # our solver (not ngspice's vectors) through `analyzer sweep --probe`: the circuit core
    # agrees with ngspice to ~1e-10; the CSV columns are named by the expressions as given
    vectors, rad, _ = ngspice_results
    deck = tmp_path / "deck.cir"
    deck.write_text(DECK.format(control=""))
    argv = ["sweep", str(deck)] + [a for e in EXPRESSIONS for a in ("--probe", e.upper() if e == "i(l1)" else e)]
    assert main(argv) == 0
    rows = list(csv.reader(capsys.readouterr().out.splitlines()))
    header, table = rows[0], np.array(rows[1:], dtype=float)
    np.testing.assert_array_equal(table[:, 0], vectors["frequency"].real)  # ngspice's points, bit for bit
    probes = [parse_probe(e) for e in EXPRESSIONS]
    k = 1
    for p, theirs in zip(probes, _columns(rad, probes)):
        name = "I(L1)" if p.text == "i(l1)" else p.text
        if p.is_complex:
            assert header[k:k + 2] == [f"{name}_re", f"{name}_im"]
            mine = table[:, k] + 1j * table[:, k + 1]
            k += 2
            scale = np.abs(theirs).max()
            np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-9 * scale, err_msg=p.text)
        else:
            assert header[k] == name
            mine = table[:, k]
            k += 1
            if p.quantity == "phase":  # an angle: compare on the circle
                assert np.abs(np.angle(np.exp(1j * (mine - theirs)))).max() < 1e-9, p.text
            else:
                np.testing.assert_allclose(mine, theirs, rtol=1e-9, atol=1e-9, err_msg=p.text)
    assert k == len(header)


def test_sweep_probe_json_and_degrees(ngspice_results, tmp_path):
    vectors, _, deg = ngspice_results
    deck = tmp_path / "deck.cir"
    deck.write_text(DECK.format(control=""))
    out = tmp_path / "out.json"
    assert main(["sweep", str(deck), "--probe", "vp(out)", "--probe", "vp(o3)", "--probe", "vp(in,o3)",
                 "--probe", "out", "--probe", "i(v1)", "--degrees", "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert set(doc) == {"frequency_hz", "voltages", "probes", "solver"}
    assert list(doc["voltages"]) == ["out"] and set(doc["voltages"]["out"]) == {"re", "im"}
    for k, text in enumerate(["vp(out)", "vp(o3)", "vp(in,o3)"], start=1):
        mine = np.array(doc["probes"][text])  # a real quantity: a plain list of numbers
        assert np.abs((mine - deg[:, k] + 180) % 360 - 180).max() < 1e-7, text
    i = doc["probes"]["i(v1)"]
    np.testing.assert_allclose(np.array(i["re"]) + 1j * np.array(i["im"]), vectors["i(v1)"],
                               rtol=0, atol=1e-9 * np.abs(vectors["i(v1)"]).max())


def test_sweep_probe_errors(tmp_path, capsys):
    deck = tmp_path / "deck.cir"
    deck.write_text(DECK.format(control=""))
    for probe, words in [("vdb(nowhere)", "no node named 'nowhere'"), ("i(R1)", "no element 'r1'"),
                         ("mag(out)", "unknown function 'mag'"), ("v(a,b,c)", "one node or two")]:
        assert main(["sweep", str(deck), "--probe", probe]) == 2
        err = capsys.readouterr().err
        assert len(err.splitlines()) == 1 and words in err and f"--probe {probe}" in err
    assert main(["sweep", str(deck), "--probe", "vdb(out)", "--probe", "VDB(out)"]) == 0  # as given: two
    assert main(["sweep", str(deck), "--probe", "vdb(out)", "--probe", "vdb(out)"]) == 2
    assert "given twice" in capsys.readouterr().err


def test_csv_header_with_a_comma_is_quoted(tmp_path, capsys):
    deck = tmp_path / "deck.cir"
    deck.write_text(DECK.format(control=""))
    assert main(["sweep", str(deck), "--probe", "vm(in,out)"]) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0] == 'frequency_hz,"vm(in,out)"'
    assert next(csv.reader(text.splitlines())) == ["frequency_hz", "vm(in,out)"]
