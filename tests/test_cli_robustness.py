"""Bad input never gives a traceback: one line ``FILE:LINE: what is wrong`` on stderr,
exit status 2, no output file. Each case here is an input that once escaped as an
uncaught exception (or a wrong answer) from the CLI."""
from __future__ import annotations

import math
import warnings
from pathlib import Path

import pytest

from analyzer.cli import main

ROOT = Path(__file__).resolve().parent.parent


def fails(capsys, argv: list[str]) -> str:
    """Run the CLI in-process; assert exit 2 with a one-line message; return it."""
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1, err
    return lines[0]


def deck(tmp_path: Path, text: str, name: str = "deck.cir") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


# ---- nesting beyond Python's recursion limit -------------------------------------------

def test_deep_expression_is_a_message(tmp_path, capsys):
    p = deck(tmp_path, "t\nI1 0 a AC 1\nR1 a 0 {" + "-" * 3000 + "1}\n")
    msg = fails(capsys, ["sweep", p, "--start", "1", "--stop", "2"])
    assert msg.startswith(f"{p}:3: R1: resistance:") and "nested more than" in msg


def test_deep_parentheses_still_evaluate():
    from analyzer.circuit.expr import MAX_DEPTH, evaluate

    assert evaluate("(" * (MAX_DEPTH - 1) + "2" + ")" * (MAX_DEPTH - 1), {}) == 2.0
    assert evaluate("1" + "+1" * 5000, {}) == 5001.0  # long, but not deep


def test_deep_subckt_definitions(tmp_path, capsys):
    n = 300
    lines = ["t"] + [f".subckt s{i} a b" for i in range(n)] + ["R1 a b 1"] + [".ends"] * n
    p = deck(tmp_path, "\n".join(lines + ["I1 0 a AC 1", "R0 a 0 1"]) + "\n")
    assert "definitions nested more than" in fails(capsys, ["sweep", p, "--start", "1", "--stop", "2"])


def test_deep_subckt_instances(tmp_path, capsys):
    n = 1000
    lines = ["t"]
    for i in range(n):
        lines += [f".subckt s{i} a b", f"X1 a b s{i + 1}" if i < n - 1 else "R1 a b 1", ".ends"]
    p = deck(tmp_path, "\n".join(lines + ["I1 0 a AC 1", "R0 a 0 1", "X0 a 0 s0"]) + "\n")
    assert "instances nested more than" in fails(capsys, ["resonances", p, "--start", "1", "--stop", "2"])


def test_deep_subckt_instances_within_the_limit(tmp_path):
    from analyzer.circuit.netlist import MAX_NESTING, parse

    n = MAX_NESTING
    lines = ["t"]
    for i in range(n):
        lines += [f".subckt s{i} a b",
                  f"X1 a b s{i + 1}" if i < n - 1 else "R1 a b {" + "(" * 90 + "1" + ")" * 90 + "}",
                  ".ends"]
    c = parse("\n".join(lines + ["X0 a 0 s0"]) + "\n")
    assert len(c) == 1


def test_deep_includes(tmp_path, capsys):
    n = 1200
    for i in range(1, n):
        (tmp_path / f"inc{i}.cir").write_text(f".include inc{i + 1}.cir\n")
    (tmp_path / f"inc{n}.cir").write_text("R2 a 0 1\n")
    p = deck(tmp_path, "t\n.include inc1.cir\nI1 0 a AC 1\n")
    assert "nested more than" in fails(capsys, ["export-spice", p, "-o", tmp_path / "x.cir"])
    assert not (tmp_path / "x.cir").exists()


# ---- resonances -----------------------------------------------------------------------------

def test_table_of_a_lossy_circuit_with_an_undamped_mode(tmp_path, capsys):
    # a damped tank driven at a, a separate lossless tank at b: Q is None for the second
    p = deck(tmp_path, "mixed\nI1 0 a AC 1\nR1 a 0 100\nL1 a 0 1m\nC1 a 0 1u\n"
                       "L2 b 0 1m\nC2 b 0 2u\n.ac dec 10 100 100k\n")
    assert main(["resonances", str(p)]) == 0
    rows = capsys.readouterr().out.splitlines()[2:]
    assert len(rows) == 2
    assert rows[0].split()[1:3] == ["3558.812717", "inf"]  # 1/(2π√(1m·2u))
    assert rows[1].split()[2] == "3.16228"  # Q = R√(C/L)


# ---- frequency axes ------------------------------------------------------------------------

@pytest.mark.parametrize("ac, fragment", [
    ("dec 10 1 1.7e308", "above the supported"),       # log of the end overflowed
    ("dec 10000 1e-300 1e90", "frequency points: at most"),  # ratio 1e390 overflowed
    ("lin 3 0 1.7e308", "above the supported"),        # 2π·f overflowed
    ("lin 1e30 1 10", "frequency points: at most"),    # numpy "maximum allowed size"
    ("dec 1000000000 1 10", "frequency points: at most"),
    ("dec 1e308 1 1e90", "frequency points: at most"),  # points × decades = inf
])
def test_bad_ac_line_is_located(tmp_path, capsys, ac, fragment):
    p = deck(tmp_path, f"t\nI1 0 a AC 1\nR1 a 0 1\n.ac {ac}\n")
    msg = fails(capsys, ["sweep", p, "-o", tmp_path / "out.csv"])
    assert msg.startswith(f"{p}:4: .ac: ") and fragment in msg
    assert not (tmp_path / "out.csv").exists()


@pytest.mark.parametrize("opts, fragment", [
    (["--points", "100000000"], "frequency points: at most"),
    (["--start", "1e200", "--stop", "1e201"], "above the supported"),
    (["--start", "10", "--stop", "1"], "fstart <= fstop"),
    (["--start", "0", "--spacing", "oct"], "positive start frequency"),
])
def test_bad_sweep_options(tmp_path, capsys, opts, fragment):
    deck_path = ROOT / "netlists" / "rlc_series.cir"
    msg = fails(capsys, ["sweep", deck_path, *opts])
    # (issue 15: every message names the user's file; this one began "sweep ...")
    assert msg.startswith(f"{deck_path}: sweep ") and fragment in msg


def test_resonance_band_above_the_limit(capsys):
    msg = fails(capsys, ["resonances", ROOT / "netlists" / "rlc_series.cir", "--start", "1",
                         "--stop", "1e300"])
    assert "above the supported" in msg


def test_wide_dec_sweep_counts_like_spice():
    from analyzer.circuit.frequencies import frequency_points

    f = frequency_points("dec", 2, 1e-300, 1e90)  # the ratio overflows a double
    assert f.size == 2 * 390 + 1 and f[-1] == pytest.approx(1e90, rel=1e-12)


# ---- the command line itself ------------------------------------------------------------

@pytest.mark.parametrize("argv", [
    ["sweep", "x.cir", "--points", "0"],
    ["sweep", "x.cir", "--start", "nan"],
    ["resonances"],
    ["bogus"],
    [],
])
def test_usage_errors_are_one_line(capsys, argv):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "error:" in err and "--help" in err


def test_dec_points_end_on_an_off_grid_fstop():
    # ngspice-39: floor(10·log10(999.5)) = 29 equal steps from 1 Hz to exactly 999.5 Hz
    from analyzer.circuit.frequencies import frequency_points

    f = frequency_points("dec", 10, 1.0, 999.5)
    assert f.size == 30 and f[-1] == 999.5
    assert f[1] == pytest.approx(999.5 ** (1 / 29), rel=1e-15)
    assert frequency_points("dec", 3, 1.0, 1.005).tolist() == [1.0]  # narrower than one step
    # the points are accumulated f <- f·r as ngspice's C loop does, not fstart·r**k
    f = frequency_points("dec", 10, 1.0, 1000.0)
    r, x, expected = math.exp(math.log(1000.0) / 30), 1.0, []
    for _ in range(31):
        expected.append(x)
        x *= r
    assert f.tolist() == expected and f[-1] == 1000.000000000002  # (ngspice-39 prints this too)


def test_resonance_band_from_zero_says_where_it_starts(capsys):
    # fmin = 0 searches from 1e-6·fmax: the 1.59 kHz resonance is below 1e4 Hz, and the
    # table used to claim "0 resonances in 0 .. 1e+10 Hz" without a word
    assert main(["resonances", str(ROOT / "netlists" / "rlc_series.cir"), "--start", "0",
                 "--stop", "1e10"]) == 0
    out, err = capsys.readouterr()
    assert "in 10000 .. 1e+10 Hz" in out.splitlines()[0]
    assert "warning: the band starts at 10000 Hz" in err


# ---- outputs ---------------------------------------------------------------------------------

def test_output_may_not_overwrite_the_input(tmp_path, capsys, monkeypatch):
    p = deck(tmp_path, (ROOT / "netlists" / "rlc_series.cir").read_text())
    before = p.read_text()
    monkeypatch.chdir(tmp_path)
    assert "is the input file" in fails(capsys, ["export-spice", p, "-o", "./deck.cir"])
    assert "is the input file" in fails(capsys, ["resonances", p, "-o", p])
    model = ROOT / "models" / "gopher_uniform.toml"
    assert "is the input file" in fails(capsys, ["build", model, "-o", model.parent / ".." / "models" / model.name])
    assert p.read_text() == before


def test_output_and_plot_differ(tmp_path, capsys):
    out = tmp_path / "x.csv"
    msg = fails(capsys, ["sweep", ROOT / "netlists" / "rlc_series.cir", "-o", out, "--plot", out])
    assert "--plot" in msg and not out.exists()


# ---- element values a double cannot carry through the solve -------------------------------

@pytest.mark.parametrize("cmd", ["sweep", "resonances"])
@pytest.mark.parametrize("text, line, name", [
    # lossless, certified reciprocal path: was a ValueError traceback (infs in eigh)
    ("t\nI1 0 a AC 1\nC1 a 0 1e308\nL1 a 0 1m\nC2 b 0 1u\nL2 a b 1m\n.ac dec 10 1 1e5\n", 3, "C1"),
    # the overflowing scaling made these "singular at every frequency"
    ("t\nV1 in 0 AC 1\nF1 a 0 V1 2\nL1 a c 1e308\nC1 c 0 1u\n.ac dec 5 100 1e5\n", 4, "L1"),
    # a near-short: RuntimeWarnings and a lost resonance
    ("t\nV1 in 0 AC 1\nRs a 0 1e-300\nR1 in a 10\nL1 a c 10m\nC1 c 0 1u\n.ac dec 5 100 1e5\n", 3, "Rs"),
])
def test_values_beyond_double_range(tmp_path, capsys, cmd, text, line, name):
    p = deck(tmp_path, text)
    msg = fails(capsys, [cmd, p])
    assert msg.startswith(f"{p}:{line}: {name}: ") and "outside the range" in msg


def test_extreme_but_allowed_values_do_not_crash(tmp_path, capsys):
    # QZ does not converge for this pencil (LinAlgError traceback before)
    p = deck(tmp_path, "t\nI1 0 a AC 1e100\nC1 a 0 1e100\nL1 a 0 1e50\nC2 b 0 1e100\nL2 a b 1e50\n"
                       "R1 b 0 1\nN1 b 0 c 0 1e100\nC3 c 0 1e-100\n")
    rc = main(["resonances", str(p), "--start", "1e90", "--stop", "1e100"])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.splitlines()) == 1 and "eigen-analysis failed" in err


# ---- line numbers and names ---------------------------------------------------------------

@pytest.mark.parametrize("sep", ["\x0c", "\x85", "\u2028", "\x1c", "\x0b"])
def test_only_line_feeds_and_returns_end_lines(tmp_path, capsys, sep):
    # str.splitlines() cut "* page break <FF> here" in two: "here" became an H element
    # and every later line number was one too high
    p = deck(tmp_path, f"t\n* page break {sep} here\nI1 0 a AC 1\nR1 a 0 -1\n")
    assert fails(capsys, ["sweep", p, "--start", "1", "--stop", "2"]).startswith(f"{p}:4: R1: ")


def test_carriage_returns_still_end_lines():
    from analyzer.circuit.netlist import parse, write

    c = parse("t\r\nR1 a 0 1\rR2 a 0 2\r\n")
    assert [e.name for e in c] == ["R1", "R2"]
    c.title = "form\x0cfeed"
    assert parse(write(c)).title == "form\x0cfeed"


@pytest.mark.parametrize("line, fragment", [
    ("R1 a v) 1", "R1: invalid node name 'v)'"),
    ('R1 a"b 0 1', "invalid node name 'a\"b'"),
    ("R1 a} 0 1", "invalid node name 'a}'"),
    ("R(1) a 0 1", "invalid element name 'R(1)'"),
    ("R\x01 a 0 1", "invalid element name 'R\\x01'"),
])
def test_names_the_writer_cannot_write_are_refused(tmp_path, capsys, line, fragment):
    # they parsed, then export-spice died with the writer's ValueError traceback
    p = deck(tmp_path, f"t\nI1 0 a AC 1\n{line}\nR9 a 0 1\n")
    msg = fails(capsys, ["export-spice", p, "-o", tmp_path / "x.cir"])
    assert msg.startswith(f"{p}:3: ") and fragment in msg and "\x01" not in msg


def test_unusual_but_writable_node_names_round_trip(tmp_path):
    from analyzer.circuit.netlist import parse, write

    c = parse("t\nI1 0 * AC 1\nR1 * +x 1\nR2 +x .y 1\nR3 .y a$b 1\nR$4 a$b 0 1\n")
    assert c.nodes == ["*", "+x", ".y", "a$b"]
    assert parse(write(c)) == c
    assert main(["export-spice", str(deck(tmp_path, write(c))), "-o", str(tmp_path / "x.cir")]) == 0


def test_numpy_runtime_warnings_stay_off_stderr(tmp_path, capsys, monkeypatch):
    import numpy as np

    import analyzer.cli.netlist_commands as commands
    from analyzer.cli.common import CliError

    def noisy(args):
        np.array([1e308]) * 10  # overflow: a RuntimeWarning
        raise CliError("the one line")

    monkeypatch.setattr(commands, "cmd_export_spice", noisy)
    with np.errstate(over="warn"), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        msg = fails(capsys, ["export-spice", "x.cir", "-o", tmp_path / "y.cir"])
    assert msg == "x.cir: the one line"  # (issue 15: a message without a place names the input)
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)]


@pytest.mark.parametrize("text", ["", "only a title\n", "title\n* R1 a 0 1\n.end\n", "\ufeff"])
@pytest.mark.parametrize("cmd", ["sweep", "resonances", "export-spice"])
def test_netlist_without_elements(tmp_path, capsys, text, cmd):
    # sweep wrote a lone frequency column, resonances "0 resonances", export-spice a deck
    p = deck(tmp_path, text)
    out = tmp_path / "out.cir"
    msg = fails(capsys, [cmd, p, "--start" if cmd != "export-spice" else "-o",
                         "1" if cmd != "export-spice" else out]
                + (["--stop", "2"] if cmd != "export-spice" else []))
    assert msg == f"{p}: the netlist has no elements" and not out.exists()


def test_number_beyond_a_double_says_so(tmp_path, capsys):
    p = deck(tmp_path, "t\nI1 0 a AC 1\nR1 a 0 1e400\n")
    assert fails(capsys, ["sweep", p, "--start", "1", "--stop", "2"]) == \
        f"{p}:3: R1: resistance: number out of range '1e400'"


@pytest.mark.parametrize("cmd", [["build", "-o", "OUT"], ["response", "--station", "10"]])
def test_model_commands_bound_their_points(tmp_path, capsys, cmd):
    # build wrote an .ac line that sweep then refused; response ran for ever
    argv = [cmd[0], str(ROOT / "models" / "gopher_uniform.toml"),
            *[str(tmp_path / "b.cir") if a == "OUT" else a for a in cmd[1:]], "--points", "10000000"]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "at most 1000000 frequency points" in err
    assert not (tmp_path / "b.cir").exists()


# ---- a small seeded fuzz of the shipped decks -------------------------------------------------

_SNIPPETS = [
    "R1 a 0 1", "K1 L1 L9 0.5", "Vx a 0 AC 1 45", "E1 a 0 b 0 2", "F1 a 0 V1 2", "H1 a 0 R1 1",
    "N9 a 0 b 0 2", ".param x={x}", ".param y=1/0", "X1 a b nosuch", ".subckt s a b", ".ends",
    ".ac lin 10 0 0", ".ac dec 10 0 10", "+ 1", "R2 a 0 {1e308*10}", "C2 a 0 1e-320", "R3 a a 1",
    "V2 a a 0", "N1 a 0 a 0 1", ".include .", "Rf a 0 {" + "(" * 300 + "1" + ")" * 300 + "}",
    "Rg a 0 '1", "Rh a 0 {1", "Vs a 0 SIN(0 1 1k", "R4 a v) 1", "* page \x0c break", "\x00",
]
_TOKENS = ["0", "-1", "1e400", "nan", "{x}", "1e-320", "1e308", "gnd", "V1", "L1", "{1/0}", "=", "''"]


def _mutants(seed: int, n: int):
    import random

    rng = random.Random(seed)
    decks = [(ROOT / "netlists" / f).read_text()
             for f in ("rlc_series.cir", "transformer_load.cir", "ladder_lc.cir")]
    for _ in range(n):
        lines = rng.choice(decks).splitlines()
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(lines) + 1)
            op = rng.random()
            if op < 0.4:
                lines.insert(i, rng.choice(_SNIPPETS))
            elif op < 0.6 and lines:
                del lines[min(i, len(lines) - 1)]
            elif lines:
                j = min(i, len(lines) - 1)
                toks = lines[j].split()
                if toks:
                    toks[rng.randrange(len(toks))] = rng.choice(_TOKENS)
                    lines[j] = " ".join(toks)
        yield "\n".join(lines) + "\n"


def test_seeded_fuzz_of_shipped_decks(tmp_path, capsys):
    p = tmp_path / "fz.cir"
    out = tmp_path / "out"
    out.mkdir()
    commands = [["sweep", "--start", "1", "--stop", "1e5", "--points", "5", "-o", str(out / "x.csv")],
                ["export-spice", "-o", str(out / "x.cir")],
                ["resonances", "--start", "10", "--stop", "1e5", "-o", str(out / "x.txt")]]
    for k, text in enumerate(_mutants(2024, 45)):
        p.write_text(text)
        for f in out.iterdir():
            f.unlink()
        cmd = commands[k % len(commands)]
        rc = main([cmd[0], str(p), *cmd[1:]])
        err = capsys.readouterr().err
        assert rc in (0, 2), text
        if rc == 2:
            assert len(err.splitlines()) == 1, (text, err)
            assert not any(out.iterdir()), text


@pytest.mark.parametrize("line, msg", [("\x00 a 0 1", "netlist holds a NUL byte (column 1): a binary file, not text"),
                                       (".fo\x1bo", "unsupported dot-command '.fo\\x1bo'")])
def test_control_characters_stay_out_of_messages(tmp_path, capsys, line, msg):
    p = deck(tmp_path, f"t\nI1 0 a AC 1\nR1 a 0 1\n{line}\n")
    assert fails(capsys, ["sweep", p, "--start", "1", "--stop", "2"]) == f"{p}:4: {msg}"


def test_a_line_of_only_commas_is_blank(tmp_path):
    """SPICE separators alone make a blank line (it used to be an IndexError)."""
    from analyzer.circuit.netlist import parse

    c = parse("title\n,\n , ,\nC1 1 0 1u\nI1 0 1 AC 1\n.end\n")
    assert [e.name for e in c] == ["C1", "I1"]
    p = deck(tmp_path, "title\n,\nC1 1 0 1u\nL1 1 0 1m\nI1 0 1 AC 1\n.end\n")
    assert main(["sweep", str(p), "--start", "1", "--stop", "2", "--points", "2",
                 "-o", str(tmp_path / "o.csv")]) == 0


@pytest.mark.parametrize("sign, fragment", [("", "out of range"), ("-", "positive")])
def test_an_exponent_of_thousands_of_digits_is_a_message(tmp_path, capsys, sign, fragment):
    """Python refuses int() of > 4,300 digits; the number is out of range (or zero)."""
    p = deck(tmp_path, f"title\nC1 1 0 1e{sign}{'1' * 5000}\nI1 0 1 AC 1\n.end\n")
    msg = fails(capsys, ["sweep", str(p), "--start", "1", "--stop", "2"])
    assert msg.startswith(f"{p}:2:") and fragment in msg
