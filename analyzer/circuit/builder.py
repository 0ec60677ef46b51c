"""The :class:`Circuit` builder: an ordered, flat collection of named elements.

A circuit is a flat, ordered collection of elements between named nodes. Node names are
case-insensitive and stored lower-case (as SPICE does); ``0`` and ``gnd`` are ground.
Element names keep the user's spelling but are looked up case-insensitively. The element
classes and their MNA stamps are in :mod:`analyzer.circuit.elements`; the netlist parser
and writer (:mod:`analyzer.circuit.netlist`) are another view of the same objects.
"""
from __future__ import annotations

import math
from typing import Iterator

from ..errors import NetlistError
from .elements import (
    CCCS, CCVS, VCCS, VCVS, Capacitor, CurrentSource, Coupling, Element, IdealTransformer,
    Inductor, Resistor, VoltageSource,
)
from .frequencies import AcSpec

class Circuit:
    """A flat circuit, built element by element or parsed from a netlist.

    Values are SI: ohm, farad, henry, volt, ampere; node names are case-insensitive,
    ``"0"`` / ``"gnd"`` is ground. Each builder method returns the element it added; a
    duplicate name or a bad value raises :class:`~analyzer.errors.NetlistError`.

    Example
    -------
    >>> from analyzer import Circuit
    >>> c = Circuit("RC")
    >>> _ = c.current_source("I1", "0", "a", ac=1.0)     # 1 A into node a
    >>> _ = c.resistor("R1", "a", "0", 1e3)
    >>> _ = c.capacitor("C1", "a", "0", 1e-6)
    >>> c.nodes, len(c)
    (['a'], 3)
    """

    def __init__(self, title: str = "", ac: AcSpec | None = None):
        self.title = title
        self.ac = ac
        #: free-text lines the writer emits as ``*`` comments (not part of equality)
        self.notes: list[str] = []
        #: what the parser accepted and ignored, ``(Location, text)``, for the CLI to say on
        #: stderr (not written back: :attr:`notes` are)
        self.parse_notes: list = []
        #: the deck's ``.step`` lines (:class:`~analyzer.circuit.netlist.steps.Step`), in order
        self.steps: list = []
        #: the deck's ``.meas`` / ``.measure`` lines, ``(Location, text)``, in order
        self.measures: list = []
        #: the top-level parameters (lower-case name -> value) the deck's ``.param`` lines
        #: set (with a run's stepped values), for ``.meas`` expressions
        self.params: dict[str, float] = {}
        #: the parsed statements, kept when the deck may be re-expanded with other
        #: parameter values (:func:`~analyzer.circuit.netlist.restamp`); None otherwise
        self.statements = None
        self._elements: dict[str, Element] = {}

    # ---- container -------------------------------------------------------
    def add(self, element: Element) -> Element:
        """Add an element; duplicate names (case-insensitive) are an error."""
        if element.key in self._elements:
            prev = self._elements[element.key]
            where = f" (first defined at {prev.location})" if prev.location else ""
            raise NetlistError(f"duplicate element name {element.name!r}{where}", element.location)
        self._elements[element.key] = element
        return element

    def __iter__(self) -> Iterator[Element]:
        return iter(self._elements.values())

    def __len__(self) -> int:
        return len(self._elements)

    def __contains__(self, name: str) -> bool:
        return name.lower() in self._elements

    def __getitem__(self, name: str) -> Element:
        try:
            return self._elements[name.lower()]
        except KeyError:
            raise KeyError(f"no element named {name!r}") from None

    @property
    def elements(self) -> list[Element]:
        return list(self._elements.values())

    @property
    def nodes(self) -> list[str]:
        """Non-ground nodes in order of first appearance."""
        seen: dict[str, None] = {}
        for e in self._elements.values():
            for n in e.nodes:
                if n != "0":
                    seen.setdefault(n, None)
        return list(seen)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Circuit):
            return NotImplemented
        return (
            self.title == other.title
            and self.ac == other.ac
            and list(self._elements) == list(other._elements)
            and all(a == b for a, b in zip(self, other))
        )

    def __repr__(self) -> str:
        return f"Circuit({self.title!r}, {len(self)} elements, {len(self.nodes)} nodes)"

    # ---- builders ----------------------------------------------------------
    def resistor(self, name: str, n1: str, n2: str, value: float) -> Resistor:
        return self.add(Resistor(name, n1, n2, float(value)))

    def capacitor(self, name: str, n1: str, n2: str, value: float) -> Capacitor:
        return self.add(Capacitor(name, n1, n2, float(value)))

    def inductor(self, name: str, n1: str, n2: str, value: float, loss_factor: float = 0.0) -> Inductor:
        """An inductor of ``value`` henry; ``loss_factor`` η > 0: hysteretic, L/(1 + jη)."""
        return self.add(Inductor(name, n1, n2, float(value), float(loss_factor)))

    def coupling(self, name: str, inductor1: str, inductor2: str, k: float) -> Coupling:
        return self.add(Coupling(name, inductor1, inductor2, float(k)))

    def voltage_source(self, name: str, n1: str, n2: str, dc: float = 0.0,
                       ac: float = 0.0, phase: float = 0.0) -> VoltageSource:
        return self.add(VoltageSource(name, n1, n2, float(dc), float(ac), float(phase)))

    def current_source(self, name: str, n1: str, n2: str, dc: float = 0.0,
                       ac: float = 0.0, phase: float = 0.0) -> CurrentSource:
        return self.add(CurrentSource(name, n1, n2, float(dc), float(ac), float(phase)))

    def vcvs(self, name: str, n1: str, n2: str, nc1: str, nc2: str, gain: float) -> VCVS:
        return self.add(VCVS(name, n1, n2, nc1, nc2, float(gain)))

    def vccs(self, name: str, n1: str, n2: str, nc1: str, nc2: str, gain: float) -> VCCS:
        return self.add(VCCS(name, n1, n2, nc1, nc2, float(gain)))

    def cccs(self, name: str, n1: str, n2: str, vsense: str, gain: float) -> CCCS:
        return self.add(CCCS(name, n1, n2, vsense, float(gain)))

    def ccvs(self, name: str, n1: str, n2: str, vsense: str, gain: float) -> CCVS:
        return self.add(CCVS(name, n1, n2, vsense, float(gain)))

    def transformer(self, name: str, p1: str, p2: str, s1: str, s2: str,
                    ratio: float = 1.0) -> IdealTransformer:
        """Ideal transformer with V(p1,p2) = ratio·V(s1,s2)."""
        return self.add(IdealTransformer(name, p1, p2, s1, s2, float(ratio)))

    # ---- checks --------------------------------------------------------------
    def resolve_references(self) -> None:
        """Check that K, F and H name existing elements of the right kind.

        Also computes each coupling's mutual inductance.
        """
        pairs: dict[frozenset[str], Coupling] = {}  # inductor pair -> its K
        for e in self._elements.values():
            if isinstance(e, Coupling):
                pair = frozenset((e.inductor1.lower(), e.inductor2.lower()))
                first = pairs.setdefault(pair, e)
                if first is not e:
                    # two K on one pair would add up (k = 0.9 + 0.9 = 1.8: no physical coupling)
                    where = f" (at {first.location})" if first.location is not None else ""
                    raise NetlistError(
                        f"{e.name}: couples {e.inductor1} and {e.inductor2}, which {first.name}{where} "
                        "couples already; give one K per pair of inductors", e.location)
                ls = []
                for ref in (e.inductor1, e.inductor2):
                    target = self._elements.get(ref.lower())
                    if not isinstance(target, Inductor):
                        what = "unknown element" if target is None else f"{target.name} is not an inductor"
                        raise NetlistError(f"{e.name}: couples {ref!r}: {what}", e.location)
                    if target.loss_factor:
                        raise NetlistError(f"{e.name}: couples {target.name}, which has a loss_factor; "
                                           "coupled hysteretic inductors are not supported", e.location)
                    ls.append(target.value)
                if e.inductor1.lower() == e.inductor2.lower():
                    raise NetlistError(f"{e.name}: couples inductor {e.inductor1!r} with itself", e.location)
                e.mutual = e.k * math.sqrt(ls[0] * ls[1])
            elif isinstance(e, (CCCS, CCVS)):
                target = self._elements.get(e.vsense.lower())
                if target is None:
                    raise NetlistError(
                        f"{e.name}: senses the current of {e.vsense!r}, which is not defined",
                        e.location,
                    )
                if not isinstance(target, VoltageSource):
                    raise NetlistError(
                        f"{e.name}: senses the current of {target.name}, which is not a voltage source",
                        e.location,
                    )

    def is_lossless(self) -> bool:
        """True when nothing dissipates energy: no resistor and no hysteretic inductor."""
        return not any(isinstance(e, Resistor) or (isinstance(e, Inductor) and e.loss_factor)
                       for e in self._elements.values())
