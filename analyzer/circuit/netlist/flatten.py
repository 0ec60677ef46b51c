"""Stage 3 of the parser: flatten the statements into a :class:`Circuit`, expanding
subcircuit instances, evaluating parameters and checking every element line."""
from __future__ import annotations

import math
import re
from collections import ChainMap
from typing import Mapping

from ...errors import Location, NetlistError
from ..builder import Circuit
from ..elements import (
    CCCS, CCVS, VCCS, VCVS, Capacitor, Coupling, CurrentSource, Element, IdealTransformer,
    Inductor, Resistor, VoltageSource,
)
from ..expr import evaluate_lower, function_key
from ..frequencies import AcSpec, ac_point_count
from .fastpath import _PLAIN_ELEMENTS, _nonlinear_word, _PlainLines
from .behavioural import is_value_form, value_source
from .functions import parse_func
from .lexer import _Line, _Tok, parse_value
from .reader import MAX_NESTING
from .scope import _Ctx, _check_name
from .steps import parse_step
from .subckt import _IDENT_RE, _split_params


#: dot-commands of other analyses or of output that do not change the AC circuit:
#: accepted, and each kind named once on stderr (a note), never silently
_IGNORED_DOT = {
    ".op": "the operating point is not computed", ".tran": "transient analysis is not supported",
    ".dc": "DC sweeps are not supported",
    ".print": "output is chosen with --probe / -o", ".plot": "output is chosen with --probe / --plot",
    ".probe": "output is chosen with --probe", ".save": "every vector is kept",
    ".model": "no element here uses a model", ".ic": "initial conditions do not affect AC analysis",
    ".nodeset": "initial guesses do not affect AC analysis", ".width": "output width",
    ".four": "Fourier analysis (of a transient) is not supported",
    ".temp": "no element here depends on temperature (tc1/tc2 are refused)",
}
_OPTIONS = frozenset({".options", ".option", ".opt"})
#: ngspice's value keywords of R, C and L
_VALUE_KEYWORDS = {"R": ("r", "resistance"), "C": ("c", "capacitance"), "L": ("l", "inductance")}
#: instance keywords with which ngspice changes an R, C or L value (refused: not modelled)
_VALUE_CHANGING = {
    "tc1": "temperature coefficients are not modelled", "tc2": "temperature coefficients are not modelled",
    "tc": "temperature coefficients are not modelled", "temp": "temperature effects are not modelled",
    "dtemp": "temperature effects are not modelled", "m": "multipliers are not supported",
    "scale": "scale factors are not supported", "ac": "separate AC resistances are not supported",
}


def _body_params(sub) -> set[str]:
    """Names a subcircuit body's own ``.param`` lines assign (lower-case)."""
    names: set[str] = set()
    for line in sub.body.lines:
        if line.head == ".param":
            _, pairs = _split_params(line, line.toks[1:], ".param")
            names.update(n for n, _ in pairs)
    return names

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
        self.rshunt: tuple[float, Location] | None = None  # .options rshunt=R
        self._noted: set[str] = set()

    def note(self, key: str, loc: Location, text: str) -> None:
        """Say once per ``key`` (on stderr, by the CLI) that input was accepted and ignored."""
        if key not in self._noted:
            self._noted.add(key)
            self.circuit.parse_notes.append((loc, text))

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
        for line in lines:  # user functions first: a .param may call them (ngspice-39)
            if line.head == ".func":
                try:
                    self.func_line(line, ctx)
                except NetlistError as exc:
                    _locate(exc, line)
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

    def func_line(self, line: _Line, ctx: _Ctx) -> None:
        fn = parse_func(line)
        key = function_key(fn.name)
        own = ctx.env.maps[0] if isinstance(ctx.env, ChainMap) else ctx.env  # this block's layer
        if key in own:
            raise NetlistError(f".func {fn.name}: defined twice in the same scope", line.loc)
        ctx.env[key] = fn  # type: ignore[assignment]  # (a key no parameter name can be)

    def param_line(self, line: _Line, ctx: _Ctx) -> None:
        pos, pairs = _split_params(line, line.toks[1:], ".param")
        if pos:
            raise NetlistError(f".param: expected name=value, got {line.rest_after(pos[0])!r}", line.loc)
        if not pairs:
            raise NetlistError(".param: expected name=value", line.loc)
        for name, tok in pairs:
            if name in ctx.fixed:  # the instance's p=v overrides the body's .param (ngspice-39)
                continue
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
        if head in (".param", ".func"):
            return
        if head == ".global":
            if ctx.path:
                raise NetlistError(".global inside a .subckt (write it at the top level)", line.loc)
            return
        if head in _IGNORED_DOT:
            self.note(head.removesuffix("ure"), line.loc,
                      f"{line.toks[0].text}: accepted and ignored ({_IGNORED_DOT[head]})")
            return
        if head in _OPTIONS:
            self.options_line(line, ctx)
            return
        if head in (".step", ".meas", ".measure"):
            if ctx.path:
                raise NetlistError(f"{line.toks[0].text} inside a .subckt", line.loc)
            if head == ".step":
                self.circuit.steps.append(parse_step(line.text, line.loc))
            else:
                self.circuit.measures.append((line.loc, line.text))
            return
        if head == ".ac":
            if ctx.path:
                raise NetlistError(".ac inside a .subckt", line.loc)
            self.ac_line(line, ctx)
        elif head == ".title":
            if ctx.path:
                raise NetlistError(".title inside a .subckt", line.loc)
            self.circuit.title = line.text[len(line.toks[0].text):].strip()
        else:
            word = line.toks[0].text
            raise NetlistError(f"unsupported dot-command {word if word.isprintable() else repr(word)}",
                               line.loc)

    def options_line(self, line: _Line, ctx: _Ctx) -> None:
        """``.options``: ``rshunt=R`` is honoured (a resistor R from every node to ground, as
        ngspice adds it; see :func:`~.parser.parse`); every other option is named in a note."""
        pos, pairs = _split_params(line, line.toks[1:], line.toks[0].text)
        ignored = [t.text for t in pos]
        for name, tok in pairs:
            if name == "rshunt":
                if ctx.path:
                    raise NetlistError(".options rshunt inside a .subckt", line.loc)
                value = self.param_value(tok, line, ctx.env, ".options rshunt")
                if not (math.isfinite(value) and value > 0):
                    raise NetlistError(f".options rshunt must be a positive resistance, got {value!r}",
                                       line.loc)
                self.rshunt = (value, line.loc)
            else:
                ignored.append(name)
        if ignored:
            shown = " ".join(w if w.isprintable() else repr(w) for w in ignored)
            self.circuit.parse_notes.append(
                (line.loc, f"{line.toks[0].text} {shown}: accepted and ignored (solver options "
                           "do not change the AC solution here)"))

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

    def _keywords(self, line: _Line, name: str, args: list[_Tok]) -> tuple[list[_Tok], dict[str, _Tok]]:
        """``n1 n2 [value] key=value ...``: the positional tokens and the keywords (lower-case)."""
        k = 0
        while k < len(args) and not (k + 1 < len(args) and args[k + 1].kind == "="):
            k += 1
        pos, kw = args[:k], {}
        while k < len(args):
            t = args[k]
            if t.kind != "word" or k + 2 >= len(args) or args[k + 1].kind != "=" or args[k + 2].kind == "=":
                raise NetlistError(f"{name}: expected key=value, got {line.rest_after(t)!r}", line.loc)
            key = t.text.lower()
            if key in kw:
                raise NetlistError(f"{name}: {t.text}= given twice", line.loc)
            kw[key] = args[k + 2]
            k += 3
        return pos, kw

    def _two_terminal(self, cls: type, what: str, line: _Line, ctx: _Ctx, name: str,
                      args: list[_Tok]) -> None:
        """R, C and L: ``name n1 n2 value`` or ``name n1 n2 r|c|l=value`` (ngspice's value
        keywords, also ``resistance= capacitance= inductance=``); C and L accept ``ic=``
        (no effect on AC analysis: a note), L ``loss_factor=`` (ours). Keywords that change
        the value in ngspice (``tc1 tc2 m scale ac temp dtemp``) are refused, not ignored."""
        letter = name[0].upper()
        usage = f"{letter}name n1 n2 value" + (" [loss_factor=eta]" if letter == "L" else "")
        pos, kw = (args, {}) if len(args) == 3 else self._keywords(line, name, args)
        value_keys = _VALUE_KEYWORDS[letter]
        given = [k for k in kw if k in value_keys]
        if len(pos) > 3 or (len(pos) < 3 and not given) or len(pos) < 2 or len(given) > 1 \
                or (given and len(pos) == 3):
            if len(pos) > 3:
                raise NetlistError(f"{name}: unexpected {line.rest_after(pos[3])!r} (expected '{usage}')",
                                   line.loc)
            if len(pos) == 3 or len(given) > 1:
                raise NetlistError(f"{name}: the {what} is given twice", line.loc)
            raise NetlistError(f"{name}: too few fields, expected '{usage}'", line.loc)
        n1, n2 = ctx.node(pos[0], line, name), ctx.node(pos[1], line, name)
        v = self.value(pos[2] if len(pos) == 3 else kw.pop(given[0]), line, ctx, f"{name}: {what}")
        eta = 0.0
        for key, tok in kw.items():
            if key == "ic" and letter in "CL":
                self.value(tok, line, ctx, f"{name}: IC")  # (a bad value is still an error)
                self.note("ic=", line.loc, f"{name}: IC= accepted and ignored (initial conditions do not "
                                           "affect AC analysis; noted once)")
            elif key == "loss_factor" and letter == "L":
                eta = self.value(tok, line, ctx, f"{name}: loss_factor")
                if eta < 0:
                    raise NetlistError(f"{name}: loss_factor must be >= 0, got {eta!r}", line.loc)
            elif key in _VALUE_CHANGING:
                raise NetlistError(f"{name}: {key}= is not supported ({_VALUE_CHANGING[key]}; "
                                   "ngspice would change the value with it)", line.loc)
            else:
                raise NetlistError(f"{name}: unknown keyword {key!r} (expected '{usage}')", line.loc)
        if letter == "L":
            self.add(Inductor(ctx.name(name), n1, n2, v, eta, location=line.loc))
        else:
            self.add(cls(ctx.name(name), n1, n2, v, location=line.loc))

    def elem_R(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        self._two_terminal(Resistor, "resistance", line, ctx, name, args)

    def elem_C(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        self._two_terminal(Capacitor, "capacitance", line, ctx, name, args)

    def elem_L(self, line: _Line, ctx: _Ctx, name: str, args: list[_Tok]) -> None:
        # ours: "Lname n1 n2 value loss_factor=eta", a hysteretic inductor L/(1 + j*eta)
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
        if is_value_form(name, args):  # VALUE={...}: built if linear, else refused
            value_source(self, line, ctx, name, args)
            return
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
        shared = [p for p in sub.ports if p in ctx.globals]
        if shared:
            raise NetlistError(f".subckt {sub.name}: port {shared[0]!r} is a .global node", sub.loc)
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
        declared = {p for p, _ in sub.defaults} | _body_params(sub)  # (ngspice-39: either)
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
            sub.has_params = any(l.head in (".param", ".func") for l in sub.body.lines)
        if not sub.defaults and not sub.has_params:
            env = parent
        else:
            env = ChainMap({}, *parent.maps) if isinstance(parent, ChainMap) else ChainMap({}, parent)
        for pname, tok in sub.defaults:
            if pname in overrides:
                env[pname] = overrides[pname]
            else:
                env[pname] = self.param_value(tok, _Line("", sub.loc), env, f".subckt {sub.name}: {pname}")
        env.update(overrides)  # also those only a body .param assigns
        local = sub.local
        if local is None:
            local = sub.local = frozenset(
                l.head for l in sub.body.lines
                if not l.head.startswith(".") and not l.head.startswith("x")
            )
        child = _Ctx(sub.body, path, dict(zip(sub.ports, nodes)), env, ctx.stack + (sub,), local,
                     frozenset(overrides), ctx.globals)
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

