"""Reading netlist files into logical lines: continuations, comments, ``.include``,
``.control`` blocks and ``.end``."""
from __future__ import annotations

import os

from ...errors import Location, NetlistError
from ...inputs import InputError, InputReader, quote
from .lexer import _RESERVED_RE, _SPECIAL_RE, _iter_lines, _Line, _strip_comment, _tokenize

#: deepest nesting of ``.include`` files, of ``.subckt`` definitions and of
#: subcircuit instances (``X`` inside ``X``): far beyond any real deck, and an
#: error message rather than Python's recursion limit
MAX_NESTING = 50
#: most logical lines (comments dropped, continuations joined) after expanding
#: ``.include``; a file included again costs its lines again, though it is read once.
#: The parse keeps about 400 bytes per line.
MAX_LINES = 5_000_000


#: a comment line ``* analyzer: ...`` is machine-readable data about the deck (the
#: scalings ``analyzer build`` used): kept, as ``Circuit.notes``
NOTE_PREFIX = "analyzer:"


#: .control commands that neither change the circuit nor run an analysis of their own
_CONTROL_HARMLESS = frozenset({
    "run", "print", "plot", "asciiplot", "wrdata", "write", "echo", "set", "unset",
    "setplot", "display", "listing", "destroy", "quit", "exit", "rusage", "version",
    "let", "meas", "measure",  # vectors computed from the results, not the circuit
})


def _check_control(line: str, loc: Location) -> None:
    """A ``.control`` line must be a harmless command: ``alter``, ``reset``, loops, analyses
    (``ac``, ``op``), ``source`` ... change what ngspice computes, and are refused rather
    than silently ignored."""
    word = line.split(None, 1)[0].lower()
    if word.startswith("*") or word in _CONTROL_HARMLESS:
        return
    shown = word if word.isprintable() else repr(word)
    raise NetlistError(
        f".control command {shown!r} is not supported: it changes the circuit or runs "
        "its own analysis in ngspice, and would be ignored here (apply the change in "
        "the netlist, or remove it)", loc)


class _Reader:
    """Reads files into logical lines, expanding ``.include`` and dropping
    comments (keeping ``* analyzer:`` notes) and ``.control`` blocks."""

    def __init__(self, inputs: InputReader | None = None, max_lines: int = MAX_LINES) -> None:
        self.lines: list[_Line] = []
        self.notes: list[str] = []
        #: reads the included files: regular files only, size caps, the path policy
        #: (``--restrict-includes``); its ``files`` list every file read
        self.inputs = inputs if inputs is not None else InputReader()
        self.max_lines = max_lines
        #: real path -> the logical lines of that file, its own includes expanded: an
        #: include "diamond" (each file including the next twice) reads each file once
        #: and costs only the lines it adds
        self.cache: dict[str, list[_Line]] = {}

    def read(self, text: str, filename: str | None, *, has_title: bool,
             stack: tuple[str, ...]) -> str:
        title = ""
        current: str | None = None  # text of the logical line being continued ...
        current_no = 0  # ... and its first physical line
        control: Location | None = None  # inside .control, started here

        for lineno, raw in enumerate(_iter_lines(text), start=1):
            if has_title and lineno == 1:
                title = raw.strip()
                continue
            if ";" in raw or "$" in raw:
                raw = _strip_comment(raw)
            stripped = raw.strip()
            # only a line starting with "." can be .end / .control / .endc (or .include)
            lead = stripped[:1]
            if control is not None:
                if lead == "." and stripped.split(None, 1)[0].lower() == ".endc":
                    control = None
                elif lead and lead != "*":
                    _check_control(stripped, Location(filename, lineno))
                continue
            if not lead or lead == "*":
                if lead and stripped[1:].lstrip().startswith(NOTE_PREFIX):
                    self.notes.append(stripped[1:].strip())
                continue
            if lead == "+":
                if current is None:
                    raise NetlistError("continuation line '+' with no line to continue",
                                       Location(filename, lineno))
                current += " " + stripped[1:]
                continue
            if current is not None:
                self._logical(current, Location(filename, current_no), filename, stack)
                current = None
            if lead == ".":
                first = stripped.split(None, 1)[0].lower()
                if first == ".end":
                    return title
                if first == ".control":
                    control = Location(filename, lineno)
                    continue
                if first == ".endc":
                    raise NetlistError(".endc without .control", Location(filename, lineno))
            current, current_no = stripped, lineno
        if current is not None:
            self._logical(current, Location(filename, current_no), filename, stack)
        if control is not None:
            raise NetlistError(".control block without .endc", control)
        return title

    def _logical(self, text: str, loc: Location, filename: str | None, stack: tuple[str, ...]) -> None:
        if len(self.lines) >= self.max_lines:
            raise NetlistError(f"the netlist has more than {self.max_lines:,} lines (with its included "
                               "files); the limit is MAX_LINES", loc)
        if text[0] == ".":
            words = text.split(None, 1)
            head = words[0].lower()
            if head in (".include", ".inc"):  # before tokenizing: paths are raw text
                self._include(_Line(text, loc), words[1].strip() if len(words) > 1 else "",
                              filename, stack)
                return
            if head == ".lib":
                self._library(_Line(text, loc), text.split()[1:], filename, stack)
                return
            if head == ".endl":
                raise NetlistError(".endl outside a .lib section", loc)
        if _RESERVED_RE.search(text) is None:
            words = text.split()
            safe = text.isprintable() or all(w.isprintable() for w in words)
            self.lines.append(_Line(text, loc, None, words, safe))
        elif _SPECIAL_RE.search(text) is None:
            self.lines.append(_Line(text, loc, None, text.split()))
        else:
            toks = _tokenize(text, loc)
            if not toks:  # only separators (commas): a blank line
                return
            line = _Line(text, loc, toks)
            # "R1 a b {expr}": the fast path takes an expression value too
            if len(toks) > 1 and toks[-1].kind == "expr":
                words = [t.text for t in toks]
                if all(t.kind == "word" and _RESERVED_RE.search(t.text) is None and t.text.isprintable()
                       for t in toks[:-1]):
                    line.words, line.safe, line.expr = words, True, True
            self.lines.append(line)

    def _library(self, line: _Line, args: list[str], filename: str | None, stack: tuple[str, ...]) -> None:
        """``.lib FILE SECTION``: the lines of FILE between ``.lib SECTION`` and ``.endl``,
        read as an included file (relative to the file naming it, as ngspice; their own
        ``.lib`` calls nested; the file's other lines are skipped, its line numbers kept)."""
        if len(args) != 2:
            what = ("a section definition outside a library file" if len(args) == 1
                    else "expected '.lib FILE SECTION'")
            raise NetlistError(f".lib: {what} (ngspice reads '.lib FILE SECTION', the lines between "
                               "'.lib SECTION' and '.endl' in FILE)", line.loc)
        arg, section = args
        if len(arg) >= 2 and arg[0] == arg[-1] and arg[0] in "\"'":
            arg = arg[1:-1]
        base = os.path.dirname(filename) if filename else ""
        shown = os.path.normpath(os.path.join(base, os.path.expanduser(arg)))
        key = f"{os.path.realpath(shown)} [{section.lower()}]"
        if len(stack) > MAX_NESTING:
            raise NetlistError(f".lib: files nested more than {MAX_NESTING} deep", line.loc)
        if key in stack:
            chain = " -> ".join([*(os.path.basename(s) for s in stack), os.path.basename(key)])
            raise NetlistError(f".lib cycle: {chain}", line.loc)
        try:
            text = self.inputs.read(shown, what=f".lib {quote(arg)}", location=line.loc).text
        except InputError as exc:
            raise NetlistError(exc.message, exc.location) from None
        body = library_section(text, section)
        if body is None:
            raise NetlistError(f".lib {quote(arg)}: no section {section!r} ('.lib {section}' ... '.endl')",
                               line.loc)
        self.read(body, shown, has_title=False, stack=stack + (key,))

    def _include(self, line: _Line, arg: str, filename: str | None, stack: tuple[str, ...]) -> None:
        if len(arg) >= 2 and arg[0] == arg[-1] and arg[0] in "\"'":
            arg = arg[1:-1]
        if not arg:
            raise NetlistError(".include needs a file name", line.loc)
        base = os.path.dirname(filename) if filename else ""
        shown = os.path.normpath(os.path.join(base, os.path.expanduser(arg)))
        key = os.path.realpath(shown)
        if len(stack) > MAX_NESTING:
            raise NetlistError(f".include: files nested more than {MAX_NESTING} deep", line.loc)
        if key in stack:
            chain = " -> ".join([*(os.path.basename(s) for s in stack), os.path.basename(key)])
            raise NetlistError(f".include cycle: {chain}", line.loc)
        cached = self.cache.get(key)
        if cached is not None:
            if len(self.lines) + len(cached) > self.max_lines:
                raise NetlistError(f".include {quote(arg)}: the netlist has more than {self.max_lines:,} "
                                   "lines with its included files (a file included many times?); "
                                   "the limit is MAX_LINES", line.loc)
            self.lines.extend(cached)
            return
        # a regular file of at most MAX_INPUT_BYTES, read without blocking (no FIFO,
        # no /dev/zero), within the command's path policy (--restrict-includes)
        try:
            text = self.inputs.read(shown, what=f".include {quote(arg)}", location=line.loc).text
        except InputError as exc:
            raise NetlistError(exc.message, exc.location) from None
        start = len(self.lines)
        self.read(text, shown, has_title=False, stack=stack + (key,))
        self.cache[key] = self.lines[start:]


def library_section(text: str, section: str) -> str | None:
    """The lines of library ``text`` between ``.lib SECTION`` and the next ``.endl``
    (case-insensitive), every other line blanked so that line numbers stay those of the
    file; None when the file has no such section."""
    out: list[str] = []
    inside = found = False
    want = section.lower()
    for raw in _iter_lines(text):
        words = raw.split()
        head = words[0].lower() if words else ""
        if not inside and head == ".lib" and len(words) == 2 and words[1].lower() == want and not found:
            inside = found = True
            out.append("")
        elif inside and head == ".endl":
            inside = False
            out.append("")
        else:
            out.append(raw if inside else "")
    return "\n".join(out) + "\n" if found else None
