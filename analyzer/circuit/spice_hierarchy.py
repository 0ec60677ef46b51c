"""Export a netlist for ngspice keeping its hierarchy: ``.subckt`` definitions, ``X``
instances, ``.param`` / ``.func`` lines and ``{expressions}`` as written, so that the deck
reads (and edits) like its source. ``analyzer export-spice --keep-hierarchy``.

It works on the source's logical lines (``.include`` and ``.lib`` sections inlined,
comments and ``.control`` blocks dropped), not on the flattened circuit:

- each ideal transformer ``Nname p+ p- s+ s- ratio`` becomes an instance
  ``XNname p+ p- s+ s- <ntx> params: n={ratio}`` of one generated subcircuit::

      .subckt analyzer_ntx p1 p2 s1 s2 params: n=1
      E1 p1 mid s1 s2 {n}          V(p1) - V(mid) = n·V(s1, s2)
      V1 mid p2 0                  0 V: senses the primary current
      F1 s1 s2 V1 {-n}             the current into s1 is -n·I_p
      .ends analyzer_ntx

  the same E + 0 V V + F as the flat export (:mod:`.spice`);
- ngspice-39 has no ``pi`` in expressions: it is written as 3.141592653589793;
- for the DC operating point ngspice solves first, ``.options rshunt=1e12`` adds 1 TΩ
  from every node to ground, subcircuit-internal nodes too (the flat export's
  ``Rleak_*`` resistors; left out when the deck sets ``rshunt`` itself);
- ``.subckt`` definitions are written before the lines of the block that holds them
  (SPICE does not care where), nested ones nested, as ngspice-39 accepts them.

The caller validates the deck by parsing it first (``export_ngspice`` refusals such as
hysteretic inductors apply unchanged): this module assumes a deck that parses.
"""
from __future__ import annotations

import os
import re

from ..inputs import InputReader
from .netlist.lexer import _Line, _Tok
from .netlist.reader import _Reader
from .netlist.subckt import _Block, _collect, _split_params

__all__ = ["export_hierarchical"]

_PI_RE = re.compile(r"(?<![A-Za-z0-9_.])pi(?![A-Za-z0-9_(])", re.IGNORECASE)
PI_TEXT = "3.141592653589793"
LEAK = "1e12"


def _expr_text(tok: _Tok, braced: bool) -> str:
    text = _PI_RE.sub(PI_TEXT, tok.text)
    return f"{{{text}}}" if braced else text


def _line_text(line: _Line) -> str:
    """The line as written, but ``pi`` replaced inside expressions (``{...}`` / ``'...'``
    and values after ``=``), where ngspice-39 would not know it."""
    if "pi" not in line.text.lower() or line.words is not None and "{" not in line.text:
        return line.text  # (a plain line has no expression)
    toks = line.toks
    out = []
    for k, t in enumerate(toks):
        if t.kind == "expr":
            out.append(_expr_text(t, True))
        elif t.kind == "word" and k > 0 and toks[k - 1].kind == "=":
            out.append(_expr_text(t, False))
        else:
            out.append(t.text)
    return " ".join(out).replace(" = ", "=")


def _value_text(tok: _Tok) -> str:
    return _expr_text(tok, tok.kind == "expr")


def _all_subckt_names(block: _Block, names: set[str]) -> set[str]:
    for key, sub in block.defs.items():
        names.add(key)
        _all_subckt_names(sub.body, names)
    return names


class _Writer:
    def __init__(self, ntx: str):
        self.ntx = ntx
        self.transformers = 0

    def block(self, block: _Block, indent: str) -> list[str]:
        out: list[str] = []
        for sub in block.defs.values():
            defaults = " ".join(f"{n}={_value_text(t)}" for n, t in sub.defaults)
            header = f".subckt {sub.name} {' '.join(sub.ports)}".rstrip()
            out.append(f"{indent}{header}" + (f" params: {defaults}" if defaults else ""))
            out += self.block(sub.body, indent + "  ")
            out.append(f"{indent}.ends {sub.name}")
        taken = {l.head for l in block.lines if not l.head.startswith(".")}
        for line in block.lines:
            if line.head.startswith("n"):
                out.append(indent + self.transformer(line, taken))
            else:
                out.append(indent + _line_text(line))
        return out

    def transformer(self, line: _Line, taken: set[str]) -> str:
        toks = line.toks
        name = toks[0].text
        args = toks[1:]
        if len(args) == 7:  # "Nname p+ p- s+ s- ratio = r"
            args = args[:4] + args[6:]
        xname, k = f"X{name}", 1
        while xname.lower() in taken:
            k += 1
            xname = f"X{name}_{k}"
        taken.add(xname.lower())
        self.transformers += 1
        nodes = " ".join(t.text for t in args[:4])
        return f"{xname} {nodes} {self.ntx} params: n={_value_text(args[4])}"


def export_hierarchical(path: str, title: str | None = None, *, inputs: InputReader | None = None) -> str:
    """The ngspice deck of the netlist file ``path`` with its hierarchy kept (see the
    module docstring). ``inputs`` reads the file and its includes (its path policy);
    ``title`` replaces the file's first line when given."""
    inputs = inputs if inputs is not None else InputReader()
    text = inputs.read(path, what="netlist", confine=False).text
    reader = _Reader(inputs)
    first = reader.read(text, path, has_title=True, stack=(os.path.realpath(path),))
    top, _ = _collect(reader.lines, 0, None, None)
    names = _all_subckt_names(top, set())
    ntx, k = "analyzer_ntx", 1
    while ntx in names:
        k += 1
        ntx = f"analyzer_ntx{k}"
    writer = _Writer(ntx)
    body = writer.block(top, "")
    shown = " ".join((title if title is not None else first).splitlines()).strip() or "analyzer circuit"
    out = [shown, "* ngspice deck exported by analyzer (export-spice --keep-hierarchy): .subckt, X,",
           "* .param and expressions as in the source"]
    if writer.transformers:
        out += [
            "* ideal transformer N: V(p1,p2) = n*V(s1,s2), the current into s1 is -n times the one into p1",
            f".subckt {ntx} p1 p2 s1 s2 params: n=1",
            "E1 p1 mid s1 s2 {n}",
            "V1 mid p2 0",
            "F1 s1 s2 V1 {-n}",
            f".ends {ntx}",
        ]
    if not _sets_rshunt(top):
        out += [f"* rshunt: {LEAK} ohm from every node to ground, only so that the DC operating point",
                "* converges (floating nodes at DC); negligible in the AC results",
                f".options rshunt={LEAK}"]
    out += body
    out.append(".end")
    return "\n".join(out) + "\n"


def _sets_rshunt(top: _Block) -> bool:
    for line in top.lines:
        if line.head in (".options", ".option", ".opt"):
            _, pairs = _split_params(line, line.toks[1:], line.toks[0].text)
            if any(n == "rshunt" for n, _ in pairs):
                return True
    return False
