"""The :class:`Mode` result type and the normalisation shared by every method.

Normalisation (the same for ``analog``, ``lumped`` and ``exact``), over every degree
of freedom a mode reports: the hull stations 0..N and the sprung masses.

- **amplitude**: the largest |value| over the stations *and* the sprung masses;
- **hull at rest**: when every station moves less than :data:`NODE_THRESHOLD` × the
  amplitude, the mode is the sprung masses' own (e.g. two identical sprung masses at
  one station swinging in antiphase at their f0): the hull's values are round-off, so
  ``shape`` is set to exact zeros, ``sprung`` is scaled to a largest |z| of 1 (first
  |z| > :data:`SIGN_THRESHOLD` positive) and ``nodes`` is ``None``;
- otherwise the shape is scaled so that the largest |y| over the stations is 1; the
  sprung masses' displacements get the same factor (so they may exceed 1);
- sign: the first station whose |y| exceeds :data:`SIGN_THRESHOLD` (after the
  scaling) is positive. For a free-free beam that is station 0 in practice (a free
  end always moves in an elastic mode); the threshold keeps round-off at a node
  from flipping the sign;
- nodes: sign changes along the stations, ignoring every station with
  |y| ≤ :data:`NODE_THRESHOLD` × the amplitude (over all degrees of freedom). The
  methods' mode shapes agree to about 1e-9 of the amplitude on well-conditioned beams
  and to 1e-7 on badly conditioned random ones, so a station below 1e-6 of the
  amplitude has a sign no method can be trusted with: it counts as at rest (a node on
  a station, or the decayed tail of a localised mode).

Energy share: ``sprung_energy_fraction`` is the sprung masses' share of the mode's
kinetic energy, Σ m_i|z_i|² / (Σ m_n|y_n|² + Σ J_k|θ_k|² + Σ m_i|z_i|²). Summed over all
modes (rigid-body ones included) each sprung mass's share is exactly 1 (completeness
of the mass-normalised modes, Σ_j φ_j φ_jᵀ = M⁻¹), so a sprung mass "adds" one
mode's worth of energy to the spectrum. A mode is marked ``added`` (the report's
Mode 3a: the sprung masses' own mode) when that share exceeds :data:`ADDED_FRACTION`
= 1/2: the sprung masses carry most of its kinetic energy. Where f0 coincides with a
beam frequency the energy is shared between the two modes of the split pair and
possibly neither is marked; the fraction itself is always reported.

Damped models (docs/theory.md §7.4): ``s`` is the mode's eigenvalue −σ + jω_d (1/s,
mechanical), ``omega`` the damped natural frequency ω_d, ``damping_ratio`` ζ = σ/|s|
and ``q`` = |s|/(2σ) = 1/(2ζ) (infinite for a mode the dampers do not move). The
shape is the real part of the complex mode vector rotated so that its largest entry
is real (:func:`real_mode_vector`); the energy share uses the moduli.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

SIGN_THRESHOLD = 1e-3
#: stations below this fraction of the mode's amplitude (all DOFs) count as at rest
NODE_THRESHOLD = 1e-6
#: a mode whose sprung masses hold more than this share of its kinetic energy is "added"
ADDED_FRACTION = 0.5
#: a damped mode with σ ≤ this × |s| is undamped (the circuit core's rule, UNDAMPED_RTOL)
UNDAMPED_RTOL = 1e-10


@dataclass(frozen=True, eq=False)
class Mode:
    """One natural mode of a beam with sprung masses.

    Attributes:
        omega: natural frequency, rad/s (mechanical): the undamped natural frequency
            of an undamped model, the damped natural frequency ω_d = Im s of a damped one.
        shape: displacement at stations 0..N [N+1], largest |y| = 1 (zeros when the
            hull is at rest).
        sprung: displacement of each sprung mass [S], same scale as ``shape``.
        nodes: number of sign changes of ``shape`` along the stations; ``None`` when
            the hull is at rest (a mode of the sprung masses alone).
        method: ``"analog"``, ``"lumped"`` or ``"exact"``.
        sprung_energy_fraction: the sprung masses' share of the kinetic energy, 0..1.
        s: eigenvalue −σ + jω_d (1/s) of a damped model's mode; ``None`` for an
            undamped model.
        error_estimate: estimated |error| of ``omega`` (rad/s) against the continuum
            limit (method ``"converged"``); ``None`` for the other methods.
    """

    omega: float
    shape: np.ndarray
    sprung: np.ndarray = field(default_factory=lambda: np.zeros(0))
    nodes: int | None = 0
    method: str = ""
    sprung_energy_fraction: float = 0.0
    s: complex | None = None
    error_estimate: float | None = None

    @property
    def hz(self) -> float:
        """Frequency in Hz."""
        return self.omega / (2.0 * math.pi)

    @property
    def cpm(self) -> float:
        """Frequency in cycles per minute."""
        return 60.0 * self.hz

    @property
    def error_estimate_cpm(self) -> float | None:
        """``error_estimate`` in cycles per minute (``None`` when there is none)."""
        return None if self.error_estimate is None else self.error_estimate * 60.0 / (2.0 * math.pi)

    @property
    def hull_at_rest(self) -> bool:
        """True for a mode of the sprung masses alone (the hull does not move)."""
        return self.nodes is None

    @property
    def added(self) -> bool:
        """The sprung masses hold more than :data:`ADDED_FRACTION` of the kinetic energy."""
        return self.sprung_energy_fraction > ADDED_FRACTION

    @property
    def amplitude(self) -> float:
        """Largest |value| over the stations and the sprung masses (the node-count scale)."""
        return _amplitude(self.shape, self.sprung)

    @property
    def damped(self) -> bool:
        """True when the mode comes from a model with dampers."""
        return self.s is not None

    @property
    def damping_ratio(self) -> float | None:
        """ζ = σ/|s| (0 for a mode the dampers do not move); ``None`` for an undamped model."""
        if self.s is None:
            return None
        s = complex(self.s)
        return 0.0 if -s.real <= UNDAMPED_RTOL * abs(s) else -s.real / abs(s)

    @property
    def q(self) -> float | None:
        """Quality factor |s|/(2σ) = 1/(2ζ) (``inf`` undamped); ``None`` for an undamped model."""
        zeta = self.damping_ratio
        if zeta is None:
            return None
        return math.inf if zeta == 0.0 else 0.5 / zeta

    @property
    def omega_undamped(self) -> float:
        """|s|, rad/s: the undamped natural frequency of a damped mode (``omega`` otherwise)."""
        return abs(complex(self.s)) if self.s is not None else self.omega

    def to_dict(self) -> dict:
        """Plain JSON-friendly form."""
        out = {
            "frequency_cpm": self.cpm,
            "frequency_hz": self.hz,
            "omega_rad_s": self.omega,
            "nodes": self.nodes,
            "hull_at_rest": self.hull_at_rest,
            "added": self.added,
            "sprung_energy_fraction": self.sprung_energy_fraction,
            "shape": [float(v) for v in self.shape],
            "sprung": [float(v) for v in self.sprung],
        }
        if self.error_estimate is not None:
            out["error_estimate_cpm"] = self.error_estimate_cpm
        if self.s is not None:
            q = self.q
            out.update(damping_ratio=self.damping_ratio, q=None if q == math.inf else q,
                       undamped_natural_frequency_cpm=self.omega_undamped * 60.0 / (2.0 * math.pi))
        return out


def _amplitude(shape: np.ndarray, sprung: np.ndarray | None = None) -> float:
    y = np.abs(np.asarray(shape, dtype=float))
    z = np.abs(np.asarray(sprung if sprung is not None else (), dtype=float))
    return float(max(y.max(initial=0.0), z.max(initial=0.0)))


def count_nodes(shape: np.ndarray, threshold: float = NODE_THRESHOLD, scale: float | None = None) -> int:
    """Sign changes along ``shape`` [N+1], ignoring |y| ≤ threshold·scale.

    ``scale`` is the mode's amplitude over every DOF (:attr:`Mode.amplitude`);
    default max|shape|.
    """
    y = np.asarray(shape, dtype=float)
    if scale is None:
        scale = float(np.max(np.abs(y))) if y.size else 0.0
    if scale == 0.0:
        return 0
    s = np.sign(y[np.abs(y) > threshold * scale])
    return int(np.count_nonzero(s[1:] != s[:-1]))


def hull_is_at_rest(shape: np.ndarray, sprung: np.ndarray | None = None) -> bool:
    """True when every station moves at most :data:`NODE_THRESHOLD` × the amplitude."""
    y = np.abs(np.asarray(shape, dtype=float))
    amp = _amplitude(shape, sprung)
    return amp > 0 and bool(np.all(y <= NODE_THRESHOLD * amp))


def normalise(shape: np.ndarray, sprung: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Scale a real mode with the rule of this module.

    ``shape`` [N+1] and ``sprung`` [S] are scaled by the same factor, max|shape| = 1;
    a mode whose hull is at rest (:func:`hull_is_at_rest`) returns zeros for the shape
    and the sprung displacements scaled to max|z| = 1.
    """
    y = np.asarray(shape, dtype=float)
    z = np.zeros(0) if sprung is None else np.asarray(sprung, dtype=float)
    amp = _amplitude(y, z)
    if amp == 0.0 or not math.isfinite(amp):
        return y.copy(), z.copy()
    if hull_is_at_rest(y, z):
        z = z / float(np.max(np.abs(z)))
        first = int(np.flatnonzero(np.abs(z) > SIGN_THRESHOLD)[0])
        return np.zeros_like(y), (-z if z[first] < 0 else z)
    peak = float(np.max(np.abs(y)))
    y = y / peak
    z = z / peak
    first = int(np.flatnonzero(np.abs(y) > SIGN_THRESHOLD)[0])
    if y[first] < 0:
        y, z = -y, -z
    return y, z


def kinetic_energy_fraction(station_masses: np.ndarray, shape: np.ndarray, sprung_masses: np.ndarray,
                            sprung: np.ndarray, rotary_energy: float = 0.0) -> float:
    """Σ m_i|z_i|² / (Σ m_n|y_n|² + rotary_energy + Σ m_i|z_i|²) (0 without sprung masses).

    ``station_masses`` [N+1] and ``shape`` [N+1], ``sprung_masses`` [S] and ``sprung``
    [S] (complex amplitudes allowed: moduli are used); ``rotary_energy`` = Σ J_k|θ_k|²
    on the same scale.
    """
    zs = float(np.sum(np.asarray(sprung_masses, dtype=float) * np.abs(np.asarray(sprung)) ** 2))
    ys = float(np.sum(np.asarray(station_masses, dtype=float) * np.abs(np.asarray(shape)) ** 2))
    total = ys + float(rotary_energy) + zs
    return zs / total if total > 0 else 0.0


def make_mode(omega: float, shape: np.ndarray, sprung: np.ndarray | None, method: str, *,
              sprung_energy_fraction: float = 0.0, s: complex | None = None,
              error_estimate: float | None = None) -> Mode:
    """A normalised :class:`Mode` from a raw real mode vector."""
    y, z = normalise(shape, sprung)
    at_rest = z.size > 0 and not np.any(y)
    nodes = None if at_rest else count_nodes(y, scale=_amplitude(y, z))
    return Mode(omega=float(omega), shape=y, sprung=z, nodes=nodes, method=method,
                sprung_energy_fraction=float(sprung_energy_fraction),
                s=None if s is None else complex(s),
                error_estimate=None if error_estimate is None else float(error_estimate))


def real_mode_vector(values: np.ndarray) -> np.ndarray:
    """Turn a complex mode vector (common phase) into a real one.

    The vector is rotated so that its largest entry is real and positive and the
    real part is returned; for a lossless system every entry then is real.
    """
    v = np.asarray(values)
    if not np.iscomplexobj(v):
        return v.astype(float)
    if v.size == 0:
        return np.zeros(0)
    i = int(np.argmax(np.abs(v)))
    if v[i] == 0:
        return np.zeros(v.shape)
    return (v * (abs(v[i]) / v[i])).real
