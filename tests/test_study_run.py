"""Running studies: a real Dask LocalCluster and a process pool give exactly the in-process
table; `analyzer study` writes CSV / Parquet (with the metadata) and the veering diagram, shows
progress, and refuses bad input with one message, exit 2, nothing written; the hull loss factor
through the command."""
from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest

from analyzer.cli import main
from analyzer.mechanics.study.engine import study

import distributed  # noqa: E402  (.[test] installs dask[distributed], pandas and pyarrow: no skips)
import pandas as pd  # noqa: E402
import pyarrow  # noqa: E402,F401

MODELS = Path(__file__).resolve().parent.parent / "models"
SPRUNG10 = MODELS / "gopher_nonuniform_sprung10.toml"
VARY = {"sprung_mass[0].f0_cpm": "100:600:13", "sprung_mass[0].fraction": "0.05:1:7"}


@pytest.fixture(scope="module")
def local_table():
    return study(str(SPRUNG10), VARY, max_cpm=600)


def test_dask_cluster_gives_exactly_the_local_table(local_table):
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote = study(str(SPRUNG10), VARY, max_cpm=600, scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(remote, local_table, check_exact=True)
    assert remote.attrs["study"]["cross_check"] == local_table.attrs["study"]["cross_check"]


def test_dask_cluster_with_small_chunks_streams_in_order(local_table):
    """Many chunks in flight over two workers: the rows still come back in configuration order."""
    from analyzer.mechanics.modelfile import load_model
    from analyzer.mechanics.study.engine import prepare, to_dataframe

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        s = prepare(load_model(SPRUNG10), list(VARY.items()), max_cpm=600, scheduler=cluster.scheduler_address,
                    chunk_size=5, model_name=str(SPRUNG10))
        starts = []
        chunks = []
        for c in s.chunks():
            starts.append(c.start)
            chunks.append(c)
    assert starts == list(range(0, 91, 5))
    pd.testing.assert_frame_equal(to_dataframe(s.columns, chunks, s.metadata), local_table, check_exact=True)


def test_process_pool_gives_exactly_the_local_table(local_table):
    pooled = study(str(SPRUNG10), VARY, max_cpm=600, workers=2)
    pd.testing.assert_frame_equal(pooled, local_table, check_exact=True)


def test_unreachable_scheduler_is_a_clear_error():
    from analyzer.mechanics.study.solve import StudyError

    with pytest.raises(StudyError, match="cannot connect"):
        study(str(SPRUNG10), VARY, max_cpm=600, scheduler="tcp://127.0.0.1:9")


# ---- the command ---------------------------------------------------------------------------------

ARGS = ["study", str(SPRUNG10), "--vary", "sprung_mass[0].f0_cpm=100:600:13", "--vary",
        "sprung_mass[0].fraction=0.05:1:7", "--max-cpm", "600"]


def test_csv_output_is_the_table(tmp_path, local_table):
    out = tmp_path / "s.csv"
    assert main(ARGS + ["-o", str(out)]) == 0
    back = pd.read_csv(out, dtype={"nodes": "Int64"}, true_values=["true"], false_values=["false"])
    assert list(back.columns) == list(local_table.columns)
    for col in local_table.columns:
        if local_table[col].dtype.kind == "f":
            np.testing.assert_array_equal(back[col].to_numpy(), local_table[col].to_numpy())  # repr round-trips
        else:
            assert back[col].tolist() == local_table[col].tolist(), col


def test_parquet_output_carries_the_metadata(tmp_path, local_table):
    from analyzer.output.study_files import read_metadata

    out = tmp_path / "s.parquet"
    assert main(ARGS + ["-o", str(out), "--seed", "4"]) == 0
    back = pd.read_parquet(out)
    assert back["frequency_cpm"].tolist() == local_table["frequency_cpm"].tolist()
    assert back["nodes"].isna().sum() == local_table["nodes"].isna().sum()
    meta = read_metadata(str(out))
    assert meta["model"] == str(SPRUNG10) and meta["paths"] == list(VARY)
    assert meta["design"] == "grid" and meta["method"] == "lumped" and meta["seed"] == 4
    assert meta["configurations"] == 91 and meta["rows"] == len(local_table)
    assert 0 < meta["cross_check"]["worst_relative_difference"] < 1e-9
    assert meta["cross_check"]["method"] == "analog" and len(meta["cross_check"]["configurations"]) == 3
    import analyzer

    assert meta["analyzer_version"] == analyzer.__version__


def test_stdout_csv_and_the_summary(capsys):
    assert main(["study", str(SPRUNG10), "--vary", "sprung_mass[0].station=2,10", "--max-cpm", "300"]) == 0
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert lines[0].startswith("config,sprung_mass[0].station,mode,")
    assert lines[1].startswith("0,2,1,")  # a station is an integer column
    assert "2 configurations" in err and "cross-check by analog" in err


def test_plot_is_written(tmp_path):
    png = tmp_path / "v.png"
    assert main(ARGS + ["--plot", str(png), "-o", str(tmp_path / "s.csv")]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    one = tmp_path / "one.png"
    assert main(["study", str(SPRUNG10), "--vary", "sprung_mass[0].mass=log:1:100:30", "--max-cpm", "400",
                 "--plot", str(one)]) == 0
    assert one.stat().st_size > 10_000


def test_veering_figure_draws_the_references():
    """f0 dashed along the diagonal when f0 is the x axis, the bare beam dotted, one panel per fraction."""
    from analyzer.mechanics.modelfile import load_model
    from analyzer.mechanics.study.engine import prepare
    from analyzer.mechanics.study.references import config_references
    from analyzer.output.study_plots import veering_figure

    s = prepare(load_model(SPRUNG10), [("sprung_mass[0].f0_cpm", "100:500:5"), ("sprung_mass[0].fraction", "0.1,0.5")],
                max_cpm=600)
    chunks = list(s.chunks())
    data = {k: np.concatenate([c.columns[k] for c in chunks]) for k in chunks[0].columns}
    refs = config_references(s.ctx, s.design.values(), {})
    np.testing.assert_allclose(refs["f0_cpm"][:, 0], s.design.values()[:, 0], rtol=1e-12)
    fig = veering_figure(data, ["sprung_mass[0].f0_cpm", "sprung_mass[0].fraction"], refs, max_cpm=600)
    axes = [a for a in fig.axes if a.get_visible()]
    assert len(axes) == 2
    dashed = [ln for ln in axes[0].lines if ln.get_linestyle() == "--"]
    assert len(dashed) == 1
    np.testing.assert_allclose(dashed[0].get_ydata(), [100, 200, 300, 400, 500])
    bare = [ln for ln in axes[0].lines if ln.get_linestyle() == ":"]
    from analyzer.mechanics.lumped import assemble, count_below

    below = count_below(assemble(s.ctx.model.beam, ()), 600 * 2 * np.pi / 60) - 2  # rigid-body modes
    assert len(bare) == below == 7


@pytest.mark.parametrize("extra, words", [
    (["--vary", "sprung_mass[0].f0=1:2:3"], "--vary sprung_mass[0].f0=1:2:3: unknown path (did you mean"),
    (["--vary", "sprung_mass[0].mass=1:2:0"], "--vary sprung_mass[0].mass=1:2:0: the count must be at least 1"),
    (["--vary", "sprung_mass[0].mass="], "--vary sprung_mass[0].mass=: empty spec"),
    (["--vary", "sprung_mass[0].mass=-1,2"], "--vary sprung_mass[0].mass=-1,2: configuration 0 "
                                             "(sprung_mass[0].mass = -1.0): sprung_mass[0].mass: must be a positive"),
    (["--vary", "sprung_mass[0].station=0:40:41"], "configuration 21 (sprung_mass[0].station = 21)"),
    (["--vary", "sprung_mass[0].mass"], "--vary sprung_mass[0].mass: give PATH=SPEC"),
    (["--vary", "sprung_mass[0].mass=1,2", "--design", "lhs"], "--design lhs: give --samples N"),
    (["--vary", "sprung_mass[0].mass=1,2", "--samples", "3"], "--samples: only for the lhs design"),
    (["--vary", "sprung_mass[0].mass=1,2", "--max-cpm", "0"], "--max-cpm: must be a positive number"),
    (["--vary", "sprung_mass[0].mass=1,2", "--cross-check", "1"], "--cross-check: every study cross-checks"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, extra, words):
    out = tmp_path / "s.csv"
    png = tmp_path / "s.png"
    assert main(["study", str(SPRUNG10)] + extra + ["-o", str(out), "--plot", str(png)]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1, err
    assert list(tmp_path.iterdir()) == []


def test_workers_and_scheduler_exclude_each_other(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["study", str(SPRUNG10), "--vary", "sprung_mass[0].mass=1,2", "--workers", "2",
              "--scheduler", "tcp://127.0.0.1:1"])
    assert exc.value.code == 2 and "not allowed with" in capsys.readouterr().err


def test_a_failing_study_leaves_nothing_behind(tmp_path, capsys, monkeypatch):
    """The cross-check fails after every chunk was written to the temporary file: no table."""
    from dataclasses import replace

    import analyzer.mechanics.solve as solve_mod

    real = solve_mod.analog_modes
    monkeypatch.setattr(solve_mod, "analog_modes",
                        lambda model, max_cpm=None, drive_station=0:
                        [replace(m, omega=m.omega * 1.001) for m in real(model, max_cpm, drive_station)])
    out = tmp_path / "s.csv"
    assert main(ARGS + ["-o", str(out)]) == 2
    assert "cross-check" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_progress_line():
    from analyzer.cli.study_commands import Progress

    buf = io.StringIO()
    p = Progress(buf, delay=0.0)
    p.t0 -= 2.0  # as if two seconds had passed
    p(500, 2000)
    text = buf.getvalue()
    assert text.startswith("study: 500/2000 configurations, ") and "/s, ETA " in text
    rate = float(text.split(", ")[1].split("/")[0])
    assert 200 <= rate <= 260  # 500 in about 2 s
    quiet = io.StringIO()
    Progress(quiet)(10, 20)  # under a second: nothing
    assert quiet.getvalue() == ""


# ---- the loss factor through the command ------------------------------------------------------

def test_loss_factor_study_through_the_command(tmp_path):
    """`--vary damping.loss_factor=...` on the bare nonuniform beam: ζ = sin(atan(η)/2) on every
    mode (the closed form of a hull loss factor without sprung masses)."""
    out = tmp_path / "loss.csv"
    assert main(["study", str(MODELS / "gopher_nonuniform.toml"), "--vary", "damping.loss_factor=0,0.1",
                 "--max-cpm", "300", "-o", str(out)]) == 0
    table = pd.read_csv(out)
    zeta = math.sin(math.atan(0.1) / 2)
    assert (table[table.config == 0].zeta == 0).all()
    np.testing.assert_allclose(table[table.config == 1].zeta, zeta, rtol=1e-9)


def test_hull_at_rest_is_an_empty_csv_field(tmp_path):
    """Two equal sprung masses at one station, one f0: their antiphase mode at exactly f0 moves
    no station, so it has no node count (an empty field), in the CSV as in the DataFrame."""
    model = tmp_path / "pair.toml"
    model.write_text('[beam]\nsections = 10\nlength = 300.0\nEI = 1e10\nmu = 3.0\n'
                     '[[sprung_mass]]\nstation = 4\nmass = 20.0\nf0_cpm = 300\n'
                     '[[sprung_mass]]\nstation = 4\nmass = 20.0\nf0_cpm = 300\n')
    out = tmp_path / "pair.csv"
    assert main(["study", str(model), "--vary", "sprung_mass[1].mass=5,20", "--max-cpm", "400", "-o", str(out)]) == 0
    rows = [line.split(",") for line in out.read_text().splitlines()]
    head, body = rows[0], rows[1:]
    empty = [r for r in body if r[head.index("nodes")] == ""]
    assert len(empty) == 2  # one per configuration (the tuning is kept when the mass changes)
    for r in empty:
        assert float(r[head.index("frequency_cpm")]) == pytest.approx(300.0, rel=1e-9)
        assert r[head.index("added")] == "true"


def test_missing_optional_packages_are_named(monkeypatch, tmp_path, capsys):
    """Each optional package, when absent, is an error that names the extra to install."""
    import sys

    from analyzer.mechanics.study.engine import dask_client, import_pandas
    from analyzer.mechanics.study.solve import StudyError
    from analyzer.output.files import OutputError
    from analyzer.output.study_files import import_pyarrow

    for name in ("distributed", "pandas", "pyarrow"):
        monkeypatch.setitem(sys.modules, name, None)  # `import name` now raises ImportError
    with pytest.raises(StudyError, match=r"dask\[distributed\].*analyzer\[study\]"):
        dask_client("tcp://127.0.0.1:1")
    with pytest.raises(StudyError, match=r"pandas.*analyzer\[study\]"):
        import_pandas()
    with pytest.raises(OutputError, match=r"pyarrow.*analyzer\[study\]"):
        import_pyarrow()
    out = tmp_path / "s.parquet"
    assert main(["study", str(SPRUNG10), "--vary", "sprung_mass[0].mass=1,2", "-o", str(out)]) == 2
    assert "pyarrow" in capsys.readouterr().err and not out.exists()
