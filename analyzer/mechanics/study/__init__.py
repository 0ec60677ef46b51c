"""Parameter studies: thousands of configurations of a model's sprung masses, tuning, stations,
damping and beam, each mode list certified, a sample cross-checked by the other method.

Modules: :mod:`.design` (specs, grid and Latin-hypercube designs), :mod:`.batch` (the lumped
method batched over configurations of one beam, with its inertia certificate), :mod:`.solve`
(one chunk of configurations, by ``lumped`` or ``analog``), :mod:`.engine` (chunks in order on
one machine, a process pool or a Dask cluster; the cross-check; the DataFrame). The paths that
name model values are in :mod:`analyzer.mechanics.paths`.
"""
from ..._lazy import lazy_names

_SOURCES = {
    "study": "engine", "prepare": "engine", "Study": "engine", "to_dataframe": "engine",
    "StudyError": "solve", "StudyContext": "solve", "Chunk": "solve",
    "parse_spec": "design", "make_design": "design", "Design": "design", "Spec": "design",
}

__getattr__, __dir__ = lazy_names(__name__, _SOURCES, globals())

__all__ = sorted(_SOURCES)
