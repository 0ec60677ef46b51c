"""Running a study: chunks of configurations in order, locally, on a process pool or on a Dask
cluster, streamed back as they arrive, then a seeded sample cross-checked by the other method.

Executors (all give the same table, chunk for chunk: the chunks are the same whatever runs
them):

- in-process (default);
- ``workers=N``: a :class:`concurrent.futures.ProcessPoolExecutor` of N processes;
- ``scheduler="tcp://HOST:PORT"``: an existing Dask distributed scheduler (``dask scheduler``,
  ``dask worker ...``); the context (model, paths) is scattered to the workers once, each chunk
  is a task. Its workers must have this package installed (the same version).

At most a few chunks per worker are in flight, and results are yielded in configuration order
as soon as they are next, so memory stays flat whatever the number of configurations.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Iterator, Sequence

import numpy as np

from ...errors import ModelError
from ..lumped import massive_dof_count
from ..model import Model
from ..paths import apply, describe, parse_paths
from .design import Design, make_design, parse_spec
from .solve import (
    METHODS, Chunk, StudyContext, StudyError, check_max_cpm, is_damped_study, solve_chunk,
)

#: the cross-check fails beyond this relative difference of a frequency (or |s|)
CROSS_CHECK_TOLERANCE = 1e-6
#: configurations per chunk: the lumped batch (a few MB of stacked matrices) / the analog
CHUNK_LUMPED = 1000
CHUNK_ANALOG = 1
#: the lumped batch stacks one dense (n × n) matrix per configuration (n the massive DOFs):
#: a chunk holds at most this many matrix entries (8 bytes each, a few copies in the solvers)
CHUNK_ENTRIES = 20_000_000
#: most massive DOFs (stations, rotations with rotary inertia, sprung masses) of a study's
#: model: each configuration is a dense eigenproblem of that size (as a damped model's modes are)
STUDY_MAX_DOF = 1000
#: chunks in flight per worker
WINDOW_PER_WORKER = 3


@dataclass
class CrossCheck:
    """The sample solved by ``method`` (the other one): ``configurations``, the worst relative
    difference of a frequency (|s| for damped modes), and what else differed (``notes``)."""

    method: str
    configurations: list[int] = field(default_factory=list)
    worst: float = 0.0
    modes: int = 0
    notes: list[str] = field(default_factory=list)


class Study:
    """A prepared study: ``chunks()`` yields :class:`Chunk` in order; after the last one
    :attr:`metadata` holds the summary (cross-check included).

    Build it with :func:`prepare`.
    """

    def __init__(self, ctx: StudyContext, design: Design, *, model_name: str, specs: Sequence[str],
                 workers: int | None = None, scheduler: str | None = None, cross_check: int = 3,
                 seed: int | None = 0, chunk_size: int | None = None):
        self.ctx = ctx
        self.design = design
        self.model_name = model_name
        self.specs = list(specs)
        self.workers = workers
        self.scheduler = scheduler
        self.cross_check_size = cross_check
        self.seed = seed
        n = massive_dof_count(ctx.model.beam, ctx.model.sprung_masses)
        self.chunk_size = chunk_size or (max(1, min(CHUNK_LUMPED, CHUNK_ENTRIES // (n * n)))
                                         if ctx.method == "lumped" else CHUNK_ANALOG)
        self.metadata: dict | None = None
        self.sample = cross_check_sample(design.size, cross_check, seed)

    @property
    def columns(self) -> list[str]:
        return self.ctx.columns

    def _tasks(self) -> Iterator[tuple[int, np.ndarray]]:
        for start in range(0, self.design.size, self.chunk_size):
            yield start, self.design.values(start, start + self.chunk_size)

    def chunks(self, progress: Callable[[int, int], None] | None = None) -> Iterator[Chunk]:
        """Solve every configuration; yield the chunks in order, then cross-check the sample.

        The sample's other method runs in a thread meanwhile (numpy's LAPACK calls release the
        interpreter, so on two cores the two overlap).
        """
        import concurrent.futures as cf

        total = self.design.size
        sampled: dict[int, list] = {int(k): [] for k in self.sample}
        rows = overdamped = empty = 0
        notes: set[str] = set()
        done = 0
        idx = np.array(sorted(sampled), dtype=np.int64)
        values = np.stack([self.design.values(int(k), int(k) + 1)[0] for k in idx]) if idx.size else None
        pool = cf.ThreadPoolExecutor(1)
        other = pool.submit(self._other_method, idx, values) if idx.size else None
        try:
            if self.scheduler:
                source = _dask(self.ctx, self._tasks(), self.scheduler)
            elif self.workers and self.workers > 1:
                source = _pool(self.ctx, self._tasks(), self.workers)
            else:
                source = _threads(self.ctx, self._tasks())
            for chunk in source:
                _keep_sample(chunk, sampled)
                rows += chunk.rows
                overdamped += chunk.overdamped
                empty += chunk.empty
                notes.update(chunk.notes)
                done += chunk.size
                yield chunk
                if progress is not None:
                    progress(done, total)
            theirs = other.result() if other is not None else {}
        finally:
            pool.shutdown(wait=False, cancel_futures=True)
        check = self._compare(sampled, theirs)
        self.metadata = self._metadata(rows, overdamped, empty, sorted(notes), check)

    @property
    def other(self) -> str:
        """The cross-check's method."""
        return "analog" if self.ctx.method == "lumped" else "lumped"

    def _other_method(self, idx: np.ndarray, values: np.ndarray) -> dict[int, list]:
        """The sample by the other method, per configuration, as (cpm, ζ, nodes, added) lists.

        Like for like when the model's α, β differ from the derived ones (the analog then
        represents another beam, docs/theory.md §7.5 item 5): a lumped study is checked by the
        analog built with the derived α, β; an analog study by the lumped model of the beam the
        analog represents.
        """
        ctx = self.ctx
        theirs: dict[int, list] = {}
        if self.other == "lumped":
            from ..lumped import lumped_modes
            from ..solve import represented_beam

            for k, row in zip(idx, values):
                cfg = apply(ctx.model, ctx.paths, row)
                with np.errstate(all="ignore"):
                    modes = lumped_modes(represented_beam(cfg), cfg.sprung_masses, ctx.max_cpm,
                                         loss_factor=cfg.loss_factor)
                theirs[int(k)] = [(m.cpm, m.damping_ratio or 0.0, -1 if m.nodes is None else m.nodes, m.added)
                                  for m in modes]
            return theirs
        from .solve import analog_rows

        for k, row in zip(idx, values):
            # no warnings.catch_warnings in a thread (it is process-wide): they show as they come
            r, _ = analog_rows(ctx, int(k), row[None, :], record=False, nominal=True)
            theirs[int(k)] = [(float(f), float(z), int(nd), bool(ad))
                              for f, z, nd, ad in zip(r.cpm, r.zeta, r.nodes, r.added)]
        return theirs

    def _compare(self, sampled: dict[int, list], theirs: dict[int, list]) -> CrossCheck:
        ctx, other = self.ctx, self.other
        check = CrossCheck(other, [int(k) for k in self.sample])
        for k in sorted(sampled):
            mine, them = sampled[k], theirs[k]
            where = f"configuration {k} ({describe(ctx.paths, self.design.values(k, k + 1)[0])})"
            if len(mine) != len(them):
                raise StudyError(f"cross-check: {where}: {ctx.method} lists {len(mine)} modes, {other} "
                                 f"{len(them)}")
            for j, (a, b) in enumerate(zip(mine, them), 1):
                wa, wb = a[0], b[0]
                diff = abs(wa - wb) / max(abs(wb), 1e-300)
                if ctx.damped:  # the eigenvalue s = -zeta|s| + j w_d, through w_d and zeta
                    sa, sb = _s(wa, a[1]), _s(wb, b[1])
                    diff = max(diff, abs(sa - sb) / max(abs(sb), 1e-300))
                check.worst = max(check.worst, diff)
                check.modes += 1
                if (a[2], a[3]) != (b[2], b[3]):
                    check.notes.append(f"{where}, mode {j}: nodes/added {a[2]}/{a[3]} by {ctx.method}, "
                                       f"{b[2]}/{b[3]} by {other}")
        if not check.worst <= CROSS_CHECK_TOLERANCE:
            raise StudyError(f"cross-check: the {other} method differs from {ctx.method} by {check.worst:.3g} "
                             f"(relative) on the sample {check.configurations}, more than "
                             f"{CROSS_CHECK_TOLERANCE:g}: the results cannot be trusted")
        return check

    def _metadata(self, rows: int, overdamped: int, empty: int, notes: list[str], check: CrossCheck) -> dict:
        from ... import __version__

        d = self.design
        return {
            "analyzer_version": __version__, "model": self.model_name, "model_title": self.ctx.model.title,
            "paths": [p.text for p in self.ctx.paths], "specs": self.specs, "design": d.kind,
            "samples": d.size if d.kind == "lhs" else None, "seed": self.seed, "method": self.ctx.method,
            "max_cpm": self.ctx.max_cpm, "damped": self.ctx.damped, "configurations": d.size, "rows": rows,
            "configurations_without_modes": empty, "overdamped_modes_left_out": overdamped,
            "certificate": "each configuration's mode count equals an inertia count of its lumped K - w^2 M "
                           "at max_cpm (undamped) or the root count of its quadratic eigenproblem (damped)",
            "cross_check": {"method": check.method, "configurations": check.configurations,
                            "modes": check.modes, "worst_relative_difference": check.worst,
                            "tolerance": CROSS_CHECK_TOLERANCE, "differences": check.notes},
            "notes": notes + ([] if self.ctx.model.scaling.is_consistent else [
                "the model's alpha/beta differ from tau^2/(lambda nu^2), 1/(lambda nu^2): the analog represents "
                "another beam (docs/theory.md 7.5 item 5); the cross-check compared like with like (the "
                "analog with the derived alpha, beta against lumped; or lumped of the represented beam)"]),
            "columns": self.columns,
        }


def cross_check_sample(size: int, k: int, seed: int | None) -> np.ndarray:
    """``min(k, size)`` distinct configurations drawn with ``seed`` (O(k), whatever ``size``)."""
    rng = np.random.default_rng(seed)
    picked: list[int] = []
    while len(picked) < min(k, size):
        v = int(rng.integers(size))
        if v not in picked:
            picked.append(v)
    return np.array(sorted(picked), dtype=np.int64)


def _s(w_d: float, zeta: float) -> complex:
    """s = −ζ|s| + jω_d from the damped frequency and ζ (any unit)."""
    mag = w_d / math.sqrt(max(1.0 - zeta * zeta, 1e-300))
    return complex(-zeta * mag, w_d)


def _keep_sample(chunk: Chunk, sampled: dict[int, list]) -> None:
    lo, hi = chunk.start, chunk.start + chunk.size
    ks = [k for k in sampled if lo <= k < hi]
    if not ks:
        return
    cols = chunk.columns
    zeta = cols.get("zeta")
    for k in ks:
        sel = np.flatnonzero(cols["config"] == k)
        sampled[k] = [(float(cols["frequency_cpm"][i]), float(zeta[i]) if zeta is not None else 0.0,
                       int(cols["nodes"][i]), bool(cols["added"][i])) for i in sel]


# ---------------------------------------------------------------------------
# executors
# ---------------------------------------------------------------------------
def _ordered(submit, wait_first, result, cancel, tasks, window: int) -> Iterator[Chunk]:
    """Submit ``tasks`` with at most ``window`` in flight or waiting; yield results in order."""
    pending: dict = {}
    ready: dict[int, Chunk] = {}
    starts: list[int] = []
    it = iter(tasks)
    exhausted = False
    try:
        while True:
            while not exhausted and len(pending) + len(ready) < window:
                try:
                    start, values = next(it)
                except StopIteration:
                    exhausted = True
                    break
                pending[submit(start, values)] = start
                starts.append(start)
            if not starts:
                return
            while starts and starts[0] in ready:
                yield ready.pop(starts.pop(0))
            if not starts:
                continue
            if starts[0] not in ready and pending:
                for f in wait_first(list(pending)):
                    ready[pending.pop(f)] = result(f)
    finally:
        cancel(list(pending))


#: in-process threads: numpy's LAPACK calls (the batched eigh) release the interpreter, so two
#: chunks are solved at once on two cores while the caller writes the previous one
LOCAL_THREADS = 2


def _threads(ctx: StudyContext, tasks) -> Iterator[Chunk]:
    import concurrent.futures as cf
    import os

    n = max(1, min(LOCAL_THREADS, os.cpu_count() or 1))
    if n == 1 or ctx.method != "lumped":
        yield from (solve_chunk(ctx, s, v) for s, v in tasks)
        return
    with cf.ThreadPoolExecutor(n) as ex:
        yield from _ordered(lambda s, v: ex.submit(solve_chunk, ctx, s, v),
                            lambda fs: cf.wait(fs, return_when=cf.FIRST_COMPLETED).done,
                            lambda f: f.result(), lambda fs: [f.cancel() for f in fs], tasks, 2 * n)


_POOL_CTX: StudyContext | None = None


def _init_worker(ctx: StudyContext) -> None:
    global _POOL_CTX
    _POOL_CTX = ctx


def _pool_task(start: int, values: np.ndarray) -> Chunk:
    return solve_chunk(_POOL_CTX, start, values)


def _pool(ctx: StudyContext, tasks, workers: int) -> Iterator[Chunk]:
    import concurrent.futures as cf
    import multiprocessing

    # not fork: this process has threads (the cross-check), and a forked child inherits their locks
    mp = multiprocessing.get_context("forkserver")
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp, initializer=_init_worker,
                                initargs=(ctx,)) as ex:
        def wait_first(fs):
            return cf.wait(fs, return_when=cf.FIRST_COMPLETED).done

        def cancel(fs):
            for f in fs:
                f.cancel()

        try:
            yield from _ordered(lambda s, v: ex.submit(_pool_task, s, v), wait_first, lambda f: f.result(),
                                cancel, tasks, WINDOW_PER_WORKER * workers)
        except cf.process.BrokenProcessPool:
            raise StudyError("workers: a worker process of the pool died. In a script, call "
                             "analyzer.study(..., workers=N) under `if __name__ == \"__main__\":` (the workers "
                             "start by importing the main module), or run without workers") from None


def dask_client(address: str):
    """A :class:`distributed.Client` connected to ``address`` (a clear error when dask is
    missing or the scheduler does not answer)."""
    try:
        import distributed
    except ImportError:
        raise StudyError("scheduler: the Dask executor needs dask[distributed] "
                         "(pip install 'analyzer[study]')") from None
    try:
        return distributed.Client(address, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise StudyError(f"scheduler: cannot connect to {address}: {exc}") from None


def _dask(ctx: StudyContext, tasks, address: str) -> Iterator[Chunk]:
    import distributed

    client = dask_client(address)
    try:
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        ctx_future = client.scatter(ctx, broadcast=True, hash=False)

        done = distributed.as_completed(loop=client.loop)  # this client's futures, not a default one

        def submit(start, values):
            f = client.submit(solve_chunk, ctx_future, start, values, pure=False)
            done.add(f)
            return f

        def wait_first(fs):
            return [next(done)]

        def result(f):
            out = f.result()
            f.release()
            return out

        yield from _ordered(submit, wait_first, result, lambda fs: client.cancel(fs) if fs else None,
                            tasks, WINDOW_PER_WORKER * workers)
    finally:
        client.close()


# ---------------------------------------------------------------------------
# entry points
# ---------------------------------------------------------------------------
def prepare(model: Model, vary: Sequence[tuple[str, str | Sequence[float]]], *, design: str = "grid",
            samples: int | None = None, seed: int | None = 0, max_cpm: float | None = None,
            method: str = "lumped", workers: int | None = None, scheduler: str | None = None,
            cross_check: int = 3, model_name: str | None = None, chunk_size: int | None = None) -> Study:
    """A :class:`Study` of ``model`` over ``vary`` (``(path, spec)`` pairs; a spec is the text
    ``start:stop:count``, ``log:start:stop:count``, ``a,b,c`` or a sequence of numbers).

    Every input is checked here, before anything is solved: unknown paths (with the closest
    valid one), bad specs, and each path's values against the model (a value the model would
    reject raises :class:`StudyError` naming the configuration).
    """
    if method not in METHODS:
        raise StudyError(f"method: must be one of {', '.join(METHODS)}, got {method!r}")
    max_cpm = check_max_cpm(max_cpm)
    if workers is not None and scheduler is not None:
        raise StudyError("workers: give workers (a local process pool) or scheduler (a Dask cluster), not both")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise StudyError(f"workers: must be a positive integer, got {workers!r}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
        raise StudyError(f"seed: must be a non-negative integer, got {seed!r}")
    if isinstance(cross_check, bool) or not isinstance(cross_check, int) or cross_check < 3:
        raise StudyError(f"cross_check: every study cross-checks at least 3 configurations, got {cross_check!r}")
    n = massive_dof_count(model.beam, model.sprung_masses)
    if n > STUDY_MAX_DOF:
        raise StudyError(f"beam: a study solves each configuration as a dense eigenproblem of its degrees of "
                         f"freedom with mass, at most {STUDY_MAX_DOF}; this model has {n} ({model.beam.sections} "
                         f"sections, {len(model.sprung_masses)} sprung mass(es)): use fewer sections (or "
                         "`analyzer modes` for single models of any size)")
    texts = [str(p) for p, _ in vary]
    paths = parse_paths(texts, model)
    specs, spec_texts = [], []
    for (path, spec), p in zip(vary, paths):
        try:
            if isinstance(spec, str):
                s = parse_spec(spec, p.text)
            else:
                items = [float(x) for x in spec]
                if not items:
                    raise StudyError(f"{p.text}: no values", p.text)
                s = parse_spec(",".join(repr(x) for x in items), p.text)
        except (ModelError, TypeError, ValueError) as exc:
            raise StudyError(getattr(exc, "message", str(exc)), p.text) from None
        specs.append(s)
        spec_texts.append(s.text)
    try:
        d = make_design(paths, specs, design, samples, seed)
    except StudyError:
        raise
    except ModelError as exc:
        head = exc.message.split("=", 1)[0].split(":", 1)[0]
        raise StudyError(exc.message, head if head in texts else None) from None
    ctx = StudyContext(model, tuple(paths), method, max_cpm, is_damped_study(model, paths, d))
    _check_values(ctx, d)
    return Study(ctx, d, model_name=model_name or model.title, specs=spec_texts, workers=workers,
                 scheduler=scheduler, cross_check=cross_check, seed=seed, chunk_size=chunk_size)


def _check_values(ctx: StudyContext, d: Design) -> None:
    """Each path's values, one at a time on the base model, through the model's own checks
    (combinations are checked again, vectorised, as they are solved)."""
    for j, p in enumerate(ctx.paths):
        col = d.column(j)
        spec = d.specs[j]
        if d.kind == "grid" or spec.kind == "list":
            candidates = np.unique(col)
        else:  # each path's checks are intervals: the range's two ends decide
            candidates = np.unique([col.min(), col.max()])
        for v in candidates:
            try:
                apply(ctx.model, [p], [float(v)])
            except Exception as exc:
                message = getattr(exc, "message", str(exc))
                k = int(np.flatnonzero(col == v)[0]) if d.kind == "lhs" else _first_config(d, j, v)
                values = d.values(k, k + 1)[0]
                raise StudyError(f"configuration {k} ({describe(ctx.paths, values)}): {message}", p.text) from None


def _first_config(d: Design, j: int, v: float) -> int:
    pos = [0] * len(d.axes)
    pos[j] = int(np.flatnonzero(d.axes[j] == v)[0])
    return int(np.ravel_multi_index(pos, [a.size for a in d.axes]))


def to_dataframe(columns: list[str], chunks: Sequence[Chunk], metadata: dict | None):
    """A :class:`pandas.DataFrame` of the chunks (``nodes`` nullable: ``<NA>`` when the hull is
    at rest); ``df.attrs["study"]`` holds the metadata."""
    pd = import_pandas()
    data = {}
    for name in columns:
        parts = [c.columns[name] for c in chunks]
        data[name] = np.concatenate(parts) if parts else np.zeros(0)
    nodes = data["nodes"]
    df = pd.DataFrame(data)
    df["nodes"] = pd.Series(nodes, dtype="Int64").mask(nodes < 0)
    df.attrs["study"] = metadata
    return df


def import_pandas():
    try:
        import pandas
    except ImportError:
        raise StudyError("the study table as a DataFrame needs pandas (pip install 'analyzer[study]')") from None
    return pandas


def study(model, vary, *, design: str = "grid", samples: int | None = None, seed: int | None = 0,
          max_cpm: float | None = None, method: str = "lumped", workers: int | None = None,
          scheduler: str | None = None, cross_check: int = 3, progress=None):
    """A parameter study of ``model`` (a :class:`~analyzer.mechanics.model.Model` or a model
    file's path) as a long-form :class:`pandas.DataFrame`, one row per (configuration, mode).

    ``vary``: a mapping ``{path: spec}`` (or ``(path, spec)`` pairs), e.g.
    ``{"sprung_mass[0].f0_cpm": "100:400:31", "sprung_mass[0].fraction": [0.05, 0.1, 0.5]}``
    (paths in :mod:`analyzer.mechanics.paths`, specs in :mod:`analyzer.mechanics.study.design`).
    Columns: ``config``, one per path (named as given), ``mode`` (1-based, ascending),
    ``frequency_cpm``, ``nodes`` (``<NA>``: the hull at rest), ``added``,
    ``sprung_energy_fraction``, ``zeta`` (damped studies) and ``certified_modes`` (the
    configuration's mode count, certified by an inertia count at ``max_cpm``).
    ``df.attrs["study"]``: the metadata (model, paths, design, method, version, the
    cross-check's worst difference). ``workers`` (a local process pool) or ``scheduler``
    (``"tcp://host:port"`` of a Dask scheduler) run the chunks elsewhere; the table is the same.
    As with any multiprocessing, a script that passes ``workers`` must call this under
    ``if __name__ == "__main__":`` (the workers start by importing the main module).

    Example
    -------
    >>> import analyzer
    >>> df = analyzer.study("models/gopher_nonuniform_sprung10.toml",
    ...                     {"sprung_mass[0].f0_cpm": "200:260:4"}, max_cpm=300)
    >>> df.groupby("config").size().tolist()
    [4, 4, 4, 4]
    """
    from pathlib import Path as _P

    name = None
    if not isinstance(model, Model):
        from ..modelfile import load_model

        name = str(model)
        model = load_model(_P(model))
    pairs = list(vary.items()) if hasattr(vary, "items") else list(vary)
    s = prepare(model, pairs, design=design, samples=samples, seed=seed, max_cpm=max_cpm, method=method,
                workers=workers, scheduler=scheduler, cross_check=cross_check, model_name=name)
    chunks = list(s.chunks(progress))
    return to_dataframe(s.columns, chunks, s.metadata)
