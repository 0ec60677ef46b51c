"""The scope a statement is expanded in: the instance path of nested subcircuits, its
port map and parameters, and the names a netlist may use."""
from __future__ import annotations

import re
from collections import ChainMap
from dataclasses import dataclass

from ...errors import NetlistError
from ..elements import canonical_node
from .lexer import _Line, _Tok
from .subckt import _Block, _Subckt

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
    env: dict[str, float] | ChainMap[str, float]  # a child's own layered over its caller's
    stack: tuple[_Subckt, ...] = ()
    local: frozenset[str] = frozenset()  # lower-case element names of this body
    fixed: frozenset[str] = frozenset()  # parameters the instance line sets (they win, as in ngspice)
    globals: frozenset[str] = frozenset()  # .global nodes: the same node in every subcircuit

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
        return self.prefix + n if self.path and n not in self.globals else n

    def plain_node(self, word: str) -> str:
        """:meth:`node` of a word of a safe plain line (nothing to check)."""
        n = word.lower()  # (a word has no blanks to strip)
        if n == "0" or n == "gnd":
            return "0"
        ports = self.ports
        if n in ports:
            return ports[n]
        return self.prefix + n if self.path and n not in self.globals else n

    def name(self, local_name: str) -> str:
        return f"{local_name[0]}.{self.path}.{local_name}" if self.path else local_name

    def ref(self, local_name: str) -> str:
        """Name of an element referenced by K/F/H (renamed if defined in this body)."""
        return self.name(local_name) if local_name.lower() in self.local else local_name
