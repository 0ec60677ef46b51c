"""Safe arithmetic expressions for ``.param`` lines and ``{expr}`` values.

Never uses Python's ``eval``/``exec``/``compile``: text is split by a small
tokenizer and evaluated by a Pratt (precedence-climbing) parser that knows only
numbers, parameter names, ``pi`` and a fixed table of functions.

Grammar (lowest to highest precedence)::

    expr   := expr ('+'|'-') expr
            | expr ('*'|'/') expr
            | ('+'|'-') expr               unary
            | expr ('**'|'^') expr          power, left-associative (ngspice-39)
            | number | name | name '(' args ')' | '(' expr ')'

Power binds tighter than unary minus (``-2**2 == -4``) and its right operand may
carry a sign (``2^-1 == 0.5``). As in ngspice-39 (checked: ``{2^3^2}`` and
``{2**3**2}`` are 64 there) power is *left*-associative, unlike Python: a deck means
what it means to ngspice.

Numbers accept SPICE scale suffixes and ignore trailing unit letters exactly as
:func:`analyzer.circuit.netlist.parse_value` does (``2k*3 == 6000``; ``1uF``). The only
constant is ``pi``; there is deliberately no ``e`` constant because ``2e`` /
``1e3`` would be ambiguous with exponents. Names (parameters, functions) are
case-insensitive.

Functions: ``sqrt exp log ln log10 sin cos tan atan abs min max pow``; ``log``
is the natural logarithm (as in ngspice and HSPICE), ``min``/``max`` take one or
more arguments, ``pow(x, y) == x**y``. Trigonometric functions take radians.

User functions (``.func name(args) = {expr}``, as ngspice's) are
:class:`UserFunction` values in the parameter mapping under the key
:func:`function_key` (``"name()"``, which no parameter name can be), so they are
scoped per block like ``.param``; a built-in name cannot be redefined, and calls
nest at most :data:`MAX_DEPTH` deep (a recursive function is an error).

Every failure raises :class:`~analyzer.errors.NetlistError` without a location;
the netlist parser attaches the file and line.
"""
from __future__ import annotations

import math
import re
from collections import ChainMap
from dataclasses import dataclass
from typing import Callable, Mapping

from ..errors import NetlistError

__all__ = ["evaluate", "parse_number", "SCALE_SUFFIXES", "UserFunction", "function_key"]

#: SPICE scale suffixes (case-insensitive) as powers of ten; ``mil`` is special.
SCALE_SUFFIXES: dict[str, int] = {
    "t": 12, "g": 9, "meg": 6, "k": 3, "m": -3, "u": -6, "µ": -6, "μ": -6,
    "n": -9, "p": -12, "f": -15,
}
MIL = 25.4e-6  # one thousandth of an inch, in metres

# mantissa and optional exponent; the letters after them (scale suffix + units,
# e.g. "kΩ", "uF") are scanned with str.isalpha
_NUMBER_RE = re.compile(r"(?P<mant>[0-9]+\.?[0-9]*|\.[0-9]+)(?P<exp>[eE][+-]?[0-9]+)?")


def _scale(suffix: str) -> tuple[int, float]:
    """(power of ten, extra factor) for the letters after a SPICE number.

    Like SPICE, only the leading scale factor counts and any following letters are
    a unit and ignored: ``uF`` is micro, ``H`` / ``ohm`` / ``V`` are nothing, but
    ``F`` alone is *femto* (``1F`` is 1e-15, as in every SPICE).
    """
    s = suffix.lower()
    if s.startswith("meg"):
        return 6, 1.0
    if s.startswith("mil"):
        return 0, MIL
    if s and s[0] in SCALE_SUFFIXES:
        return SCALE_SUFFIXES[s[0]], 1.0
    return 0, 1.0


def _exponent(digits: str) -> int:
    """The signed exponent of ``digits`` ("+12", "-0003"); beyond ±10⁶ it is clamped,
    which overflows (or underflows) the value like the literal would, without
    converting thousands of digits (Python refuses more than 4,300)."""
    sign = -1 if digits[:1] == "-" else 1
    body = digits.lstrip("+-").lstrip("0")
    return sign * (int(body) if len(body) <= 6 else 10**6) if body else 0


def parse_number(text: str, pos: int = 0) -> tuple[float, int] | None:
    """Read a SPICE number at ``text[pos:]``; return ``(value, end)`` or ``None``.

    The value is correctly rounded: ``0.183u`` is ``float("0.183e-6")``, not
    ``0.183 * 1e-6`` (which can differ in the last bit).
    """
    m = _NUMBER_RE.match(text, pos)
    if m is None:
        return None
    end = m.end()
    while end < len(text) and text[end].isalpha():
        end += 1
    exp = _exponent(m.group("exp")[1:]) if m.group("exp") else 0
    power, factor = _scale(text[m.end():end])
    value = float(f"{m.group('mant')}e{exp + power}")
    if factor != 1.0:
        value *= factor
    return value, end


# ---------------------------------------------------------------------------
# tokenizer


class _Token:
    """One token of an expression (immutable by convention)."""

    __slots__ = ("kind", "text", "col", "value")

    def __init__(self, kind: str, text: str, col: int, value: float = 0.0) -> None:
        self.kind = kind  # "num", "name", "op", "end"
        self.text = text
        self.col = col  # 1-based column in the expression text
        self.value = value

    def __repr__(self) -> str:
        return f"_Token({self.kind!r}, {self.text!r}, {self.col!r}, {self.value!r})"


_DIGITS = frozenset("0123456789")
_OPERATORS = ("**", "+", "-", "*", "/", "^", "(", ")", ",")


def _tokenize(text: str) -> list[_Token]:
    tokens: list[_Token] = []
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if ch.isspace():
            i += 1
            continue
        if ch in _DIGITS or (ch == "." and i + 1 < n and text[i + 1] in _DIGITS):
            value, end = parse_number(text, i)  # type: ignore[misc]  # always matches here
            tokens.append(_Token("num", text[i:end], i + 1, value))
            i = end
            continue
        if ch.isascii() and (ch.isalpha() or ch == "_"):
            j = i + 1
            while j < n and text[j].isascii() and (text[j].isalnum() or text[j] == "_"):
                j += 1
            tokens.append(_Token("name", text[i:j], i + 1))
            i = j
            continue
        for op in _OPERATORS:
            if text.startswith(op, i):
                tokens.append(_Token("op", op, i + 1))
                i += len(op)
                break
        else:
            raise NetlistError(f"syntax error at column {i + 1} in {text!r}: unexpected character {ch!r}")
    tokens.append(_Token("end", "", n + 1))
    return tokens


# ---------------------------------------------------------------------------
# functions


def _domain(name: str, fn: Callable[..., float]) -> Callable[..., float]:
    def wrapped(*args: float) -> float:
        try:
            return fn(*args)
        except (ValueError, OverflowError, ZeroDivisionError) as exc:
            shown = ", ".join(repr(a) for a in args)
            raise NetlistError(f"math error in {name}({shown}): {exc}") from None

    return wrapped


def _log10(x: float) -> float:
    return math.log10(x)


# name -> (min args, max args or None for variadic, function)
_FUNCTIONS: dict[str, tuple[int, int | None, Callable[..., float]]] = {
    "sqrt": (1, 1, math.sqrt),
    "exp": (1, 1, math.exp),
    "log": (1, 1, math.log),
    "ln": (1, 1, math.log),
    "log10": (1, 1, _log10),
    "sin": (1, 1, math.sin),
    "cos": (1, 1, math.cos),
    "tan": (1, 1, math.tan),
    "atan": (1, 1, math.atan),
    "abs": (1, 1, abs),
    "min": (1, None, lambda *a: min(a)),
    "max": (1, None, lambda *a: max(a)),
    "pow": (2, 2, lambda x, y: _power(x, y)),
}

_CONSTANTS: dict[str, float] = {"pi": math.pi}

#: names a ``.param`` may not redefine
RESERVED_NAMES = frozenset(_CONSTANTS)
#: names a ``.func`` may not redefine
BUILTIN_FUNCTIONS = frozenset(_FUNCTIONS)


@dataclass(frozen=True)
class UserFunction:
    """``.func name(args) = {body}``: ``args`` lower-case parameter names, ``body`` the
    expression text, evaluated with the arguments layered over the caller's parameters."""

    name: str
    args: tuple[str, ...]
    body: str


def function_key(name: str) -> str:
    """The key of the user function ``name`` in a parameter mapping."""
    return name.lower() + "()"


def _power(x: float, y: float) -> float:
    if x == 0 and y < 0:
        raise NetlistError("division by zero (zero to a negative power)")
    try:
        r = x ** y
    except OverflowError:
        raise NetlistError(f"overflow in {x!r} ** {y!r}") from None
    if isinstance(r, complex):
        raise NetlistError(f"{x!r} ** {y!r} is not a real number")
    return float(r)


# ---------------------------------------------------------------------------
# Pratt parser

_BINARY: dict[str, tuple[int, int]] = {
    # operator: (left binding power, right binding power); right > left => left-assoc
    "+": (10, 11),
    "-": (10, 11),
    "*": (20, 21),
    "/": (20, 21),
    "**": (40, 41),  # left-associative as ngspice-39: 2^3^2 == (2^3)^2 == 64
    "^": (40, 41),
}
_UNARY_BP = 30  # between * and **: -2**2 == -(2**2)
#: deepest nesting of parentheses, signs, powers and calls an expression may have
MAX_DEPTH = 100


class _Parser:
    def __init__(self, text: str, params: Mapping[str, float], depth: int = 0):
        self.text = text
        self.params = params
        self.tokens = _tokenize(text)
        self.i = 0
        self.depth = depth  # (a user function's body starts at its caller's depth)

    def error(self, tok: _Token, what: str) -> NetlistError:
        return NetlistError(f"syntax error at column {tok.col} in {self.text!r}: {what}")

    def peek(self) -> _Token:
        return self.tokens[self.i]

    def next(self) -> _Token:
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    def expect(self, op: str) -> None:
        tok = self.next()
        if tok.kind != "op" or tok.text != op:
            found = "end of expression" if tok.kind == "end" else repr(tok.text)
            raise self.error(tok, f"expected {op!r}, found {found}")

    def parse(self) -> float:
        if self.peek().kind == "end":
            raise self.error(self.peek(), "empty expression")
        value = self.expr(0)
        tok = self.peek()
        if tok.kind != "end":
            raise self.error(tok, f"unexpected {tok.text!r}")
        return value

    def expr(self, min_bp: int) -> float:
        # each nested operand recurses; bound it so that a deep expression is an
        # error message, not a RecursionError
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.error(self.peek(), f"expression nested more than {MAX_DEPTH} levels deep")
        try:
            left = self.prefix()
            while True:
                tok = self.peek()
                if tok.kind != "op" or tok.text not in _BINARY:
                    return left
                lbp, rbp = _BINARY[tok.text]
                if lbp < min_bp:
                    return left
                self.next()
                right = self.expr(rbp)
                left = self.binary(tok, left, right)
        finally:
            self.depth -= 1

    def binary(self, tok: _Token, a: float, b: float) -> float:
        op = tok.text
        if op == "+":
            r = a + b
        elif op == "-":
            r = a - b
        elif op == "*":
            r = a * b
        elif op == "/":
            if b == 0:
                raise NetlistError(f"division by zero at column {tok.col} in {self.text!r}")
            r = a / b
        else:
            r = _power(a, b)
        return r

    def prefix(self) -> float:
        tok = self.next()
        if tok.kind == "num":
            return tok.value
        if tok.kind == "op" and tok.text in ("-", "+"):
            operand = self.expr(_UNARY_BP)
            return -operand if tok.text == "-" else operand
        if tok.kind == "op" and tok.text == "(":
            value = self.expr(0)
            self.expect(")")
            return value
        if tok.kind == "name":
            key = tok.text.lower()
            if self.peek().kind == "op" and self.peek().text == "(":
                return self.call(tok, key)
            if key in _CONSTANTS:
                return _CONSTANTS[key]
            if key in self.params:
                return self.lookup(key)
            raise NetlistError(f"undefined parameter {tok.text!r} in {self.text!r}")
        if tok.kind == "end":
            raise self.error(tok, "unexpected end of expression")
        raise self.error(tok, f"unexpected {tok.text!r}")

    def lookup(self, key: str):
        return float(self.params[key])

    def arguments(self) -> list:
        """The arguments of a call, from its ``(`` to its ``)``."""
        self.expect("(")
        args: list = []
        if not (self.peek().kind == "op" and self.peek().text == ")"):
            args.append(self.expr(0))
            while self.peek().kind == "op" and self.peek().text == ",":
                self.next()
                args.append(self.expr(0))
        self.expect(")")
        return args

    def user_call(self, fn: UserFunction, args: list):
        if len(args) != len(fn.args):
            raise NetlistError(f"{fn.name}() takes {len(fn.args)} argument{'' if len(fn.args) == 1 else 's'}, "
                               f"got {len(args)} in {self.text!r}")
        if self.depth >= MAX_DEPTH:
            raise NetlistError(f"calls of {fn.name}() nested more than {MAX_DEPTH} deep in {self.text!r} "
                               "(a recursive .func?)")
        scope = ChainMap(dict(zip(fn.args, args)), self.params)
        return type(self)(fn.body, scope, self.depth + 1).parse()

    def call(self, name_tok: _Token, key: str) -> float:
        if key not in _FUNCTIONS:
            fn = self.params.get(function_key(key))
            if isinstance(fn, UserFunction):
                return self.user_call(fn, self.arguments())
            raise NetlistError(f"unknown function {name_tok.text!r} at column {name_tok.col} in {self.text!r}")
        lo, hi, fn = _FUNCTIONS[key]
        args = self.arguments()
        if len(args) < lo or (hi is not None and len(args) > hi):
            want = f"{lo}" if lo == hi else (f"at least {lo}" if hi is None else f"{lo} to {hi}")
            raise NetlistError(
                f"{key}() takes {want} argument{'' if want in ('1', 'at least 1') else 's'}, got {len(args)} in {self.text!r}"
            )
        return float(_domain(key, fn)(*args))


def evaluate(text: str, params: Mapping[str, float]) -> float:
    """Value of the arithmetic expression ``text`` (braces already removed).

    ``params`` maps parameter names to values; lookup is case-insensitive. The
    result is a finite float (same units as the operands: the evaluator is
    unit-blind). Raises :class:`NetlistError` on syntax errors (with the
    1-based column), undefined parameters, unknown functions, division by zero
    and math domain / overflow errors.
    """
    if any(k != k.lower() for k in params):
        params = {k.lower(): v for k, v in params.items()}
    return evaluate_lower(text, params)


_FLOAT_CHARS = "0123456789.eE+-"


def plain_float(text: str) -> float | None:
    """The value of ``text`` if it is a finite number without a suffix, else None.

    Only strings made of "0-9 . e E + -" are tried: float() reads exactly those of them
    that the SPICE number grammar reads as a signed number without a suffix (float's
    other forms, "inf", "nan", "1_000", blanks, non-ASCII digits, all contain another
    character), so a fast path that takes this value agrees with the full parser.
    """
    if text.strip(_FLOAT_CHARS):
        return None
    try:
        value = float(text)
    except ValueError:
        return None
    return value if value - value == 0.0 else None


_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")  # what _tokenize reads as one name


def evaluate_lower(text: str, params: Mapping[str, float]) -> float:
    """:func:`evaluate` for ``params`` whose names are all lower-case already."""
    # fast paths, for what an expression most often is (each gives the value the
    # parser would; anything else, or any doubt, goes to the parser):
    value = plain_float(text)
    if value is not None:
        return value
    if _NAME_RE.match(text):  # a lone parameter name or constant
        key = text.lower()
        if key in _CONSTANTS:
            return _CONSTANTS[key]
        if key in params:
            value = float(params[key])
            if value - value == 0.0:
                return value
    value = _Parser(text, params).parse()
    if not math.isfinite(value):
        raise NetlistError(f"expression {text!r} is not finite ({value!r})")
    return value
