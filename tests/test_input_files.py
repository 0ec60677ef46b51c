"""Input guards (analyzer/inputs.py): regular files only, without blocking; size caps;
each real path read once; UTF-16/32 and binary files named as such; the
``--restrict-includes`` path policy; messages that quote little, escaped."""
from __future__ import annotations

import codecs
import os
import socket
import sys
import threading
from pathlib import Path

import pytest

from analyzer.errors import Location  # noqa: E402
from analyzer import inputs  # noqa: E402
from analyzer.inputs import InputError, InputReader, PathPolicy, decode_text, quote  # noqa: E402


def read_in_thread(reader, path, **kw):
    """Read in a thread: a read that blocks (a FIFO without a writer) fails the test
    after 10 s instead of hanging it."""
    box = {}

    def target():
        try:
            box["value"] = reader.read(path, **kw)
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            box["error"] = exc

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(10)
    assert not t.is_alive(), f"reading {path} blocked"
    if "error" in box:
        raise box["error"]
    return box["value"]


# ---- what is not a regular file -----------------------------------------------------------

def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "in.cir"
    os.mkfifo(fifo)
    with pytest.raises(InputError) as err:
        read_in_thread(InputReader(), str(fifo), what="netlist")
    assert str(err.value) == (f"{fifo}: netlist is a FIFO (named pipe), not a regular file; "
                              "analyzer reads only regular files")


def test_an_included_fifo_is_refused_at_the_include_line(tmp_path):
    fifo = tmp_path / "sub.inc"
    os.mkfifo(fifo)
    where = Location(str(tmp_path / "deck.cir"), 3)
    with pytest.raises(InputError) as err:
        read_in_thread(InputReader(), str(fifo), what=".include 'sub.inc'", location=where)
    assert str(err.value) == (f"{tmp_path / 'deck.cir'}:3: .include 'sub.inc': is a FIFO (named pipe), "
                              "not a regular file; analyzer reads only regular files")


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/null", "/dev/urandom"])
def test_a_device_is_refused(device):
    # issue 15: `.include /dev/zero` read forever
    with pytest.raises(InputError, match="is a character device, not a regular file"):
        read_in_thread(InputReader(), device, what=".include '/dev/zero'", location=Location("d.cir", 2))


def test_a_directory_and_a_socket_are_refused(tmp_path):
    with pytest.raises(InputError, match="is a directory, not a regular file"):
        InputReader().read(str(tmp_path))
    path = tmp_path / "s"
    with socket.socket(socket.AF_UNIX) as s:
        s.bind(str(path))
        with pytest.raises(InputError, match="is a socket, not a regular file"):
            InputReader().read(str(path))


def test_a_missing_file(tmp_path):
    with pytest.raises(InputError) as err:
        InputReader().read(str(tmp_path / "nope.cir"), what="netlist")
    assert str(err.value) == f"{tmp_path / 'nope.cir'}: cannot read netlist: No such file or directory"


# ---- size caps -------------------------------------------------------------------------------

def test_the_size_cap(tmp_path):
    p = tmp_path / "big.cir"
    p.write_bytes(b"x" * 1000)
    assert InputReader(limit=1000).read(str(p)).size == 1000
    with pytest.raises(InputError) as err:
        InputReader(limit=999).read(str(p))
    assert str(err.value) == f"{p}: is 1,000 bytes, more than the 999 bytes limit for an input file"


def test_the_default_cap_is_256_mib():
    assert inputs.MAX_INPUT_BYTES == 256 * 2**20
    assert InputReader().limit == inputs.MAX_INPUT_BYTES


def test_the_cap_holds_for_a_file_whose_size_says_nothing():
    # /proc files are regular with st_size 0: the read itself stops at the cap
    path = "/proc/self/status"
    assert os.stat(path).st_size == 0
    assert len(Path(path).read_bytes()) > 100
    with pytest.raises(InputError, match="is more than the 100 bytes limit"):
        InputReader(limit=100).read(path)


def test_the_total_cap(tmp_path):
    for name in "abc":
        (tmp_path / name).write_bytes(b"x" * 400)
    reader = InputReader(total_limit=1000)
    reader.read(str(tmp_path / "a"))
    reader.read(str(tmp_path / "b"))
    with pytest.raises(InputError, match="add up to more than 1,000 bytes"):
        reader.read(str(tmp_path / "c"))


# ---- each real path read once --------------------------------------------------------------------

def test_a_file_is_read_once_by_real_path(tmp_path, monkeypatch):
    p = tmp_path / "sub.inc"
    p.write_text("R1 a b 1\n")
    (tmp_path / "alias.inc").symlink_to("sub.inc")
    opened = []
    real_open = os.open
    monkeypatch.setattr(inputs.os, "open", lambda path, *a: (opened.append(path), real_open(path, *a))[1])
    reader = InputReader()
    first = reader.read(str(p))
    assert reader.read(str(tmp_path / "alias.inc")) is first
    assert reader.read(str(tmp_path / "." / "sub.inc")) is first
    assert opened == [str(p)] and reader.reads == 3 and reader.total == 9
    assert [f.real for f in reader.files] == [os.path.realpath(p)]


def test_repeated_reads_are_bounded(tmp_path):
    # an include diamond: each file includes the next twice, 2**k reads of the last
    p = tmp_path / "leaf.inc"
    p.write_text("R1 a b 1\n")
    reader = InputReader(max_reads=50)
    for _ in range(50):
        reader.read(str(p))
    with pytest.raises(InputError, match="more than 50 reads of input files"):
        reader.read(str(p), location=Location("deck.cir", 7))


# ---- text ----------------------------------------------------------------------------------------

TEXT = "title\nR1 a b 1k\nC1 b 0 1u\n.end\n"


@pytest.mark.parametrize("codec, name", [
    ("utf-16-le", "UTF-16 (little-endian)"), ("utf-16-be", "UTF-16 (big-endian)"),
    ("utf-32-le", "UTF-32 (little-endian)"), ("utf-32-be", "UTF-32 (big-endian)"),
])
def test_wide_text_with_a_bom(codec, name):
    bom = {"utf-16-le": codecs.BOM_UTF16_LE, "utf-16-be": codecs.BOM_UTF16_BE,
           "utf-32-le": codecs.BOM_UTF32_LE, "utf-32-be": codecs.BOM_UTF32_BE}[codec]
    with pytest.raises(InputError) as err:
        decode_text(bom + TEXT.encode(codec), "deck.cir", "netlist")
    assert str(err.value) == (f"deck.cir: netlist is {name} text (it starts with a byte-order mark); "
                              "analyzer reads UTF-8: save it as UTF-8")


@pytest.mark.parametrize("codec, name", [
    ("utf-16-le", "UTF-16 (little-endian)"), ("utf-16-be", "UTF-16 (big-endian)"),
    ("utf-32-le", "UTF-32 (little-endian)"), ("utf-32-be", "UTF-32 (big-endian)"),
])
def test_wide_text_without_a_bom(codec, name):
    # issue 15: a UTF-16 file was reported as an unknown element '\x00I...'
    with pytest.raises(InputError) as err:
        decode_text(TEXT.encode(codec), "deck.cir")
    assert str(err.value) == (f"deck.cir: looks like {name} text (NUL bytes between its characters); "
                              "analyzer reads UTF-8: save it as UTF-8")


def test_utf8_with_and_without_a_bom():
    assert decode_text(codecs.BOM_UTF8 + TEXT.encode(), "d") == TEXT
    assert decode_text("µ ω\n".encode(), "d") == "µ ω\n"


def test_a_binary_file_names_the_line_not_the_content():
    data = b"secret-one\nsecret-two\nabcd\0efg\n"
    with pytest.raises(InputError) as err:
        decode_text(data, "x.bin")
    assert str(err.value) == "x.bin:3: holds a NUL byte (column 5): a binary file, not text"


def test_invalid_utf8_names_the_byte_and_place_not_the_content():
    data = "pass=hunter2\nR1 a b 1k\nC1 b 0 caf".encode() + b"\xe9\n"
    with pytest.raises(InputError) as err:
        decode_text(data, "deck.cir")
    assert str(err.value) == "deck.cir:3: is not UTF-8 text: byte 0xe9 at column 11 (save it as UTF-8)"
    assert "hunter2" not in str(err.value)


def test_an_included_file_that_is_not_text_is_located_in_it(tmp_path):
    p = tmp_path / "sub.inc"
    p.write_bytes(b"R1 a b 1\n\xff\n")
    with pytest.raises(InputError) as err:
        InputReader().read(str(p), what=".include 'sub.inc'", location=Location("deck.cir", 4))
    assert str(err.value) == (f"{p}:2: is not UTF-8 text: byte 0xff at column 1 (save it as UTF-8) "
                              "(included at deck.cir:4)")


# ---- the path policy (--restrict-includes) -------------------------------------------------------

@pytest.fixture
def tree(tmp_path):
    """deck/ with deck.cir, lib/part.inc and a link out; secret.txt beside deck/."""
    (tmp_path / "deck" / "lib").mkdir(parents=True)
    (tmp_path / "deck" / "deck.cir").write_text("t\n.include lib/part.inc\n")
    (tmp_path / "deck" / "lib" / "part.inc").write_text("R1 a 0 1\n")
    (tmp_path / "secret.txt").write_text("root:$6$hash:19000:0:99999:7:::\n")
    (tmp_path / "deck" / "lib" / "out.inc").symlink_to(tmp_path / "secret.txt")
    return tmp_path


def test_confined_reads_inside_the_tree(tree):
    reader = InputReader(PathPolicy.confined(tree / "deck" / "deck.cir"))
    assert reader.read(str(tree / "deck" / "deck.cir"), confine=False).text.startswith("t\n")
    assert reader.read(str(tree / "deck" / "lib" / "part.inc")).text == "R1 a 0 1\n"


@pytest.mark.parametrize("rel", ["../secret.txt", "lib/out.inc", "/etc/passwd", "lib/../../secret.txt"])
def test_confined_refuses_by_path_before_opening(tree, rel, monkeypatch):
    deck = tree / "deck" / "deck.cir"
    reader = InputReader(PathPolicy.confined(deck))
    opened = []
    real_open = os.open
    monkeypatch.setattr(inputs.os, "open", lambda path, *a: (opened.append(path), real_open(path, *a))[1])
    shown = rel if rel.startswith("/") else str(tree / "deck" / rel)
    with pytest.raises(InputError) as err:
        reader.read(shown, what=f".include {quote(rel)}", location=Location(str(deck), 2))
    msg = str(err.value)
    assert msg == (f"{deck}:2: .include {quote(rel)}: {quote(shown)} is outside the folder "
                   f"{os.path.realpath(tree / 'deck')} (--restrict-includes: only files in the "
                   "input's folder tree are read)")
    assert "root:" not in msg and "hash" not in msg
    assert opened == []


def test_confined_checks_the_file_actually_opened(tree):
    # a link swapped between the path check and the open: the open file is checked too
    reader = InputReader(PathPolicy.confined(tree / "deck" / "deck.cir"))
    with pytest.raises(InputError, match="is outside the folder"):
        reader._read_bytes(str(tree / "deck" / "lib" / "out.inc"), ".include 'lib/out.inc'",
                           Location("deck.cir", 2), confined_real=str(tree / "deck" / "lib" / "out.inc"))


def test_unrestricted_is_the_default(tree):
    assert InputReader().read(str(tree / "deck" / "lib" / "out.inc")).text.startswith("root:")


# ---- quoting -------------------------------------------------------------------------------------

def test_quote_short_text_is_its_repr():
    for text in ["R1", "a b", "x'y", 'x"y', "tab\there", "nul\0", "é ω", "back\\slash", ""]:
        assert eval(quote(text)) == text  # noqa: S307 - our own output, a string literal


def test_quote_long_text_is_cut_and_says_how_long():
    text = "A" * 100_000_000  # issue 15: a 100 MB bad token gave 200 MB on stderr
    q = quote(text)
    assert q == "'" + "A" * 80 + "…' (100,000,000 characters)"


def test_quote_escapes_count_against_the_limit():
    q = quote("\x01" * 1000)
    body = q[1:q.index("…")]
    assert body == "\\x01" * 20 and q.endswith("(1,000 characters)")


def test_quote_exactly_at_the_limit_is_not_cut():
    assert quote("b" * 80) == "'" + "b" * 80 + "'"
    assert quote("b" * 81).endswith("…' (81 characters)")
