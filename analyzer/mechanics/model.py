"""Plain data of a mechanical model: beam, sprung masses, scaling.

Units are the TMB report's: tons (force), feet, seconds. Masses are in
ton-sec²/ft, flexibilities in (ton-ft)⁻¹ (bending, Δx/EI) and ft/ton (shear,
Δx/KAG), spring constants in ton/ft, dampers in ton-sec/ft, rotary inertias in
ton-ft-sec², frequencies in rad/s unless a name says ``hz`` or ``cpm``.

Stations are numbered n = 0..N, segments k = 0..N-1 (segment k lies between
stations k and k+1). Every check raises :class:`~analyzer.errors.ModelError`
whose message starts with the name of the offending field.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import AnalyzerWarning, ModelError
from .stations import StationTable, read_station_table  # noqa: F401  (re-exported: the public names)

#: name of the station table shipped with the package (analyzer/data/<name>.csv)
GOPHER_MARINER_DATA = "gopher_mariner_nonuniform"

#: GOPHER MARINER midship section (docs/theory.md §6)
GOPHER_LENGTH = 525.0  # ft
GOPHER_EI = 1.50e10  # ton-ft²
GOPHER_MU = 3.49  # ton-sec²/ft²
GOPHER_SECTIONS = 20

#: relative mismatch of a given α or β against τ²/(λν²), 1/(λν²) below which they count as
#: equal (round-off of the value as typed); anything larger warns (a ScalingWarning)
SCALING_TOLERANCE = 1e-12

TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------------------
# small validation helpers
# ---------------------------------------------------------------------------
def _station(value) -> int:
    """A station number: an integer >= 0 (a bool is not one)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ModelError(f"station: must be an integer, got {value!r}")
    if value < 0:
        raise ModelError(f"station: must be >= 0, got {value}")
    return int(value)


def _positive_scalar(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ModelError(f"{name}: must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise ModelError(f"{name}: must be a positive number, got {value!r}")
    return v


def _array(name: str, values: object, length: int | None, *, allow_zero: bool = False) -> np.ndarray:
    """A 1-D float array of positive (or non-negative) finite values."""
    if isinstance(values, (str, bytes)):
        raise ModelError(f"{name}: must be a list of numbers, got {values!r}")
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{name}: must be a list of numbers") from None
    if arr.ndim != 1:
        raise ModelError(f"{name}: must be a flat list of numbers")
    if length is not None and arr.size != length:
        raise ModelError(f"{name}: must have {length} values, got {arr.size}")
    bad = ~np.isfinite(arr) | ((arr < 0) if allow_zero else (arr <= 0))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        what = "non-negative" if allow_zero else "positive"
        raise ModelError(f"{name}: values must be {what}, got {float(arr[i])!r} at index {i}")
    arr.setflags(write=False)
    return arr


# ---------------------------------------------------------------------------
# beam
# ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Beam:
    """A lumped free-free beam of N sections (docs/theory.md §2).

    Attributes (shapes in brackets):
        masses: station masses m_0..m_N [N+1], ton-sec²/ft.
        bending_flexibility: Δx/EI at the interior stations 1..N-1 [N-1], (ton-ft)⁻¹.
        shear_flexibility: Δx/KAG of segments 0..N-1 [N], ft/ton; ``None`` for a
            bending-only (Euler–Bernoulli) beam.
        rotary_inertia: J_k of segments 0..N-1 [N], ton-ft-sec²; ``None`` if neglected.
        dx: station spacing Δx, ft.
        EI, mu, KAG, rotary_inertia_per_length: the continuous description of a
            uniform beam (ton-ft², ton-sec²/ft², ton, ton-sec²); ``None`` for a
            station table. Only the ``exact`` method uses them.
        source: where a station table came from (file or data name), informative.
    """

    masses: np.ndarray
    bending_flexibility: np.ndarray
    dx: float
    shear_flexibility: np.ndarray | None = None
    rotary_inertia: np.ndarray | None = None
    EI: float | None = None
    mu: float | None = None
    KAG: float | None = None
    rotary_inertia_per_length: float | None = None
    source: str | None = None

    def __post_init__(self) -> None:
        masses = _array("masses", self.masses, None)
        n = masses.size - 1
        if n < 2:
            raise ModelError(f"masses: a beam needs at least 2 sections (3 stations), got {masses.size} values")
        object.__setattr__(self, "masses", masses)
        object.__setattr__(self, "dx", _positive_scalar("dx", self.dx))
        object.__setattr__(
            self, "bending_flexibility",
            _array(f"bending_flexibility (stations 1..{n - 1})", self.bending_flexibility, n - 1),
        )
        if self.shear_flexibility is not None:
            object.__setattr__(
                self, "shear_flexibility",
                _array(f"shear_flexibility (segments 0..{n - 1})", self.shear_flexibility, n),
            )
        if self.rotary_inertia is not None:
            object.__setattr__(
                self, "rotary_inertia",
                _array(f"rotary_inertia (segments 0..{n - 1})", self.rotary_inertia, n, allow_zero=True),
            )
        for name in ("EI", "mu", "KAG", "rotary_inertia_per_length"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _positive_scalar(name, v))

    # ---- derived -----------------------------------------------------------
    @property
    def sections(self) -> int:
        """Number of segments N."""
        return self.masses.size - 1

    @property
    def length(self) -> float:
        """Beam length N·Δx, ft."""
        return self.sections * self.dx

    @property
    def x(self) -> np.ndarray:
        """Station positions 0, Δx, ..., l [N+1], ft."""
        return np.arange(self.sections + 1) * self.dx

    @property
    def has_shear(self) -> bool:
        return self.shear_flexibility is not None

    @property
    def has_rotary_inertia(self) -> bool:
        return self.rotary_inertia is not None and bool(np.any(self.rotary_inertia > 0))

    @property
    def is_uniform(self) -> bool:
        """True when the beam carries a continuous uniform description (EI, μ)."""
        return self.EI is not None and self.mu is not None

    @property
    def total_mass(self) -> float:
        return float(self.masses.sum())

    # ---- constructors ------------------------------------------------------
    @classmethod
    def uniform(
        cls,
        length: float,
        EI: float,
        mu: float,
        sections: int = GOPHER_SECTIONS,
        KAG: float | None = None,
        rotary_inertia_per_length: float | None = None,
    ) -> "Beam":
        """A uniform beam lumped as the report did.

        μΔx at the interior stations, μΔx/2 at the two ends, Δx/EI at the interior
        stations, Δx/KAG per segment when ``KAG`` (ton) is given, and J_k = ρI·Δx
        per segment when ``rotary_inertia_per_length`` ρI (ton-sec², i.e. μ·r²) is given.
        """
        if isinstance(sections, bool) or not isinstance(sections, (int, np.integer)):
            raise ModelError(f"sections: must be an integer, got {sections!r}")
        if sections < 2:
            raise ModelError(f"sections: must be at least 2, got {sections}")
        length = _positive_scalar("length", length)
        EI = _positive_scalar("EI", EI)
        mu = _positive_scalar("mu", mu)
        n = int(sections)
        dx = length / n
        masses = np.full(n + 1, mu * dx)
        masses[[0, -1]] = mu * dx / 2
        shear = None
        if KAG is not None:
            KAG = _positive_scalar("KAG", KAG)
            shear = np.full(n, dx / KAG)
        rot = None
        if rotary_inertia_per_length is not None:
            rotary_inertia_per_length = _positive_scalar("rotary_inertia_per_length", rotary_inertia_per_length)
            rot = np.full(n, rotary_inertia_per_length * dx)
        return cls(
            masses=masses, bending_flexibility=np.full(n - 1, dx / EI), dx=dx,
            shear_flexibility=shear, rotary_inertia=rot, EI=EI, mu=mu, KAG=KAG,
            rotary_inertia_per_length=rotary_inertia_per_length,
        )

    @classmethod
    def from_table(
        cls,
        masses: Sequence[float],
        bending_flexibility: Sequence[float],
        shear_flexibility: Sequence[float] | None = None,
        rotary_inertia: Sequence[float] | None = None,
        *,
        dx: float | None = None,
        length: float | None = None,
        source: str | None = None,
    ) -> "Beam":
        """A beam from its station table; give the spacing ``dx`` or the ``length`` (ft).

        ``masses`` has N+1 values, ``bending_flexibility`` N-1 (stations 1..N-1),
        ``shear_flexibility`` and ``rotary_inertia`` N (segments 0..N-1).
        """
        m = _array("masses", masses, None)
        n = m.size - 1
        if dx is None and length is None:
            raise ModelError("length: give the beam length or the station spacing dx")
        if length is not None:
            length = _positive_scalar("length", length)
            if n < 1:
                raise ModelError(f"masses: a beam needs at least 2 sections (3 stations), got {m.size} values")
            spacing = length / n
            if dx is not None:
                dx = _positive_scalar("dx", dx)
                if abs(dx - spacing) > 1e-9 * spacing:
                    raise ModelError(
                        f"dx: {dx} ft disagrees with length/sections = {length}/{n} = {spacing} ft"
                    )
            dx = spacing
        return cls(
            masses=m, bending_flexibility=bending_flexibility, dx=dx,  # type: ignore[arg-type]
            shear_flexibility=shear_flexibility, rotary_inertia=rotary_inertia,  # type: ignore[arg-type]
            source=source,
        )


# ---------------------------------------------------------------------------
# station tables (CSV): read by analyzer.mechanics.stations
# ---------------------------------------------------------------------------
def beam_from_station_table(table: StationTable, *, shear: bool = True, dx: float | None = None,
                            length: float | None = None) -> Beam:
    """A :class:`Beam` from a :class:`StationTable` (``shear=False`` drops shear).

    The table's ``rotary_inertia`` column, when it has one, becomes the beam's.
    """
    if dx is None and length is None:
        dx = table.dx
    return Beam.from_table(
        table.masses, table.bending_flexibility,
        table.shear_flexibility if shear else None, table.rotary_inertia,
        dx=dx, length=length, source=table.source,
    )


def gopher_mariner_uniform(sections: int = GOPHER_SECTIONS) -> Beam:
    """The uniform midship-section GOPHER MARINER beam (bending only), docs/theory.md §6."""
    return Beam.uniform(GOPHER_LENGTH, GOPHER_EI, GOPHER_MU, sections)


def gopher_mariner_nonuniform(shear: bool = True) -> Beam:
    """The nonuniform light-load GOPHER MARINER beam of 20 sections (bending + shear)."""
    return beam_from_station_table(read_station_table(GOPHER_MARINER_DATA), shear=shear,
                                   length=GOPHER_LENGTH)


# ---------------------------------------------------------------------------
# sprung masses
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class SprungMass:
    """A mass on a spring (and optional damper) attached at a beam station.

    Attributes:
        station: attachment station n (0..N).
        mass: m, ton-sec²/ft.
        K: spring constant, ton/ft.
        damping: damper constant c in parallel with the spring, ton-sec/ft, or ``None``.
        name: optional label.
    """

    station: int
    mass: float
    K: float
    damping: float | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "station", _station(self.station))
        object.__setattr__(self, "mass", _positive_scalar("mass", self.mass))
        object.__setattr__(self, "K", _positive_scalar("K", self.K))
        if self.damping is not None:
            object.__setattr__(self, "damping", _positive_scalar("damping", self.damping))

    @property
    def omega0(self) -> float:
        """Natural frequency sqrt(K/m) with the attachment point held, rad/s."""
        return math.sqrt(self.K / self.mass)

    @property
    def f0_hz(self) -> float:
        return self.omega0 / TWO_PI

    @property
    def f0_cpm(self) -> float:
        return 60.0 * self.f0_hz

    @classmethod
    def from_spec(
        cls,
        station: int,
        *,
        beam: Beam | None = None,
        mass: float | None = None,
        fraction: float | None = None,
        K: float | None = None,
        omega0: float | None = None,
        f0_cpm: float | None = None,
        f0_hz: float | None = None,
        damping: float | None = None,
        name: str | None = None,
    ) -> "SprungMass":
        """Build from exactly one of ``mass`` / ``fraction`` (of the station's mass in
        ``beam``) and exactly one of ``K`` (ton/ft) / ``omega0`` (rad/s) / ``f0_cpm`` / ``f0_hz``.
        """
        given = [k for k, v in (("mass", mass), ("fraction", fraction)) if v is not None]
        if len(given) != 1:
            raise ModelError(
                "mass: give exactly one of 'mass' and 'fraction'"
                + (" (got both)" if len(given) == 2 else "")
            )
        if fraction is not None:
            frac = _positive_scalar("fraction", fraction)
            if beam is None:
                raise ModelError("fraction: needs the beam to know the station's mass")
            if isinstance(station, bool) or not isinstance(station, (int, np.integer)):
                raise ModelError(f"station: must be an integer, got {station!r}")
            if not 0 <= station <= beam.sections:
                raise ModelError(f"station: {station} is out of range 0..{beam.sections}")
            m = frac * float(beam.masses[station])
        else:
            m = _positive_scalar("mass", mass)
        stiff = [(k, v) for k, v in (("K", K), ("omega0", omega0), ("f0_cpm", f0_cpm), ("f0_hz", f0_hz))
                 if v is not None]
        if len(stiff) != 1:
            names = ", ".join(k for k, _ in stiff) if stiff else "none"
            raise ModelError(f"K: give exactly one of 'K', 'omega0', 'f0_cpm', 'f0_hz' (got {names})")
        key, value = stiff[0]
        v = _positive_scalar(key, value)
        w0 = {"K": None, "omega0": v, "f0_cpm": v * TWO_PI / 60.0, "f0_hz": v * TWO_PI}[key]
        k_spring = v if w0 is None else w0 * w0 * m
        if not (math.isfinite(k_spring) and k_spring > 0):  # over/underflow of omega0²·m
            raise ModelError(f"{key}: {value!r} with mass {m!r} gives the spring K = omega0^2*m = "
                             f"{k_spring!r} ton/ft, not a positive finite number")
        return cls(station=station, mass=m, K=k_spring, damping=damping, name=name)


# ---------------------------------------------------------------------------
# scaling
# ---------------------------------------------------------------------------
class ScalingWarning(AnalyzerWarning):
    """A given α or β differs from τ²/(λν²) or 1/(λν²): the analog represents another beam."""


class DampingWarning(AnalyzerWarning):
    """Dampers that a result leaves out or cannot show (heavily damped modes, undamped methods)."""


@dataclass(frozen=True)
class Scaling:
    """Mechanical → electrical scalings (docs/theory.md §4).

    lam λ: farad per ton-sec²/ft (m' = λm); nu ν: frequency scale (ω' = νω);
    tau τ: length scale, ft (transformer ratio Δx/τ); alpha α = τ²/(λν²): henry per
    (ton-ft)⁻¹ of bending flexibility; beta β = 1/(λν²): henry per ft/ton of shear
    flexibility. α and β are derived when not given; given ones are kept (the
    circuit uses them, as the analyzer's operators did), and a :class:`ScalingWarning`
    says so whenever they differ from the derived values (beyond round-off, 1e-12).
    """

    lam: float
    nu: float
    tau: float
    alpha: float | None = None
    beta: float | None = None

    def __post_init__(self) -> None:
        for name, label in (("lam", "lambda"), ("nu", "nu"), ("tau", "tau")):
            object.__setattr__(self, name, _positive_scalar(label, getattr(self, name)))
        for name, derived in (("alpha", self.alpha_derived), ("beta", self.beta_derived)):
            if not (math.isfinite(derived) and derived > 0):
                formula = "tau^2/(lambda*nu^2)" if name == "alpha" else "1/(lambda*nu^2)"
                given = {"lambda": self.lam, "nu": self.nu, "tau": self.tau}
                key = max(given, key=lambda k: abs(math.log10(given[k])))  # the most extreme one
                raise ModelError(f"{key}: lambda = {self.lam!r}, nu = {self.nu!r}, tau = {self.tau!r} give "
                                 f"{name} = {formula} = {derived!r}, not a positive finite number")
        for name, derived in (("alpha", self.alpha_derived), ("beta", self.beta_derived)):
            given = getattr(self, name)
            if given is None:
                object.__setattr__(self, name, derived)
                continue
            given = _positive_scalar(name, given)
            object.__setattr__(self, name, given)
            rel = abs(given - derived) / derived
            if rel > SCALING_TOLERANCE:
                formula = "tau^2/(lambda*nu^2)" if name == "alpha" else "1/(lambda*nu^2)"
                what = "bending" if name == "alpha" else "shear"
                warnings.warn(
                    f"{name}: {given:.6g} differs from {formula} = {derived:.6g} by "
                    f"{100 * (given - derived) / derived:+.3g} %; the analog then represents a beam whose "
                    f"{what} flexibilities are scaled by {given / derived:.6g} (lumped and exact solve the "
                    f"beam as given)",
                    ScalingWarning, stacklevel=3,
                )

    @property
    def alpha_derived(self) -> float:
        # plain products: float ** raises OverflowError where * gives inf
        with np.errstate(over="ignore", divide="ignore"):
            return float(np.float64(self.tau) * self.tau / (np.float64(self.lam) * self.nu * self.nu))

    @property
    def beta_derived(self) -> float:
        with np.errstate(over="ignore", divide="ignore"):
            return float(1.0 / (np.float64(self.lam) * self.nu * self.nu))

    @property
    def is_consistent(self) -> bool:
        """α and β equal their derived values (to 1e-12): the analog is exact."""
        return (abs(self.alpha - self.alpha_derived) <= SCALING_TOLERANCE * self.alpha_derived
                and abs(self.beta - self.beta_derived) <= SCALING_TOLERANCE * self.beta_derived)

    @classmethod
    def report(cls, tau: float = 26.25) -> "Scaling":
        """The report's λ = 2e-9, ν = 100 and τ (α, β derived)."""
        return cls(2e-9, 100.0, tau)


# ---------------------------------------------------------------------------
# forces (forced vibration)
# ---------------------------------------------------------------------------
#: the force laws of a :class:`Force`
FORCE_LAWS = ("constant", "unbalance")


@dataclass(frozen=True)
class Force:
    """A harmonic vertical force at a beam station, F(ω)·e^{jωt}.

    Attributes:
        station: where it acts, 0..N.
        amplitude: |F| in tons, for ``law = "constant"`` (the same at every frequency).
        phase_deg: its phase, degrees (F = |F|·e^{j·phase}).
        law: ``"constant"`` or ``"unbalance"``: a rotating unbalance (a vibration
            generator, an unbalanced shaft) whose force is m·r·ω².
        unbalance: m·r in ton-sec² (mass ton-sec²/ft × radius ft), for ``law = "unbalance"``.

    Positive forces point up, like the displacements (docs/theory.md §2.1, F_n in (2.4)).
    """

    station: int
    amplitude: float | None = None
    phase_deg: float = 0.0
    law: str = "constant"
    unbalance: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "station", _station(self.station))
        if self.law not in FORCE_LAWS:
            from .stations import did_you_mean

            raise ModelError(f"law: unknown law {self.law!r}{did_you_mean(str(self.law), set(FORCE_LAWS))}; "
                             f"the laws are {', '.join(FORCE_LAWS)}")
        if isinstance(self.phase_deg, bool) or not isinstance(self.phase_deg, (int, float, np.integer, np.floating)) \
                or not math.isfinite(float(self.phase_deg)):
            raise ModelError(f"phase_deg: must be a finite number of degrees, got {self.phase_deg!r}")
        object.__setattr__(self, "phase_deg", float(self.phase_deg))
        if self.law == "constant":
            if self.unbalance is not None:
                raise ModelError("unbalance: only for law = \"unbalance\" (this force's law is constant; "
                                 "give amplitude, or law = \"unbalance\")")
            if self.amplitude is None:
                raise ModelError("amplitude: missing (a constant force needs its amplitude in tons)")
            object.__setattr__(self, "amplitude", _positive_scalar("amplitude", self.amplitude))
        else:
            if self.amplitude is not None:
                raise ModelError("amplitude: not for law = \"unbalance\" (its force is unbalance*omega^2; "
                                 "give unbalance, m*r in ton-sec^2)")
            if self.unbalance is None:
                raise ModelError("unbalance: missing (law = \"unbalance\" needs m*r in ton-sec^2)")
            object.__setattr__(self, "unbalance", _positive_scalar("unbalance", self.unbalance))

    def phasor(self, omega: float | np.ndarray) -> np.ndarray:
        """Complex force (tons) at mechanical ω (rad/s) [F]: |F|·e^{jφ} or m·r·ω²·e^{jφ}."""
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        rot = complex(math.cos(math.radians(self.phase_deg)), math.sin(math.radians(self.phase_deg)))
        if self.law == "constant":
            return np.full(w.shape, self.amplitude * rot, dtype=complex)
        return self.unbalance * w * w * rot

    @property
    def description(self) -> str:
        """``10 tons at station 0, phase 0°`` / ``unbalance 0.001 ton-sec² (m·r·ω²) at station 0, ...``."""
        what = (f"{self.amplitude:g} tons" if self.law == "constant"
                else f"unbalance {self.unbalance:g} ton-sec^2 (m*r*omega^2)")
        return f"{what} at station {self.station}, phase {self.phase_deg:g} deg"


# ---------------------------------------------------------------------------
# model
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Model:
    """A beam with its sprung masses and the scaling used to build its analog.

    ``loss_factor`` η ≥ 0: hysteretic (structural) damping of the hull, every beam
    stiffness (bending and shear; not the sprung masses' springs) k → k·(1 + jη)
    (docs/theory.md §7.4). ``forces``: the harmonic forces of a forced-vibration run
    (:class:`Force`), ``forced_rpm``: the speeds (rpm = cpm of the force) at which the
    report draws the forced response; neither changes the natural modes.
    """

    title: str
    beam: Beam
    sprung_masses: tuple[SprungMass, ...] = ()
    scaling: Scaling | None = None  # None: the report's λ = 2e-9, ν = 100 with τ = Δx
    loss_factor: float = 0.0
    forces: tuple[Force, ...] = ()
    forced_rpm: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.beam, Beam):
            raise ModelError(f"beam: must be a Beam, got {type(self.beam).__name__}")
        sm = tuple(self.sprung_masses)
        for i, s in enumerate(sm):
            if not isinstance(s, SprungMass):
                raise ModelError(f"sprung_mass[{i}]: must be a SprungMass, got {type(s).__name__}")
            if not 0 <= s.station <= self.beam.sections:
                raise ModelError(
                    f"sprung_mass[{i}].station: {s.station} is out of range 0..{self.beam.sections}"
                )
        object.__setattr__(self, "sprung_masses", sm)
        if self.scaling is None:
            object.__setattr__(self, "scaling", Scaling(2e-9, 100.0, self.beam.dx))
        if not isinstance(self.scaling, Scaling):
            raise ModelError(f"scaling: must be a Scaling, got {type(self.scaling).__name__}")
        object.__setattr__(self, "title", str(self.title))
        eta = self.loss_factor
        if isinstance(eta, bool) or not isinstance(eta, (int, float, np.integer, np.floating)) \
                or not math.isfinite(float(eta)) or eta < 0:
            raise ModelError(f"damping.loss_factor: must be a non-negative number, got {eta!r}")
        object.__setattr__(self, "loss_factor", float(eta))
        forces = tuple(self.forces)
        for i, f in enumerate(forces):
            if not isinstance(f, Force):
                raise ModelError(f"force[{i}]: must be a Force, got {type(f).__name__}")
            if not 0 <= f.station <= self.beam.sections:
                raise ModelError(f"force[{i}].station: {f.station} is out of range 0..{self.beam.sections}")
        object.__setattr__(self, "forces", forces)
        rpm = tuple(self.forced_rpm)
        for i, r in enumerate(rpm):
            if isinstance(r, bool) or not isinstance(r, (int, float, np.integer, np.floating)) \
                    or not math.isfinite(float(r)) or r <= 0:
                raise ModelError(f"forced.rpm: must be positive numbers, got {r!r} at index {i}")
        object.__setattr__(self, "forced_rpm", tuple(float(r) for r in rpm))

    @property
    def has_dampers(self) -> bool:
        """True when a sprung mass has a damper."""
        return any(s.damping is not None for s in self.sprung_masses)

    @property
    def damped(self) -> bool:
        """True when anything dissipates: a damper on a sprung mass or a hull loss factor."""
        return self.loss_factor > 0 or self.has_dampers
