"""Bounded parsing (issue 15): .param/X resolution linear, the subcircuit element
budget checked before expanding, each included file read once with a line budget,
no input that is not a regular file, no UTF-16 read as garbage."""
from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from analyzer.errors import Location, NetlistError
from analyzer.inputs import InputReader
from analyzer.circuit.netlist import MAX_ELEMENTS, parse, parse_file


def params_and_instances(n: int) -> str:
    lines = ["t", ".subckt cell a b", "R1 a b 1k", ".ends"]
    lines += [f".param p{i}={i + 1}" for i in range(n)]
    lines += [f"X{i} n{i} n{i + 1} cell" for i in range(n)]
    lines += ["I1 0 n0 AC 1", f"R9 n{n} 0 {{p{n - 1}}}"]
    return "\n".join(lines) + "\n"


def cpu(fn) -> float:
    t = time.process_time()
    fn()
    return time.process_time() - t


def test_params_and_instances_parse_in_linear_time():
    # issue 15: 50k .param + 50k X lines took 47 s, 100k + 100k 180 s (each X copied
    # every parameter); linear, 100k + 100k takes ~4 s of CPU on the reference machine
    small, big = params_and_instances(25_000), params_and_instances(100_000)
    t_small = min(cpu(lambda: parse(small)) for _ in range(2))
    box = {}
    t_big = cpu(lambda: box.setdefault("c", parse(big)))
    c = box["c"]
    assert len(c) == 100_000 + 2
    assert c["R9"].value == 100_000.0  # the last parameter, seen from the top level
    assert t_big < 15.0
    assert t_big / t_small < 7.0  # 4 × the lines: ~4 × the time (quadratic: 16 ×)


def test_an_instance_still_sees_the_callers_parameters_and_its_own():
    c = parse("t\n.param a=2\n.subckt s x y params: b=3\n.param c={a*b}\nR1 x y {c}\n.ends\n"
              "X1 n 0 s\nX2 n 0 s b=5\n.subckt u x y\nR1 x y {a}\n.ends\nX3 n 0 u\nI1 0 n AC 1\n")
    assert [c[name].value for name in ("R.X1.R1", "R.X2.R1", "R.X3.R1")] == [6.0, 10.0, 2.0]


def nested(k: int, levels: int) -> str:
    lines = ["t", ".subckt l0 a b", "R1 a b 1k", ".ends"]
    for level in range(1, levels + 1):
        lines.append(f".subckt l{level} a b")
        lines += [f"X{i} a b l{level - 1}" for i in range(k)]
        lines.append(".ends")
    lines += [f"X1 n1 0 l{levels}", "I1 0 n1 AC 1", "R0 n1 0 1"]
    return "\n".join(lines) + "\n"


def test_a_subcircuit_bomb_is_refused_before_expanding():
    # issue 15: 10 instances × 8 levels (100 lines) ran past 120 s and 3 GB
    t = time.process_time()
    with pytest.raises(NetlistError) as err:
        parse(nested(10, 8), "bomb.cir")
    assert time.process_time() - t < 2.0
    assert err.value.location == Location("bomb.cir", 4 + 8 * 12 + 1)
    assert err.value.message == (
        f"X1: subckt 'l8' flattens to {10**8:,} elements, and the netlist flattens to "
        f"{10**8 + 2:,} elements with its subcircuit instances expanded; at most "
        f"{MAX_ELEMENTS:,} are allowed (MAX_ELEMENTS)")


@pytest.mark.parametrize("tail", ["", " params:", " params: k=1", " k=1"])
def test_every_instance_form_is_counted(tail):
    lines = ["t", ".subckt l0 a b params: k=0", "R1 a b 1k", ".ends"]
    for level in range(1, 5):
        lines += [f".subckt l{level} a b params: k=0"] + [f"X{i} a b l{level - 1}{tail}" for i in range(10)]
        lines.append(".ends")
    lines += [f"X1 n1 0 l4{tail}", "I1 0 n1 AC 1", "R0 n1 0 1"]
    with pytest.raises(NetlistError, match="flattens to 10,002 elements"):
        parse("\n".join(lines) + "\n", max_elements=10_001)


def test_the_element_budget_is_exact():
    text = nested(10, 3)  # 1,000 + 2 elements
    assert len(parse(text, max_elements=1002)) == 1002
    with pytest.raises(NetlistError, match="flattens to 1,002 elements"):
        parse(text, max_elements=1001)


def diamond(tmp_path: Path, files: int, leaf: str) -> Path:
    for i in range(files):
        body = f".include f{i + 1}.inc\n.include f{i + 1}.inc\n" if i < files - 1 else leaf
        (tmp_path / f"f{i}.inc").write_text(body)
    deck = tmp_path / "deck.cir"
    deck.write_text("diamond\n.include f0.inc\nI1 0 a AC 1\nR1 a 0 1\n")
    return deck


def test_an_include_diamond_reads_each_file_once(tmp_path):
    # issue 15: 21 files each including the next twice took 181 s (2**21 reads)
    deck = diamond(tmp_path, 21, "* leaf\n")
    inputs = InputReader()
    t = time.process_time()
    c = parse_file(deck, inputs=inputs)
    assert time.process_time() - t < 2.0
    assert len(c) == 2 and inputs.reads == 22 and len(inputs.files) == 22


def test_an_include_diamond_with_content_meets_the_line_budget(tmp_path):
    deck = diamond(tmp_path, 30, ".param z=1\n")  # 2**29 lines
    with pytest.raises(NetlistError) as err:
        parse_file(deck)
    assert "lines with its included files" in err.value.message
    assert err.value.message.endswith("the limit is MAX_LINES")


def test_devices_and_fifos_are_refused(tmp_path):
    os.mkfifo(tmp_path / "pipe")
    for target, kind in (("/dev/zero", "a character device"), (str(tmp_path / "pipe"), "a FIFO (named pipe)")):
        deck = tmp_path / "deck.cir"
        deck.write_text(f"t\n.include {target}\nR1 a 0 1\n")
        with pytest.raises(NetlistError) as err:
            parse_file(deck)
        assert err.value.location == Location(str(deck), 2)
        assert err.value.message.endswith(f"is {kind}, not a regular file; analyzer reads only regular files")


def test_a_utf16_netlist_is_named_as_such(tmp_path):
    deck = tmp_path / "deck.cir"
    deck.write_bytes("t\nR1 a 0 1\n".encode("utf-16"))
    with pytest.raises(NetlistError, match=r"netlist is UTF-16 \(little-endian\) text"):
        parse_file(deck)
