"""Model values named by path, for parameter studies: ``sprung_mass[0].f0_cpm = 250`` → a new Model.

Paths (the model file's key names, docs/theory.md §2, §7.4):

- ``sprung_mass[i].station`` (an integer 0..N), ``.mass`` (ton-sec²/ft), ``.fraction`` (of
  the station's mass), ``.K`` (ton/ft), ``.f0_cpm``, ``.f0_hz``, ``.omega0`` (rad/s),
  ``.damping`` (ton-sec/ft; 0 means no damper);
- ``damping.loss_factor`` (hysteretic η ≥ 0);
- ``beam.EI``, ``beam.mu``, ``beam.KAG``, ``beam.rotary_inertia_per_length``: a uniform beam's
  continuous values (the beam is lumped again, as the model file does), those it has;
- ``beam.masses*``, ``beam.bending_flexibility*``, ``beam.shear_flexibility*``,
  ``beam.rotary_inertia*``: a scale factor on that station-table column (those the beam has;
  a scaled uniform beam is a station table from then on).

How a sprung mass changes when some of its values are set (the rest are kept):

- its station is set first, then its mass (``mass``, or ``fraction`` × the mass of its
  station on the configuration's beam), then its spring: ``K`` as given, or from ``f0_cpm``,
  ``f0_hz``, ``omega0`` with the configuration's mass (K = ω0²·m). When no spring value is
  set the sprung mass keeps its **tuning** f0 (K scales with the mass): the report's
  argument (docs/theory.md §1) varies the mass at fixed ω0;
- a sprung mass keeps its mass in ton-sec²/ft when its station or the beam changes, unless
  ``fraction`` is set.

Every value goes through the model's own checks (:class:`~analyzer.mechanics.model.SprungMass`,
:class:`~analyzer.mechanics.model.Model`, :class:`~analyzer.mechanics.model.Beam`), so a value
the model would reject raises its :class:`~analyzer.errors.ModelError`, the message starting
with the path.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from ..errors import ModelError
from .model import Beam, Model, SprungMass
from .stations import did_you_mean

SPRUNG_FIELDS = ("station", "mass", "fraction", "K", "f0_cpm", "f0_hz", "omega0", "damping")
MASS_FIELDS = ("mass", "fraction")
SPRING_FIELDS = ("K", "f0_cpm", "f0_hz", "omega0")
UNIFORM_FIELDS = ("EI", "mu", "KAG", "rotary_inertia_per_length")
COLUMN_FIELDS = ("masses", "bending_flexibility", "shear_flexibility", "rotary_inertia")
LOSS_PATH = "damping.loss_factor"

_SPRUNG_RE = re.compile(r"^sprung_mass\[(\d+)\]\.(\w+)$")
TWO_PI = 2.0 * math.pi


class ConfigurationError(ModelError):
    """A value of configuration ``index`` (of a batch) that the model rejects."""

    def __init__(self, message: str, index: int = -1):
        super().__init__(message)
        self.index = index

    def __reduce__(self):  # pickled across processes (a pool or a Dask cluster)
        return (type(self), (self.message, self.index))


@dataclass(frozen=True)
class Path:
    """A parsed path. ``kind``: ``"sprung"`` (``index``, ``field``), ``"loss"``,
    ``"uniform"`` (``field`` a continuous value) or ``"scale"`` (``field`` a column)."""

    text: str
    kind: str
    field: str
    index: int | None = None

    @property
    def on_beam(self) -> bool:
        """True when the path changes the beam (configurations then have different beams)."""
        return self.kind in ("uniform", "scale")

    @property
    def integer(self) -> bool:
        """True when the value must be an integer (a station)."""
        return self.kind == "sprung" and self.field == "station"


def valid_paths(model: Model) -> list[str]:
    """Every path of ``model``, in a stable order."""
    out = [f"sprung_mass[{i}].{f}" for i in range(len(model.sprung_masses)) for f in SPRUNG_FIELDS]
    out.append(LOSS_PATH)
    beam = model.beam
    if beam.is_uniform:
        out += [f"beam.{f}" for f in UNIFORM_FIELDS if getattr(beam, f) is not None]
    out += [f"beam.{f}*" for f in COLUMN_FIELDS if getattr(beam, f) is not None]
    return out


def parse_path(text: str, model: Model) -> Path:
    """The :class:`Path` of ``text`` in ``model``; an unknown path raises :class:`ModelError`
    naming the closest valid one."""
    valid = valid_paths(model)
    t = str(text).strip()
    if t not in valid:
        raise ModelError(_unknown(t, model, valid))
    if t == LOSS_PATH:
        return Path(t, "loss", "loss_factor")
    m = _SPRUNG_RE.match(t)
    if m:
        return Path(t, "sprung", m.group(2), int(m.group(1)))
    name = t[len("beam."):]
    if name.endswith("*"):
        return Path(t, "scale", name[:-1])
    return Path(t, "uniform", name)


def _unknown(t: str, model: Model, valid: list[str]) -> str:
    beam = model.beam
    m = _SPRUNG_RE.match(t)
    n = len(model.sprung_masses)
    if m and m.group(2) in SPRUNG_FIELDS and int(m.group(1)) >= n:
        have = "none" if not n else "sprung_mass[0]" if n == 1 else f"sprung_mass[0..{n - 1}]"
        return f"{t}: unknown path: the model has {n} sprung mass(es) ({have})"
    if t.startswith("beam.") and t[5:] in UNIFORM_FIELDS and not beam.is_uniform:
        return (f"{t}: unknown path: the beam is a station table, not uniform (EI, mu); scale its "
                f"columns instead ({', '.join(p for p in valid if p.endswith('*'))})")
    if t.startswith("beam.") and t[5:] in COLUMN_FIELDS:
        return f"{t}: unknown path (did you mean '{t}*'? a station-table column is scaled by a factor)"
    starts = [v for v in valid if v.startswith(t)]
    hint = (f" (did you mean {' or '.join(repr(v) for v in starts)}?)" if 1 < len(starts) <= 4
            else did_you_mean(t, valid))
    return f"{t}: unknown path{hint}; the paths of this model are {', '.join(valid)}"


def parse_paths(texts: Sequence[str], model: Model) -> list[Path]:
    """:func:`parse_path` of each, refusing a path given twice and two ways of giving one
    sprung mass's mass (``mass`` and ``fraction``) or spring (``K``, ``f0_cpm``, ...)."""
    paths = [parse_path(t, model) for t in texts]
    seen: dict[str, str] = {}
    for p in paths:
        if p.text in seen:
            raise ModelError(f"{p.text}: varied twice")
        seen[p.text] = p.text
    for i in range(len(model.sprung_masses)):
        for group, what in ((MASS_FIELDS, "mass"), (SPRING_FIELDS, "spring")):
            given = [p.text for p in paths if p.kind == "sprung" and p.index == i and p.field in group]
            if len(given) > 1:
                raise ModelError(f"{given[1]}: two ways of giving sprung_mass[{i}]'s {what} "
                                 f"({', '.join(given)}); vary one")
    return paths


# ---------------------------------------------------------------------------
# applying values
# ---------------------------------------------------------------------------
def _station_value(path: Path, value: float) -> int:
    v = float(value)
    if not (math.isfinite(v) and v == int(v)):
        raise ModelError(f"{path.text}: a station must be an integer, got {value!r}")
    return int(v)


def apply_beam(beam: Beam, paths: Sequence[Path], values: Sequence[float]) -> Beam:
    """``beam`` with the beam paths' values (other paths ignored)."""
    uniform = {p.field: float(v) for p, v in zip(paths, values) if p.kind == "uniform"}
    scales = {p.field: float(v) for p, v in zip(paths, values) if p.kind == "scale"}
    path_of = {p.field: p.text for p in paths if p.on_beam}
    try:
        if uniform:
            kw = {f: getattr(beam, f) for f in UNIFORM_FIELDS}
            kw.update(uniform)
            beam = Beam.uniform(beam.length, kw["EI"], kw["mu"], beam.sections, KAG=kw["KAG"],
                                rotary_inertia_per_length=kw["rotary_inertia_per_length"])
        if scales:
            for f, v in scales.items():
                if not (math.isfinite(v) and v > 0):
                    raise ModelError(f"{f}: a scale factor must be a positive number, got {v!r}")
            cols = {f: getattr(beam, f) * v for f, v in scales.items()}
            # the continuous description no longer describes the scaled table
            beam = replace(beam, **cols, EI=None, mu=None, KAG=None, rotary_inertia_per_length=None)
    except ModelError as exc:
        key = exc.message.split(":", 1)[0].split(" ")[0]
        text = path_of.get(key) or next(iter(path_of.values()))
        raise ModelError(f"{text}: {exc.message.split(':', 1)[-1].strip()}") from None
    return beam


def apply(model: Model, paths: Sequence[Path], values: Sequence[float]) -> Model:
    """A new :class:`Model`: ``model`` with each path set to its value (see the module docstring).

    Raises :class:`ModelError` (message starting with the path) for a value the model rejects.
    """
    if len(paths) != len(values):
        raise ValueError("apply: one value per path")
    beam = apply_beam(model.beam, paths, values) if any(p.on_beam for p in paths) else model.beam
    loss = model.loss_factor
    per: dict[int, dict[str, tuple[Path, float]]] = {}
    for p, v in zip(paths, values):
        if p.kind == "loss":
            loss = float(v)
            if not (math.isfinite(loss) and loss >= 0):
                raise ModelError(f"{p.text}: must be a non-negative number, got {v!r}")
        elif p.kind == "sprung":
            per.setdefault(p.index, {})[p.field] = (p, float(v))
    sprung = list(model.sprung_masses)
    for i, fields in per.items():
        sprung[i] = _sprung(sprung[i], fields, beam, i)
    for i, s in enumerate(sprung):
        if not 0 <= s.station <= beam.sections:
            raise ModelError(f"sprung_mass[{i}].station: {s.station} is out of range 0..{beam.sections}")
    try:
        return replace(model, beam=beam, sprung_masses=tuple(sprung), loss_factor=loss)
    except ModelError as exc:
        text = exc.message
        raise ModelError(text if text.startswith(("sprung_mass[", "damping.", "beam.")) else f"beam.{text}") \
            from None


def _sprung(s: SprungMass, fields: dict[str, tuple[Path, float]], beam: Beam, i: int) -> SprungMass:
    prefix = f"sprung_mass[{i}]."
    try:
        station = s.station
        if "station" in fields:
            station = _station_value(*fields["station"])
            if not 0 <= station <= beam.sections:
                raise ModelError(f"station: {station} is out of range 0..{beam.sections}")
        mass = s.mass
        if "mass" in fields:
            mass = fields["mass"][1]
        elif "fraction" in fields:
            frac = fields["fraction"][1]
            if not (math.isfinite(frac) and frac > 0):
                raise ModelError(f"fraction: must be a positive number, got {frac!r}")
            mass = frac * float(beam.masses[station])
        spring = [f for f in SPRING_FIELDS if f in fields]
        damping = s.damping
        if "damping" in fields:
            c = fields["damping"][1]
            if not (math.isfinite(c) and c >= 0):
                raise ModelError(f"damping: must be a number >= 0 (0: no damper), got {c!r}")
            damping = None if c == 0 else c  # 0: no damper (a damper must be positive)
        if spring:
            f = spring[0]
            return SprungMass.from_spec(station, mass=mass, damping=damping, name=s.name,
                                        **{f: fields[f][1]})
        # no spring value set: keep the tuning ω0 (K scales with the mass)
        w0 = s.omega0
        return SprungMass.from_spec(station, mass=mass, omega0=w0, damping=damping, name=s.name)
    except ModelError as exc:
        text = exc.message
        raise ModelError(text if text.startswith("sprung_mass[") else prefix + text) from None


def describe(paths: Sequence[Path], values: Sequence[float]) -> str:
    """``sprung_mass[0].f0_cpm = 250, sprung_mass[0].fraction = 0.1`` (values as given)."""
    return ", ".join(f"{p.text} = {_fmt(p, v)}" for p, v in zip(paths, values))


def _fmt(p: Path, v: float) -> str:
    v = float(v)
    if p.integer and math.isfinite(v) and v == int(v):
        return str(int(v))
    return repr(v)


# ---------------------------------------------------------------------------
# many configurations at once (the batched lumped solver)
# ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SprungArrays:
    """The sprung masses of C configurations of one beam, as arrays [C, S].

    ``station`` (int), ``mass`` (ton-sec²/ft), ``K`` (ton/ft), ``damping`` (ton-sec/ft, 0 for
    none), ``loss_factor`` [C].
    """

    station: np.ndarray
    mass: np.ndarray
    K: np.ndarray
    damping: np.ndarray
    loss_factor: np.ndarray

    @property
    def damped(self) -> np.ndarray:
        """[C] bool: the configuration has a damper or a loss factor."""
        return np.any(self.damping > 0, axis=1) | (self.loss_factor > 0)

    def take(self, idx: np.ndarray) -> "SprungArrays":
        """The configurations ``idx``."""
        return SprungArrays(self.station[idx], self.mass[idx], self.K[idx], self.damping[idx],
                            self.loss_factor[idx])

    def sprung_masses(self, k: int) -> list[SprungMass]:
        """Configuration ``k``'s sprung masses as :class:`SprungMass` objects."""
        return [SprungMass(int(self.station[k, i]), float(self.mass[k, i]), float(self.K[k, i]),
                           float(self.damping[k, i]) if self.damping[k, i] > 0 else None)
                for i in range(self.mass.shape[1])]


def sprung_arrays(model: Model, beam: Beam, paths: Sequence[Path], values: np.ndarray) -> SprungArrays:
    """The sprung masses of each configuration (rows of ``values`` [C, len(paths)]) on ``beam``,
    with the rules of :func:`apply`, vectorised. The first configuration whose values the model
    would reject raises :func:`apply`'s :class:`ModelError` (the caller names the configuration).
    """
    values = np.asarray(values, dtype=float).reshape(-1, len(paths))
    C, S = values.shape[0], len(model.sprung_masses)
    base = model.sprung_masses
    station = np.tile(np.array([s.station for s in base], dtype=np.int64), (C, 1))
    mass = np.tile(np.array([s.mass for s in base], dtype=float), (C, 1))
    K = np.tile(np.array([s.K for s in base], dtype=float), (C, 1))
    damping = np.tile(np.array([s.damping or 0.0 for s in base], dtype=float), (C, 1))
    loss = np.full(C, model.loss_factor)
    col = {p.text: j for j, p in enumerate(paths)}
    bad = np.zeros(C, dtype=bool)
    with np.errstate(all="ignore"):
        for p in paths:
            v = values[:, col[p.text]]
            if p.kind == "loss":
                loss = v.copy()
                bad |= ~(np.isfinite(v) & (v >= 0))
        for i in range(S):
            mine = {p.field: values[:, col[p.text]] for p in paths if p.kind == "sprung" and p.index == i}
            if "station" in mine:
                v = mine["station"]
                ok = np.isfinite(v) & (v == np.round(v)) & (v >= 0) & (v <= beam.sections)
                bad |= ~ok
                station[:, i] = np.where(ok, v, 0).astype(np.int64)
            w0sq = K[:, i] / mass[:, i]
            if "mass" in mine:
                mass[:, i] = mine["mass"]
            elif "fraction" in mine:
                mass[:, i] = mine["fraction"] * beam.masses[station[:, i]]
                bad |= ~(mine["fraction"] > 0)
            spring = [f for f in SPRING_FIELDS if f in mine]
            if spring:
                f = spring[0]
                v = mine[f]
                bad |= ~(np.isfinite(v) & (v > 0))
                w0 = {"K": None, "omega0": v, "f0_cpm": v * TWO_PI / 60.0, "f0_hz": v * TWO_PI}[f]
                K[:, i] = v if w0 is None else w0 * w0 * mass[:, i]
            else:
                K[:, i] = w0sq * mass[:, i]
            if "damping" in mine:
                damping[:, i] = mine["damping"]
        bad |= ~np.all(np.isfinite(mass) & (mass > 0) & np.isfinite(K) & (K > 0), axis=1)
        bad |= ~np.all(np.isfinite(damping) & (damping >= 0), axis=1)
        bad |= ~(np.isfinite(loss) & (loss >= 0))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        try:
            apply(replace(model, beam=beam), [p for p in paths if not p.on_beam],
                  [values[k, col[p.text]] for p in paths if not p.on_beam])
        except ModelError as exc:
            raise ConfigurationError(exc.message, k) from None
        raise ConfigurationError("the spring or the mass is not a positive finite number", k)
    return SprungArrays(station=station, mass=mass, K=K, damping=damping, loss_factor=loss)
