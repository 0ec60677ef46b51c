"""The ``.meas ac`` line: its grammar, parsed into :class:`Measurement` (nothing evaluated).

Forms (keywords case-insensitive; ``X = Y`` may have blanks around ``=``)::

    .meas ac NAME FIND P AT=f
    .meas ac NAME FIND P WHEN Q=val [RISE=n|FALL=n|CROSS=n] [FROM=f1] [TO=f2]
    .meas ac NAME WHEN Q=val [RISE=n|FALL=n|CROSS=n] [FROM=f1] [TO=f2]
    .meas ac NAME MAX|MIN|MAX_AT|MIN_AT|PP|AVG|RMS|INTEG P [FROM=f1] [TO=f2]
    .meas ac NAME TRIG Q1 VAL=v1 [RISE|FALL|CROSS=n] [FROM=] [TO=] | TRIG AT=f
    +             TARG Q2 VAL=v2 [RISE|FALL|CROSS=n] [FROM=] [TO=]
    .meas ac NAME PARAM='expression of earlier results and parameters'

``P``/``Q`` are probes (:mod:`analyzer.analysis.probes`): ``vdb(x)``, ``vm(x)``, ``vp(x)``,
``vr(x)``, ``vi(x)``, ``v(x)``, a bare node ``x``, ``i(V1)``; ``n`` is a positive
integer or ``LAST``; values are SPICE numbers (``1k``) or ``{expressions}`` /
parameter names, evaluated with the parameters of the run.

Refused rather than guessed (at parse time, with the line's location): ``TD=``
(transient only), two of RISE/FALL/CROSS, RISE/FALL/CROSS=0 or non-integers,
``TO<=0`` (ngspice reads TO=0 as "no limit"), FROM > TO, ``AT`` without ``=``
(ngspice refuses it too), ``TARG AT=`` (ngspice-39 crashes on it), ``WHEN v(a)=v(b)``
(two vectors), ``DERIV``/``ERR*`` (ngspice has none), and any measurement other than
``.meas ac``. How the measurements are computed: :mod:`analyzer.analysis.measure`.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal, Sequence, Union

from ..circuit.netlist import parse_value
from ..errors import Location, NetlistError
from .probes import Probe, ProbeError, parse_probe

__all__ = ["Crossing", "Expr", "Measurement", "meas_analysis", "parse_meas"]


@dataclass(frozen=True)
class Expr:
    """A value to evaluate with the run's parameters: ``{expr}``, ``'expr'`` or a name."""

    text: str


Num = Union[float, Expr]
Event = Literal["rise", "fall", "cross"]


@dataclass(frozen=True)
class Crossing:
    """A WHEN / TRIG / TARG condition: ``probe`` crossing ``value``; or, with
    ``probe`` None, the fixed frequency ``at`` (``TRIG AT=``).

    ``event``/``count``: the RISE/FALL/CROSS=n (or ``"last"``) asked for; both None
    for the first crossing of either kind. ``start``/``stop``: FROM/TO, Hz, or None.
    """

    probe: Probe | None
    value: Num | None = None
    event: Event | None = None
    count: int | Literal["last"] | None = None
    start: Num | None = None
    stop: Num | None = None
    at: Num | None = None


Kind = Literal["find_at", "find_when", "when", "max", "min", "max_at", "min_at", "pp", "avg",
               "rms", "integ", "trig_targ", "param"]


@dataclass(frozen=True)
class Measurement:
    """One parsed ``.meas ac`` line. ``name`` is lower-case (ngspice lower-cases the deck).

    ``probe``: what FIND/MAX/… measure. ``at``: FIND's AT. ``when``: the WHEN
    condition (WHEN and FIND … WHEN). ``trig``/``targ``: TRIG/TARG. ``start``/``stop``:
    FROM/TO of MAX/MIN/PP/AVG/RMS/INTEG. ``expr``: PARAM's expression.
    """

    name: str
    kind: Kind
    text: str
    location: Location | None = None
    probe: Probe | None = None
    at: Num | None = None
    when: Crossing | None = None
    trig: Crossing | None = None
    targ: Crossing | None = None
    start: Num | None = None
    stop: Num | None = None
    expr: str | None = None



# ---------------------------------------------------------------------------
# parsing

_MEAS_HEADS = (".meas", ".measure")
_STD_KEYS = ("rise", "fall", "cross", "from", "to", "val", "at", "td")
_WINDOW_KINDS = {"max": "max", "min": "min", "max_at": "max_at", "min_at": "min_at", "pp": "pp",
                 "avg": "avg", "rms": "rms", "integ": "integ"}


@dataclass(frozen=True)
class _Item:
    """A word (``value`` None) or ``key=value`` of a .meas line."""

    key: str
    value: str | None = None
    value_is_expr: bool = False


def _tokens(text: str, loc: Location | None) -> list[tuple[str, str]]:
    """(kind, text) tokens: "word" (a "(...)" group stays attached, as ngspice's
    gettok keeps it), "expr" ({...} or '...'), "="; blanks and commas outside
    parentheses separate."""
    toks: list[tuple[str, str]] = []
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if ch.isspace() or ch == ",":
            i += 1
        elif ch == "=":
            toks.append(("=", "="))
            i += 1
        elif ch in "{'":
            close = "}" if ch == "{" else "'"
            j = text.find(close, i + 1)
            if j < 0:
                raise NetlistError(f".meas: unterminated {ch!r} in {text[i:]!r}", loc)
            toks.append(("expr", text[i + 1:j].strip()))
            i = j + 1
        else:
            j, depth = i, 0
            while j < n:
                c = text[j]
                if c == "(":
                    depth += 1
                elif c == ")":
                    depth -= 1
                elif depth <= 0 and (c.isspace() or c in ",={'"):
                    break
                j += 1
            if depth > 0:
                raise NetlistError(f".meas: unbalanced '(' in {text[i:]!r}", loc)
            toks.append(("word", text[i:j]))
            i = j
    return toks


def _items(text: str, loc: Location | None) -> list[_Item]:
    toks = _tokens(text, loc)
    items: list[_Item] = []
    k = 0
    while k < len(toks):
        kind, t = toks[k]
        if kind == "=":
            raise NetlistError(f".meas: '=' without a name before it in {text!r}", loc)
        if k + 1 < len(toks) and toks[k + 1][0] == "=":
            if kind != "word":
                raise NetlistError(f".meas: expected a name before '=', got {{{t}}}", loc)
            if k + 2 >= len(toks) or toks[k + 2][0] == "=":
                raise NetlistError(f".meas: {t}= needs a value", loc)
            vkind, value = toks[k + 2]
            items.append(_Item(t, value, vkind == "expr"))
            k += 3
        else:
            if kind == "expr":
                raise NetlistError(f".meas: unexpected {{{t}}}", loc)
            items.append(_Item(t))
            k += 1
    return items


def meas_analysis(text: str) -> str | None:
    """The analysis a ``.meas`` line is for (``"ac"``, ``"tran"``, ``"dc"`` …, lower-case),
    or None when the line has no second word. For the netlist parser: only ``ac``
    lines are :func:`parse_meas`-ed, the others are noted as ignored."""
    words = text.split()
    return words[1].lower() if len(words) > 1 else None


def _num(item: _Item, what: str, loc: Location | None) -> Num:
    assert item.value is not None
    if item.value_is_expr:
        return Expr(item.value)
    try:
        return parse_value(item.value)
    except NetlistError:
        if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", item.value):
            return Expr(item.value)  # a parameter name, as ngspice's numparam reads it
        raise NetlistError(f".meas: {what}: expected a number or {{expression}}, got {item.value!r}",
                           loc) from None


def _probe(text: str, what: str, loc: Location | None) -> Probe:
    try:
        return parse_probe(text)
    except ProbeError as exc:
        raise NetlistError(f".meas: {what}: {exc.message}", loc) from None


def _condition(items: Sequence[_Item], what: str, loc: Location | None, *,
               probe: Probe | None = None, value: Num | None = None,
               allow_at: bool = False, need_val: bool = False) -> Crossing:
    """Read the ``RISE= FALL= CROSS= FROM= TO= VAL= AT=`` items of a condition."""
    event: Event | None = None
    count: int | Literal["last"] | None = None
    start = stop = at = None
    seen: set[str] = set()
    for it in items:
        key = it.key.lower()
        if it.value is None:
            hint = " (write CROSS=LAST)" if key == "last" else ""
            if key == "at":
                hint = " (write AT=f; ngspice requires the '=')"
            raise NetlistError(f".meas: {what}: unexpected {it.key!r}{hint}", loc)
        if key not in _STD_KEYS:
            raise NetlistError(f".meas: {what}: unknown {it.key}= (expected "
                               f"{'VAL= ' if need_val else ''}RISE= FALL= CROSS= FROM= TO=)", loc)
        if key in seen:
            raise NetlistError(f".meas: {what}: {it.key}= given twice", loc)
        seen.add(key)
        if key == "td":
            raise NetlistError(f".meas: {what}: TD= (a delay) applies to transient measurements", loc)
        if key in ("rise", "fall", "cross"):
            if event is not None:
                raise NetlistError(f".meas: {what}: give only one of RISE=, FALL=, CROSS=", loc)
            event = key  # type: ignore[assignment]
            if it.value.lower() == "last" and not it.value_is_expr:
                count = "last"
            else:
                try:
                    n = parse_value(it.value) if not it.value_is_expr else None
                except NetlistError:
                    n = None
                if n is None or n != int(n) or n < 1:
                    raise NetlistError(f".meas: {what}: {it.key}= must be a positive integer or LAST, "
                                       f"got {it.value!r}", loc)
                count = int(n)
        elif key == "from":
            start = _num(it, f"{what} FROM", loc)
        elif key == "to":
            stop = _num(it, f"{what} TO", loc)
            if isinstance(stop, float) and stop <= 0:
                raise NetlistError(f".meas: {what}: TO= must be > 0 Hz (ngspice would read TO=0 "
                                   "as no limit)", loc)
        elif key == "val":
            if allow_at and not need_val:
                raise NetlistError(f".meas: {what}: AT= takes no VAL=", loc)
            if not need_val:
                raise NetlistError(f".meas: {what}: VAL= belongs to TRIG/TARG (write WHEN P=val)", loc)
            value = _num(it, f"{what} VAL", loc)
        elif key == "at":
            if not allow_at:
                raise NetlistError(f".meas: {what}: AT= is not allowed here", loc)
            at = _num(it, f"{what} AT", loc)
    if isinstance(start, float) and isinstance(stop, float) and start > stop:
        raise NetlistError(f".meas: {what}: FROM={start:g} is above TO={stop:g}", loc)
    if at is not None:
        if probe is not None or event is not None or value is not None:
            raise NetlistError(f".meas: {what}: AT= excludes a vector, VAL= and RISE/FALL/CROSS", loc)
        if start is not None or stop is not None:
            raise NetlistError(f".meas: {what}: AT= excludes FROM= and TO=", loc)
        return Crossing(None, at=at)
    if need_val and value is None:
        raise NetlistError(f".meas: {what}: VAL= is missing", loc)
    return Crossing(probe, value, event, count, start, stop)


def _split_when(items: Sequence[_Item], what: str, loc: Location | None) -> Crossing:
    """``WHEN Q=val [conditions]``: the first item is ``Q=val``."""
    if not items or items[0].value is None:
        raise NetlistError(f".meas: {what}: expected WHEN P=value", loc)
    first = items[0]
    if first.key.lower() in _STD_KEYS:
        raise NetlistError(f".meas: {what}: expected WHEN P=value, got {first.key}=", loc)
    probe = _probe(first.key, what, loc)
    assert first.value is not None
    if not first.value_is_expr and re.fullmatch(r"\s*[A-Za-z]\w*\s*\(.*\)\s*", first.value):
        raise NetlistError(f".meas: {what}: comparing two vectors ({first.key}={first.value}) "
                           "is not supported", loc)
    return _condition(items[1:], what, loc, probe=probe, value=_num(first, f"{what} value", loc))


def parse_meas(text: str, location: Location | None = None) -> Measurement:
    """Parse one ``.meas ac`` / ``.measure ac`` logical line (``+`` continuations joined).

    Raises :class:`~analyzer.errors.NetlistError` (with ``location``) for anything
    outside the forms of the module docstring. Values written as expressions stay
    unevaluated (:class:`Expr`), to be evaluated with each run's parameters.
    """
    loc = location
    items = _items(text, loc)
    if not items or items[0].key.lower() not in _MEAS_HEADS or items[0].value is not None:
        raise NetlistError("not a .meas line", loc)
    if len(items) < 2 or items[1].value is not None:
        raise NetlistError(".meas: expected '.meas ac NAME ...'", loc)
    analysis = items[1].key.lower()
    if analysis != "ac":
        raise NetlistError(f".meas {items[1].key}: only .meas ac is evaluated here", loc)
    if len(items) < 3:
        raise NetlistError(".meas ac: expected a result name", loc)
    head = items[2]
    # ngspice glues "name param='...'" the same way: PARAM=expr is the function
    if len(items) == 3 and head.value is None:
        raise NetlistError(f".meas ac {head.key}: expected FIND, WHEN, MAX, MIN, PP, AVG, RMS, INTEG, "
                           "TRIG/TARG or PARAM=", loc)
    if head.value is not None:
        raise NetlistError(f".meas ac: expected a result name, got {head.key}=", loc)
    name = head.key.lower()
    if not re.fullmatch(r"[a-z_][a-z0-9_]*", name):
        raise NetlistError(f".meas ac: invalid result name {head.key!r}", loc)
    fn_item, rest = items[3], items[4:]
    fn = fn_item.key.lower()
    what = f"{name} {fn_item.key.upper()}"
    base = dict(name=name, text=text.strip(), location=loc)

    if fn == "param" and fn_item.value is not None:
        if rest:
            raise NetlistError(f".meas ac {name}: unexpected text after PARAM=", loc)
        return Measurement(kind="param", expr=fn_item.value, **base)
    if fn_item.value is not None:
        raise NetlistError(f".meas ac {name}: unexpected {fn_item.key}=", loc)
    if fn in ("deriv", "derivative", "err", "err1", "err2", "err3", "delay"):
        raise NetlistError(f".meas ac {name}: {fn_item.key.upper()} is not supported "
                           "(ngspice-39 does not compute it either)", loc)

    if fn == "find":
        if not rest or rest[0].value is not None:
            raise NetlistError(f".meas ac {what}: expected FIND P AT=f or FIND P WHEN Q=val", loc)
        probe = _probe(rest[0].key, what, loc)
        tail = rest[1:]
        if not tail:
            raise NetlistError(f".meas ac {what}: expected AT=f or WHEN Q=val after {rest[0].key}", loc)
        if tail[0].key.lower() == "when" and tail[0].value is None:
            return Measurement(kind="find_when", probe=probe,
                               when=_split_when(tail[1:], f"{what} WHEN", loc), **base)
        cond = _condition(tail, what, loc, allow_at=True)
        if cond.at is None or len(tail) != 1:
            raise NetlistError(f".meas ac {what}: expected FIND P AT=f (FROM/TO do not apply to AT)", loc)
        return Measurement(kind="find_at", probe=probe, at=cond.at, **base)
    if fn == "when":
        return Measurement(kind="when", when=_split_when(rest, what, loc), **base)
    if fn in _WINDOW_KINDS:
        if not rest or rest[0].value is not None:
            raise NetlistError(f".meas ac {what}: expected {fn_item.key.upper()} P [FROM=f1] [TO=f2]", loc)
        probe = _probe(rest[0].key, what, loc)
        cond = _condition(rest[1:], what, loc)
        if cond.event is not None:
            raise NetlistError(f".meas ac {what}: RISE/FALL/CROSS do not apply", loc)
        return Measurement(kind=_WINDOW_KINDS[fn], probe=probe, start=cond.start, stop=cond.stop,  # type: ignore[arg-type]
                           **base)
    if fn in ("trig", "targ"):
        if fn == "targ":
            raise NetlistError(f".meas ac {name}: TRIG must come before TARG", loc)
        k = next((j for j, it in enumerate(rest) if it.key.lower() == "targ" and it.value is None), None)
        if k is None:
            raise NetlistError(f".meas ac {name}: TRIG without TARG", loc)
        return Measurement(kind="trig_targ", trig=_trig_targ(rest[:k], f"{name} TRIG", loc, True),
                           targ=_trig_targ(rest[k + 1:], f"{name} TARG", loc, False), **base)
    raise NetlistError(f".meas ac {name}: unknown function {fn_item.key!r} (expected FIND, WHEN, MAX, "
                       "MIN, MAX_AT, MIN_AT, PP, AVG, RMS, INTEG, TRIG/TARG or PARAM=)", loc)


def _trig_targ(items: Sequence[_Item], what: str, loc: Location | None, trig: bool) -> Crossing:
    if items and items[0].value is None:
        probe = _probe(items[0].key, what, loc)
        cond = _condition(items[1:], what, loc, probe=probe, need_val=True)
        if cond.event is None:
            raise NetlistError(f".meas: {what}: RISE=, FALL= or CROSS= must be given", loc)
        return cond
    if not trig:
        if any(it.key.lower() == "at" for it in items):
            raise NetlistError(f".meas: {what}: TARG AT= is not supported (ngspice-39 crashes on it)", loc)
        raise NetlistError(f".meas: {what}: expected TARG P VAL=v RISE|FALL|CROSS=n", loc)
    cond = _condition(items, what, loc, allow_at=True)
    if cond.at is None:
        raise NetlistError(f".meas: {what}: expected TRIG P VAL=v RISE|FALL|CROSS=n or TRIG AT=f", loc)
    return cond
