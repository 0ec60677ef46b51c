"""The ``converged`` method: the lumped model's continuum limit, with an error estimate per mode.

A lumped model of N sections has a discretisation error in every frequency that
grows with the mode number (−0.9 % to −5.9 % for modes 1–6 of a 20-section Timoshenko
beam, docs/theory.md §5.7). This method removes it and says how well:

1. **Levels.** The model's beam is refined to N_k = N·2^k sections, k = 0, 1, 2, …
   (level 0 is the model itself). A uniform beam is re-lumped
   (:meth:`~analyzer.mechanics.model.Beam.uniform`); a station table is resampled by
   :func:`~analyzer.mechanics.refine.refine_beam` (piecewise-linear interpolation of
   its mass, bending-, shear-flexibility and rotary-inertia distributions,
   docs/theory.md §5.7), so every level lumps one and the same continuous beam. A
   sprung mass at station s moves to station s·2^k, the same point. Each level is
   solved by the band solver (:mod:`analyzer.mechanics.banded`), the first c modes,
   c the modes of level 0 below 1.25 × ``max_cpm`` (or ``n_modes``); mode r of every
   level converges to mode r of the continuous beam.
2. **Richardson.** The lumped frequencies converge as ω_r(N) = ω_r + a/N² + b/N⁴ + …
   (measured: N²·error settles to a constant, e(N)/e(2N) → 4). With Δ_k = ω(N_k) −
   ω(N_{k−1}), the extrapolation R_k = ω(N_k) + Δ_k/3 removes the 1/N² term; its
   error estimate is |R_k − R_{k−1}|, which is 15× R_k's true error once the b/N⁴
   term dominates (an overestimate on purpose). The observed order
   p_k = log₂(Δ_{k−1}/Δ_k) must be within :data:`ORDER_TOL` of 2 for the level to count
   as asymptotic; differences within :data:`NOISE_FACTOR` × the levels' rounding
   (:data:`NOISE_EPS` · N_k relative, a generous bound of the band solver's measured
   ~ε·N/60) are not trusted.
3. **Stopping.** Levels are added until every mode's estimate is below
   :data:`RTOL` × its frequency with an asymptotic order, or the next level would pass
   :data:`MAX_LEVEL_SECTIONS` sections (at least three levels always). Each mode
   takes the finest asymptotic, trusted level; a mode without one (pre-asymptotic:
   e.g. modes crossing between levels, or too few levels) gets the finest level's
   frequency with the estimate |Δ_K| (an error bound when the true order is at least
   1) and is reported in :attr:`ConvergedResult.not_asymptotic` (the ``modes``
   command says so on stderr).

Mode shapes are the finest level's, sampled at the model's own stations (so a mode
has N + 1 shape values like the other methods), with their sprung-mass displacements
and kinetic-energy shares. Dampers are not covered (the refinement is undamped).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace

import numpy as np

from ..errors import AnalyzerWarning, ModelError
from .model import Beam, Model, SprungMass
from .modes import Mode, make_mode

TWO_PI = 2.0 * math.pi
#: levels are N·2^k sections, up to this many
MAX_LEVEL_SECTIONS = 40_000
#: at least this many levels (two differences: an observed order)
MIN_LEVELS = 3
#: refinement stops when every mode's error estimate is below this × its frequency
RTOL = 1e-7
#: the expected order of convergence and the tolerance of the observed one
ORDER = 2.0
ORDER_TOL = 0.25
#: a level's frequencies carry rounding of about this × N_k (relative); measured
#: ~ε·N/60 for the band solver (uniform beams to 81,920 sections), so this is ~600× that
NOISE_EPS = 10.0 * np.finfo(float).eps
#: a difference between levels is trusted when larger than this × the levels' rounding
NOISE_FACTOR = 10.0
#: the modes tracked: those of level 0 below this × max_cpm (lumped frequencies rise
#: towards the continuum, so the continuum's modes below max_cpm are among them)
BAND_MARGIN = 1.25
#: modes listed when neither max_cpm nor n_modes is given (at most)
DEFAULT_MODES = 20


@dataclass(frozen=True)
class ModeEstimate:
    """One mode's extrapolation.

    Attributes:
        omega: the extrapolated frequency (rad/s).
        error_estimate: its estimated |error| (rad/s).
        order: observed order of convergence at the level used (``None`` if none).
        asymptotic: True when a trusted level with order 2 ± :data:`ORDER_TOL` was found.
        level: index of the finest level the value comes from.
    """

    omega: float
    error_estimate: float
    order: float | None
    asymptotic: bool
    level: int


@dataclass(frozen=True)
class ConvergedResult:
    """The levels, their frequencies and the extrapolated modes.

    Attributes:
        sections: sections of each level [L].
        omega: elastic frequencies of each level (rad/s) [L, c], mode r in column r.
        estimates: one :class:`ModeEstimate` per tracked mode [c].
        modes: the reported modes (method ``"converged"``), with ``error_estimate``.
        not_asymptotic: indices (0-based) of reported modes without an asymptotic level.
    """

    sections: tuple[int, ...]
    omega: np.ndarray
    estimates: tuple[ModeEstimate, ...]
    modes: list[Mode]
    not_asymptotic: tuple[int, ...] = ()

    @property
    def base_error(self) -> np.ndarray:
        """Level 0 (the model itself) minus the extrapolated frequency, rad/s [len(modes)]:
        the discretisation error of the model's own lumped (and analog) frequencies."""
        n = len(self.modes)
        return self.omega[0, :n] - np.array([m.omega for m in self.modes])


def level_model(beam: Beam, sprung: tuple[SprungMass, ...], k: int) -> tuple[Beam, tuple[SprungMass, ...]]:
    """Level k: ``beam`` with N·2^k sections and the sprung masses at the same points."""
    from .refine import refine_beam

    f = 2**k
    n = beam.sections * f
    if k == 0:
        fine = beam
    elif beam.is_uniform:
        fine = Beam.uniform(beam.length, beam.EI, beam.mu, n, KAG=beam.KAG,
                            rotary_inertia_per_length=beam.rotary_inertia_per_length)
    else:
        fine = refine_beam(beam, n)
    return fine, tuple(replace(s, station=s.station * f) for s in sprung)


def richardson(omega: np.ndarray, sections: np.ndarray) -> list[ModeEstimate]:
    """Per mode, the extrapolation of the levels' frequencies ``omega`` [L, c] (rad/s) at
    ``sections`` [L] (each twice the one before): see the module docstring."""
    L, c = omega.shape
    noise = NOISE_EPS * np.asarray(sections, dtype=float)[:, None] * np.abs(omega)  # [L, c]
    out = []
    for r in range(c):
        w = omega[:, r]
        d = np.diff(w)  # d[k-1] = ω_k − ω_{k−1}
        floor = NOISE_FACTOR * (noise[1:, r] + noise[:-1, r])
        best = None
        for k in range(L - 1, 1, -1):
            dk, dk1 = d[k - 1], d[k - 2]
            if not (abs(dk) > floor[k - 1] and abs(dk1) > floor[k - 2] and dk * dk1 > 0):
                continue
            p = math.log2(dk1 / dk)
            if abs(p - ORDER) > ORDER_TOL:
                continue
            R_k = w[k] + dk / 3.0
            R_k1 = w[k - 1] + dk1 / 3.0
            est = max(abs(R_k - R_k1), 2.0 * float(noise[k, r] + noise[k - 1, r]))
            best = ModeEstimate(float(R_k), est, p, True, k)
            break
        if best is None:
            p = None
            if L >= 3 and d[-1] * d[-2] > 0:
                p = math.log2(d[-2] / d[-1])
            best = ModeEstimate(float(w[-1]), max(abs(float(d[-1])), 2.0 * float(noise[-1, r])), p, False, L - 1)
        out.append(best)
    return out


def _converged_enough(est: list[ModeEstimate], wanted: int) -> bool:
    return all(e.asymptotic and e.error_estimate <= RTOL * e.omega for e in est[:wanted])


def converged_modes(model: Model, max_cpm: float | None = None, n_modes: int | None = None) -> ConvergedResult:
    """The ``converged`` method (module docstring): modes below ``max_cpm`` (cpm) and/or the
    first ``n_modes``; neither: the first min(N − 1 + S, :data:`DEFAULT_MODES`), with an
    :class:`AnalyzerWarning` when that cuts the list."""
    from .bandform import assemble_banded, count_below, sprung_energy_fractions
    from .banded import system_eigenpairs

    beam, sprung = model.beam, tuple(model.sprung_masses)
    if model.loss_factor:
        raise ModelError(f"method converged: damping.loss_factor = {model.loss_factor:g}: the refinement is "
                         "of the undamped model; use method lumped or analog (complex modes)")
    damped = [i for i, s in enumerate(sprung) if s.damping is not None]
    if damped:
        raise ModelError(f"method converged: sprung_mass[{damped[0]}].damping: the refinement is of the "
                         "undamped model; remove the damper, or use method lumped or analog (complex modes)")
    if max_cpm is not None and not (isinstance(max_cpm, (int, float)) and max_cpm > 0):
        raise ModelError(f"max_cpm: must be a positive number, got {max_cpm!r}")
    if MIN_LEVELS > 1 and beam.sections * 2 ** (MIN_LEVELS - 1) > MAX_LEVEL_SECTIONS:
        raise ModelError(
            f"method converged: refines the model to at least {2 ** (MIN_LEVELS - 1)}x its sections, at most "
            f"{MAX_LEVEL_SECTIONS}; this model has {beam.sections} (its own discretisation error is already "
            "small, about 1/N^2: use method lumped)")
    base = assemble_banded(beam, sprung)
    if max_cpm is None and n_modes is None:
        n_modes = min(base.n_massive - 2, DEFAULT_MODES)
        if n_modes < base.n_massive - 2:
            warnings.warn(AnalyzerWarning(
                f"method converged: the first {n_modes} modes (of the {base.n_massive - 2} of the "
                f"{beam.sections}-section model); give --max-cpm for a band"), stacklevel=3)
    if max_cpm is not None:
        omega_max = max_cpm * TWO_PI / 60.0
        track = count_below(base, BAND_MARGIN * omega_max) - 2
        if n_modes is not None:
            track = min(track, int(n_modes))
    else:
        omega_max = math.inf
        track = int(n_modes)
    if track <= 0:
        return ConvergedResult((beam.sections,), np.zeros((1, 0)), (), [])
    sections: list[int] = []
    levels: list[np.ndarray] = []
    est: list = []
    wanted = track
    k = 0
    while True:
        fine, fsprung = level_model(beam, sprung, k)
        system = base if k == 0 else assemble_banded(fine, fsprung)
        lam, Q = system_eigenpairs(system, n_modes=track)
        if lam.size < track:  # a level with fewer modes than tracked (tiny models)
            raise ModelError(f"method converged: level {fine.sections} sections has {lam.size} modes, "
                             f"fewer than the {track} tracked")
        sections.append(fine.sections)
        levels.append(np.sqrt(lam))
        if len(levels) >= MIN_LEVELS:
            est = richardson(np.array(levels), np.array(sections))
            if max_cpm is not None:
                wanted = sum(1 for e in est if e.omega - e.error_estimate < omega_max)
            if _converged_enough(est, wanted):
                break
        if 2 * fine.sections > MAX_LEVEL_SECTIONS and len(levels) >= MIN_LEVELS:
            break
        k += 1
    if max_cpm is not None and count_below(system, omega_max * (1 + 1e-9)) - 2 > track:
        raise ModelError(  # pragma: no cover - lumped frequencies rise with N
            f"method converged: the {fine.sections}-section level has more modes below {max_cpm:g} cpm "
            f"than the {track} tracked from the {beam.sections}-section model")
    # shapes: the finest level, at the model's own stations (and its sprung masses)
    f = 2**k
    q = Q * system.d[:, None]
    frac = sprung_energy_fractions(system, Q)
    y_idx = system.y[np.arange(beam.sections + 1) * f]
    modes, late = [], []
    for r, e in enumerate(est):
        if max_cpm is not None and e.omega > omega_max:
            continue
        if n_modes is not None and len(modes) >= n_modes:
            break
        if not e.asymptotic:
            late.append(len(modes))
        modes.append(make_mode(e.omega, q[y_idx, r], q[system.z, r], "converged",
                               sprung_energy_fraction=frac[r], error_estimate=e.error_estimate))
    return ConvergedResult(tuple(sections), np.array(levels), tuple(est), modes, tuple(late))


def warn_not_asymptotic(result: ConvergedResult) -> None:
    """An :class:`AnalyzerWarning` naming every mode whose levels did not reach the asymptotic
    order (its value is then the finest level's and its estimate the last change)."""
    if result.not_asymptotic:
        which = ", ".join(str(i + 1) for i in result.not_asymptotic)
        warnings.warn(AnalyzerWarning(
            f"method converged: mode(s) {which} did not reach the 1/N^2 regime by "
            f"{result.sections[-1]} sections (observed order not 2); their value is the finest "
            "level's and the estimate its last change (a bound only if the error falls at least "
            "like 1/N)"), stacklevel=3)


def converged_model_modes(model: Model, max_cpm: float | None = None, n_modes: int | None = None) -> list[Mode]:
    """:func:`converged_modes`' modes, with :func:`warn_not_asymptotic`."""
    result = converged_modes(model, max_cpm=max_cpm, n_modes=n_modes)
    warn_not_asymptotic(result)
    return result.modes
