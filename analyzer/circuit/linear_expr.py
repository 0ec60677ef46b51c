"""Expressions linear in node voltages and branch currents: the ``VALUE={...}`` of an
``E`` or ``G`` line (ngspice's behavioural form) when it is a linear controlled source.

``linear_form("2*V(a,b) - V(c)/4 + 3*I(V1) + 1", params)`` is ``(1.0, {("v", "a", "b"): 2,
("v", "c", "0"): -0.25, ("i", "v1"): 3})``: the constant and the coefficient of each
control. It is the expression parser of :mod:`.expr` (no ``eval``) evaluated over affine
values: numbers, parameters, ``.func`` calls and built-in functions of constants as
there; ``V(n)``, ``V(n1,n2)`` and ``I(Vname)`` the controls; ``+ -`` of anything, ``*`` with
one constant side, ``/`` by a constant. Anything else (``V(a)*V(b)``, ``sqrt(V(a))``,
``2^V(a)``) is non-linear: ngspice would linearise it at its DC operating point, which
is not computed here, so it is an error, never an approximation.

Node names inside ``V()`` are read as the expression tokenizer splits them: names of
letters, digits and ``_``, or numbers (``V(1,2)``).
"""
from __future__ import annotations

from typing import Mapping

from ..errors import NetlistError
from .expr import _FUNCTIONS, UserFunction, _Parser, _Token, function_key

__all__ = ["Affine", "linear_form"]

Control = tuple  # ("v", n1, n2) or ("i", element), names lower-case


class Affine:
    """``constant + sum(coef * control)``; arithmetic returns a plain float when no
    control is left."""

    __slots__ = ("constant", "terms")

    def __init__(self, constant: float, terms: dict[Control, float]):
        self.constant = float(constant)
        self.terms = terms

    @staticmethod
    def of(x) -> "Affine":
        return x if isinstance(x, Affine) else Affine(float(x), {})

    def _new(self, constant: float, terms: dict[Control, float]):
        return Affine(constant, terms) if terms else constant

    def __add__(self, other):
        o = Affine.of(other)
        terms = dict(self.terms)
        for k, c in o.terms.items():
            terms[k] = terms.get(k, 0.0) + c
        return self._new(self.constant + o.constant, terms)

    __radd__ = __add__

    def __neg__(self):
        return self._new(-self.constant, {k: -c for k, c in self.terms.items()})

    def __pos__(self):
        return self

    def __sub__(self, other):
        return self + (-Affine.of(other))

    def __rsub__(self, other):
        return (-self) + other

    def scaled(self, k: float):
        return self._new(self.constant * k, {c: v * k for c, v in self.terms.items()})


def _constant(x) -> bool:
    return not isinstance(x, Affine)


class _LinearParser(_Parser):
    def nonlinear(self, what: str) -> NetlistError:
        return NetlistError(f"{what} is not linear in node voltages in {self.text!r} (only sums of "
                            "constant multiples of V() and I() are supported)")

    def lookup(self, key: str):
        value = self.params[key]
        return value if isinstance(value, Affine) else float(value)  # (a .func argument may be Affine)

    def binary(self, tok: _Token, a, b):
        if _constant(a) and _constant(b):
            return super().binary(tok, a, b)
        op = tok.text
        if op == "+":
            return Affine.of(a) + b
        if op == "-":
            return Affine.of(a) - b
        if op == "*":
            if _constant(a) or _constant(b):
                return Affine.of(b).scaled(a) if _constant(a) else a.scaled(b)
            raise self.nonlinear("a product of two signals")
        if op == "/":
            if _constant(b):
                if b == 0:
                    raise NetlistError(f"division by zero at column {tok.col} in {self.text!r}")
                return a.scaled(1.0 / b)
            raise self.nonlinear("division by a signal")
        raise self.nonlinear(f"'{op}' of a signal")

    def call(self, name_tok: _Token, key: str):
        if key in ("v", "i"):
            return self.control(name_tok, key)
        start = self.i
        args = self.arguments()
        fn = self.params.get(function_key(key))
        if key not in _FUNCTIONS and isinstance(fn, UserFunction):
            return self.user_call(fn, args)  # its body, over affine arguments
        if not all(_constant(a) for a in args):
            raise self.nonlinear(f"{name_tok.text}() of a signal")
        self.i = start  # the arguments are constants: evaluate as numbers
        return super().call(name_tok, key)

    def control(self, name_tok: _Token, key: str) -> Affine:
        """``V(n)``, ``V(n1, n2)`` or ``I(Vname)``: the names as written, not expressions."""
        self.expect("(")
        names: list[str] = []
        while True:
            tok = self.next()
            if tok.kind not in ("name", "num"):
                raise self.error(tok, f"expected a {'node' if key == 'v' else 'source'} name in "
                                      f"{name_tok.text}()")
            names.append(tok.text.lower())
            sep = self.next()
            if sep.kind == "op" and sep.text == ")":
                break
            if not (sep.kind == "op" and sep.text == ","):
                raise self.error(sep, f"expected ',' or ')' in {name_tok.text}()")
        if key == "v" and len(names) in (1, 2):
            return Affine(0.0, {("v", names[0], names[1] if len(names) == 2 else "0"): 1.0})
        if key == "i" and len(names) == 1:
            return Affine(0.0, {("i", names[0]): 1.0})
        want = "V(node) or V(node1, node2)" if key == "v" else "I(Vname)"
        raise NetlistError(f"expected {want}, got {name_tok.text}({', '.join(names)}) in {self.text!r}")


def linear_form(text: str, params: Mapping[str, float]) -> tuple[float, dict[Control, float]]:
    """``(constant, {control: coefficient})`` of ``text``, linear in its controls
    (``("v", n1, n2)`` volts, ``("i", element)`` amperes; names lower-case, as written).
    ``params``: lower-case parameter names (and ``.func`` functions) -> values.
    Raises :class:`NetlistError` (no location) for a non-linear or invalid expression."""
    value = _LinearParser(text, params).parse()
    if isinstance(value, Affine):
        return value.constant, dict(value.terms)
    return float(value), {}
