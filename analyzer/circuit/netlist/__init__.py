"""SPICE-dialect netlist parser and writer (package).

:func:`parse` turns netlist text into a flat :class:`~analyzer.circuit.Circuit`;
:func:`write` turns a circuit back into text that :func:`parse` reads as an equal
circuit. Every error is a :class:`~analyzer.errors.NetlistError` carrying the
``Location(file, line)`` of the offending logical line (for a ``+``-continued
line, its first physical line; for an included file, that file's name).

Dialect (standard SPICE unless marked *ours*):

* The first line is the title. ``*`` starts a comment line; ``;`` and ``$``
  followed by a blank (or at the end of a line) start an end-of-line comment.
  ``+`` continues the previous line (comment and blank lines may sit between).
  Names, nodes and keywords are case-insensitive; ground is ``0`` or ``gnd``.
  ``.end`` stops reading (in an included file it ends that file only).
* Numbers take the scale suffixes ``f p n u m k meg g t mil`` (and ``µ``);
  letters after the suffix are a unit and ignored: ``0.183uF``, ``1kohm``,
  ``9.099H``. As in every SPICE, ``m`` is milli, ``meg`` mega, and a bare ``F``
  is femto: ``1e-6F`` is 1e-21, not a microfarad.
* ``.param a=1 b={2*a}``: later parameters may use earlier ones; a bare value
  (``b=2*a``) is an expression too. Element values are numbers or ``{expr}``
  (also ``'expr'``). All ``.param`` lines of a (sub)circuit are evaluated, in
  order, before its elements, so an element may use a parameter defined below
  it. See :mod:`analyzer.circuit.expr` for the expression language.
* Elements: ``R L C`` (``name n1 n2 value``), ``K`` (``Kname L1 L2 k``),
  ``V``/``I`` (``name n+ n- [[DC] v] [AC [mag [phase_deg]]]``; ``AC`` without a
  magnitude means 1; transient specs ``SIN(...) PULSE(...) EXP(...) PWL(...)
  SFFM(...) AM(...)`` are accepted and ignored, since only DC and AC values
  matter here), ``E``/``G`` (``name n+ n- nc+ nc- gain``), ``F``/``H``
  (``name n+ n- Vsense gain``). R, C, L take ngspice's value keywords
  (``r= resistance= c= capacitance= l= inductance=``); ``ic=`` on C and L is accepted
  with a note (no effect on AC analysis); keywords with which ngspice changes the value
  (``tc1 tc2 tc temp dtemp m scale``, R's ``ac=``) are rejected rather than dropped.
* *ours*: the ideal transformer ``Nname p+ p- s+ s- ratio`` (or ``ratio=r``),
  V(p+,p-) = ratio·V(s+,s-), lossless. :func:`analyzer.circuit.spice.export_ngspice`
  expands it for ngspice.
* Non-linear or distributed elements (``D Q M J Z B S W A T O U Y P``) and
  unknown letters are errors naming the element and line.
* ``.subckt name ports... [params:] [p=v ...]`` / ``.ends [name]`` and
  ``Xname nodes... subname [params:] [p=v ...]``, nested definitions (local to
  the enclosing subcircuit) and nested instances, flattened at parse time with
  ngspice's names: element ``Cm0`` in instance ``X1`` becomes ``C.X1.Cm0``
  (nested: ``C.X1.X2.Cm0``), internal node ``n`` becomes ``x1.n``; ground stays
  global. K/F/H references to elements of the same subcircuit body are renamed
  alongside; a reference to a name not defined in the body is left unchanged
  (i.e. it names a top-level element). A subcircuit sees the parameters visible
  at its ``X`` line, then its header defaults, then its own ``.param`` lines, and
  the instance's ``p=v`` overrides all of these (as ngspice-39); an instance may set
  a parameter the header declares or a body ``.param`` assigns.
* ``.include path`` / ``.inc`` (quotes optional) is relative to the including
  file's directory (the working directory for text without a file name);
  include cycles are errors. Each file is read once (by real path) and must be a
  regular UTF-8 file (:mod:`analyzer.inputs`: size caps, no FIFOs or devices, the
  ``--restrict-includes`` policy).
* Bounds: at most :data:`MAX_LINES` logical lines with the includes expanded and
  :data:`MAX_ELEMENTS` elements with the subcircuits expanded (counted before any
  is expanded).
* ``.ac lin|dec|oct N fstart fstop`` becomes ``circuit.ac``; only one per deck.
* ``.title text`` replaces the title.
* Expressions: ``^`` and ``**`` are left-associative, as in ngspice-39.
* ``.options`` / ``.option`` / ``.opt``: ``rshunt=R`` adds R from every node to ground
  (``Rshunt_<node>``), as ngspice; the other options are accepted and ignored.
* Accepted and ignored, each kind named once in ``Circuit.parse_notes`` (the CLI prints
  them on stderr): ``.op .tran .dc .print .plot .probe .save .temp .model
  .ic .nodeset .width .four`` and the ``.options`` other than ``rshunt``.
* ``.step`` lines are parsed (:mod:`.steps`) into ``Circuit.steps``, and ``.meas`` /
  ``.measure`` lines kept as text in ``Circuit.measures`` (``(Location, text)``; parsed and
  evaluated by :mod:`analyzer.analysis.measure`), top level only. A deck with ``.step``
  keeps its statements (``Circuit.statements``) for :func:`restamp`.
* ``.control ... .endc``: output and housekeeping commands (``run print plot wrdata
  write echo set let meas quit`` ...) are accepted silently; any other (``alter``,
  ``reset``, loops, analyses, ``source`` ...) changes what ngspice computes and is an
  error naming its line. Any other dot-command is an error.

Modules, one stage each: :mod:`.lexer` (numbers, tokens), :mod:`.reader` (files, includes,
continuations), :mod:`.subckt` (structure), :mod:`.scope` and :mod:`.flatten` (flattening,
element lines), :mod:`.fastpath` (plain lines), :mod:`.steps` (``.step``), :mod:`.parser` (entry points),
:mod:`.writer`.
"""
from .lexer import parse_value
from .parser import parse, parse_file, restamp
from .reader import MAX_LINES, MAX_NESTING
from .subckt import MAX_ELEMENTS
from .writer import write

__all__ = ["MAX_ELEMENTS", "MAX_LINES", "MAX_NESTING", "parse", "parse_file", "parse_value", "restamp", "write"]
