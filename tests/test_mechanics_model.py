"""Model dataclasses: lumping, validation, sprung-mass and scaling constructors."""
import math
import warnings

import numpy as np
import pytest

from analyzer.errors import ModelError
from analyzer.mechanics.model import (
    Beam, Model, Scaling, ScalingWarning, SprungMass, gopher_mariner_nonuniform, gopher_mariner_uniform,
    read_station_table,
)


def test_uniform_lumping_as_the_report():
    b = gopher_mariner_uniform()
    assert b.sections == 20 and b.dx == pytest.approx(26.25) and b.length == pytest.approx(525.0)
    assert b.masses[1] == pytest.approx(91.6, abs=0.02)  # μΔx
    assert b.masses[0] == b.masses[-1] == pytest.approx(b.masses[1] / 2)  # 45.8 at the ends
    assert b.bending_flexibility.shape == (19,)
    assert b.bending_flexibility == pytest.approx(1.75e-9)
    assert b.shear_flexibility is None and b.rotary_inertia is None
    assert b.is_uniform and not b.has_shear
    assert b.total_mass == pytest.approx(3.49 * 525.0)
    np.testing.assert_allclose(b.x, np.arange(21) * 26.25)


def test_uniform_with_shear_and_rotary_inertia():
    b = Beam.uniform(100.0, 1e8, 2.0, 10, KAG=1e6, rotary_inertia_per_length=50.0)
    assert b.shear_flexibility == pytest.approx(10.0 / 1e6)
    assert b.rotary_inertia == pytest.approx(50.0 * 10.0)
    assert b.has_shear and b.has_rotary_inertia


def test_nonuniform_table():
    b = gopher_mariner_nonuniform()
    assert b.sections == 20 and b.dx == pytest.approx(26.25)
    assert b.masses[0] == 7.39 and b.masses[20] == 6.68
    assert b.bending_flexibility[0] == pytest.approx(5.205e-9)
    assert b.shear_flexibility.shape == (20,) and b.shear_flexibility[19] == pytest.approx(4.96e-6)
    assert not b.is_uniform
    assert gopher_mariner_nonuniform(shear=False).shear_flexibility is None


def test_station_table_electrical_columns():
    t = read_station_table("gopher_mariner_nonuniform")
    assert t.dx == pytest.approx(26.25)
    assert t.mass_electrical_uF.shape == (21,)
    assert t.bending_flex_electrical_H.shape == (19,)
    assert t.shear_flex_electrical_H.shape == (20,)


#: SHA-256 of the project's reference station table (the specification's
#: reference/gopher_mariner_nonuniform.csv, 1,417 bytes), so that the check runs in any clone
REFERENCE_TABLE_SHA256 = "081b792db92e6d7b2cbec91554cee7bc1d1e396e92dd25b24947ea563c153a27"


def test_shipped_data_equals_reference():
    import hashlib
    from pathlib import Path

    pkg = Path(__file__).resolve().parents[1] / "analyzer" / "data" / "gopher_mariner_nonuniform.csv"
    assert hashlib.sha256(pkg.read_bytes()).hexdigest() == REFERENCE_TABLE_SHA256
    shared = Path(__file__).resolve().parents[2] / "shared" / "reference" / "gopher_mariner_nonuniform.csv"
    if shared.exists():  # beside the repository (the developers' machine): byte for byte too
        assert pkg.read_bytes() == shared.read_bytes()


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(masses=[1, 2], bending_flexibility=[], dx=1.0), "masses"),
        (dict(masses=[1, 2, 0, 1], bending_flexibility=[1, 1], dx=1.0), "masses"),
        (dict(masses=[1, 2, 3, 1], bending_flexibility=[1], dx=1.0), "bending_flexibility"),
        (dict(masses=[1, 2, 3, 1], bending_flexibility=[1, -1], dx=1.0), "bending_flexibility"),
        (dict(masses=[1, 2, 3, 1], bending_flexibility=[1, 1], dx=0.0), "dx"),
        (dict(masses=[1, 2, 3, 1], bending_flexibility=[1, 1], shear_flexibility=[1, 1], dx=1.0),
         "shear_flexibility"),
        (dict(masses=[1, 2, 3, 1], bending_flexibility=[1, 1], rotary_inertia=[1, -1, 1], dx=1.0),
         "rotary_inertia"),
        (dict(masses=[1, 2, float("nan"), 1], bending_flexibility=[1, 1], dx=1.0), "masses"),
    ],
)
def test_beam_validation_names_the_field(kwargs, field):
    with pytest.raises(ModelError) as e:
        Beam(**kwargs)
    assert str(e.value).startswith(field)


def test_from_table_length_or_dx():
    b = Beam.from_table([1, 2, 2, 1], [1e-9, 1e-9], length=30.0)
    assert b.dx == 10.0
    with pytest.raises(ModelError, match="^length"):
        Beam.from_table([1, 2, 2, 1], [1e-9, 1e-9])
    with pytest.raises(ModelError, match="^dx"):
        Beam.from_table([1, 2, 2, 1], [1e-9, 1e-9], length=30.0, dx=11.0)


@pytest.mark.parametrize("bad", [dict(sections=1), dict(sections=2.5), dict(EI=0), dict(mu=-1),
                                 dict(length=float("inf")), dict(KAG=0)])
def test_uniform_validation(bad):
    args = dict(length=100.0, EI=1e8, mu=1.0, sections=10) | bad
    with pytest.raises(ModelError) as e:
        Beam.uniform(**args)
    assert str(e.value).startswith(next(iter(bad)))


def test_sprung_mass_from_spec_variants():
    b = gopher_mariner_uniform()
    w0 = 370 * 2 * math.pi / 60
    a = SprungMass.from_spec(10, mass=45.81, f0_cpm=370)
    assert a.K == pytest.approx(w0**2 * 45.81) and a.f0_cpm == pytest.approx(370)
    assert SprungMass.from_spec(10, mass=45.81, omega0=w0).K == pytest.approx(a.K)
    assert SprungMass.from_spec(10, mass=45.81, f0_hz=370 / 60).K == pytest.approx(a.K)
    assert SprungMass.from_spec(10, mass=45.81, K=68715.0).omega0 == pytest.approx(38.73, abs=0.01)
    f = SprungMass.from_spec(10, beam=b, fraction=0.5, f0_cpm=370)
    assert f.mass == pytest.approx(b.masses[10] / 2)
    nb = gopher_mariner_nonuniform()
    s10 = SprungMass.from_spec(10, beam=nb, fraction=0.1, f0_cpm=234)
    assert s10.mass == pytest.approx(9.161)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(mass=1.0), "K"),
        (dict(mass=1.0, K=1.0, f0_cpm=3.0), "K"),
        (dict(K=1.0), "mass"),
        (dict(mass=1.0, fraction=0.5, K=1.0), "mass"),
        (dict(mass=-1.0, K=1.0), "mass"),
        (dict(mass=1.0, f0_hz=0.0), "f0_hz"),
        (dict(fraction=0.5, K=1.0), "fraction"),
        (dict(mass=1.0, K=1.0, damping=-2.0), "damping"),
    ],
)
def test_sprung_mass_validation(kwargs, field):
    with pytest.raises(ModelError) as e:
        SprungMass.from_spec(3, **kwargs)
    assert str(e.value).startswith(field)


def test_scaling_derives_alpha_beta():
    s = Scaling(2e-9, 100.0, 26.25)
    assert s.alpha == pytest.approx(26.25**2 / 2e-5)  # 3.445e7
    assert s.alpha == pytest.approx(3.445e7, rel=1e-3)
    assert s.beta == pytest.approx(5e4)
    assert s.is_consistent


def test_scaling_report_alpha_is_kept_and_said():
    # 1.3 % off: the analog then solves another beam than lumped and exact; this was silent
    with pytest.warns(ScalingWarning, match=r"alpha: 3\.4e\+07 differs .* by -1\.32 %") as caught:
        s = Scaling(2e-9, 100.0, 26.25, alpha=3.4e7, beta=5e4)
    assert len([w for w in caught if issubclass(w.category, ScalingWarning)]) == 1  # beta = 5e4 is exact
    assert s.alpha == 3.4e7 and not s.is_consistent
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Scaling(2e-9, 100.0, 26.25, alpha=26.25**2 / 2e-5, beta=5e4)  # equal to the derived ones: silent


def test_scaling_warns_past_two_percent():
    with pytest.warns(UserWarning, match="alpha"):
        Scaling(2e-9, 100.0, 26.25, alpha=3.0e7)
    with pytest.warns(UserWarning, match="beta"):
        Scaling(2e-9, 100.0, 26.25, beta=6e4)


@pytest.mark.parametrize("bad, field", [((0, 100, 1), "lambda"), ((1e-9, -1, 1), "nu"), ((1e-9, 1, "x"), "tau")])
def test_scaling_validation(bad, field):
    with pytest.raises(ModelError, match=f"^{field}"):
        Scaling(*bad)


def test_model_checks_station_range_and_defaults_scaling():
    b = gopher_mariner_uniform()
    with pytest.raises(ModelError, match=r"^sprung_mass\[0\]\.station"):
        Model("t", b, (SprungMass(21, 1.0, 1.0),))
    m = Model("t", b)
    assert m.scaling.tau == pytest.approx(b.dx) and m.scaling.lam == 2e-9 and m.scaling.nu == 100


GOOD_CSV = ("# dx = 10\nstation,mass,bending_flex,segment,shear_flex\n"
            "0,1,,0,1e-6\n1,2,1e-9,1,2e-6\n2,2,2e-9,2,3e-6\n3,1,,,\n")


def test_station_csv_values_stay_at_their_stations(tmp_path):
    from analyzer.mechanics.model import read_station_table

    p = tmp_path / "t.csv"
    p.write_text(GOOD_CSV)
    t = read_station_table(p)
    assert list(t.masses) == [1, 2, 2, 1] and list(t.bending_flexibility) == [1e-9, 2e-9]
    assert list(t.shear_flexibility) == [1e-6, 2e-6, 3e-6] and t.dx == 10.0
    # GOPHER MARINER: station 1's bending flexibility and segment 19's shear flexibility
    g = read_station_table("gopher_mariner_nonuniform")
    assert g.bending_flexibility[0] == 5.205e-9 and g.bending_flexibility[-1] == 5.265e-9
    assert g.shear_flexibility[0] == 1.135e-5 and g.shear_flexibility[-1] == 4.96e-6


@pytest.mark.parametrize(
    "edit, expect",
    [  # a value in the wrong place was silently shifted to another station, or a traceback
        (("0,1,,0,1e-6", "0,1,5e-10,0,1e-6"), "station 0 is a free end"),
        (("1,2,1e-9,1", "1,2,,1"), "no value at interior station 1"),
        (("1,2,1e-9", "1,,1e-9"), "column 'mass': no value at station 1"),
        (("2,2,2e-9,2,3e-6", "2,2,2e-9,2,"), "no value for segment 2"),
        (("3,1,,,", "3,1,,,4e-6"), "the last station 3 starts no segment"),
        (("1,2,1e-9,1,", "1,2,1e-9,2,"), "column 'segment'"),
        (("2,2,2e-9,2,3e-6", "2,2,2e-9,2"), "4 fields, the header has 5"),
        (("2,2,2e-9,2,3e-6", "2,2,2e-9,2,3e-6,7"), "6 fields, the header has 5"),
        (("1,2,1e-9", "1,2,abc"), "not a number: 'abc'"),
    ],
)
def test_station_csv_errors(tmp_path, edit, expect):
    from analyzer.mechanics.model import read_station_table

    p = tmp_path / "t.csv"
    text = GOOD_CSV.replace(*edit)
    assert text != GOOD_CSV
    p.write_text(text)
    with pytest.raises(ModelError) as e:
        read_station_table(p)
    assert e.value.message.startswith("table: ") and expect in e.value.message, e.value.message


def test_station_csv_not_utf8(tmp_path):
    from analyzer.mechanics.model import read_station_table

    p = tmp_path / "t.csv"
    p.write_bytes(GOOD_CSV.replace("# dx", "# caf\xe9 dx").encode("latin-1"))
    with pytest.raises(ModelError, match="not UTF-8"):
        read_station_table(p)
