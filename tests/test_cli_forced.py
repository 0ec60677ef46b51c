"""``analyzer forced`` and ``analyzer build --drive``: the outputs' layouts, the bad inputs of the
issue (FILE:LINE or the option, exit 2, nothing written), and the built netlist's sweep against
the forced response."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from analyzer.cli import main
from analyzer.mechanics.forced import forced_response
from analyzer.mechanics.modelfile import load_model
from analyzer.mechanics.model import Force

ROOT = Path(__file__).resolve().parent.parent
GENERATOR = ROOT / "models" / "gopher_nonuniform_sprung50_generator.toml"

MODEL = """title = "forced test"
[beam]
sections = 12
length = 300.0
EI = 4e9
mu = 2.0
KAG = 2e6
[[sprung_mass]]
station = 4
mass = 10.0
f0_cpm = 300
damping = 30.0
name = "engine"
[damping]
loss_factor = 0.03
[[force]]
station = 0
amplitude = 2.0
phase_deg = 40.0
[[force]]
station = 9
law = "unbalance"
unbalance = 0.002
phase_deg = -30.0
"""


def write_model(tmp_path: Path, text: str = MODEL, name: str = "m.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def run(capsys, argv) -> str:
    assert main([str(a) for a in argv]) == 0, capsys.readouterr().err
    return capsys.readouterr().out


def test_json_layout_is_exactly_the_issues(tmp_path, capsys):
    m = write_model(tmp_path)
    doc = json.loads(run(capsys, ["forced", m, "--rpm", "100,250.5,400", "--json", "--units", "mils"]))
    assert list(doc) == ["frequency_cpm", "stations", "x_ft", "quantity", "units", "hull", "sprung"]
    assert doc["frequency_cpm"] == [100.0, 250.5, 400.0]
    assert doc["stations"] == list(range(13)) and doc["x_ft"] == [25.0 * i for i in range(13)]
    assert doc["quantity"] == "displacement" and doc["units"] == "mils"
    assert list(doc["hull"]) == ["re", "im"] and np.shape(doc["hull"]["re"]) == (3, 13)
    assert list(doc["sprung"]) == ["engine"] and np.shape(doc["sprung"]["engine"]["im"]) == (3,)
    model = load_model(m)
    ref = forced_response(model, [100.0, 250.5, 400.0], method="analog")
    hull = np.array(doc["hull"]["re"]) + 1j * np.array(doc["hull"]["im"])
    np.testing.assert_array_equal(hull, ref.hull * 12000.0)  # the JSON holds the floats exactly
    z = np.array(doc["sprung"]["engine"]["re"]) + 1j * np.array(doc["sprung"]["engine"]["im"])
    np.testing.assert_array_equal(z, ref.sprung[:, 0] * 12000.0)


def test_csv_is_long_form_and_agrees_with_json(tmp_path, capsys):
    m = write_model(tmp_path)
    out = tmp_path / "r.csv"
    run(capsys, ["forced", m, "--band", "50:500:4", "--method", "lumped", "--quantity", "velocity", "-o", out])
    rows = list(csv.reader(out.open()))
    assert rows[0] == ["frequency_cpm", "station", "x_ft", "amplitude", "phase_deg", "point"]
    body = rows[1:]
    assert len(body) == 4 * (13 + 1)
    ref = forced_response(load_model(m), np.linspace(50, 500, 4), method="lumped")
    v, vs = ref.values("velocity", "ft")
    for r in body:
        k = [50.0, 200.0, 350.0, 500.0].index(float(r[0]))
        value = v[k, int(r[1])] if r[5] == "hull" else vs[k, 0]
        assert r[5] in ("hull", "engine")
        assert float(r[3]) == pytest.approx(abs(value), rel=1e-15)
        assert float(r[4]) == pytest.approx(math.degrees(np.angle(value)), abs=1e-12)
        assert float(r[2]) == 25.0 * int(r[1])


def test_text_gives_the_peak_and_its_station_per_frequency(tmp_path, capsys):
    m = write_model(tmp_path)
    text = run(capsys, ["forced", m, "--rpm", "120,333", "--units", "in"])
    ref = forced_response(load_model(m), [120.0, 333.0], method="analog")
    rows = [ln.split() for ln in text.splitlines() if ln.strip()[:1].isdigit()]
    assert len(rows) == 2
    for row, y in zip(rows, ref.hull * 12.0):
        assert float(row[1]) == pytest.approx(np.abs(y).max(), rel=1e-5)
        assert int(row[2]) == int(np.argmax(np.abs(y)))
    assert "force 2: unbalance 0.002" in text and "loss factor 0.03" in text


def test_command_line_forces_add_to_the_models(tmp_path, capsys):
    m = write_model(tmp_path)
    doc = json.loads(run(capsys, ["forced", m, "--rpm", "200", "--json", "--method", "lumped",
                                  "--station", "6", "--force", "1.5", "--station", "12", "--force", "0.5"]))
    model = load_model(m)
    forces = model.forces + (Force(6, amplitude=1.5), Force(12, amplitude=0.5))
    ref = forced_response(model, [200.0], forces=forces, method="lumped")
    np.testing.assert_array_equal(np.array(doc["hull"]["re"]), ref.hull.real)
    # a bare model driven only from the command line
    bare = write_model(tmp_path, MODEL.split("[[force]]")[0], "bare.toml")
    doc = json.loads(run(capsys, ["forced", bare, "--rpm", "200", "--json", "--station", "3", "--force", "1"]))
    assert np.shape(doc["hull"]["re"]) == (1, 13)


def test_plot_writes_figure_6(tmp_path, capsys):
    png = tmp_path / "fig6.png"
    run(capsys, ["forced", GENERATOR, "--rpm", "165,237,285,365,485", "--units", "mils", "--plot", png])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    band = tmp_path / "band.png"
    run(capsys, ["forced", GENERATOR, "--band", "40:520:300", "--method", "lumped", "--plot", band])
    assert band.stat().st_size > 10_000


# ---- bad input: FILE:LINE or the option, exit 2, nothing written ------------------------------

def fails(capsys, argv) -> str:
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse's own errors (option values): exit status 2 too
        rc = exc.code
    assert rc == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def outputs(tmp_path: Path) -> list[str]:
    return ["-o", str(tmp_path / "out.json"), "--plot", str(tmp_path / "out.png")]


@pytest.mark.parametrize("edit, line, message", [
    (("station = 9", "station = 13"), 21, "force[1].station: 13 does not exist: the beam has stations 0..12"),
    (('law = "unbalance"', 'law = "unbalanced"'), 22, "force[1].law: unknown law 'unbalanced' (did you mean"),
    (("loss_factor = 0.03", "loss_factor = -0.03"), 15, "damping.loss_factor: must be a non-negative number"),
    (("amplitude = 2.0", "amplitude = -2.0"), 18, "force[0].amplitude: must be a positive number"),
    (("[[force]]\nstation = 0", "[forced]\nrpm = [-165]\n[[force]]\nstation = 0"), 17,
     "forced.rpm: speeds must be positive"),
    (("phase_deg = 40.0", "phase = 40.0"), 19, "force[0].phase: unknown key (did you mean 'phase_deg'?)"),
])
def test_bad_model_files_name_the_line(tmp_path, capsys, edit, line, message):
    m = write_model(tmp_path, MODEL.replace(*edit))
    msg = fails(capsys, ["forced", m, "--rpm", "100", *outputs(tmp_path)])
    assert msg.startswith(f"{m}:{line}: {message}"), msg
    assert not list(tmp_path.glob("out.*"))


@pytest.mark.parametrize("args, message", [
    (["--rpm", "-165"], "argument --rpm: speeds must be positive (rpm), got -165"),
    (["--rpm", "100,0"], "argument --rpm: speeds must be positive"),
    (["--rpm", "1O0"], "argument --rpm: not a number"),
    (["--band", "0:500:10"], "argument --band: LO must be a positive frequency"),
    (["--band", "500:100:10"], "argument --band: HI must be above LO"),
    (["--band", "10:100"], "argument --band: expected LO:HI:POINTS"),
    (["--rpm", "100", "--station", "13", "--force", "1"], "--station 13: "),
    (["--rpm", "100", "--station", "3"], "--station/--force: give them in pairs"),
    (["--rpm", "100", "--station", "3", "--force", "-1"], "argument --force: a force amplitude must be positive"),
    (["--rpm", "100", "--band", "1:2:3"], "not allowed with argument"),
    ([], "one of the arguments --rpm --band is required"),
])
def test_bad_command_lines_name_the_option(tmp_path, capsys, args, message):
    m = write_model(tmp_path)
    msg = fails(capsys, ["forced", m, *args, *outputs(tmp_path)])
    assert message in msg, msg
    assert not list(tmp_path.glob("out.*"))


def test_no_force_at_all_is_an_error(tmp_path, capsys):
    bare = write_model(tmp_path, MODEL.split("[[force]]")[0])
    msg = fails(capsys, ["forced", bare, "--rpm", "100", *outputs(tmp_path)])
    assert msg.startswith(f"{bare}: no force") and "--station S --force TONS" in msg
    assert not list(tmp_path.glob("out.*"))


def test_json_and_csv_output_conflict(tmp_path, capsys):
    m = write_model(tmp_path)
    msg = fails(capsys, ["forced", m, "--rpm", "100", "--json", "-o", tmp_path / "out.csv"])
    assert "--json" in msg and not (tmp_path / "out.csv").exists()


def test_undamped_exactly_at_a_natural_frequency_is_not_a_number(tmp_path, capsys):
    from analyzer.mechanics.forced import LumpedDynamics
    from analyzer.errors import ModelError

    model = load_model(write_model(tmp_path, MODEL.replace("loss_factor = 0.03", "loss_factor = 0.0")
                                   .replace("damping = 30.0\n", "")))
    d = LumpedDynamics(model)
    # a zero pivot: zgbsv's info > 0 becomes the message (forced here on a singular band)
    d.bands = [np.zeros_like(b) for b in d.bands]
    with pytest.raises(ModelError, match="natural frequency of the undamped model"):
        d.solve(10.0, np.ones(d.n))


# ---- the netlist of `build --drive` is the forced response in volts --------------------------

def test_build_drive_netlist_sweeps_to_the_forced_velocity(tmp_path, capsys):
    text = MODEL.replace('law = "unbalance"\nunbalance = 0.002', "amplitude = 0.7")
    m = write_model(tmp_path, text)
    deck = tmp_path / "m.cir"
    assert main(["build", str(m), "--drive", "0,9,5", "-o", str(deck)]) == 0
    err = capsys.readouterr().err
    assert err == ""
    netlist = deck.read_text()
    assert "Iforce0 0 v0" in netlist and "Iforce1 0 v9" in netlist and "Idrive5 0 v5" in netlist
    assert "loss_factor=0.03" in netlist and "Rd0 v4 u0" in netlist
    cpm = np.array([60.0, 270.0, 480.0])  # the sweep's lin 3 points: 100, 450, 800 Hz
    hz = cpm / 60 * 100.0  # ν = 100
    run(capsys, ["sweep", deck, "--start", str(hz[0]), "--stop", str(hz[-1]), "--points", "3",
                 "--probe", "v0", "--probe", "v7", "-o", tmp_path / "s.json"])
    out = json.loads((tmp_path / "s.json").read_text())
    model = load_model(m)
    lam_nu = 2e-9 * 100.0
    forces = model.forces + (Force(5, amplitude=1.0 / lam_nu),)  # the 1 A unit drive: 1/(λν) tons
    ref = forced_response(model, cpm, forces=forces, method="lumped")
    vel, _ = ref.values("velocity", "ft")
    vel = vel * np.exp(1j * math.radians(40.0))  # the sweep's phase is absolute, not from force 1
    for node, st in (("v0", 0), ("v7", 7)):
        v = np.array(out["voltages"][node]["re"]) + 1j * np.array(out["voltages"][node]["im"])
        np.testing.assert_allclose(v, vel[:, st], rtol=1e-9)


def test_build_drive_refuses_an_unbalance_and_a_missing_station(tmp_path, capsys):
    m = write_model(tmp_path)
    out = tmp_path / "x.cir"
    msg = fails(capsys, ["build", m, "--drive", "9", "-o", out])
    assert msg.startswith(f"{m}: force[1]: drive station 9 carries an unbalance force") and not out.exists()
    msg = fails(capsys, ["build", m, "--drive", "0,13", "-o", out])
    assert msg == f"{m}: --drive 0,13: station 13 does not exist; the model has stations 0..12"
    assert not out.exists()


def test_build_says_which_forces_it_leaves_out(tmp_path, capsys):
    m = write_model(tmp_path)
    assert main(["build", str(m), "-o", str(tmp_path / "x.cir")]) == 0
    err = capsys.readouterr().err
    assert "note: force[0] (station 0), force[1] (station 9) not written as sources (give --drive" in err


def test_modes_and_response_with_a_loss_factor(tmp_path, capsys):
    m = write_model(tmp_path)
    text = run(capsys, ["modes", m, "--method", "lumped", "--max-cpm", "400"])
    assert "damped natural frequencies" in text and "zeta" in text
    assert main(["response", str(m), "--station", "4"]) == 0
    assert "the hull loss factor 0.03 is ignored" in capsys.readouterr().err
    msg = fails(capsys, ["modes", m, "--method", "exact"])
    assert "shear" in msg or "loss_factor" in msg


def test_band_plot_of_a_big_damped_model_marks_undamped_frequencies_and_says_so(tmp_path, capsys, monkeypatch):
    from analyzer.cli import forced_commands

    monkeypatch.setattr(forced_commands, "MARK_DAMPED_DOFS", 10)  # this model has 26 + 1 DOFs
    m = write_model(tmp_path)
    png = tmp_path / "band.png"
    assert main(["forced", str(m), "--band", "50:600:200", "--method", "lumped", "--plot", str(png)]) == 0
    err = capsys.readouterr().err
    assert "note: --plot marks the undamped natural frequencies" in err and png.stat().st_size > 10_000
