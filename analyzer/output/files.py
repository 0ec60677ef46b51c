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

import json
import os
import stat
from dataclasses import dataclass, field
from typing import Callable, Iterable, Mapping, Union

from ..inputs import file_kind, quote
from .atomic import (
    MANIFEST, TEMP_PREFIX, OutputError, _Write, _blocked, _Guard, _planned, _pid_alive, _render, _spool,
    _strerror, _Stream, _sync_folder, _write_stdout, _write_temp, clean_leftovers, is_leftover,
)

__all__ = ["MANIFEST", "TEMP_PREFIX", "Committed", "Content", "FileTarget", "FolderTarget",
           "OutputError", "Outputs", "clean_leftovers", "is_leftover"]

#: what a command may stage: the bytes, text (written as UTF-8), an iterable of
#: bytes/text chunks (streamed into the temporary file: a 350 MB JSON document never
#: exists in memory at once), or a callable returning any of these (called at commit)
Content = Union[bytes, str, Iterable[Union[bytes, str]], Callable[[], Union[bytes, str, Iterable[Union[bytes, str]]]]]

_MANIFEST_KEY = "analyzer-manifest"
#: symbolic links followed before giving up (Linux's own limit)
_MAX_LINKS = 40


def _access(path: str, mode: int) -> bool:
    """``os.access`` with the ids ``open`` uses (the effective ones, where supported)."""
    return os.access(path, mode, effective_ids=os.access in os.supports_effective_ids)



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
    adopt: Callable[[str], set[str]] | None = None  # see Outputs.folder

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
               option: str = "-o", adopt: Callable[[str], set[str]] | None = None) -> FolderTarget:
        """Stage an output folder (created if missing; its parent must exist). An existing
        folder must be empty or hold only the files its manifest lists (see the module
        docstring); anything else is refused now, naming the first such file.

        ``adopt(folder)``: for a folder without a manifest, the names of the files it
        recognises as an earlier analyzer's own (written before manifests existed); those
        are replaced like a manifest's, anything else is still refused.
        """
        shown = os.fspath(path)
        if not shown or shown == "-":
            raise OutputError(shown, f"{option}: needs a folder name")
        real = _resolve(shown)
        st = self._stat_target(shown, real)
        if st is not None and not stat.S_ISDIR(st.st_mode):
            raise OutputError(shown, f"{option}: exists and is {file_kind(st.st_mode) if not stat.S_ISREG(st.st_mode) else 'a file'}, "
                                     "not a folder")
        if st is None:
            self._check_parent(shown, option, real)
        else:
            self._owned(shown, real, adopt)  # refuse now, before the command does its work
        target = FolderTarget(shown, option, real, adopt=adopt)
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
                raise OutputError(shown, f"{option}: is {file_kind(st.st_mode)}, not a regular file; "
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

    def _owned(self, shown: str, real: str, adopt: Callable[[str], set[str]] | None = None) -> set[str]:
        """Files of the existing folder ``real`` that an earlier commit wrote (its
        manifest, else what ``adopt`` recognises); raises when the folder holds anything else."""
        try:
            entries = sorted(os.listdir(real))
        except OSError as exc:
            raise OutputError(shown, f"cannot read the folder: {_strerror(exc)}") from None
        listed: set[str] = set()
        if MANIFEST in entries:
            listed = _read_manifest(shown, os.path.join(real, MANIFEST))
        elif adopt is not None:
            listed = {n for n in adopt(real) if n in entries}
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
                raise OutputError(shown, f"holds {quote(name)}, which analyzer did not write there "
                                         f"({why}); refusing to replace the folder: choose "
                                         "another folder or remove that file")
            st = os.lstat(os.path.join(real, name))
            if not stat.S_ISREG(st.st_mode):
                raise OutputError(shown, f"{quote(name)} is {file_kind(st.st_mode)} now, not the file "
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
                old = self._owned(t.path, t.real, t.adopt) if st is not None else set()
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
