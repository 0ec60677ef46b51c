"""Point receptances y_p/F_p of a beam, from its electrical analog, and of sprung masses.

The report's Figures 2 and 13 find the natural frequencies of beam + sprung mass
graphically: the point receptance of the bare beam at the attachment station and
the receptance a sprung mass "needs" there, (ω0² − ω²)/(m·ω0²·ω²), intersect at the
natural frequencies of the combined system (Equation 3, docs/theory.md §5).

Receptance from the analog (mobility analogy, docs/theory.md §3–§4)
---------------------------------------------------------------
The compiled circuit (:mod:`analyzer.mechanics.compile`) has node voltage =
velocity (ft/s) and runs ν times faster than the beam. A mass m is a capacitor λ·m:
its current is I' = jω'·λm·v = jνω·λm·v = λν·(jωm·v) = λν·F. So every current is
λν times the corresponding force (ton), and a spring K, drawn as the inductor
1/(λν²K), has the voltage jω'·I'/(λν²K) = jω·F/K = v: consistent. Driving a
current I' (A) into a station node and reading its voltage V (V = ft/s) gives

    F = I'/(λν),   y = v/(jω) = V/(jω)   ⇒   y/F = λν·V / (jω·I')    (ft/ton)

with ω the *mechanical* angular frequency (rad/s), solved at ω' = νω. Sign
convention: a free mass has y/F = −1/(mω²) (negative, mass-like, at low frequency),
like :func:`analyzer.mechanics.exact.point_receptance`.

Checks (tests/test_receptance.py): the analog's receptance equals the lumped
model's (K − ω²M)⁻¹ at the station to ~1e-9 relative when α and β are the
derived ones; it approaches the continuous beam's closed form of docs/theory.md §5 as
the sections get finer.

Intersections
-------------
For ω > 0 the beam's point receptance R(ω) increases strictly between its poles
(Foster's reactance theorem for a conservative system), and the sprung masses'
required receptance S(ω) = 1/(ω²·Σ m_e) decreases strictly between its poles. So
h = R − S has exactly one root between consecutive singular points. The roots are
not searched for on the frequency grid (a pole and a root closer than one grid step
would be lost): :mod:`analyzer.mechanics.intersections` counts the natural
frequencies of beam + the station's sprung masses with an inertia count of the
lumped K − ω²M, isolates each in a bracket the count proves, and finds it there as a
root of h with the analog's R (Brent's method). Beam modes with a node at the
station are not poles of R (the drive cannot excite them); they are natural
frequencies of the combined system too, unchanged by the sprung mass, and are listed
separately; so are the modes of identical sprung masses swinging against each other
with the hull at rest. The grid only draws the curves. Dampers are ignored in the
sprung-mass curves (the undamped natural frequencies).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..errors import ModelError, SingularCircuitError
from .model import Model, SprungMass
from .modes import NODE_THRESHOLD

TWO_PI = 2.0 * math.pi
#: a bare-beam mode whose |shape| at the station is below this (max|shape| = 1) has a node there
#: (the node-count rule of :mod:`analyzer.mechanics.modes`)
NODE_TOLERANCE = NODE_THRESHOLD


def cpm_to_omega(cpm: float | np.ndarray) -> float | np.ndarray:
    """Cycles per minute → rad/s."""
    return np.asarray(cpm, dtype=float) * TWO_PI / 60.0


def omega_to_cpm(omega: float | np.ndarray) -> float | np.ndarray:
    """rad/s → cycles per minute."""
    return np.asarray(omega, dtype=float) * 60.0 / TWO_PI


def _check_station(model: Model, station: int) -> int:
    n = model.beam.sections
    if isinstance(station, bool) or not isinstance(station, (int, np.integer)):
        raise ModelError(f"station: must be an integer, got {station!r}")
    if not 0 <= station <= n:
        raise ModelError(f"station: {station} is out of range 0..{n}")
    return int(station)


def bare_model(model: Model) -> Model:
    """The model without its sprung masses (same beam, same scaling)."""
    return Model(f"{model.title} (bare beam)", model.beam, (), model.scaling)


def sprung_at(model: Model, station: int) -> tuple[SprungMass, ...]:
    """The model's sprung masses attached at ``station``."""
    return tuple(s for s in model.sprung_masses if s.station == station)


# ---------------------------------------------------------------------------
# the beam, from the analog
# ---------------------------------------------------------------------------
def receptance_from_voltage(voltage: complex | np.ndarray, omega: float | np.ndarray,
                            lam: float, nu: float, current: complex = 1.0) -> np.ndarray:
    """y/F (ft/ton) from the drive-point voltage V (V) of a current ``current`` (A).

    ``omega`` is the mechanical angular frequency (rad/s); λ, ν the scalings. See
    the module docstring: y/F = λν·V/(jω·I').
    """
    w = np.asarray(omega, dtype=float)
    return lam * nu * np.asarray(voltage) / (1j * w * current)


class AnalogReceptance:
    """Point receptance of a model's analog at one station, as a function of ω.

    The circuit is compiled with its 1 A drive at ``station`` and assembled once;
    each call solves it at ω' = ν·ω. The model is used as given (strip its sprung
    masses with :func:`bare_model` for the bare beam).
    """

    def __init__(self, model: Model, station: int):
        from ..analysis.mna import MnaSystem
        from .compile import compile_model

        self.model = model
        self.station = _check_station(model, station)
        self.compiled = compile_model(model, drive_station=self.station)
        self.system = MnaSystem.assemble(self.compiled.circuit)
        self.node = self.compiled.station_nodes[self.station]
        self._row = self.system.index(self.node)
        self._current = complex(self.compiled.circuit["Idrive"].phasor)
        self._b = np.asarray(self.system.b, dtype=complex)

    def voltage(self, omega: float | np.ndarray) -> np.ndarray:
        """Drive-point voltage (V) at mechanical ω (rad/s) [F] (complex).

        Solves the circuit's MNA system (G + jω'C)x = b at ω' = ν·ω, one sparse LU
        per point: single-threaded SuperLU stays fast where batched dense solves
        can slow down a hundredfold under BLAS thread oversubscription.
        """
        from scipy.sparse.linalg import splu

        w = np.atleast_1d(np.asarray(omega, dtype=float))
        we = self.model.scaling.nu * w
        G, C = self.system.G.tocsc(), self.system.C.tocsc()
        out = np.empty(w.size, dtype=complex)
        for k, wk in enumerate(we):
            try:
                x = splu((G + (1j * wk) * C).tocsc()).solve(self._b)
            except RuntimeError:  # "Factor is exactly singular": exactly on a resonance
                raise SingularCircuitError(f"the MNA matrix is singular at {wk / TWO_PI:.6g} Hz") from None
            out[k] = x[self._row]
        if not np.all(np.isfinite(out)):
            f = we[np.argmax(~np.isfinite(out))] / TWO_PI
            raise SingularCircuitError(f"the MNA matrix is singular at {f:.6g} Hz")
        return out

    def __call__(self, omega: float | np.ndarray) -> np.ndarray:
        """Complex receptance y/F (ft/ton) at mechanical ω (rad/s) [F]."""
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        sc = self.model.scaling
        return receptance_from_voltage(self.voltage(w), w, sc.lam, sc.nu, self._current)

    def real(self, omega: float) -> float:
        """Real receptance at one ω (lossless circuit: the imaginary part is round-off)."""
        return float(self(omega)[0].real)


def analog_point_receptance(model: Model, station: int, omega: float | np.ndarray) -> np.ndarray:
    """y/F (ft/ton) of ``model``'s analog at ``station`` for mechanical ω (rad/s) [F], complex."""
    return AnalogReceptance(model, station)(omega)


# ---------------------------------------------------------------------------
# the beam, independent references
# ---------------------------------------------------------------------------
def lumped_point_receptance(model: Model, station: int, omega: float | np.ndarray) -> np.ndarray:
    """y/F (ft/ton) of the lumped model, ((K − ω²M)⁻¹)_{pp}, at mechanical ω (rad/s) [F], real.

    Solves the full K − ω²M (massless rotations included, no condensation) in band
    form, O(N) per frequency (:func:`analyzer.mechanics.bandform.point_receptance`),
    with the model's sprung masses; dampers are ignored.
    """
    from .bandform import assemble_banded, point_receptance

    st = _check_station(model, station)
    system = assemble_banded(model.beam, model.sprung_masses)
    return point_receptance(system, st, omega)


def exact_point_receptance(model: Model, station: int, omega: float | np.ndarray) -> np.ndarray:
    """y/F (ft/ton) of the continuous uniform beam at the station's x [F].

    Equation 2 for a bending-only beam (:func:`analyzer.mechanics.exact.point_receptance`),
    the Timoshenko dynamic stiffness with shear and/or rotary inertia
    (:func:`analyzer.mechanics.continuous.point_receptance`). Uniform beams only
    (EI, μ given); sprung masses are ignored.
    """
    beam = model.beam
    st = _check_station(model, station)
    if not has_exact(model):
        raise ModelError("exact receptance: covers uniform beams (EI, mu, optional KAG and "
                         "rotary_inertia_per_length) only")
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    if not beam.has_shear and beam.rotary_inertia is None:
        from .exact import point_receptance

        return np.asarray(point_receptance(st * beam.dx, w, beam.EI, beam.mu, beam.length), dtype=float)
    from .continuous import point_receptance as timoshenko_receptance

    return timoshenko_receptance(timoshenko_beam(model), st * beam.dx, w)


def timoshenko_beam(model: Model):
    """The continuous beam (:class:`~analyzer.mechanics.timoshenko.TimoshenkoBeam`) of a
    uniform model's beam."""
    from .timoshenko import TimoshenkoBeam

    b = model.beam
    return TimoshenkoBeam(b.EI, b.mu, b.length, KAG=b.KAG, rotary_inertia=b.rotary_inertia_per_length or 0.0)


def has_exact(model: Model) -> bool:
    """True when continuous theory applies: a uniform beam (bending; optionally shear and
    rotary inertia, :mod:`analyzer.mechanics.timoshenko`)."""
    return model.beam.is_uniform


# ---------------------------------------------------------------------------
# sprung masses (Appendix A)
# ---------------------------------------------------------------------------
def sprung_receptance(s: SprungMass, omega: float | np.ndarray) -> np.ndarray:
    """(ω0² − ω²)/(m·ω0²·ω²) (ft/ton) at ω (rad/s): the beam receptance at which ``s`` resonates."""
    from .exact import sprung_receptance as _closed_form

    return np.asarray(_closed_form(omega, s.mass, s.K), dtype=float)


def effective_mass(s: SprungMass, omega: float | np.ndarray) -> np.ndarray:
    """m_e = m·ω0²/(ω0² − ω²) (ton-sec²/ft) at ω (rad/s); the force on the beam is m_e·ω²·y_p."""
    w0sq = s.K / s.mass
    w2 = np.asarray(omega, dtype=float) ** 2
    with np.errstate(divide="ignore"):
        return s.mass * w0sq / (w0sq - w2)


def combined_sprung_receptance(sprung: Sequence[SprungMass], omega: float | np.ndarray) -> np.ndarray:
    """1/(ω²·Σ m_e) (ft/ton): the receptance several sprung masses at one point need."""
    w = np.asarray(omega, dtype=float)
    total = sum(effective_mass(s, w) for s in sprung)
    with np.errstate(divide="ignore"):
        return 1.0 / (w * w * total)


def _sprung_poles(sprung: Sequence[SprungMass]) -> list[float]:
    """Zeros of Σ m_e(ω) (rad/s): poles of the combined required receptance."""
    from .intersections import sprung_poles

    return sprung_poles(sprung)


# ---------------------------------------------------------------------------
# curves and intersections
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class SprungCurve:
    """One sprung mass at the station: its required receptance and effective mass [F]."""

    sprung: SprungMass
    index: int  # position in the model's sprung_mass list
    receptance: np.ndarray  # ft/ton
    effective_mass: np.ndarray  # ton-sec²/ft

    @property
    def name(self) -> str:
        """The sprung mass's name, or ``sprung mass #i`` (1-based position in the model)."""
        return self.sprung.name or f"sprung mass #{self.index + 1}"

    @property
    def label(self) -> str:
        return f"{self.name}: m = {self.sprung.mass:.4g} ton-sec²/ft, $f_0$ = {self.sprung.f0_cpm:.4g} cpm"


@dataclass(frozen=True)
class ResponseCurves:
    """Everything the ``response`` command reports for one station.

    Arrays are over the frequency grid [F]. Frequencies in cpm; receptances in
    ft/ton; effective masses in ton-sec²/ft.

    Attributes:
        model: the full model; ``station``: the station driven.
        frequency_cpm: the grid (mechanical), cpm.
        beam: the bare beam's point receptance from the analog (real part).
        beam_imag_max: largest |imaginary part| of the analog's receptance (round-off).
        exact: the continuous beam's receptance (exact theory), or ``None`` when it does not apply.
        sprung: one :class:`SprungCurve` per sprung mass at the station.
        combined: 1/(ω²Σm_e) of all the station's sprung masses when there are
            several, else ``None``.
        poles_cpm: the bare beam's resonances seen at the station (poles of R).
        intersections_cpm: roots of R = S, the natural frequencies of beam + the
            station's sprung masses that the station moves in.
        intersections_receptance: R = S at each intersection, ft/ton.
        unchanged_cpm: bare-beam frequencies whose mode has a node at the station
            (from the lumped model): unchanged natural frequencies of the combined system.
        other_sprung: indices of sprung masses elsewhere (not part of the intersections).
        sprung_only_cpm: modes of the station's sprung masses alone, the hull at rest
            (identical f0 swinging against each other).
        count: the inertia count of natural frequencies of beam + the station's sprung
            masses up to the top of the grid: ``natural_cpm`` has exactly this many.
        damped_ignored: indices of station sprung masses whose damper is left out.
        added_cpm: the natural frequencies whose mode the sprung masses add (more than
            half its kinetic energy in them, the rule of :mod:`analyzer.mechanics.modes`).
    """

    model: Model
    station: int
    frequency_cpm: np.ndarray
    beam: np.ndarray
    beam_imag_max: float
    exact: np.ndarray | None
    sprung: tuple[SprungCurve, ...]
    combined: np.ndarray | None
    poles_cpm: np.ndarray
    intersections_cpm: np.ndarray
    intersections_receptance: np.ndarray
    unchanged_cpm: np.ndarray
    other_sprung: tuple[int, ...] = field(default=())
    sprung_only_cpm: np.ndarray = field(default_factory=lambda: np.zeros(0))
    count: int = 0
    damped_ignored: tuple[int, ...] = field(default=())
    added_cpm: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def required(self) -> np.ndarray | None:
        """The curve the beam receptance is intersected with [F], or ``None``."""
        if not self.sprung:
            return None
        return self.combined if self.combined is not None else self.sprung[0].receptance

    @property
    def natural_cpm(self) -> np.ndarray:
        """Every natural frequency of beam + station sprung masses: intersections ∪ unchanged ∪
        sprung-only (``count`` of them, by construction)."""
        return np.sort(np.concatenate([self.intersections_cpm, self.unchanged_cpm, self.sprung_only_cpm]))


def default_max_cpm(model: Model, modes: int = 6) -> float:
    """A frequency range showing ``modes`` bare-beam modes and every sprung f0, cpm."""
    from .banded import banded_modes
    from .solve import represented_beam

    lm = banded_modes(represented_beam(model), n_modes=modes)
    top = lm[-1].cpm
    f0 = max((s.f0_cpm for s in model.sprung_masses), default=0.0)
    return float(max(1.12 * top, 1.3 * f0))


def response_curves(model: Model, station: int, max_cpm: float | None = None,
                    points: int = 2000) -> ResponseCurves:
    """Bare-beam receptance (analog), sprung receptances, and their intersections.

    ``max_cpm``: top of the frequency grid (default :func:`default_max_cpm`); the
    grid has ``points`` values linear in cpm from max_cpm/points to max_cpm. The
    natural frequencies up to max_cpm do not depend on the grid: they are certified by
    an inertia count (:mod:`analyzer.mechanics.intersections`).
    """
    st = _check_station(model, station)
    if max_cpm is None:
        max_cpm = default_max_cpm(model)
    if not (math.isfinite(max_cpm) and max_cpm > 0):
        raise ModelError(f"max_cpm: must be a positive number, got {max_cpm!r}")
    if points < 10:
        raise ModelError(f"points: need at least 10, got {points}")
    bare = bare_model(model)
    rec = AnalogReceptance(bare, st)
    cpm = np.linspace(max_cpm / points, max_cpm, points)
    w = cpm_to_omega(cpm)
    r_complex = rec(w)
    r = r_complex.real
    imag_max = float(np.max(np.abs(r_complex.imag)))
    exact = exact_point_receptance(model, st, w) if has_exact(model) else None

    here = [(i, s) for i, s in enumerate(model.sprung_masses) if s.station == st]
    others = tuple(i for i, s in enumerate(model.sprung_masses) if s.station != st)
    curves = tuple(SprungCurve(s, i, sprung_receptance(s, w), effective_mass(s, w)) for i, s in here)
    combined = combined_sprung_receptance([s for _, s in here], w) if len(here) > 1 else None

    from .intersections import KIND_INTERSECTION, KIND_SPRUNG, KIND_UNCHANGED, analog_h, certify
    from .solve import represented_beam

    masses = [s for _, s in here]
    # the beam the analog represents (differs from model.beam when α, β are rounded)
    cert = certify(represented_beam(model), masses, st, float(w[-1]), analog_h(rec, masses) if here else None)
    freqs = cert.frequencies

    def pick(kind: str) -> np.ndarray:
        return np.array([f.omega for f in freqs if f.kind == kind])

    roots = pick(KIND_INTERSECTION)
    at_roots = np.array([float(combined_sprung_receptance(masses, x)) for x in roots])
    return ResponseCurves(
        model=model, station=st, frequency_cpm=cpm, beam=r, beam_imag_max=imag_max, exact=exact,
        sprung=curves, combined=combined, poles_cpm=np.asarray(omega_to_cpm(cert.bare_poles)),
        intersections_cpm=np.asarray(omega_to_cpm(roots)),
        intersections_receptance=at_roots,
        unchanged_cpm=np.asarray(omega_to_cpm(pick(KIND_UNCHANGED))), other_sprung=others,
        sprung_only_cpm=np.asarray(omega_to_cpm(pick(KIND_SPRUNG))), count=cert.count,
        damped_ignored=tuple(i for i, s in here if s.damping is not None),
        added_cpm=np.asarray(omega_to_cpm(np.array([f.omega for f in freqs if f.added]))),
    )
