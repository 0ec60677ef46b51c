"""The exact method: natural modes and point receptance of the continuous Timoshenko beam.

The beam, its exact element dynamic stiffness and the Wittrick–Williams count are
:mod:`analyzer.mechanics.timoshenko`. Here:

- Roots: counts isolate each natural frequency, then Brent's method on the
  eigenvalue of D that crosses zero (every eigenvalue of an exact dynamic
  stiffness decreases with ω) refines it to ~1e-14 relative. The two rigid-body
  modes are the first two counted and are left out.
- Mode shapes are the deflections at given points (the stations) and the sprung
  masses' displacements, normalised as in :mod:`analyzer.mechanics.modes`, with
  the sprung masses' share of the kinetic energy (−∂D/∂ω² is the mass form).
- :func:`point_receptance`: ((D(ω))⁻¹)_ww at a point of the bare beam.
- :func:`timoshenko_model_modes`: the ``exact`` method of a model (uniform beams,
  undamped sprung masses).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..errors import ModelError
from .modes import Mode, make_mode
from .timoshenko import Attachment, TimoshenkoBeam, _Mesh

TWO_PI = 2.0 * math.pi

#: a root is isolated when its bracket is below this relative width and still counts
#: more than one frequency: it is then a multiple root
MULTIPLE_RTOL = 1e-13
#: modes of the exact method of a model when neither max_cpm nor n_modes is given (at most)
DEFAULT_MODES = 50


def _crossing(mesh: _Mesh, lo: float, hi: float, index: int) -> float:
    """The root in (lo, hi) where eigenvalue ``index`` (ascending) of D crosses zero.

    The pieces are fixed (valid up to ``hi``), so every eigenvalue of D(ω) is a
    continuous decreasing function on [lo, hi]: Brent's method on it.
    """
    import scipy.optimize as so

    n_pieces = mesh.pieces(hi)

    def f(w: float) -> float:
        return float(np.linalg.eigvalsh(mesh.matrix(w, n_pieces))[index])

    flo, fhi = f(lo) if lo > 0 else math.inf, f(hi)
    if lo > 0 and not (flo >= 0.0 > fhi):  # rounding at the bracket ends: fall back to counts
        return _bisect(mesh, lo, hi, index + 1)
    if lo == 0:  # the two rigid-body eigenvalues of D tend to 0 with ω: start above them
        a = hi
        while a > 0:
            a *= 0.5
            if mesh.count(a, hi) <= index:
                break
        lo = a
        flo = f(lo)
        if not flo >= 0.0:
            return _bisect(mesh, lo, hi, index + 1)
    if flo == 0.0:
        return lo
    return so.brentq(f, lo, hi, xtol=1e-15 * hi, rtol=1e-15, maxiter=200)


def _bisect(mesh: _Mesh, lo: float, hi: float, target: int) -> float:
    """Smallest ω in (lo, hi] with J(ω) ≥ target, by bisection on the count."""
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mesh.count(mid, hi) >= target:
            hi = mid
        else:
            lo = mid
        if hi - lo <= 2e-15 * hi:
            break
    return 0.5 * (lo + hi)


def _isolate(mesh: _Mesh, lo: float, c_lo: int, hi: float, c_hi: int,
             want: int) -> list[tuple[float, float, int, int]]:
    """Brackets (a, b, J(a), J(b)) of the lowest ``want`` roots in (lo, hi], ascending.

    Splits by counts, lowest interval first, until each bracket holds one root (or a
    multiple one narrower than :data:`MULTIPLE_RTOL`); stops once ``want`` roots are
    bracketed.
    """
    import heapq

    heap = [(lo, c_lo, hi, c_hi)]
    out: list[tuple[float, float, int, int]] = []
    found = 0
    while heap and found < want:
        a, ca, b, cb = heapq.heappop(heap)
        if cb == ca:
            continue
        if cb - ca == 1 or (b - a) <= MULTIPLE_RTOL * b:
            out.append((a, b, ca, cb))
            found += cb - ca
            continue
        m = 0.5 * (a + b)
        cm = mesh.count(m, b)
        heapq.heappush(heap, (a, ca, m, cm))
        heapq.heappush(heap, (m, cm, b, cb))
    return out


def _null_vectors(mesh: _Mesh, omega: float, k: int) -> np.ndarray:
    """k vectors spanning the (numerical) null space of D̃(ω) [size, k] (ψ DOFs scaled).

    Inverse iteration with the banded LU of D̃(ω) (partial pivoting: backward stable
    even though D̃ is singular to rounding at a root), two passes from a fixed
    random block, orthonormalised (a multiple root gets a basis).
    """
    import scipy.linalg as sla

    ab, bw = mesh.banded(omega, mesh.pieces(omega))
    X = np.random.default_rng(20240613).standard_normal((ab.shape[1], k))
    for _ in range(2):
        with np.errstate(all="ignore"):
            try:
                X = sla.solve_banded((bw, bw), ab, X, check_finite=False)
            except np.linalg.LinAlgError:  # exactly singular (e.g. a zero block of twin sprung
                # masses at their f0): shift by a rounding-sized multiple of the identity, whose
                # inverse iteration converges to the same null space
                ab = ab.copy()
                ab[bw] += 1e-14 * float(np.max(np.abs(ab)))
                X = sla.solve_banded((bw, bw), ab, X, check_finite=False)
        X, _ = np.linalg.qr(X)
    return X


def _sample_shapes(mesh: _Mesh, V: np.ndarray, omega: float) -> tuple[np.ndarray, np.ndarray]:
    starts, base, z, _ = mesh.layout(mesh.pieces(omega))
    w = V[base[starts[mesh.sample_node]]]
    return w, V[z]


def point_receptance(beam: TimoshenkoBeam, x: float, omega: float | np.ndarray) -> np.ndarray:
    """Point receptance y/F (ft/ton) of the free-free beam at ``x`` (ft) for ω (rad/s) > 0 [F].

    ((D(ω))⁻¹)_ww at the node at x: the dynamic stiffness of the whole beam on a mesh
    with a node there, cut into pieces valid at ω (each solve banded, O(pieces)).
    Standard sign: negative (mass-like) at low frequency; ±inf exactly on a pole.
    Equals Equation 2 (:func:`analyzer.mechanics.exact.point_receptance`) without
    shear and rotary inertia.
    """
    import scipy.linalg as sla

    if not 0.0 <= x <= beam.length * (1 + 1e-12):
        raise ModelError(f"receptance: position {x} ft is outside the beam 0..{beam.length} ft")
    mesh = _Mesh(beam, (), np.array([float(x)]))
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    out = np.empty(w.size)
    scale = beam.EI / mesh.h_ref**3  # D̃ = D/scale with ψ·h_ref: (D⁻¹)_ww = (D̃⁻¹)_ww/scale
    for i, wi in enumerate(w):
        if not wi > 0:
            raise ModelError(f"receptance: frequency must be positive, got {wi!r} rad/s")
        n_pieces = mesh.pieces(wi)
        starts, base, _, size = mesh.layout(n_pieces)
        p = int(base[starts[mesh.sample_node[0]]])
        ab, bw = mesh.banded(wi, n_pieces)
        e = np.zeros(size)
        e[p] = 1.0
        try:
            out[i] = sla.solve_banded((bw, bw), ab, e, check_finite=False)[p] / scale
        except np.linalg.LinAlgError:  # exactly on a natural frequency
            out[i] = math.inf
    return out


def timoshenko_modes(
    beam: TimoshenkoBeam,
    attachments: Sequence[Attachment] = (),
    *,
    n_modes: int | None = None,
    omega_max: float | None = None,
    sample_x: np.ndarray | None = None,
) -> list[Mode]:
    """Elastic modes of the free-free Timoshenko beam with sprung masses (exact theory).

    Give ``n_modes`` (the first n elastic modes) and/or ``omega_max`` (rad/s; every
    mode below it, counted by Wittrick–Williams). Shapes are the deflection w at
    ``sample_x`` (ft; default 21 equally spaced points) and the sprung masses'
    displacements, normalised as in :mod:`analyzer.mechanics.modes`; a multiple
    frequency gets an orthonormal basis of its modes.
    """
    if n_modes is None and omega_max is None:
        raise ValueError("give n_modes or omega_max")
    length = beam.length
    for i, a in enumerate(attachments):
        if not 0.0 <= a.x <= length * (1 + 1e-12):
            raise ModelError(f"sprung_mass[{i}]: position {a.x} ft is outside the beam 0..{length} ft")
        if not (a.mass > 0 and a.K > 0 and math.isfinite(a.mass) and math.isfinite(a.K)):
            raise ModelError(f"sprung_mass[{i}]: mass and K must be positive numbers")
    if sample_x is None:
        sample_x = np.linspace(0.0, length, 21)
    sample_x = np.asarray(sample_x, dtype=float)
    from .exact import MAX_EXACT_MODES, _too_many, check_exact_band

    if n_modes is not None and n_modes > MAX_EXACT_MODES:
        raise ModelError(f"method exact: {n_modes:,} modes asked for; at most {MAX_EXACT_MODES:,} "
                         "(MAX_EXACT_MODES)")
    count_mesh = _Mesh(beam, attachments, np.zeros(0))
    if omega_max is not None:
        top = float(omega_max)
        check_exact_band(beam.EI, beam.mu, length, len(attachments), top)
        c_top = count_mesh.count(top)
        n = c_top - 2 if n_modes is None else min(int(n_modes), c_top - 2)
        if n > MAX_EXACT_MODES:
            raise ModelError(_too_many(f"{n:,}", top))
        if n_modes is not None and n < c_top - 2:  # fewer wanted: a tighter top
            top = _bisect(count_mesh, 0.0, top, n + 3)
            c_top = count_mesh.count(top)
    else:
        n = int(n_modes)  # type: ignore[arg-type]
        # Euler-Bernoulli frequencies are upper bounds of the bare Timoshenko ones
        from .exact import free_free_omegas

        w0max = max([math.sqrt(a.K / a.mass) for a in attachments], default=0.0)
        top = max(float(free_free_omegas(beam.EI, beam.mu, length, n + 1)[-1]), w0max) * 1.5
        c_top = count_mesh.count(top)
        while c_top < n + 2:
            top *= 2.0
            c_top = count_mesh.count(top)
    if n <= 0:
        return []
    brackets = _isolate(count_mesh, 0.0, 2, top, c_top, n)
    shape_mesh = _Mesh(beam, attachments, sample_x)
    modes: list[Mode] = []
    for a, b, ca, cb in brackets:
        if cb - ca == 1:
            w = _crossing(count_mesh, a, b, ca)
        else:
            w = 0.5 * (a + b)
        V = _null_vectors(shape_mesh, w, cb - ca)
        shapes, sprung = _sample_shapes(shape_mesh, V, w)
        frac = shape_mesh.sprung_energy_fractions(w, V)
        for j in range(cb - ca):
            modes.append(make_mode(w, shapes[:, j], sprung[:, j], "exact", sprung_energy_fraction=frac[j]))
    modes.sort(key=lambda m: m.omega)
    return modes[:n]


def timoshenko_model_modes(model, max_cpm: float | None = None, n_modes: int | None = None) -> list[Mode]:
    """The ``exact`` method for a :class:`~analyzer.mechanics.model.Model` (Timoshenko).

    Covers uniform beams built by ``Beam.uniform`` — bending, and optionally shear
    (KAG) and rotary inertia (ρI) — with any undamped sprung masses at the stations.
    Without ``max_cpm`` or ``n_modes`` it returns as many modes as the lumped model
    has (one per massive degree of freedom, less the two rigid-body modes), at most
    :data:`DEFAULT_MODES` (an :class:`~analyzer.errors.AnalyzerWarning` says so).
    """
    beam = model.beam
    if not beam.is_uniform:
        raise ModelError(
            "method exact: covers uniform beams only (EI, mu, optional KAG and "
            "rotary_inertia_per_length); this beam is a station table (nonuniform) - "
            "use method converged for its continuum limit with error estimates, or lumped or analog"
        )
    if beam.has_shear and beam.KAG is None:  # pragma: no cover - Beam.uniform sets both
        raise ModelError("method exact: the beam has shear flexibility but no KAG")
    if beam.rotary_inertia is not None and beam.rotary_inertia_per_length is None:  # pragma: no cover
        raise ModelError("method exact: the beam has rotary inertia but no rotary_inertia_per_length")
    if getattr(model, "loss_factor", 0.0):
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
    tb = TimoshenkoBeam(beam.EI, beam.mu, beam.length, KAG=beam.KAG,
                        rotary_inertia=beam.rotary_inertia_per_length or 0.0)
    att = [Attachment(s.station * beam.dx, s.mass, s.K) for s in model.sprung_masses]
    if n_modes is None and max_cpm is None:
        massive = beam.sections + 1 + (beam.sections if beam.has_shear and beam.has_rotary_inertia else 0)
        n_modes = massive + len(att) - 2
        if n_modes > DEFAULT_MODES:  # the count meshes grow with the mode number: a band is the way
            import warnings

            from ..errors import AnalyzerWarning

            warnings.warn(AnalyzerWarning(
                f"method exact: the first {DEFAULT_MODES} modes (the {beam.sections}-section lumped model has "
                f"{n_modes}); give --max-cpm for a band"), stacklevel=3)
            n_modes = DEFAULT_MODES
    omega_max = None if max_cpm is None else max_cpm * TWO_PI / 60.0
    return timoshenko_modes(tb, att, n_modes=n_modes, omega_max=omega_max, sample_x=beam.x)
