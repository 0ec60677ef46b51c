"""The configurations of a parameter study: value specs and the two designs (grid, Latin hypercube).

A spec (``--vary PATH=SPEC``) is ``start:stop:count`` (``count`` evenly spaced values, both
ends included), ``log:start:stop:count`` (geometric spacing, start and stop > 0) or a comma
list ``a,b,c`` (one value is a list of one). The ``grid`` design is the Cartesian product of
the paths' values, the first path varying slowest (configuration k is
``numpy.unravel_index(k, counts)``). The ``lhs`` design draws ``samples`` points of a Latin
hypercube (:class:`scipy.stats.qmc.LatinHypercube`, seeded, so reproducible) and maps each
coordinate u ∈ [0, 1) onto its path's range: linear, geometric for ``log:``, an equal share
of the list for a comma list, and the integers start..stop for a station. In ``lhs`` a range
may omit its count (``start:stop``); a count given is not used (the caller says so).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ...errors import ModelError
from ..paths import Path

DESIGNS = ("grid", "lhs")
#: the most configurations one study may have (a typo such as 1:2:1e9 must be an error); a
#: grid is generated chunk by chunk, an lhs design's samples are held (8 bytes per value)
MAX_CONFIGURATIONS = 100_000_000
MAX_SAMPLES = 10_000_000


@dataclass(frozen=True, eq=False)
class Spec:
    """One path's values. ``kind``: ``"linear"``, ``"log"`` or ``"list"``; ``count`` is
    ``None`` for a range given without one (``lhs`` only)."""

    text: str
    kind: str
    start: float = 0.0
    stop: float = 0.0
    count: int | None = None
    items: tuple[float, ...] = field(default=())

    def grid_values(self, path: Path) -> np.ndarray:
        """The values of the ``grid`` design [count]."""
        if self.kind == "list":
            v = np.array(self.items)
        elif self.count is None:
            raise ModelError(f"{path.text}={self.text}: a grid needs a count (start:stop:count)")
        elif self.kind == "log":
            v = np.geomspace(self.start, self.stop, self.count)
        else:
            v = np.linspace(self.start, self.stop, self.count)
        if path.integer:
            bad = v[v != np.round(v)]
            if bad.size:
                raise ModelError(f"{path.text}={self.text}: a station must be an integer, the spec gives "
                                 f"{float(bad[0])!r}")
        return v

    def from_unit(self, path: Path, u: np.ndarray) -> np.ndarray:
        """Map u ∈ [0, 1) [n] onto the spec's range (the ``lhs`` design)."""
        u = np.asarray(u, dtype=float)
        if self.kind == "list":
            k = np.minimum((u * len(self.items)).astype(np.int64), len(self.items) - 1)
            return np.array(self.items)[k]
        if path.integer:
            lo, hi = self.start, self.stop
            if lo != round(lo) or hi != round(hi):
                raise ModelError(f"{path.text}={self.text}: a station range needs integer ends")
            lo, hi = int(min(lo, hi)), int(max(lo, hi))
            return (lo + np.minimum((u * (hi - lo + 1)).astype(np.int64), hi - lo)).astype(float)
        if self.kind == "log":
            return np.exp(math.log(self.start) + u * (math.log(self.stop) - math.log(self.start)))
        return self.start + u * (self.stop - self.start)


def _number(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ModelError(f"{what}: {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise ModelError(f"{what}: {text.strip()!r} is not a finite number")
    return v


def parse_spec(text: str, path: str = "") -> Spec:
    """A :class:`Spec` from ``start:stop:count``, ``log:start:stop:count``, ``start:stop``
    or ``a,b,c``; a bad spec raises :class:`ModelError` naming ``path=text``."""
    t = str(text).strip()
    what = f"{path}={t}" if path else t
    if not t:
        raise ModelError(f"{what}: empty spec (give start:stop:count, log:start:stop:count or a,b,c)")
    if ":" not in t:
        parts = [p for p in t.split(",")]
        if any(not p.strip() for p in parts):
            raise ModelError(f"{what}: an empty item in the list")
        return Spec(t, "list", items=tuple(_number(p, what) for p in parts))
    parts = t.split(":")
    kind = "linear"
    if parts[0].strip().lower() == "log":
        kind, parts = "log", parts[1:]
    if len(parts) not in (2, 3):
        raise ModelError(f"{what}: a range is start:stop:count (or log:start:stop:count)")
    start, stop = _number(parts[0], what), _number(parts[1], what)
    count = None
    if len(parts) == 3:
        c = parts[2].strip()
        try:
            count = int(c)
        except ValueError:
            raise ModelError(f"{what}: the count {c!r} is not an integer") from None
        if count < 1:
            raise ModelError(f"{what}: the count must be at least 1, got {count}")
        if count > MAX_CONFIGURATIONS:
            raise ModelError(f"{what}: the count {count} is more than {MAX_CONFIGURATIONS}")
    if kind == "log" and not (start > 0 and stop > 0):
        raise ModelError(f"{what}: a log range needs start and stop > 0")
    if count == 1 and start != stop:
        raise ModelError(f"{what}: one value of a range from {start!r} to {stop!r} is ambiguous; give "
                         f"the value alone ({start!r})")
    return Spec(t, kind, start, stop, count)


@dataclass(frozen=True, eq=False)
class Design:
    """The configurations of a study: ``values(a, b)`` [b − a, len(paths)], in order.

    ``kind`` ``"grid"`` (``axes``: each path's values) or ``"lhs"`` (``samples`` points,
    ``seed``); ``size``: the number of configurations.
    """

    paths: tuple[Path, ...]
    specs: tuple[Spec, ...]
    kind: str
    size: int
    axes: tuple[np.ndarray, ...] = ()
    seed: int | None = None
    _table: np.ndarray | None = None

    def values(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        stop = self.size if stop is None else min(stop, self.size)
        if self.kind == "lhs":
            return self._table[start:stop]
        idx = np.unravel_index(np.arange(start, stop), [a.size for a in self.axes])
        return np.stack([a[i] for a, i in zip(self.axes, idx)], axis=1) if self.axes else np.zeros((0, 0))

    def column(self, j: int) -> np.ndarray:
        """Every value path ``j`` takes (grid: its axis; lhs: its samples)."""
        return self.axes[j] if self.kind == "grid" else self._table[:, j]


def make_design(paths: Sequence[Path], specs: Sequence[Spec], kind: str = "grid",
                samples: int | None = None, seed: int | None = 0) -> Design:
    """The :class:`Design` of ``kind`` (``grid`` or ``lhs``) over ``paths`` and their ``specs``."""
    if kind not in DESIGNS:
        raise ModelError(f"design: must be one of {', '.join(DESIGNS)}, got {kind!r}")
    if not paths:
        raise ModelError("vary: give at least one PATH=SPEC")
    if kind == "grid":
        if samples is not None:
            raise ModelError("samples: only for the lhs design (a grid has the product of the counts)")
        size = math.prod(len(s.items) if s.kind == "list" else (s.count or 1) for s in specs)
        if size > MAX_CONFIGURATIONS:
            raise ModelError(f"vary: the grid has {size} configurations, more than {MAX_CONFIGURATIONS}")
        axes = tuple(s.grid_values(p) for p, s in zip(paths, specs))
        return Design(tuple(paths), tuple(specs), "grid", size, axes=axes, seed=seed)
    if samples is None or isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) \
            or samples < 1:
        raise ModelError(f"samples: the lhs design needs a number of samples >= 1, got {samples!r}")
    if samples > MAX_SAMPLES:
        raise ModelError(f"samples: {samples} is more than {MAX_SAMPLES} (the lhs design holds its samples; "
                         "split the study, or use a grid)")
    from scipy.stats import qmc

    try:
        sampler = qmc.LatinHypercube(d=len(paths), rng=np.random.default_rng(seed))
    except TypeError:  # scipy < 1.15
        sampler = qmc.LatinHypercube(d=len(paths), seed=np.random.default_rng(seed))
    u = sampler.random(int(samples))
    table = np.stack([s.from_unit(p, u[:, j]) for j, (p, s) in enumerate(zip(paths, specs))], axis=1)
    table.setflags(write=False)
    return Design(tuple(paths), tuple(specs), "lhs", int(samples), seed=seed, _table=table)
