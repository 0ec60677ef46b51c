"""Stage 2 of the parser: the ``.subckt`` / ``.ends`` structure of the logical lines
(nested definitions, lexically scoped) and ``name=value`` parameter lists."""
from __future__ import annotations

import re
from dataclasses import dataclass

from ...errors import Location, NetlistError
from ..elements import canonical_node
from ..expr import RESERVED_NAMES
from .lexer import _Line, _Tok
from .reader import MAX_NESTING

#: most elements a netlist may flatten to (subcircuit instances expanded); checked
#: before expanding, from the count of each definition's elements and instances
MAX_ELEMENTS = 5_000_000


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
    has_params: bool | None = None  # the body has .param lines (cached)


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


def _instance_target(line: _Line, block: _Block) -> "_Subckt | None":
    """The subcircuit an ``X`` line instantiates, None if the line is malformed (the
    expansion then reports it)."""
    # (the same split as elem_X: "X1 a b sub params:" names sub, not "params:")
    try:
        pos, _ = _split_params(line, line.toks[1:], line.toks[0].text)
    except NetlistError:
        return None
    return block.lookup(pos[-1].text.lower()) if pos else None


def _flat_size(block: _Block, chain: tuple[_Subckt, ...], sizes: dict[int, int]) -> int:
    """Elements ``block`` flattens to: its element lines plus, for every instance, the
    size of its subcircuit, memoised per definition in ``sizes`` (which subcircuit an
    ``X`` names does not depend on parameters, so the count is exact; it is integer
    arithmetic over the definitions, however large the result). Recursive and too-deep
    instances count 0 here: the expansion reports them."""
    total = 0
    for line in block.lines:
        lead = line.head[:1]  # ("" for a line led by an empty {} expression)
        if lead == ".":
            continue
        if lead != "x":
            total += 1
            continue
        sub = _instance_target(line, block)
        if sub is None or sub in chain or len(chain) >= MAX_NESTING:
            continue
        n = sizes.get(id(sub))
        if n is None:
            assert sub.body is not None
            n = sizes[id(sub)] = _flat_size(sub.body, chain + (sub,), sizes)
        total += n
    return total


def check_element_budget(top: _Block, limit: int = MAX_ELEMENTS) -> None:
    """Refuse, before expanding anything, a netlist that flattens to more than ``limit``
    elements (10 instances per level, 8 levels: 10**8 elements from 100 lines), naming
    the top-level instance that contributes most."""
    sizes: dict[int, int] = {}
    total = _flat_size(top, (), sizes)
    if total <= limit:
        return
    worst, worst_n = None, -1
    for line in top.lines:
        if line.head[:1] == "x":
            sub = _instance_target(line, top)
            n = sizes.get(id(sub), 0) if sub is not None else 0
            if n > worst_n:
                worst, worst_n = (line, sub), n
    message = (f"the netlist flattens to {total:,} elements with its subcircuit instances "
               f"expanded; at most {limit:,} are allowed (MAX_ELEMENTS)")
    if worst is None or worst[1] is None:
        raise NetlistError(message)
    line, sub = worst
    raise NetlistError(f"{line.toks[0].text}: subckt {sub.name!r} flattens to {worst_n:,} elements, "
                       + message.replace("the netlist", "and the netlist", 1), line.loc)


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
