"""Circuit data model: elements, their MNA stamps, and the :class:`Circuit` builder.

A circuit is a flat, ordered collection of elements between named nodes. Node
names are case-insensitive and stored lower-case (as SPICE does); ``0`` and
``gnd`` are ground. Element names keep the user's spelling but are looked up
case-insensitively. The netlist parser and writer (:mod:`analyzer.netlist`) are
another view of the same objects.

MNA conventions (see :mod:`analyzer.mna`): the system is ``(G + jωC)·x = b`` with
``x`` = node voltages followed by branch currents. Node rows are KCL written as
"sum of currents leaving the node through elements = 0". A branch current flows
*into* an element at its first node and out at its second (SPICE's convention for
``V``, ``L``, ``E``, ``H``).
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, field
from typing import ClassVar, Iterator, Protocol

from .errors import Location, NetlistError

GROUND_NAMES = frozenset({"0", "gnd"})


def canonical_node(name: str) -> str:
    """Canonical spelling of a node name: lower-case, ground is ``"0"``."""
    n = str(name).strip().lower()
    if not n:
        raise NetlistError("empty node name")
    return "0" if n in GROUND_NAMES else n


class Stamper(Protocol):
    """What an element needs to write itself into the MNA matrices."""

    def node(self, name: str) -> int: ...  # index, or -1 for ground
    def branch(self, element_name: str) -> int: ...
    def g(self, i: int, j: int, value: complex) -> None: ...  # frequency-independent part
    def c(self, i: int, j: int, value: complex) -> None: ...  # coefficient of jω
    def rhs(self, i: int, value: complex) -> None: ...


@dataclass
class Element:
    """Base class. ``location`` is where the element was defined, if parsed."""

    name: str
    location: Location | None = field(default=None, repr=False, compare=False, kw_only=True)

    letter: ClassVar[str] = ""
    has_branch: ClassVar[bool] = False  # adds a branch-current unknown

    @property
    def nodes(self) -> tuple[str, ...]:
        """Every node the element touches (for topology checks)."""
        raise NotImplementedError

    def stamp(self, s: Stamper) -> None:
        raise NotImplementedError

    @property
    def key(self) -> str:
        return self.name.lower()


def _check_positive(name: str, what: str, value: float, location: Location | None) -> None:
    if not math.isfinite(value) or value <= 0:
        raise NetlistError(f"{name}: {what} must be a positive number, got {value!r}", location)


def _check_finite(name: str, what: str, value: float, location: Location | None) -> None:
    if not math.isfinite(value):
        raise NetlistError(f"{name}: {what} must be finite, got {value!r}", location)


@dataclass
class TwoTerminal(Element):
    n1: str = ""
    n2: str = ""

    def __post_init__(self) -> None:
        self.n1 = canonical_node(self.n1)
        self.n2 = canonical_node(self.n2)

    @property
    def nodes(self) -> tuple[str, ...]:
        return (self.n1, self.n2)

    def _stamp_admittance(self, s: Stamper, part, y: complex) -> None:
        i, j = s.node(self.n1), s.node(self.n2)
        part(i, i, y)
        part(j, j, y)
        part(i, j, -y)
        part(j, i, -y)

    def _stamp_branch_incidence(self, s: Stamper, k: int) -> None:
        """Branch k flows n1 → n2 through the element; row k gets V(n1) − V(n2)."""
        i, j = s.node(self.n1), s.node(self.n2)
        s.g(i, k, 1.0)
        s.g(j, k, -1.0)
        s.g(k, i, 1.0)
        s.g(k, j, -1.0)


@dataclass
class Resistor(TwoTerminal):
    value: float = 0.0  # ohm
    letter: ClassVar[str] = "R"

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_positive(self.name, "resistance", self.value, self.location)

    def stamp(self, s: Stamper) -> None:
        self._stamp_admittance(s, s.g, 1.0 / self.value)


@dataclass
class Capacitor(TwoTerminal):
    value: float = 0.0  # farad
    letter: ClassVar[str] = "C"

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_positive(self.name, "capacitance", self.value, self.location)

    def stamp(self, s: Stamper) -> None:
        self._stamp_admittance(s, s.c, self.value)


@dataclass
class Inductor(TwoTerminal):
    value: float = 0.0  # henry
    letter: ClassVar[str] = "L"
    has_branch: ClassVar[bool] = True

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_positive(self.name, "inductance", self.value, self.location)

    def stamp(self, s: Stamper) -> None:
        k = s.branch(self.name)
        self._stamp_branch_incidence(s, k)
        s.c(k, k, -self.value)  # V(n1) − V(n2) − jωL·I = 0


@dataclass
class Coupling(Element):
    """Mutual coupling ``K`` of two inductors: M = k·sqrt(L1·L2), |k| ≤ 1."""

    inductor1: str = ""
    inductor2: str = ""
    k: float = 0.0
    letter: ClassVar[str] = "K"
    # filled by Circuit.add once both inductors are known
    mutual: float = field(default=0.0, repr=False, compare=False)

    def __post_init__(self) -> None:
        _check_finite(self.name, "coupling coefficient", self.k, self.location)
        if not (0.0 < abs(self.k) <= 1.0):
            raise NetlistError(
                f"{self.name}: coupling coefficient must satisfy 0 < |k| <= 1, got {self.k!r}",
                self.location,
            )

    @property
    def nodes(self) -> tuple[str, ...]:
        return ()

    def stamp(self, s: Stamper) -> None:
        k1, k2 = s.branch(self.inductor1), s.branch(self.inductor2)
        s.c(k1, k2, -self.mutual)
        s.c(k2, k1, -self.mutual)


@dataclass
class _Source(TwoTerminal):
    dc: float = 0.0
    ac: float = 0.0  # AC magnitude
    phase: float = 0.0  # degrees

    def __post_init__(self) -> None:
        super().__post_init__()
        for what in ("dc", "ac", "phase"):
            _check_finite(self.name, what, getattr(self, what), self.location)

    @property
    def phasor(self) -> complex:
        return self.ac * cmath.exp(1j * math.radians(self.phase))


@dataclass
class VoltageSource(_Source):
    """Independent voltage source; its branch current flows n1 → n2 inside it."""

    letter: ClassVar[str] = "V"
    has_branch: ClassVar[bool] = True

    def stamp(self, s: Stamper) -> None:
        k = s.branch(self.name)
        self._stamp_branch_incidence(s, k)
        s.rhs(k, self.phasor)


@dataclass
class CurrentSource(_Source):
    """Independent current source: current flows n1 → n2 through it (into n2)."""

    letter: ClassVar[str] = "I"

    def stamp(self, s: Stamper) -> None:
        i, j = s.node(self.n1), s.node(self.n2)
        s.rhs(i, -self.phasor)
        s.rhs(j, self.phasor)


@dataclass
class VCVS(TwoTerminal):
    """``E``: V(n1, n2) = gain · V(nc1, nc2)."""

    nc1: str = ""
    nc2: str = ""
    gain: float = 0.0
    letter: ClassVar[str] = "E"
    has_branch: ClassVar[bool] = True

    def __post_init__(self) -> None:
        super().__post_init__()
        self.nc1 = canonical_node(self.nc1)
        self.nc2 = canonical_node(self.nc2)
        _check_finite(self.name, "gain", self.gain, self.location)

    @property
    def nodes(self) -> tuple[str, ...]:
        return (self.n1, self.n2, self.nc1, self.nc2)

    def stamp(self, s: Stamper) -> None:
        k = s.branch(self.name)
        self._stamp_branch_incidence(s, k)
        s.g(k, s.node(self.nc1), -self.gain)
        s.g(k, s.node(self.nc2), self.gain)


@dataclass
class VCCS(TwoTerminal):
    """``G``: current gm · V(nc1, nc2) flows n1 → n2 through the source."""

    nc1: str = ""
    nc2: str = ""
    gain: float = 0.0  # siemens
    letter: ClassVar[str] = "G"

    def __post_init__(self) -> None:
        super().__post_init__()
        self.nc1 = canonical_node(self.nc1)
        self.nc2 = canonical_node(self.nc2)
        _check_finite(self.name, "transconductance", self.gain, self.location)

    @property
    def nodes(self) -> tuple[str, ...]:
        return (self.n1, self.n2, self.nc1, self.nc2)

    def stamp(self, s: Stamper) -> None:
        i, j = s.node(self.n1), s.node(self.n2)
        p, q = s.node(self.nc1), s.node(self.nc2)
        s.g(i, p, self.gain)
        s.g(i, q, -self.gain)
        s.g(j, p, -self.gain)
        s.g(j, q, self.gain)


@dataclass
class CCCS(TwoTerminal):
    """``F``: current gain · I(vsense) flows n1 → n2 through the source."""

    vsense: str = ""
    gain: float = 0.0
    letter: ClassVar[str] = "F"

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_finite(self.name, "gain", self.gain, self.location)

    def stamp(self, s: Stamper) -> None:
        kv = s.branch(self.vsense)
        s.g(s.node(self.n1), kv, self.gain)
        s.g(s.node(self.n2), kv, -self.gain)


@dataclass
class CCVS(TwoTerminal):
    """``H``: V(n1, n2) = r · I(vsense)."""

    vsense: str = ""
    gain: float = 0.0  # ohm
    letter: ClassVar[str] = "H"
    has_branch: ClassVar[bool] = True

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_finite(self.name, "transresistance", self.gain, self.location)

    def stamp(self, s: Stamper) -> None:
        k = s.branch(self.name)
        self._stamp_branch_incidence(s, k)
        s.g(k, s.branch(self.vsense), -self.gain)


@dataclass
class IdealTransformer(Element):
    """Lossless ideal transformer: V(p1, p2) = ratio · V(s1, s2), I_s = −ratio · I_p.

    Currents are taken into the first terminal of each winding, so the power
    V_p·I_p + V_s·I_s is zero at every frequency. One branch unknown: I_p.
    """

    p1: str = ""
    p2: str = ""
    s1: str = ""
    s2: str = ""
    ratio: float = 1.0
    letter: ClassVar[str] = "N"
    has_branch: ClassVar[bool] = True

    def __post_init__(self) -> None:
        self.p1, self.p2 = canonical_node(self.p1), canonical_node(self.p2)
        self.s1, self.s2 = canonical_node(self.s1), canonical_node(self.s2)
        _check_finite(self.name, "turns ratio", self.ratio, self.location)
        if self.ratio == 0:
            raise NetlistError(f"{self.name}: turns ratio must be non-zero", self.location)

    @property
    def nodes(self) -> tuple[str, ...]:
        return (self.p1, self.p2, self.s1, self.s2)

    def stamp(self, s: Stamper) -> None:
        k = s.branch(self.name)
        n = self.ratio
        for node, coeff in ((self.p1, 1.0), (self.p2, -1.0), (self.s1, -n), (self.s2, n)):
            i = s.node(node)
            s.g(i, k, coeff)  # KCL: I_p into p1, −n·I_p into s1
            s.g(k, i, coeff)  # constraint: V_p − n·V_s = 0


#: element classes by SPICE letter
ELEMENT_TYPES: dict[str, type[Element]] = {
    cls.letter: cls
    for cls in (
        Resistor, Capacitor, Inductor, Coupling, VoltageSource, CurrentSource,
        VCVS, VCCS, CCCS, CCVS, IdealTransformer,
    )
}


#: most frequency points one sweep may have (the output alone is points × probes × 16 bytes)
MAX_POINTS = 1_000_000
#: highest frequency a sweep or band may reach, Hz: far above any circuit, and low
#: enough that ω, ω² and ω·C stay finite doubles for any sensible element value
MAX_FREQUENCY_HZ = 1e100
# ngspice accepts a point past fstop while it is within this relative tolerance (CKTreltol).
SPICE_RELTOL = 1e-3


def _log_grid(spacing: str, points: int, fstart: float, fstop: float) -> tuple[float, float, float]:
    """``(steps, span, limit)`` of a dec/oct sweep as ngspice-39 steps it.

    The points are ``fstart·10**(span·k/steps)`` (``span`` in decades) for k = 0, 1, …
    while they stay ``<= limit``. ``oct``: ``points`` steps per octave (ratio
    2**(1/points)). ``dec``: ngspice rounds the number of steps down to a whole
    number, ``floor(points·log10(fstop/fstart))``, and stretches the ratio so that
    the last step lands on ``fstop``; ``limit`` is fstop plus ngspice's tolerance
    ``ratio·fstop·reltol``. A ``dec`` band narrower than one step (where ngspice
    does not terminate) gives the single point ``fstart``.
    """
    ratio = fstop / fstart
    # log10 of each end when the ratio itself overflows (1e-300 .. 1e90)
    decades = math.log10(ratio) if math.isfinite(ratio) else math.log10(fstop) - math.log10(fstart)
    if spacing == "oct":
        steps, span = float(points), math.log10(2.0)
    else:
        steps = float(math.floor(min(decades * points, 4.0 * MAX_POINTS)))  # (may be inf)
        if steps == 0:
            return 1.0, 0.0, fstart
        span = decades
    delta = 10.0 ** (span / steps)
    return steps, span, fstop + delta * fstop * SPICE_RELTOL


def ac_point_count(spacing: str, points: int, fstart: float, fstop: float) -> int:
    """Number of frequencies of ``.ac spacing points fstart fstop`` (ngspice's stepping).

    Raises :class:`NetlistError` (no location) for a spacing other than lin/dec/oct,
    fewer than one point, fstart > fstop, a negative (lin) or non-positive (dec/oct)
    fstart, a frequency above :data:`MAX_FREQUENCY_HZ` and more than
    :data:`MAX_POINTS` points.
    """
    spacing = spacing.lower()
    if spacing not in ("lin", "dec", "oct"):
        raise NetlistError(f"unknown sweep spacing {spacing!r} (use lin, dec or oct)")
    if points != int(points) or points < 1:
        raise NetlistError(f"number of points must be an integer >= 1, got {points!r}")
    if not (math.isfinite(fstart) and math.isfinite(fstop)) or fstop < fstart:
        raise NetlistError(f"need fstart <= fstop, got {fstart:g} and {fstop:g} Hz")
    if fstop > MAX_FREQUENCY_HZ:
        raise NetlistError(f"frequency {fstop:g} Hz is above the supported {MAX_FREQUENCY_HZ:g} Hz")
    if spacing == "lin":
        if fstart < 0:
            raise NetlistError(f"start frequency must be >= 0, got {fstart:g} Hz")
        count = int(min(points, 2 * MAX_POINTS + 1))
    else:
        if fstart <= 0:
            raise NetlistError(f"{spacing} sweep needs a positive start frequency, got {fstart:g} Hz")
        steps, span, limit = _log_grid(spacing, points, fstart, fstop)
        if span == 0:
            count = 1
        else:
            # log10(limit/fstart) without forming the ratio (it may overflow)
            reach = math.log10(limit) - math.log10(fstart)
            count = int(math.floor(min(reach * steps / span, 2.0 * MAX_POINTS))) + 1
    if count > MAX_POINTS:
        many = f"more than {2 * MAX_POINTS}" if count > 2 * MAX_POINTS else str(count)
        raise NetlistError(f"{many} frequency points: at most {MAX_POINTS} are supported")
    return count


@dataclass(frozen=True)
class AcSpec:
    """An ``.ac`` analysis: ``spacing`` is ``lin``, ``dec`` or ``oct``."""

    spacing: str
    points: int
    fstart: float
    fstop: float
    location: Location | None = field(default=None, compare=False)

    def frequencies(self):
        """The frequency points SPICE would use, in Hz (numpy array)."""
        from .sweep import frequency_points

        return frequency_points(self.spacing, self.points, self.fstart, self.fstop)


class Circuit:
    """A flat circuit, built element by element or parsed from a netlist.

    >>> c = Circuit("RC")
    >>> c.current_source("I1", "0", "a", ac=1.0)
    >>> c.resistor("R1", "a", "0", 1e3)
    >>> c.capacitor("C1", "a", "0", 1e-6)
    """

    def __init__(self, title: str = "", ac: AcSpec | None = None):
        self.title = title
        self.ac = ac
        #: free-text lines the writer emits as ``*`` comments (not part of equality)
        self.notes: list[str] = []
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

    def inductor(self, name: str, n1: str, n2: str, value: float) -> Inductor:
        return self.add(Inductor(name, n1, n2, float(value)))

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
        for e in self._elements.values():
            if isinstance(e, Coupling):
                ls = []
                for ref in (e.inductor1, e.inductor2):
                    target = self._elements.get(ref.lower())
                    if not isinstance(target, Inductor):
                        what = "unknown element" if target is None else f"{target.name} is not an inductor"
                        raise NetlistError(f"{e.name}: couples {ref!r}: {what}", e.location)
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
        """True when the circuit has no resistor (nothing dissipates energy)."""
        return not any(isinstance(e, Resistor) for e in self._elements.values())

