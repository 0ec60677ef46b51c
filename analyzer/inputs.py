"""Input guards: every file a command reads (a netlist, each ``.include``, a model's TOML
and CSV table) goes through :class:`InputReader`.

* **Regular files only.** A FIFO, socket, device or directory is refused with a
  message; the path is ``stat``-ed before it is opened (opening a tape or a serial
  line can have effects) and opened with ``O_NONBLOCK`` (a FIFO swapped in between
  cannot block), then checked again on the open file.
* **A size cap** per file, :data:`MAX_INPUT_BYTES` (256 MiB), and a cap on the total
  read, :data:`MAX_TOTAL_BYTES` (1 GiB); the read itself stops at the cap, so a file
  that grows (or lies about its size, as ``/proc`` files do) cannot exceed it.
* **Each real path read once.** :meth:`InputReader.read` caches by real path, and
  counts every read (cached or not) against :data:`MAX_READS`, so an include
  "diamond" (each file including the next twice) ends with a message.
* **Text detection.** UTF-8 (with or without a BOM) is accepted; UTF-16 / UTF-32 (by
  BOM, or by their NUL pattern), other NUL bytes and invalid UTF-8 are refused naming
  the encoding or the line and column, never quoting the content.
* **A path policy** for untrusted decks (``--restrict-includes``):
  :meth:`PathPolicy.confined` allows only files inside the input's folder tree
  (after resolving links) and refuses anything else *by path*, before opening it.
* :func:`quote` is how a message shows a piece of input: at most :data:`QUOTE_LIMIT`
  characters, escaped, with the full length when cut.

Every error is an :class:`InputError` (an :class:`~analyzer.errors.AnalyzerError`)
located at the including line when there is one, else at the file itself.
"""
from __future__ import annotations

import os
import reprlib
import stat
from dataclasses import dataclass
from typing import Iterator

from .errors import AnalyzerError, Location

__all__ = ["MAX_INPUT_BYTES", "MAX_READS", "MAX_TOTAL_BYTES", "QUOTE_LIMIT", "InputError",
           "InputFile", "InputReader", "PathPolicy", "brief", "decode_text", "file_kind", "quote"]

#: largest input file read, bytes (a netlist of 5 million element lines is ~150 MB)
MAX_INPUT_BYTES = 256 * 2**20
#: most bytes read over all the input files of one command
MAX_TOTAL_BYTES = 2**30
#: most reads of input files by one command, repeated ``.include`` of one file counted
#: each time (each costs its lines again); far beyond any real deck
MAX_READS = 10_000
#: characters of input a message quotes at most
QUOTE_LIMIT = 80


class InputError(AnalyzerError):
    """An input file that cannot or must not be read."""


def quote(text: str, limit: int = QUOTE_LIMIT) -> str:
    """``text`` for a message: quoted like ``repr``, control and non-printable characters
    escaped, at most about ``limit`` characters of it shown; a cut one ends in ``…`` and
    says how long it was: ``'aaaa…' (100,000,000 characters)``.

    Only the first ``limit`` characters are looked at, so it is cheap on any size.
    """
    out: list[str] = []
    used = 0
    cut = False
    for i, ch in enumerate(text[: limit + 1]):
        if ch.isprintable() and ch not in "\\'":
            piece = ch
        elif ch == "'":
            piece = "\\'"
        else:
            piece = repr(ch)[1:-1] if ch != "\\" else "\\\\"
        if used + len(piece) > limit or i == limit:
            cut = True
            break
        out.append(piece)
        used += len(piece)
    body = "'" + "".join(out) + ("…'" if cut else "'")
    return f"{body} ({len(text):,} characters)" if cut else body


_REPR = reprlib.Repr()
_REPR.maxstring, _REPR.maxother, _REPR.maxlist, _REPR.maxdict, _REPR.maxlevel = 30, 30, 6, 4, 2


def brief(value: object) -> str:
    """A value read from an input file (a TOML string, list, table ...) for a message:
    a string as :func:`quote` shows it, anything else as a ``repr`` of at most about
    :data:`QUOTE_LIMIT` characters (long lists and strings inside it cut)."""
    if isinstance(value, str):
        return quote(value)
    text = _REPR.repr(value)
    return text if len(text) <= QUOTE_LIMIT else text[: QUOTE_LIMIT - 1] + "…"


def file_kind(mode: int) -> str:
    """What a ``stat`` mode that is not a regular file is, for a message."""
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    return "not a regular file"


def _size(n: int) -> str:
    return f"{n / 2**20:,.1f} MiB" if n >= 2**20 else f"{n:,} bytes"


# ---- text -------------------------------------------------------------------------

_BOMS = (  # longest first: the UTF-32 LE BOM starts with the UTF-16 LE one
    (b"\xff\xfe\x00\x00", "UTF-32 (little-endian)"),
    (b"\x00\x00\xfe\xff", "UTF-32 (big-endian)"),
    (b"\xff\xfe", "UTF-16 (little-endian)"),
    (b"\xfe\xff", "UTF-16 (big-endian)"),
)


def _wide_encoding(head: bytes) -> str | None:
    """UTF-16/32 recognised by the NUL bytes of its ASCII characters (no BOM)."""
    n = len(head) // 4 * 4
    if n < 4:
        return "UTF-16 (little-endian)" if head[1:2] == b"\0" and head[:1] != b"\0" else None
    head = head[:n]
    cols = [head[k::4] for k in range(4)]
    zero = [c.count(0) / len(c) for c in cols]
    if zero[1] == zero[2] == zero[3] == 1 and zero[0] < 1:
        return "UTF-32 (little-endian)"
    if zero[0] == zero[1] == zero[2] == 1 and zero[3] < 1:
        return "UTF-32 (big-endian)"
    odd, even = head[1::2].count(0) / (n // 2), head[0::2].count(0) / (n // 2)
    if odd >= 0.9 and even < 0.1:
        return "UTF-16 (little-endian)"
    if even >= 0.9 and odd < 0.1:
        return "UTF-16 (big-endian)"
    return None


def _line_col(data: bytes, pos: int) -> tuple[int, int]:
    start = data.rfind(b"\n", 0, pos) + 1
    return data.count(b"\n", 0, pos) + 1, pos - start + 1


def decode_text(data: bytes, path: str, what: str = "") -> str:
    """``data`` (the bytes of ``path``) as text: UTF-8, a leading BOM dropped.

    Raises :class:`InputError` naming ``path`` (and the line) for UTF-16/32 text, NUL
    bytes (a binary file) and invalid UTF-8; the message never quotes the content.
    ``what`` starts the message (``"netlist"``: "netlist is UTF-16 ..."), else "is ...".
    """
    what = f"{what} " if what else ""
    for bom, name in _BOMS:
        if data.startswith(bom):
            raise InputError(f"{what}is {name} text (it starts with a byte-order mark); "
                             "analyzer reads UTF-8: save it as UTF-8", Location(path))
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    nul = data.find(b"\0")
    if nul >= 0:
        wide = _wide_encoding(data[:4096])
        if wide is not None:
            raise InputError(f"{what}looks like {wide} text (NUL bytes between its characters); "
                             "analyzer reads UTF-8: save it as UTF-8", Location(path))
        line, col = _line_col(data, nul)
        raise InputError(f"{what}holds a NUL byte (column {col}): a binary file, not text",
                         Location(path, line))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, col = _line_col(data, exc.start)
        raise InputError(f"{what}is not UTF-8 text: byte 0x{data[exc.start]:02x} at column {col} "
                         "(save it as UTF-8)", Location(path, line)) from None


# ---- paths ----------------------------------------------------------------------------

@dataclass(frozen=True)
class PathPolicy:
    """Which files a command may read besides the one named on its command line.

    ``root is None``: any file (SPICE's behaviour, the default). Otherwise only files
    whose real path (links resolved) lies inside ``root``; anything else is refused by
    its path alone, before it is opened.
    """

    root: str | None = None
    option: str = "--restrict-includes"

    @classmethod
    def unrestricted(cls) -> "PathPolicy":
        return cls(None)

    @classmethod
    def confined(cls, input_path: str | os.PathLike[str], option: str = "--restrict-includes") -> "PathPolicy":
        """Files in the folder tree of ``input_path`` (the netlist or model) only."""
        folder = os.path.dirname(os.path.abspath(os.fspath(input_path)))
        return cls(os.path.realpath(folder), option)

    def allows(self, real: str) -> bool:
        if self.root is None:
            return True
        try:
            return os.path.commonpath([self.root, real]) == self.root
        except ValueError:  # different drives
            return False

    def check(self, shown: str, what: str, location: Location | None) -> str:
        """The real path of ``shown``, or :class:`InputError` when the policy refuses it."""
        real = os.path.realpath(shown)
        if not self.allows(real):
            raise InputError(f"{what + ': ' if what else ''}{quote(shown)} is outside the folder {self.root} "
                             f"({self.option}: only files in the input's folder tree are read)",
                             location or Location(shown))
        return real


# ---- reading ----------------------------------------------------------------------------

@dataclass(frozen=True)
class InputFile:
    """One file read: its path as given, real path, identity and text."""

    path: str
    real: str
    dev_ino: tuple[int, int]
    size: int  # bytes
    text: str


_O_FLAGS = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOCTTY", 0)


class InputReader:
    """Reads the input files of one command, with the guards of the module docstring.

    ``files`` lists every distinct file read (for the output writer's protection of
    inputs); ``reads`` counts the reads, cached ones included.
    """

    def __init__(self, policy: PathPolicy | None = None, *, limit: int = MAX_INPUT_BYTES,
                 total_limit: int = MAX_TOTAL_BYTES, max_reads: int = MAX_READS):
        self.policy = policy or PathPolicy.unrestricted()
        self.limit = limit
        self.total_limit = total_limit
        self.max_reads = max_reads
        self.total = 0
        self.reads = 0
        self._cache: dict[str, InputFile] = {}

    @property
    def files(self) -> list[InputFile]:
        return list(self._cache.values())

    def __iter__(self) -> Iterator[InputFile]:
        return iter(self._cache.values())

    def read(self, path: str | os.PathLike[str], *, what: str = "",
             location: Location | None = None, confine: bool = True) -> InputFile:
        """Read ``path`` (cached by real path) and return it decoded.

        ``what`` starts the message (``"netlist"``, ``".include 'sub.inc'"``);
        ``location`` is where the file was named (an include line), else the file
        itself is the location. ``confine=False`` for the file named on the command
        line, which the policy does not restrict.
        """
        shown = os.fspath(path)
        where = location or Location(shown)
        lead = f"{what}: " if where.file != shown else (f"{what} " if what else "")
        self.reads += 1
        if self.reads > self.max_reads:
            raise InputError(f"{lead}more than {self.max_reads:,} reads of input files "
                             "(files including each other many times?)", where)
        real = self.policy.check(shown, what, location) if confine else os.path.realpath(shown)
        cached = self._cache.get(real)
        if cached is not None:
            return cached
        data, st = self._read_bytes(shown, what, where, real if confine else None)
        self.total += len(data)
        if self.total > self.total_limit:
            raise InputError(f"{lead}the input files add up to more than "
                             f"{_size(self.total_limit)} (the limit for one command)", where)
        try:
            text = decode_text(data, shown, what if location is None else "")
        except InputError as exc:
            if location is None:
                raise
            # located in the included file, which is at fault; say where it was included
            raise InputError(f"{exc.message} (included at {location})", exc.location) from None
        f = InputFile(shown, real, (st.st_dev, st.st_ino), len(data), text)
        self._cache[real] = f
        return f

    def _read_bytes(self, shown: str, what: str, where: Location, confined_real: str | None):
        # "deck.cir: netlist is a FIFO ..." / "deck.cir:3: .include 'f': is a FIFO ..."
        lead = f"{what}: " if where.file != shown else (f"{what} " if what else "")
        # "deck.cir: cannot read netlist: ..." / "deck.cir:3: .include 'f': cannot read: ..."
        unreadable = f"{what}: cannot read" if where.file != shown else (
            f"cannot read {what}" if what else "cannot read")
        try:
            st = os.stat(shown)
        except OSError as exc:
            raise InputError(f"{unreadable}: {exc.strerror or exc}", where) from None
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"{lead}is {file_kind(st.st_mode)}, not a regular file; "
                             "analyzer reads only regular files", where)
        if st.st_size > self.limit:
            raise InputError(f"{lead}is {_size(st.st_size)}, more than the "
                             f"{_size(self.limit)} limit for an input file", where)
        try:
            fd = os.open(shown, _O_FLAGS)
        except OSError as exc:
            raise InputError(f"{unreadable}: {exc.strerror or exc}", where) from None
        try:
            st = os.fstat(fd)  # what was opened, which may not be what was stat-ed
            if not stat.S_ISREG(st.st_mode):
                raise InputError(f"{lead}is {file_kind(st.st_mode)}, not a regular file; "
                                 "analyzer reads only regular files", where)
            if confined_real is not None:
                self._check_opened(fd, st, shown, what, where)
            chunks = []
            left = self.limit + 1  # one more than allowed: tells a file that grew
            while left > 0:
                try:
                    chunk = os.read(fd, min(left, 1 << 22))
                except BlockingIOError:  # pragma: no cover - regular files never block
                    continue
                except OSError as exc:
                    raise InputError(f"{unreadable}: {exc.strerror or exc}",
                                     where) from None
                if not chunk:
                    break
                chunks.append(chunk)
                left -= len(chunk)
            data = b"".join(chunks)
            if len(data) > self.limit:
                raise InputError(f"{lead}is more than the {_size(self.limit)} limit "
                                 "for an input file", where)
            return data, st
        finally:
            os.close(fd)

    def _check_opened(self, fd: int, st: os.stat_result, shown: str, what: str, where: Location) -> None:
        """The file opened is inside the policy's folder (a link swapped after the path
        check would otherwise lead outside)."""
        try:
            opened = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:  # no /proc: compare with the path checked
            try:
                again = os.stat(os.path.realpath(shown))
            except OSError:
                again = None
            ok = again is not None and (again.st_dev, again.st_ino) == (st.st_dev, st.st_ino) \
                and self.policy.allows(os.path.realpath(shown))
        else:
            ok = self.policy.allows(opened)
        if not ok:
            raise InputError(f"{what + ': ' if what else ''}{quote(shown)} is outside the folder {self.policy.root} "
                             f"({self.policy.option}: only files in the input's folder tree are read)",
                             where)
