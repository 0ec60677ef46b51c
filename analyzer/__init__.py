"""Emulator of the electrical network analyzer used for ship-hull vibration.

Beam / sprung-mass models compile into circuits of capacitors, inductors and
ideal transformers; an MNA AC solver sweeps them and finds their resonances.

The most used names are importable from here; see the submodules for the rest.
"""
from .circuit import AcSpec, Circuit
from .errors import AnalyzerError, ModelError, NetlistError, TopologyError

__version__ = "0.1.0"

__all__ = ["AcSpec", "AnalyzerError", "Circuit", "ModelError", "NetlistError", "TopologyError"]
