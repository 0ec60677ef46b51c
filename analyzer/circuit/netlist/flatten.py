"""Stage 3 of the parser: flatten the statements into a :class:`Circuit`, expanding
subcircuit instances, evaluating parameters and checking every element line."""
from __future__ import annotations

import re
from collections import ChainMap
from typing import Mapping

from ...errors import Location, NetlistError
from ..builder import Circuit
from ..elements import (
    CCCS, CCVS, VCCS, VCVS, Capacitor, Coupling, CurrentSource, Element, IdealTransformer,
    Inductor, Resistor, VoltageSource,
)
from ..expr import evaluate_lower
from ..frequencies import AcSpec, ac_point_count
from .fastpath import _PLAIN_ELEMENTS, _nonlinear_word, _PlainLines
from .lexer import _Line, _Tok, parse_value
from .reader import MAX_NESTING
from .scope import _Ctx, _check_name
from .subckt import _IDENT_RE, _split_params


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


class _Builder(_PlainLines):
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
        # ours: "Lname n1 n2 value loss_factor=eta", a hysteretic inductor L/(1 + j*eta)
        usage = f"{name[0].upper()}name n1 n2 value [loss_factor=eta]"
        eta = 0.0
        if len(args) == 6 and args[3].kind == "word" and args[3].text.lower() == "loss_factor" \
                and args[4].kind == "=":
            eta = self.value(args[5], line, ctx, f"{name}: loss_factor")
            if eta < 0:
                raise NetlistError(f"{name}: loss_factor must be >= 0, got {eta!r}", line.loc)
            args = args[:3]
        self.arity(line, name, args, 3, usage)
        n1, n2 = ctx.node(args[0], line, name), ctx.node(args[1], line, name)
        v = self.value(args[2], line, ctx, f"{name}: inductance")
        self.add(Inductor(ctx.name(name), n1, n2, v, eta, location=line.loc))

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
        # The caller's parameters are final once its .param lines ran (expand evaluates
        # them first), so the child layers its own over them instead of copying them
        # all (a copy per instance made 50k .param + 50k X lines quadratic: 47 s), and
        # a body that defines none shares them.
        assert sub.body is not None
        parent = ctx.env
        if sub.has_params is None:
            sub.has_params = any(l.head == ".param" for l in sub.body.lines)
        if not sub.defaults and not sub.has_params:
            env = parent
        else:
            env = ChainMap({}, *parent.maps) if isinstance(parent, ChainMap) else ChainMap({}, parent)
        for pname, tok in sub.defaults:
            if pname in overrides:
                env[pname] = overrides[pname]
            else:
                env[pname] = self.param_value(tok, _Line("", sub.loc), env, f".subckt {sub.name}: {pname}")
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


#: general handler of each element letter
_ELEMENTS = {letter: getattr(_Builder, f"elem_{letter}") for letter in "RCLKVIEGFHNX"}


def _locate(exc: NetlistError, line: _Line) -> None:
    """Re-raise ``exc``, giving a location-less one (from expr, canonical_node) ``line``'s."""
    if exc.location is None:
        raise type(exc)(exc.message, line.loc) from None
    raise exc

