"""Stage 1 of the parser: SPICE numbers, comments and the tokens of one logical line.

:func:`parse_value` reads a SPICE number (``0.183uF``, ``10Meg``); :class:`_Line` is one
logical line (``+`` continuations joined) with the location of its first physical line,
and :func:`_tokenize` splits it into words, ``=`` and ``{expressions}``.
"""
from __future__ import annotations

import math
import re

from ...errors import Location, NetlistError
from ..expr import parse_number, plain_float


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
    value = _SUFFIXED.get(token)
    if value is None:
        value = _suffixed_value(token)
        if len(_SUFFIXED) < _SUFFIXED_MAX and len(token) <= 32:
            _SUFFIXED[token] = value
    return value


#: values of suffixed tokens already read ("1u", "10meg"): a generated deck repeats a few
#: of them a million times (a quarter of its parse); short tokens only, errors never
_SUFFIXED: dict[str, float] = {}
_SUFFIXED_MAX = 1 << 16


def _suffixed_value(token: str) -> float:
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


def _iter_lines(text: str, chunk: int = 1 << 20):
    """:func:`_lines`, split a megabyte at a time: a file of millions of short (or
    comment) lines never becomes one list of them all."""
    pos, n = 0, len(text)
    while pos < n:
        end = text.find("\n", pos + chunk) if pos + chunk < n else -1
        stop = n if end < 0 else end + 1  # after a "\n": a "\r\n" is never cut in two
        lines = _NEWLINE_RE.split(text[pos:stop])
        if lines[-1] == "":
            lines.pop()
        yield from lines
        pos = stop
