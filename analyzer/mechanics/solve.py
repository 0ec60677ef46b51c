"""One entry point for the methods.

- ``analog`` (default): compile the model to its circuit, find the circuit's
  resonances with :func:`analyzer.analysis.resonance.find_resonances`, convert back;
- ``lumped``: the same lumped model solved directly as K − ω²M, in band form
  (:mod:`.banded`: O(N), only the modes below ``max_cpm``, complete by count);
- ``exact``: continuous theory of the uniform beam — bending, optionally shear and
  rotary inertia, any undamped sprung masses (:mod:`.timoshenko`, Wittrick–Williams);
- ``converged``: the lumped model refined to N·2^k sections and Richardson-extrapolated
  to its continuum limit, with an error estimate per mode (:mod:`.converged`).

With dampers or a hull loss factor ``analog`` and ``lumped`` give complex modes (damped
natural frequency, ζ, Q; docs/theory.md §7.4), computed densely
(:data:`~.lumped.DAMPED_MAX_DOF`); ``exact`` and ``converged`` refuse them.
"""
from __future__ import annotations

import math
import warnings

from ..errors import AnalyzerWarning, ModelError
from .compile import compile_model, modes_from_resonances
from .model import DampingWarning, Model
from .modes import Mode

METHODS = ("analog", "lumped", "exact", "converged")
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


def analog_band_hz(model: Model, max_cpm: float | None = None,
                   reference: list[Mode] | None = None) -> tuple[float, float]:
    """The electrical band (Hz) searched by the ``analog`` method.

    From 0.5 × the lowest elastic frequency to 1.05 × the highest one of interest
    (``max_cpm``, or the highest natural frequency), both times ν, the frequencies
    taken from the lumped model of :func:`represented_beam`: its band edges only
    (:func:`~analyzer.mechanics.banded.band_edges`, O(N)), or for a damped model (dampers,
    loss factor) its damped natural frequencies (dense). The rigid-body modes sit at 0 Hz, far
    below the band. ``reference``: those lumped modes, if already solved.
    """
    nu = model.scaling.nu
    if reference is None and not model.damped:
        from .banded import band_edges

        omega_max = None if max_cpm is None else max_cpm * TWO_PI / 60.0
        low, top = band_edges(represented_beam(model), model.sprung_masses, omega_max)
        return 0.5 * low / TWO_PI * nu, 1.05 * top / TWO_PI * nu
    from .lumped import lumped_modes

    lm = reference if reference is not None else lumped_modes(represented_beam(model), model.sprung_masses,
                                                              loss_factor=model.loss_factor)
    if not lm:  # pragma: no cover - a beam has at least one elastic mode
        raise ModelError("beam: the model has no elastic modes")
    top = lm[-1].hz if max_cpm is None else min(lm[-1].hz, max_cpm / 60.0)
    return 0.5 * lm[0].hz * nu, 1.05 * top * nu


def _expected_count(model: Model, max_cpm: float | None) -> tuple[int, list[Mode] | None]:
    """Elastic modes of the represented beam's lumped model below ``max_cpm`` (all without),
    by an inertia count (undamped), or by the dense damped modes (returned too)."""
    if model.damped:
        from .lumped import lumped_modes

        every = lumped_modes(represented_beam(model), model.sprung_masses, loss_factor=model.loss_factor)
        edge = (max_cpm if max_cpm is not None else math.inf) * (1 - 1e-9)
        return sum(1 for m in every if m.cpm < edge), every
    from .bandform import assemble_banded, count_below

    system = assemble_banded(represented_beam(model), model.sprung_masses)
    if max_cpm is None:
        return system.n_massive - 2, None
    return count_below(system, max_cpm * (1 - 1e-9) * TWO_PI / 60.0) - 2, None


def analog_modes(model: Model, max_cpm: float | None = None, drive_station: int = 0) -> list[Mode]:
    """The ``analog`` method: circuit emulation through the circuit core.

    The number of modes found is checked against the lumped model of the beam the
    circuit represents, in the same band (an inertia count): a difference is reported
    as an :class:`~analyzer.errors.AnalyzerWarning` (the circuit's solution is incomplete).
    """
    from ..analysis.resonance import find_resonances

    compiled = compile_model(model, drive_station=drive_station)
    expected, every = _expected_count(model, max_cpm)
    fmin, fmax = analog_band_hz(model, max_cpm, reference=every)
    if fmax <= fmin:  # max_cpm far below the first elastic mode: nothing to list (as lumped)
        return []
    # the bench sweep only flags excitation; keep it short. A lossless compiled circuit
    # takes the circuit core's reciprocal path, whose list is certified by its own
    # inertia counts (and checked against the count above): the topology checks, which
    # only explain a circuit that cannot be solved, are skipped for it
    result = find_resonances(compiled.circuit, fmin, fmax, points=BENCH_POINTS,
                             check_topology=model.damped)
    modes = modes_from_resonances(compiled, result.resonances, max_cpm=max_cpm)
    edge = (max_cpm if max_cpm is not None else math.inf) * (1 - 1e-9)
    found = sum(1 for m in modes if m.cpm < edge)
    if found != expected:
        warnings.warn(AnalyzerWarning(
            f"method analog: the circuit's resonance finder found {found} mode(s) where the lumped "
            f"model of the same beam has {expected}; the analog's list is incomplete (a very badly "
            "conditioned model?) - compare with method lumped"), stacklevel=3)
    return modes


def warn_overdamped(model: Model) -> None:
    """Say (a :class:`DampingWarning`) how many modes of a damped model do not oscillate.

    An over-damped mode (real eigenvalues, ζ ≥ 1) has no natural frequency to list;
    every oscillating one is listed with its ζ and Q by ``lumped`` and ``analog``.
    """
    from .lumped import overdamped_count

    over = overdamped_count(represented_beam(model), model.sprung_masses, model.loss_factor)
    if over:
        warnings.warn(DampingWarning(
            f"damping: {over} over-damped mode(s) (zeta >= 1: they do not oscillate) have no natural "
            "frequency and are not listed"), stacklevel=3)


def solve_modes(model: Model, method: str = "analog", max_cpm: float | None = None) -> list[Mode]:
    """Elastic natural modes of ``model`` by ``method``, ascending in frequency.

    ``method``: ``"analog"`` (the model compiled to its circuit and solved by the circuit
    core, frequencies converted back with ν), ``"lumped"`` (the same lumped beam as
    K − ω²M, no circuit), ``"exact"`` (continuous theory; uniform beams without
    dampers or loss factor) or ``"converged"`` (the lumped model's continuum limit by refinement and
    Richardson extrapolation, each mode with ``error_estimate_cpm``; no dampers).
    ``max_cpm`` (cycles per minute) drops the modes above it.
    Rigid-body modes are never returned. Each :class:`~analyzer.mechanics.modes.Mode`
    has ``cpm``, ``hz``, ``omega`` (rad/s), ``shape`` (station displacements, largest
    |y| = 1), ``sprung`` (sprung-mass displacements on the same scale), ``nodes``
    (``None`` when the hull is at rest), ``sprung_energy_fraction`` and ``added``.

    Which frequency: an undamped model's modes carry their undamped natural frequency;
    a model with dampers or a loss factor (``analog`` and ``lumped``) its damped natural frequency
    ω_d = Im s, with ``damping_ratio`` ζ and ``q`` (over-damped modes, which do not
    oscillate, are left out, with a :class:`DampingWarning`).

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
    if method not in METHODS:
        raise ModelError(f"method: must be one of {', '.join(METHODS)}, got {method!r}")
    if method == "exact":
        from .continuous import timoshenko_model_modes  # scipy.optimize: imported only here

        return timoshenko_model_modes(model, max_cpm=max_cpm)
    if method == "converged":
        from .converged import converged_model_modes

        return converged_model_modes(model, max_cpm=max_cpm)
    if model.damped:
        from .lumped import check_damped_size

        check_damped_size(model.beam, model.sprung_masses, model.loss_factor)
        if model.has_dampers:
            warn_overdamped(model)
        if method == "lumped":
            from .lumped import lumped_modes

            return lumped_modes(model.beam, model.sprung_masses, max_cpm=max_cpm, loss_factor=model.loss_factor)
        return analog_modes(model, max_cpm=max_cpm)
    if method == "lumped":
        from .banded import banded_modes

        return banded_modes(model.beam, model.sprung_masses, max_cpm=max_cpm)
    return analog_modes(model, max_cpm=max_cpm)
