"""One chunk of a study's configurations, solved by ``lumped`` (batched) or ``analog`` (one by one).

:func:`solve_chunk` is what runs on a worker (in-process, a process-pool worker or a Dask
worker): a plain function of a picklable :class:`StudyContext`, the index of the chunk's first
configuration and its parameter values [n, len(paths)]; it returns a :class:`Chunk` of
long-form columns, one entry per (configuration, mode), in configuration then mode order.
"""
from __future__ import annotations

import math
import uuid
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from ...errors import ModelError
from ..model import Model
from ..paths import ConfigurationError, Path, apply, apply_beam, describe, sprung_arrays
from .batch import BeamBasis, Rows, _ConfigError, cpm_to_omega, solve_damped, solve_undamped

METHODS = ("lumped", "analog")


class StudyError(ModelError):
    """A study that cannot be run or whose result cannot be trusted; ``path`` names the
    varied path at fault, when one is."""

    def __init__(self, message: str, path: str | None = None):
        super().__init__(message)
        self.path = path

    def __reduce__(self):
        return (type(self), (self.message, self.path))


@dataclass(frozen=True, eq=False)
class StudyContext:
    """What every chunk needs: the base ``model``, the varied ``paths``, the ``method``,
    ``max_cpm`` (``None``: every mode) and whether the table has a ``zeta`` column."""

    model: Model
    paths: tuple[Path, ...]
    method: str = "lumped"
    max_cpm: float | None = None
    damped: bool = False
    token: str = field(default_factory=lambda: uuid.uuid4().hex)

    @property
    def columns(self) -> list[str]:
        """The table's columns, in order."""
        return (["config"] + [p.text for p in self.paths]
                + ["mode", "frequency_cpm", "nodes", "added", "sprung_energy_fraction"]
                + (["zeta"] if self.damped else []) + ["certified_modes"])

    @property
    def omega_max(self) -> float | None:
        return None if self.max_cpm is None else cpm_to_omega(self.max_cpm)


@dataclass(frozen=True, eq=False)
class Chunk:
    """Configurations ``start .. start + size − 1``: ``columns`` (name → array [rows]),
    ``overdamped`` (modes left out: they do not oscillate), ``empty`` (configurations with no
    mode at or below max_cpm), ``notes`` (warnings the solvers gave, once each)."""

    start: int
    size: int
    columns: dict
    overdamped: int = 0
    empty: int = 0
    notes: tuple[str, ...] = ()

    @property
    def rows(self) -> int:
        return int(self.columns["config"].size)


def _named(ctx: StudyContext, start: int, values: np.ndarray, k: int, message: str) -> StudyError:
    """An error of configuration ``k`` of a chunk, named by its number and values."""
    path = next((p.text for p in ctx.paths if message.startswith(p.text + ":")), None)
    return StudyError(f"configuration {start + k} ({describe(ctx.paths, values[k])}): {message}", path)


#: bare-beam bases by (study, beam values), per process (a worker solves many chunks)
_BASES: dict = {}


def _basis(ctx: StudyContext, key: tuple, beam) -> BeamBasis:
    k = (ctx.token, key)
    b = _BASES.get(k)
    if b is None:
        if len(_BASES) >= 64:
            _BASES.clear()
        b = _BASES[k] = BeamBasis.of(beam)
    return b


def lumped_rows(ctx: StudyContext, start: int, values: np.ndarray) -> Rows:
    """The lumped method for the configurations ``values`` [n, P] (rows in config, mode order)."""
    n = values.shape[0]
    beam_cols = [j for j, p in enumerate(ctx.paths) if p.on_beam]
    if beam_cols:
        keys, inverse = np.unique(values[:, beam_cols], axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
    else:
        keys, inverse = np.zeros((1, 0)), np.zeros(n, dtype=np.int64)
    parts: list[Rows] = []
    where: list[np.ndarray] = []
    certified = np.zeros(n, dtype=np.int64)
    overdamped = np.zeros(n, dtype=np.int64)
    om = ctx.omega_max
    for g, key in enumerate(keys):
        idx = np.flatnonzero(inverse == g)
        beam = ctx.model.beam
        if beam_cols:
            try:
                beam = apply_beam(beam, ctx.paths, values[idx[0]])
            except ModelError as exc:
                raise _named(ctx, start, values, int(idx[0]), exc.message) from None
        try:
            sp = sprung_arrays(ctx.model, beam, ctx.paths, values[idx])
        except ConfigurationError as exc:
            raise _named(ctx, start, values, int(idx[exc.index]), exc.message) from None
        basis = _basis(ctx, tuple(key.tolist()), beam)
        damped = sp.damped  # dampers or a hull loss factor: the batched complex modes
        plain = np.flatnonzero(~damped)
        if plain.size:
            try:
                r = solve_undamped(basis, sp.take(plain), om)
            except _ConfigError as exc:
                if exc.index < 0:  # a property of the beam, not of a configuration
                    raise StudyError(f"max_cpm: {exc.message}") from None
                raise _named(ctx, start, values, int(idx[plain[exc.index]]), exc.message) from None
            parts.append(r)
            where.append(idx[plain][r.config])
            certified[idx[plain]] = r.certified
        viscous = np.flatnonzero(damped)
        if viscous.size:
            try:
                r = solve_damped(basis, sp.take(viscous), om)
            except _ConfigError as exc:
                raise _named(ctx, start, values, int(idx[viscous[exc.index]]), exc.message) from None
            parts.append(r)
            where.append(idx[viscous][r.config])
            certified[idx[viscous]] = r.certified
            overdamped[idx[viscous]] = r.overdamped
    if not parts:
        e_i, e_f = np.zeros(0, dtype=np.int64), np.zeros(0)
        return Rows(e_i, e_i, e_f, e_i, np.zeros(0, dtype=bool), e_f, e_f, certified, overdamped)
    config = np.concatenate(where)
    mode = np.concatenate([p.mode for p in parts])
    order = np.lexsort((mode, config))
    cat = lambda name: np.concatenate([getattr(p, name) for p in parts])[order]  # noqa: E731
    return Rows(config=config[order], mode=mode[order], cpm=cat("cpm"), nodes=cat("nodes"),
                added=cat("added"), fraction=cat("fraction"), zeta=cat("zeta"), certified=certified,
                overdamped=overdamped)


def analog_rows(ctx: StudyContext, start: int, values: np.ndarray, record: bool = True,
                nominal: bool = False) -> tuple[Rows, set[str]]:
    """The analog method, one configuration at a time, each list certified against the
    inertia count (undamped) or the complex modes (damped) of the lumped model of the beam the
    circuit represents. ``nominal``: build the circuits with the derived α, β (the beam as
    given, whatever α, β the model gives)."""
    from ..lumped import assemble, count_below, lumped_modes
    from ..model import Scaling
    from ..solve import analog_modes, represented_beam

    n = values.shape[0]
    cols = {k: [] for k in ("config", "mode", "cpm", "nodes", "added", "fraction", "zeta")}
    certified = np.zeros(n, dtype=np.int64)
    overdamped = np.zeros(n, dtype=np.int64)
    notes: set[str] = set()
    for k in range(n):
        try:
            model = apply(ctx.model, ctx.paths, values[k])
            if nominal and not model.scaling.is_consistent:
                sc = model.scaling
                model = replace(model, scaling=Scaling(sc.lam, sc.nu, sc.tau))
            beam = represented_beam(model)
            if record:  # a worker's warnings travel back with its chunk, once each
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    modes = analog_modes(model, max_cpm=ctx.max_cpm)
                notes.update(str(w.message) for w in caught)
            else:
                modes = analog_modes(model, max_cpm=ctx.max_cpm)
            if model.damped:
                ref = lumped_modes(beam, model.sprung_masses, ctx.max_cpm, loss_factor=model.loss_factor)
                expected, how = len(ref), "the lumped model's complex modes"
                from ..lumped import overdamped_count

                overdamped[k] = overdamped_count(beam, model.sprung_masses, model.loss_factor)
            else:
                system = assemble(beam, model.sprung_masses)
                total = system.n_dof - int(np.count_nonzero(~np.any(system.M != 0, axis=1))) - 2
                expected = total if ctx.max_cpm is None else count_below(system, cpm_to_omega(ctx.max_cpm)) - 2
                how = "the inertia count of the lumped K - w^2 M"
        except ModelError as exc:
            raise _named(ctx, start, values, k, exc.message) from None
        if len(modes) != expected:
            raise _named(ctx, start, values, k, f"the analog found {len(modes)} modes, {how} says {expected}: "
                                                "its list is incomplete")
        certified[k] = expected
        for j, m in enumerate(modes):
            cols["config"].append(k)
            cols["mode"].append(j + 1)
            cols["cpm"].append(m.cpm)
            cols["nodes"].append(-1 if m.nodes is None else m.nodes)
            cols["added"].append(m.added)
            cols["fraction"].append(m.sprung_energy_fraction)
            cols["zeta"].append(m.damping_ratio or 0.0)
    rows = Rows(config=np.array(cols["config"], dtype=np.int64), mode=np.array(cols["mode"], dtype=np.int64),
                cpm=np.array(cols["cpm"], dtype=float), nodes=np.array(cols["nodes"], dtype=np.int64),
                added=np.array(cols["added"], dtype=bool), fraction=np.array(cols["fraction"], dtype=float),
                zeta=np.array(cols["zeta"], dtype=float), certified=certified, overdamped=overdamped)
    return rows, notes


def solve_chunk(ctx: StudyContext, start: int, values: np.ndarray) -> Chunk:
    """Configurations ``start ..`` with parameter values ``values`` [n, P] as a :class:`Chunk`."""
    values = np.asarray(values, dtype=float).reshape(-1, len(ctx.paths))
    notes: set[str] = set()
    with np.errstate(all="ignore"):
        if ctx.method == "lumped":
            rows = lumped_rows(ctx, start, values)
        else:
            rows, notes = analog_rows(ctx, start, values)
    return to_chunk(ctx, start, values, rows, notes)


def to_chunk(ctx: StudyContext, start: int, values: np.ndarray, rows: Rows, notes=()) -> Chunk:
    """The table's columns of ``rows``."""
    c = rows.config
    cols: dict = {"config": (start + c).astype(np.int64)}
    for j, p in enumerate(ctx.paths):
        v = values[c, j]
        cols[p.text] = v.astype(np.int64) if p.integer else v
    cols["mode"] = rows.mode
    cols["frequency_cpm"] = rows.cpm
    cols["nodes"] = rows.nodes
    cols["added"] = rows.added
    cols["sprung_energy_fraction"] = rows.fraction
    if ctx.damped:
        cols["zeta"] = rows.zeta
    cols["certified_modes"] = rows.certified[c]
    empty = int(np.count_nonzero(np.bincount(c, minlength=values.shape[0]) == 0))
    return Chunk(start=start, size=values.shape[0], columns=cols, overdamped=int(rows.overdamped.sum()),
                 empty=empty, notes=tuple(sorted(notes)))


def is_damped_study(model: Model, paths, design) -> bool:
    """True when some configuration may have a damper or a loss factor (the zeta column)."""
    if model.damped:
        return True
    for j, p in enumerate(paths):
        if (p.kind == "loss" or (p.kind == "sprung" and p.field == "damping")) and np.any(design.column(j) != 0):
            return True
    return False


def check_max_cpm(max_cpm) -> float | None:
    if max_cpm is None:
        return None
    if isinstance(max_cpm, bool) or not isinstance(max_cpm, (int, float)) or not (math.isfinite(max_cpm)
                                                                                   and max_cpm > 0):
        raise StudyError(f"max_cpm: must be a positive number, got {max_cpm!r}")
    return float(max_cpm)
