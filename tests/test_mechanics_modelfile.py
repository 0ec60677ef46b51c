"""TOML model files: the shipped models load; bad files give ModelError naming the key."""
from pathlib import Path

import numpy as np
import pytest

from analyzer.errors import ModelError
from analyzer.mechanics.model import gopher_mariner_nonuniform, gopher_mariner_uniform
from analyzer.mechanics.modelfile import load_model, loads_model

MODELS = Path(__file__).resolve().parents[1] / "models"

UNIFORM = """
title = "t"
[beam]
sections = 20
length = 525.0
EI = 1.5e10
mu = 3.49
"""


def test_shipped_models_load():
    names = sorted(p.name for p in MODELS.glob("*.toml"))
    for need in ("gopher_uniform.toml", "gopher_uniform_sprung.toml", "gopher_nonuniform.toml",
                 "gopher_nonuniform_sprung10.toml", "gopher_nonuniform_sprung50.toml"):
        assert need in names
    u = load_model(MODELS / "gopher_uniform_sprung.toml")
    ref = gopher_mariner_uniform()
    np.testing.assert_allclose(u.beam.masses, ref.masses)
    (s,) = u.sprung_masses
    assert s.station == 10 and s.mass == 45.81 and s.f0_cpm == pytest.approx(370)
    assert u.scaling.lam == 2e-9 and u.scaling.nu == 100 and u.scaling.tau == 26.25
    n = load_model(MODELS / "gopher_nonuniform_sprung50.toml")
    np.testing.assert_allclose(n.beam.shear_flexibility, gopher_mariner_nonuniform().shear_flexibility)
    assert n.sprung_masses[0].mass == pytest.approx(0.5 * 91.61)
    assert n.sprung_masses[0].f0_cpm == pytest.approx(234)
    assert load_model(MODELS / "gopher_nonuniform_sprung10.toml").sprung_masses[0].mass == pytest.approx(9.161)


def test_station_table_inline_and_csv(tmp_path):
    text = """
[beam]
masses = [1.0, 2.0, 2.0, 1.0]
bending_flexibility = [1e-9, 2e-9]
shear_flexibility = [1e-6, 1e-6, 1e-6]
rotary_inertia = [0.0, 5.0, 0.0]
dx = 10.0
[[sprung_mass]]
station = 1
fraction = 0.5
K = 100
damping = 2.0
name = "engine"
[scaling]
lambda = 1e-9
nu = 10
"""
    m = loads_model(text, tmp_path / "m.toml")
    assert m.title == "m" and m.beam.length == 30.0 and m.scaling.tau == 10.0
    assert m.sprung_masses[0].mass == 1.0 and m.sprung_masses[0].damping == 2.0
    csv = (MODELS.parent / "analyzer" / "data" / "gopher_mariner_nonuniform.csv").read_text()
    (tmp_path / "st.csv").write_text(csv)
    m2 = loads_model('[beam]\ntable = "st.csv"\nshear = false\n', tmp_path / "m2.toml")
    assert m2.beam.shear_flexibility is None and m2.beam.dx == 26.25
    np.testing.assert_allclose(m2.beam.masses, gopher_mariner_nonuniform().masses)


def _err(text, path="bad.toml"):
    with pytest.raises(ModelError) as e:
        loads_model(text, path)
    assert e.value.location is not None and e.value.location.file == path
    return e.value.message


@pytest.mark.parametrize(
    "text, key",
    [
        (UNIFORM + "colour = 1\n", "beam.colour"),
        (UNIFORM.replace("mu = 3.49", "Mu = 3.49"), "beam.Mu"),
        (UNIFORM + "[extra]\n", "extra"),
        (UNIFORM.replace("EI = 1.5e10", "EI = -1.5e10"), "beam.EI"),
        (UNIFORM.replace("EI = 1.5e10", 'EI = "big"'), "beam.EI"),
        (UNIFORM.replace("sections = 20", ""), "beam.sections"),
        (UNIFORM + "masses = [1.0, 2.0]\n", "beam"),
        ('[beam]\nmasses = [1.0, 2.0, 1.0]\nbending_flexibility = [1e-9, 1e-9]\ndx = 1.0\n',
         "beam.bending_flexibility"),
        ('[beam]\nmasses = [1.0, 0.0, 1.0]\nbending_flexibility = [1e-9]\ndx = 1.0\n', "beam.masses"),
        ('[beam]\nmasses = [1.0, 2.0, 1.0]\nbending_flexibility = [1e-9]\n', "beam.length"),
        ('[beam]\nmasses = [1.0, 2.0, 1.0]\nbending_flexibility = [1e-9]\ndx = 1.0\nsections = 3\n',
         "beam.sections"),
        ('[beam]\ndata = "nonesuch"\n', "beam.data"),
        ('[beam]\ndata = "gopher_mariner_nonuniform"\ntable = "x.csv"\n', "beam.data"),
        ('[beam]\ntable = "missing.csv"\n', "beam.table"),
        (UNIFORM + "[[sprung_mass]]\nstation = 21\nmass = 1\nK = 1\n", "sprung_mass[0].station"),
        (UNIFORM + "[[sprung_mass]]\nmass = 1\nK = 1\n", "sprung_mass[0].station"),
        (UNIFORM + "[[sprung_mass]]\nstation = 2\nmass = 1\nfraction = 0.1\nK = 1\n", "sprung_mass[0].mass"),
        (UNIFORM + "[[sprung_mass]]\nstation = 2\nmass = 1\nK = 1\nf0_cpm = 3\n", "sprung_mass[0].f0_cpm"),
        (UNIFORM + "[[sprung_mass]]\nstation = 2\nmass = 1\n", "sprung_mass[0].K"),
        (UNIFORM + "[[sprung_mass]]\nstation = 2\nmass = 0\nK = 1\n", "sprung_mass[0].mass"),
        (UNIFORM + "[[sprung_mass]]\nstation = 2\nmass = 1\nK = 1\nspring = 3\n", "sprung_mass[0].spring"),
        (UNIFORM + "[scaling]\nnu = 100\n", "scaling.lambda"),
        (UNIFORM + "[scaling]\nlambda = 2e-9\nnu = 0\n", "scaling.nu"),
        (UNIFORM + "[scaling]\nlambda = 2e-9\nnu = 100\ngamma = 1\n", "scaling.gamma"),
        ("title = 3\n" + UNIFORM.replace('title = "t"', ""), "title"),
        ('title = "x"\n', "beam"),
    ],
)
def test_bad_models_name_the_key(text, key):
    msg = _err(text)
    assert msg.startswith(key), msg


def test_syntax_error_has_a_line():
    with pytest.raises(ModelError) as e:
        loads_model("[beam]\nsections = = 3\n", "bad.toml")
    assert e.value.location.line == 2
    assert str(e.value).startswith("bad.toml:2:")


def test_missing_file():
    with pytest.raises(ModelError) as e:
        load_model("/nonexistent/model.toml")
    assert e.value.location.file == "/nonexistent/model.toml"


@pytest.mark.parametrize(
    "text, key",
    [  # each value is finite on its own, but a derived quantity over/underflows
        (UNIFORM + "[scaling]\nlambda = 2e-9\nnu = 1e300\n", "scaling.nu"),  # was an OverflowError traceback
        (UNIFORM + "[scaling]\nlambda = 1e-320\nnu = 100\n", "scaling.lambda"),
        (UNIFORM + "[[sprung_mass]]\nstation = 2\nmass = 45.81\nf0_cpm = 1e-300\n", "sprung_mass[0].f0_cpm"),
        (UNIFORM + "[[sprung_mass]]\nstation = 2\nmass = 1e308\nf0_cpm = 370\n", "sprung_mass[0].f0_cpm"),
        (UNIFORM + "[[sprung_mass]]\nstation = 2\nmass = 1e-320\nK = 1\n", "sprung_mass[0].mass"),
        (UNIFORM + "[[sprung_mass]]\nstation = 2\nmass = 1\nK = 1e-320\n", "sprung_mass[0].K"),
    ],
)
def test_overflowing_derived_values_name_the_key(text, key):
    msg = _err(text)
    assert msg.startswith(key), msg
    assert "np.float64" not in msg


def test_bad_array_value_is_printed_plainly():
    msg = _err('[beam]\nmasses = [1.0, 0.0, 1.0]\nbending_flexibility = [1e-9]\ndx = 1.0\n')
    assert msg == "beam.masses: values must be positive, got 0.0 at index 1"


def test_not_utf8_model_file_has_a_line(tmp_path):
    p = tmp_path / "m.toml"
    p.write_bytes(UNIFORM.replace("mu = 3.49", "mu = 3.49 # caf\xe9").encode("latin-1"))
    with pytest.raises(ModelError) as e:  # was a UnicodeDecodeError traceback
        load_model(p)
    assert "not UTF-8" in e.value.message and e.value.location.line == 7
    p.write_bytes(b"\xef\xbb\xbf" + UNIFORM.encode())  # a byte-order mark is fine
    assert load_model(p).beam.sections == 20


def test_too_many_sections_is_an_error_not_an_out_of_memory_kill():
    from analyzer.mechanics.modelfile import MAX_SECTIONS

    msg = _err(UNIFORM.replace("sections = 20", "sections = 100000000"))
    assert msg.startswith("beam.sections: 100000000 is more than"), msg
    masses = ", ".join(["1.0"] * (MAX_SECTIONS + 2))
    flex = ", ".join(["1e-9"] * MAX_SECTIONS)
    msg = _err(f"[beam]\nmasses = [{masses}]\nbending_flexibility = [{flex}]\ndx = 1.0\n")
    assert msg.startswith("beam.masses:") and "more than" in msg, msg


def test_scaling_warning_points_at_the_model_file_line(tmp_path):
    import warnings

    from analyzer.mechanics.model import ScalingWarning

    p = tmp_path / "alpha.toml"
    p.write_text(UNIFORM + "[scaling]\nlambda = 2e-9\nnu = 100\nalpha = 3.0e7\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_model(p)
    (w,) = [w for w in caught if issubclass(w.category, ScalingWarning)]
    # was reported at modelfile.py's own source line, not the user's file
    assert w.filename == str(p) and w.lineno == 11
    assert str(w.message).startswith("scaling.alpha: 3e+07 differs from tau^2/(lambda*nu^2)")
