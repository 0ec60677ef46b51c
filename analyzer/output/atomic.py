"""Writing files so that none is ever half-written, the layer under :mod:`.files`.

* A temporary file in the target's folder, named ``.analyzer-tmp-<pid>-<8 hex>-<name>``
  (:func:`is_leftover` recognises one; :func:`clean_leftovers` removes those whose
  process is gone), written in full and ``fsync``\\ ed before anything is renamed.
* A replaced file's permission bits (and, as root, owner) carried over; a new file
  gets ``0o666 & ~umask`` as ``open()`` would.
* :class:`_Guard`: removes the temporary files (and folders made) on every way out,
  SIGTERM and SIGINT included; :class:`_blocked` keeps both signals out of the renames.
* Standard output written with ``os.write`` in a loop and checked (``ENOSPC`` is an
  error, a closed pipe a quiet end).

Errors are :class:`OutputError`, located at the path as the user gave it.
"""
from __future__ import annotations

import errno
import os
import re
import secrets
import select
import signal
import stat
import sys
import threading
from dataclasses import dataclass

from ..errors import AnalyzerError, Location
from ..inputs import file_kind

#: start of every temporary file's name
TEMP_PREFIX = ".analyzer-tmp-"
_TEMP_RE = re.compile(r"\.analyzer-tmp-(\d+)-[0-9a-f]{8}-")
#: the file in an output folder that lists the files analyzer wrote there (a folder a
#: failed commit made is emptied of it before it is removed)
MANIFEST = ".analyzer-manifest.json"
_NAME_MAX = 255  # bytes of one file name on every file system we care about

# indirection for the tests (a subprocess blocks here to be killed mid-commit)
_fsync = os.fsync



class OutputError(AnalyzerError):
    """An output that cannot or must not be written; located at the user's path."""

    def __init__(self, path: str, message: str):
        super().__init__(message, Location(path))
        self.path = path



def _strerror(exc: OSError) -> str:
    return exc.strerror or str(exc)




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



@dataclass(eq=False)
class _Write:
    """One file of the commit plan."""

    shown: str  # for messages
    final: str  # absolute path renamed onto
    data: bytes
    mode: int | None  # permission bits to keep, None: a new file (umask)
    owner: tuple[int, int] | None
    temp: str | None = None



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
            raise OutputError(shown, f"is {file_kind(st.st_mode)}, not a regular file; refusing to write to it")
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
