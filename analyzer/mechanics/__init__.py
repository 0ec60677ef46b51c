"""Beam and sprung-mass models: lumped K−M, exact theory, and the electrical analog.

Typical use::

    from analyzer.mechanics import load_model, solve_modes
    modes = solve_modes(load_model("models/gopher_uniform_sprung.toml"), method="lumped")
    for m in modes:
        print(f"{m.cpm:8.1f} cpm  {m.nodes} nodes")
"""
from .model import (
    Beam, Model, Scaling, SprungMass, StationTable, gopher_mariner_nonuniform,
    gopher_mariner_uniform, read_station_table,
)
from .modes import Mode

__all__ = [
    "Beam", "Mode", "Model", "Scaling", "SprungMass", "StationTable",
    "gopher_mariner_nonuniform", "gopher_mariner_uniform", "read_station_table",
]
