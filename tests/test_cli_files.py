"""Every command through the one output writer and the input guards (issue 15), as a user
runs them: the data-loss, disclosure and message cases of the issue, one test each.

(The writer itself, case by case, is tests/test_output_files.py; the input guards are
tests/test_input_files.py.)"""
from __future__ import annotations

import errno
import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from analyzer.cli import main
from analyzer.output.files import MANIFEST, TEMP_PREFIX

ROOT = Path(__file__).resolve().parent.parent
TANK = "tank\nI1 0 a AC 1\nR1 a 0 1k\nL1 a 0 1m\nC1 a 0 1u\n"  # f0 = 5.03 kHz
TINY = ('title = "tiny"\n[beam]\nsections = 4\nlength = 100.0\nEI = 1.5e10\nmu = 3.49\n'
        '[[sprung_mass]]\nstation = 2\nmass = 10.0\nf0_cpm = 3000\n')
TABLE = (ROOT / "analyzer" / "data" / "gopher_mariner_nonuniform.csv").read_text()


def fails(capsys, argv) -> str:
    """Exit 2 with exactly one line on stderr, nothing on stdout; the line."""
    assert main([str(a) for a in argv]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1 and err.endswith("\n"), err
    return err[:-1]


def snapshot(folder: Path) -> dict[str, bytes | str]:
    """Every entry under ``folder``: bytes of files, targets of links."""
    out: dict[str, bytes | str] = {}
    for p in sorted(folder.rglob("*")):
        key = str(p.relative_to(folder))
        out[key] = ("-> " + os.readlink(p)) if p.is_symlink() else p.read_bytes() if p.is_file() else "dir"
    return out


def temps(folder: Path) -> list[str]:
    return [p.name for p in folder.rglob("*") if p.name.startswith(TEMP_PREFIX)]


@pytest.fixture
def files(tmp_path):
    (tmp_path / "tank.cir").write_text(TANK)
    (tmp_path / "tiny.toml").write_text(TINY)
    (tmp_path / "o.csv").write_text("mine\n")
    return tmp_path


# ---- data loss -------------------------------------------------------------------------------

@pytest.mark.parametrize("argv", [
    ["sweep", "tank.cir", "--start", "1", "--stop", "1e4", "-o", "o.csv"],
    ["modes", "tiny.toml", "-o", "o.csv"],
    ["response", "tiny.toml", "--station", "2", "--points", "50", "-o", "o.csv"],
])
def test_a_plot_into_a_missing_folder_leaves_the_output_alone(files, capsys, argv):
    # issue 15: `sweep X.cir -o o.csv --plot nodir/p.png` exited 2 having replaced o.csv
    before = snapshot(files)
    argv = [str(files / a) if a.endswith((".cir", ".toml", ".csv")) else a for a in argv]
    msg = fails(capsys, argv + ["--plot", str(files / "nodir" / "p.png")])
    assert msg == f"{files / 'nodir' / 'p.png'}: --plot: folder {str(files / 'nodir')!r} does not exist"
    assert snapshot(files) == before


def test_a_failing_figure_leaves_the_output_alone(files, capsys, monkeypatch):
    from analyzer.errors import AnalyzerError
    from analyzer.output import plots

    def broken(*a, **k):
        raise AnalyzerError("figure failed")

    monkeypatch.setattr(plots, "sweep_figure", broken)
    before = snapshot(files)
    msg = fails(capsys, ["sweep", files / "tank.cir", "--start", "1", "--stop", "1e4",
                         "-o", files / "o.csv", "--plot", files / "p.png"])
    assert msg.endswith("figure failed")
    assert snapshot(files) == before


def test_the_output_and_the_figure_are_written_together(files, capsys):
    assert main([str(a) for a in ["sweep", files / "tank.cir", "--start", "1", "--stop", "1e4",
                                  "--points", "5", "-o", files / "o.csv", "--plot", files / "p.png"]]) == 0
    rows = (files / "o.csv").read_text().splitlines()
    assert rows[0] == "frequency_hz,a_re,a_im" and len(rows) == 6
    # the tank's impedance R ∥ jωL ∥ 1/(jωC) at the last point, 1e4 Hz, driven by 1 A
    w = 2 * 3.141592653589793 * 1e4
    z = 1 / (1 / 1e3 + 1 / (1j * w * 1e-3) + 1j * w * 1e-6)
    f, re, im = map(float, rows[-1].split(","))
    assert f == 1e4 and complex(re, im) == pytest.approx(z, rel=1e-12)
    assert (files / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert temps(files) == []


def test_an_included_file_is_never_an_output(files, capsys):
    # issue 15: only the file named on the command line was protected
    (files / "sub.inc").write_text("R2 a 0 2k\n")
    (files / "deck.cir").write_text("t\n.include sub.inc\nI1 0 a AC 1\nC1 a 0 1u\n")
    before = snapshot(files)
    msg = fails(capsys, ["export-spice", files / "deck.cir", "-o", files / "sub.inc"])
    assert msg == f"{files / 'sub.inc'}: -o: is the input file; choose another output name"
    msg = fails(capsys, ["export-spice", files / "deck.cir", "-o", f"{files}/./sub.inc"])
    assert msg == f"{files}/./sub.inc: -o: is the input file {files / 'sub.inc'}; choose another output name"
    assert snapshot(files) == before


def test_a_model_table_is_never_an_output(files, capsys):
    (files / "t.csv").write_text(TABLE)
    (files / "m.toml").write_text('[beam]\ntable = "t.csv"\n')
    before = snapshot(files)
    msg = fails(capsys, ["build", files / "m.toml", "-o", files / "t.csv"])
    assert msg == f"{files / 't.csv'}: -o: is the input file; choose another output name"
    assert snapshot(files) == before


def test_a_compared_model_is_never_an_output(files, capsys):
    (files / "other.toml").write_text(TINY)
    before = snapshot(files)
    msg = fails(capsys, ["modes", files / "tiny.toml", "--compare", files / "other.toml",
                         "--plot", files / "p.png", "-o", files / "other.toml"])
    assert msg == f"{files / 'other.toml'}: -o: is the input file; choose another output name"
    assert snapshot(files) == before


def _device_clone(tmp_path: Path) -> Path | None:
    """A character device like /dev/null, made in tmp_path (root only): what `-o /dev/null`
    meets, without risking the real one."""
    dev = tmp_path / "null"
    try:
        os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except (PermissionError, OSError):
        return None
    return dev


def test_devices_fifos_and_process_files_are_refused(files, capsys):
    # issue 15: as root, -o /dev/null, /dev/full or /dev/stdout were replaced by regular files
    os.mkfifo(files / "fifo")
    (files / "out").symlink_to("/proc/self/fd/1")  # what /dev/stdout is
    cases = [(files / "fifo", "a FIFO (named pipe)")]
    dev = _device_clone(files)
    if dev is not None:
        cases.append((dev, "a character device"))
    for target, kind in cases:
        msg = fails(capsys, ["resonances", files / "tank.cir", "--start", "1", "--stop", "1e4", "-o", target])
        assert msg == (f"{target}: -o: is {kind}, not a regular file; refusing to write to it; "
                       "use '-' for standard output")
        assert stat.S_ISFIFO(os.lstat(target).st_mode) or stat.S_ISCHR(os.lstat(target).st_mode)
    msg = fails(capsys, ["resonances", files / "tank.cir", "--start", "1", "--stop", "1e4", "-o", files / "out"])
    assert msg == (f"{files / 'out'}: names an open file of a process (through /proc); "
                   "use '-' for standard output")
    assert os.readlink(files / "out") == "/proc/self/fd/1"


def test_a_link_is_written_through_and_permissions_are_kept(files, capsys):
    # issue 15: a symlink given as -o was replaced; every output became mode 0600
    (files / "real.txt").write_text("old\n")
    os.chmod(files / "real.txt", 0o640)
    (files / "link.txt").symlink_to("real.txt")
    argv = ["resonances", files / "tank.cir", "--start", "1", "--stop", "1e4"]
    assert main([str(a) for a in argv + ["-o", files / "link.txt"]]) == 0
    assert os.readlink(files / "link.txt") == "real.txt"
    text = (files / "real.txt").read_text()
    assert text.startswith("tank: 1 resonance in 1 .. 10000 Hz")
    assert stat.S_IMODE(os.stat(files / "real.txt").st_mode) == 0o640
    old = os.umask(0o027)
    try:
        assert main([str(a) for a in argv + ["-o", files / "new.txt"]]) == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(files / "new.txt").st_mode) == 0o640  # 0o666 & ~0o027
    assert (files / "new.txt").read_text() == text


def test_a_full_disk_names_the_output_file(files, capsys, monkeypatch):
    # issue 15: "[Errno 28] No space left on device" without a file name
    from analyzer.output import atomic

    real_write = os.write

    def full(fd, data):
        if fd > 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(fd, data)

    monkeypatch.setattr(atomic.os, "write", full)
    before = snapshot(files)
    msg = fails(capsys, ["export-spice", files / "tank.cir", "-o", files / "o.csv"])
    assert msg == f"{files / 'o.csv'}: cannot write: No space left on device"
    assert snapshot(files) == before


def test_a_full_stdout_is_an_error_not_a_silent_truncation(files):
    # issue 15: output to a redirected stdout on a full file system was cut, exit 0
    with open("/dev/full", "w") as full:
        r = subprocess.run([sys.executable, "-m", "analyzer", "resonances", str(files / "tank.cir"),
                            "--start", "1", "--stop", "1e4"], stdout=full, stderr=subprocess.PIPE,
                           text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr == "<stdout>: cannot write: No space left on device\n"


# ---- report folders ---------------------------------------------------------------------------

def test_a_report_refuses_a_folder_holding_a_users_file(files, capsys):
    # issue 15: a rerun deleted every other file of the folder, a model kept there included
    rep = files / "rep"
    assert main(["report", str(files / "tiny.toml"), "-o", str(rep), "--modes", "2"]) == 0
    capsys.readouterr()
    shutil.copy(files / "tiny.toml", rep / "mine.toml")
    before = snapshot(files)
    msg = fails(capsys, ["report", files / "tiny.toml", "-o", rep, "--modes", "2"])
    assert msg == (f"{rep}: holds 'mine.toml', which analyzer did not write there "
                   f"({MANIFEST} does not list it); refusing to replace the folder: choose another "
                   "folder or remove that file")
    assert snapshot(files) == before


def test_a_report_rerun_replaces_exactly_its_own_files(files, capsys):
    rep = files / "rep"
    (files / "other.toml").write_text(TINY.replace("station = 2", "station = 1"))
    assert main(["report", str(files / "tiny.toml"), str(files / "other.toml"), "-o", str(rep),
                 "--modes", "2"]) == 0
    first = json.loads((rep / MANIFEST).read_text())["analyzer-manifest"]["files"]
    assert any(n.startswith("2-other-") for n in first)
    assert main(["report", str(files / "tiny.toml"), "-o", str(rep), "--modes", "2"]) == 0
    second = json.loads((rep / MANIFEST).read_text())["analyzer-manifest"]["files"]
    assert sorted(p.name for p in rep.iterdir()) == sorted(second + [MANIFEST])
    assert not any(n.startswith("2-other-") for n in second)  # the second model's figures went
    assert set(second) <= set(first) and temps(files) == []


def test_a_report_written_before_manifests_is_replaced(files, capsys):
    from analyzer.output.report import _MARKER

    rep = files / "rep"
    rep.mkdir()
    (rep / "index.html").write_text(f"<html><head>{_MARKER}</head><body>"
                                    '<img src="1-old-modes.png"></body></html>')
    (rep / "1-old-modes.png").write_bytes(b"\x89PNG old")
    assert main(["report", str(files / "tiny.toml"), "-o", str(rep), "--modes", "2"]) == 0
    capsys.readouterr()
    assert not (rep / "1-old-modes.png").exists() and (rep / MANIFEST).exists()
    # ... but not with a file of its own that the old page does not show
    (rep / MANIFEST).unlink()
    (rep / "notes.txt").write_text("mine")
    msg = fails(capsys, ["report", files / "tiny.toml", "-o", rep, "--modes", "2"])
    assert "holds 'notes.txt', which analyzer did not write there (it holds no analyzer manifest)" in msg
    assert (rep / "notes.txt").read_text() == "mine"


# ---- untrusted decks and what messages show --------------------------------------------------

def test_restrict_includes_refuses_by_path_and_never_shows_the_file(tmp_path, capsys):
    # issue 15: `.include /etc/shadow` printed "/etc/shadow:1: root:*:...: too few fields"
    (tmp_path / "secret").write_text("hunter2-is-the-password\n")
    job = tmp_path / "job"
    job.mkdir()
    (job / "deck.cir").write_text("t\nI1 0 a AC 1\nR1 a 0 1\n.include ../secret\n")
    (job / "ok.inc").write_text("C1 a 0 1u\n")
    argv = ["sweep", job / "deck.cir", "--start", "1", "--stop", "2", "--restrict-includes"]
    msg = fails(capsys, argv)
    assert msg == (f"{job / 'deck.cir'}:4: .include '../secret': '{tmp_path / 'secret'}' is outside the "
                   f"folder {job} (--restrict-includes: only files in the input's folder tree are read)")
    (job / "deck.cir").write_text("t\nI1 0 a AC 1\nR1 a 0 1\n.include ok.inc\n")
    assert main([str(a) for a in argv]) == 0  # inside the folder: read as usual


def test_restrict_includes_confines_a_model_table(tmp_path, capsys):
    (tmp_path / "t.csv").write_text(TABLE)
    job = tmp_path / "job"
    job.mkdir()
    (job / "m.toml").write_text('[beam]\ntable = "../t.csv"\n')
    msg = fails(capsys, ["build", job / "m.toml", "--restrict-includes"])
    assert msg.startswith(f"{job / 'm.toml'}: beam.table: ") and "is outside the folder" in msg
    assert main(["build", str(job / "m.toml"), "-o", str(job / "m.cir")]) == 0  # the default: read


def test_a_huge_bad_token_is_quoted_briefly(tmp_path, capsys):
    # issue 15: a 100 MB bad token gave 200 MB on stderr
    p = tmp_path / "deck.cir"
    p.write_text("t\nI1 0 a AC 1\nR1 a 0 " + "z" * 1_000_000 + "\n")
    msg = fails(capsys, ["sweep", p, "--start", "1", "--stop", "2"])
    assert msg.startswith(f"{p}:3: R1: resistance: expected a number or {{expression}}, got 'zzz")
    assert "(1,000,002 characters)" in msg and len(msg) < 400


def test_a_model_value_is_quoted_briefly_and_on_one_line(tmp_path, capsys):
    p = tmp_path / "m.toml"
    p.write_text('title = ["' + "x" * 100_000 + '"]\n[beam]\nsections = 4\nlength = 100.0\n'
                 'EI = 1.5e10\nmu = 3.49\n"bad\\nkey" = 1\n')
    msg = fails(capsys, ["modes", p])
    assert msg.startswith(f"{p}: title: must be a string, got ['xxx") and len(msg) < 200
    p.write_text(TINY + '"bad\\nkey" = 1\n')  # (a key of [[sprung_mass]])
    msg = fails(capsys, ["modes", p])
    assert msg.startswith(f"{p}: sprung_mass[0].'bad\\nkey': unknown key")


@pytest.mark.parametrize("encoding, name", [("utf-16", "UTF-16 (little-endian)"),
                                            ("utf-32-be", "UTF-32 (big-endian)")])
def test_utf16_and_utf32_files_are_named_as_such(tmp_path, capsys, encoding, name):
    # issue 15: a UTF-16 netlist was "unknown element '\x00I...'"
    deck, model, table = tmp_path / "deck.cir", tmp_path / "m.toml", tmp_path / "t.csv"
    deck.write_bytes(TANK.encode(encoding))
    model.write_bytes(TINY.encode(encoding))
    msg = fails(capsys, ["sweep", deck, "--start", "1", "--stop", "2"])
    assert msg.startswith(f"{deck}: netlist ") and name in msg and "save it as UTF-8" in msg
    msg = fails(capsys, ["modes", model])
    assert msg.startswith(f"{model}: model file ") and name in msg
    table.write_bytes(TABLE.encode(encoding))
    model.write_text('[beam]\ntable = "t.csv"\n')
    msg = fails(capsys, ["modes", model])
    assert msg.startswith(f"{model}: beam.table: {table}: ") and name in msg


def test_a_model_message_names_the_key_not_the_element(tmp_path, capsys):
    # issue 15: "Rd0: resistance ..." instead of the model file's key
    p = tmp_path / "m.toml"
    p.write_text(TINY + "damping = 1e-300\n")
    for argv in (["modes", p], ["build", p], ["response", p, "--station", "2"]):
        msg = fails(capsys, argv)
        assert msg.startswith(f"{p}: sprung_mass[0].damping: the analog's damper resistor "
                              "1/(lambda*nu*c) is 5e+306, outside the range")
        assert "Rd0" not in msg


def test_a_singular_analog_is_described_in_the_models_words(tmp_path, capsys):
    from analyzer.mechanics.compile import in_model_terms

    assert in_model_terms("dependent equations: KCL at v2, KCL at u0; undetermined: V(a1), I(Nt0), "
                          "Rd0, Lb3, Idrive") == (
        "dependent equations: KCL at station 2, KCL at sprung_mass[0]; undetermined: V(the rotation "
        "of segment 1), I(the lever of segment 0 (dx/tau)), sprung_mass[0].damping, the bending "
        "flexibility at station 3, the drive")
    p = tmp_path / "m.toml"
    p.write_text(TINY + "damping = 1e30\n")  # a damper 5e-24 ohm: welded, numerically singular
    msg = fails(capsys, ["modes", p])
    assert msg.startswith(f"{p}: the model's analog circuit: ") and "sprung_mass[0]" in msg
    assert " v2" not in msg and "(u0)" not in msg


@pytest.mark.parametrize("opts, tail", [
    (["--start", "5", "--stop", "1"], "5 .. 1 Hz (from --start and --stop)"),
    (["--start", "1e6"], "1e+06 .. 100000 Hz (from --start with the .ac line)"),
])
def test_start_not_below_stop_names_the_file(tmp_path, capsys, opts, tail):
    p = tmp_path / "deck.cir"
    p.write_text(TANK + ".ac dec 10 10 1e5\n")
    msg = fails(capsys, ["resonances", p, *opts])
    line = "" if "--stop" in opts else ":6"
    assert msg == f"{p}{line}: the band needs start < stop, got {tail}"
