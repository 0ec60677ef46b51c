"""Raw files against ngspice-39: our writer's bytes equal the ones ngspice writes for the
same vectors; ``analyzer sweep -o FILE.raw`` holds the vectors ngspice writes for the same
deck, with the same numbers; ngspice's ``load`` and spicelib's ``RawRead`` (independent
readers) read our files back."""
from __future__ import annotations

import re
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest

from analyzer.cli import main
from analyzer.output.rawfile import RawFileError, RawPlot, RawVector, raw_bytes, raw_date
from ngspice_run import read_binary_raw, run, wrdata_columns

RLC = """RLC test deck
V1 in 0 AC 1
R1 in mid 10
L1 mid out 1m
C1 out 0 1u
R2 out 0 1k
.ac {ac}
{extra}
.end
"""

#: made up: a subcircuit (ngspice's x1.m, l.x1.l1 names), every element with a branch current
MIXED = """mixed deck
.subckt filt a b
R1 a m 100
L1 m b 1m
C1 m 0 1u
.ends
V1 in 0 AC 1 30
X1 in out filt
R2 out 0 50
E1 e 0 out 0 2.5
R3 e f 1k
H1 f 0 V1 7
Lx out 0 4m
.ac {ac}
.end
"""
#: the frequency's imaginary part in ngspice-39's batch raw files is uninitialised memory
_ASCII_POINT_RE = re.compile(r"^(\d+\t\t[^,\n]+),[^\n]*$", re.MULTILINE)


def _ngspice_date(header: bytes) -> datetime:
    line = next(l for l in header.decode().splitlines() if l.startswith("Date: "))
    return datetime.strptime(" ".join(line[6:].split()), "%a %b %d %H:%M:%S %Y")


def _vectors(written: list[str], data: np.ndarray) -> list[RawVector]:
    """ngspice's ``v(x)`` / ``i(x)`` columns as our vectors, in ngspice's order."""
    out = []
    for k, w in enumerate(written[1:], start=1):
        m = re.fullmatch(r"([vi])\((.+)\)", w)
        assert m, w
        out.append(RawVector(m.group(2), "voltage" if m.group(1) == "v" else "current", data[:, k]))
    return out


@pytest.mark.parametrize("ac", ["dec 5 1k 100k", "lin 7 0 3k", "oct 3 100 1600"])
def test_binary_bytes_equal_ngspice(tmp_path: Path, ac: str):
    run(RLC.format(ac=ac, extra=""), tmp_path, "-r", "ng.raw")
    theirs = (tmp_path / "ng.raw").read_bytes()
    written, data = read_binary_raw(theirs)
    assert written == ["frequency", "v(in)", "v(mid)", "v(out)", "i(l1)", "i(v1)"]
    at = theirs.index(b"Binary:\n") + 8
    plot = RawPlot("rlc test deck", data[:, 0].real, _vectors(written, data), log_scale=not ac.startswith("lin"))
    ours = raw_bytes([plot], binary=True, date=_ngspice_date(theirs[:at]))
    assert ours[:at] == theirs[:at]  # the whole header, byte for byte
    # the data, with ngspice's garbage in the frequency's imaginary slot replaced by our 0
    body = np.frombuffer(theirs, dtype="<f8", offset=at).reshape(data.shape[0], len(written), 2).copy()
    body[:, 0, 1] = 0.0
    assert ours[at:] == body.tobytes()


@pytest.mark.parametrize("ac", ["dec 5 1k 100k", "lin 4 10 40"])
def test_ascii_text_equals_ngspice(tmp_path: Path, ac: str):
    run(RLC.format(ac=ac, extra=""), tmp_path, "-r", "bin.raw")
    written, data = read_binary_raw((tmp_path / "bin.raw").read_bytes())
    run(RLC.format(ac=ac, extra=".options filetype=ascii"), tmp_path, "-r", "asc.raw")
    theirs = (tmp_path / "asc.raw").read_text()
    assert "Values:\n" in theirs
    theirs = _ASCII_POINT_RE.sub(r"\1,0.000000000000000e+00", theirs)
    plot = RawPlot("rlc test deck", data[:, 0].real, _vectors(written, data), log_scale=ac.startswith("dec"))
    assert raw_bytes([plot], binary=False, date=_ngspice_date(theirs.encode())).decode() == theirs


def test_date_line_is_asctime_with_two_blanks():
    assert raw_date(datetime(2026, 3, 6, 9, 5, 7)) == "Fri Mar  6 09:05:07  2026"
    assert raw_date(datetime(2023, 12, 16, 12, 16, 21)) == "Sat Dec 16 12:16:21  2023"


@pytest.mark.parametrize("ac", ["dec 7 10 100k", "lin 9 50 5k"])
def test_sweep_raw_has_ngspices_vectors_and_numbers(tmp_path: Path, ac: str):
    """The same deck through ngspice (-r) and `analyzer sweep -o`: the same vector names,
    the same frequencies (bit for bit), the same values (two solvers: ~1e-12)."""
    deck = MIXED.format(ac=ac)
    run(deck, tmp_path, "-r", "ng.raw")
    ng_names, ng = read_binary_raw((tmp_path / "ng.raw").read_bytes())
    assert main(["sweep", str(tmp_path / "deck.cir"), "-o", str(tmp_path / "ours.raw")]) == 0
    names, ours = read_binary_raw((tmp_path / "ours.raw").read_bytes())
    assert sorted(names) == sorted(ng_names)
    assert {"v(x1.m)", "i(l.x1.l1)", "i(e1)", "i(h1)", "i(v1)", "i(lx)"} <= set(names)
    assert ours[:, 0].tolist() == ng[:, 0].real.tolist()
    for k, name in enumerate(names[1:], start=1):
        theirs = ng[:, ng_names.index(name)]
        np.testing.assert_allclose(ours[:, k], theirs, rtol=1e-9, atol=1e-12 * np.abs(theirs).max(),
                                   err_msg=name)


def _load_in_ngspice(tmp_path: Path, raw: Path, vectors: list[str], plot: str | None = None) -> np.ndarray:
    setplot = f"setplot {plot}\n" if plot else ""
    deck = (".title load test\n.control\nset numdgt=17\nset wr_singlescale\n"
            f"load {raw.name}\n{setplot}wrdata back.txt {' '.join(vectors)}\nquit\n.endc\n.end\n")
    out = run(deck, tmp_path, name="load.cir")
    assert "error" not in out.lower(), out
    return wrdata_columns(tmp_path / "back.txt")


@pytest.mark.parametrize("ascii_", [False, True])
def test_ngspice_loads_the_sweeps_raw_file(tmp_path: Path, ascii_: bool):
    deck = tmp_path / "m.cir"
    deck.write_text(MIXED.format(ac="dec 4 10 10k"))
    path = tmp_path / "ours.raw"
    assert main(["sweep", str(deck), "-o", str(path)] + (["--ascii"] if ascii_ else [])) == 0
    assert path.read_bytes().count(b"Values:\n" if ascii_ else b"Binary:\n") == 1
    # our numbers, from the binary file read by numpy alone
    main(["sweep", str(deck), "-o", str(tmp_path / "ref.raw")])
    names, ref = read_binary_raw((tmp_path / "ref.raw").read_bytes())
    want = ["v(x1.m)", "i(l.x1.l1)", "i(h1)"]
    cols = _load_in_ngspice(tmp_path, path, want)
    assert cols.shape == (ref.shape[0], 1 + 2 * len(want))
    rtol = 1e-15 if ascii_ else 0  # ASCII carries 16 significant digits
    np.testing.assert_allclose(cols[:, 0], ref[:, 0].real, rtol=rtol)
    for k, name in enumerate(want):
        np.testing.assert_allclose(cols[:, 1 + 2 * k] + 1j * cols[:, 2 + 2 * k], ref[:, names.index(name)],
                                   rtol=rtol, atol=0)


def test_ngspice_and_spicelib_read_two_plots_from_one_file(tmp_path: Path):
    from spicelib import RawRead

    f = np.array([1.0, 2.0, 3.0])
    plots = [RawPlot("step 1", f, [RawVector("out", "voltage", f * 1.0)]),
             RawPlot("step 2", f, [RawVector("out", "voltage", f * 10.0 + 1j)])]
    (tmp_path / "two.raw").write_bytes(raw_bytes(plots))
    p1 = _load_in_ngspice(tmp_path, tmp_path / "two.raw", ["v(out)"], plot="ac1")
    p2 = _load_in_ngspice(tmp_path, tmp_path / "two.raw", ["v(out)"])  # the last one loaded
    assert (p1[:, 1] + 1j * p1[:, 2]).tolist() == f.tolist()
    assert (p2[:, 1] + 1j * p2[:, 2]).tolist() == (f * 10 + 1j).tolist()
    raw = RawRead(str(tmp_path / "two.raw"), verbose=False, dialect="ngspice")
    assert raw.get_trace("v(out)").get_wave(0).tolist() == f.tolist()


@pytest.mark.parametrize("ascii_", [False, True])
def test_spicelib_reads_the_sweeps_raw_file(tmp_path: Path, ascii_: bool):
    from spicelib import RawRead

    deck = tmp_path / "m.cir"
    deck.write_text(MIXED.format(ac="dec 5 10 10k"))
    main(["sweep", str(deck), "-o", str(tmp_path / "ref.raw")])
    names, ref = read_binary_raw((tmp_path / "ref.raw").read_bytes())
    path = tmp_path / "ours.raw"
    assert main(["sweep", str(deck), "-o", str(path)] + (["--ascii"] if ascii_ else [])) == 0
    # ngspice-39 writes no "Command:" line, so spicelib needs the dialect named, as for
    # ngspice's own raw files
    raw = RawRead(str(path), verbose=False, dialect="ngspice")
    assert [n.lower() for n in raw.get_trace_names()] == names
    rtol = 1e-15 if ascii_ else 0
    for k, name in enumerate(names):
        np.testing.assert_allclose(np.asarray(raw.get_trace(name).get_wave(), dtype=complex),
                                   ref[:, k], rtol=rtol, atol=0, err_msg=name)


def test_probes_choose_the_vectors(tmp_path: Path, capsys):
    deck = tmp_path / "m.cir"
    deck.write_text(MIXED.format(ac="lin 5 100 500"))
    path = tmp_path / "p.raw"
    assert main(["sweep", str(deck), "-o", str(path), "--probe", "vdb(out)", "--probe", "I(H1)",
                 "--probe", "v(in,x1.m)", "--probe", "out", "--plot", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # the raw file and its plot
    assert "note: the raw file holds the vectors vdb(out), v(in,x1.m) are formed from" in capsys.readouterr().err
    names, data = read_binary_raw(path.read_bytes())
    assert names == ["frequency", "v(out)", "v(in)", "v(x1.m)", "i(h1)"]
    main(["sweep", str(deck), "-o", str(tmp_path / "all.raw")])
    all_names, full = read_binary_raw((tmp_path / "all.raw").read_bytes())
    for k, n in enumerate(names):
        assert data[:, k].tolist() == full[:, all_names.index(n)].tolist()


def test_raw_errors(tmp_path: Path, capsys):
    deck = tmp_path / "m.cir"
    deck.write_text(MIXED.format(ac="lin 5 100 500"))
    assert main(["sweep", str(deck), "-o", str(tmp_path / "x.csv"), "--ascii"]) == 2
    assert "--ascii: only for a raw file" in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()
    f = np.array([1.0])
    with pytest.raises(RawFileError, match="both be written as v\\(a\\)"):
        raw_bytes([RawPlot("t", f, [RawVector("A", "voltage", f), RawVector("a", "voltage", f)])])
    with pytest.raises(RawFileError, match="cannot carry"):
        raw_bytes([RawPlot("t", f, [RawVector("a b", "voltage", f)])])
    with pytest.raises(ValueError, match="shape"):
        raw_bytes([RawPlot("t", f, [RawVector("a", "voltage", np.ones(2))])])


def test_a_stepped_sweep_writes_one_plot_per_run_equal_to_ngspice(tmp_path: Path, capsys):
    """``.step`` to a raw file: one AC plot per run, in the runs' order; each plot, loaded by
    ngspice itself, equals ngspice's own sweep of the deck with that run's value written in."""
    deck = (Path(__file__).parent.parent / "netlists" / "ngspice_step_meas.cir").read_text()
    src = tmp_path / "lc.cir"
    src.write_text(deck)
    path = tmp_path / "lc.raw"
    assert main(["sweep", str(src), "--probe", "out", "-o", str(path)]) == 0
    assert "the .meas lines are not evaluated for a raw-file output" in capsys.readouterr().err
    assert path.read_bytes().count(b"Binary:\n") == 3
    for k, rl in enumerate((25, 50, 100), start=1):
        ours = _load_in_ngspice(tmp_path, path, ["v(out)"], plot=f"ac{k}")
        one = re.sub(r"^\.step .*$", "", deck, flags=re.M).replace("rl=50", f"rl={rl}")
        one = re.sub(r"^\.meas .*$", "", one, flags=re.M)
        run(one, tmp_path, "-r", f"ng{rl}.raw", name=f"ng{rl}.cir")
        names, ref = read_binary_raw((tmp_path / f"ng{rl}.raw").read_bytes())
        np.testing.assert_array_equal(ours[:, 0], ref[:, names.index("frequency")].real)
        np.testing.assert_allclose(ours[:, 1] + 1j * ours[:, 2], ref[:, names.index("v(out)")], rtol=1e-9, atol=0)


def test_a_stepped_raw_file_refuses_a_plot(tmp_path: Path, capsys):
    src = tmp_path / "lc.cir"
    src.write_text((Path(__file__).parent.parent / "netlists" / "ngspice_step_meas.cir").read_text())
    assert main(["sweep", str(src), "-o", str(tmp_path / "lc.raw"), "--plot", str(tmp_path / "p.png")]) == 2
    assert "--plot with a stepped sweep to a raw file" in capsys.readouterr().err
    assert not (tmp_path / "lc.raw").exists() and not (tmp_path / "p.png").exists()
