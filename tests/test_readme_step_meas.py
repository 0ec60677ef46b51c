"""The README's `.step` / `.meas ac` deck (netlists/ngspice_step_meas.cir), run as the README
runs it, against ngspice on the same deck with each run's value written in (ngspice has
no .step): the measurement lines character for character, the swept vdb(out) to 1e-9 dB,
and the block the README shows."""
from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest

import ngspice_run
from analyzer.cli import main
from ngspice_run import run

ROOT = Path(__file__).resolve().parents[1]
DECK = ROOT / "netlists" / "ngspice_step_meas.cir"


def _blocks(out: str) -> list[list[str]]:
    return [b.lstrip("\n").split("\n\n", 1)[0].splitlines()
            for b in out.split("Measurements for AC Analysis\n")[1:]]


@pytest.fixture(scope="module")
def ngspice_runs(tmp_path_factory):
    ngspice_run.require_ngspice()
    tmp = tmp_path_factory.mktemp("readme")
    out = {}
    for rl in (25, 50, 100):
        # the README's recipe: the .step line deleted (and the value written in)
        deck = re.sub(r"(?m)^\.step.*\n", "", DECK.read_text()).replace(" rl=50\n", f" rl={rl}\n")
        (block,) = _blocks(run(deck, tmp))  # ngspice -b deck: its batch-mode block
        run(deck.replace(".end\n", ".control\nrun\nset numdgt=17\nwrdata w.txt vdb(out)\n.endc\n.end\n"),
            tmp, name="vectors.cir")
        out[rl] = block, ngspice_run.wrdata_columns(tmp / "w.txt")
    return out


def test_readme_deck_equals_ngspice_per_run(ngspice_runs, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", str(DECK), "--probe", "vdb(out)", "-o", "lc.csv"]) == 0  # the README's command
    text = capsys.readouterr().out
    assert [l for l in text.splitlines() if l.startswith("step ")] == [
        "step rl=25.0", "step rl=50.0", "step rl=100.0"]
    rows = list(csv.reader((tmp_path / "lc.csv").read_text().splitlines()))
    assert rows[0] == ["rl", "frequency_hz", "vdb(out)"]
    table = np.array(rows[1:], dtype=float)
    for (rl, (theirs, cols)), ours, block in zip(ngspice_runs.items(), _blocks(text), np.split(table, 3)):
        assert ours == theirs, rl
        assert (block[:, 0] == rl).all()
        np.testing.assert_array_equal(block[:, 1], cols[:, 0])
        np.testing.assert_allclose(block[:, 2], cols[:, 1], rtol=0, atol=1e-9)


def test_readme_shows_the_rl50_block(ngspice_runs):
    readme = (ROOT / "README.md").read_text()
    shown = readme.split("prints, for its run `rl=50.0`,\n\n```\n", 1)[1].split("\n```", 1)[0]
    assert shown.splitlines() == ngspice_runs[50][0]
