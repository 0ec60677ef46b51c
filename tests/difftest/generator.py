"""Seeded random linear decks of every element kind, small enough to solve densely.

:func:`generate(seed)` returns a :class:`Deck`: the netlist text as a user would write it
(subcircuits with parameters, ``.param`` expressions, the ideal transformer ``N`` or its
ngspice spelling ``E`` + 0 V ``V`` + ``F``) *and* the same circuit flattened by the
generator itself (:class:`Elem` list), so the oracle never depends on the package's
parser. The same seed gives the same deck on every machine (numpy's PCG64 stream).

Categories (``Deck.category``):

- ``"reciprocal"``: C, L, K, N / E+V+F transformers, I sources: the package's lossless
  fast path (:mod:`analyzer.analysis.reciprocal`), every resonance undamped;
- ``"lossless"``: no resistor but controlled sources (E G F H): no loss, not reciprocal,
  the general path;
- ``"lossy"``: with resistors, passive sources only;
- ``"active"``: resistors and controlled sources.

Well-posedness: a spanning tree of passive branches connects every node to ground;
voltage-defined branches (V, E, H, transformer primaries) are added only where they
close no loop of voltage-defined branches; every coupled inductor is in one K at most
(|k| < 1, so the inductance matrix is positive definite). What that cannot exclude (a
pencil singular at every frequency, e.g. a transformer loop) the oracle rejects
(:func:`analyzer`-independent condition check in :mod:`.oracle`), and the next attempt
of the same seed is taken.

Units: ohm, henry, farad, hertz. Element values are log-uniform: R 10 Ω – 10 kΩ,
L 10 µH – 10 mH, C 1 nF – 10 µF, so resonances fall in 500 Hz – 2 MHz, inside the
default band 10 Hz – 10 MHz.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

CATEGORIES = ("reciprocal", "lossless", "lossy", "active")
#: share of each category in a sample
WEIGHTS = (0.4, 0.15, 0.3, 0.15)
RANGES = {"R": (10.0, 1e4), "L": (1e-5, 1e-2), "C": (1e-9, 1e-5)}
FSTART, FSTOP, PER_DECADE = 10.0, 1e7, 10


@dataclass(frozen=True)
class Elem:
    """One flattened element.

    ``kind``: one of ``R L C K V I E F G H N``; ``nodes``: 2 terminals (R L C V I F H),
    4 (E G: out+, out-, ctrl+, ctrl-; N: p+, p-, s+, s-), none (K); ``value``: R Ω, L H,
    C F, K coupling k, V/I AC magnitude (V, A), E V/V, F A/A, G S, H Ω, N turns ratio;
    ``ref``: K the two inductors, F/H the sensed V source; ``phase`` of a source, degrees.
    Conventions as SPICE (and :mod:`analyzer.circuit`): I drives current n1 → n2 through
    itself; F/G drive gain·(control) n1 → n2 through themselves; V/E/H/N primary branch
    currents flow n+ → n- inside; N: V(p+,p-) = ratio·V(s+,s-), I into s+ = −ratio·I into p+.
    """

    kind: str
    name: str
    nodes: tuple[str, ...]
    value: float
    ref: tuple[str, ...] = ()
    phase: float = 0.0


@dataclass
class Deck:
    """A generated deck: ``text`` (the netlist), ``elements`` (the same, flattened),
    ``probes`` (top-level nodes), the ``.ac dec`` band, ``category`` and ``features``."""

    seed: int
    category: str
    text: str
    elements: list[Elem]
    probes: list[str]
    fstart: float = FSTART
    fstop: float = FSTOP
    per_decade: int = PER_DECADE
    features: set[str] = field(default_factory=set)

    @property
    def nodes(self) -> list[str]:
        """Every non-ground node of the flattened circuit, first appearance order."""
        seen: dict[str, None] = {}
        for e in self.elements:
            for n in e.nodes:
                if n != "0":
                    seen.setdefault(n, None)
        return list(seen)

    def frequencies(self) -> np.ndarray:
        """The ``.ac dec`` points as ngspice-39 steps them, Hz: (F,)."""
        steps = int(np.floor(self.per_decade * np.log10(self.fstop / self.fstart)))
        return self.fstart * (self.fstop / self.fstart) ** (np.arange(steps + 1) / steps)


class _Forest:
    """Union-find over nodes for the voltage-defined branches (no loop of them)."""

    def __init__(self) -> None:
        self.parent: dict[str, str] = {}

    def find(self, a: str) -> str:
        self.parent.setdefault(a, a)
        while self.parent[a] != a:
            self.parent[a] = self.parent[self.parent[a]]
            a = self.parent[a]
        return a

    def try_add(self, a: str, b: str) -> bool:
        ra, rb = self.find(a), self.find(b)
        if ra == rb:
            return False
        self.parent[ra] = rb
        return True


def _fmt(x: float) -> str:
    return repr(float(x))


class _Builder:
    def __init__(self, rng: np.random.Generator, category: str):
        self.rng = rng
        self.category = category
        self.lines: list[str] = []  # element lines of the top level
        self.pre: list[str] = []  # .param / .subckt definitions
        self.elems: list[Elem] = []
        self.forest = _Forest()
        self.count: dict[str, int] = {}
        self.features: set[str] = set()
        self.inductors: list[str] = []
        self.vsense: list[str] = []
        self.params: dict[str, float] = {}

    # ---- helpers ---------------------------------------------------------------------
    def name(self, letter: str) -> str:
        k = self.count.get(letter, 0) + 1
        self.count[letter] = k
        return f"{letter}{k}"

    def value(self, kind: str) -> float:
        lo, hi = RANGES[kind]
        # 4 significant digits: the text and the flattened value are the same double
        return float(f"{np.exp(self.rng.uniform(np.log(lo), np.log(hi))):.4g}")

    def written(self, x: float) -> str:
        """The value as text: a number, or now and then a .param expression for it."""
        if self.rng.random() < 0.15:
            p = f"p{len(self.params) + 1}"
            half = x / 2
            self.params[p] = half
            self.pre.append(f".param {p}={_fmt(half)}")
            self.features.add("param-expr")
            return f"{{2*{p}}}"  # 2·(x/2) is x exactly in binary
        return _fmt(x)

    def add(self, e: Elem, line: str) -> None:
        self.elems.append(e)
        self.lines.append(line)
        if e.kind == "L":
            self.inductors.append(e.name)

    def passive(self, a: str, b: str, kinds: str) -> None:
        kind = str(self.rng.choice(list(kinds)))
        x = self.value(kind)
        nm = self.name(kind)
        self.add(Elem(kind, nm, (a, b), x), f"{nm} {a} {b} {self.written(x)}")

    # ---- element kinds -----------------------------------------------------------------
    def transformer(self, nodes: list[str]) -> None:
        for _ in range(10):
            p1, p2, s1, s2 = (str(v) for v in self.rng.choice(nodes, 4))
            if p1 == p2 or s1 == s2 or {p1, p2} == {s1, s2}:
                continue
            if not self.forest.try_add(p1, p2):
                continue
            ratio = float(f"{self.rng.choice([-1, 1]) * np.exp(self.rng.uniform(-1.5, 1.5)):.4g}")
            if self.rng.random() < 0.5:
                nm = self.name("N")
                self.add(Elem("N", nm, (p1, p2, s1, s2), ratio), f"{nm} {p1} {p2} {s1} {s2} {_fmt(ratio)}")
                self.features.add("N")
            else:  # the ngspice spelling, as analyzer.circuit.spice writes it
                k = self.count.get("T", 0) + 1
                self.count["T"] = k
                mid = f"t{k}mid"
                e, v, f = f"ET{k}", f"VT{k}", f"FT{k}"
                self.elems += [Elem("E", e, (p1, mid, s1, s2), ratio), Elem("V", v, (mid, p2), 0.0),
                               Elem("F", f, (s1, s2), -ratio, ref=(v,))]
                self.lines += [f"{e} {p1} {mid} {s1} {s2} {_fmt(ratio)}", f"{v} {mid} {p2} 0",
                               f"{f} {s1} {s2} {v} {_fmt(-ratio)}"]
                self.features.add("EVF")
            return

    def coupling(self) -> None:
        free = list(self.inductors)
        self.rng.shuffle(free)
        for a, b in zip(free[0::2], free[1::2]):
            if self.rng.random() < 0.5:
                k = float(f"{self.rng.choice([-1, 1]) * self.rng.uniform(0.1, 0.95):.3g}")
                nm = self.name("K")
                self.add(Elem("K", nm, (), k, ref=(a, b)), f"{nm} {a} {b} {_fmt(k)}")
                self.features.add("K")

    def sense(self, nodes: list[str]) -> str | None:
        """A 0 V source in series with a new branch between two nodes (for F / H)."""
        a, b = (str(v) for v in self.rng.choice(nodes, 2, replace=False))
        mid = f"s{len(self.vsense) + 1}"
        nm = f"VS{len(self.vsense) + 1}"
        if not self.forest.try_add(a, mid):
            return None
        self.add(Elem("V", nm, (a, mid), 0.0), f"{nm} {a} {mid} 0")
        self.passive(mid, b, "RLC" if self.category in ("lossy", "active") else "LC")
        self.vsense.append(nm)
        return nm

    def controlled(self, nodes: list[str]) -> None:
        kind = str(self.rng.choice(list("EFGH")))
        gain = float(f"{self.rng.choice([-1, 1]) * np.exp(self.rng.uniform(-2, 1)):.4g}")
        a, b, c, d = (str(v) for v in self.rng.choice(nodes, 4))
        if a == b:
            return
        nm = self.name(kind)
        if kind in "EG":
            if c == d:
                return
            if kind == "E" and not self.forest.try_add(a, b):
                return
            if kind == "G":
                gain *= 1e-3  # S: comparable with the passive admittances
            self.add(Elem(kind, nm, (a, b, c, d), gain), f"{nm} {a} {b} {c} {d} {_fmt(gain)}")
        else:
            vs = self.sense(nodes)
            if vs is None:
                return
            if kind == "H":
                gain *= 1e2  # Ω
                if not self.forest.try_add(a, b):
                    return
            self.add(Elem(kind, nm, (a, b), gain, ref=(vs,)), f"{nm} {a} {b} {vs} {_fmt(gain)}")
        self.features.add(kind)

    def subckt(self, nodes: list[str], lossy: bool) -> None:
        """A parameterised two-port cell, instanced once or twice with overrides."""
        self.pre += [".subckt cell a b params: lv=1m cv=1u" + (" rv=100" if lossy else ""),
                     "L1 a m {lv}", "C1 m b {cv}"] + (["R1 m b {rv}"] if lossy else []) + [".ends cell"]
        for k in range(int(self.rng.integers(1, 3))):
            a, b = (str(v) for v in self.rng.choice(nodes, 2, replace=False))
            x = f"X{k + 1}"
            over = {"lv": 1e-3, "cv": 1e-6, "rv": 100.0}
            words = []
            for p, kind in (("lv", "L"), ("cv", "C")) + ((("rv", "R"),) if lossy else ()):
                if self.rng.random() < 0.7:
                    over[p] = self.value(kind)
                    words.append(f"{p}={_fmt(over[p])}")
            self.lines.append(f"{x} {a} {b} cell " + " ".join(words))
            m = f"{x.lower()}.m"
            self.elems.append(Elem("L", f"L.{x}.L1", (a, m), over["lv"]))
            self.elems.append(Elem("C", f"C.{x}.C1", (m, b), over["cv"]))
            if lossy:
                self.elems.append(Elem("R", f"R.{x}.R1", (m, b), over["rv"]))
        self.features.add("subckt")


def generate(seed: int, *, category: str | None = None, max_nodes: int = 8,
             attempt: int = 0) -> Deck:
    """The deck of ``seed`` (see the module docstring). ``category`` forces one;
    ``max_nodes``: most top-level nodes (2 … max_nodes); ``attempt``: the n-th redraw
    of a seed whose first draws the oracle rejected (:func:`draw` handles that)."""
    rng = np.random.default_rng([int(seed), int(attempt), 17])
    if category is None:
        category = str(rng.choice(CATEGORIES, p=WEIGHTS))
    if category not in CATEGORIES:
        raise ValueError(f"category must be one of {CATEGORIES}, got {category!r}")
    b = _Builder(rng, category)
    lossy = category in ("lossy", "active")
    kinds = "RLC" if lossy else "LC"
    k = int(rng.integers(2, max_nodes + 1))
    top = [f"n{i + 1}" for i in range(k)]
    allnodes = ["0"] + top
    for i, nd in enumerate(top):  # spanning tree through ground
        b.passive(nd, str(rng.choice(allnodes[:i + 1])), kinds)
    for _ in range(int(rng.integers(0, k + 1))):  # extra branches
        a, c = (str(v) for v in rng.choice(allnodes, 2, replace=False))
        b.passive(a, c, kinds)
    if rng.random() < 0.6:
        for _ in range(int(rng.integers(1, 3))):
            b.transformer(allnodes)
    if rng.random() < 0.3:
        b.subckt(allnodes, lossy)
    if category in ("lossless", "active"):
        for _ in range(int(rng.integers(1, 4))):
            b.controlled(allnodes)
        if not any(e.kind in "EFGH" and not e.name.startswith(("ET", "FT")) for e in b.elems):
            b.controlled(allnodes)
    b.coupling()
    # drives: current sources (the fast path's), now and then a voltage drive elsewhere
    for _ in range(int(rng.integers(1, 3))):
        nd = str(rng.choice(top))
        nm = b.name("I")
        mag = float(f"{rng.uniform(0.1, 2.0):.3g}")
        ph = float(f"{rng.choice([0.0, rng.uniform(-180, 180)]):.3g}")
        b.add(Elem("I", nm, ("0", nd), mag, phase=ph),
              f"{nm} 0 {nd} AC {_fmt(mag)}" + (f" {_fmt(ph)}" if ph else ""))
    if category != "reciprocal" and rng.random() < 0.3:
        nd = str(rng.choice(top))
        if b.forest.try_add(nd, "0"):
            nm = b.name("V")
            b.add(Elem("V", nm, (nd, "0"), 1.0), f"{nm} {nd} 0 AC 1")
            b.features.add("V-drive")
    text = "\n".join([f"* difftest seed {seed} attempt {attempt}: {category}"] + b.pre + b.lines
                     + [f".ac dec {PER_DECADE} {_fmt(FSTART)} {_fmt(FSTOP)}", ".end"]) + "\n"
    return Deck(int(seed), category, text, b.elems, top, features=b.features)


def draw(seed: int, accept, *, category: str | None = None, max_nodes: int = 8,
         attempts: int = 20) -> Deck:
    """The first deck of ``seed`` that ``accept(deck)`` takes (the oracle's well-posedness
    check); raises RuntimeError after ``attempts`` redraws."""
    for attempt in range(attempts):
        d = generate(seed, category=category, max_nodes=max_nodes, attempt=attempt)
        if accept(d):
            return d
    raise RuntimeError(f"seed {seed}: no well-posed deck in {attempts} attempts")
