"""SPICE-dialect netlist parser and writer.

:func:`parse` turns netlist text into a flat :class:`~analyzer.circuit.Circuit`;
:func:`write` turns a circuit back into text that :func:`parse` reads as an equal
circuit. Every error is a :class:`~analyzer.errors.NetlistError` carrying the
``Location(file, line)`` of the offending logical line (for a ``+``-continued
line, its first physical line; for an included file, that file's name).

Dialect (standard SPICE unless marked *ours*):

* The first line is the title. ``*`` starts a comment line; ``;`` and ``$``
  followed by a blank (or at the end of a line) start an end-of-line comment.
  ``+`` continues the previous line (comment and blank lines may sit between).
  Names, nodes and keywords are case-insensitive; ground is ``0`` or ``gnd``.
  ``.end`` stops reading (in an included file it ends that file only).
* Numbers take the scale suffixes ``f p n u m k meg g t mil`` (and ``µ``);
  letters after the suffix are a unit and ignored: ``0.183uF``, ``1kohm``,
  ``9.099H``. As in every SPICE, ``m`` is milli, ``meg`` mega, and a bare ``F``
  is femto: ``1e-6F`` is 1e-21, not a microfarad.
* ``.param a=1 b={2*a}``: later parameters may use earlier ones; a bare value
  (``b=2*a``) is an expression too. Element values are numbers or ``{expr}``
  (also ``'expr'``). All ``.param`` lines of a (sub)circuit are evaluated, in
  order, before its elements, so an element may use a parameter defined below
  it. See :mod:`analyzer.expr` for the expression language.
* Elements: ``R L C`` (``name n1 n2 value``), ``K`` (``Kname L1 L2 k``),
  ``V``/``I`` (``name n+ n- [[DC] v] [AC [mag [phase_deg]]]``; ``AC`` without a
  magnitude means 1; transient specs ``SIN(...) PULSE(...) EXP(...) PWL(...)
  SFFM(...) AM(...)`` are accepted and ignored, since only DC and AC values
  matter here), ``E``/``G`` (``name n+ n- nc+ nc- gain``), ``F``/``H``
  (``name n+ n- Vsense gain``). Trailing tokens SPICE would accept for other
  analyses (``ic=``, ``m=``, ``tc=``) are rejected rather than silently dropped.
* *ours*: the ideal transformer ``Nname p+ p- s+ s- ratio`` (or ``ratio=r``),
  V(p+,p-) = ratio·V(s+,s-), lossless. :func:`analyzer.spice.export_ngspice`
  expands it for ngspice.
* Non-linear or distributed elements (``D Q M J Z B S W A T O U Y P``) and
  unknown letters are errors naming the element and line.
* ``.subckt name ports... [params:] [p=v ...]`` / ``.ends [name]`` and
  ``Xname nodes... subname [params:] [p=v ...]``, nested definitions (local to
  the enclosing subcircuit) and nested instances, flattened at parse time with
  ngspice's names: element ``Cm0`` in instance ``X1`` becomes ``C.X1.Cm0``
  (nested: ``C.X1.X2.Cm0``), internal node ``n`` becomes ``x1.n``; ground stays
  global. K/F/H references to elements of the same subcircuit body are renamed
  alongside; a reference to a name not defined in the body is left unchanged
  (i.e. it names a top-level element). A subcircuit sees the parameters visible
  at its ``X`` line, then its defaults (overridden by the instance's ``p=v``),
  then its own ``.param`` lines.
* ``.include path`` / ``.inc`` (quotes optional) is relative to the including
  file's directory (the working directory for text without a file name);
  include cycles are errors.
* ``.ac lin|dec|oct N fstart fstop`` becomes ``circuit.ac``; only one per deck.
* ``.title text`` replaces the title.
* Ignored silently (ngspice decks carry them, they do not change the circuit):
  ``.control ... .endc`` blocks, ``.op .tran .dc .print .plot .probe .save
  .options .option .opt .temp .meas .measure .model .ic .nodeset .width .four``.
  Any other dot-command is an error.
"""
from __future__ import annotations

import gc
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

from .circuit import (
    AcSpec, CCCS, CCVS, Capacitor, Circuit, Coupling, CurrentSource, Element,
    IdealTransformer, Inductor, Resistor, VCCS, VCVS, VoltageSource, ac_point_count, canonical_node,
)
from .errors import Location, NetlistError
from .expr import RESERVED_NAMES, evaluate_lower, parse_number, plain_float

__all__ = ["parse", "parse_file", "parse_value", "write"]

#: deepest nesting of ``.include`` files, of ``.subckt`` definitions and of
#: subcircuit instances (``X`` inside ``X``): far beyond any real deck, and an
#: error message rather than Python's recursion limit
MAX_NESTING = 50

def parse_value(token: str) -> float:
    """Value of a SPICE number such as ``0.183uF``, ``10Meg``, ``-2.5e3``, ``1mil``.

    Scale suffixes (case-insensitive): ``t``=1e12, ``g``=1e9, ``meg``=1e6,
    ``k``=1e3, ``m``=1e-3, ``u`` (or ``µ``)=1e-6, ``n``=1e-9, ``p``=1e-12,
    ``f``=1e-15, ``mil``=25.4e-6. Letters after the suffix are ignored (units).
    The result is in the base unit of whatever the number means (ohm, farad, ...).
    """
    value = plain_float(token)  # the common case, exactly as the grammar below reads it
    if value is not None:
        return value
    text = token.strip()
    sign = 1.0
    if text[:1] in ("+", "-"):
        sign = -1.0 if text[0] == "-" else 1.0
        text = text[1:]
    parsed = parse_number(text) if text else None
    if parsed is None or parsed[1] != len(text):
        raise NetlistError(f"invalid number {token!r}")
    if not math.isfinite(parsed[0]):
        raise NetlistError(f"number out of range {token!r}")
    return sign * parsed[0]


# ---------------------------------------------------------------------------
# stage 1: physical lines -> logical lines (comments, continuations, includes)


class _Tok:
    """One token of a logical line (immutable by convention)."""

    __slots__ = ("text", "kind", "col")

    def __init__(self, text: str, kind: str, col: int) -> None:
        self.text = text  # for "expr": the expression without its braces/quotes
        self.kind = kind  # "word", "expr" or "="
        self.col = col  # 0-based offset in the logical line text

    def __repr__(self) -> str:
        return f"_Tok({self.text!r}, {self.kind!r}, {self.col!r})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, _Tok):
            return NotImplemented
        return (self.text, self.kind, self.col) == (other.text, other.kind, other.col)

    def __hash__(self) -> int:
        return hash((self.text, self.kind, self.col))


class _Line:
    """A logical line. A *plain* line (no ``= , { ' (``: the common element line)
    keeps its blank-separated ``words`` and builds its tokens only when asked;
    any other line is tokenized when read (so that its syntax errors come in
    reading order)."""

    __slots__ = ("text", "loc", "words", "safe", "expr", "_toks", "_head")

    def __init__(self, text: str, loc: Location, toks: list[_Tok] | None = None,
                 words: list[str] | None = None, safe: bool = False) -> None:
        self.text = text
        self.loc = loc
        self.words = words  # plain line: text.split(), else None
        #: the words are all names _check_name accepts (no reserved or control characters),
        #: but for the last one when ``expr``: a line whose tokens are words and a last
        #: ``{expr}`` (which ``words`` has without its braces)
        self.safe = safe
        self.expr = False
        self._toks = toks
        self._head = words[0].lower() if words else (toks[0].text.lower() if toks else None)

    @property
    def toks(self) -> list[_Tok]:
        toks = self._toks
        if toks is None:  # a plain line: blank-separated words only
            toks = self._toks = [_Tok(m.group(), "word", m.start()) for m in _WORD_RE.finditer(self.text)]
        return toks

    @property
    def head(self) -> str:
        head = self._head
        if head is None:
            head = self._head = self.toks[0].text.lower()
        return head

    def rest_after(self, tok: _Tok) -> str:
        return self.text[tok.col:].strip()


_EOL_COMMENT_RE = re.compile(r";|\$(?=\s|$)")


def _strip_comment(raw: str) -> str:
    m = _EOL_COMMENT_RE.search(raw)
    return raw[: m.start()] if m else raw


_SPECIAL_RE = re.compile(r"[=,{'(]")
_WORD_RE = re.compile(r"\S+")
#: a line without any of these is plain (_SPECIAL_RE) and its words are names that
#: _check_name accepts, as long as they are printable ("$" is excluded for simplicity)
_RESERVED_RE = re.compile(r"[=,{'()}\";$]")


def _tokenize(text: str, loc: Location) -> list[_Tok]:
    """Split a logical line: blanks and commas separate, ``=`` is its own token,
    ``{...}`` / ``'...'`` are expressions, and a word keeps a ``(...)`` group
    attached (``SIN(0 1 1k)`` is one token)."""
    if not _SPECIAL_RE.search(text):  # the common line: blank-separated words only
        return [_Tok(m.group(), "word", m.start()) for m in _WORD_RE.finditer(text)]
    toks: list[_Tok] = []
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if ch.isspace() or ch == ",":
            i += 1
        elif ch == "=":
            toks.append(_Tok("=", "=", i))
            i += 1
        elif ch == "{":
            j = text.find("}", i + 1)
            if j > 0 and text.find("{", i + 1, j) < 0:  # not nested: the first "}" closes it
                toks.append(_Tok(text[i + 1 : j].strip(), "expr", i))
                i = j + 1
                continue
            depth, j = 0, i
            while j < n:
                if text[j] == "{":
                    depth += 1
                elif text[j] == "}":
                    depth -= 1
                    if depth == 0:
                        break
                j += 1
            if j >= n:
                raise NetlistError(f"unterminated '{{' in {text[i:]!r}", loc)
            toks.append(_Tok(text[i + 1 : j].strip(), "expr", i))
            i = j + 1
        elif ch == "'":
            j = text.find("'", i + 1)
            if j < 0:
                raise NetlistError(f"unterminated quote in {text[i:]!r}", loc)
            toks.append(_Tok(text[i + 1 : j].strip(), "expr", i))
            i = j + 1
        else:
            m = _WORD_STOP_RE.search(text, i)
            if m is None or text[m.start()] != "(":  # no "(" group: the word ends at the stop
                j = m.start() if m is not None else n
                toks.append(_Tok(text[i:j], "word", i))
                i = j
                continue
            j, depth = i, 0
            while j < n:
                c = text[j]
                if c == "(":
                    depth += 1
                elif c == ")" and depth:
                    depth -= 1
                elif depth == 0 and (c.isspace() or c in ",={'"):
                    break
                j += 1
            if depth:
                raise NetlistError(f"unbalanced '(' in {text[i:]!r}", loc)
            toks.append(_Tok(text[i:j], "word", i))
            i = j
    return toks


_WORD_STOP_RE = re.compile(r"[\s,={'(]")  # what ends a word outside "(...)", and "("


_NEWLINE_RE = re.compile(r"\r\n|\r|\n")


def _lines(text: str) -> list[str]:
    """Physical lines, split at line feeds and carriage returns only, as an editor
    numbers them. (``str.splitlines`` also splits at form feeds, NEL, U+2028 …, which
    would shift every later line number and cut a line in two.)"""
    lines = _NEWLINE_RE.split(text)
    if lines and lines[-1] == "":
        lines.pop()
    return lines


class _Reader:
    """Reads files into logical lines, expanding ``.include`` and dropping
    comments and ``.control`` blocks."""

    def __init__(self) -> None:
        self.lines: list[_Line] = []

    def read(self, text: str, filename: str | None, *, has_title: bool,
             stack: tuple[str, ...]) -> str:
        title = ""
        current: str | None = None  # text of the logical line being continued ...
        current_no = 0  # ... and its first physical line
        control: Location | None = None  # inside .control, started here

        for lineno, raw in enumerate(_lines(text), start=1):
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
                continue
            if not lead or lead == "*":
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
        if text[0] == ".":
            words = text.split(None, 1)
            if words[0].lower() in (".include", ".inc"):  # before tokenizing: paths are raw text
                self._include(_Line(text, loc), words[1].strip() if len(words) > 1 else "",
                              filename, stack)
                return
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
        try:
            text = Path(shown).read_text(encoding="utf-8-sig")
        except OSError as exc:
            raise NetlistError(f".include: cannot read {shown!r}: {exc.strerror or exc}", line.loc) from None
        except UnicodeDecodeError as exc:
            raise NetlistError(f".include: {shown!r} is not UTF-8 text: {exc}", line.loc) from None
        self.read(text, shown, has_title=False, stack=stack + (key,))


# ---------------------------------------------------------------------------
# stage 2: subcircuit structure


@dataclass(eq=False)
class _Block:
    """Statements of the top level or of one subcircuit body, with the
    subcircuits defined directly in it (lexical scope for nested definitions)."""

    lines: list[_Line]
    defs: dict[str, "_Subckt"]
    parent: "_Block | None"

    def lookup(self, name: str) -> "_Subckt | None":
        block: _Block | None = self
        while block is not None:
            if name in block.defs:
                return block.defs[name]
            block = block.parent
        return None


@dataclass(eq=False)  # compared by identity (recursion check)
class _Subckt:
    name: str
    ports: list[str]
    defaults: list[tuple[str, _Tok]]
    loc: Location
    body: _Block | None = None
    local: frozenset[str] | None = None  # lower-case element names of body (cached)


def _collect(lines: list[_Line], i: int, parent: _Block | None,
             opener: _Subckt | None, depth: int = 0) -> tuple[_Block, int]:
    block = _Block([], {}, parent)
    while i < len(lines):
        line = lines[i]
        head = line.head
        if head == ".subckt":
            sub = _subckt_header(line)
            if depth >= MAX_NESTING:
                raise NetlistError(
                    f".subckt {sub.name}: definitions nested more than {MAX_NESTING} deep", line.loc)
            sub.body, i = _collect(lines, i + 1, block, sub, depth + 1)
            key = sub.name.lower()
            if key in block.defs:
                raise NetlistError(
                    f"subckt {sub.name!r} defined twice (first at {block.defs[key].loc})", line.loc)
            block.defs[key] = sub
            continue
        if head == ".ends":
            if opener is None:
                raise NetlistError(".ends without .subckt", line.loc)
            if len(line.toks) > 1 and line.toks[1].text.lower() != opener.name.lower():
                raise NetlistError(
                    f".ends {line.toks[1].text} does not match .subckt {opener.name} (at {opener.loc})",
                    line.loc)
            return block, i + 1
        block.lines.append(line)
        i += 1
    if opener is not None:
        raise NetlistError(f".subckt {opener.name}: missing .ends", opener.loc)
    return block, i


def _split_params(line: _Line, toks: list[_Tok], what: str) -> tuple[list[_Tok], list[tuple[str, _Tok]]]:
    """Split ``a b c [params:] x=1 y={..}`` into positional words and pairs."""
    pos: list[_Tok] = []
    pairs: list[tuple[str, _Tok]] = []
    k = 0
    while k < len(toks):
        t = toks[k]
        if t.kind == "word" and t.text.lower() == "params:":
            k += 1
            break
        if k + 1 < len(toks) and toks[k + 1].kind == "=":
            break
        if t.kind != "word":
            raise NetlistError(f"{what}: unexpected {line.rest_after(t)!r}", line.loc)
        pos.append(t)
        k += 1
    while k < len(toks):
        name = toks[k]
        if (name.kind != "word" or k + 2 >= len(toks) or toks[k + 1].kind != "="
                or toks[k + 2].kind == "="):
            raise NetlistError(f"{what}: expected name=value, got {line.rest_after(name)!r}", line.loc)
        pairs.append((_param_name(name.text, line, what), toks[k + 2]))
        k += 3
    return pos, pairs


_IDENT_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def _param_name(text: str, line: _Line, what: str) -> str:
    if not _IDENT_RE.match(text):
        raise NetlistError(f"{what}: invalid parameter name {text!r}", line.loc)
    key = text.lower()
    if key in RESERVED_NAMES:
        raise NetlistError(f"{what}: {text!r} is a built-in constant and cannot be redefined", line.loc)
    return key


def _subckt_header(line: _Line) -> _Subckt:
    pos, defaults = _split_params(line, line.toks[1:], ".subckt")
    if not pos:
        raise NetlistError(".subckt needs a name", line.loc)
    name, ports = pos[0].text, [canonical_node(t.text) for t in pos[1:]]
    seen: set[str] = set()
    for p in ports:
        if p == "0":
            raise NetlistError(f".subckt {name}: ground cannot be a port", line.loc)
        if p in seen:
            raise NetlistError(f".subckt {name}: port {p!r} listed twice", line.loc)
        seen.add(p)
    return _Subckt(name, ports, defaults, line.loc)


# ---------------------------------------------------------------------------
# stage 3: flatten into a Circuit

#: what a name may not contain: blanks and the characters the syntax reserves
#: (the writer refuses them, so a parsed circuit always writes back)
_SAFE_NAME_RE = re.compile(r"(?:[^\s=(){},;'\"$]|\$(?!\Z))+\Z")  # "a$b" is a name, "a$ " a comment


def _check_name(text: str, what: str, line: "_Line", elem: str) -> None:
    if not _SAFE_NAME_RE.match(text) or not text.isprintable():
        prefix = "" if text == elem else f"{elem}: "
        raise NetlistError(f"{prefix}invalid {what} {text!r} (names may not contain blanks, "
                           f"control characters or = ( ) {{ }} , ; ' \")", line.loc)


@dataclass
class _Ctx:
    block: _Block
    path: str  # instance path ("X1.X2"), "" at the top level
    ports: dict[str, str]  # local port node -> caller's node
    env: dict[str, float]
    stack: tuple[_Subckt, ...] = ()
    local: frozenset[str] = frozenset()  # lower-case element names of this body

    def __post_init__(self) -> None:
        self.prefix = f"{self.path.lower()}." if self.path else ""  # of internal nodes

    def node(self, tok: _Tok, line: _Line, elem: str) -> str:
        if tok.kind != "word":
            raise NetlistError(f"{elem}: expected a node name, got {line.rest_after(tok)!r}", line.loc)
        n = canonical_node(tok.text)
        if n == "0":
            return n
        _check_name(tok.text, "node name", line, elem)
        if n in self.ports:
            return self.ports[n]
        return self.prefix + n if self.path else n

    def plain_node(self, word: str) -> str:
        """:meth:`node` of a word of a safe plain line (nothing to check)."""
        n = word.lower()  # (a word has no blanks to strip)
        if n == "0" or n == "gnd":
            return "0"
        ports = self.ports
        if n in ports:
            return ports[n]
        return self.prefix + n if self.path else n

    def name(self, local_name: str) -> str:
        return f"{local_name[0]}.{self.path}.{local_name}" if self.path else local_name

    def ref(self, local_name: str) -> str:
        """Name of an element referenced by K/F/H (renamed if defined in this body)."""
        return self.name(local_name) if local_name.lower() in self.local else local_name


_IGNORED_DOT = frozenset({
    ".op", ".tran", ".dc", ".print", ".plot", ".probe", ".save", ".options", ".option",
    ".opt", ".temp", ".meas", ".measure", ".model", ".ic", ".nodeset", ".width", ".four",
})

_NONLINEAR = {
    "D": "diode", "Q": "bipolar transistor", "M": "MOSFET", "J": "JFET", "Z": "MESFET",
    "B": "behavioural source", "S": "voltage-controlled switch",
    "W": "current-controlled switch", "A": "XSPICE code model",
}
_DISTRIBUTED = {
    "T": "lossless transmission line", "O": "lossy transmission line",
    "U": "uniform RC line", "Y": "transmission line", "P": "coupled multiconductor line",
}

_TRANSIENT_RE = re.compile(r"(sin|pulse|exp|pwl|sffm|am)\s*(\(.*\))?\Z", re.IGNORECASE)


class _Builder:
    def __init__(self, circuit: Circuit):
        self.circuit = circuit
        self.ac_loc: Location | None = None
        self.instances: dict[str, Location] = {}  # lower-case instance path -> X line

    # -- values ----------------------------------------------------------------
    def value(self, tok: _Tok, line: _Line, ctx: _Ctx, what: str) -> float:
        """Element value: a SPICE number or a braced expression."""
        if tok.kind == "expr":
            try:
                return evaluate_lower(tok.text, ctx.env)
            except NetlistError as exc:
                raise NetlistError(f"{what}: {exc.message}", line.loc) from None
        if tok.kind == "word":
            try:
                return parse_value(tok.text)
            except NetlistError as exc:
                if exc.message.startswith("number out of range"):
                    raise NetlistError(f"{what}: {exc.message}", line.loc) from None
                hint = f" (use {{{tok.text}}} for a parameter)" if _IDENT_RE.match(tok.text) else ""
                raise NetlistError(
                    f"{what}: expected a number or {{expression}}, got {tok.text!r}{hint}", line.loc
                ) from None
        raise NetlistError(f"{what}: expected a value, got {line.rest_after(tok)!r}", line.loc)

    def param_value(self, tok: _Tok, line: _Line, env: Mapping[str, float], what: str) -> float:
        """Parameter assignment value: braced or bare expression."""
        if tok.kind not in ("expr", "word"):
            raise NetlistError(f"{what}: expected a value, got {line.rest_after(tok)!r}", line.loc)
        try:
            return evaluate_lower(tok.text, env)  # (parameter names are lower-case)
        except NetlistError as exc:
            raise NetlistError(f"{what}: {exc.message}", line.loc) from None

    def is_value(self, tok: _Tok) -> bool:
        if tok.kind == "expr":
            return True
        if tok.kind != "word":
            return False
        try:
            parse_value(tok.text)
            return True
        except NetlistError:
            return False

    # -- blocks -------------------------------------------------------------------
    def expand(self, ctx: _Ctx) -> None:
        lines = ctx.block.lines
        for line in lines:
            if line.head == ".param":
                try:
                    self.param_line(line, ctx)
                except NetlistError as exc:
                    _locate(exc, line)
        statement = self.statement
        for line in lines:
            try:
                statement(line, ctx)
            except NetlistError as exc:
                _locate(exc, line)

    def param_line(self, line: _Line, ctx: _Ctx) -> None:
        pos, pairs = _split_params(line, line.toks[1:], ".param")
        if pos:
            raise NetlistError(f".param: expected name=value, got {line.rest_after(pos[0])!r}", line.loc)
        if not pairs:
            raise NetlistError(".param: expected name=value", line.loc)
        for name, tok in pairs:
            ctx.env[name] = self.param_value(tok, line, ctx.env, f".param {name}")

    def statement(self, line: _Line, ctx: _Ctx) -> None:
        words = line.words
        if line.safe and words[0][0] != ".":  # type: ignore[index]  # safe => plain
            fast = _PLAIN_ELEMENTS.get(words[0][0].upper())  # type: ignore[index]
            if fast is not None and fast[0](self, fast[1], line, ctx, words):
                return
        if line.toks[0].kind != "word":
            raise NetlistError(f"expected an element or dot-command, got {line.text!r}", line.loc)
        if line.head.startswith("."):
            self.dot(line, ctx)
            return
        name = line.toks[0].text
        letter = name[0].upper()
        handler = _ELEMENTS.get(letter)
        if handler is not None:
            _check_name(name, "element name", line, name)
        if handler is None:
            if not name.isprintable():  # keep control characters out of the message
                raise NetlistError(f"unknown element {name!r}", line.loc)
            if letter in _NONLINEAR:
                raise NetlistError(
                    f"{name}: {_NONLINEAR[letter]} ({letter}) elements are non-linear "
                    "and not supported in AC analysis", line.loc)
            if letter in _DISTRIBUTED:
                raise NetlistError(
                    f"{name}: {_DISTRIBUTED[letter]} ({letter}) elements are not supported "
                    "(only lumped linear elements are)", line.loc)
            raise NetlistError(f"{name}: unknown element type {letter!r}", line.loc)
        handler(self, line, ctx, name, line.toks[1:])

    # -- plain-line fast path ---------------------------------------------------------
    # For a safe plain line (blank-separated words whose names need no checks) these
    # build the element straight from the words. They return False, having changed
    # nothing, whenever the line is anything but well-formed; the general handler
    # then parses it again and gives the error message. When they return True the
    # element is the one the general handler would have added.

    @staticmethod
    def plain_value(line: _Line, ctx: _Ctx, text: str) -> float | None:
        """:meth:`value` of the last word, None where that is an error."""
        try:
            return evaluate_lower(text, ctx.env) if line.expr else parse_value(text)
        except NetlistError:
            return None

    def plain_two_terminal(self, cls: type, line: _Line, ctx: _Ctx, words: list[str]) -> bool:
        # R, C, L
        if len(words) != 4:
            return False
        v = self.plain_value(line, ctx, words[3])
        if v is None:
            return False
        node = ctx.plain_node
        self.circuit.add(cls(ctx.name(words[0]) if ctx.path else words[0], node(words[1]), node(words[2]),
                             v, location=line.loc))
        return True

    def plain_four_node(self, cls: type, line: _Line, ctx: _Ctx, words: list[str]) -> bool:
        # N (its "ratio=" form is not plain), and E/G through plain_vc
        if len(words) != 6:
            return False
        v = self.plain_value(line, ctx, words[5])
        if v is None:
            return False
        node = ctx.plain_node
        self.circuit.add(cls(ctx.name(words[0]) if ctx.path else words[0], node(words[1]), node(words[2]),
                             node(words[3]), node(words[4]), v, location=line.loc))
        return True

    def plain_vc(self, cls: type, line: _Line, ctx: _Ctx, words: list[str]) -> bool:
        # E, G
        return not _nonlinear_word(words[3:4]) and self.plain_four_node(cls, line, ctx, words)

    def plain_cc(self, cls: type, line: _Line, ctx: _Ctx, words: list[str]) -> bool:
        # F, H
        if len(words) != 5 or _nonlinear_word(words[3:4]):
            return False
        g = self.plain_value(line, ctx, words[4])
        if g is None:
            return False
        self.circuit.add(cls(ctx.name(words[0]), ctx.plain_node(words[1]), ctx.plain_node(words[2]),
                             ctx.ref(words[3]), g, location=line.loc))
        return True

    def plain_coupling(self, cls: type, line: _Line, ctx: _Ctx, words: list[str]) -> bool:
        # K
        if len(words) != 4:
            return False
        k = self.plain_value(line, ctx, words[3])
        if k is None:
            return False
        self.circuit.add(cls(ctx.name(words[0]), ctx.ref(words[1]), ctx.ref(words[2]), k,
                             location=line.loc))
        return True

    def dot(self, line: _Line, ctx: _Ctx) -> None:
        head = line.head
        if head == ".param" or head in _IGNORED_DOT:
            return
        if head == ".ac":
            if ctx.path:
                raise NetlistError(".ac inside a .subckt", line.loc)
            self.ac_line(line, ctx)
        elif head == ".title":
            if ctx.path:
                raise NetlistError(".title inside a .subckt", line.loc)
            self.circuit.title = line.text[len(line.toks[0].text):].strip()
        elif head == ".lib":
            raise NetlistError(".lib is not supported (use .include)", line.loc)
        else:
            word = line.toks[0].text
            raise NetlistError(f"unsupported dot-command {word if word.isprintable() else repr(word)}",
                               line.loc)

    def ac_line(self, line: _Line, ctx: _Ctx) -> None:
        args = line.toks[1:]
        usage = ".ac: expected '.ac lin|dec|oct points fstart fstop'"
        if len(args) != 4 or args[0].kind != "word":
            raise NetlistError(usage, line.loc)
        spacing = args[0].text.lower()
        if spacing not in ("lin", "dec", "oct"):
            raise NetlistError(f".ac: spacing must be lin, dec or oct, got {args[0].text!r}", line.loc)
        n = self.value(args[1], line, ctx, ".ac points")
        f1 = self.value(args[2], line, ctx, ".ac fstart")
        f2 = self.value(args[3], line, ctx, ".ac fstop")
        if n != int(n) or n < 1:
            raise NetlistError(f".ac: number of points must be an integer >= 1, got {n!r}", line.loc)
        if spacing == "lin" and f1 < 0:
            raise NetlistError(f".ac: fstart must be >= 0 Hz, got {f1!r}", line.loc)
        if spacing != "lin" and f1 <= 0:
            raise NetlistError(f".ac {spacing}: fstart must be > 0 Hz, got {f1!r}", line.loc)
        if f2 < f1:
            raise NetlistError(f".ac: fstop ({f2!r}) must be >= fstart ({f1!r})", line.loc)
        try:  # too many points, or too high a frequency
            ac_point_count(spacing, int(n), f1, f2)
        except NetlistError as exc:
            raise NetlistError(f".ac: {exc.message}", line.loc) from None
        if self.circuit.ac is not None:
            raise NetlistError(f"only one .ac analysis is supported (first at {self.ac_loc})", line.loc)
        self.ac_loc = line.loc
        self.circuit.ac = AcSpec(spacing, int(n), f1, f2, line.loc)

    # -- elements -------------------------------------------------------------------
    def add(self, element: Element) -> None:
        self.circuit.add(element)

    @staticmethod
    def arity(line: _Line, name: str, args: list[_Tok], n: int, usage: str) -> None:
        if len(args) < n:
            raise NetlistError(f"{name}: too few fields, expected '{usage}'", line.loc)
        if len(args) > n:
            raise NetlistError(
                f"{name}: unexpected {line.rest_after(args[n])!r} (expected '{usage}')", line.loc)

    def _two_terminal(self, cls: type, what: str, line: _Line, ctx: _Ctx, name: str,
                      args: list[_Tok]) -> None:
        self.arity(line, name, args, 3, f"{name[0].upper()}name n1 n2 value")
        n1, n2 = ctx.node(args[0], line, name), ctx.node(args[1], line, name)
        v = self.value(args[2], line, ctx, f"{name}: {what}")
        self.add(cls(ctx.name(name), n1, n2, v, location=line.loc))

    def elem_R(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        self._two_terminal(Resistor, "resistance", line, ctx, name, args)

    def elem_C(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        self._two_terminal(Capacitor, "capacitance", line, ctx, name, args)

    def elem_L(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        self._two_terminal(Inductor, "inductance", line, ctx, name, args)

    def elem_K(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        self.arity(line, name, args, 3, "Kname L1 L2 k")
        for t in args[:2]:
            if t.kind != "word":
                raise NetlistError(f"{name}: expected an inductor name, got {line.rest_after(t)!r}", line.loc)
        k = self.value(args[2], line, ctx, f"{name}: coupling coefficient")
        self.add(Coupling(ctx.name(name), ctx.ref(args[0].text), ctx.ref(args[1].text), k,
                          location=line.loc))

    def _source(self, cls: type, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        usage = f"{name[0].upper()}name n+ n- [DC value] [AC mag [phase]]"
        if len(args) < 2:
            raise NetlistError(f"{name}: too few fields, expected '{usage}'", line.loc)
        n1, n2 = ctx.node(args[0], line, name), ctx.node(args[1], line, name)
        dc = ac = phase = 0.0
        seen: set[str] = set()
        k = 2
        while k < len(args):
            t = args[k]
            word = t.text.lower() if t.kind == "word" else ""
            if k == 2 and self.is_value(t):  # plain "V1 a 0 5": the DC value
                dc = self.value(t, line, ctx, f"{name}: DC value")
                seen.add("dc")
                k += 1
            elif word in ("dc", "ac") and word not in seen:
                seen.add(word)
                k += 1
                vals: list[float] = []
                limit = 1 if word == "dc" else 2
                while k < len(args) and len(vals) < limit and self.is_value(args[k]):
                    vals.append(self.value(args[k], line, ctx, f"{name}: {word.upper()} value"))
                    k += 1
                if word == "dc":
                    if not vals:
                        raise NetlistError(f"{name}: DC needs a value", line.loc)
                    dc = vals[0]
                else:
                    ac = vals[0] if vals else 1.0  # SPICE: "AC" alone means magnitude 1
                    phase = vals[1] if len(vals) > 1 else 0.0
            elif word and _TRANSIENT_RE.match(word) and "tran" not in seen:
                # transient waveform: irrelevant for AC analysis, accepted and ignored
                seen.add("tran")
                k += 1
                if "(" not in word:
                    if k < len(args) and args[k].kind == "word" and args[k].text.startswith("("):
                        k += 1
                    else:
                        raise NetlistError(f"{name}: {t.text.upper()} needs '(...)'", line.loc)
            else:
                what = "repeated" if word in seen else "unexpected"
                raise NetlistError(f"{name}: {what} {line.rest_after(t)!r} (expected '{usage}')", line.loc)
        self.add(cls(ctx.name(name), n1, n2, dc, ac, phase, location=line.loc))

    def elem_V(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        self._source(VoltageSource, line, ctx, name, args)

    def elem_I(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        self._source(CurrentSource, line, ctx, name, args)

    @staticmethod
    def _reject_nonlinear(line: _Line, name: str, args: list[_Tok], first_after: int) -> None:
        for t in args[first_after:first_after + 1]:
            if t.kind == "word" and _nonlinear_word([t.text]):
                raise NetlistError(
                    f"{name}: {t.text.split('(')[0].upper()} controlled sources are not supported "
                    "(only linear gains)", line.loc)

    def _vc(self, cls: type, what: str, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        self._reject_nonlinear(line, name, args, 2)
        self.arity(line, name, args, 5, f"{name[0].upper()}name n+ n- nc+ nc- {what}")
        nodes = [ctx.node(t, line, name) for t in args[:4]]
        g = self.value(args[4], line, ctx, f"{name}: {what}")
        self.add(cls(ctx.name(name), *nodes, g, location=line.loc))

    def elem_E(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        self._vc(VCVS, "gain", line, ctx, name, args)

    def elem_G(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        self._vc(VCCS, "transconductance", line, ctx, name, args)

    def _cc(self, cls: type, what: str, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        self._reject_nonlinear(line, name, args, 2)
        self.arity(line, name, args, 4, f"{name[0].upper()}name n+ n- Vsense {what}")
        n1, n2 = ctx.node(args[0], line, name), ctx.node(args[1], line, name)
        if args[2].kind != "word":
            raise NetlistError(f"{name}: expected a voltage source name, got {line.rest_after(args[2])!r}",
                               line.loc)
        g = self.value(args[3], line, ctx, f"{name}: {what}")
        self.add(cls(ctx.name(name), n1, n2, ctx.ref(args[2].text), g, location=line.loc))

    def elem_F(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        self._cc(CCCS, "gain", line, ctx, name, args)

    def elem_H(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        self._cc(CCVS, "transresistance", line, ctx, name, args)

    def elem_N(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        usage = "Nname p+ p- s+ s- ratio"
        if len(args) == 7 and args[4].kind == "word" and args[4].text.lower() == "ratio" \
                and args[5].kind == "=":
            args = args[:4] + args[6:]
        self.arity(line, name, args, 5, usage)
        nodes = [ctx.node(t, line, name) for t in args[:4]]
        ratio = self.value(args[4], line, ctx, f"{name}: turns ratio")
        self.add(IdealTransformer(ctx.name(name), *nodes, ratio, location=line.loc))

    def elem_X(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        pos, pairs = _split_params(line, args, name)
        if not pos:
            raise NetlistError(f"{name}: expected 'Xname nodes... subckt [p=v ...]'", line.loc)
        sub_name = pos[-1].text
        sub = ctx.block.lookup(sub_name.lower())
        if sub is None:
            raise NetlistError(f"{name}: unknown subckt {sub_name!r}", line.loc)
        if sub in ctx.stack:
            chain = " -> ".join([s.name for s in ctx.stack] + [sub.name])
            raise NetlistError(f"{name}: recursive subckt {sub.name!r} ({chain})", line.loc)
        if len(ctx.stack) >= MAX_NESTING:
            raise NetlistError(
                f"{name}: subckt instances nested more than {MAX_NESTING} deep", line.loc)
        nodes = [ctx.node(t, line, name) for t in pos[:-1]]
        if len(nodes) != len(sub.ports):
            raise NetlistError(
                f"{name}: subckt {sub.name!r} has {len(sub.ports)} port(s) "
                f"({' '.join(sub.ports)}), got {len(nodes)} node(s)", line.loc)
        path = f"{ctx.path}.{name}" if ctx.path else name
        if path.lower() in self.instances:
            raise NetlistError(
                f"duplicate instance name {path!r} (first at {self.instances[path.lower()]})", line.loc)
        self.instances[path.lower()] = line.loc
        overrides: dict[str, float] = {}
        for pname, tok in pairs:
            if pname in overrides:
                raise NetlistError(f"{name}: parameter {pname!r} given twice", line.loc)
            overrides[pname] = self.param_value(tok, line, ctx.env, f"{name}: parameter {pname}")
        declared = {p for p, _ in sub.defaults}
        for pname in overrides:
            if pname not in declared:
                raise NetlistError(f"{name}: subckt {sub.name!r} has no parameter {pname!r}", line.loc)
        env = dict(ctx.env)
        for pname, tok in sub.defaults:
            if pname in overrides:
                env[pname] = overrides[pname]
            else:
                env[pname] = self.param_value(tok, _Line("", sub.loc), env, f".subckt {sub.name}: {pname}")
        assert sub.body is not None
        local = sub.local
        if local is None:
            local = sub.local = frozenset(
                l.head for l in sub.body.lines
                if not l.head.startswith(".") and not l.head.startswith("x")
            )
        child = _Ctx(sub.body, path, dict(zip(sub.ports, nodes)), env, ctx.stack + (sub,), local)
        try:
            self.expand(child)
        except NetlistError as exc:
            if getattr(exc, "_instance_noted", False):
                raise
            new = type(exc)(f"{exc.message} (in {child.path}, instance of subckt {sub.name!r} "
                            f"at {line.loc})", exc.location)
            new._instance_noted = True  # type: ignore[attr-defined]
            raise new from None


#: general handler and plain-line fast path of each element letter
_ELEMENTS = {letter: getattr(_Builder, f"elem_{letter}") for letter in "RCLKVIEGFHNX"}
_PLAIN_ELEMENTS = {
    "R": (_Builder.plain_two_terminal, Resistor),
    "C": (_Builder.plain_two_terminal, Capacitor),
    "L": (_Builder.plain_two_terminal, Inductor),
    "N": (_Builder.plain_four_node, IdealTransformer),
    "E": (_Builder.plain_vc, VCVS),
    "G": (_Builder.plain_vc, VCCS),
    "F": (_Builder.plain_cc, CCCS),
    "H": (_Builder.plain_cc, CCVS),
    "K": (_Builder.plain_coupling, Coupling),
}


def _nonlinear_word(words: list[str]) -> bool:
    """Whether the (at most one) word names a non-linear controlled-source form."""
    for word in words:
        w = word.lower()
        if w.startswith("poly") or w in ("value", "vol", "cur", "table", "laplace"):
            return True
    return False


def _locate(exc: NetlistError, line: _Line) -> None:
    """Re-raise ``exc``, giving a location-less one (from expr, canonical_node) ``line``'s."""
    if exc.location is None:
        raise type(exc)(exc.message, line.loc) from None
    raise exc


def parse(text: str, filename: str | None = None) -> Circuit:
    """Parse netlist ``text`` into a flat :class:`Circuit`.

    ``filename`` is used in error locations and as the base directory for
    ``.include``. Raises :class:`NetlistError` with ``Location(file, line)``.
    """
    # The parse allocates a few objects per line and keeps nearly all of them: the
    # cyclic garbage collector would only rescan them again and again (about a
    # quarter of the time for a 6,000-line deck, and a growing share for larger
    # ones), so it is paused meanwhile; whatever cycles the parse leaves (e.g. from
    # an error) are collected once it is resumed.
    paused = gc.isenabled()
    if paused:
        gc.disable()
    try:
        reader = _Reader()
        stack = (os.path.realpath(filename),) if filename else ()
        title = reader.read(text, filename, has_title=True, stack=stack)
        top, _ = _collect(reader.lines, 0, None, None)
        circuit = Circuit(title)
        builder = _Builder(circuit)
        builder.expand(_Ctx(top, "", {}, {}))
        circuit.resolve_references()
    finally:
        if paused:
            gc.enable()
    return circuit


def parse_file(path: str | os.PathLike[str]) -> Circuit:
    """Read and parse a netlist file (UTF-8)."""
    name = os.fspath(path)
    try:
        text = Path(name).read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise NetlistError(f"cannot read netlist: {exc.strerror or exc}", Location(name)) from None
    except UnicodeDecodeError as exc:
        raise NetlistError(f"netlist is not UTF-8 text: {exc}", Location(name)) from None
    return parse(text, filename=name)


# ---------------------------------------------------------------------------
# writer

def _safe(text: str, what: str, line_start: bool = False) -> str:
    if not _SAFE_NAME_RE.match(text) or not text.isprintable() or (
            line_start and text.startswith(("*", "+", "."))):
        raise ValueError(f"cannot write {what} {text!r}: it contains characters the netlist syntax reserves")
    return text


def _element_line(e: Element) -> str:
    letter = type(e).letter
    if not letter or not e.name[:1].upper() == letter:
        raise ValueError(
            f"cannot write element {e.name!r}: a {type(e).__name__} name must start with {letter!r}")
    name = _safe(e.name, "element name", line_start=True)

    def nodes(*ns: str) -> str:
        return " ".join(_safe(n, "node name") for n in ns)

    if isinstance(e, (Resistor, Capacitor, Inductor)):
        return f"{name} {nodes(e.n1, e.n2)} {e.value!r}"
    if isinstance(e, Coupling):
        return f"{name} {_safe(e.inductor1, 'inductor name')} {_safe(e.inductor2, 'inductor name')} {e.k!r}"
    if isinstance(e, (VoltageSource, CurrentSource)):
        return f"{name} {nodes(e.n1, e.n2)} DC {e.dc!r} AC {e.ac!r} {e.phase!r}"
    if isinstance(e, (VCVS, VCCS)):
        return f"{name} {nodes(e.n1, e.n2, e.nc1, e.nc2)} {e.gain!r}"
    if isinstance(e, (CCCS, CCVS)):
        return f"{name} {nodes(e.n1, e.n2)} {_safe(e.vsense, 'source name')} {e.gain!r}"
    if isinstance(e, IdealTransformer):
        return f"{name} {nodes(e.p1, e.p2, e.s1, e.s2)} {e.ratio!r}"
    raise ValueError(f"cannot write element {e.name!r} of type {type(e).__name__}")


def write(circuit: Circuit) -> str:
    """Netlist text of ``circuit`` in this dialect; ``parse(write(c)) == c``.

    Values are written with ``repr(float)``, so they survive exactly. Raises
    ``ValueError`` for circuits built in code whose names cannot be written (a
    name not starting with its element letter, or containing blanks or
    ``= ( ) { } , ; ' " $``). A title with line breaks is joined into one line.
    """
    title = " ".join(_lines(circuit.title))
    lines = [title]
    lines += [f"* {note}".rstrip() for text in circuit.notes for note in _lines(text)]
    lines += [_element_line(e) for e in circuit]
    if circuit.ac is not None:
        a = circuit.ac
        lines.append(f".ac {a.spacing} {a.points} {float(a.fstart)!r} {float(a.fstop)!r}")
    lines.append(".end")
    return "\n".join(lines) + "\n"
