"""Beam and sprung-mass models: lumped K−M, exact theory, and the electrical analog.

Typical use::

    from analyzer.mechanics import load_model, solve_modes
    modes = solve_modes(load_model("models/gopher_uniform_sprung.toml"), method="lumped")
    for m in modes:
        print(f"{m.cpm:8.1f} cpm  {m.nodes} nodes")

Submodules: :mod:`.model` (dataclasses), :mod:`.modes` (the Mode result and its
normalisation), :mod:`.lumped` (K − ω²M), :mod:`.exact` (continuous theory,
Equation 3, Wittrick–Williams), :mod:`.compile` (the analog circuit),
:mod:`.solve` (the three methods), :mod:`.modelfile` (TOML).
"""
from .compile import CompiledCircuit, NodeMeaning, compile_model, modes_from_resonances
from .exact import Attachment, equation3_frequencies, exact_modes, free_free_omegas, free_free_roots
from .lumped import assemble, lumped_modes
from .model import (
    Beam, Model, Scaling, SprungMass, StationTable, gopher_mariner_nonuniform,
    gopher_mariner_uniform, read_station_table,
)
from .modelfile import load_model, loads_model
from .modes import Mode
from .solve import METHODS, solve_modes

__all__ = [
    "METHODS", "Attachment", "Beam", "CompiledCircuit", "Mode", "Model", "NodeMeaning", "Scaling",
    "SprungMass", "StationTable", "assemble", "compile_model", "equation3_frequencies", "exact_modes",
    "free_free_omegas", "free_free_roots", "gopher_mariner_nonuniform", "gopher_mariner_uniform",
    "load_model", "loads_model", "lumped_modes", "modes_from_resonances", "read_station_table",
    "solve_modes",
]
