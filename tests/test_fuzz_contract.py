"""The command-line contract under fuzzing (issue 15): hostile netlists, model files and
output paths, and every run ends in one of two ways only:

* exit 0 with complete outputs (each named output a regular file of the expected form,
  symbolic links still links), or
* exit 2 with exactly one ``FILE[:LINE]: message`` line on stderr naming one of the
  user's files (or ``<stdout>``), at most ~2,000 characters, no traceback;

and either way every pre-existing file is byte-identical (but the outputs of a
successful run), no temporary file is left, and the run stays within a time and memory
budget. Hypothesis draws the inputs from grammars of valid and broken pieces;
``derandomize=True`` makes the examples the same on every run, so CI is deterministic
(about 30 s in all on a loaded machine).
"""
from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shutil
import tempfile
import time
import tracemalloc
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from analyzer.cli import main
from analyzer.output.files import TEMP_PREFIX

TABLE = (Path(__file__).resolve().parent.parent / "analyzer" / "data" / "gopher_mariner_nonuniform.csv"
         ).read_text()
#: per run: seconds (a loaded CI machine) and bytes of Python/numpy allocations (tracemalloc)
TIME_BUDGET = 30.0
MEMORY_BUDGET = 300 * 2**20

#: ANALYZER_FUZZ_EXAMPLES=N: N random (not derandomized) examples per test, to hunt locally
_HUNT = int(os.environ.get("ANALYZER_FUZZ_EXAMPLES", "0"))
SETTINGS = settings(max_examples=_HUNT or 60, deadline=None, derandomize=not _HUNT, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

# ---- the inputs ------------------------------------------------------------------------------

NODES = st.sampled_from(["0", "gnd", "a", "b", "c", "n1", "a", "b", "x.y", "A", "a(", "{b}", "é",
                         "\x01", "z" * 120])
VALUES = st.one_of(
    st.sampled_from(["1", "1k", "1u", "1m", "10meg", "2.5", "-1", "0", "1e308", "1e-308", "1e999",
                     "{p*2}", "{1/0}", "'2*p'", "{", "abc", "1uF", "nan", "inf", "{p}", "{q}",
                     "1" * 400, "{" + "(" * 60 + "1" + ")" * 60 + "}"]),
    st.floats(min_value=1e-12, max_value=1e12).map(repr))
NAME = st.sampled_from(["1", "2", "x", "1", "_long" * 40, "\x1b", ""])


@st.composite
def element_line(draw) -> str:
    letter = draw(st.sampled_from("RCLRCLIVKEGFHNXQTZ*+"))
    if letter in "*+":
        return letter + " " + " ".join(draw(st.lists(NODES, max_size=3)))
    name = letter + draw(NAME)
    arity = {"R": 2, "C": 2, "L": 2, "I": 2, "V": 2, "E": 4, "G": 4, "N": 4, "F": 2, "H": 2, "K": 0,
             "X": 2, "Q": 3, "T": 4, "Z": 3}[letter]
    nodes = draw(st.lists(NODES, min_size=max(0, arity - 1), max_size=arity + 1))
    words = [name, *nodes]
    if letter in "IV":
        words += draw(st.sampled_from([["AC", "1"], ["DC", "1", "AC", "1", "30"], ["AC"], ["5"],
                                       ["SIN(0", "1", "1k)"], ["AC", "x"], []]))
    elif letter in "FH":
        words += [draw(st.sampled_from(["V1", "I1", "nope"]))]
    elif letter == "K":
        words += draw(st.sampled_from([["L1", "L2"], ["L1", "L1"], ["L1", "R1"], ["L2", "L1"]]))
    elif letter == "X":
        words += [draw(st.sampled_from(["cell", "nope", "rec"]))]
        words += draw(st.sampled_from([[], ["k=2"], ["params:", "k=3"], ["j=1"]]))
    if letter not in "X":
        words.append(draw(VALUES))
    return " ".join(words)


DOT_LINES = st.sampled_from([
    ".ac lin 5 1 1e4", ".ac dec 10 1 1e5", ".ac lin 0 1 2", ".ac oct 3 0 10", ".ac lin 5 10 1",
    ".param p=2", ".param q={p*p}", ".param p=", ".param 1x=2", ".end", ".control", ".endc",
    ".subckt cell a b params: k=1", ".ends", ".ends cell", ".subckt rec a b", "Xr a b rec",
    ".include inc.cir", ".include missing.inc", ".include fifo", ".include bin.inc", ".include u16.inc",
    ".include deck.cir", ".include sub", ".include ../outside.inc", ".inc 'inc.cir'", ".lib x y",
    ".title renamed", ".options reltol=1e-3", ".tran 1 2", ".foo", ".include " + "q" * 300,
])


GOOD_LINES = st.sampled_from([
    "R2 a c 10", "C2 c 0 2u", "L3 c 0 5m", "R3 b 0 100", "V1 d 0 AC 1", "R4 d a 50", "E1 e 0 a 0 2",
    "R5 e 0 1k", "G1 0 f a 0 1m", "R6 f 0 1k", "K1 L1 L2 0.5", "N1 a 0 g 0 2", "C3 g 0 1u",
    "F1 0 h V1 2", "R7 h 0 1", ".param p=3", "R8 a 0 {p*1k}", "Xc a 0 cell", "Xd b 0 cell k=2",
    ".subckt cell x y params: k=1", "R1 x y {k*100}", "C1 x 0 1n", ".ends", ".ac lin 5 1 1e4",
    ".include inc.cir", "* a comment", "+ 1", "R9 a 0 1k ; a comment"])


@st.composite
def netlist(draw) -> bytes:
    lines = ["fuzzed deck"]
    if draw(st.sampled_from([True, True, True, True, False])):  # most decks have a driven core
        lines += ["I1 0 a AC 1", "R1 a 0 1k", "L1 a b 1m", "C1 b 0 1u", "L2 b 0 2m"]
    lines += draw(st.lists(GOOD_LINES, max_size=6))
    for _ in range(draw(st.sampled_from([0, 0, 0, 1, 1, 2]))):  # hostile lines, anywhere
        bad = draw(st.one_of(element_line(), DOT_LINES))
        lines.insert(draw(st.integers(1, len(lines))), bad)
    text = "\n".join(lines) + draw(st.sampled_from(["\n", "", "\r\n"]))
    data = text.encode("utf-8")
    mangle = draw(st.sampled_from(["none"] * 12 + ["utf16", "bom", "nul", "latin1", "cut"]))
    if mangle == "utf16":
        data = text.encode("utf-16")
    elif mangle == "bom":
        data = b"\xef\xbb\xbf" + data
    elif mangle == "nul":
        data = data[: len(data) // 2] + b"\0" + data[len(data) // 2:]
    elif mangle == "latin1":
        data = data + "caf\xe9\n".encode("latin-1")
    elif mangle == "cut":
        data = data[: draw(st.integers(0, len(data)))]
    return data


NUMBERS = st.one_of(st.sampled_from([1, 0, -1, 3.49, 1.5e10, 525.0, 1e300, 1e-300, float("inf"),
                                     float("nan"), "3", True, [1, 2], 2001, 4, 6]),
                    st.floats(min_value=1e-3, max_value=1e6))


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return {"inf": "inf", "nan": "nan", "-inf": "-inf"}.get(repr(v), repr(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return str(v)


HOSTILE_MODEL_EDITS = [
    ("sections = 4", "sections = 2001"), ("sections = 4", "sections = 0"), ("EI = 1.5e10", "EI = -1"),
    ("EI = 1.5e10", "EI = 1e300"), ("mu = 3.49", "mu = inf"), ("mu = 3.49", 'mu = "3.49"'),
    ("mass = 10.0", "mass = 1e-300"), ("f0_cpm = 3000", "f0_cpm = nan"), ("station = 2", "station = 99"),
    ("[beam]", "[beam]\njunk = 1"), ("[beam]", '[beam]\n"x\\ny" = 2'), ("[beam]", "[beam"),
    ("[beam]", '[beam]\ntable = "t.csv"'), ("length = 100.0", "dx = 5.0"),
]
TABLES = ["t.csv", "t.csv", "bad.csv", "missing.csv", "fifo", "u16.csv", "../outside.csv", "/dev/zero", "sub"]


@st.composite
def model_file(draw) -> bytes:
    kind = draw(st.sampled_from(["uniform"] * 4 + ["table", "csv", "random"]))
    if kind == "uniform":
        lines = ['title = "fuzzed"', "[beam]", f"sections = {draw(st.integers(2, 8))}",
                 f"length = {draw(st.floats(50, 600))!r}", f"EI = {draw(st.floats(1e9, 1e11))!r}",
                 f"mu = {draw(st.floats(0.5, 5))!r}"]
    elif kind == "table":
        n = draw(st.integers(2, 5))
        lines = ["[beam]", f"masses = {toml_value([draw(st.floats(1, 100)) for _ in range(n + 1)])}",
                 f"bending_flexibility = {toml_value([1e-9] * (n - 1 + draw(st.sampled_from([0, 0, 0, 1, -1]))))}",
                 f"length = {draw(st.floats(50, 600))!r}"]
    elif kind == "csv":
        lines = ["[beam]", f"table = {json.dumps(draw(st.sampled_from(TABLES)))}"]
        if draw(st.booleans()):
            lines.append(f"shear = {toml_value(draw(st.sampled_from([True, False, 1])))}")
    else:
        lines = ["[beam]", f"sections = {toml_value(draw(NUMBERS))}", f"length = {toml_value(draw(NUMBERS))}",
                 f"EI = {toml_value(draw(NUMBERS))}", f"mu = {toml_value(draw(NUMBERS))}"]
    for _ in range(draw(st.sampled_from([0, 1, 1, 2]))):
        lines += ["[[sprung_mass]]", f"station = {draw(st.sampled_from([1, 2, 2, 0]))}",
                  f"mass = {draw(st.floats(0.1, 50))!r}",
                  f"{draw(st.sampled_from(['f0_cpm', 'f0_cpm', 'K', 'fraction']))} = {draw(st.floats(0.2, 3000))!r}"]
        if draw(st.integers(0, 3)) == 0:
            lines.append(f"damping = {draw(st.sampled_from(['0.5', '20.0', '1e-300', '1e30']))}")
    if draw(st.booleans()):
        lines += ["[scaling]", "lambda = 2e-9", f"nu = {draw(st.sampled_from(['100', '1', '1e6']))}"]
    text = "\n".join(lines) + "\n"
    for _ in range(draw(st.sampled_from([0, 0, 1]))):
        a, b = draw(st.sampled_from(HOSTILE_MODEL_EDITS))
        text = text.replace(a, b, 1)
    data = text.encode()
    mangle = draw(st.sampled_from(["none"] * 14 + ["utf16", "nul", "cut"]))
    if mangle == "utf16":
        data = text.encode("utf-16")
    elif mangle == "nul":
        data = data.replace(b"\n", b"\n\0", 1)
    elif mangle == "cut":
        data = data[: draw(st.integers(0, len(data)))]
    return data


#: output names: the pool every output path is drawn from (see make_tree)
OUT_FILES = ["new.csv", "new.json", "existing.csv", "link.csv", "-", "-", "new.csv", "existing.csv",
             "-", "dangling.csv", "sub", "fifo", "nodir/x.csv", "deck.cir", "inc.cir", "model.toml",
             "t.csv", "proc"]
OUT_PNGS = [None] * 14 + ["new.png", "existing.png", "nodir/p.png", "new.csv"]


def make_tree(root: Path) -> None:
    """The folder every run starts in: files to protect, links, a FIFO, a folder."""
    (root / "inc.cir").write_text("R9 a 0 2k\n")
    (root / "bin.inc").write_bytes(b"\x00\x01\x02binary")
    (root / "u16.inc").write_bytes("R8 a 0 1\n".encode("utf-16"))
    (root / "existing.csv").write_text("keep me\n")
    (root / "existing.png").write_bytes(b"not a png, keep")
    (root / "t.csv").write_text(TABLE)
    (root / "bad.csv").write_text("station,mass\n0,abc\n")
    (root / "u16.csv").write_bytes(TABLE.encode("utf-16"))
    (root / "link.csv").symlink_to("existing.csv")
    (root / "dangling.csv").symlink_to("gone/x.csv")
    (root / "proc").symlink_to("/proc/self/fd/1")
    (root / "sub").mkdir()
    os.mkfifo(root / "fifo")
    (root.parent / "outside.inc").write_text("R7 a 0 1\n")
    (root.parent / "outside.csv").write_text(TABLE)


def snapshot(root: Path) -> dict[str, object]:
    out: dict[str, object] = {}
    for p in sorted(root.parent.rglob("*")):
        key = str(p.relative_to(root.parent))
        if p.is_symlink():
            out[key] = ("link", os.readlink(p))
        elif p.is_fifo():
            out[key] = "fifo"
        elif p.is_dir():
            out[key] = "dir"
        else:
            out[key] = p.read_bytes()
    return out


#: names a message may start with besides the user's files (argparse's usage errors)
KNOWN = {"<stdout>", "analyzer sweep", "analyzer resonances", "analyzer export-spice", "analyzer build",
         "analyzer modes", "analyzer response", "analyzer report"}
LINE_RE = re.compile(r"(?P<file>.+?)(?::(?P<line>\d+))?: (?P<message>\S.*)")


def run(argv: list[str], cwd: Path) -> tuple[int, str, str, float, int]:
    """``main(argv)`` in ``cwd``: (exit code, stdout, stderr, seconds, peak bytes)."""
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    tracemalloc.start()
    t = time.perf_counter()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = main(argv)
            except SystemExit as exc:  # argparse (a usage error): the contract's exit 2 too
                rc = exc.code
    finally:
        seconds = time.perf_counter() - t
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        os.chdir(old)
    return rc, out.getvalue(), err.getvalue(), seconds, peak


def check_contract(root: Path, argv: list[str], outputs: list[tuple[str, str]]) -> None:
    """Run ``argv`` in ``root``; ``outputs``: (path as given, kind) of each output named."""
    before = snapshot(root)
    rc, out, err, seconds, peak = run(argv, root)
    assert seconds < TIME_BUDGET, (argv, seconds)
    assert peak < MEMORY_BUDGET, (argv, peak)
    assert "Traceback" not in err
    after = snapshot(root)
    temps = [k for k in after if Path(k).name.startswith(TEMP_PREFIX)]
    assert temps == [], (argv, temps)
    assert rc in (0, 2), (argv, rc, err)
    if rc == 2:
        lines = err.splitlines()
        assert len(lines) == 1 and err.endswith("\n"), (argv, err)
        m = LINE_RE.fullmatch(lines[0])
        assert m is not None, (argv, err)
        named = m.group("file")
        inside = Path(os.path.abspath(root / named)).is_relative_to(root.parent)  # (links not followed)
        assert named in KNOWN or named in argv or inside, (argv, err)
        assert len(lines[0]) <= 2200, (argv, len(lines[0]))
        assert out == "", (argv, out[:200])
        assert after == before, (argv, err)
        return
    changed = {k for k in set(before) | set(after) if before.get(k) != after.get(k)}
    allowed = set()
    for given_path, kind in outputs:
        if given_path == "-":
            assert out, argv
            continue
        target = (root / given_path).resolve()
        allowed.add(str(target.relative_to(root.parent)))
        assert target.is_file(), (argv, given_path)
        if (root / given_path).is_symlink():
            assert before[str((root / given_path).relative_to(root.parent))] == \
                after[str((root / given_path).relative_to(root.parent))]  # still the same link
        data = target.read_bytes()
        if kind == "png":
            assert data[:8] == b"\x89PNG\r\n\x1a\n", argv
        elif kind == "csv":
            rows = data.decode().splitlines()
            assert rows[0].startswith("frequency_hz") and len(rows) == 6, (argv, rows[:3])
        elif kind == "json":
            doc = json.loads(data)
            assert len(doc["frequency_hz"]) == 5, argv
        elif kind == "text":
            assert data.endswith(b"\n") and len(data) > 10, argv
        elif kind == "deck":
            assert data.rstrip().endswith(b".end"), argv
    assert changed <= allowed, (argv, changed - allowed)


@pytest.fixture(scope="module")
def sandbox():
    base = Path(tempfile.mkdtemp(prefix="analyzer-fuzz-"))
    yield base
    shutil.rmtree(base, ignore_errors=True)


def fresh(sandbox: Path) -> Path:
    case = Path(tempfile.mkdtemp(dir=sandbox))
    root = case / "work"
    root.mkdir()
    make_tree(root)
    return root


# ---- the contract ---------------------------------------------------------------------------

#: band edges: mostly ordinary, some that no search resolves or argparse refuses
EDGES = st.sampled_from([("1", "1e4")] * 8 + [("0", "1e4"), ("1", "1e10"), ("1e-30", "1e5"), ("1e-300", "1"),
                                              ("5", "1"), ("1k", "1meg"), ("-1", "5"), ("nan", "1"),
                                              ("1", "inf"), ("1", "1e400"), ("1e90", "1e101")])


@SETTINGS
@given(deck=netlist(), command=st.sampled_from(["sweep", "sweep", "resonances", "export-spice"]),
       output=st.sampled_from(OUT_FILES), plot=st.sampled_from(OUT_PNGS), restrict=st.booleans(),
       as_json=st.booleans(), edges=EDGES)
def test_netlist_commands_keep_the_contract(sandbox, deck, command, output, plot, restrict, as_json, edges):
    root = fresh(sandbox)
    (root / "deck.cir").write_bytes(deck)
    argv = [command, "deck.cir"]
    outputs: list[tuple[str, str]] = []
    start, stop = edges
    if command == "sweep":
        argv += [f"--start={start}", f"--stop={stop}", "--points", "5", "--spacing", "lin", "--probe", "a"]
        if output != "-":
            argv += ["-o", output]
        kind = "json" if output.endswith(".json") else "csv"
        outputs.append((output, kind if output != "-" else "text"))
        if plot is not None:
            argv += ["--plot", plot]
            outputs.append((plot, "png"))
    elif command == "resonances":
        argv += [f"--start={start}", f"--stop={stop}"] + (["--json"] if as_json else [])
        if output != "-":
            argv += ["-o", output]
        outputs.append((output, "text"))
    else:
        if output == "-":
            output = "new.cir"
        argv += ["-o", output]
        outputs.append((output, "deck"))
    if restrict:
        argv.append("--restrict-includes")
    check_contract(root, argv, outputs)


@SETTINGS
@given(model=model_file(), command=st.sampled_from(["modes", "modes", "build", "response"]),
       output=st.sampled_from(OUT_FILES), plot=st.sampled_from(OUT_PNGS), restrict=st.booleans(),
       method=st.sampled_from(["lumped", "analog", "exact"]),
       max_cpm=st.sampled_from(["3000"] * 6 + ["1e10", "1e300", "inf", "0", "1e-3", "x"]))
def test_model_commands_keep_the_contract(sandbox, model, command, output, plot, restrict, method, max_cpm):
    root = fresh(sandbox)
    (root / "model.toml").write_bytes(model)
    argv = [command, "model.toml"]
    outputs: list[tuple[str, str]] = []
    if command == "modes":
        argv += ["--method", method, f"--max-cpm={max_cpm}"]
    elif command == "response":
        argv += ["--station", "2", "--points", "40"]
    else:
        argv += ["--points", "20"]
    if output != "-":
        argv += ["-o", output]
    outputs.append((output, "text"))
    if plot is not None and command != "build":
        argv += ["--plot", plot]
        outputs.append((plot, "png"))
    if restrict:
        argv.append("--restrict-includes")
    check_contract(root, argv, outputs)


@pytest.mark.parametrize("state", ["report", "report+user", "file", "nodir", "manifest-junk",
                                   "user-only", "empty-parent-link"])
def test_report_folders_keep_the_contract(sandbox, state):
    """The report folder's states (one each, not drawn: a report takes seconds)."""
    root = fresh(sandbox)
    (root / "model.toml").write_text('[beam]\nsections = 4\nlength = 100.0\nEI = 1.5e10\nmu = 3.49\n')
    target = {"nodir": "nodir/rep", "file": "existing.csv", "empty-parent-link": "dangling.csv"}.get(state, "rep")
    rep = root / "rep"
    if state not in ("file", "nodir", "empty-parent-link"):
        rep.mkdir()
    if state in ("report", "report+user"):  # what a previous run left: its files and manifest
        (rep / "index.html").write_text("old report")
        (rep / "1-old-modes.png").write_bytes(b"old figure")
        (rep / ".analyzer-manifest.json").write_text(json.dumps(
            {"analyzer-manifest": {"version": 1, "files": ["1-old-modes.png", "index.html"]}}))
    if state in ("report+user", "user-only"):
        (rep / "mine.toml").write_text("keep")
    if state == "manifest-junk":
        (rep / ".analyzer-manifest.json").write_text('{"analyzer-manifest": {"files": ["../x"]}}')
    before = snapshot(root)
    rc, out, err, seconds, peak = run(["report", "model.toml", "-o", target, "--modes", "2"], root)
    assert seconds < TIME_BUDGET and peak < MEMORY_BUDGET and "Traceback" not in err
    after = snapshot(root)
    assert not [k for k in after if Path(k).name.startswith(TEMP_PREFIX)]
    if state == "report":  # (a new or empty folder: tests/test_cli_files.py and test_report.py)
        assert rc == 0, err
        listed = json.loads((rep / ".analyzer-manifest.json").read_text())["analyzer-manifest"]["files"]
        assert sorted(p.name for p in rep.iterdir()) == sorted(listed + [".analyzer-manifest.json"])
        assert "1-old-modes.png" not in listed and (rep / "index.html").read_text() != "old report"
        changed = {k for k in set(before) | set(after) if before.get(k) != after.get(k)}
        assert all(k.startswith("work/rep") for k in changed), changed
    else:
        assert rc == 2 and len(err.splitlines()) == 1, err
        assert err.startswith(f"{target}: "), err
        assert after == before
