"""Beam and sprung-mass models: lumped K−M, exact theory, and the electrical analog.

Typical use::

    from analyzer.mechanics import load_model, solve_modes
    modes = solve_modes(load_model("models/gopher_uniform_sprung.toml"), method="lumped")
    for m in modes:
        print(f"{m.cpm:8.1f} cpm  {m.nodes} nodes")

Submodules: :mod:`.model` (dataclasses), :mod:`.modes` (the Mode result and its
normalisation), :mod:`.lumped` (K − ω²M, dense: the test oracle and damped models),
:mod:`.bandform` and :mod:`.banded` (the same in band form, O(N): the lumped method),
:mod:`.exact` (Euler–Bernoulli closed forms, Equation 3), :mod:`.timoshenko` and
:mod:`.continuous` (exact Timoshenko theory, Wittrick–Williams: the exact method),
:mod:`.refine` and :mod:`.converged` (the converged method), :mod:`.appendix_f` (the
report's correction), :mod:`.compile` (the analog circuit), :mod:`.solve` (the
methods), :mod:`.modelfile` (TOML), :mod:`.damped` (complex modes of K, C, M),
:mod:`.intersections` (Equation 3 with an inertia-count certificate), :mod:`.stations`
(station-table CSVs), :mod:`.forced` (the forced response to harmonic forces),
:mod:`.paths` (model values by path) and :mod:`.study` (parameter studies).
"""
from .._lazy import lazy_names

# The public names are imported on first use (PEP 562): ``exact`` pulls in
# scipy.optimize (~0.1 s), which ``analyzer modes --method analog`` never needs.
_SOURCES = {
    "CompiledCircuit": "compile", "NodeMeaning": "compile", "compile_model": "compile",
    "modes_from_resonances": "compile",
    "Attachment": "exact", "equation3_frequencies": "exact", "exact_modes": "exact",
    "free_free_omegas": "exact", "free_free_roots": "exact",
    "assemble": "lumped", "lumped_modes": "lumped", "complex_modes": "damped",
    "Beam": "model", "Force": "model", "Model": "model", "Scaling": "model", "SprungMass": "model",
    "ForcedResponse": "forced", "forced_response": "forced",
    "StationTable": "model", "gopher_mariner_nonuniform": "model",
    "gopher_mariner_uniform": "model", "read_station_table": "model",
    "load_model": "modelfile", "loads_model": "modelfile",
    "Mode": "modes",
    "METHODS": "solve", "solve_modes": "solve",
    "banded_modes": "banded", "converged_modes": "converged", "appendix_f": "appendix_f",
    "TimoshenkoBeam": "timoshenko", "timoshenko_modes": "continuous",
}


__getattr__, __dir__ = lazy_names(__name__, _SOURCES, globals())


__all__ = [
    "METHODS", "Attachment", "Beam", "CompiledCircuit", "Force", "ForcedResponse", "Mode", "Model",
    "NodeMeaning", "Scaling", "SprungMass", "StationTable", "TimoshenkoBeam", "appendix_f", "assemble",
    "banded_modes", "compile_model", "complex_modes", "converged_modes", "equation3_frequencies",
    "exact_modes", "forced_response",
    "free_free_omegas", "free_free_roots", "gopher_mariner_nonuniform", "gopher_mariner_uniform",
    "load_model", "loads_model", "lumped_modes", "modes_from_resonances", "read_station_table",
    "solve_modes", "timoshenko_modes",
]
