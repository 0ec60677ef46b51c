"""`resonances --json` / `--voltages` are written one mode at a time from the voltage
arrays (issue 15: a 1,000,000-element ladder took 3.4 GB building them as dicts), and
say exactly what json.dumps of the whole document says."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from analyzer.cli import main
from analyzer.output.formats import resonances_json as _resonances_json
from analyzer.circuit.netlist import parse
from analyzer.analysis.resonance import find_resonances

DECKS = {
    "lossless ladder": "ladder\nI1 0 v1 AC 1\n" + "".join(
        f"C{k} v{k} 0 1u\n" + (f"L{k} v{k} v{k + 1} 1m\n" if k < 30 else "") for k in range(1, 31)),
    "lossy, coupled": ("lossy\nI1 0 a AC 1\nL1 a b 1m\nC1 b 0 1u\nR1 b 0 10\nL2 b c 1m\nC2 c 0 1u\n"
                       "R2 a 0 100\nK1 L1 L2 0.3\n"),
    "nothing in the band": "t\nI1 0 a AC 1\nL1 a 0 1m\nC1 a 0 1u\n",
}


def old_document(resonances) -> str:
    """The document as the CLI built it before: one dict of every node's voltage."""
    def value(v):
        v = complex(v)
        return v.real if v.imag == 0 else {"re": v.real, "im": v.imag}

    doc = {"resonances": [
        {"frequency_hz": r.frequency_hz,
         **({"q": r.q} if r.q is not None and r.q != float("inf") else {}),
         "excited": r.excited,
         "voltages": {n: value(v) for n, v in r.voltages.items()}}
        for r in resonances]}
    return json.dumps(doc, indent=1) + "\n"


@pytest.mark.parametrize("name", list(DECKS))
def test_the_streamed_json_is_json_dumps_of_the_document(name):
    c = parse(DECKS[name])
    r = find_resonances(c, 1.0, 1e5) if name != "nothing in the band" else find_resonances(c, 1.0, 2.0)
    assert "".join(_resonances_json(r.resonances)) == old_document(r.resonances)


def test_voltage_array_is_the_voltages_in_order():
    c = parse(DECKS["lossless ladder"])
    for res in find_resonances(c, 1.0, 1e5).resonances:
        v = res.voltage_array()
        assert v.dtype == float and v.tolist() == list(res.voltages.values())
    lossy = find_resonances(parse(DECKS["lossy, coupled"]), 1.0, 1e5).resonances
    assert lossy and all(r.voltage_array().tolist() == [complex(x) for x in r.voltages.values()] for r in lossy)


def test_a_ladder_modes_json_matches_the_closed_form(tmp_path, capsys):
    # free-free LC ladder of n capacitors: ω_k = 2/sqrt(LC)·sin(kπ/2n), v_j ∝ cos(kπ(j − ½)/n)
    n, L, C = 200, 1e-3, 1e-6
    p = tmp_path / "ladder.cir"
    p.write_text("ladder\nI1 0 v1 AC 1\n" + "".join(
        f"C{j} v{j} 0 {C!r}\n" + (f"L{j} v{j} v{j + 1} {L!r}\n" if j < n else "") for j in range(1, n + 1)))
    f3 = 2 / math.sqrt(L * C) * math.sin(3 * math.pi / (2 * n)) / (2 * math.pi)
    assert main(["resonances", str(p), "--start", repr(0.99 * f3), "--stop", repr(1.01 * f3), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    (mode,) = doc["resonances"]
    assert mode["frequency_hz"] == pytest.approx(f3, rel=1e-10)
    shape = np.cos(3 * math.pi * (np.arange(1, n + 1) - 0.5) / n)
    got = np.array([mode["voltages"][f"v{j}"] for j in range(1, n + 1)])
    np.testing.assert_allclose(got, shape / shape[np.argmax(np.abs(shape))], atol=1e-9)
