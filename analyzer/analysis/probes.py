"""Probe expressions as ngspice users write them, and the quantities they name.

Grammar (case-insensitive, blanks allowed inside the parentheses)::

    NODE                 the node's complex voltage (the CLI's ``NODE_re``/``NODE_im`` pair)
    v(N)   v(A,B)        complex voltage of N, or V(A) - V(B)
    vr() vi()            its real / imaginary part, volts
    vm()                 its magnitude |v|, volts
    vdb()                20·log10|v|, dB (an error where |v| = 0, as in ngspice)
    vp()                 its phase atan2(Im, Re) in radians, in (-π, π] (ngspice's ``vp``;
                         ``degrees=True`` gives degrees, like ngspice's ``set units=degrees``)
    i(NAME)              complex branch current of a voltage source or inductor (or any
                         element with a branch current), amperes, flowing from its first
                         node through it to its second, as ngspice's ``i(v1)``

Node names are lower-cased and ``gnd`` is ground ``0`` (as in the netlist);
element names are case-insensitive. ngspice has no ``im()``/``idb()``/``ip()``
(neither in ``print`` nor in ``.print ac``), so they are refused, as is any other
function name.

The values come from a *source*: any object with ``voltage(node) -> (F,)`` and
``current(element) -> (F,)`` complex arrays, e.g. the sweep result, or
:class:`Signals` built from mappings.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Collection, Literal, Mapping, Protocol

import numpy as np

from ..errors import AnalyzerError

__all__ = ["Probe", "ProbeError", "Signals", "check_probe", "parse_probe", "probe_signal",
           "probe_values", "quantity_values"]

Quantity = Literal["complex", "real", "imag", "mag", "db", "phase"]

#: ngspice's vector functions on node voltages (its ``vm(out)``, ``vdb(out)`` ...)
_FUNCTIONS: dict[str, tuple[str, Quantity]] = {
    "v": ("voltage", "complex"), "vr": ("voltage", "real"), "vi": ("voltage", "imag"),
    "vm": ("voltage", "mag"), "vdb": ("voltage", "db"), "vp": ("voltage", "phase"),
    "i": ("current", "complex"),
}
_CALL_RE = re.compile(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*\((.*)\)\s*\Z", re.DOTALL)
#: what a node or element name may not contain (the netlist's reserved characters)
_BAD_NAME_RE = re.compile(r"[\s=(){},;'\"]")


class ProbeError(AnalyzerError):
    """A probe expression that cannot be parsed, or names no node / branch current."""


@dataclass(frozen=True)
class Probe:
    """One parsed probe.

    ``text``: as given (blanks trimmed), the CSV column name. ``kind``:
    ``"voltage"`` or ``"current"``. ``nodes``: ``(n,)`` or ``(a, b)`` canonical node
    names for a voltage, ``()`` for a current. ``element``: lower-case element name
    of a current, else None. ``quantity``: what is taken of the complex value.
    ``bare``: written as a bare node name.
    """

    text: str
    kind: Literal["voltage", "current"]
    nodes: tuple[str, ...]
    element: str | None
    quantity: Quantity
    bare: bool = False

    @property
    def key(self) -> str:
        """Canonical spelling, e.g. ``vdb(out)``, ``v(a,b)``, ``i(v1)`` (two probes
        with the same key are the same quantity)."""
        if self.kind == "current":
            return f"i({self.element})"
        fn = {"complex": "v", "real": "vr", "imag": "vi", "mag": "vm", "db": "vdb", "phase": "vp"}
        return f"{fn[self.quantity]}({','.join(self.nodes)})"

    @property
    def is_complex(self) -> bool:
        """Whether the values are complex (``v()``, ``i()``, a bare node) or real."""
        return self.quantity == "complex"


def _node(text: str, probe: str) -> str:
    n = text.strip().lower()
    if not n:
        raise ProbeError(f"probe {probe!r}: empty node name")
    if _BAD_NAME_RE.search(n) or not n.isprintable():
        raise ProbeError(f"probe {probe!r}: invalid node name {text.strip()!r}")
    return "0" if n in ("0", "gnd") else n


def parse_probe(text: str) -> Probe:
    """Parse one probe expression (see the module docstring); raises :class:`ProbeError`."""
    given = text.strip()
    if not given:
        raise ProbeError("empty probe")
    m = _CALL_RE.match(given)
    if m is None:
        if "(" in given or ")" in given or "," in given:
            raise ProbeError(f"probe {given!r}: expected NODE, v(NODE), v(A,B), vm/vdb/vp/vr/vi(...) "
                             "or i(NAME)")
        return Probe(given, "voltage", (_node(given, given),), None, "complex", bare=True)
    fn, inner = m.group(1).lower(), m.group(2)
    if fn not in _FUNCTIONS:
        raise ProbeError(f"probe {given!r}: unknown function {m.group(1)!r} "
                         "(ngspice's are v, vr, vi, vm, vdb, vp and i)")
    kind, quantity = _FUNCTIONS[fn]
    args = inner.split(",")
    if kind == "current":
        if len(args) != 1:
            raise ProbeError(f"probe {given!r}: i() takes one element name")
        name = args[0].strip()
        if not name or _BAD_NAME_RE.search(name) or not name.isprintable():
            raise ProbeError(f"probe {given!r}: invalid element name {name!r}")
        return Probe(given, "current", (), name.lower(), quantity)
    if len(args) not in (1, 2):
        raise ProbeError(f"probe {given!r}: {fn}() takes one node or two (a difference)")
    return Probe(given, "voltage", tuple(_node(a, given) for a in args), None, quantity)


def check_probe(probe: Probe, nodes: Collection[str], branches: Collection[str]) -> None:
    """Raise :class:`ProbeError` unless every node of ``probe`` is ground or in ``nodes``
    (canonical names) and its element, if any, is in ``branches`` (the elements with a
    branch current, any case): the check to make before sweeping."""
    for n in probe.nodes:
        if n != "0" and n not in nodes:
            raise ProbeError(f"probe {probe.text!r}: no node named {n!r}")
    if probe.element is not None and probe.element not in {b.lower() for b in branches}:
        raise ProbeError(f"probe {probe.text!r}: no element {probe.element!r} with a branch current "
                         "(voltage sources, inductors, E/H sources and ideal transformers have one)")


class Source(Protocol):
    def voltage(self, node: str) -> np.ndarray: ...
    def current(self, element: str) -> np.ndarray: ...


@dataclass
class Signals:
    """Complex phasors of one sweep from mappings: ``voltages`` canonical node ->
    ``(F,)`` volts (ground ``0`` need not be listed), ``currents`` element name (any
    case) -> ``(F,)`` amperes; ``points`` is F."""

    points: int
    voltages: Mapping[str, np.ndarray]
    currents: Mapping[str, np.ndarray]

    def __post_init__(self) -> None:
        self._currents = {k.lower(): v for k, v in self.currents.items()}

    def voltage(self, node: str) -> np.ndarray:
        if node == "0":
            return np.zeros(self.points, dtype=complex)
        try:
            return np.asarray(self.voltages[node])
        except KeyError:
            raise KeyError(f"no node named {node!r}") from None

    def current(self, element: str) -> np.ndarray:
        try:
            return np.asarray(self._currents[element.lower()])
        except KeyError:
            raise KeyError(f"element {element!r} has no branch current") from None


def quantity_values(quantity: Quantity, z: np.ndarray, degrees: bool = False,
                    what: str = "value") -> np.ndarray:
    """``quantity`` of the complex ``(F,)`` array ``z``: complex, or float ``(F,)``.

    ``phase`` is radians unless ``degrees`` (then ``φ·(180/π)``, ngspice's
    conversion). ``db`` raises :class:`ProbeError` naming ``what`` where |z| = 0.
    """
    z = np.asarray(z)
    if quantity == "complex":
        return z.astype(complex)
    if quantity == "real":
        return z.real.astype(float)
    if quantity == "imag":
        return z.imag.astype(float)
    # |z| as C's hypot(re, im), which ngspice uses; numpy's complex abs() differs from it
    # in the last bit for about a third of all values
    if quantity == "mag":
        return np.hypot(z.real, z.imag).astype(float)
    if quantity == "db":
        mag = np.hypot(z.real, z.imag).astype(float)
        if np.any(mag == 0):
            k = int(np.argmax(mag == 0))
            raise ProbeError(f"{what}: magnitude 0 at point {k}, dB is undefined")
        return 20.0 * np.log10(mag)
    if quantity == "phase":
        phase = np.angle(z).astype(float)
        return phase * (180 / np.pi) if degrees else phase
    raise ValueError(f"unknown quantity {quantity!r}")


def probe_signal(probe: Probe, source: Source) -> np.ndarray:
    """The complex ``(F,)`` voltage (or voltage difference) or current ``probe`` reads."""
    try:
        if probe.kind == "current":
            return np.asarray(source.current(probe.element))  # type: ignore[arg-type]
        v = np.asarray(source.voltage(probe.nodes[0]))
        if len(probe.nodes) == 2:
            v = v - np.asarray(source.voltage(probe.nodes[1]))
        return v
    except KeyError as exc:
        raise ProbeError(f"probe {probe.text!r}: {exc.args[0] if exc.args else exc}") from None


def probe_values(probe: Probe, source: Source, degrees: bool = False) -> np.ndarray:
    """Values of ``probe`` at each frequency, ``(F,)``: complex for ``v()``/``i()``/a bare
    node, float for the others (volts, amperes, dB or radians / degrees)."""
    return quantity_values(probe.quantity, probe_signal(probe, source), degrees, probe.text)
