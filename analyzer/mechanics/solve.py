"""One entry point for the three methods the report compared.

- ``analog`` (default): compile the model to its circuit, find the circuit's
  resonances with :func:`analyzer.analysis.resonance.find_resonances`, convert back;
- ``lumped``: the same lumped model solved directly as K − ω²M;
- ``exact``: continuous Euler–Bernoulli theory (uniform bending-only beams).
"""
from __future__ import annotations

import math

from ..errors import ModelError
from .compile import compile_model, modes_from_resonances
from .lumped import lumped_modes
from .model import Model
from .modes import Mode

METHODS = ("analog", "lumped", "exact")
TWO_PI = 2.0 * math.pi
#: log-spaced points of the circuit core's bench sweep (it only flags which modes the
#: drive excites; the frequencies come from its eigen-analysis)
BENCH_POINTS = 1000


def represented_beam(model: Model):
    """The beam the compiled circuit actually represents.

    Equal to ``model.beam`` when α and β are the derived τ²/(λν²) and 1/(λν²);
    given (rounded) α, β scale the bending and shear flexibilities by α/α_derived
    and β/β_derived, as they did on the analyzer.
    """
    from dataclasses import replace

    sc, beam = model.scaling, model.beam
    if sc.is_consistent:
        return beam
    shear = None if beam.shear_flexibility is None else beam.shear_flexibility * (sc.beta / sc.beta_derived)
    return replace(beam, bending_flexibility=beam.bending_flexibility * (sc.alpha / sc.alpha_derived),
                   shear_flexibility=shear)


def analog_band_hz(model: Model, max_cpm: float | None = None) -> tuple[float, float]:
    """The electrical band (Hz) searched by the ``analog`` method.

    From 0.5 × the lowest elastic frequency to 1.05 × the highest one of interest
    (``max_cpm``, or the highest natural frequency), both times ν, the frequencies
    taken from the lumped model of :func:`represented_beam`. The rigid-body modes
    sit at 0 Hz, far below the band.
    """
    lm = lumped_modes(represented_beam(model), model.sprung_masses)
    if not lm:  # pragma: no cover - a beam has at least one elastic mode
        raise ModelError("beam: the model has no elastic modes")
    nu = model.scaling.nu
    top = lm[-1].hz if max_cpm is None else min(lm[-1].hz, max_cpm / 60.0)
    return 0.5 * lm[0].hz * nu, 1.05 * top * nu


def analog_modes(model: Model, max_cpm: float | None = None, drive_station: int = 0) -> list[Mode]:
    """The ``analog`` method: circuit emulation through the circuit core."""
    from ..analysis.resonance import find_resonances

    compiled = compile_model(model, drive_station=drive_station)
    fmin, fmax = analog_band_hz(model, max_cpm)
    if fmax <= fmin:  # max_cpm far below the first elastic mode: nothing to list (as lumped)
        return []
    # the bench sweep only flags excitation; keep it short
    result = find_resonances(compiled.circuit, fmin, fmax, points=BENCH_POINTS)
    return modes_from_resonances(compiled, result.resonances, max_cpm=max_cpm)


def solve_modes(model: Model, method: str = "analog", max_cpm: float | None = None) -> list[Mode]:
    """Elastic natural modes of ``model`` by ``method``, ascending in frequency.

    ``method``: ``"analog"`` (the model compiled to its circuit and solved by the circuit
    core, frequencies converted back with ν), ``"lumped"`` (the same lumped beam as
    K − ω²M, no circuit) or ``"exact"`` (continuous theory; uniform bending-only beams).
    ``max_cpm`` (cycles per minute) drops the modes above it. Rigid-body modes are never
    returned. Each :class:`~analyzer.mechanics.modes.Mode` has ``cpm``, ``hz``, ``omega``
    (rad/s), ``shape`` (station displacements, largest |y| = 1), ``sprung`` (sprung-mass
    displacements on the same scale) and ``nodes``.

    Example
    -------
    >>> from analyzer import load_model, solve_modes
    >>> modes = solve_modes(load_model("models/gopher_uniform.toml"), "lumped", max_cpm=100)
    >>> [round(m.cpm, 2) for m in modes]
    [50.3]
    """
    if max_cpm is not None and not (isinstance(max_cpm, (int, float)) and math.isfinite(max_cpm)
                                    and max_cpm > 0):
        raise ModelError(f"max_cpm: must be a positive finite number, got {max_cpm!r}")
    if method == "lumped":
        return lumped_modes(model.beam, model.sprung_masses, max_cpm=max_cpm)
    if method == "exact":
        from .exact import exact_model_modes  # scipy.optimize: imported only here

        return exact_model_modes(model, max_cpm=max_cpm)
    if method == "analog":
        return analog_modes(model, max_cpm=max_cpm)
    raise ModelError(f"method: must be one of {', '.join(METHODS)}, got {method!r}")
