"""The one output writer (analyzer/output/files.py, on analyzer/output/atomic.py).

One test per "Data loss" case of issue 15, plus the contract around them: a failing
render or write leaves every target byte-identical and no temporary file behind,
whatever the way out (exception, SIGTERM, SIGINT; SIGKILL leftovers are cleaned by
the next commit in the folder).
"""
from __future__ import annotations

import errno
import os
import signal
import socket
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from analyzer.output import files  # noqa: E402
from analyzer.output.files import MANIFEST, OutputError, Outputs  # noqa: E402


def snapshot(folder: Path) -> dict[str, tuple[bytes | str, int]]:
    """Every entry of ``folder``: name -> (content or link target, permission bits)."""
    out = {}
    for p in sorted(folder.iterdir()):
        st = os.lstat(p)
        if stat.S_ISLNK(st.st_mode):
            out[p.name] = ("-> " + os.readlink(p), 0)
        elif stat.S_ISREG(st.st_mode):
            out[p.name] = (p.read_bytes(), stat.S_IMODE(st.st_mode))
        else:
            out[p.name] = (stat.filemode(st.st_mode)[0], stat.S_IMODE(st.st_mode))
    return out


def temps(folder: Path) -> list[str]:
    return [p.name for p in folder.iterdir() if p.name.startswith(files.TEMP_PREFIX)]


def fail(*a, **k):
    raise RuntimeError("render failed")


# ---- all or nothing ------------------------------------------------------------------

def test_commit_writes_every_output(tmp_path):
    out = Outputs()
    out.file(tmp_path / "o.csv", "a,b\n1,2\n")
    out.file(tmp_path / "p.png", lambda: b"\x89PNG...", option="--plot")
    done = out.commit()
    assert (tmp_path / "o.csv").read_text() == "a,b\n1,2\n"
    assert (tmp_path / "p.png").read_bytes() == b"\x89PNG..."
    assert done.written == (str(tmp_path / "o.csv"), str(tmp_path / "p.png"))
    assert temps(tmp_path) == []


def test_plot_in_a_missing_folder_fails_before_anything_is_written(tmp_path):
    # issue 15: `sweep X.cir -o o.csv --plot nodir/p.png` replaced o.csv, then exited 2
    (tmp_path / "o.csv").write_text("old\n")
    before = snapshot(tmp_path)
    out = Outputs()
    out.file(tmp_path / "o.csv", "new\n")
    with pytest.raises(OutputError) as err:
        out.file(tmp_path / "nodir" / "p.png", b"png", option="--plot")
    assert str(err.value) == f"{tmp_path / 'nodir' / 'p.png'}: --plot: folder {str(tmp_path / 'nodir')!r} does not exist"
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("failing", [0, 1])
def test_a_failing_render_leaves_every_target_untouched(tmp_path, failing):
    (tmp_path / "o.csv").write_text("old csv\n")
    (tmp_path / "p.png").write_bytes(b"old png")
    before = snapshot(tmp_path)
    out = Outputs()
    out.file(tmp_path / "o.csv", fail if failing == 0 else "new\n")
    out.file(tmp_path / "p.png", fail if failing == 1 else b"new", option="--plot")
    with pytest.raises(RuntimeError, match="render failed"):
        out.commit()
    assert snapshot(tmp_path) == before


def test_a_failing_write_leaves_every_target_untouched(tmp_path, monkeypatch):
    # the second file hits ENOSPC: the first, already written to its temporary file,
    # must not be renamed into place either
    (tmp_path / "o.csv").write_text("old csv\n")
    (tmp_path / "p.png").write_bytes(b"old png")
    before = snapshot(tmp_path)
    real_write = os.write
    calls = []

    def write(fd, data):
        calls.append(len(data))
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_write(fd, data)

    monkeypatch.setattr(files.os, "write", write)
    out = Outputs()
    out.file(tmp_path / "o.csv", "new csv\n")
    out.file(tmp_path / "p.png", b"new png", option="--plot")
    with pytest.raises(OutputError) as err:
        out.commit()
    monkeypatch.undo()
    assert str(err.value) == f"{tmp_path / 'p.png'}: cannot write: No space left on device"
    assert files.TEMP_PREFIX not in str(err.value)
    assert snapshot(tmp_path) == before


def test_short_writes_are_continued(tmp_path, monkeypatch):
    real_write = os.write
    monkeypatch.setattr(files.os, "write", lambda fd, data: real_write(fd, bytes(data[:3])))
    out = Outputs()
    out.file(tmp_path / "o.txt", "0123456789" * 7)
    out.commit()
    monkeypatch.undo()
    assert (tmp_path / "o.txt").read_text() == "0123456789" * 7


def test_a_write_that_makes_no_progress_is_an_error(tmp_path, monkeypatch):
    monkeypatch.setattr(files.os, "write", lambda fd, data: 0)
    out = Outputs()
    out.file(tmp_path / "o.txt", "x")
    with pytest.raises(OutputError, match="short write"):
        out.commit()
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []


# ---- permissions ------------------------------------------------------------------------

@pytest.mark.parametrize("umask", [0o022, 0o027, 0o077])
def test_a_new_file_follows_the_umask(tmp_path, umask):
    old = os.umask(umask)
    try:
        out = Outputs()
        out.file(tmp_path / "o.csv", "x\n")
        out.commit()
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "o.csv").st_mode) == 0o666 & ~umask


@pytest.mark.parametrize("mode", [0o644, 0o640, 0o755, 0o600, 0o664])
def test_a_replaced_file_keeps_its_permissions(tmp_path, mode):
    p = tmp_path / "o.csv"
    p.write_text("old\n")
    os.chmod(p, mode)
    old = os.umask(0o077)  # would give 0600 to a new file
    try:
        out = Outputs()
        out.file(p, "new\n")
        out.commit()
    finally:
        os.umask(old)
    assert p.read_text() == "new\n"
    assert stat.S_IMODE(os.stat(p).st_mode) == mode


def test_a_read_only_file_is_refused():
    # root may write any file: as root, the check runs with an unprivileged effective uid
    import shutil
    import tempfile

    folder = tempfile.mkdtemp()  # under /tmp: reachable by that user too
    p = os.path.join(folder, "o.csv")
    try:
        os.chmod(folder, 0o777)
        Path(p).write_text("old\n")
        os.chmod(p, 0o444)
        as_nobody = os.geteuid() == 0
        if as_nobody:
            os.seteuid(65534)
        try:
            with pytest.raises(OutputError) as err:
                Outputs().file(p, "new")
        finally:
            if as_nobody:
                os.seteuid(0)
        assert str(err.value) == f"{p}: -o: is read-only"
        assert Path(p).read_text() == "old\n"
    finally:
        shutil.rmtree(folder)


# ---- links and things that are not regular files -------------------------------------------

def test_a_symlink_is_written_through(tmp_path):
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "data.csv"
    target.write_text("old\n")
    os.chmod(target, 0o640)
    link = tmp_path / "link.csv"
    link.symlink_to("real/data.csv")
    out = Outputs()
    out.file(link, "new\n")
    out.commit()
    assert os.path.islink(link) and os.readlink(link) == "real/data.csv"
    assert target.read_text() == "new\n"
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o640
    assert temps(tmp_path) == [] and temps(tmp_path / "real") == []


def test_a_chain_of_symlinks_and_a_dangling_one(tmp_path):
    (tmp_path / "a").symlink_to("b")
    (tmp_path / "b").symlink_to("c.csv")  # c.csv does not exist: created through the chain
    out = Outputs()
    out.file(tmp_path / "a", "x\n")
    out.commit()
    assert (tmp_path / "c.csv").read_text() == "x\n"
    assert os.readlink(tmp_path / "a") == "b" and os.readlink(tmp_path / "b") == "c.csv"


def test_a_symlink_loop_is_refused(tmp_path):
    (tmp_path / "a").symlink_to("b")
    (tmp_path / "b").symlink_to("a")
    with pytest.raises(OutputError, match="symbolic links"):
        Outputs().file(tmp_path / "a", "x")


@pytest.mark.parametrize("device", ["/dev/null", "/dev/full", "/dev/zero"])
def test_a_device_is_refused_and_left_alone(device):
    # issue 15: as root, -o /dev/null or /dev/full replaced the device with a file
    before = os.lstat(device)
    assert stat.S_ISCHR(before.st_mode)
    with pytest.raises(OutputError) as err:
        Outputs().file(device, "x\n")
    assert str(err.value) == (f"{device}: -o: is a character device, not a regular file; "
                              "refusing to write to it; use '-' for standard output")
    after = os.lstat(device)
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev


@pytest.mark.parametrize("path", ["/dev/stdout", "/dev/stderr", "/dev/fd/1", "/proc/self/fd/1"])
def test_a_path_to_an_open_file_of_the_process_is_refused(path):
    if not os.path.exists(path):
        pytest.skip(f"{path} does not exist here")
    before = os.lstat(path)
    with pytest.raises(OutputError, match="use '-' for standard output"):
        Outputs().file(path, "x\n")
    assert os.lstat(path) == before


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "f"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match=r"is a FIFO \(named pipe\), not a regular file"):
        Outputs().file(fifo, "x\n")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_a_socket_is_refused(tmp_path):
    path = tmp_path / "s"
    with socket.socket(socket.AF_UNIX) as s:
        s.bind(str(path))
        with pytest.raises(OutputError, match="is a socket, not a regular file"):
            Outputs().file(path, "x\n")
    assert stat.S_ISSOCK(os.lstat(path).st_mode)


def test_a_directory_is_refused(tmp_path):
    with pytest.raises(OutputError, match="is a directory, not a regular file"):
        Outputs().file(tmp_path, "x\n")
    with pytest.raises(OutputError, match="is a directory"):
        Outputs().file(str(tmp_path) + "/", "x\n")


def test_a_target_that_changed_into_a_fifo_is_refused_at_commit(tmp_path):
    out = Outputs()
    out.file(tmp_path / "o", "x\n")
    os.mkfifo(tmp_path / "o")
    with pytest.raises(OutputError, match="FIFO"):
        out.commit()
    assert stat.S_ISFIFO(os.lstat(tmp_path / "o").st_mode) and temps(tmp_path) == []


# ---- inputs are never outputs -------------------------------------------------------------------

def test_the_netlist_an_included_file_and_a_table_are_protected(tmp_path):
    # issue 15: only the file named on the command line was protected
    for name in ("deck.cir", "sub.inc", "table.csv"):
        (tmp_path / name).write_text(name)
    before = snapshot(tmp_path)
    out = Outputs([tmp_path / "deck.cir"])
    out.protect(tmp_path / "sub.inc")
    out.protect(tmp_path / "table.csv")
    for name in ("deck.cir", "sub.inc", "table.csv"):
        with pytest.raises(OutputError) as err:
            out.file(tmp_path / name, "x")
        assert str(err.value) == f"{tmp_path / name}: -o: is the input file; choose another output name"
    assert snapshot(tmp_path) == before


def test_an_input_is_protected_through_links_and_other_spellings(tmp_path):
    (tmp_path / "sub").mkdir()
    inc = tmp_path / "sub" / "part.inc"
    inc.write_text("R1 a b 1\n")
    (tmp_path / "alias.inc").symlink_to("sub/part.inc")
    os.link(inc, tmp_path / "hard.inc")
    out = Outputs([inc])
    for spelling in (tmp_path / "alias.inc", tmp_path / "sub" / ".." / "sub" / "part.inc",
                     tmp_path / "hard.inc"):
        with pytest.raises(OutputError, match=f"is the input file {inc}"):
            out.file(spelling, "x")
    assert inc.read_text() == "R1 a b 1\n"


def test_an_input_that_does_not_exist_yet_is_protected_by_its_real_path(tmp_path):
    (tmp_path / "link").symlink_to("later.csv")  # dangling
    out = Outputs([tmp_path / "later.csv"])
    with pytest.raises(OutputError, match="is the input file"):
        out.file(tmp_path / "link", "x")


def test_protecting_after_staging_checks_the_staged_targets(tmp_path):
    out = Outputs()
    out.file(tmp_path / "o.inc", "x")
    with pytest.raises(OutputError, match="is the input file"):
        out.protect(tmp_path / "o.inc")  # e.g. the parse found it included


def test_two_options_naming_one_file(tmp_path):
    out = Outputs()
    out.file(tmp_path / "a.png", b"x")
    (tmp_path / "b.png").symlink_to("a.png")
    with pytest.raises(OutputError, match="--plot and -o name the same file"):
        out.file(tmp_path / "b.png", b"y", option="--plot")


# ---- standard output --------------------------------------------------------------------------

STDOUT_SCRIPT = textwrap.dedent("""
    import sys
    sys.path.insert(0, {root!r})
    from analyzer.output.files import Outputs, OutputError
    out = Outputs()
    out.file("-", "x" * {size})
    if {with_file}:
        out.file({file!r}, "file content\\n", option="--plot")
    try:
        done = out.commit()
    except OutputError as exc:
        print(exc, file=sys.stderr)
        sys.exit(2)
    print("closed" if done.stdout_closed else "open", file=sys.stderr)
""")


def run_stdout(tmp_path, stdout, size, with_file=False):
    script = STDOUT_SCRIPT.format(root=str(ROOT), size=size, with_file=with_file,
                                  file=str(tmp_path / "p.txt"))
    return subprocess.run([sys.executable, "-c", script], stdout=stdout, stderr=subprocess.PIPE,
                          text=True, timeout=60)


def test_stdout_on_a_full_device_is_an_error_and_no_file_is_written(tmp_path):
    # issue 15: a redirected stdout on a full file system was truncated silently, exit 0
    (tmp_path / "p.txt").write_text("old\n")
    with open("/dev/full", "w") as full:
        r = run_stdout(tmp_path, full, 100, with_file=True)
    assert r.returncode == 2
    assert r.stderr == "<stdout>: cannot write: No space left on device\n"
    assert (tmp_path / "p.txt").read_text() == "old\n" and temps(tmp_path) == []


def test_stdout_to_a_file_is_complete(tmp_path):
    with open(tmp_path / "captured", "w") as fh:
        r = run_stdout(tmp_path, fh, 3_000_000)
    assert r.returncode == 0 and r.stderr == "open\n"
    assert (tmp_path / "captured").read_text() == "x" * 3_000_000


def test_a_closed_pipe_is_a_quiet_end_and_files_are_still_written(tmp_path):
    # `analyzer sweep deck.cir --plot p.png | head -c 10`: the reader goes away
    script = STDOUT_SCRIPT.format(root=str(ROOT), size=5_000_000, with_file=True,
                                  file=str(tmp_path / "p.txt"))
    writer = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    writer.stdout.read(10)
    writer.stdout.close()  # EPIPE for the writer from here on
    err = writer.stderr.read()
    assert writer.wait(timeout=60) == 0
    assert err == "closed\n"  # no traceback, no "Exception ignored" at exit
    assert (tmp_path / "p.txt").read_text() == "file content\n"


# ---- killed mid-commit ---------------------------------------------------------------------------

KILL_SCRIPT = textwrap.dedent("""
    import os, signal, sys, time
    sys.path.insert(0, {root!r})
    from analyzer.output import atomic, files as outputs
    def stall(fd):  # the first fsync: the temporary file is written, nothing renamed
        print("ready", flush=True)
        time.sleep(120)
    atomic._fsync = stall
    {handler}
    out = outputs.Outputs()
    out.file({a!r}, "new a\\n")
    out.file({b!r}, "new b\\n", option="--plot")
    try:
        out.commit()
    except KeyboardInterrupt:
        print("KeyboardInterrupt", file=sys.stderr)
        sys.exit(130)
""")


def start_stalled(tmp_path, handler=""):
    (tmp_path / "a.csv").write_text("old a\n")
    script = KILL_SCRIPT.format(root=str(ROOT), a=str(tmp_path / "a.csv"), b=str(tmp_path / "b.png"),
                                handler=handler)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "ready\n"
    assert len(temps(tmp_path)) == 1  # the stall is mid-commit indeed
    return proc


def test_sigterm_mid_commit_removes_the_temporary_file(tmp_path):
    proc = start_stalled(tmp_path)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == -signal.SIGTERM  # still ends by the signal
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]
    assert (tmp_path / "a.csv").read_text() == "old a\n"


def test_sigint_mid_commit_removes_the_temporary_file_and_raises_keyboardinterrupt(tmp_path):
    proc = start_stalled(tmp_path)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=30) == 130
    assert proc.stderr.read() == "KeyboardInterrupt\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]
    assert (tmp_path / "a.csv").read_text() == "old a\n"


def test_a_previous_sigterm_handler_is_restored_and_called(tmp_path):
    handler = ("signal.signal(signal.SIGTERM, lambda s, f: "
               "(print('own handler', file=sys.stderr, flush=True), sys.exit(7)))")
    proc = start_stalled(tmp_path, handler)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 7
    assert proc.stderr.read() == "own handler\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]


def test_sigkill_leftover_is_recognisable_and_cleaned_by_the_next_commit(tmp_path):
    proc = start_stalled(tmp_path)
    proc.kill()
    assert proc.wait(timeout=30) == -signal.SIGKILL
    left = temps(tmp_path)
    assert len(left) == 1 and files.is_leftover(left[0]) == proc.pid
    assert left[0].endswith("-a.csv")
    assert (tmp_path / "a.csv").read_text() == "old a\n"
    out = Outputs()  # the next run in that folder
    out.file(tmp_path / "c.csv", "c\n")
    out.commit()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "c.csv"]


def test_a_live_processs_temporary_file_is_left_alone(tmp_path):
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        name = f"{files.TEMP_PREFIX}{live.pid}-0123abcd-o.csv"
        (tmp_path / name).write_text("being written")
        assert files.clean_leftovers(str(tmp_path)) == []
        assert (tmp_path / name).exists()
    finally:
        live.kill()
        live.wait()
    assert files.clean_leftovers(str(tmp_path)) == [name]


def test_temporary_names_fit_a_long_file_name(tmp_path):
    name = "n" * 250 + ".csv"  # 254 bytes: the longest a file name may be, nearly
    out = Outputs()
    out.file(tmp_path / name, "x")
    out.commit()
    assert (tmp_path / name).read_text() == "x"


# ---- folders own only what they wrote ---------------------------------------------------------------

def report(tmp_path, names, option="-o"):
    out = Outputs()
    out.folder(tmp_path / "rep", {n: f"content of {n}\n" for n in names}, option=option)
    return out.commit()


def test_a_folder_gets_a_manifest_of_its_files(tmp_path):
    report(tmp_path, ["index.html", "a.png"])
    rep = tmp_path / "rep"
    assert sorted(p.name for p in rep.iterdir()) == [MANIFEST, "a.png", "index.html"]
    import json

    assert json.loads((rep / MANIFEST).read_text())["analyzer-manifest"]["files"] == ["a.png", "index.html"]


def test_a_rerun_replaces_exactly_the_files_it_wrote(tmp_path):
    report(tmp_path, ["index.html", "a.png", "b.png"])
    os.chmod(tmp_path / "rep" / "a.png", 0o600)
    report(tmp_path, ["index.html", "a.png", "c.png"])
    rep = tmp_path / "rep"
    assert sorted(p.name for p in rep.iterdir()) == [MANIFEST, "a.png", "c.png", "index.html"]
    assert (rep / "c.png").read_text() == "content of c.png\n"
    assert stat.S_IMODE(os.stat(rep / "a.png").st_mode) == 0o600  # kept


def test_a_folder_holding_a_users_file_is_refused_naming_it(tmp_path):
    # issue 15: `report M.toml -o rep` deleted every other file in rep, the model too
    report(tmp_path, ["index.html"])
    rep = tmp_path / "rep"
    (rep / "mine.toml").write_text("[beam]\n")
    before = snapshot(rep)
    with pytest.raises(OutputError) as err:
        report(tmp_path, ["index.html"])
    assert str(err.value) == (f"{rep}: holds 'mine.toml', which analyzer did not write there "
                              f"({MANIFEST} does not list it); refusing to replace the folder: "
                              "choose another folder or remove that file")
    assert snapshot(rep) == before


def test_a_folder_without_a_manifest_is_refused(tmp_path):
    rep = tmp_path / "rep"
    rep.mkdir()
    (rep / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match="holds 'notes.txt'.*holds no analyzer manifest"):
        report(tmp_path, ["index.html"])
    assert snapshot(rep) == {"notes.txt": (b"mine", snapshot(rep)["notes.txt"][1])}


def test_an_empty_existing_folder_is_used(tmp_path):
    (tmp_path / "rep").mkdir()
    report(tmp_path, ["index.html"])
    assert (tmp_path / "rep" / "index.html").exists()


def test_a_model_inside_the_folder_is_protected(tmp_path):
    report(tmp_path, ["index.html"])
    model = tmp_path / "rep" / "index.html"  # the user saved a model over a report file
    out = Outputs([model])
    with pytest.raises(OutputError, match="holds the input file"):
        out.folder(tmp_path / "rep", {"index.html": "x"})


def test_a_failing_render_leaves_the_old_report(tmp_path):
    report(tmp_path, ["index.html", "a.png"])
    before = snapshot(tmp_path / "rep")
    out = Outputs()
    out.folder(tmp_path / "rep", {"index.html": "new", "a.png": fail})
    with pytest.raises(RuntimeError):
        out.commit()
    assert snapshot(tmp_path / "rep") == before


def test_a_failing_write_into_a_new_folder_removes_the_folder(tmp_path, monkeypatch):
    def no_space(fd, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(files.os, "write", no_space)
    out = Outputs()
    out.folder(tmp_path / "rep", {"index.html": "x"})
    with pytest.raises(OutputError, match=r"rep/index.html: cannot write: No space left on device"):
        out.commit()
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []


def test_a_folder_target_that_is_a_file_is_refused(tmp_path):
    (tmp_path / "rep").write_text("x")
    with pytest.raises(OutputError, match="exists and is a file, not a folder"):
        Outputs().folder(tmp_path / "rep", {"index.html": "x"})


def test_a_manifest_naming_paths_outside_the_folder_is_refused(tmp_path):
    rep = tmp_path / "rep"
    rep.mkdir()
    (rep / MANIFEST).write_text('{"analyzer-manifest": {"files": ["../deck.cir"]}}')
    (tmp_path / "deck.cir").write_text("keep")
    with pytest.raises(OutputError, match="lists '../deck.cir', which analyzer never writes"):
        report(tmp_path, ["index.html"])
    assert (tmp_path / "deck.cir").read_text() == "keep"


def test_a_member_replaced_by_a_directory_is_refused(tmp_path):
    report(tmp_path, ["index.html", "a.png"])
    rep = tmp_path / "rep"
    (rep / "a.png").unlink()
    (rep / "a.png").mkdir()
    (rep / "a.png" / "precious").write_text("x")
    with pytest.raises(OutputError, match="'a.png' is a directory now"):
        report(tmp_path, ["index.html"])
    assert (rep / "a.png" / "precious").read_text() == "x"


# ---- streamed content ---------------------------------------------------------------------------

def test_a_streamed_output_is_written_chunk_by_chunk(tmp_path):
    seen = []

    def chunks():
        for k in range(1000):
            seen.append(k)
            yield f"{k}\n"

    out = Outputs()
    out.file(tmp_path / "o.txt", chunks)
    assert seen == []  # nothing rendered before commit
    out.commit()
    assert (tmp_path / "o.txt").read_text() == "".join(f"{k}\n" for k in range(1000))


def test_a_stream_that_fails_half_way_leaves_every_target_untouched(tmp_path):
    (tmp_path / "a.json").write_text("old a\n")
    (tmp_path / "b.png").write_bytes(b"old b")
    before = snapshot(tmp_path)

    def chunks():
        yield "[1, 2, "
        raise RuntimeError("render failed")

    out = Outputs()
    out.file(tmp_path / "b.png", b"new b", option="--plot")
    out.file(tmp_path / "a.json", chunks)
    with pytest.raises(RuntimeError, match="render failed"):
        out.commit()
    assert snapshot(tmp_path) == before


def test_a_streamed_stdout_is_spooled_and_complete(tmp_path):
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT)!r})
        from analyzer.output.files import Outputs
        out = Outputs()
        out.file("-", (f"line {{k}} é\\n" for k in range(200_000)))
        out.commit()
    """)
    with open(tmp_path / "captured", "wb") as fh:
        r = subprocess.run([sys.executable, "-c", script], stdout=fh, stderr=subprocess.PIPE, timeout=60)
    assert r.returncode == 0 and r.stderr == b""
    assert (tmp_path / "captured").read_text() == "".join(f"line {k} é\n" for k in range(200_000))


def test_a_failing_streamed_stdout_writes_nothing(tmp_path):
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT)!r})
        from analyzer.output.files import Outputs
        def chunks():
            yield "partial"
            raise RuntimeError("render failed")
        out = Outputs()
        out.file("-", chunks)
        try:
            out.commit()
        except RuntimeError:
            sys.exit(3)
    """)
    with open(tmp_path / "captured", "wb") as fh:
        r = subprocess.run([sys.executable, "-c", script], stdout=fh, timeout=60)
    assert r.returncode == 3 and (tmp_path / "captured").read_bytes() == b""


def test_a_link_into_a_missing_folder_names_that_folder(tmp_path):
    (tmp_path / "o.csv").symlink_to(tmp_path / "gone" / "o.csv")
    with pytest.raises(OutputError) as err:
        Outputs().file(tmp_path / "o.csv", "x")
    assert str(err.value) == f"{tmp_path / 'o.csv'}: -o: folder {str(tmp_path / 'gone')!r} does not exist"
