"""The netlist parser's entry points: :func:`parse` (text) and :func:`parse_file`."""
from __future__ import annotations

import gc
import os
from dataclasses import dataclass
from typing import Mapping

from ...errors import NetlistError
from ...inputs import InputError, InputReader
from ..builder import Circuit
from .flatten import _Builder
from .functions import global_nodes
from .reader import MAX_LINES, _Reader
from .scope import _Ctx
from .subckt import MAX_ELEMENTS, _collect, check_element_budget


def parse(text: str, filename: str | None = None, *, inputs: InputReader | None = None,
          max_elements: int = MAX_ELEMENTS, max_lines: int = MAX_LINES,
          keep_statements: bool = False) -> Circuit:
    """Parse netlist ``text`` into a flat :class:`Circuit`.

    ``filename`` is used in error locations and as the base directory for
    ``.include``. ``inputs`` reads the included files (its path policy, size caps and
    cache; its ``files`` then list them); ``max_elements`` bounds the flattened circuit
    (checked before any subcircuit is expanded) and ``max_lines`` the logical lines with
    includes expanded. Raises :class:`NetlistError` with ``Location(file, line)``.
    Comment lines ``* analyzer: ...`` (written by ``analyzer build``) are kept in
    ``Circuit.notes``; every other comment is dropped. The statements are kept in
    ``Circuit.statements`` (for :func:`restamp`) when the deck has ``.step`` lines or
    ``keep_statements`` is true.
    """
    # The parse allocates a few objects per line and keeps nearly all of them: the
    # cyclic garbage collector would only rescan them again and again (about a
    # quarter of the time for a 6,000-line deck, and a growing share for larger
    # ones), so it is paused meanwhile; whatever cycles the parse leaves (e.g. from
    # an error) are collected by a later full collection.
    paused = gc.isenabled()
    if paused:
        gc.disable()
    try:
        reader = _Reader(inputs, max_lines)
        stack = (os.path.realpath(filename),) if filename else ()
        title = reader.read(text, filename, has_title=True, stack=stack)
        top, _ = _collect(reader.lines, 0, None, None)
        check_element_budget(top, max_elements)
        statements = _Statements(top, title, tuple(reader.notes))
        circuit = _build(statements, {})
        if keep_statements or circuit.steps:
            circuit.statements = statements
    finally:
        if paused:
            # Its objects are all young: left there, the collector would scan them at the
            # next young collection, again in the middle generation, and again in a full
            # one (about 3 s for a 1,000,000-element deck). Frozen and unfrozen they go
            # straight to the oldest generation, scanned only by the next full collection.
            gc.freeze()
            gc.unfreeze()
            gc.enable()
    return circuit


def parse_file(path: str | os.PathLike[str], *, inputs: InputReader | None = None,
               max_elements: int = MAX_ELEMENTS, keep_statements: bool = False) -> Circuit:
    """Read and parse a netlist file: UTF-8 (UTF-16/32 and binary files are refused
    naming what they are), a regular file of at most
    :data:`~analyzer.inputs.MAX_INPUT_BYTES`. ``inputs``: see :func:`parse`; the file
    named here is read through it too, outside its path policy."""
    name = os.fspath(path)
    inputs = inputs if inputs is not None else InputReader()
    try:
        text = inputs.read(name, what="netlist", confine=False).text
    except InputError as exc:
        raise NetlistError(exc.message, exc.location) from None
    return parse(text, filename=name, inputs=inputs, max_elements=max_elements,
                 keep_statements=keep_statements)


@dataclass(frozen=True)
class _Statements:
    """What the reader and the structure stage made of a deck: enough to flatten it again."""

    top: object  # the top-level _Block
    title: str
    notes: tuple[str, ...]


def _build(statements: _Statements, params: Mapping[str, float]) -> Circuit:
    """Flatten the statements into a checked :class:`Circuit`; ``params`` (lower-case
    names) are fixed at the top level: they win over the deck's ``.param`` of that name,
    as an instance's ``p=v`` wins over a body's."""
    circuit = Circuit(statements.title)
    circuit.notes.extend(statements.notes)  # the `* analyzer:` lines (data for the commands)
    builder = _Builder(circuit)
    top = _Ctx(statements.top, "", {}, dict(params), fixed=frozenset(params),
               globals=global_nodes(statements.top.lines))
    builder.expand(top)
    circuit.params = dict(top.env)
    if builder.rshunt is not None:  # ngspice: a resistor from every node to ground
        _add_rshunt(circuit, *builder.rshunt)
    circuit.resolve_references()
    return circuit


def restamp(circuit: Circuit, params: Mapping[str, float]) -> Circuit:
    """The circuit of the same deck with the top-level parameters ``params`` (name ->
    value; names case-insensitive) set, as one run of ``.step`` sets them: the kept
    statements are flattened again (every element value re-evaluated in the new
    parameter environment; the files are not read or tokenized again). The result
    has no ``statements``; ``circuit`` must have them (parsed with ``.step`` lines or
    ``keep_statements=True``). An element value the new parameters make invalid raises
    :class:`NetlistError` at its line, naming the parameters."""
    if circuit.statements is None:
        raise ValueError("circuit was parsed without keep_statements")
    fixed = {k.lower(): float(v) for k, v in params.items()}
    try:
        return _build(circuit.statements, fixed)
    except NetlistError as exc:
        shown = " ".join(f"{k}={v:g}" for k, v in fixed.items())
        raise NetlistError(f"{exc.message} (with {shown})", exc.location) from None


def _add_rshunt(circuit: Circuit, value: float, loc) -> None:
    """``.options rshunt=R``: ``Rshunt_<node>`` of ``value`` ohms from every node to ground
    (ngspice's ``rshunt``), named clear of the deck's own elements."""
    from ..elements import Resistor

    taken = {e.key for e in circuit}
    for node in circuit.nodes:
        name, k = f"Rshunt_{node}", 1
        while name.lower() in taken:
            k += 1
            name = f"Rshunt_{node}_{k}"
        taken.add(name.lower())
        circuit.add(Resistor(name, node, "0", value, location=loc))
