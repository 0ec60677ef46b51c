"""The HTML report: complete, offline, all-or-nothing, and its tables hold the right numbers."""
from __future__ import annotations

import json
import math
import re
import struct
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from analyzer.cli import main
from analyzer.mechanics.exact import free_free_omegas
from analyzer.output.files import MANIFEST
from analyzer.mechanics.model import read_station_table
from analyzer.mechanics.modelfile import load_model
from analyzer.mechanics.published import (
    NONUNIFORM_SPRUNG_ELECTRICAL, PUBLISHED_EXACT, PUBLISHED_TMB_NONUNIFORM, PUBLISHED_TMB_UNIFORM,
)

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
CPM = 60.0 / (2.0 * math.pi)
N_MODES = 7


class _Tables(HTMLParser):
    """Every <table id=...> as a list of rows of cell texts; <img src> and <link>/<script> seen."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: dict[str, list[list[str]]] = {}
        self.images: list[str] = []
        self.external: list[str] = []
        self._rows: list[list[str]] | None = None
        self._cell: str | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self._rows = self.tables.setdefault(a.get("id", f"anon{len(self.tables)}"), [])
        elif tag == "tr" and self._rows is not None:
            self._rows.append([])
        elif tag in ("td", "th") and self._rows is not None:
            self._cell = ""
        elif tag == "img":
            self.images.append(a.get("src", ""))
        if tag in ("script", "link", "iframe") or any(
                k in ("src", "href") and v and re.match(r"[a-z]+://|//", v) for k, v in attrs):
            self.external.append(f"{tag} {attrs}")

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._rows[-1].append(self._cell.strip())
            self._cell = None
        elif tag == "table":
            self._rows = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data


def column(table: list[list[str]], heading: str) -> list[float | None]:
    """Numbers of the column whose heading is ``heading`` (None for empty cells)."""
    idx = table[0].index(heading)
    return [float(r[idx]) if r[idx] else None for r in table[1:]]


# ---- independent references ------------------------------------------------------------

def independent_lumped_cpm(beam, sprung=()) -> np.ndarray:
    """Natural frequencies of docs/theory.md §2 by direct assembly and scipy's eigh (cpm, elastic).

    DOFs y_0..y_N, θ_0..θ_{N-1} (always kept, massless), z per sprung mass. Strain
    energy of curvature θ_n − θ_{n−1} (bending-only: θ_k = (y_{k+1} − y_k)/Δx by a stiff
    penalty-free substitution), shear y_{k+1} − y_k − Δxθ_k and springs; the massless θ
    are condensed statically.
    """
    n, dx = beam.sections, beam.dx
    ny, nt, ns = n + 1, n, len(sprung)
    size = ny + nt + ns
    K = np.zeros((size, size))

    def add(coeffs: dict[int, float], stiffness: float) -> None:
        idx = np.array(list(coeffs))
        c = np.array(list(coeffs.values()))
        K[np.ix_(idx, idx)] += stiffness * np.outer(c, c)

    th = lambda k: ny + k  # noqa: E731
    for j in range(1, n):
        add({th(j): 1.0, th(j - 1): -1.0}, 1.0 / beam.bending_flexibility[j - 1])
    if beam.has_shear:
        for k in range(n):
            add({k + 1: 1.0, k: -1.0, th(k): -dx}, 1.0 / beam.shear_flexibility[k])
    else:  # rigid in shear: a very stiff shear spring would be ill-conditioned; substitute instead
        T = np.zeros((size, ny + ns))
        T[:ny, :ny] = np.eye(ny)
        T[ny + nt:, ny:] = np.eye(ns)
        for k in range(n):
            T[th(k), k + 1] = 1.0 / dx
            T[th(k), k] = -1.0 / dx
    for i, s in enumerate(sprung):
        add({ny + nt + i: 1.0, s.station: -1.0}, s.K)
    mass = np.concatenate([beam.masses, np.zeros(nt), [s.mass for s in sprung]])
    if beam.has_shear:
        keep = np.r_[0:ny, ny + nt:size]
        drop = np.arange(ny, ny + nt)
        Kc = K[np.ix_(keep, keep)] - K[np.ix_(keep, drop)] @ np.linalg.solve(K[np.ix_(drop, drop)],
                                                                             K[np.ix_(drop, keep)])
        Mc = np.diag(mass[keep])
    else:
        Kc = T.T @ K @ T
        Mc = np.diag(np.concatenate([beam.masses, [s.mass for s in sprung]]))
    lam = sla.eigh(Kc, Mc, eigvals_only=True)
    return np.sqrt(np.abs(lam[2:])) * CPM  # two rigid-body modes first


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "report"
    models = ["gopher_uniform", "gopher_uniform_sprung", "gopher_nonuniform", "gopher_nonuniform_sprung50"]
    code = main(["report", *[str(MODELS / f"{m}.toml") for m in models], "-o", str(out),
                 "--modes", str(N_MODES)])
    assert code == 0
    parser = _Tables()
    parser.feed((out / "index.html").read_text(encoding="utf-8"))
    return out, parser


def test_report_folder_is_self_contained(report):
    out, page = report
    assert page.external == []  # no scripts, stylesheets or remote resources
    # modes + receptance figure per model, and Appendix F (Figure 13) of the two sprung ones
    assert len(page.images) == 10
    for src in page.images:
        assert "/" not in src
        data = (out / src).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        assert struct.unpack(">I", data[16:20])[0] >= 1000
    # and the manifest naming exactly those files (issue 15: a report owns what it wrote)
    assert sorted(p.name for p in out.iterdir()) == sorted(page.images + ["index.html", MANIFEST])
    doc = json.loads((out / MANIFEST).read_text())
    assert doc["analyzer-manifest"]["files"] == sorted(page.images + ["index.html"])


def test_modes_table_uniform_numbers(report):
    _, page = report
    t = page.tables["modes-1"]
    model = load_model(MODELS / "gopher_uniform.toml")
    b = model.beam
    lumped = independent_lumped_cpm(b)[:N_MODES]
    np.testing.assert_allclose(column(t, "lumped (cpm)"), lumped, atol=6e-5)
    np.testing.assert_allclose(column(t, "analog (cpm)"), lumped, atol=6e-5)
    exact = free_free_omegas(b.EI, b.mu, b.length, N_MODES) * CPM
    np.testing.assert_allclose(column(t, "exact (cpm)"), exact, atol=6e-5)
    diff = column(t, "lumped − exact (%)")
    np.testing.assert_allclose(diff, 100 * (lumped - exact) / exact, atol=6e-4)
    pub = column(t, "TMB analyzer (cpm)")
    assert pub[:6] == list(PUBLISHED_TMB_UNIFORM) and pub[6] is None
    assert column(t, "exact free-free bar (report) (cpm)")[:6] == list(PUBLISHED_EXACT)
    d = column(t, "analog − TMB analyzer (%)")
    np.testing.assert_allclose(d[:6], 100 * (lumped[:6] - PUBLISHED_TMB_UNIFORM) / PUBLISHED_TMB_UNIFORM,
                               atol=6e-4)
    # analog and lumped agree to round-off
    assert all(abs(x) < 1e-6 for x in column(t, "analog − lumped (%)"))
    assert [int(r[1]) for r in t[1:]] == list(range(2, 2 + N_MODES))  # node counts


def test_modes_table_sprung_and_nonuniform_numbers(report):
    _, page = report
    m2 = load_model(MODELS / "gopher_uniform_sprung.toml")
    np.testing.assert_allclose(column(page.tables["modes-2"], "lumped (cpm)"),
                               independent_lumped_cpm(m2.beam, m2.sprung_masses)[:N_MODES], atol=6e-5)
    m3 = load_model(MODELS / "gopher_nonuniform.toml")
    t3 = page.tables["modes-3"]
    lumped3 = independent_lumped_cpm(m3.beam)[:N_MODES]
    np.testing.assert_allclose(column(t3, "analog (cpm)"), lumped3, atol=6e-5)
    assert "exact (cpm)" not in t3[0]  # not applicable to a station table (converged instead)
    assert column(t3, "TMB analyzer (cpm)")[:6] == list(PUBLISHED_TMB_NONUNIFORM)
    m4 = load_model(MODELS / "gopher_nonuniform_sprung50.toml")
    t4 = page.tables["modes-4"]
    np.testing.assert_allclose(column(t4, "analog (cpm)"),
                               independent_lumped_cpm(m4.beam, m4.sprung_masses)[:N_MODES], atol=6e-5)
    # the receptance intersections agree with the analog's modes
    ti = page.tables["intersections-4-10"]
    found = [x for x in column(ti, "natural frequency (cpm)")]
    np.testing.assert_allclose(found[:N_MODES], column(t4, "analog (cpm)"), atol=6e-5)


def test_component_table_in_electrical_units(report):
    _, page = report
    lam, nu, tau = 2e-9, 100.0, 26.25
    alpha = tau**2 / (lam * nu**2)
    beta = 1.0 / (lam * nu**2)
    # uniform: Table 3 of the report (0.092 / 0.183 µF, 0.06 H, 1:1)
    t = page.tables["components-1"]
    b = load_model(MODELS / "gopher_uniform.toml").beam
    np.testing.assert_allclose(column(t, "m'_n = Cm (µF)"), lam * b.masses * 1e6, rtol=1e-4)
    lb = column(t, "(Δx/EI)'_n = Lb (H)")
    assert lb[0] is None and lb[-1] is None
    np.testing.assert_allclose(lb[1:-1], alpha * b.bending_flexibility, rtol=1e-4)
    assert column(t, "transformer Nt ratio")[:-1] == [1.0] * 20
    rep = column(t, "report (µF)")
    assert rep[0] == rep[20] == 0.092 and set(rep[1:20]) == {0.183}
    # nonuniform: shear inductors, and the report's settings from the station table
    t = page.tables["components-3"]
    table = read_station_table("gopher_mariner_nonuniform")
    np.testing.assert_allclose(column(t, "m'_n = Cm (µF)"), lam * table.masses * 1e6, rtol=1e-4)
    ls = column(t, "(Δx/KAG)'_k = Ls (H)")
    np.testing.assert_allclose(ls[:-1], beta * table.shear_flexibility, rtol=1e-4)
    np.testing.assert_allclose(column(t, "report (µF)"), table.mass_electrical_uF, rtol=1e-12)
    # the emulated settings are within 2 % of the report's (rounded) ones
    np.testing.assert_allclose(column(t, "m'_n = Cm (µF)"), table.mass_electrical_uF, rtol=0.02, atol=5e-4)


def test_sprung_table_against_published_settings(report):
    _, page = report
    t = page.tables["sprung-4"]
    m = load_model(MODELS / "gopher_nonuniform_sprung50.toml")
    (s,) = m.sprung_masses
    lam, nu = 2e-9, 100.0
    assert column(t, "(m_s)' = Cs (µF)")[0] == pytest.approx(lam * s.mass * 1e6, rel=1e-4)
    assert column(t, "(1/K)' = Lk (H)")[0] == pytest.approx(1 / (lam * nu**2 * s.K), rel=1e-4)
    pub_c, pub_l = NONUNIFORM_SPRUNG_ELECTRICAL[0.5]
    assert column(t, "report (m_s)' (µF)") == [pub_c] and column(t, "report (1/K)' (H)") == [pub_l]
    assert abs(column(t, "Lk − report (%)")[0]) < 1.0


def test_summary_table(report):
    _, page = report
    rows = dict((r[0], r[1]) for r in page.tables["summary-2"][1:])
    assert rows["sections N"] == "20" and rows["sprung masses"] == "1"
    assert float(rows["station spacing Δx (ft)"]) == 26.25


def test_progress_on_stderr_and_replacing_a_previous_report(tmp_path, capsys):
    out = tmp_path / "r"
    model = str(MODELS / "gopher_uniform.toml")
    assert main(["report", model, "-o", str(out), "--modes", "3"]) == 0
    err = capsys.readouterr().err
    assert "[1/1]" in err and "analog modes" in err and "index.html" in err
    first = (out / "index.html").read_text()
    assert main(["report", str(MODELS / "gopher_uniform_sprung.toml"), "-o", str(out), "--modes", "3"]) == 0
    assert (out / "index.html").read_text() != first
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())  # no temporary folders left


def test_failure_leaves_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[beam]\nsections = 20\nlength = 525.0\nEI = -1.0\nmu = 3.49\n")
    out = tmp_path / "r"
    assert main(["report", str(MODELS / "gopher_uniform.toml"), str(bad), "-o", str(out)]) == 2
    assert "bad.toml" in capsys.readouterr().err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_refuses_to_replace_a_folder_that_is_not_a_report(tmp_path, capsys):
    out = tmp_path / "notes"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["report", str(MODELS / "gopher_uniform.toml"), "-o", str(out)]) == 2
    assert "refusing" in capsys.readouterr().err
    assert (out / "keep.txt").read_text() == "mine"


def test_failure_midway_leaves_nothing(tmp_path, monkeypatch, capsys):
    """A failure after figures were written removes the temporary folder; the old report stays."""
    from analyzer.output import plots
    from analyzer.errors import ModelError

    out = tmp_path / "r"
    assert main(["report", str(MODELS / "gopher_uniform.toml"), "-o", str(out), "--modes", "2"]) == 0
    before = sorted(p.name for p in out.iterdir())

    def broken(*_a, **_k):
        raise ModelError("figure failed")

    monkeypatch.setattr(plots, "response_figure", broken)
    assert main(["report", str(MODELS / "gopher_uniform_sprung.toml"), "-o", str(out), "--modes", "2"]) == 2
    assert "figure failed" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == before  # previous report untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]  # no temporary folder left


def test_few_sections_rows_per_lumped_mode(tmp_path):
    """N = 3 with a sprung mass: 3 lumped modes, while exact theory has more (was an IndexError)."""
    model = tmp_path / "short.toml"
    model.write_text('[beam]\nsections = 3\nlength = 300.0\nEI = 1.5e10\nmu = 3.49\n'
                     '[[sprung_mass]]\nstation = 1\nmass = 20.0\nf0_cpm = 300\n')
    out = tmp_path / "rep"
    assert main(["report", str(model), "-o", str(out), "--modes", "8"]) == 0
    parser = _Tables()
    parser.feed((out / "index.html").read_text(encoding="utf-8"))
    table = parser.tables["modes-1"]
    assert len(table) - 1 == 3
    assert all(v is not None for v in column(table, "exact (cpm)"))
    assert "same 3-section model" in (out / "index.html").read_text(encoding="utf-8")


def test_intersection_tables_compare_like_with_like(tmp_path):
    """Sprung masses at two stations: each station's intersections are the beam with that
    station's sprung mass alone, and are compared with exactly that (was: with the modes of
    the full model, printing "differences" of up to +98 %)."""
    from analyzer.mechanics.lumped import lumped_modes

    model = tmp_path / "two.toml"
    model.write_text((MODELS / "gopher_nonuniform.toml").read_text()
                     + "\n[[sprung_mass]]\nstation = 4\nmass = 40.0\nf0_cpm = 180\n"
                     + "\n[[sprung_mass]]\nstation = 15\nmass = 25.0\nf0_cpm = 300\n")
    out = tmp_path / "rep"
    assert main(["report", str(model), "-o", str(out), "--modes", "5"]) == 0
    page = _Tables()
    page.feed((out / "index.html").read_text(encoding="utf-8"))
    m = load_model(model)
    for station, mass in ((4, m.sprung_masses[0]), (15, m.sprung_masses[1])):
        t = page.tables[f"intersections-1-{station}"]
        found = column(t, "natural frequency (cpm)")
        compared = column(t, t[0][2])  # the analog's modes the intersections are compared with
        diffs = [float(r[3]) for r in t[1:]]
        assert max(abs(d) for d in diffs) < 1e-6, diffs  # percent
        alone = [x.cpm for x in lumped_modes(m.beam, (mass,), max_cpm=found[-1] + 1e-3)]
        np.testing.assert_allclose(found, alone, atol=6e-5)
        np.testing.assert_allclose(compared, alone, atol=6e-5)
        assert "this station's sprung masses" in t[0][2]
