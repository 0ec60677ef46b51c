"""Equation 3 with a certificate: every natural frequency of beam + the sprung masses at
one station, each found in a bracket an inertia count proves (docs/theory.md §5.4).

The receptance picture (``analyzer response``) finds the natural frequencies of the
beam carrying the sprung masses of one station P as the roots of

    h(ω) = R(ω) − S(ω),   R: the bare beam's point receptance at P (from the analog),
                          S = 1/(ω²·Σ m_e): the receptance the sprung masses need.

Searching h for sign changes on a frequency grid misses roots: where P is close to a
node of a beam mode, that mode's pole of R and the root next to it fall inside one
grid step. Here the roots are *counted* first and each is found in a bracket the
count proves, so the list is complete by construction:

1. **Count.** The combined system (the lumped model of the beam the analog represents,
   :func:`~analyzer.mechanics.solve.represented_beam`, plus the station's sprung
   masses, dampers ignored) has ``count_below(ω) − 2`` elastic natural frequencies
   below ω: Sylvester's inertia, counted on the band form
   (:func:`analyzer.mechanics.bandform.count_below`, O(N)).
   The same count on the bare beam, B(ω), says where its eigenvalues are.
2. **Isolate.** Starting from the edges between the lumped eigenvalues (good
   guesses), intervals are bisected on the count until each holds exactly one
   natural frequency. A count is only used where it is *certain*: no eigenvalue
   within the count's resolution ~100·ε·ω_max/ω (relative) of ω, seen as equal counts
   just below and just above (:func:`analyzer.mechanics.bandform.inertia`).
3. **Free the bracket.** Inside a bracket h must be continuous: it may hold no bare
   eigenvalue (a pole of R, or a mode with a node at P), no zero of Σ m_e (a pole of
   S) and no repeated f0 (below); their positions are the lumped eigenvalues, known
   to ~ε·ω_max/ω. Brackets are bisected on the count until they are free, or until
   the count can no longer resolve a narrower bracket; then the natural frequency
   *is* that point:

   - a bare eigenvalue whose mode has a node at P (|φ(P)| ≤ 1e-6 of the mode's
     amplitude, the node rule of :mod:`analyzer.mechanics.modes`): that mode,
     **unchanged** by the masses;
   - a repeated f0 (k ≥ 2 sprung masses at P with the same ω0 = sqrt(K/m)): k − 1
     modes of the **sprung masses alone**, the hull at rest (their forces on the hull
     cancel: Σ K_i z_i = 0);
   - a pole of R or of S (a sprung mass too light to move it measurably): an
     intersection at the lumped eigenvalue of the combined system there.
4. **Root.** In a free bracket h increases strictly (R does between its poles, S
   decreases between its own) and the bracket's natural frequency is its only root
   (a natural frequency that is not a bare eigenvalue moves P, so R = S there). It is
   found by Brent's method on h with the analog's R; if h has no sign change there,
   the analog and the count disagree, and that is an error, never a silent omission.

The analog's R and the count's K − ω²M describe the same lumped beam (they agree to
~1e-15), so the roots are the frequencies ``modes --method lumped`` lists for that
model, to ~1e-12.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Sequence

import numpy as np

from ..errors import ModelError, SingularCircuitError
from .model import Beam, SprungMass

#: least relative tolerance on the position of a singular point (a lumped eigenvalue)
POINT_RTOL = 1e-13
#: sprung masses whose ω0 agree to this (relative) share one f0
SAME_F0_RTOL = 1e-12
#: bisections allowed per bracket (2^-200 is far below any tolerance)
MAX_BISECTIONS = 200

KIND_INTERSECTION = "intersection"
KIND_UNCHANGED = "unchanged"
KIND_SPRUNG = "sprung"


@dataclass(frozen=True)
class StationFrequency:
    """One natural frequency of beam + the station's sprung masses.

    ``omega`` rad/s; ``kind``: :data:`KIND_INTERSECTION` (a root of R = S),
    :data:`KIND_UNCHANGED` (a bare-beam mode with a node at the station) or
    :data:`KIND_SPRUNG` (the sprung masses alone, hull at rest); ``bracket``: the
    interval (rad/s) the count proves it is in; ``sprung_energy_fraction``: the sprung
    masses' share of the mode's kinetic energy (from the lumped mode at that frequency),
    ``added`` when above 1/2 (:mod:`analyzer.mechanics.modes`).
    """

    omega: float
    kind: str
    bracket: tuple[float, float]
    sprung_energy_fraction: float = 0.0

    @property
    def added(self) -> bool:
        from .modes import ADDED_FRACTION

        return self.sprung_energy_fraction > ADDED_FRACTION


@dataclass(frozen=True)
class Certificate:
    """The certified natural frequencies in (0, omega_top] and the counts behind them.

    ``frequencies`` ascending; ``count``: the inertia count of elastic natural
    frequencies below ``omega_top`` (equal to ``len(frequencies)``); ``bare_poles``:
    the bare beam's eigenvalues (rad/s) in the band whose mode moves the station
    (the poles of R), ``bare_nodes`` those whose mode has a node there.
    """

    frequencies: tuple[StationFrequency, ...]
    count: int
    omega_top: float
    bare_poles: np.ndarray
    bare_nodes: np.ndarray


def _f0_groups(sprung: Sequence[SprungMass]) -> list[tuple[float, int]]:
    """Distinct ω0 (rad/s) of the sprung masses with their multiplicity, ascending."""
    w0 = sorted(math.sqrt(s.K / s.mass) for s in sprung)
    groups: list[list[float]] = []
    for w in w0:
        if groups and w - groups[-1][0] <= SAME_F0_RTOL * w:
            groups[-1].append(w)
        else:
            groups.append([w])
    return [(float(np.mean(g)), len(g)) for g in groups]


def sprung_poles(sprung: Sequence[SprungMass]) -> list[float]:
    """Zeros of Σ m_e(ω) (rad/s): the poles of the required receptance S, ascending.

    Σ m_e runs from −∞ just above one ω0 to +∞ just below the next distinct one:
    exactly one zero between each consecutive pair (Brent's method).
    """
    import scipy.optimize as so

    groups = _f0_groups(sprung)
    poles = []
    for (lo, _), (hi, _) in zip(groups[:-1], groups[1:]):
        def total(w: float) -> float:
            w2 = w * w
            return float(sum(s.mass * (s.K / s.mass) / (s.K / s.mass - w2) for s in sprung))
        span = hi - lo
        poles.append(so.brentq(total, lo + 1e-12 * span, hi - 1e-12 * span, xtol=1e-14 * hi, maxiter=300))
    return poles


class _Counter:
    """Elastic natural frequencies below ω by the inertia count, remembering where the
    count is certain (:func:`analyzer.mechanics.bandform.inertia`; ``omega_max``: an
    upper bound of the system's highest natural frequency)."""

    def __init__(self, system, omega_max: float):
        self.system = system
        self.omega_max = omega_max

    def __call__(self, w: float) -> tuple[int, bool]:
        from .bandform import inertia

        n, certain = inertia(self.system, w, self.omega_max)
        return n - 2, certain


def _modes_below(system, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """Elastic ω [k] (rad/s) and mode vectors q [n_dof, k] of a band-form system below
    ``omega``, at least its lowest mode (:func:`analyzer.mechanics.banded.banded_eigenpairs`)."""
    from .banded import banded_eigenpairs, omega_for_count

    lam, Q = banded_eigenpairs(system, max(omega, omega_for_count(system, 3)))
    return np.sqrt(lam), Q


def _isolate(count: _Counter, edges: list[float]) -> list[tuple[float, float, int, int]]:
    """Brackets [a, b] with count(b) − count(a) ≥ 1: one eigenvalue each, or a cluster the
    count cannot split (its midpoint's count is not certain). ``edges``: ascending trial
    points, the band's ends first and last, each with a certain count."""
    counts = []
    for e in edges:
        c, certain = count(e)
        if not certain:  # pragma: no cover - the edges lie between well separated eigenvalues
            raise ModelError(f"response: the inertia count at {e:.17g} rad/s is not certain")
        counts.append(c)
    out = []
    stack = [(edges[i], edges[i + 1], counts[i], counts[i + 1]) for i in range(len(edges) - 1)]
    stack.reverse()
    while stack:
        a, b, ca, cb = stack.pop()
        if cb < ca:
            raise ModelError(f"response: the inertia count decreases between {a:.17g} and {b:.17g} rad/s")
        if cb == ca:
            continue
        if cb - ca == 1:
            out.append((a, b, ca, cb))
            continue
        m = 0.5 * (a + b)
        cm, certain = count(m)
        if not certain or not a < m < b or not ca <= cm <= cb:
            out.append((a, b, ca, cb))  # a cluster as narrow as the count resolves
            continue
        stack.append((m, b, cm, cb))
        stack.append((a, m, ca, cm))
    return out


def _near(points: np.ndarray, a: float, b: float, rel: float) -> np.ndarray:
    """The points within [a, b] widened by ``rel`` (relative) on each side."""
    return points[(points >= a * (1 - rel)) & (points <= b * (1 + rel))]


def certify(beam: Beam, sprung: Sequence[SprungMass], station: int, omega_top: float,
            h: Callable[[float], float] | None) -> Certificate:
    """The natural frequencies of ``beam`` + ``sprung`` (all at ``station``) up to ``omega_top``.

    ``beam``: the beam the analog represents; ``h(ω) = R(ω) − S(ω)`` with the analog's
    R (raising :class:`SingularCircuitError` exactly on a pole is allowed); ``None``
    when ``sprung`` is empty (only the bare beam's poles are certified). See the
    module docstring for the method.
    """
    import scipy.optimize as so

    from .bandform import assemble_banded, count_resolution, spectrum_top, sprung_energy_fractions
    from .modes import NODE_THRESHOLD

    sprung = [replace_undamped(s) for s in sprung]
    bare = assemble_banded(beam, ())
    combined = assemble_banded(beam, sprung) if sprung else None
    # upper bounds of the highest natural frequencies: the scale of the eigenvalues' accuracy
    top = max(math.sqrt(spectrum_top(x)) for x in (bare, combined) if x is not None)

    def ptol(w: float) -> float:
        """Relative accuracy of a lumped eigenvalue (~ε·ω_max/ω) and of a count there."""
        return max(POINT_RTOL, count_resolution(w, top))

    # the modes up to just past the band: a pole within its accuracy of the top still matters
    reach = omega_top * (1.0 + 4.0 * ptol(omega_top))
    wb, Qb = _modes_below(bare, reach)
    vb = Qb * bare.d[:, None]
    lo = 0.5 * float(wb[0])
    if combined is not None:
        wc, Qc = _modes_below(combined, reach)
        lo = 0.5 * min(float(wb[0]), float(wc[0]))

    bcount = _Counter(bare, top)
    if bcount(lo) != (0, True):
        raise ModelError("response: the inertia count finds a natural frequency below half the lowest one "
                         "(the model is too badly conditioned for a certified count)")
    in_band = wb <= omega_top
    n_top, certain = bcount(omega_top)
    if n_top != int(np.count_nonzero(in_band)):
        raise ModelError(f"response: the bare beam's inertia count ({n_top}) disagrees with its "
                         f"eigenvalues ({int(np.count_nonzero(in_band))}) below the top of the band")
    y = vb[bare.y]
    amp = np.max(np.abs(y), axis=0)
    at_node = np.abs(y[station]) <= NODE_THRESHOLD * amp
    poles = wb[~at_node]  # up to just past the band: a pole just above it still matters
    nodes = wb[at_node]
    if not sprung:
        return Certificate((), 0, omega_top, poles[poles <= omega_top], nodes[nodes <= omega_top])
    assert h is not None
    ccount = _Counter(combined, top)
    if ccount(lo) != (0, True):
        raise ModelError("response: the inertia count finds a natural frequency below half the lowest one "
                         "(the model is too badly conditioned for a certified count)")
    total, certain = ccount(omega_top)
    if not certain:
        raise ModelError(f"response: a natural frequency lies on the top of the band "
                         f"({omega_top * 60 / (2 * math.pi):.10g} cpm); move --max-cpm a little")
    guesses = wc[wc <= omega_top]
    edges = [lo] + [0.5 * (p + q) for p, q in zip(guesses[:-1], guesses[1:])] + [omega_top]
    edges = sorted(set(e for e in edges if lo <= e <= omega_top))
    s_poles = np.array(sprung_poles(sprung))
    repeated = [(w0, k - 1) for w0, k in _f0_groups(sprung) if k > 1]
    rep_w = np.array([w0 for w0, _ in repeated])
    singular_points = np.sort(np.concatenate([poles, nodes, s_poles, rep_w]))

    found: list[StationFrequency] = []
    claimed: set[float] = set()
    for a, b, ca, cb in _isolate(ccount, edges):
        k = cb - ca
        # shrink (bisection on the count) until no singular point of h is near the bracket,
        # or until the count cannot resolve a narrower one: then it sits on that point
        for _ in range(MAX_BISECTIONS):
            if k > 1 or _near(singular_points, a, b, ptol(b)).size == 0:
                break
            m = 0.5 * (a + b)
            cm, certain = ccount(m)
            if not certain or not a < m < b:
                break
            if cm == ca:
                a = m
            else:
                b = m
        near = _near(singular_points, a, b, ptol(b))
        if k == 1 and near.size == 0:
            ha, hb = h(a), h(b)
            if not (ha < 0 < hb):
                raise ModelError(
                    f"response: the analog's receptance shows no intersection between "
                    f"{a * 60 / (2 * math.pi):.10g} and {b * 60 / (2 * math.pi):.10g} cpm, where the inertia "
                    "count of the lumped model proves a natural frequency: the analog and the lumped model "
                    "disagree")
            root = so.brentq(h, a, b, xtol=1e-14 * b, rtol=1e-15, maxiter=300)
            found.append(StationFrequency(float(root), KIND_INTERSECTION, (a, b)))
            continue
        # k natural frequencies on singular points, as close as the count resolves
        left = k
        for w0, m in repeated:
            if left and w0 in near:
                take = min(m, left)
                found += [StationFrequency(float(w0), KIND_SPRUNG, (a, b))] * take
                left -= take
        for u in _near(nodes, a, b, ptol(b)):
            if left and float(u) not in claimed:
                claimed.add(float(u))
                found.append(StationFrequency(float(u), KIND_UNCHANGED, (a, b)))
                left -= 1
        # on a pole of R or of S (a sprung mass too light to move it measurably): the
        # lumped eigenvalues in the bracket (the count's midpoint if they are not there)
        inside = list(_near(wc, a, b, ptol(b)))[-left:] if left else []
        inside += [0.5 * (a + b)] * (left - len(inside))
        found += [StationFrequency(float(w), KIND_INTERSECTION, (a, b)) for w in inside]
    found.sort(key=lambda f: f.omega)
    frac = sprung_energy_fractions(combined, Qc)
    found = [replace(f, sprung_energy_fraction=float(frac[int(np.argmin(np.abs(wc - f.omega)))]))
             for f in found]
    if len(found) != total:  # pragma: no cover - every bracket yields its count
        raise ModelError(f"response: {len(found)} natural frequencies found where the inertia count "
                         f"proves {total}")
    return Certificate(tuple(found), total, omega_top, poles[poles <= omega_top], nodes[nodes <= omega_top])


def replace_undamped(s: SprungMass) -> SprungMass:
    """``s`` without its damper (Equation 3 is undamped)."""
    return s if s.damping is None else replace(s, damping=None)


def analog_h(rec, sprung: Sequence[SprungMass]) -> Callable[[float], float]:
    """h(ω) = R(ω) − 1/(ω²Σm_e) with the analog receptance ``rec`` (+∞ exactly on a pole)."""
    def required(w: float) -> float:
        w2 = w * w
        total = sum(s.mass * (s.K / s.mass) / (s.K / s.mass - w2) for s in sprung)
        return 1.0 / (w2 * total)

    def h(w: float) -> float:
        try:
            return rec.real(w) - required(w)
        except SingularCircuitError:  # exactly on a beam pole
            return math.inf
        except ZeroDivisionError:  # exactly on an ω0 (S = 0) or a pole of S
            return rec.real(w)
    return h
