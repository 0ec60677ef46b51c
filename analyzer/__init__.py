"""Emulator of the electrical network analyzer used for ship-hull vibration.

Beam / sprung-mass models compile into circuits of capacitors, inductors and ideal
transformers; an MNA AC solver sweeps them and finds their resonances; the results
convert back to cycles per minute and mode shapes, checked against independent
mechanics. The physics is in ``docs/theory.md``, the module map in
``docs/ARCHITECTURE.md``.

The layers, each depending only on those before it::

    circuit  ->  analysis  ->  mechanics  ->  output  ->  cli
    (data)       (solving)     (beams)        (figures,    (commands)
                                               report)

The names most used are importable from here::

    from analyzer import Circuit, sweep, find_resonances, load_model, solve_modes

- :class:`Circuit` (:mod:`analyzer.circuit`): build a circuit element by element;
- :func:`sweep` (:mod:`analyzer.analysis.sweep`): complex node voltages at many frequencies;
- :func:`find_resonances` (:mod:`analyzer.analysis.resonance`): every natural frequency in a band;
- :func:`load_model` (:mod:`analyzer.mechanics.modelfile`): a beam / sprung-mass model (TOML);
- :func:`solve_modes` (:mod:`analyzer.mechanics.solve`): its modes by the analog, the lumped
  model or exact theory;
- :func:`study` (:mod:`analyzer.mechanics.study`): a parameter study, a pandas DataFrame of
  the modes of many configurations;
- the errors: :class:`AnalyzerError` and its subclasses.
"""
from .errors import (
    AnalyzerError, Location, ModelError, NetlistError, SingularCircuitError, TopologyError,
)

from ._lazy import lazy_names

__version__ = "0.1.0"

# The rest is imported on first use (PEP 562), so that ``import analyzer`` stays cheap
# and each command imports only what it needs.
_SOURCES = {
    "Circuit": "analyzer.circuit.builder",
    "AcSpec": "analyzer.circuit.frequencies",
    "sweep": "analyzer.analysis.sweep",
    "find_resonances": "analyzer.analysis.resonance",
    "load_model": "analyzer.mechanics.modelfile",
    "solve_modes": "analyzer.mechanics.solve",
    "study": "analyzer.mechanics.study.engine",
}


__getattr__, __dir__ = lazy_names(__name__, _SOURCES, globals())


__all__ = [
    "AcSpec", "AnalyzerError", "Circuit", "Location", "ModelError", "NetlistError",
    "SingularCircuitError", "TopologyError", "find_resonances", "load_model", "solve_modes", "study", "sweep",
]
