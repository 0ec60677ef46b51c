""".step against what LTspice documents and logs (ngspice has no .step)."""
from __future__ import annotations

import pytest

from analyzer.errors import Location, NetlistError
from analyzer.circuit.netlist.steps import MAX_NESTING, parse_step, step_runs, step_values

# LTspice 24.1.1's log of ".step dec param freq 10k 1Meg 10" (spicelib's
# examples/testfiles/Batch_Test_Simple_1.log), 15 significant digits
LTSPICE_DEC = [
    10000, 12589.2541179417, 15848.9319246111, 19952.6231496888, 25118.8643150958,
    31622.7766016838, 39810.7170553497, 50118.7233627272, 63095.7344480193, 79432.8234724282,
    100000, 125892.541179417, 158489.319246111, 199526.231496888, 251188.643150958,
    316227.766016838, 398107.170553498, 501187.233627273, 630957.344480194, 794328.234724282, 1000000,
]


def test_dec_matches_ltspice_log():
    s = parse_step(".step dec param freq 10k 1Meg 10")
    assert (s.name, s.spacing) == ("freq", "dec")
    assert len(s.values) == 21
    # printed to 15 digits, ours read as LTspice's but for a few points of the last decade,
    # where LTspice's last digit is one higher (its values there are a few ulps above
    # the exact powers, as from multiplying step by step); ours are the powers
    assert sum(f"{v:.15g}" != f"{w:.15g}" for v, w in zip(s.values, LTSPICE_DEC)) <= 4
    assert s.values == pytest.approx(LTSPICE_DEC, rel=3e-15)
    assert s.values == pytest.approx([1e4 * 10 ** (k / 10) for k in range(21)], rel=1e-15)
    assert s.values[0] == 1e4 and s.values[-1] == 1e6


def test_lin_end_is_inclusive_despite_binary_rounding():
    """The LTspice forum case (ez.analog.com 574618): 100 to 100.001 by .1m is 11 steps."""
    s = parse_step(".step param volt 100 100.001 .1m")
    # LTspice 17's log lists 100, 100.0001, ..., 100.001
    assert s.values == tuple(float(f"100.{k:04d}") for k in range(10)) + (100.001,)
    assert parse_step(".step param x 0.1 0.3 0.1").values == (0.1, 0.2, 0.3)  # 0.2/0.1 = 2.0000000000000004
    assert parse_step(".step param x -1 1 0.1").values[6:15] == (-0.4, -0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3, 0.4)
    assert parse_step(".step param R 1k 10k 1k").values == tuple(1000.0 * k for k in range(1, 11))


def test_lin_stops_before_an_end_off_the_grid():
    assert parse_step(".step param x 1 2.2 0.5").values == (1.0, 1.5, 2.0)
    assert parse_step(".step param x 0 1 0.3333333").values[-1] == 0.9999999


def test_descending_and_single():
    assert parse_step(".step param r 10 1 -3").values == (10.0, 7.0, 4.0, 1.0)
    assert parse_step(".step param r 5 5 1").values == (5.0,)


def test_oct_and_list():
    assert parse_step(".step oct param c 1n 8n 2").values == pytest.approx(
        [1e-9 * 2 ** (k / 2) for k in range(7)], rel=1e-15)
    assert parse_step(".STEP PARAM RLOAD LIST 5 10 15").values == (5.0, 10.0, 15.0)
    assert parse_step(".step param r list 1k, 2.2k,4.7k").values == (1000.0, 2200.0, 4700.0)
    assert parse_step(".step lin param r 1 3 1").values == (1.0, 2.0, 3.0)


def test_whole_decades_are_the_decimal_values():
    assert parse_step(".step dec param c 1u 100u 1").values == (1e-6, 1e-5, 1e-4)
    assert parse_step(".step dec param c 3.3n 330n 2").values[::2] == (3.3e-9, 3.3e-8, 3.3e-7)
    assert parse_step(".step oct param c 0.1 0.8 1").values == (0.1, 0.2, 0.4, 0.8)


def test_dec_off_grid_end_and_tiny_ranges():
    assert parse_step(".step dec param x 1 50 1").values == (1.0, 10.0)
    assert parse_step(".step dec param x 1 1 5").values == (1.0,)


def test_nesting_first_step_fastest_and_sorted():
    """LTspice's log of '.step param Vin list 1 10' then '.step param R1 list 1k 10k'
    (spicelib's TRAN - STEP.log): vin=1 r1=1000, vin=10 r1=1000, vin=1 r1=10000, ..."""
    runs = step_runs([parse_step(".step param Vin list 10 1"), parse_step(".step param R1 list 1k 10k")])
    assert runs == [{"vin": 1.0, "r1": 1e3}, {"vin": 10.0, "r1": 1e3},
                    {"vin": 1.0, "r1": 1e4}, {"vin": 10.0, "r1": 1e4}]
    assert [list(r) for r in runs] == [["vin", "r1"]] * 4
    # only the first dimension is sorted
    runs = step_runs([parse_step(".step param a list 2 1"), parse_step(".step param b list 30 10 20")])
    assert [r["b"] for r in runs] == [30, 30, 10, 10, 20, 20]
    assert [r["a"] for r in runs] == [1, 2] * 3
    three = step_runs([parse_step(f".step param p{k} list 1 2 3") for k in range(3)])
    assert len(three) == 27 and len({tuple(r.values()) for r in three}) == 27
    assert step_runs([]) == [{}]


def test_command_line_form():
    assert parse_step("R 1k 3k 1k", command_line=True).values == (1e3, 2e3, 3e3)
    assert parse_step("param R list 1 2", command_line=True).values == (1.0, 2.0)
    assert parse_step("dec C 1n 100n 1", command_line=True).values == pytest.approx([1e-9, 1e-8, 1e-7])
    assert parse_step(".step param R list 1", command_line=True).values == (1.0,)
    with pytest.raises(NetlistError, match="--step R: expected 'start stop increment'"):
        parse_step("R 1 2", command_line=True)


@pytest.mark.parametrize("line, match", [
    (".step temp -55 125 10", "temperature"),
    (".step V1 1 5 0.5", "only '.step \\[lin\\|dec\\|oct\\] param"),
    (".step NPN 2N2222(VAF) 50 100 25", "only"),
    (".step oct v1 1 20 5", "only"),
    (".step param R file=values.txt", "file="),
    (".step param temp list 1 2", "temperature"),
    (".step param pi list 1 2", "built-in"),
    (".step param 2x list 1 2", "invalid parameter name"),
    (".step param R 1 10 0", "must not be 0"),
    (".step param R 1 10 -1", "goes away"),
    (".step param R 1 10", "expected 'start stop increment'"),
    (".step param R list", "at least one value"),
    (".step dec param R list 1 2", "takes no dec"),
    (".step dec param R 0 10 5", "must be > 0"),
    (".step dec param R 10 1 5", "below start"),
    (".step oct param R 1 10 2.5", "positive integer"),
    (".step param R list 1 {a}", "expressions"),
    (".step param R 1 abc 1", "expected a number, got 'abc'"),
    (".step param R 0 1e6 1e-3", "more than"),
    (".step param", "expected a parameter name"),
])
def test_refused(line, match):
    with pytest.raises(NetlistError, match=match) as info:
        parse_step(line, Location("d.cir", 4))
    assert info.value.location == Location("d.cir", 4)


def test_refused_products():
    with pytest.raises(NetlistError, match=f"more than {MAX_NESTING} nested") as info:
        step_runs([parse_step(f".step param p{k} list 1", Location("d", k + 1)) for k in range(4)])
    assert info.value.location == Location("d", 4)
    with pytest.raises(NetlistError, match="stepped twice \\(first at d:1\\)"):
        step_runs([parse_step(".step param r list 1", Location("d", 1)),
                   parse_step(".step param R list 2", Location("d", 2))])
    with pytest.raises(NetlistError, match="1000000 runs in all"):
        step_runs([parse_step(f".step param p{k} 1 100 1") for k in range(3)])


def test_step_values_direct():
    assert step_values("lin", 0, 1, 0.25) == (0.0, 0.25, 0.5, 0.75, 1.0)
    with pytest.raises(NetlistError, match="finite"):
        step_values("lin", 0, float("inf"), 1)
