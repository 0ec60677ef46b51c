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
=============  ==========================================  ==========================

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
from .modes import Mode, make_mode, real_mode_vector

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


def compile_model(model: Model, drive_station: int = 0, title: str | None = None,
                  ac: AcSpec | None = None) -> CompiledCircuit:
    """Build the analog circuit of ``model`` (see the module docstring for the layout).

    ``ac`` becomes the circuit's ``.ac`` analysis (electrical Hz), if given.
    """
    check_analog_values(model)
    beam = model.beam
    sc = model.scaling
    n = beam.sections
    if isinstance(drive_station, bool) or not isinstance(drive_station, (int, np.integer)):
        raise ModelError(f"drive_station: must be an integer, got {drive_station!r}")
    if not 0 <= drive_station <= n:
        raise ModelError(f"drive_station: {drive_station} is out of range 0..{n}")
    lam, nu, tau = sc.lam, sc.nu, sc.tau
    ratio = beam.dx / tau
    c = Circuit(title if title is not None else model.title, ac=ac)
    c.notes.extend(_notes(model, drive_station))
    meaning: dict[str, NodeMeaning] = {}

    for i, m in enumerate(beam.masses):
        c.capacitor(f"Cm{i}", f"v{i}", "0", lam * m)
        meaning[f"v{i}"] = NodeMeaning("station", i)
    for k in range(n):
        lever = f"v{k + 1}"
        if beam.has_shear:
            lever = f"w{k}"
            c.inductor(f"Ls{k}", f"v{k + 1}", lever, sc.beta * beam.shear_flexibility[k])
            meaning[lever] = NodeMeaning("lever", k)
        c.transformer(f"Nt{k}", lever, f"v{k}", f"a{k}", "0", ratio)
        meaning[f"a{k}"] = NodeMeaning("rotation", k)
    for j, f in enumerate(beam.bending_flexibility, start=1):
        c.inductor(f"Lb{j}", f"a{j - 1}", f"a{j}", sc.alpha * f)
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
    c.current_source("Idrive", "0", f"v{drive_station}", ac=1.0)
    return CompiledCircuit(
        circuit=c, model=model, scaling=sc, nodes=meaning, drive_station=int(drive_station),
        station_nodes=tuple(f"v{i}" for i in range(n + 1)),
        sprung_nodes=tuple(f"u{i}" for i in range(len(model.sprung_masses))),
    )


def _notes(model: Model, drive_station: int) -> list[str]:
    """Comment lines that say what the compiled netlist stands for."""
    sc, beam = model.scaling, model.beam
    kinds = "bending and shear" if beam.has_shear else "bending only"
    lines = [
        f"Electrical analog of a {beam.sections}-section free-free beam ({kinds}),",
        f"{len(model.sprung_masses)} sprung mass(es); compiled by `analyzer build`.",
        f"Scalings: lambda = {sc.lam:g} F/(ton-s^2/ft), nu = {sc.nu:g}, tau = {sc.tau:g} ft,",
        f"  alpha = {sc.alpha:.6g} H/(ton-ft)^-1, beta = {sc.beta:.6g} H/(ft/ton).",
        "Voltages: v<n> = velocity of station n, a<k> = tau x angular velocity of",
        "  segment k, w<k> = lever end of segment k, u<i> = velocity of sprung mass i.",
        "Currents: lambda*nu x force. Mechanical frequency = electrical / nu; cpm = 60 Hz.",
        f"Drive: Idrive, 1 A into v{drive_station} (a force at station {drive_station}).",
    ]
    for i, s in enumerate(model.sprung_masses):
        f0 = math.sqrt(s.K / s.mass) * 60.0 / TWO_PI
        lines.append(f"Sprung mass {i}: station {s.station}, m = {s.mass:g} ton-s^2/ft, "
                     f"K = {s.K:g} ton/ft (f0 = {f0:.4g} cpm).")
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
    if node in voltages:
        return complex(voltages[node])
    low = {str(k).lower(): v for k, v in voltages.items()}
    if node in low:
        return complex(low[node])
    raise ModelError(f"resonance: no voltage for node {node!r}")


def modes_from_resonances(compiled: CompiledCircuit, resonances: Iterable[Any],
                          max_cpm: float | None = None) -> list[Mode]:
    """Convert circuit resonances into mechanical :class:`Mode` objects.

    Each resonance needs ``frequency_hz`` (electrical, Hz) and ``voltages``
    (node → mode voltage, complex or real). f_mech = f_elec/ν; the station
    velocities v<n> are proportional to the displacements (a real mode vector up to
    a common phase, removed here); the sprung masses' from u<i>. Resonances at
    zero frequency or with a rigid (affine) shape are left out. Sorted by frequency.
    """
    x = compiled.model.beam.x
    nodes = list(compiled.station_nodes) + list(compiled.sprung_nodes)
    ns = len(compiled.station_nodes)
    modes = []
    for r in resonances:
        f_elec = float(r.frequency_hz)
        if not f_elec > 0:
            continue
        omega = TWO_PI * f_elec / compiled.scaling.nu
        if max_cpm is not None and omega * 60.0 / TWO_PI > max_cpm:
            continue
        vec = real_mode_vector(np.array([_voltage(r.voltages, nd) for nd in nodes]))
        shape, sprung = vec[:ns], vec[ns:]
        if _is_rigid(shape, x) and (sprung.size == 0 or _is_rigid_with_sprung(shape, sprung, x, compiled)):
            continue
        modes.append(make_mode(omega, shape, sprung, "analog"))
    modes.sort(key=lambda m: m.omega)
    return modes


def _is_rigid_with_sprung(shape: np.ndarray, sprung: np.ndarray, x: np.ndarray,
                          compiled: CompiledCircuit) -> bool:
    st = np.array([s.station for s in compiled.model.sprung_masses])
    peak = float(np.max(np.abs(np.concatenate([shape, sprung]))))
    return float(np.max(np.abs(sprung - shape[st]))) <= 1e-6 * peak
