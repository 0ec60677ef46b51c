"""Every resonance of a circuit in a frequency band, with its mode.

A resonance is a frequency at which the network, with its independent sources
zeroed, can oscillate freely: an eigenvalue ``s`` of the MNA pencil,
``det(G + s·C) = 0``. Lossless networks have ``s = jω``; with resistors
``s = −σ + jω_d`` and this module reports the damped natural frequency ``ω_d/2π``
and ``Q = |s|/(2σ)``.

Method (:func:`find_resonances`):

1. **Eigen-analysis** of the row/column-equilibrated pencil, frequency-scaled by the
   band's geometric mean ``s0`` (``z = s/s0``):

   - up to :data:`DENSE_EIG_LIMIT` unknowns, dense QZ (``scipy.linalg.eig``) of
     ``(G, −C)``; infinite eigenvalues (singular ``C``: sources, ideal windings, nodes
     without capacitance) have ``β ≈ 0`` and are dropped; every candidate is then
     verified and refined (below), so spurious values from ill-conditioned infinite
     eigenvalues are discarded rather than reported;
   - above that, shift-invert Arnoldi (``scipy.sparse.linalg.eigs``) inside
     sub-regions of the band whose eigenvalue count is known exactly (next item); a
     region whose count is not matched is split and searched again.

2. **Independent count** of the eigenvalues in the search region
   ``T = {s : ω_lo ≤ Im s ≤ ω_hi, |Re s| ≤ Im s}`` (every mode with ``|Q| ≥ 1/√2``): the
   argument principle on ``det A(s)`` from LU factorisations along the boundary of
   ``T``. In the dense path the QZ eigenvalues are divided out first
   (``g = det A / Π(s − s_k)``), so that ``g`` winds only around what QZ missed (a
   zero) or invented (a pole) and the contour is cheap to follow. For lossless LC +
   ideal-transformer networks the exact Sturm count of :mod:`analyzer.analysis.reciprocal` is
   used instead (see :func:`_reciprocal_counter`). A count that
   disagrees with the eigen-analysis is reported in ``warnings``.

3. **Refinement**: two-sided (block) Rayleigh-quotient iteration on the pencil with
   an LU factorisation at the current shift, to the last few ulps (≪ 1e-9 relative);
   degenerate eigenvalues (within :data:`CLUSTER_RTOL`) are refined together, as a
   block, and reported once per multiplicity.

4. **Bench emulation**: the circuit's own sources are swept over the band (log
   spacing), the peaks of the total response ``R(ω) = Σ_n |V_n|²`` are detected and
   each refined by Brent's method on ``d(1/R)/dω`` (a smooth, simple zero even at a
   lossless pole) to ~1e-14 relative. Each peak is matched with an eigenvalue (within
   1e-7 relative, or a bandwidth 1/Q for a damped mode). A driven mode (participation ≥
   :data:`PARTICIPATION_MIN`) that the grid missed is looked for closer: geometrically
   towards an undamped pole, over a few bandwidths and node by node for a damped one.
   ``excited`` is True when a matching peak was seen; a driven mode (participation ≥
   :data:`PARTICIPATION_WARN`) with no peak, and a peak with no eigenvalue, are
   reported in ``warnings``. For a lossless network only genuine poles count as peaks
   (finite maxima between two transmission zeros are not resonances).

Mode vectors: the null vector ``x`` of ``A(s)`` (node voltages, then branch currents,
as in :mod:`analyzer.analysis.mna`). Normalisation rule: the reference node is the first node
in circuit order whose ``|v|`` is within 1e-9 of the largest; ``x`` is divided by that
component's phase and by the largest ``|v|``, so the largest ``|v|`` is 1 and the
reference node's voltage is real and positive. For an undamped mode the voltages are
then real (floats); branch currents are in quadrature (imaginary) for L/C networks.
A degenerate eigenspace gets a deterministic basis: each basis mode is 1 at its own
pivot node (chosen by column-pivoted QR) and 0 at the other modes' pivot nodes, then
normalised as above.

What is listed, counted and certified is one set: the eigenvalues in the search
region, a closed one (its edges moved out by 1e-10 relative, and the counts taken
there, so that a mode exactly at ``fmin`` or ``fmax`` is in). The region is T, every
mode with ``|Q| ≥ 1/√2``; in the dense path it is widened to ``|Re s| ≤ k·Im s``
(``ResonanceResult.region_slope`` = k) to take in each heavily damped or growing
mode QZ finds in the band (up to k = :data:`MAX_SLOPE`, ζ ≤ 0.9999995), so that an
oscillating mode of a damped mechanical analog (ζ < 1) is listed, counted and
certified like the others. A natural frequency in the band outside the region
(sparse path: ``|Q| < 1/√2``) is neither listed nor counted; where the eigen-analysis
sees one, ``warnings`` names it.

Zero-frequency eigenvalues (rigid-body modes of a mechanical analog, inductor loops,
capacitor cut-sets) are never resonances; with ``fmin = 0`` the band starts at
``1e-6·fmax``; a given fmin is the band's start, and a band at most
:data:`MAX_BAND_RATIO` wide (12 decades) is searched at once.
"""
from __future__ import annotations

import math

import numpy as np

from ...circuit.builder import Circuit
from ...circuit.frequencies import MAX_FREQUENCY_HZ
from ...errors import AnalyzerError
from ..mna import MnaSystem
from .bench import PARTICIPATION_MIN, UNDAMPED_RTOL, _bench
from .contour import _inside, _region, _winding_count
from .eigen import _dense_eigen, _modes, _sparse_eigen
from .lossless import _reciprocal_counter, _reciprocal_form_of, _reciprocal_resonances
from .pencil import _TWO_PI, _Pencil, _Unreliable
from .results import Resonance, ResonanceResult

#: dense QZ up to this many MNA unknowns; sparse shift-invert above
DENSE_EIG_LIMIT = 500
#: participation above which a missing peak is a warning
PARTICIPATION_WARN = 1e-6
#: the band's lower edge when fmin = 0, as a fraction of fmax
LOW_EDGE = 1e-6
#: widest band one search resolves, fmax/fmin (modes at 1e-14 × the top of the band still
#: came out right on lossless and lossy test decks; at 1e-16 a 0 Hz mode showed as a resonance)
MAX_BAND_RATIO = 1e12
#: lowest band edge, Hz (the mirror of MAX_FREQUENCY_HZ; at 1e-200 Hz the damped search divides by 0)
MIN_BAND_HZ = 1e-100
#: widest search region of the dense path, |Re s| ≤ MAX_SLOPE·Im s (ζ ≤ 0.9999995)
MAX_SLOPE = 1e3


def _q_text(slope: float) -> str:
    """The region's damping limit in words: ``|Q| >= 0.707`` for slope 1."""
    return f"|Q| >= {math.hypot(1.0, slope) / (2 * slope):.3g}"


def find_resonances(circuit: Circuit | MnaSystem, fmin_hz: float, fmax_hz: float, *,
                    points: int | None = None, check_topology: bool = True,
                    method: str = "auto", form=None) -> ResonanceResult:
    """Every resonance of ``circuit`` with ``fmin_hz ≤ f ≤ fmax_hz`` (see module docstring).

    Parameters
    ----------
    circuit : a :class:`Circuit` (or an assembled :class:`MnaSystem`).
    fmin_hz, fmax_hz : band, Hz, ``0 ≤ fmin < fmax``; fmin = 0 means ``1e-6·fmax``.
    points : number of log-spaced bench sweep points (default 100 per mode in the band,
        20 for systems solved by sparse LU; at least 1000, at most 20000).
    check_topology : run :func:`analyzer.analysis.topology.check` first.
    method : ``"auto"`` (default): lossless reciprocal networks (C, L, K, ideal
        transformers, current sources) take the real symmetric path of
        :mod:`analyzer.analysis.reciprocal` (see :func:`_reciprocal_resonances`), every other
        circuit the general MNA path; ``"general"`` / ``"reciprocal"`` force one.
    form : a :class:`~analyzer.analysis.reciprocal.ReciprocalForm` of ``circuit`` already built.

    Returns
    -------
    ResonanceResult, modes ascending in frequency.

    Raises
    ------
    TopologyError / NetlistError : the circuit cannot be solved (topology check).
    AnalyzerError : a bad band.

    Example
    -------
    >>> from analyzer import Circuit, find_resonances
    >>> c = Circuit("LC tank")
    >>> _ = c.current_source("I1", "0", "a", ac=1.0)
    >>> _ = c.inductor("L1", "a", "0", 1e-3)
    >>> _ = c.capacitor("C1", "a", "0", 1e-6)
    >>> [round(r.frequency_hz, 3) for r in find_resonances(c, 1.0, 1e5).resonances]
    [5032.921]
    """
    fmin_hz, fmax_hz = float(fmin_hz), float(fmax_hz)
    if not (math.isfinite(fmin_hz) and math.isfinite(fmax_hz)) or fmin_hz < 0 or fmax_hz <= fmin_hz:
        raise AnalyzerError(f"resonance band needs 0 <= fmin < fmax, got {fmin_hz:g} .. {fmax_hz:g} Hz")
    if fmax_hz > MAX_FREQUENCY_HZ:
        raise AnalyzerError(f"resonance band: {fmax_hz:g} Hz is above the supported "
                            f"{MAX_FREQUENCY_HZ:g} Hz")
    f_lo = fmin_hz if fmin_hz > 0 else LOW_EDGE * fmax_hz  # a given start is the band
    if f_lo < MIN_BAND_HZ:
        raise AnalyzerError(f"resonance band: {f_lo:g} Hz is below the supported {MIN_BAND_HZ:g} Hz")
    if fmax_hz > MAX_BAND_RATIO * f_lo:
        raise AnalyzerError(
            f"resonance band {f_lo:g} .. {fmax_hz:g} Hz spans {math.log10(fmax_hz / f_lo):.3g} decades; "
            f"one search resolves at most {math.log10(MAX_BAND_RATIO):.0f} (a natural frequency below "
            "that fraction of the top is indistinguishable from 0 Hz in double precision): give a "
            "higher start, or search the band in parts")
    if method not in ("auto", "general", "reciprocal"):
        raise ValueError(f"method must be 'auto', 'general' or 'reciprocal', got {method!r}")
    system = circuit if isinstance(circuit, MnaSystem) else None
    circuit = system.circuit if system is not None else circuit
    if method != "general" and form is None:
        circuit.resolve_references()
        form = _reciprocal_form_of(circuit)
    if method == "general":
        form = None
    elif method == "reciprocal" and form is None:
        raise AnalyzerError("method 'reciprocal': the circuit is not a lossless reciprocal "
                            "network (C, L, K, ideal transformers, current sources)")
    if check_topology:
        from ..topology import check

        # a reciprocal form certifies a regular pencil (independent constraints, a
        # nonsingular mass matrix and massless block): the graph checks suffice
        check(circuit, matrix=not (form is not None and form.certifies_regular))
    if form is not None:
        result = ResonanceResult([], [], fmin_hz=f_lo, fmax_hz=fmax_hz)
        if form.n == 0:
            return result
        return _reciprocal_resonances(circuit, form, f_lo, fmax_hz, points, result)
    if system is None:
        system = MnaSystem.assemble(circuit)
    w_lo, w_hi = _TWO_PI * f_lo, _TWO_PI * fmax_hz
    # Band edges nudged outward so a resonance exactly at fmin or fmax is inside.
    w_lo_c, w_hi_c = w_lo * (1 - 1e-10), w_hi * (1 + 1e-10)
    s0 = math.sqrt(w_lo * w_hi)
    notes: list[str] = []
    result = ResonanceResult([], notes, fmin_hz=f_lo, fmax_hz=fmax_hz)
    if system.size == 0:
        return result
    p = _Pencil(system, s0)
    lo, hi = w_lo_c / s0, w_hi_c / s0
    region = _region(lo, hi)

    recip = _reciprocal_counter(circuit)

    def count(poly: list[complex], known: np.ndarray | None = None) -> int:
        if recip is not None:
            # lossless: every eigenvalue is on the imaginary axis; the regions are T and
            # pieces of it, whose axis segment spans their whole height
            zs = np.array(poly)
            if zs.real.min() > 0 or zs.real.max() < 0:
                return 0
            a = max(zs.imag.min(), lo)
            b = min(zs.imag.max(), hi)
            return recip(a * s0, b * s0) if b > a else 0
        if known is None:
            return _winding_count(p, poly)
        inside = int(np.count_nonzero([_inside(poly, complex(zk)) for zk in known]))
        return inside + _winding_count(p, poly, known)

    result.count_method = "reciprocal-sturm" if recip is not None else "argument-principle"
    if system.size <= DENSE_EIG_LIMIT:
        result.method = "dense-qz"
        clusters, zero, unstable, finite = _dense_eigen(p, lo, hi, notes)
        result.zero_eigenvalues = zero
        result.unstable = unstable
        # QZ sees every finite eigenvalue: widen T to take in the heavily damped (or
        # growing) ones it finds in the band, so that list, region and count stay one set
        slopes = [abs(z.real) / z.imag for c in clusters for z in c.z if lo <= z.imag <= hi]
        slope = min(max([1.0] + [x * (1 + 1e-6) for x in slopes if x <= MAX_SLOPE]), MAX_SLOPE)
        if slope > 1.0:
            result.region_slope = slope
            region = _region(lo, hi, slope)
        try:
            result.count = count(region, finite)
        except _Unreliable as exc:
            notes.append(f"independent eigenvalue count failed: {exc}")
    else:
        result.method = "sparse-shift-invert"
        clusters, result.count = _sparse_eigen(p, lo, hi, count, notes)
    in_region = sum(int(np.count_nonzero([_inside(region, complex(z)) for z in c.z]))
                    for c in clusters)
    result.eigen_count = in_region
    if result.count is not None and result.count != in_region:
        notes.append(f"independent count ({result.count_method}) finds {result.count} "
                     f"eigenvalue(s) with {f_lo:g} <= f <= {fmax_hz:g} Hz and {_q_text(result.region_slope)}, "
                     f"the eigen-analysis {in_region}")
    # the list is the counted region T, exactly as eigen_count and count have it; a mode in
    # the band outside it (dense path: beyond MAX_SLOPE) is said, not listed
    modes, low_q = [], []
    for m in _modes(p, clusters):
        if _inside(region, complex(m.z)):
            modes.append(m)
        elif lo <= m.z.imag <= hi:
            low_q.append(complex(m.z) * s0)
    if low_q:
        notes.append(f"{len(low_q)} natural frequenc{'y' if len(low_q) == 1 else 'ies'} in the band "
                     f"outside the searched region ({_q_text(result.region_slope)}) not listed: s = "
                     + ", ".join(f"{z.real:.6g}{z.imag:+.6g}j" for z in low_q[:10])
                     + (" …" if len(low_q) > 10 else "") + " 1/s")
    modes.sort(key=lambda m: (m.z.imag, m.group))
    if result.unstable:
        fastest = max(result.unstable, key=lambda s: s.real)
        notes.append(f"the network is active: {len(result.unstable)} natural frequenc"
                     f"{'y has' if len(result.unstable) == 1 else 'ies have'} Re s > 0 and "
                     f"grow{'s' if len(result.unstable) == 1 else ''} with time (fastest s = "
                     f"{fastest.real:.6g}{fastest.imag:+.6g}j 1/s); check controlled-source and "
                     "transformer polarities and K couplings")
    matched, peaks = _bench(p, modes, w_lo, w_hi, points, notes)
    result.bench_peaks_hz = [w / _TWO_PI for w in peaks]
    nodes, branches = system.nodes, system.branches
    nn = len(nodes)
    unseen: list[float] = []
    for k, m in enumerate(modes):
        s = complex(m.z) * s0
        undamped = abs(s.real) <= UNDAMPED_RTOL * abs(s)
        x = m.x
        if undamped:
            s = complex(0.0, s.imag)
            v = x[:nn]
            if nn and float(np.max(np.abs(v.imag))) <= 1e-7:
                volts: dict[str, complex] = {n: float(v[i].real) for i, n in enumerate(nodes)}
            else:
                volts = {n: complex(v[i]) for i, n in enumerate(nodes)}
            q = None
            zeta = 0.0
        else:
            volts = {n: complex(x[i]) for i, n in enumerate(nodes)}
            sigma = -s.real
            q = abs(s) / (2.0 * sigma)
            zeta = sigma / abs(s)
        excited = k in matched and (m.participation >= PARTICIPATION_MIN or m.multiplicity == 1)
        if not excited and m.participation >= PARTICIPATION_WARN and np.any(p.bs):
            unseen.append(s.imag / _TWO_PI)
        result.resonances.append(Resonance(
            frequency_hz=s.imag / _TWO_PI, voltages=volts, q=q, excited=bool(excited),
            omega=s.imag, s=s, damping_ratio=zeta,
            currents={b: complex(x[nn + j]) for j, b in enumerate(branches)},
            participation=m.participation,
            peak_hz=(matched[k] / _TWO_PI) if k in matched else None,
            multiplicity=m.multiplicity, residual=m.residual))
    if unseen:
        fs = ", ".join(f"{f:.10g}" for f in unseen[:10])
        more = f" … ({len(unseen)} in all)" if len(unseen) > 10 else ""
        notes.append(f"bench sweep: {len(unseen)} mode(s) driven by the sources show no response "
                     f"peak (masked by a neighbour or heavily damped): {fs}{more} Hz")
    return result
