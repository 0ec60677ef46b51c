"""Continuous-beam theory for uniform free-free Euler–Bernoulli beams.

- :func:`free_free_roots`: roots β_n·l of cos(βl)·cosh(βl) = 1 (to ~1e-15);
- :func:`free_free_omegas`: ω_n = (β_n l)²/l²·sqrt(EI/μ), rad/s;
- :func:`point_receptance`: y_p/F_p of docs/theory.md §5 (standard sign: negative,
  mass-like, at low frequency);
- :func:`equation3_frequencies`: beam + one sprung mass by the report's Equation 3,
  with complete brackets: the sum of the beam's and the sprung mass's receptances is
  strictly increasing in ω between consecutive poles (Foster's theorem for a
  conservative system), so there is exactly one root between consecutive poles
  (0 and the beam's free-free frequencies; the sprung mass's own receptance
  −(ω0² − ω²)/(m·ω0²·ω²) has its only pole at 0), plus every beam frequency whose
  mode has a node at the attachment point (a pole cancelled by a zero: the mode is
  unchanged);
- :func:`exact_modes`: beam + any number of sprung masses at arbitrary points, by
  exact dynamic-stiffness elements between the nodes (the stations, the attachment
  points and the ends) and the Wittrick–Williams algorithm: the number of natural
  frequencies below ω is J(ω) = J0(ω) + s{D(ω)}, s the number of negative
  eigenvalues of the assembled dynamic stiffness D (sprung masses are extra DOFs
  with stiffness K and mass m), J0 the count of clamped-clamped element frequencies
  below ω. Bisection on this count cannot miss or double-count a root; the two
  rigid-body modes are the first two counted (J = 2 just above ω = 0) and are left
  out.

Shear (Timoshenko), rotary inertia, nonuniform beams and dampers are outside what this
module covers: :func:`exact_model_modes` raises :class:`ModelError` for them. The ``exact``
method goes through :func:`analyzer.mechanics.continuous.timoshenko_model_modes`, which
covers shear and rotary inertia too; this module stays its Euler–Bernoulli reference.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.optimize as so

from ..errors import ModelError
from .modes import Mode, make_mode

TWO_PI = 2.0 * math.pi

#: most modes :func:`exact_modes` computes (each costs ~50 dynamic-stiffness counts)
MAX_EXACT_MODES = 2000

#: the first six roots as printed in docs/theory.md §5
PRINTED_ROOTS = (4.730040745, 7.853204624, 10.995607838, 14.137165491, 17.278759657, 20.420352246)


# ---------------------------------------------------------------------------
# free-free beam
# ---------------------------------------------------------------------------
def free_free_roots(n: int) -> np.ndarray:
    """The first ``n`` non-zero roots β_r·l of cos x·cosh x = 1 [n], ascending.

    Root r (1-based) is the only root of f(x) = cos x − sech x in [rπ, (r+1)π]
    (f changes sign there and cos dominates), found by Brent's method.
    """
    if n < 0:
        raise ValueError("n must be >= 0")

    def f(x: float) -> float:
        return math.cos(x) - 1.0 / math.cosh(x) if x < 700 else math.cos(x)

    out = np.empty(n)
    for r in range(1, n + 1):
        out[r - 1] = so.brentq(f, r * math.pi, (r + 1) * math.pi, xtol=1e-15, rtol=1e-15, maxiter=200)
    return out


def free_free_omegas(EI: float, mu: float, length: float, n: int) -> np.ndarray:
    """Natural frequencies of the first ``n`` elastic modes, rad/s [n]."""
    return free_free_roots(n) ** 2 / length**2 * math.sqrt(EI / mu)


def free_free_shape(x: np.ndarray, length: float, r: int) -> np.ndarray:
    """Mode shape r (1-based) of the free-free beam at positions ``x`` (ft) [len(x)].

    φ = cosh βx + cos βx − σ(sinh βx + sin βx), σ = (cosh βl − cos βl)/(sinh βl − sin βl).
    """
    bl = free_free_roots(r)[-1]
    b = bl / length
    x = np.asarray(x, dtype=float)
    sigma = (math.cosh(bl) - math.cos(bl)) / (math.sinh(bl) - math.sin(bl))
    return np.cosh(b * x) + np.cos(b * x) - sigma * (np.sinh(b * x) + np.sin(b * x))


def wavenumber(omega: float | np.ndarray, EI: float, mu: float) -> float | np.ndarray:
    """k = (μω²/EI)^¼, 1/ft."""
    return np.sqrt(np.abs(omega)) * (mu / EI) ** 0.25


def _receptance_parts(b: float, omega: float | np.ndarray, EI: float, mu: float, length: float):
    k = wavenumber(omega, EI, mu)
    a, kb, kl = k * (length - b), k * b, k * length
    num = (np.cos(a) * np.sinh(a) - np.sin(a) * np.cosh(a)
           + np.cos(a) * np.cos(kb) * np.sinh(kl) - np.sin(kl) * np.cosh(kb) * np.cosh(a)
           + np.cos(kb) * np.sinh(kb) - np.sin(kb) * np.cosh(kb))
    den = 2.0 * k**3 * EI * (1.0 - np.cos(kl) * np.cosh(kl))
    return num, den


def point_receptance(b: float, omega: float | np.ndarray, EI: float, mu: float,
                     length: float) -> float | np.ndarray:
    """Point receptance y_p/F_p (ft/ton) of the free-free beam at x = b (ft), docs/theory.md §5."""
    num, den = _receptance_parts(b, omega, EI, mu, length)
    return num / den


def sprung_receptance(omega: float | np.ndarray, m: float, K: float) -> float | np.ndarray:
    """(ω0² − ω²)/(m·ω0²·ω²): the beam receptance a sprung mass m on K needs (Appendix A)."""
    w0sq = K / m
    w2 = np.asarray(omega, dtype=float) ** 2
    return (w0sq - w2) / (m * w0sq * w2)


def equation3_frequencies(EI: float, mu: float, length: float, b: float, m: float, K: float,
                          n_modes: int) -> np.ndarray:
    """First ``n_modes`` elastic frequencies (rad/s) of the beam with one sprung mass at b.

    Solves Equation 3, point_receptance = sprung_receptance, multiplied out as
    g(ω) = N_b·m·ω0²·ω² − (ω0² − ω²)·D_b = 0 (receptance = N_b/D_b), with one
    bracket between each pair of consecutive poles (see the module docstring).
    """
    if not 0.0 <= b <= length:
        raise ModelError(f"station: attachment point {b} ft is outside the beam 0..{length} ft")
    w0sq = K / m

    def g(w: float) -> float:
        num, den = _receptance_parts(b, w, EI, mu, length)
        return float(num * m * w0sq * w * w - (w0sq - w * w) * den)

    n_beam = n_modes + 2
    wb = free_free_omegas(EI, mu, length, n_beam)
    poles: list[float] = []
    roots: list[float] = []
    for r, w in enumerate(wb, start=1):
        phi = free_free_shape(np.array([b, 0.0]), length, r)  # |φ(0)| = 2 is the scale
        if abs(phi[0]) <= 1e-9 * abs(phi[1]):
            roots.append(float(w))  # node at b: mode unchanged, pole cancelled
        else:
            poles.append(float(w))
    poles.sort()
    distinct = [0.0]
    for p in poles:
        if p - distinct[-1] > 1e-12 * p:
            distinct.append(p)
    top = distinct[-1]
    # g also changes sign (simple zero) at each cancelled pole: split the intervals there
    # and keep the sub-interval with a sign change; exactly one per pole interval.
    for lo, hi in zip(distinct[:-1], distinct[1:]):
        cuts = [lo] + [c for c in roots if lo < c < hi] + [hi]
        found = 0
        for a0, c0 in zip(cuts[:-1], cuts[1:]):
            span = c0 - a0
            a, c = a0 + 1e-9 * span, c0 - 1e-9 * span
            ga, gc = g(a), g(c)
            if ga * gc < 0:
                roots.append(so.brentq(g, a, c, xtol=1e-14 * hi, rtol=1e-15, maxiter=300))
                found += 1
        if found != 1:
            raise RuntimeError(f"Equation 3: {found} roots in ({lo}, {hi}) rad/s")  # pragma: no cover
    out = np.sort([r for r in roots if r < top])
    return out[:n_modes]


# ---------------------------------------------------------------------------
# dynamic stiffness and Wittrick–Williams
# ---------------------------------------------------------------------------
def _series(x: np.ndarray, start: int, sign: float, scale: float, terms: int = 10) -> np.ndarray:
    """Σ_{n≥0} sign^n · scale^n · x^(4n+start)/(4n+start)!  (vectorised)."""
    out = np.zeros_like(x)
    for n in range(terms):
        p = 4 * n + start
        out = out + (sign * scale) ** n * x**p / math.factorial(p)
    return out


def _one_minus_cos_cosh(x: np.ndarray, terms: int = 10) -> np.ndarray:
    """1 − cos x·cosh x = −Σ_{n≥1} (−4)^n x^(4n)/(4n)! without cancellation (small x)."""
    out = np.zeros_like(x)
    for n in range(1, terms + 1):
        out = out - (-4.0) ** n * x ** (4 * n) / math.factorial(4 * n)
    return out


def _element_functions(lam: np.ndarray):
    """The six combinations of circular and hyperbolic functions, and δ = 1 − cos·cosh.

    All divided by cosh λ for λ ≥ 1 (no overflow), Taylor series for λ < 1 (no
    cancellation). Common positive factors cancel in every ratio used.
    Returns (cS+sC, sS, s+S, C−c, sC−cS, S−s, δ).
    """
    lam = np.asarray(lam, dtype=float)
    big = lam >= 1.0
    res = [np.empty_like(lam) for _ in range(7)]
    if big.any():
        x = lam[big]
        c, s, t, h = np.cos(x), np.sin(x), np.tanh(x), 1.0 / np.cosh(x)
        vals = (c * t + s, s * t, s * h + t, 1.0 - c * h, s - c * t, t - s * h, h - c)
        for r, v in zip(res, vals):
            r[big] = v
    small = ~big
    if small.any():
        x = lam[small]
        vals = (
            2.0 * _series(x, 1, -1.0, 4.0) / 1.0,  # cos sinh + sin cosh = Σ (−4)^n 2 x^(4n+1)/(4n+1)!
            2.0 * _series(x, 2, -1.0, 4.0),        # sin sinh
            2.0 * _series(x, 1, 1.0, 1.0),         # sin + sinh
            2.0 * _series(x, 2, 1.0, 1.0),         # cosh − cos
            4.0 * _series(x, 3, -1.0, 4.0),        # sin cosh − cos sinh
            2.0 * _series(x, 3, 1.0, 1.0),         # sinh − sin
            _one_minus_cos_cosh(x),                # 1 − cos cosh = −Σ_{n≥1} (−4)^n x^(4n)/(4n)!
        )
        for r, v in zip(res, vals):
            r[small] = v
    return tuple(res)


def element_dynamic_stiffness(EI: float, mu: float, L: np.ndarray | float, omega: float) -> np.ndarray:
    """Exact dynamic stiffness of EB beam elements [E, 4, 4] (or [4, 4] for scalar L).

    DOFs (w1, θ1, w2, θ2), θ = dw/dx; forces/moments in the same directions.
    Tends to the static stiffness EI/L³·[[12, 6L, −12, 6L], ...] as ω → 0.
    """
    scalar = np.ndim(L) == 0
    L = np.atleast_1d(np.asarray(L, dtype=float))
    k = float(wavenumber(omega, EI, mu))
    if k == 0.0:
        out = np.empty((L.size, 4, 4))
        for i, l in enumerate(L):
            out[i] = EI / l**3 * np.array([
                [12, 6 * l, -12, 6 * l], [6 * l, 4 * l * l, -6 * l, 2 * l * l],
                [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l * l, -6 * l, 4 * l * l]])
        return out[0] if scalar else out
    lam = k * L
    f1, f2, f3, f4, f5, f6, d = _element_functions(lam)
    e = EI / d
    d11 = e * k**3 * f1
    d12 = e * k**2 * f2
    d13 = -e * k**3 * f3
    d14 = e * k**2 * f4
    d22 = e * k * f5
    d24 = e * k * f6
    out = np.empty((L.size, 4, 4))
    out[:, 0] = np.stack([d11, d12, d13, d14], axis=1)
    out[:, 1] = np.stack([d12, d22, -d14, d24], axis=1)
    out[:, 2] = np.stack([d13, -d14, d11, -d12], axis=1)
    out[:, 3] = np.stack([d14, d24, -d12, d22], axis=1)
    return out[0] if scalar else out


def clamped_count(lam: np.ndarray | float) -> np.ndarray | int:
    """J0 of EB elements: clamped-clamped natural frequencies below λ = kL.

    j = i − (1 − (−1)^i·sgn(1 − cos λ·cosh λ))/2, i = ⌊λ/π⌋ (Wittrick & Williams).
    """
    lam_arr = np.atleast_1d(np.asarray(lam, dtype=float))
    i = np.floor(lam_arr / math.pi)
    d = _element_functions(lam_arr)[6]
    j = i - (1.0 - (-1.0) ** i * np.sign(d)) / 2.0
    j = j.astype(int)
    return int(j[0]) if np.ndim(lam) == 0 else j


@dataclass(frozen=True)
class Attachment:
    """A sprung mass on a continuous beam: position x (ft), mass m, spring K (ton/ft)."""

    x: float
    mass: float
    K: float


class _Mesh:
    """Nodes at the sample points, attachment points and the ends; sprung DOFs last."""

    def __init__(self, EI: float, mu: float, length: float, attachments: Sequence[Attachment],
                 sample_x: np.ndarray):
        self.EI, self.mu, self.length = EI, mu, length
        pts = np.concatenate([[0.0, length], sample_x, [a.x for a in attachments]])
        pts = np.sort(pts)
        tol = 1e-9 * length
        keep = [pts[0]]
        for p in pts[1:]:
            if p - keep[-1] > tol:
                keep.append(p)
        keep[-1] = length
        self.nodes = np.array(keep)
        self.L = np.diff(self.nodes)
        self.n_nodes = self.nodes.size
        self.attach_node = np.array([self.node_of(a.x) for a in attachments], dtype=int)
        self.sample_node = np.array([self.node_of(x) for x in sample_x], dtype=int)
        self.m = np.array([a.mass for a in attachments], dtype=float)
        self.K = np.array([a.K for a in attachments], dtype=float)
        self.size = 2 * self.n_nodes + len(attachments)
        e = np.arange(self.L.size)
        self.dofs = np.stack([2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3], axis=1)  # [E, 4]
        # congruence scaling (θ DOFs divided by a length) balances the matrix; it keeps the
        # inertia, so the Wittrick-Williams count is unchanged, but makes the
        # eigenvalues near zero far more accurate
        self.scale = np.ones(self.size)
        self.scale[1:2 * self.n_nodes:2] = 1.0 / float(np.mean(self.L))

    def node_of(self, x: float) -> int:
        i = int(np.argmin(np.abs(self.nodes - x)))
        if abs(self.nodes[i] - x) > 1e-9 * self.length:  # pragma: no cover
            raise ValueError(f"no node at {x}")
        return i

    def matrix(self, omega: float) -> np.ndarray:
        D = np.zeros((self.size, self.size))
        De = element_dynamic_stiffness(self.EI, self.mu, self.L, omega)
        rows = self.dofs[:, :, None]
        cols = self.dofs[:, None, :]
        np.add.at(D, (np.broadcast_to(rows, De.shape), np.broadcast_to(cols, De.shape)), De)
        if self.m.size:
            w = 2 * self.attach_node
            z = 2 * self.n_nodes + np.arange(self.m.size)
            np.add.at(D, (w, w), self.K)
            np.add.at(D, (w, z), -self.K)
            np.add.at(D, (z, w), -self.K)
            D[z, z] += self.K - omega**2 * self.m
        return D

    def scaled_matrix(self, omega: float) -> np.ndarray:
        """S·D(ω)·S with S = diag(1 for w and z, 1/(mean element length) for θ)."""
        return self.scale[:, None] * self.matrix(omega) * self.scale[None, :]

    def sprung_energy_fraction(self, omega: float, v: np.ndarray) -> float:
        """The sprung masses' share of the kinetic energy of the mode ``v`` at ``omega``.

        The kinetic energy's mass form is −∂D/∂(ω²) (for an element, ∫μw²dx exactly;
        for a sprung mass, m): a central difference in ω² with step 1e-4·ω², whose
        error (~1e-8 relative) is far below what the share is used for.
        """
        if not self.m.size:
            return 0.0
        h = 1e-4
        lo, hi = omega * math.sqrt(1.0 - h), omega * math.sqrt(1.0 + h)
        dD = (self.matrix(hi) - self.matrix(lo)) / (hi * hi - lo * lo)
        total = -float(v @ dD @ v)
        z = v[2 * self.n_nodes:]
        part = float(np.sum(self.m * z * z))
        return part / total if total > 0 else 0.0

    def count(self, omega: float) -> int:
        """Wittrick–Williams J(ω): natural frequencies below ω, rigid modes included."""
        if omega <= 0:
            return 0
        k = float(wavenumber(omega, self.EI, self.mu))
        j0 = int(np.sum(clamped_count(k * self.L)))
        ev = np.linalg.eigvalsh(self.scaled_matrix(omega))
        return j0 + int(np.count_nonzero(ev < 0))


def _bisect(mesh: _Mesh, target: int, hi: float) -> float:
    """Smallest ω with J(ω) ≥ target (ω in (0, hi], J(hi) ≥ target)."""
    lo = 0.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mesh.count(mid) >= target:
            hi = mid
        else:
            lo = mid
        if hi - lo <= 2e-15 * hi:
            break
    return 0.5 * (lo + hi)


def exact_modes(
    EI: float,
    mu: float,
    length: float,
    attachments: Sequence[Attachment] = (),
    *,
    n_modes: int | None = None,
    omega_max: float | None = None,
    sample_x: np.ndarray | None = None,
) -> list[Mode]:
    """Elastic modes of a uniform free-free EB beam with sprung masses (exact theory).

    Give ``n_modes`` (the first n elastic modes) and/or ``omega_max`` (rad/s; modes
    below it). Shapes are the beam displacement at ``sample_x`` (ft; default 21
    equally spaced points) and the sprung masses' displacements, normalised as in
    :mod:`analyzer.mechanics.modes`.
    """
    if n_modes is None and omega_max is None:
        raise ValueError("give n_modes or omega_max")
    for i, a in enumerate(attachments):
        if not 0.0 <= a.x <= length * (1 + 1e-12):
            raise ModelError(f"sprung_mass[{i}]: position {a.x} ft is outside the beam 0..{length} ft")
    if sample_x is None:
        sample_x = np.linspace(0.0, length, 21)
    sample_x = np.asarray(sample_x, dtype=float)
    if omega_max is not None and not (math.isfinite(omega_max) and omega_max > 0):
        raise ModelError(f"max_cpm: must be a positive finite number, got {omega_max * 60 / TWO_PI!r}")
    if n_modes is not None and n_modes > MAX_EXACT_MODES:
        raise ModelError(f"method exact: {n_modes:,} modes asked for; at most {MAX_EXACT_MODES:,} "
                         "(MAX_EXACT_MODES)")
    mesh = _Mesh(EI, mu, length, attachments, sample_x)
    if omega_max is not None:
        # free-free modes below ω: about β·l/π with β = (ω²μ/EI)^(1/4), and each sprung
        # mass adds at most one; checked before the count, which cannot be evaluated
        # at every ω (1e300 rad/s overflows)
        check_exact_band(EI, mu, length, len(attachments), omega_max)
        count = mesh.count(omega_max) - 2
        n = count if n_modes is None else min(n_modes, count)
        if n > MAX_EXACT_MODES:
            raise ModelError(_too_many(f"{n:,}", omega_max))
    else:
        n = int(n_modes)  # type: ignore[arg-type]
    modes: list[Mode] = []
    w0max = max([math.sqrt(a.K / a.mass) for a in attachments], default=0.0)
    # every bracket at once: root by root, free_free_omegas(r + 1) made n modes cost O(n²) roots
    beam_omegas = free_free_omegas(EI, mu, length, n + 1) if n > 0 else np.empty(0)
    for r in range(1, n + 1):
        target = r + 2
        hi = max(float(beam_omegas[r]), w0max) * 1.5
        while mesh.count(hi) < target:
            hi *= 2.0
        w = _bisect(mesh, target, hi)
        ev, vec = np.linalg.eigh(mesh.scaled_matrix(w))
        v = vec[:, int(np.argmin(np.abs(ev)))] * mesh.scale
        shape = v[2 * mesh.sample_node]
        sprung = v[2 * mesh.n_nodes:]
        modes.append(make_mode(w, shape, sprung, "exact",
                               sprung_energy_fraction=mesh.sprung_energy_fraction(w, v)))
    return modes


def check_exact_band(EI: float, mu: float, length: float, n_attachments: int, omega_max: float) -> None:
    """Refuse a band holding more than :data:`MAX_EXACT_MODES` modes, from the
    Euler–Bernoulli estimate β·l/π of the free-free modes below ``omega_max`` (rad/s),
    less the one each sprung mass may add: a lower bound of the count (shear and rotary
    inertia only lower the frequencies), checked before a count that 1e300 rad/s overflows."""
    beam_modes = length * math.sqrt(omega_max) * (mu / EI) ** 0.25 / math.pi
    if beam_modes - n_attachments - 2 > MAX_EXACT_MODES:
        shown = f"{beam_modes:,.0f}" if beam_modes < 1e9 else f"{beam_modes:.3g}"
        raise ModelError(_too_many(f"about {shown}", omega_max))


def _too_many(count: str, omega_max: float) -> str:
    return (f"max_cpm {omega_max * 60 / TWO_PI:g}: the exact method would list {count} modes below it; "
            f"it computes at most {MAX_EXACT_MODES:,} (MAX_EXACT_MODES): give a lower --max-cpm")


def exact_model_modes(model, max_cpm: float | None = None, n_modes: int | None = None) -> list[Mode]:
    """The ``exact`` method for a :class:`~analyzer.mechanics.model.Model`.

    Covers uniform Euler–Bernoulli beams (built by ``Beam.uniform`` without KAG or
    rotary inertia) with any sprung masses at the stations. Without ``max_cpm`` or
    ``n_modes`` it returns as many modes as the lumped model has (N − 1 + S).
    """
    beam = model.beam
    if not beam.is_uniform:
        raise ModelError(
            "method exact: covers uniform Euler-Bernoulli beams only (EI and mu); "
            "this beam is a station table (nonuniform) - use method lumped or analog"
        )
    if beam.has_shear:
        raise ModelError(
            "method exact: shear flexibility (Timoshenko beam) is not covered; "
            "use method lumped or analog"
        )
    if beam.rotary_inertia is not None:
        raise ModelError("method exact: rotary inertia is not covered; use method lumped or analog")
    if model.loss_factor:
        raise ModelError(
            f"method exact: damping.loss_factor = {model.loss_factor:g}: the continuous theory here is "
            "undamped and does not cover hysteretic damping; use method lumped or analog (complex modes: "
            "damped natural frequency, zeta, Q)")
    damped = [i for i, s in enumerate(model.sprung_masses) if s.damping is not None]
    if damped:
        raise ModelError(
            f"method exact: sprung_mass[{damped[0]}].damping: the continuous theory here is undamped "
            "and does not cover dampers; use method lumped or analog (complex modes: damped "
            "natural frequency, zeta, Q)")
    att = [Attachment(s.station * beam.dx, s.mass, s.K) for s in model.sprung_masses]
    if n_modes is None and max_cpm is None:
        n_modes = beam.sections - 1 + len(att)
    omega_max = None if max_cpm is None else max_cpm * TWO_PI / 60.0
    return exact_modes(beam.EI, beam.mu, beam.length, att, n_modes=n_modes, omega_max=omega_max,
                       sample_x=beam.x)
