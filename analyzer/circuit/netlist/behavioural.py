"""``E``/``G`` lines with ``VALUE={expr}`` (``E ... VOL=``, ``G ... CUR=``, as ngspice reads
them) whose expression is linear in node voltages and branch currents, built from the
linear controlled sources (:func:`~analyzer.circuit.linear_expr.linear_form`).

``E n+ n- VALUE={sum}`` is one source per term in series (``VCVS`` for a ``V()``, ``CCVS``
for an ``I()``), through generated nodes ``<name>#2`` ...; ``G n+ n- VALUE={sum}`` one per term
in parallel (``VCCS``, ``CCCS``). The first part keeps the line's name (``i(e1)`` is the
E source's current); the others are named ``<name>#k`` (prefixed with their own element
letter when it differs). A constant term is a DC offset, without effect on AC analysis:
noted. No term at all: a 0 V AC source (``E``, a short in AC) or an open (``G``).
"""
from __future__ import annotations

from ...errors import NetlistError
from ..elements import CCCS, CCVS, VCCS, VCVS, CurrentSource, VoltageSource
from ..linear_expr import linear_form
from .lexer import _Line, _Tok
from .scope import _Ctx

#: the keywords of each letter (ngspice-39: E takes VALUE= and VOL=, G VALUE= and CUR=)
KEYWORDS = {"E": ("value", "vol"), "G": ("value", "cur")}


def is_value_form(name: str, args: list[_Tok]) -> bool:
    """Whether ``args`` (after the name) are ``n+ n- VALUE = expr`` (or ``VOL=`` / ``CUR=``)."""
    return (len(args) >= 4 and args[2].kind == "word" and args[3].kind == "="
            and args[2].text.lower() in KEYWORDS.get(name[0].upper(), ()))


def _part_name(base: str, letter: str, k: int) -> str:
    name = base if k == 0 else f"{base}#{k + 1}"
    return name if name[0].upper() == letter else letter + name


def value_source(builder, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
    """Add the elements of a linear ``E``/``G`` ``VALUE=`` line to ``builder``'s circuit."""
    letter = name[0].upper()
    usage = f"{name}: expected '{name[0]}name n+ n- {KEYWORDS[letter][0].upper()}={{expression}}'"
    if len(args) != 5 or args[4].kind != "expr":
        raise NetlistError(usage, line.loc)
    n1, n2 = ctx.node(args[0], line, name), ctx.node(args[1], line, name)
    try:
        constant, controls = linear_form(args[4].text, ctx.env)
    except NetlistError as exc:
        raise NetlistError(f"{name}: {exc.message}", line.loc) from None
    terms: dict[tuple, float] = {}  # the controls in this scope's names, combined
    for control, coef in controls.items():
        if control[0] == "v":
            a, b = ctx.plain_node(control[1]), ctx.plain_node(control[2])
            if a == b:
                continue
            key = ("v", a, b)
        else:
            key = ("i", ctx.ref(control[1]))
        terms[key] = terms.get(key, 0.0) + coef
    parts = [(k, c) for k, c in terms.items() if c != 0.0]
    parts.sort(key=lambda kc: kc[0][0] == "i")  # V() terms first: the line's own name is a VCVS/VCCS
    if constant != 0.0:
        builder.note(f"value-constant:{line.loc}", line.loc,
                     f"{name}: the constant term {constant!r} of {args[2].text}= is a DC offset "
                     "(accepted, no effect on AC analysis)")
    base = ctx.name(name)
    loc = line.loc
    if not parts:
        cls = VoltageSource if letter == "E" else CurrentSource
        builder.add(cls(base, n1, n2, constant, 0.0, 0.0, location=loc))
        return
    if letter == "G":  # in parallel
        for k, (key, coef) in enumerate(parts):
            if key[0] == "v":
                builder.add(VCCS(_part_name(base, "G", k), n1, n2, key[1], key[2], coef, location=loc))
            else:
                builder.add(CCCS(_part_name(base, "F", k), n1, n2, key[1], coef, location=loc))
        return
    # E: in series, n1 -> #2 -> #3 ... -> n2, each part one term of V(n1) - V(n2)
    nodes = [n1] + [f"{ctx.prefix}{name.lower()}#{k + 1}" for k in range(1, len(parts))] + [n2]
    for k, (key, coef) in enumerate(parts):
        a, b = nodes[k], nodes[k + 1]
        if key[0] == "v":
            builder.add(VCVS(_part_name(base, "E", k), a, b, key[1], key[2], coef, location=loc))
        else:
            builder.add(CCVS(_part_name(base, "H", k), a, b, key[1], coef, location=loc))
