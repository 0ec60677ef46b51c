"""One entry point for the three methods the report compared.

- ``analog`` (default): compile the model to its circuit, find the circuit's
  resonances with :func:`analyzer.resonance.find_resonances`, convert back;
- ``lumped``: the same lumped model solved directly as K − ω²M;
- ``exact``: continuous Euler–Bernoulli theory (uniform bending-only beams).
"""
from __future__ import annotations

import math

from ..errors import ModelError
from .compile import compile_model, modes_from_resonances
from .exact import exact_model_modes
from .lumped import lumped_modes
from .model import Model
from .modes import Mode

METHODS = ("analog", "lumped", "exact")
TWO_PI = 2.0 * math.pi


def analog_band_hz(model: Model, max_cpm: float | None = None) -> tuple[float, float]:
    """The electrical band (Hz) searched by the ``analog`` method.

    From 1e-3 × the lowest elastic frequency to 1.05 × the highest one of interest
    (``max_cpm``, or the lumped model's highest frequency), both times ν. The
    rigid-body modes sit at 0 Hz, below the band.
    """
    lm = lumped_modes(model.beam, model.sprung_masses)
    if not lm:  # pragma: no cover - a beam has at least one elastic mode
        raise ModelError("beam: the model has no elastic modes")
    nu = model.scaling.nu
    top = lm[-1].hz if max_cpm is None else min(lm[-1].hz, max_cpm / 60.0)
    return 1e-3 * lm[0].hz * nu, 1.05 * top * nu


def analog_modes(model: Model, max_cpm: float | None = None, drive_station: int = 0) -> list[Mode]:
    """The ``analog`` method: circuit emulation through the circuit core."""
    try:
        from ..resonance import find_resonances
    except ImportError as exc:  # pragma: no cover - depends on the circuit core
        raise ModelError(f"method analog: the circuit core's resonance finder is unavailable ({exc})") from None
    compiled = compile_model(model, drive_station=drive_station)
    fmin, fmax = analog_band_hz(model, max_cpm)
    result = find_resonances(compiled.circuit, fmin, fmax)
    return modes_from_resonances(compiled, result.resonances, max_cpm=max_cpm)


def solve_modes(model: Model, method: str = "analog", max_cpm: float | None = None) -> list[Mode]:
    """Elastic natural modes of ``model`` by ``method``, ascending in frequency.

    ``max_cpm`` (cycles per minute) drops the modes above it. Rigid-body modes are
    never returned.
    """
    if max_cpm is not None and not (isinstance(max_cpm, (int, float)) and max_cpm > 0):
        raise ModelError(f"max_cpm: must be a positive number, got {max_cpm!r}")
    if method == "lumped":
        return lumped_modes(model.beam, model.sprung_masses, max_cpm=max_cpm)
    if method == "exact":
        return exact_model_modes(model, max_cpm=max_cpm)
    if method == "analog":
        return analog_modes(model, max_cpm=max_cpm)
    raise ModelError(f"method: must be one of {', '.join(METHODS)}, got {method!r}")
