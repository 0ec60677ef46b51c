"""Compile a mechanical :class:`Model` into its electrical analog (docs/theory.md §3, §4).

Mobility analogy: voltage = velocity, current = λν·force, time runs ν times
faster. Element and node names (all indices 0-based, like stations and segments):

=============  ==========================================  ==========================
name           between                                     value
=============  ==========================================  ==========================
``Cm<n>``      ``v<n>`` – ground                           λ·m_n  (station mass)
``Nt<k>``      primary ``w<k>``/``v<k+1>`` (+), ``v<k>``   ratio Δx/τ (segment lever)
               (−); secondary ``a<k>`` (+) – ground
``Ls<k>``      ``v<k+1>`` – ``w<k>``                       β·(Δx/KAG)_k (shear)
``Lb<n>``      ``a<n-1>`` – ``a<n>``                       α·(Δx/EI)_n (bending)
``Cj<k>``      ``a<k>`` – ground                           λ·J_k/τ² (rotary inertia)
``Lk<i>``      ``v<station>`` – ``u<i>``                   1/(λν²K_i) (spring)
``Rd<i>``      ``v<station>`` – ``u<i>``                   1/(λν·c_i) (damper)
``Cs<i>``      ``u<i>`` – ground                           λ·m_i (sprung mass)
``Idrive``     ground → ``v<drive>``                       AC 1 (a force)
``Iforce<j>``  ground → ``v<station>``                     AC λν·|F_j|, phase φ_j
``Idrive<n>``  ground → ``v<n>``                           AC 1 (a unit drive)
=============  ==========================================  ==========================

With ``drives`` (``analyzer build --drive``) the single ``Idrive`` is replaced by the
model's constant-amplitude forces at those stations (``Iforce<j>`` for ``force[j]``:
current = λν × force, so the node voltages are the forced velocities in ft/s) and a
1 A ``Idrive<n>`` at a listed station that has no force. A hull loss factor η
(``Model.loss_factor``) makes every flexibility inductor ``Lb``/``Ls`` hysteretic,
L/(1 + jη) (a conductance η/(ω'L) in parallel, docs/theory.md §7.4); the springs
``Lk`` stay lossless.

Node voltages: v<n> = velocity of station n; a<k> = τ·(angular velocity of
segment k); w<k> = v<k> + Δx·θ̇_k (the segment's lever end, before the shear
inductor); u<i> = velocity of sprung mass i. Every transformer has the same
polarity, so the constraint w_k − v_k = (Δx/τ)·v(a_k) is θ_k's kinematics for
every segment; the ideal transformer of the circuit core is lossless whatever its
polarity, so the network of L, C and transformers is passive.

With α = τ²/(λν²) and β = 1/(λν²) the circuit's energy functions are λ times the
beam's kinetic and potential energies in electrical time, so its resonances are
exactly ν times the lumped model's natural frequencies. Given α/β differing from
the derived ones (the report's rounded α = 3.4e7) make the circuit represent a
beam whose flexibilities are scaled by α/α_derived (β/β_derived).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

import numpy as np

from ..circuit.builder import Circuit
from ..circuit.frequencies import AcSpec
from ..errors import ModelError
from .model import Model, Scaling
from .modes import Mode, kinetic_energy_fraction, make_mode, real_mode_vector

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class NodeMeaning:
    """What a circuit node stands for.

    kind: ``"station"`` (voltage = velocity of station ``index``, ft/s),
    ``"rotation"`` (τ × angular velocity of segment ``index``), ``"lever"`` (segment
    ``index``'s lever end, shear beams only) or ``"sprung"`` (velocity of sprung
    mass ``index``, ft/s).
    """

    kind: str
    index: int

    @property
    def description(self) -> str:
        return {
            "station": f"velocity of station {self.index}",
            "rotation": f"tau x angular velocity of segment {self.index}",
            "lever": f"lever end of segment {self.index} (before its shear inductor)",
            "sprung": f"velocity of sprung mass {self.index}",
        }[self.kind]


@dataclass(frozen=True, eq=False)
class CompiledCircuit:
    """A compiled analog: the circuit, the scaling, and what each node means."""

    circuit: Circuit
    model: Model
    scaling: Scaling
    nodes: Mapping[str, NodeMeaning]
    drive_station: int = 0
    station_nodes: tuple[str, ...] = field(default=())
    sprung_nodes: tuple[str, ...] = field(default=())
    sources: tuple[str, ...] = field(default=("Idrive",))

    def electrical_hz(self, mech_hz: float | np.ndarray) -> float | np.ndarray:
        """Circuit frequency (Hz) of a mechanical frequency (Hz): ν·f."""
        return self.scaling.nu * np.asarray(mech_hz)

    def mechanical_hz(self, elec_hz: float | np.ndarray) -> float | np.ndarray:
        """Mechanical frequency (Hz) of a circuit frequency (Hz): f/ν."""
        return np.asarray(elec_hz) / self.scaling.nu


def check_analog_values(model: Model) -> None:
    """Raise :class:`ModelError` if an element value of the analog is not a positive finite number.

    Each value is finite and positive on its own, but λ·m, α·(Δx/EI), 1/(λν²K), ...
    can still overflow or underflow for extreme inputs. The message starts with the
    model-file key at fault (``beam.masses``, ``sprung_mass[0].K``, ...).
    """
    beam, sc = model.beam, model.scaling
    lam, nu, tau = sc.lam, sc.nu, sc.tau
    with np.errstate(over="ignore", under="ignore", divide="ignore"):
        checks = [
            ("beam.masses", "station mass capacitor lambda*m", lam * np.asarray(beam.masses)),
            ("beam.bending_flexibility", "bending inductor alpha*(dx/EI)",
             sc.alpha * np.asarray(beam.bending_flexibility)),
        ]
        if beam.shear_flexibility is not None:
            checks.append(("beam.shear_flexibility", "shear inductor beta*(dx/KAG)",
                           sc.beta * np.asarray(beam.shear_flexibility)))
        if beam.rotary_inertia is not None:
            J = np.asarray(beam.rotary_inertia)
            checks.append(("beam.rotary_inertia", "rotary-inertia capacitor lambda*J/tau^2",
                           (lam * J / (np.float64(tau) * tau))[J > 0]))
        ratio = np.float64(beam.dx) / tau
        checks.append(("scaling.tau", "transformer ratio dx/tau", np.array([ratio])))
        for i, s in enumerate(model.sprung_masses):
            p = f"sprung_mass[{i}]."
            checks.append((p + "mass", "sprung-mass capacitor lambda*m", np.array([lam * s.mass])))
            checks.append((p + "K", "spring inductor 1/(lambda*nu^2*K)",
                           np.array([1.0 / (np.float64(lam) * nu * nu * s.K)])))
            if s.damping is not None:
                checks.append((p + "damping", "damper resistor 1/(lambda*nu*c)",
                               np.array([1.0 / (np.float64(lam) * nu * s.damping)])))
    from ..analysis.topology import VALUE_RANGE  # what the circuit solver accepts

    for key, what, values in checks:
        bad = ~(np.isfinite(values) & (values > 0))
        if bad.any():
            v = float(values[np.flatnonzero(bad)[0]])
            raise ModelError(f"{key}: the analog's {what} is {v!r}, not a positive finite number; "
                             "the value (or the scaling lambda, nu, tau) is out of range")
        # (checked here, so that the message names the key, not the element: "Rd0: ...")
        bad = (values > VALUE_RANGE) | (values < 1.0 / VALUE_RANGE)
        if bad.any():
            v = float(values[np.flatnonzero(bad)[0]])
            raise ModelError(f"{key}: the analog's {what} is {v:g}, outside the range the solver "
                             f"handles in double precision ({1.0 / VALUE_RANGE:g} .. {VALUE_RANGE:g}); "
                             "the value (or the scaling lambda, nu, tau) is out of range")


#: the compiled circuit's element names (module docstring) in the model's words
_ELEMENT_TERMS = {
    "Cm": "the mass of station {}", "Nt": "the lever of segment {} (dx/tau)",
    "Ls": "the shear flexibility of segment {}", "Lb": "the bending flexibility at station {}",
    "Cj": "the rotary inertia of segment {}", "Lk": "sprung_mass[{}].K",
    "Rd": "sprung_mass[{}].damping", "Cs": "sprung_mass[{}].mass",
}
_NODE_TERMS = {"v": "station {}", "a": "the rotation of segment {}", "w": "the lever end of segment {}",
               "u": "sprung_mass[{}]"}
_ELEMENT_RE = re.compile(r"\b(Cm|Nt|Ls|Lb|Cj|Lk|Rd|Cs)(\d+)\b")
_NODE_RE = re.compile(r"\b([vawu])(\d+)\b")


def in_model_terms(message: str) -> str:
    """A circuit-core message about a compiled model's analog (``Rd0: ...``, ``KCL at v2``,
    ``V(u0)``) with its element and node names in the model's words
    (``sprung_mass[0].damping``, ``station 2``, ``sprung_mass[0]``)."""
    message = _ELEMENT_RE.sub(lambda m: _ELEMENT_TERMS[m.group(1)].format(m.group(2)), message)
    message = message.replace("Idrive", "the drive")
    return _NODE_RE.sub(lambda m: _NODE_TERMS[m.group(1)].format(m.group(2)), message)


def _check_drive(station: Any, n: int, key: str = "drive_station") -> int:
    if isinstance(station, bool) or not isinstance(station, (int, np.integer)):
        raise ModelError(f"{key}: must be an integer, got {station!r}")
    if not 0 <= station <= n:
        raise ModelError(f"{key}: {station} is out of range 0..{n}")
    return int(station)


def compile_model(model: Model, drive_station: int = 0, title: str | None = None,
                  ac: AcSpec | None = None, *, drives: Iterable[int] | None = None) -> CompiledCircuit:
    """Build the analog circuit of ``model`` (see the module docstring for the layout).

    ``ac`` becomes the circuit's ``.ac`` analysis (electrical Hz), if given. ``drives``:
    stations driven by the model's forces (``Iforce<j>``, current λν·F_j) or, where the
    model has none, by a 1 A ``Idrive<n>``, instead of the single 1 A ``Idrive`` at
    ``drive_station``; a force whose amplitude changes with frequency (an unbalance,
    m·r·ω²) cannot be an AC source and is refused.
    """
    check_analog_values(model)
    beam = model.beam
    sc = model.scaling
    n = beam.sections
    drive_station = _check_drive(drive_station, n)
    driven = None
    if drives is not None:
        driven = sorted({_check_drive(s, n, "drive") for s in drives})
        if not driven:
            raise ModelError("drive: give at least one station")
        drive_station = driven[0]
        for j, f in enumerate(model.forces):
            if f.station in driven and f.law != "constant":
                raise ModelError(
                    f"force[{j}]: drive station {f.station} carries an unbalance force (m*r*omega^2), whose "
                    "amplitude changes with frequency; a netlist's AC current source has one amplitude at "
                    "every frequency, so the deck cannot carry it (analyzer forced computes it)")
    lam, nu, tau = sc.lam, sc.nu, sc.tau
    ratio = beam.dx / tau
    c = Circuit(title if title is not None else model.title, ac=ac)
    c.notes.extend(_notes(model, drive_station, driven))
    meaning: dict[str, NodeMeaning] = {}
    eta = model.loss_factor

    for i, m in enumerate(beam.masses):
        c.capacitor(f"Cm{i}", f"v{i}", "0", lam * m)
        meaning[f"v{i}"] = NodeMeaning("station", i)
    for k in range(n):
        lever = f"v{k + 1}"
        if beam.has_shear:
            lever = f"w{k}"
            c.inductor(f"Ls{k}", f"v{k + 1}", lever, sc.beta * beam.shear_flexibility[k], eta)
            meaning[lever] = NodeMeaning("lever", k)
        c.transformer(f"Nt{k}", lever, f"v{k}", f"a{k}", "0", ratio)
        meaning[f"a{k}"] = NodeMeaning("rotation", k)
    for j, f in enumerate(beam.bending_flexibility, start=1):
        c.inductor(f"Lb{j}", f"a{j - 1}", f"a{j}", sc.alpha * f, eta)
    if beam.rotary_inertia is not None:
        for k, J in enumerate(beam.rotary_inertia):
            if J > 0:
                c.capacitor(f"Cj{k}", f"a{k}", "0", lam * J / tau**2)
    for i, s in enumerate(model.sprung_masses):
        node = f"u{i}"
        c.inductor(f"Lk{i}", f"v{s.station}", node, 1.0 / (lam * nu**2 * s.K))
        if s.damping is not None:
            c.resistor(f"Rd{i}", f"v{s.station}", node, 1.0 / (lam * nu * s.damping))
        c.capacitor(f"Cs{i}", node, "0", lam * s.mass)
        meaning[node] = NodeMeaning("sprung", i)
    sources: list[str] = []
    if driven is None:
        sources.append(c.current_source("Idrive", "0", f"v{drive_station}", ac=1.0).name)
    else:
        for st in driven:
            here = [(j, f) for j, f in enumerate(model.forces) if f.station == st]
            for j, f in here:  # current = λν × force (docs/theory.md §3.6)
                sources.append(c.current_source(f"Iforce{j}", "0", f"v{st}", ac=lam * nu * f.amplitude,
                                                phase=f.phase_deg).name)
            if not here:
                sources.append(c.current_source(f"Idrive{st}", "0", f"v{st}", ac=1.0).name)
    return CompiledCircuit(
        circuit=c, model=model, scaling=sc, nodes=meaning, drive_station=int(drive_station),
        station_nodes=tuple(f"v{i}" for i in range(n + 1)),
        sprung_nodes=tuple(f"u{i}" for i in range(len(model.sprung_masses))),
        sources=tuple(sources),
    )


#: keys of the machine-readable note (every value a float written with repr)
NOTE_KEYS = ("nu", "tau", "lambda", "alpha", "beta", "dx", "sections")


def analog_note(model: Model) -> str:
    """``analyzer: nu=100.0 tau=26.25 ...``: the scalings as one machine-readable note.

    ``analyzer build`` writes it as the netlist's first comment line; the netlist
    parser keeps it (``Circuit.notes``) and ``analyzer resonances`` reads ν from it
    (:func:`note_values`) to show the mechanical frequencies in cpm.
    """
    sc, beam = model.scaling, model.beam
    values = {"nu": sc.nu, "tau": sc.tau, "lambda": sc.lam, "alpha": sc.alpha, "beta": sc.beta,
              "dx": beam.dx, "sections": float(beam.sections)}
    return "analyzer: " + " ".join(f"{k}={float(values[k])!r}" for k in NOTE_KEYS)


def note_values(notes: Iterable[str]) -> dict[str, float] | None:
    """The values of the first ``analyzer: key=value ...`` note, or ``None``.

    Unknown keys are kept; a value that is not a positive finite number makes the
    note unusable (``None``): the deck was edited by hand, and a wrong ν would give
    wrong cpm.
    """
    for note in notes:
        text = str(note).strip()
        if not text.startswith("analyzer:"):
            continue
        out: dict[str, float] = {}
        for item in text[len("analyzer:"):].split():
            key, sep, value = item.partition("=")
            try:
                v = float(value)
            except ValueError:
                return None
            if not sep or not (math.isfinite(v) and v > 0):
                return None
            out[key] = v
        return out if "nu" in out else None
    return None


def _notes(model: Model, drive_station: int, driven: list[int] | None = None) -> list[str]:
    """Comment lines that say what the compiled netlist stands for."""
    sc, beam = model.scaling, model.beam
    ln = sc.lam * sc.nu
    kinds = "bending and shear" if beam.has_shear else "bending only"
    lines = [
        analog_note(model),
        f"Electrical analog of a {beam.sections}-section free-free beam ({kinds}),",
        f"{len(model.sprung_masses)} sprung mass(es); compiled by `analyzer build`.",
        f"Scalings: lambda = {sc.lam:g} F/(ton-s^2/ft), nu = {sc.nu:g}, tau = {sc.tau:g} ft,",
        f"  alpha = {sc.alpha:.6g} H/(ton-ft)^-1, beta = {sc.beta:.6g} H/(ft/ton).",
        "Voltages: v<n> = velocity of station n, a<k> = tau x angular velocity of",
        "  segment k, w<k> = lever end of segment k, u<i> = velocity of sprung mass i.",
        "Currents: lambda*nu x force. Mechanical frequency = electrical / nu; cpm = 60 Hz.",
    ]
    if driven is None:
        lines.append(f"Drive: Idrive, 1 A into v{drive_station} (a force of 1/(lambda*nu) = {1 / ln:.6g} tons "
                     f"at station {drive_station}).")
    else:
        for st in driven:
            here = [(j, f) for j, f in enumerate(model.forces) if f.station == st]
            for j, f in here:
                lines.append(f"Drive: Iforce{j} = force[{j}], {f.amplitude:g} tons at station {st}, phase "
                             f"{f.phase_deg:g} deg: AC {ln * f.amplitude:.6g} A (lambda*nu x force).")
            if not here:
                lines.append(f"Drive: Idrive{st}, 1 A into v{st}: a unit force of 1/(lambda*nu) = {1 / ln:.6g} "
                             f"tons at station {st} (no force of the model there).")
        lines += [
            "Converting a sweep back (docs/theory.md 3.6): at netlist frequency f (Hz) the",
            "  mechanical frequency is f/nu Hz = 60*f/nu cpm and omega = 2*pi*f/nu rad/s;",
            "  V(v<n>) in volts is the velocity of station n in ft/s (of the forces above;",
            f"  a 1 A unit drive is a force of 1/(lambda*nu) tons: V*lambda*nu = V*{ln:.6g} is ft/s per ton);",
            "  displacement y_n = V(v<n>)/(j*omega) ft, acceleration j*omega*V(v<n>) ft/s^2;",
            "  a branch current I (A) is a force of I/(lambda*nu) tons.",
        ]
    if model.loss_factor:
        lines += [
            f"Hull damping: loss factor eta = {model.loss_factor:g} on every Lb<n> and Ls<k> (loss_factor=eta:",
            "  inductance L/(1+j*eta), i.e. the inductor with a conductance eta/(omega'*L) across it;",
            "  the stiffness k becomes k*(1+j*eta)); the springs Lk<i> are lossless.",
        ]
    for i, s in enumerate(model.sprung_masses):
        f0 = math.sqrt(s.K / s.mass) * 60.0 / TWO_PI
        lines.append(f"Sprung mass {i}: station {s.station}, m = {s.mass:g} ton-s^2/ft, "
                     f"K = {s.K:g} ton/ft (f0 = {f0:.4g} cpm)"
                     + (f", damper c = {s.damping:g} ton-s/ft (Rd{i})." if s.damping is not None else "."))
    return lines


def _is_rigid(shape: np.ndarray, x: np.ndarray, tol: float = 1e-6) -> bool:
    """True when ``shape`` is affine in ``x`` (a rigid-body motion) to ``tol``."""
    peak = float(np.max(np.abs(shape))) if shape.size else 0.0
    if peak == 0.0:
        return True
    basis = np.stack([np.ones_like(x), x], axis=1)
    coef, *_ = np.linalg.lstsq(basis, shape, rcond=None)
    return float(np.max(np.abs(basis @ coef - shape))) <= tol * peak


def _voltage(voltages: Mapping[str, Any], node: str) -> complex:
    try:  # one lookup (``in`` and then ``[]`` would convert the value twice)
        return complex(voltages[node])
    except KeyError:
        pass
    low = {str(k).lower(): v for k, v in voltages.items()}
    if node in low:
        return complex(low[node])
    raise ModelError(f"resonance: no voltage for node {node!r}")


def modes_from_resonances(compiled: CompiledCircuit, resonances: Iterable[Any],
                          max_cpm: float | None = None) -> list[Mode]:
    """Convert circuit resonances into mechanical :class:`Mode` objects.

    Each resonance needs ``frequency_hz`` (electrical, Hz) and ``voltages``
    (node → mode voltage, complex or real); a damped one (``q`` not None) also ``s``
    (electrical, 1/s). f_mech = f_elec/ν and s_mech = s_elec/ν; the station
    velocities v<n> are proportional to the displacements (a real mode vector up to
    a common phase, removed here); the sprung masses' from u<i>, the rotations from
    a<k> = τ·θ̇_k (for the kinetic energy of rotary inertia). Resonances at zero
    frequency or with a rigid (affine) shape are left out. Sorted by frequency.

    A circuit with resistors (dampers) or hysteretic inductors (a hull loss factor) gives
    every mode its eigenvalue ``s`` (also the modes the dampers do not move, ζ = 0), so
    that the ``modes`` output shows ζ and Q for the whole damped model, as the lumped
    method does.
    """
    model = compiled.model
    beam = model.beam
    x = beam.x
    nodes = list(compiled.station_nodes) + list(compiled.sprung_nodes)
    ns = len(compiled.station_nodes)
    damped = model.damped
    J = beam.rotary_inertia
    rot_nodes = [f"a{k}" for k in range(beam.sections)] if J is not None else []
    sprung_m = np.array([s.mass for s in model.sprung_masses])
    nu = compiled.scaling.nu
    modes = []
    for r in resonances:
        f_elec = float(r.frequency_hz)
        if not f_elec > 0:
            continue
        omega = TWO_PI * f_elec / nu
        if max_cpm is not None and omega * 60.0 / TWO_PI > max_cpm:
            continue
        raw = np.array([_voltage(r.voltages, nd) for nd in nodes])
        vec = real_mode_vector(raw)
        shape, sprung = vec[:ns], vec[ns:]
        if _is_rigid(shape, x) and (sprung.size == 0 or _is_rigid_with_sprung(shape, sprung, x, compiled)):
            continue
        rot = 0.0
        if rot_nodes:
            theta = np.array([_voltage(r.voltages, nd) for nd in rot_nodes]) / compiled.scaling.tau
            rot = float(np.sum(J * np.abs(theta) ** 2))
        frac = kinetic_energy_fraction(beam.masses, raw[:ns], sprung_m, raw[ns:], rot)
        s = None
        if damped:
            s = complex(getattr(r, "s", 0j)) / nu
            if s == 0:  # an undamped mode reported without its eigenvalue
                s = complex(0.0, omega)
        modes.append(make_mode(omega, shape, sprung, "analog", sprung_energy_fraction=frac, s=s))
    modes.sort(key=lambda m: m.omega)
    return modes


def _is_rigid_with_sprung(shape: np.ndarray, sprung: np.ndarray, x: np.ndarray,
                          compiled: CompiledCircuit) -> bool:
    st = np.array([s.station for s in compiled.model.sprung_masses])
    peak = float(np.max(np.abs(np.concatenate([shape, sprung]))))
    return float(np.max(np.abs(sprung - shape[st]))) <= 1e-6 * peak
