"""``.func`` (user functions) and ``.global`` (nodes shared by every subcircuit), as
ngspice-39 reads them."""
from __future__ import annotations

import re

from ...errors import NetlistError
from ..elements import canonical_node
from ..expr import BUILTIN_FUNCTIONS, RESERVED_NAMES, UserFunction
from .lexer import _Line
from .subckt import _IDENT_RE

#: ``.func name(a, b) = {body}``; ``=`` optional, the body braced, quoted or bare
_FUNC_RE = re.compile(r"\.func\s+(?P<name>[^\s(]+)\s*\((?P<args>[^()]*)\)\s*=?\s*(?P<body>.*)\Z",
                      re.IGNORECASE | re.DOTALL)


def parse_func(line: _Line) -> UserFunction:
    """The :class:`UserFunction` of a ``.func`` line (names lower-case, the body without
    its braces or quotes; checked when called, as ngspice does)."""
    m = _FUNC_RE.match(line.text.strip())
    usage = "expected '.func name(arg, ...) = {expression}'"
    if m is None:
        raise NetlistError(f".func: {usage}", line.loc)
    name = m.group("name")
    if not _IDENT_RE.match(name):
        raise NetlistError(f".func: invalid function name {name!r}", line.loc)
    key = name.lower()
    if key in BUILTIN_FUNCTIONS or key in RESERVED_NAMES or key in ("v", "i"):
        raise NetlistError(f".func {name}: a built-in function and cannot be redefined", line.loc)
    args_text = m.group("args").strip()
    args = tuple(a.strip().lower() for a in args_text.split(",")) if args_text else ()
    for a in args:
        if not _IDENT_RE.match(a):
            raise NetlistError(f".func {name}: invalid argument name {a!r}", line.loc)
    if len(set(args)) != len(args):
        raise NetlistError(f".func {name}: an argument is named twice", line.loc)
    body = m.group("body").strip()
    if len(body) >= 2 and (body[0], body[-1]) in (("{", "}"), ("'", "'")):
        body = body[1:-1].strip()
    if not body:
        raise NetlistError(f".func {name}: {usage}", line.loc)
    return UserFunction(key, args, body)


def global_nodes(lines: list[_Line]) -> frozenset[str]:
    """The nodes named by the top level's ``.global`` lines (ground left out: it is
    global anyway)."""
    nodes: set[str] = set()
    for line in lines:
        if line.head == ".global":
            words = line.text.split()[1:]
            if not words:
                raise NetlistError(".global needs node names", line.loc)
            nodes.update(n for n in map(canonical_node, words) if n != "0")
    return frozenset(nodes)
