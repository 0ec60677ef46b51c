"""What every command shares: the CLI's own error, argument types, and :class:`CommandIO`
(a command's inputs read through the input guards, its outputs staged and committed
together, no output ever an input)."""
from __future__ import annotations

import argparse
import math
import os
import re
import sys
from pathlib import Path
from typing import Sequence

from ..errors import AnalyzerError, Location

EXIT_USAGE = 2


class CliError(AnalyzerError):
    """A bad command line (e.g. a probe that is not a node)."""


def check_output_suffix(path: str | None, allowed: Sequence[str], option: str) -> None:
    if path is not None and Path(path).suffix.lower() not in allowed:
        raise CliError(f"{option}: the file name must end in {' or '.join(allowed)}", Location(path))


class CommandIO:
    """The files of one command: every output staged on one
    :class:`~analyzer.output.files.Outputs` (checked now, written together by
    :meth:`commit`), every input read through an :class:`~analyzer.inputs.InputReader`
    and protected from being an output.

    ``args.restrict_includes`` (``--restrict-includes``) confines what a netlist or
    model file reads besides itself (``.include``, a model's ``table``) to its folder tree.
    """

    def __init__(self, args, inputs: Sequence[str] = (), *, folder=None):
        from ..output.files import Outputs

        self.args = args
        self.outputs = Outputs(inputs)
        self._texts: dict[str, str] = {}
        output = getattr(args, "output", None)
        if folder is not None:  # -o names a folder (a report): ``folder`` adopts old ones
            self.main = None
            self.folder = self.outputs.folder(output, option="-o", adopt=folder)
        else:
            self.folder = None
            self.main = self.outputs.file(output if output else "-", option="-o")
        plot = getattr(args, "plot", None)
        self.plot = self.outputs.file(plot, option="--plot") if plot else None

    def reader(self, path: str):
        """An input reader for the file ``path`` and what it reads (its policy: the
        folder tree of ``path`` under ``--restrict-includes``)."""
        from ..inputs import InputReader, PathPolicy

        if getattr(self.args, "restrict_includes", False):
            return InputReader(PathPolicy.confined(path))
        return InputReader()

    def protect(self, reader) -> None:
        """Every file ``reader`` read (a netlist and its includes, a model and its table)
        is an input: no output of this command may be it."""
        for f in reader.files:
            self.outputs.protect(f.path)

    def netlist(self, path: str, *, keep_statements: bool = False, uses: frozenset[str] = frozenset()):
        """The netlist at ``path``, parsed (not empty), its files protected.
        ``keep_statements``: see :func:`~analyzer.circuit.netlist.parse`. ``uses``: which
        of ``"step"``, ``"meas"`` the command runs; the deck's other ones get a note."""
        from ..circuit.netlist import parse_file

        if Path(path).suffix.lower() == ".toml":  # read as a netlist it gives nonsense errors
            stem = Path(path).stem
            raise CliError(f"a model file (TOML), not a netlist: use `analyzer modes {path}` for its "
                           f"natural frequencies, or `analyzer build {path} -o {stem}.cir` for its "
                           "analog netlist", Location(path))
        reader = self.reader(path)
        try:
            circuit = parse_file(path, inputs=reader, keep_statements=keep_statements)
        finally:
            self.protect(reader)  # (an output is refused even when the parse fails)
        if len(circuit) == 0:  # an empty file, a title only, or everything commented out
            raise CliError("the netlist has no elements", Location(path))
        notes = list(circuit.parse_notes)
        command = getattr(self.args, "command", None) or "this command"
        for kind, lines in (("step", circuit.steps), ("meas", circuit.measures)):
            if lines and kind not in uses:
                loc = lines[0].location if kind == "step" else lines[0][0]
                notes.append((loc, f".{kind}: accepted and ignored by {command} "
                                   "(sweep runs .step and .meas, resonances .step)"))
        for loc, text in notes:  # what was accepted and ignored: never silently
            print(one_line(f"{loc or path}: note: {text}", [path]), file=sys.stderr)
        return circuit

    def model(self, path: str):
        """The model file at ``path``, loaded, its files (TOML and CSV table) protected."""
        from ..mechanics.modelfile import load_model

        reader = self.reader(path)
        try:
            model = load_model(path, inputs=reader)
        finally:
            self.protect(reader)
        self._texts[path] = reader.read(path, confine=False).text  # (cached: not read again)
        return model

    def text(self, path: str) -> str:
        """The text of the model file at ``path``, as :meth:`model` read it."""
        return self._texts[path]

    def commit(self, main=None, plot=None, files=None, report=None) -> None:
        """Write every output at once: ``main`` (``-o`` or stdout), ``plot`` (bytes, text,
        chunks, or a callable rendering them) and ``files`` (name -> content, into the
        ``-o`` folder); nothing if any fails. ``report``: text for stdout beside an ``-o``
        file (e.g. ``.meas`` results); when ``main`` is stdout, it goes to stderr after
        the outputs are written."""
        on_stderr = None
        if report:
            if self.main is not None and getattr(self.args, "output", None):
                self.outputs.file("-", option="stdout").set(report)
            else:
                on_stderr = report
        if self.main is not None:
            self.main.set(main if main is not None else b"")
        if self.plot is not None:
            self.plot.set(plot)
        for name, content in (files or {}).items():
            self.folder.add(name, content)
        self.outputs.commit()
        if on_stderr is not None:
            sys.stderr.write(on_stderr)


def load_circuit(io: CommandIO, path: str):
    from ..analysis.topology import check

    circuit = io.netlist(path)
    check(circuit)
    return circuit


def load_solvable(io: CommandIO, path: str, **netlist_options):
    """Parse and check a netlist; returns ``(circuit, reciprocal form or None)``.

    A lossless reciprocal circuit whose real symmetric form builds with triangular
    constraint pivots has a regular pencil (the form certifies it), so only the cheap
    graph checks run for it (floating
    parts, current-source cut-sets, with their messages); every other circuit gets the
    full topology check, matrix rank included.
    """
    circuit = io.netlist(path, **netlist_options)
    return circuit, solvable_form(circuit)


def solvable_form(circuit):
    """Check a circuit (as :func:`load_solvable` does); its reciprocal form or None."""
    from ..analysis.topology import check

    check(circuit, matrix=False)
    form = None
    if circuit.is_lossless():
        from ..analysis.reciprocal import reciprocal_form

        form = reciprocal_form(circuit)
    if form is None or not form.certifies_regular:
        check(circuit)
    return form


def int_at_least(text: str, minimum: int) -> int:
    """An integer argument >= ``minimum`` (argparse's type error otherwise)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"must be at least {minimum}: {text!r}")
    return value


def positive_int(text: str) -> int:
    return int_at_least(text, 1)


def point_count(text: str) -> int:
    """A number of frequency points: 1 .. MAX_POINTS."""
    from ..circuit.frequencies import MAX_POINTS

    value = positive_int(text)
    if value > MAX_POINTS:
        raise argparse.ArgumentTypeError(f"at most {MAX_POINTS} frequency points: {text!r}")
    return value


def frequency(text: str) -> float:
    from ..circuit.netlist import parse_value

    try:
        value = parse_value(text)
    except AnalyzerError as exc:
        raise argparse.ArgumentTypeError(exc.message) from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"frequency must be >= 0: {text!r}")
    return value


def positive_cpm(text: str) -> float:
    """A frequency in cycles per minute: a finite number > 0 (inf, nan, 0 refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive finite number of cpm: {text!r}")
    return value


def add_restrict_includes(parser, what: str) -> None:
    parser.add_argument("--restrict-includes", action="store_true",
                        help=f"read {what} only from the input file's folder tree (for decks "
                             "you did not write); anything else is refused by its path")


#: longest run of non-blank characters a message shows whole (a quoted token is ~85)
MAX_RUN = 100
#: longest message printed (a message listing many names is cut, with its length said)
MAX_MESSAGE = 2000
_RUN_RE = re.compile(r"\S{%d,}" % (MAX_RUN + 1))
_LOCATION_TAIL_RE = re.compile(r"(?::\d+)?:?\Z")


def _is_path(run: str, keep: set[str]) -> bool:
    """``run`` (perhaps ``PATH:LINE:``) is a path the user gave or a file that exists."""
    path = _LOCATION_TAIL_RE.sub("", run)
    if path in keep or run in keep:
        return True
    try:
        return len(path) <= 4096 and os.path.exists(path)
    except (OSError, ValueError):
        return False


def one_line(text: str, keep: Sequence[str] = ()) -> str:
    """``text`` as one bounded line for stderr, whatever input it echoes: control
    characters (newlines included) escaped, every run of more than :data:`MAX_RUN`
    non-blank characters cut like :func:`analyzer.inputs.quote` cuts (``'zzz…'
    (1,000,000 characters)``) unless it is a path (``keep``, or an existing file), and at
    most :data:`MAX_MESSAGE` characters in all. The library's messages quote a token
    when they name one; this is the guarantee for all of them (element names, rests of
    lines, expressions)."""
    if not text.isprintable():
        text = "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)
    if len(text) > MAX_RUN:
        kept = set(keep)

        def cut(m: re.Match) -> str:
            run = m.group()
            return run if _is_path(run, kept) else f"{run[:80]}… ({len(run):,} characters)"

        text = _RUN_RE.sub(cut, text)
    if len(text) > MAX_MESSAGE:
        text = f"{text[:MAX_MESSAGE]}… (a message of {len(text):,} characters, cut)"
    return text


def paths_of(args) -> list[str]:
    """The file names on the command line (inputs and outputs), shown whole in messages."""
    names = [getattr(args, a, None) for a in ("netlist", "model", "compare", "output", "plot")]
    names += list(getattr(args, "models", None) or [])
    return [str(n) for n in names if n]


def located(exc: AnalyzerError, args) -> str:
    """The message, prefixed with the input file when the error names no place itself,
    as one bounded line (:func:`one_line`)."""
    text = str(exc)
    from ..output.files import OutputError

    keep = paths_of(args)
    if exc.location is not None or isinstance(exc, OutputError):
        return one_line(text, keep)
    models = getattr(args, "models", None)
    source = (getattr(args, "model", None) or getattr(args, "netlist", None)
              or (models[0] if models else None))
    # (a command-line error that names no file, "--probe x: ...", is the input's too)
    if source is None or any(text.startswith(f"{p}:") for p in keep):
        return one_line(text, keep)
    return one_line(f"{source}: {text}", keep)
