"""The one output writer: every file a command writes goes through an :class:`Outputs`.

A command *stages* its outputs (bytes, text, or a callable that renders them), then
calls :meth:`Outputs.commit` once. Nothing touches the file system before every
callable has rendered, so a failing ``--plot`` leaves ``-o`` untouched and vice versa.
Commit writes each file to a temporary file in its target's folder, ``fsync``\\ s it,
and only when every one is complete renames them all into place (then ``fsync``\\ s
the folders). Guarantees:

* **Nothing half-written.** A render error, a write error (``ENOSPC``, ``EIO``), SIGTERM
  or SIGINT during the commit leave every target as it was and remove every temporary
  file (SIGTERM/SIGINT are handled only while temporary files exist; the previous
  handler is restored and the signal re-delivered to it afterwards). The renames run
  with both signals blocked, so a commit is never half-applied by them.
* **Recognisable leftovers.** Temporary files are named ``.analyzer-tmp-<pid>-<8 hex>-<name>``;
  one left by a killed process (SIGKILL, power loss) is removed by the next commit in
  that folder once its pid is no longer running.
* **Permissions.** A replaced file keeps its permission bits (and, as root, its owner); a
  new file gets ``0o666 & ~umask``, as ``open()`` would give it (not ``mkstemp``'s 0600).
  A file we could not open for writing (read-only for us) is refused, as ``open`` would.
* **Links.** A symbolic link is written through: its target is replaced, the link stays.
  (A hard-linked file is replaced by a new inode: its other names keep the old content.)
* **Only regular files.** A target that exists and is a directory, FIFO, socket or
  device is refused with a message (``/dev/null`` and ``/dev/full`` too, and a path
  through ``/proc/<pid>/fd`` such as ``/dev/stdout``); ``-`` means standard output.
* **Checked stdout.** Standard output is written with ``os.write`` in a loop (short
  writes continue, ``EAGAIN`` waits): ``ENOSPC``/``EIO`` raise :class:`OutputError` before
  any file is renamed into place. A closed pipe (``EPIPE``) is a normal, quiet end: the
  files are still committed and :attr:`Committed.stdout_closed` says so.
* **Inputs are never outputs.** Every path given to :meth:`Outputs.protect` (the
  netlist, every included file, a model's CSV table, ...) is compared with every target
  by device and inode, and by real path for a target that does not exist yet.
* **Folders own only what they wrote.** :meth:`Outputs.folder` writes a set of files into
  a folder with a manifest (``.analyzer-manifest.json``) naming them. A rerun replaces
  exactly the files of the old manifest (removing the ones it no longer writes) and
  refuses a folder that holds anything else, naming the file.

Every message names the path as the user gave it, never a temporary file. Errors are
:class:`OutputError` (an :class:`~analyzer.errors.AnalyzerError` located at the user's
path), so the CLI prints them as ``PATH: what is wrong`` with exit status 2.
"""
from __future__ import annotations

import errno
import json
import os
import re
import secrets
import select
import signal
import stat
import sys
import threading
from dataclasses import dataclass, field
from typing import Callable, Iterable, Mapping, Union

from analyzer.errors import AnalyzerError, Location

__all__ = ["MANIFEST", "TEMP_PREFIX", "Committed", "Content", "FileTarget", "FolderTarget",
           "OutputError", "Outputs", "clean_leftovers", "is_leftover"]

#: what a command may stage: the bytes, text (written as UTF-8), an iterable of
#: bytes/text chunks (streamed into the temporary file: a 350 MB JSON document never
#: exists in memory at once), or a callable returning any of these (called at commit)
Content = Union[bytes, str, Iterable[Union[bytes, str]], Callable[[], Union[bytes, str, Iterable[Union[bytes, str]]]]]

#: start of every temporary file's name
TEMP_PREFIX = ".analyzer-tmp-"
_TEMP_RE = re.compile(r"\.analyzer-tmp-(\d+)-[0-9a-f]{8}-")
#: the file in an output folder that lists the files analyzer wrote there
MANIFEST = ".analyzer-manifest.json"
_MANIFEST_KEY = "analyzer-manifest"
_NAME_MAX = 255  # bytes of one file name on every file system we care about
#: symbolic links followed before giving up (Linux's own limit)
_MAX_LINKS = 40

# indirection for the tests (a subprocess blocks here to be killed mid-commit)
_fsync = os.fsync


class OutputError(AnalyzerError):
    """An output that cannot or must not be written; located at the user's path."""

    def __init__(self, path: str, message: str):
        super().__init__(message, Location(path))
        self.path = path


def _kind(mode: int) -> str:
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


def _strerror(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _access(path: str, mode: int) -> bool:
    """``os.access`` with the ids ``open`` uses (the effective ones, where supported)."""
    return os.access(path, mode, effective_ids=os.access in os.supports_effective_ids)


def _encode(data: bytes | str) -> bytes:
    if isinstance(data, str):
        return data.encode("utf-8")
    if isinstance(data, (bytes, bytearray, memoryview)):
        return bytes(data)
    raise TypeError(f"an output must be bytes or str, got {type(data).__name__}")


def _render(content) -> "bytes | _Stream":
    """Bytes of a staged content, or a stream of its chunks (written at commit)."""
    value = content() if callable(content) else content
    if isinstance(value, (str, bytes, bytearray, memoryview)):
        return _encode(value)
    try:
        return _Stream(iter(value))
    except TypeError:
        raise TypeError(f"an output must be bytes, str or an iterable of them, got "
                        f"{type(value).__name__}") from None


class _Stream:
    """The chunks of a streamed output (consumed once, while its temporary file is written)."""

    def __init__(self, chunks):
        self.chunks = chunks

    def __iter__(self):
        for chunk in self.chunks:
            if chunk:
                yield _encode(chunk)


def _spool(stream: "_Stream"):
    """A streamed stdout output rendered into an anonymous temporary file first, so that
    a failing chunk leaves stdout untouched too (and memory stays small)."""
    import tempfile

    spool = tempfile.TemporaryFile()
    try:
        for chunk in stream:
            spool.write(chunk)
        spool.seek(0)
    except BaseException:
        spool.close()
        raise
    return spool


# ---- paths -------------------------------------------------------------------------

def _resolve(shown: str) -> str:
    """The absolute path a write to ``shown`` lands on: symbolic links followed (also a
    dangling last one, whose target is then created), folders fully resolved.

    Refuses a path that goes through ``/proc`` (``/dev/stdout``, ``/dev/fd/N``): those
    links name a process's open files, and replacing what they point at is never meant.
    """
    p = os.path.abspath(shown)
    for _ in range(_MAX_LINKS):
        head, tail = os.path.split(p)
        head = os.path.realpath(head)
        if head == "/proc" or head.startswith("/proc/"):
            raise OutputError(shown, "names an open file of a process (through /proc); "
                                     "use '-' for standard output")
        p = os.path.join(head, tail)
        if not tail or not os.path.islink(p):
            return p
        p = os.path.join(head, os.readlink(p))
    raise OutputError(shown, "too many levels of symbolic links")


def _lstat(path: str) -> os.stat_result | None:
    try:
        return os.lstat(path)
    except FileNotFoundError:
        return None


def _temp_name(name: str) -> str:
    prefix = f"{TEMP_PREFIX}{os.getpid()}-{secrets.token_hex(4)}-"
    room = _NAME_MAX - len(prefix.encode())
    tail = name.encode("utf-8", "surrogateescape")[:room].decode("utf-8", "ignore")
    return prefix + tail


def is_leftover(name: str) -> int | None:
    """The pid in a temporary file's name (``.analyzer-tmp-<pid>-…``), else None."""
    m = _TEMP_RE.match(name)
    return int(m.group(1)) if m else None


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, someone else's
        return True
    except OverflowError:
        return False
    return True


def clean_leftovers(folder: str) -> list[str]:
    """Remove the temporary files a dead analyzer process left in ``folder``.

    Only regular files named ``.analyzer-tmp-<pid>-<8 hex>-…`` whose pid is not running
    are removed (a live pid may be another analyzer writing right now). Returns the
    names removed. Errors reading the folder are ignored: cleaning is a courtesy.
    """
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        pid = is_leftover(entry.name)
        if pid is None or _pid_alive(pid):
            continue
        try:
            if entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)
                removed.append(entry.name)
        except OSError:
            pass
    return removed


@dataclass(frozen=True)
class _Identity:
    """What makes two paths the same file: (device, inode) when it exists, else its
    real path (for a file not yet written, e.g. an input that an earlier output of the
    same command would create)."""

    dev_ino: tuple[int, int] | None
    real: str


def _identity(path: str) -> _Identity:
    real = os.path.realpath(path)
    try:
        st = os.stat(path)
        return _Identity((st.st_dev, st.st_ino), real)
    except OSError:
        return _Identity(None, real)


def _same(a: _Identity, b: _Identity) -> bool:
    if a.dev_ino is not None and b.dev_ino is not None:
        return a.dev_ino == b.dev_ino
    return a.real == b.real


# ---- targets --------------------------------------------------------------------------

@dataclass(eq=False)
class FileTarget:
    """One staged output file (or standard output, ``path == "-"``)."""

    path: str  # as the user gave it
    option: str  # the command-line option that named it, for messages ("-o", "--plot")
    real: str | None  # where it lands (None for stdout)
    content: Content | None = None

    def set(self, content: Content) -> None:
        """Give the target its content (bytes, str, or a callable rendering either)."""
        self.content = content


@dataclass(eq=False)
class FolderTarget:
    """A staged folder of files (a report): name -> content, plus the manifest."""

    path: str
    option: str
    real: str
    files: dict[str, Content] = field(default_factory=dict)

    def add(self, name: str, content: Content) -> None:
        """Stage one file of the folder; ``name`` is a plain file name (no folders)."""
        _check_member_name(self.path, name)
        if name in self.files:
            raise ValueError(f"{name!r} staged twice in {self.path}")
        self.files[name] = content


def _check_member_name(folder: str, name: str) -> None:
    if (not name or name in (".", "..") or "/" in name or "\0" in name or os.sep in name
            or name == MANIFEST or name.startswith(TEMP_PREFIX)
            or len(name.encode("utf-8", "surrogateescape")) > 200):
        raise ValueError(f"{folder}: {name!r} cannot be a file of an output folder")


@dataclass(frozen=True)
class Committed:
    """What :meth:`Outputs.commit` did: the paths written (as the user gave them), and
    whether standard output turned out to be a closed pipe (a quiet, normal end)."""

    written: tuple[str, ...]
    stdout_closed: bool = False


@dataclass(eq=False)
class _Write:
    """One file of the commit plan."""

    shown: str  # for messages
    final: str  # absolute path renamed onto
    data: bytes
    mode: int | None  # permission bits to keep, None: a new file (umask)
    owner: tuple[int, int] | None
    temp: str | None = None


# ---- the transaction ----------------------------------------------------------------------

class Outputs:
    """All the outputs of one command, committed together (see the module docstring).

    ``inputs``: paths the command read, which no output may overwrite (more can be
    added with :meth:`protect`, e.g. each included file once the netlist is parsed).

    Use as a context manager or call :meth:`commit` explicitly; leaving the ``with``
    block without committing (an exception) writes nothing.
    """

    def __init__(self, inputs: Iterable[str | os.PathLike[str]] = ()):
        self._inputs: list[tuple[str, _Identity]] = []
        self._targets: list[FileTarget | FolderTarget] = []
        self._committed = False
        for p in inputs:
            self.protect(p)

    def __enter__(self) -> "Outputs":
        return self

    def __exit__(self, *exc) -> None:
        return None  # nothing is written before commit(): nothing to undo

    # -- declaring ---------------------------------------------------------------------
    def protect(self, path: str | os.PathLike[str]) -> None:
        """Mark ``path`` as an input of the command: no output may be that file.

        Already-staged targets are checked against it at once.
        """
        shown = os.fspath(path)
        ident = _identity(shown)
        self._inputs.append((shown, ident))
        for t in self._targets:
            if isinstance(t, FileTarget) and t.real is not None:
                self._check_not_input(t.path, t.option, t.real, [(shown, ident)])
            elif isinstance(t, FolderTarget):
                self._check_folder_inputs(t, [(shown, ident)])

    def file(self, path: str | os.PathLike[str], content: Content | None = None, *,
             option: str = "-o") -> FileTarget:
        """Stage one output file; ``"-"`` is standard output. The path is checked now
        (so a bad one fails before any work): its folder exists, it is not a directory,
        FIFO, socket or device, not read-only for us, not an input, not another output.
        """
        shown = os.fspath(path)
        if shown == "-":
            if any(isinstance(t, FileTarget) and t.real is None for t in self._targets):
                raise OutputError("-", f"{option}: standard output is already an output")
            target = FileTarget(shown, option, None, content)
            self._targets.append(target)
            return target
        if not shown:
            raise OutputError(shown, f"{option}: empty file name")
        real = _resolve(shown)
        self._check_file_target(shown, option, real)
        self._check_not_input(shown, option, real, self._inputs)
        for t in self._targets:
            if isinstance(t, FileTarget) and t.real is not None and _same(_identity(t.real), _identity(real)):
                raise OutputError(shown, f"{option} and {t.option} name the same file")
            if isinstance(t, FolderTarget) and os.path.dirname(real) == t.real:
                raise OutputError(shown, f"{option}: is inside the output folder {t.path} ({t.option})")
        target = FileTarget(shown, option, real, content)
        self._targets.append(target)
        return target

    def folder(self, path: str | os.PathLike[str], files: Mapping[str, Content] | None = None, *,
               option: str = "-o") -> FolderTarget:
        """Stage an output folder (created if missing; its parent must exist). An existing
        folder must be empty or hold only the files its manifest lists (see the module
        docstring); anything else is refused now, naming the first such file.
        """
        shown = os.fspath(path)
        if not shown or shown == "-":
            raise OutputError(shown, f"{option}: needs a folder name")
        real = _resolve(shown)
        st = self._stat_target(shown, real)
        if st is not None and not stat.S_ISDIR(st.st_mode):
            raise OutputError(shown, f"{option}: exists and is {_kind(st.st_mode) if not stat.S_ISREG(st.st_mode) else 'a file'}, "
                                     "not a folder")
        if st is None:
            self._check_parent(shown, option, real)
        else:
            self._owned(shown, real)  # refuse now, before the command does its work
        target = FolderTarget(shown, option, real)
        for t in self._targets:
            if isinstance(t, FolderTarget) and t.real == real:
                raise OutputError(shown, f"{option} and {t.option} name the same folder")
            if isinstance(t, FileTarget) and t.real is not None and os.path.dirname(t.real) == real:
                raise OutputError(t.path, f"{t.option}: is inside the output folder {shown} ({option})")
        self._check_folder_inputs(target, self._inputs)
        for name, content in (files or {}).items():
            target.add(name, content)
        self._targets.append(target)
        return target

    # -- checks ----------------------------------------------------------------------------
    @staticmethod
    def _stat_target(shown: str, real: str) -> os.stat_result | None:
        try:
            return os.stat(real)
        except FileNotFoundError:
            return None
        except OSError as exc:
            raise OutputError(shown, f"cannot use as output: {_strerror(exc)}") from None

    def _check_parent(self, shown: str, option: str, real: str) -> None:
        parent = os.path.dirname(real)
        shown_parent = os.path.dirname(shown) or "."
        if os.path.realpath(shown_parent) != parent:  # through a symbolic link: say where
            shown_parent = parent
        try:
            pst = os.stat(parent)
        except FileNotFoundError:
            raise OutputError(shown, f"{option}: folder {shown_parent!r} does not exist") from None
        except OSError as exc:
            raise OutputError(shown, f"{option}: folder {shown_parent!r}: {_strerror(exc)}") from None
        if not stat.S_ISDIR(pst.st_mode):
            raise OutputError(shown, f"{option}: {shown_parent!r} is not a folder")
        if not _access(parent, os.W_OK | os.X_OK):
            raise OutputError(shown, f"{option}: folder {shown_parent!r} is not writable")

    def _check_file_target(self, shown: str, option: str, real: str) -> None:
        st = self._stat_target(shown, real)
        if st is not None:
            if not stat.S_ISREG(st.st_mode):
                hint = "; use '-' for standard output" if not stat.S_ISDIR(st.st_mode) else ""
                raise OutputError(shown, f"{option}: is {_kind(st.st_mode)}, not a regular file; "
                                         f"refusing to write to it{hint}")
            if not _access(real, os.W_OK):
                raise OutputError(shown, f"{option}: is read-only")
        self._check_parent(shown, option, real)

    @staticmethod
    def _check_not_input(shown: str, option: str, real: str, inputs) -> None:
        ident = _identity(real)
        for source, sid in inputs:
            if _same(ident, sid):
                what = "is the input file" if source == shown else f"is the input file {source}"
                raise OutputError(shown, f"{option}: {what}; choose another output name")

    def _check_folder_inputs(self, target: FolderTarget, inputs) -> None:
        for source, sid in inputs:
            inside = os.path.dirname(sid.real) == target.real
            if inside or _same(_identity(target.real), sid):
                raise OutputError(target.path, f"{target.option}: holds the input file {source}; "
                                               "choose another output folder")

    def _owned(self, shown: str, real: str) -> set[str]:
        """Files of the existing folder ``real`` that an earlier commit wrote (its
        manifest); raises when the folder holds anything else."""
        try:
            entries = sorted(os.listdir(real))
        except OSError as exc:
            raise OutputError(shown, f"cannot read the folder: {_strerror(exc)}") from None
        listed: set[str] = set()
        if MANIFEST in entries:
            listed = _read_manifest(shown, os.path.join(real, MANIFEST))
        for name in entries:
            if name == MANIFEST:
                continue
            pid = is_leftover(name)
            if pid is not None:
                if _pid_alive(pid) and pid != os.getpid():
                    raise OutputError(shown, f"another analyzer process (pid {pid}) is writing "
                                             "this folder")
                continue  # a dead run's temporary file: cleaned at commit
            if name not in listed:
                why = ("it holds no analyzer manifest" if MANIFEST not in entries
                       else f"{MANIFEST} does not list it")
                raise OutputError(shown, f"holds {name!r}, which analyzer did not write there "
                                         f"({why}); refusing to replace the folder: choose "
                                         "another folder or remove that file")
            st = os.lstat(os.path.join(real, name))
            if not stat.S_ISREG(st.st_mode):
                raise OutputError(shown, f"{name!r} is {_kind(st.st_mode)} now, not the file "
                                         "analyzer wrote; refusing to replace the folder")
        return listed

    # -- committing ---------------------------------------------------------------------------
    def commit(self) -> Committed:
        """Render every staged output, then write them all, or none.

        Raises whatever a render callable raises (nothing written), or
        :class:`OutputError` (nothing written, temporary files removed).
        """
        if self._committed:
            raise RuntimeError("these outputs were committed already")
        self._committed = True
        rendered: list[tuple[FileTarget | FolderTarget, object]] = []
        for t in self._targets:  # 1. render: no file system change yet
            if isinstance(t, FileTarget):
                if t.content is None:
                    raise RuntimeError(f"output {t.path} was staged without content")
                data = _render(t.content)
                if t.real is None and isinstance(data, _Stream):
                    data = _spool(data)
                rendered.append((t, data))
            else:
                rendered.append((t, {name: _render(c) for name, c in t.files.items()}))
        plan: list[_Write] = []
        removals: list[tuple[str, str]] = []  # (shown, absolute) of files a folder no longer has
        manifests: list[tuple[FolderTarget, set[str], set[str]]] = []  # folder, old, new
        stdout_data: bytes | None = None
        for t, data in rendered:  # 2. plan, checking every target again (it may have changed)
            if isinstance(t, FileTarget):
                if t.real is None:
                    stdout_data = data  # type: ignore[assignment]
                    continue
                self._check_file_target(t.path, t.option, t.real)
                plan.append(_planned(t.path, t.real))
                plan[-1].data = data  # type: ignore[assignment]
            else:
                files: dict[str, bytes] = data  # type: ignore[assignment]
                st = self._stat_target(t.path, t.real)
                old = self._owned(t.path, t.real) if st is not None else set()
                for name, blob in files.items():
                    w = _planned(f"{t.path}/{name}" if not t.path.endswith("/") else t.path + name,
                                 os.path.join(t.real, name))
                    w.data = blob
                    plan.append(w)
                for name in sorted(old - set(files)):
                    removals.append((os.path.join(t.path, name), os.path.join(t.real, name)))
                manifests.append((t, old, set(files)))
        folders = sorted({os.path.dirname(w.final) for w in plan})
        for f in folders:
            if os.path.isdir(f):
                clean_leftovers(f)
        with _Guard(self._targets[0].path if self._targets else "") as guard:
            for t, _old, _new in manifests:  # a new folder: made now, removed on failure
                if not os.path.isdir(t.real):
                    try:
                        os.mkdir(t.real, 0o777)
                    except OSError as exc:
                        raise OutputError(t.path, f"cannot create the folder: {_strerror(exc)}") from None
                    guard.dirs.append(t.real)
            for w in plan:  # 3. every temporary file written and synced
                _write_temp(w, guard)
            stdout_closed = False
            if stdout_data is not None:  # 4. stdout: its failure still leaves every file as it was
                stdout_closed = _write_stdout(stdout_data)
            # 5. manifests listing old and new files, so that a crash from here on
            # leaves a folder analyzer still recognises as its own
            for t, old, new in manifests:
                if old | new != old or not os.path.exists(os.path.join(t.real, MANIFEST)):
                    _write_manifest(t, old | new, guard)
            with _blocked():  # 6. renames: not interrupted half-way by SIGTERM/SIGINT
                for w in plan:
                    os.replace(w.temp, w.final)  # type: ignore[arg-type]
                    guard.forget(w.temp)
                    w.temp = None
                guard.dirs.clear()  # committed: a folder made now stays
            for shown, path in removals:
                try:
                    os.unlink(path)
                except FileNotFoundError:
                    pass
                except OSError as exc:
                    raise OutputError(shown, f"cannot remove the old file: {_strerror(exc)}") from None
            for t, old, new in manifests:
                if new != old | new:
                    _write_manifest(t, new, guard)
            for f in folders:
                _sync_folder(f)
        written = tuple(w.shown for w in plan) + (("-",) if stdout_data is not None else ())
        return Committed(written, stdout_closed)


def _planned(shown: str, final: str) -> _Write:
    mode = owner = None
    try:
        st = os.stat(final)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputError(shown, f"cannot use as output: {_strerror(exc)}") from None
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            raise OutputError(shown, f"is {_kind(st.st_mode)}, not a regular file; refusing to write to it")
        mode, owner = stat.S_IMODE(st.st_mode), (st.st_uid, st.st_gid)
    return _Write(shown, final, b"", mode, owner)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        if n <= 0:
            raise OSError(errno.EIO, "short write")
        view = view[n:]


def _write_temp(w: _Write, guard: "_Guard") -> None:
    folder, name = os.path.split(w.final)
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOFOLLOW", 0)
    for _ in range(100):
        temp = os.path.join(folder, _temp_name(name))
        try:
            guard.track(temp)
            fd = os.open(temp, flags, 0o666)  # the umask applies, as for open()
            break
        except FileExistsError:
            guard.forget(temp)
        except OSError as exc:
            guard.forget(temp)
            raise OutputError(w.shown, f"cannot write: {_strerror(exc)}") from None
    else:  # pragma: no cover - 100 collisions of 32 random bits
        raise OutputError(w.shown, "cannot create a temporary file")
    w.temp = temp
    try:
        if w.mode is not None:
            os.fchmod(fd, w.mode)
            if w.owner is not None and os.geteuid() == 0 and (w.owner[0] != 0 or w.owner[1] != 0):
                try:
                    os.fchown(fd, *w.owner)
                except OSError:
                    pass
        if isinstance(w.data, _Stream):
            for chunk in w.data:
                _write_all(fd, chunk)
        else:
            _write_all(fd, w.data)
        _fsync(fd)
    except OSError as exc:
        raise OutputError(w.shown, f"cannot write: {_strerror(exc)}") from None
    finally:
        os.close(fd)


def _read_manifest(shown: str, path: str) -> set[str]:
    try:
        with open(path, "rb") as fh:
            raw = fh.read(1 << 20)
        doc = json.loads(raw.decode("utf-8"))
        files = doc[_MANIFEST_KEY]["files"]
        if not isinstance(files, list) or not all(isinstance(n, str) for n in files):
            raise ValueError
    except (OSError, ValueError, KeyError, TypeError, UnicodeDecodeError):
        raise OutputError(shown, f"{MANIFEST} is not an analyzer manifest; refusing to replace "
                                 "the folder") from None
    for name in files:
        try:
            _check_member_name(shown, name)
        except ValueError:
            raise OutputError(shown, f"{MANIFEST} lists {name[:80]!r}, which analyzer never "
                                     "writes; refusing to replace the folder") from None
    return set(files)


def _write_manifest(t: FolderTarget, names: set[str], guard: "_Guard") -> None:
    doc = {_MANIFEST_KEY: {"version": 1, "files": sorted(names)},
           "note": "files analyzer wrote in this folder; a rerun replaces exactly these"}
    final = os.path.join(t.real, MANIFEST)
    w = _planned(os.path.join(t.path, MANIFEST), final)
    w.data = (json.dumps(doc, indent=1) + "\n").encode()
    _write_temp(w, guard)
    with _blocked():
        os.replace(w.temp, final)  # type: ignore[arg-type]
        guard.forget(w.temp)


def _sync_folder(folder: str) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        _fsync(fd)
    except OSError:
        pass  # some file systems cannot sync a folder; the data itself is synced
    finally:
        os.close(fd)


# ---- standard output ----------------------------------------------------------------------

def _write_stdout(data) -> bool:
    """Write ``data`` (bytes, or a spooled file of them) to standard output, checked.
    Returns True when stdout is a closed pipe (nothing more can be written: a normal
    end, e.g. ``| head``)."""
    if not isinstance(data, bytes):
        try:
            try:
                sys.stdout.fileno()
            except (AttributeError, OSError, ValueError):  # captured (a test): text at once
                return _write_stdout(data.read())
            while True:
                chunk = data.read(1 << 20)
                if not chunk:
                    return False
                if _write_stdout(chunk):
                    return True
        finally:
            data.close()
    stream = sys.stdout
    try:
        stream.flush()
        fd = stream.fileno()
    except BrokenPipeError:
        return _stdout_closed()
    except (AttributeError, OSError, ValueError):  # not a real file (captured by a test)
        try:
            stream.write(data.decode("utf-8"))
            stream.flush()
        except BrokenPipeError:
            return True
        except OSError as exc:
            raise OutputError("<stdout>", f"cannot write: {_strerror(exc)}") from None
        return False
    view = memoryview(data)
    while view:
        try:
            n = os.write(fd, view)
        except BlockingIOError:  # a non-blocking stdout shared with another process
            select.select([], [fd], [])
            continue
        except BrokenPipeError:
            return _stdout_closed()
        except InterruptedError:
            continue
        except OSError as exc:
            raise OutputError("<stdout>", f"cannot write: {_strerror(exc)}") from None
        if n <= 0:
            raise OutputError("<stdout>", "cannot write: short write")
        view = view[n:]
    return False


def _stdout_closed() -> bool:
    # the interpreter flushes sys.stdout at exit and would complain about the pipe:
    # point fd 1 at /dev/null (what Python's documentation recommends for SIGPIPE)
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass
    return True


# ---- signals ------------------------------------------------------------------------------

_SIGNALS = tuple(s for s in (getattr(signal, "SIGTERM", None), getattr(signal, "SIGINT", None)) if s)


class _Interrupted(BaseException):
    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


class _Guard:
    """Tracks the temporary files (and new folders) of a commit and removes them on
    every way out: an exception, or SIGTERM/SIGINT (handled while the guard is active,
    in the main thread; afterwards the previous handler is restored and the signal
    re-delivered to it)."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.temps: set[str] = set()
        self.dirs: list[str] = []  # folders made by this commit, removed if it fails
        self.previous: dict[int, object] = {}

    def track(self, path: str) -> None:
        self.temps.add(path)

    def forget(self, path: str | None) -> None:
        self.temps.discard(path)  # type: ignore[arg-type]

    def __enter__(self) -> "_Guard":
        if threading.current_thread() is threading.main_thread():
            for s in _SIGNALS:
                old = signal.getsignal(s)
                if old is signal.SIG_IGN or old is None:
                    continue  # ignored stays ignored; None: installed outside Python, leave it
                self.previous[s] = old
                signal.signal(s, _raise_interrupted)
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        for path in list(self.temps):
            try:
                os.unlink(path)
            except OSError:
                pass
        self.temps.clear()
        if exc_type is not None:
            for real in reversed(self.dirs):
                try:  # empty again without its first manifest and the temporary files
                    os.unlink(os.path.join(real, MANIFEST))
                except OSError:
                    pass
                try:
                    os.rmdir(real)
                except OSError:
                    pass
        for s, old in self.previous.items():
            signal.signal(s, old)  # type: ignore[arg-type]
        if isinstance(exc, _Interrupted):
            _redeliver(exc.signum, self.previous.get(exc.signum, signal.SIG_DFL))
            # the previous handler returned: the program goes on, without these outputs
            raise OutputError(self.label, f"interrupted by signal {exc.signum}; nothing written") from None
        return False


def _raise_interrupted(signum, frame) -> None:
    raise _Interrupted(signum)


def _redeliver(signum: int, old) -> None:
    """Act on ``signum`` as the handler before ours would have."""
    if callable(old):
        old(signum, None)  # e.g. Python's default SIGINT handler: KeyboardInterrupt
        return
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)  # SIG_DFL: the process ends by the signal, as it should


class _blocked:
    """Block SIGTERM and SIGINT (delivered on exit) around a few renames."""

    def __enter__(self):
        self.old = None
        if hasattr(signal, "pthread_sigmask"):
            self.old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
        return self

    def __exit__(self, *exc):
        if self.old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, self.old)
        return False
