"""The report's Appendix F: correcting the analyzer's added-mode frequency (its Figure 13).

On the analyzer the natural frequency of beam + sprung mass was read where the
analog's bare-beam receptance (Curve B) meets the receptance the sprung mass needs,
S(ω) = (ω0² − ω²)/(m·ω0²·ω²) (Equation 1). The analog's bare beam is a 20-section
lumped model, and its resonances lie below the continuous beam's; the report
corrected the reading graphically with the exact bare-beam receptance (Curve A):

1. Through the point (f0, 0), where S vanishes, and the analog intersection
   (f_B, R_B) draw a straight line — the chord of the sprung-mass curve, in linear
   axes of frequency and receptance.
2. Extend it to Curve A. Its intersection f_C is the corrected frequency.

Here Curve A is the package's own reference for the bare beam: the continuous beam's
receptance (:func:`~analyzer.mechanics.receptance.exact_point_receptance`, exact
theory, for uniform beams) or, for a station table, the converged one — each level of
the refinement ladder of :mod:`analyzer.mechanics.converged` gives its own lumped
receptance, its own f_C and its own Equation 3 root, and both are
Richardson-extrapolated (with error estimates). The *exact* Equation 3 root f_E is
where Curve A meets S itself. The report's reasoning is that f_C is closer to f_E
than the analog's f_B is.

The branch. Between two consecutive bare-beam resonances that the station sees
(poles of the receptance, mode shapes not at a node there) the receptance increases
from −∞ to +∞ (Foster's theorem) while the line and S decrease, so each crosses it
exactly once. The branch used is the analog's that contains f0 — its intersection is
the analog's added-mode frequency (the sprung mass's own mode) — and Curve A's branch
between the same bare modes (by mode number); a mode that one side sees and the other
does not at the station is an error, not a guess. Bare modes with a node at the
station (|φ| ≤ 10⁻⁶ of the amplitude, docs/theory.md §7.2) are not poles; the roots
are searched on either side of them and the one away from them is taken.

One sprung mass at the station, undamped (a damper is ignored: Equation 3 is undamped).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import ModelError
from .model import Model
from .modes import NODE_THRESHOLD

TWO_PI = 2.0 * math.pi
#: points of the zoomed frequency grid of the figure
FIGURE_POINTS = 600
#: the figure's Curve A of a station table comes from the finest level at most this fine
FIGURE_LEVEL_SECTIONS = 640


@dataclass(frozen=True)
class AppendixF:
    """The correction at one station (frequencies in cpm, receptances in ft/ton).

    Attributes:
        station, sprung_index: where, and which sprung mass (0-based index in the model).
        sprung_mass, sprung_K: its m (ton-sec²/ft) and K (ton/ft).
        f0_cpm: the sprung mass's natural frequency on a rigid base.
        analog_cpm, analog_receptance: the analog intersection (f_B, R_B) (Curve B = S).
        corrected_cpm: the line through (f0, 0) and (f_B, R_B) meets Curve A there.
        exact_cpm: Equation 3 on Curve A (the continuous beam with the sprung mass).
        reference: ``"exact"`` (continuous theory) or ``"converged"`` (refined lumped
            models, Richardson-extrapolated).
        corrected_error_cpm, exact_error_cpm: estimated |error| of the two (0 for exact theory:
            they are roots found to rounding).
        branch_analog_cpm, branch_reference_cpm: the branch's poles (bare-beam resonances
            seen at the station; 0 for the rigid-body one) of Curve B and of Curve A.
        sections: the levels of a converged reference (empty for exact theory).
        grid_cpm, curve_a, curve_b, curve_s, line: the figure's curves [F].
    """

    station: int
    sprung_index: int
    sprung_mass: float
    sprung_K: float
    f0_cpm: float
    analog_cpm: float
    analog_receptance: float
    corrected_cpm: float
    exact_cpm: float
    reference: str
    corrected_error_cpm: float
    exact_error_cpm: float
    branch_analog_cpm: tuple[float, float]
    branch_reference_cpm: tuple[float, float]
    sections: tuple[int, ...]
    grid_cpm: np.ndarray
    curve_a: np.ndarray
    curve_b: np.ndarray
    curve_s: np.ndarray
    line: np.ndarray

    @property
    def corrected_receptance(self) -> float:
        """The line's (and Curve A's) receptance at the corrected frequency, ft/ton."""
        return self.line_at(self.corrected_cpm)

    @property
    def exact_receptance(self) -> float:
        """S at the exact root (= Curve A there), ft/ton."""
        return float(_sprung_receptance((self.sprung_K, self.sprung_mass), self.exact_cpm * TWO_PI / 60.0))

    def line_at(self, cpm: float) -> float:
        """The line through (f0, 0) and (f_B, R_B) at ``cpm``."""
        return self.analog_receptance * (cpm - self.f0_cpm) / (self.analog_cpm - self.f0_cpm)


def _sprung_receptance(km: tuple[float, float], w: float | np.ndarray) -> np.ndarray:
    K, m = km
    w0sq = K / m
    w2 = np.asarray(w, dtype=float) ** 2
    return (w0sq - w2) / (m * w0sq * w2)


def _seen(shape: np.ndarray, station: int) -> bool:
    """The station moves in the mode (not a node, the rule of :mod:`.modes`)."""
    return abs(float(shape[station])) > NODE_THRESHOLD * float(np.max(np.abs(shape)))


def _branch(omegas: list[float], seen: list[bool], w0: float) -> tuple[int, int]:
    """Mode indices (i, j) of the seen poles around ω0 (−1 for the rigid-body pole at 0)."""
    below = [r for r, (w, s) in enumerate(zip(omegas, seen)) if s and w < w0]
    above = [r for r, (w, s) in enumerate(zip(omegas, seen)) if s and w > w0]
    if any(s and abs(w - w0) <= 1e-12 * w0 for w, s in zip(omegas, seen)):
        raise ModelError("appendix F: f0 coincides with a bare-beam resonance seen at the station; "
                         "the correction needs f0 between two of them")
    if not above:
        raise ModelError("appendix F: f0 is above every bare-beam resonance seen at the station")
    return (below[-1] if below else -1), above[0]


def _bare_modes(solve: Callable[[int], tuple[list[float], list[bool]]], w0: float) -> tuple[list[float], list[bool]]:
    """Bare-beam modes (ω, seen) until a seen one lies above ω0 (``solve(n)``: the first n)."""
    n = 8
    while True:
        w, s = solve(n)
        if any(si and wi > w0 for wi, si in zip(w, s)) or len(w) < n:
            return w, s
        n *= 2


def _root(g: Callable[[float], float], a: float, b: float, cuts: list[float], what: str) -> float:
    """The root of the increasing-between-poles g in (a, b), away from the ``cuts`` (bare
    modes with a node at the station): each piece between them is tried just inside its
    ends; exactly one must change sign from − to +."""
    import scipy.optimize as so

    edges = [a] + sorted(c for c in cuts if a < c < b) + [b]
    found = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        for rel in (1e-6, 1e-9, 1e-12):  # closer to the ends until inside the poles' reach
            x0, x1 = lo + rel * (hi - lo), hi - rel * (hi - lo)
            if g(x0) < 0 < g(x1):
                found.append(so.brentq(g, x0, x1, xtol=1e-14 * hi, rtol=1e-15, maxiter=300))
                break
    if len(found) != 1:
        raise ModelError(f"appendix F: {len(found)} candidate roots for the {what} between "
                         f"{a * 60 / TWO_PI:.6g} and {b * 60 / TWO_PI:.6g} cpm (expected one)")
    return float(found[0])


class _Level:
    """Curve A of one reference (exact theory, or one lumped level): receptance, bare modes."""

    def __init__(self, receptance: Callable[[np.ndarray], np.ndarray],
                 modes: Callable[[int], tuple[list[float], list[bool]]]):
        self.receptance = receptance
        self._modes = modes
        self._cache: dict[int, tuple[list[float], list[bool]]] = {}

    def modes(self, n: int) -> tuple[list[float], list[bool]]:
        """The first ``n`` bare-beam modes: (ω rad/s, seen at the station), remembered."""
        if n not in self._cache:
            self._cache[n] = self._modes(n)
        return self._cache[n]

    def roots(self, i: int, j: int, line: Callable[[float], float],
              km: tuple[float, float]) -> tuple[float, float, float, float]:
        """(corrected, exact, branch low, branch high) in rad/s on this Curve A."""
        w, seen = self.modes(j + 1)
        if len(w) <= j or not seen[j] or (i >= 0 and not seen[i]) or any(seen[i + 1:j]):
            raise ModelError("appendix F: the reference bare beam and the analog see different modes "
                             "at this station (a mode at a node on one side only)")
        a = 0.0 if i < 0 else w[i]
        b = w[j]
        cuts = list(w[i + 1:j])
        rec = lambda x: float(self.receptance(np.array([x]))[0])  # noqa: E731
        corrected = _root(lambda x: rec(x) - line(x), a, b, cuts, "corrected frequency")
        exact = _root(lambda x: rec(x) - float(_sprung_receptance(km, x)), a, b, cuts, "Equation 3 root")
        return corrected, exact, a, b


def _exact_level(model: Model, station: int) -> _Level:
    from .receptance import exact_point_receptance, timoshenko_beam
    from .continuous import timoshenko_modes

    tb = timoshenko_beam(model)
    x = model.beam.x

    def modes(n: int):
        ms = timoshenko_modes(tb, (), n_modes=n, sample_x=x)
        return [m.omega for m in ms], [_seen(m.shape, station) for m in ms]

    return _Level(lambda w: exact_point_receptance(model, station, w), modes)


def _lumped_level(beam, station: int) -> _Level:
    from .bandform import assemble_banded, point_receptance
    from .banded import modes_of, system_eigenpairs

    system = assemble_banded(beam, ())

    def modes(n: int):
        lam, Q = system_eigenpairs(system, n_modes=n)
        ms = modes_of(system, lam, Q)
        return [m.omega for m in ms], [_seen(m.shape, station) for m in ms]

    return _Level(lambda w: point_receptance(system, station, w), modes)


def appendix_f(model: Model, station: int, curves=None) -> AppendixF:
    """The Appendix F correction at ``station`` (see the module docstring).

    ``curves``: the station's :class:`~analyzer.mechanics.receptance.ResponseCurves`, if
    already computed (used when its band covers the branch).
    """
    from .converged import MAX_LEVEL_SECTIONS, MIN_LEVELS, RTOL, level_model, richardson
    from .receptance import (
        AnalogReceptance, _check_station, bare_model, default_max_cpm, response_curves,
    )
    from .solve import represented_beam

    st = _check_station(model, station)
    here = [(i, s) for i, s in enumerate(model.sprung_masses) if s.station == st]
    if len(here) != 1:
        raise ModelError(f"appendix F: needs exactly one sprung mass at station {st}, the model has "
                         f"{len(here)} there (the line from (f0, 0) is one sprung mass's)")
    index, sm = here[0]
    km = (sm.K, sm.mass)
    w0 = math.sqrt(sm.K / sm.mass)
    # Curve B's branch around f0: the analog's bare beam (the lumped model it represents)
    analog_bare = _lumped_level(represented_beam(model), st)
    wb, sb = _bare_modes(analog_bare.modes, w0)
    i, j = _branch(wb, sb, w0)
    b_lo, b_hi = (0.0 if i < 0 else wb[i]), wb[j]
    # Curve A: exact theory (uniform beams) or the refinement ladder (station tables)
    uniform = model.beam.is_uniform
    ref_top = wb[j]
    if uniform:
        reference = _exact_level(model, st)
        wa, _ = reference.modes(j + 1)
        ref_top = max(ref_top, wa[j])
    # the analog intersection: certified by the response machinery, in Curve B's branch
    top_cpm = 1.02 * max(ref_top, b_hi) * 60.0 / TWO_PI
    if curves is None or curves.frequency_cpm[-1] < top_cpm:
        curves = response_curves(model, st, max_cpm=max(top_cpm, default_max_cpm(model)), points=400)
    inside = [k for k, f in enumerate(curves.intersections_cpm)
              if b_lo * 60 / TWO_PI < f < b_hi * 60 / TWO_PI]
    if len(inside) != 1:
        raise ModelError(f"appendix F: {len(inside)} analog intersections in the branch around f0 "
                         f"(expected one)")
    f_b = float(curves.intersections_cpm[inside[0]])
    r_b = float(curves.intersections_receptance[inside[0]])
    w_b = f_b * TWO_PI / 60.0
    line = lambda w: r_b * (w - w0) / (w_b - w0)  # noqa: E731  (linear in ω ⇔ in cpm)
    sections: tuple[int, ...] = ()
    if uniform:
        wc, we, a_lo, a_hi = reference.roots(i, j, line, km)
        err_c = err_e = 0.0
        figure_level = reference
    else:
        values, secs = [], []
        k = 0
        figure_level = None
        while True:
            fine, _ = level_model(model.beam, (), k)
            lvl = _lumped_level(fine, st * 2**k)
            values.append(lvl.roots(i, j, line, km))
            secs.append(fine.sections)
            if fine.sections <= FIGURE_LEVEL_SECTIONS or figure_level is None:
                figure_level = lvl
            if len(values) >= MIN_LEVELS:
                est = richardson(np.array(values)[:, :2], np.array(secs))
                if all(e.asymptotic and e.error_estimate <= RTOL * e.omega for e in est):
                    break
                if 2 * fine.sections > MAX_LEVEL_SECTIONS:
                    break
            k += 1
        (wc, err_c), (we, err_e) = ((e.omega, e.error_estimate) for e in est)
        a_lo, a_hi = values[-1][2], values[-1][3]
        sections = tuple(secs)
    # the figure: a zoomed grid over both branches
    lo = min(a_lo, b_lo)
    hi = max(a_hi, b_hi)
    span = hi - lo
    grid = np.linspace(max(lo - 0.05 * span, 0.02 * hi), hi + 0.05 * span, FIGURE_POINTS)
    cpm = 60.0 / TWO_PI
    out = AppendixF(
        station=st, sprung_index=index, sprung_mass=sm.mass, sprung_K=sm.K, f0_cpm=w0 * cpm, analog_cpm=f_b, analog_receptance=r_b,
        corrected_cpm=wc * cpm, exact_cpm=we * cpm, reference="exact" if uniform else "converged",
        corrected_error_cpm=err_c * cpm, exact_error_cpm=err_e * cpm,
        branch_analog_cpm=(b_lo * cpm, b_hi * cpm), branch_reference_cpm=(a_lo * cpm, a_hi * cpm),
        sections=sections, grid_cpm=grid * cpm, curve_a=np.asarray(figure_level.receptance(grid)),
        curve_b=np.asarray(AnalogReceptance(bare_model(model), st)(grid).real),
        curve_s=np.asarray(_sprung_receptance(km, grid)),
        line=np.asarray(line(grid)))
    return out
