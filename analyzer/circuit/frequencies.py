"""The ``.ac`` analysis as data: SPICE's frequency points and the limits on them.

:class:`AcSpec` is what a netlist's ``.ac lin|dec|oct points fstart fstop`` line says;
:func:`frequency_points` turns it into the frequencies (Hz) ngspice-39 would use, and
:func:`ac_point_count` counts them (and refuses what cannot be swept) without making them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ..errors import Location, NetlistError

if TYPE_CHECKING:
    import numpy as np

SPACINGS = ("lin", "dec", "oct")

#: most frequency points one sweep may have (the output alone is points × probes × 16 bytes)
MAX_POINTS = 1_000_000
#: highest frequency a sweep or band may reach, Hz: far above any circuit, and low
#: enough that ω, ω² and ω·C stay finite doubles for any sensible element value
MAX_FREQUENCY_HZ = 1e100
# ngspice accepts a point past fstop while it is within this relative tolerance (CKTreltol).
SPICE_RELTOL = 1e-3


def _log_grid(spacing: str, points: int, fstart: float, fstop: float) -> tuple[float, float, float]:
    """``(steps, span, limit)`` of a dec/oct sweep as ngspice-39 steps it.

    The points are ``fstart·10**(span·k/steps)`` (``span`` in decades) for k = 0, 1, …
    while they stay ``<= limit``. ``oct``: ``points`` steps per octave (ratio
    2**(1/points)). ``dec``: ngspice rounds the number of steps down to a whole
    number, ``floor(points·log10(fstop/fstart))``, and stretches the ratio so that
    the last step lands on ``fstop``; ``limit`` is fstop plus ngspice's tolerance
    ``ratio·fstop·reltol``. A ``dec`` band narrower than one step (where ngspice
    does not terminate) gives the single point ``fstart``.
    """
    ratio = fstop / fstart
    # log10 of each end when the ratio itself overflows (1e-300 .. 1e90)
    decades = math.log10(ratio) if math.isfinite(ratio) else math.log10(fstop) - math.log10(fstart)
    if spacing == "oct":
        steps, span = float(points), math.log10(2.0)
    else:
        steps = float(math.floor(min(decades * points, 4.0 * MAX_POINTS)))  # (may be inf)
        if steps == 0:
            return 1.0, 0.0, fstart
        span = decades
    delta = 10.0 ** (span / steps)
    return steps, span, fstop + delta * fstop * SPICE_RELTOL


def ac_point_count(spacing: str, points: int, fstart: float, fstop: float) -> int:
    """Number of frequencies of ``.ac spacing points fstart fstop`` (ngspice's stepping).

    Raises :class:`NetlistError` (no location) for a spacing other than lin/dec/oct,
    fewer than one point, fstart > fstop, a negative (lin) or non-positive (dec/oct)
    fstart, a frequency above :data:`MAX_FREQUENCY_HZ` and more than
    :data:`MAX_POINTS` points.
    """
    spacing = spacing.lower()
    if spacing not in ("lin", "dec", "oct"):
        raise NetlistError(f"unknown sweep spacing {spacing!r} (use lin, dec or oct)")
    if points != int(points) or points < 1:
        raise NetlistError(f"number of points must be an integer >= 1, got {points!r}")
    if not (math.isfinite(fstart) and math.isfinite(fstop)) or fstop < fstart:
        raise NetlistError(f"need fstart <= fstop, got {fstart:g} and {fstop:g} Hz")
    if fstop > MAX_FREQUENCY_HZ:
        raise NetlistError(f"frequency {fstop:g} Hz is above the supported {MAX_FREQUENCY_HZ:g} Hz")
    if spacing == "lin":
        if fstart < 0:
            raise NetlistError(f"start frequency must be >= 0, got {fstart:g} Hz")
        count = int(min(points, 2 * MAX_POINTS + 1))
    else:
        if fstart <= 0:
            raise NetlistError(f"{spacing} sweep needs a positive start frequency, got {fstart:g} Hz")
        steps, span, limit = _log_grid(spacing, points, fstart, fstop)
        if span == 0:
            count = 1
        else:
            # log10(limit/fstart) without forming the ratio (it may overflow)
            reach = math.log10(limit) - math.log10(fstart)
            count = int(math.floor(min(reach * steps / span, 2.0 * MAX_POINTS))) + 1
    if count > MAX_POINTS:
        many = f"more than {2 * MAX_POINTS}" if count > 2 * MAX_POINTS else str(count)
        raise NetlistError(f"{many} frequency points: at most {MAX_POINTS} are supported")
    return count


@dataclass(frozen=True)
class AcSpec:
    """An ``.ac`` analysis: ``spacing`` is ``lin``, ``dec`` or ``oct``."""

    spacing: str
    points: int
    fstart: float
    fstop: float
    location: Location | None = field(default=None, compare=False)

    def frequencies(self) -> "np.ndarray":
        """The frequency points SPICE would use, ``(F,)`` Hz."""
        return frequency_points(self.spacing, self.points, self.fstart, self.fstop)


def frequency_points(spacing: str, points: int, fstart: float, fstop: float) -> np.ndarray:
    """The frequencies (Hz) of ``.ac spacing points fstart fstop``, bit for bit as ngspice-39.

    ngspice (``acan.c``) accumulates, one point after the other, rather than computing
    ``fstart·r**k``: ``f <- f·r`` for dec/oct, ``f <- f + d`` for lin, from ``fstart`` while
    ``f <= fstop + tol``. ``dec``: ``r = exp(log(fstop/fstart) / floor(points·log10(fstop/fstart)))``;
    ``oct``: ``r = exp(log(2)/points)``; ``lin``: ``d = (fstop - fstart)/(points - 1)``;
    ``tol = r·fstop·reltol`` (dec, oct) or ``d·reltol`` (lin), reltol = 1e-3. The rounding of
    each product accumulates (``dec 20 100 100k`` has 999.9999999999985 at "1 kHz" and ends on
    99999.99999999955), and ``.meas`` windows such as ``FROM=1k`` depend on it. A band with
    no step (``fstart == fstop``, a dec band narrower than one step) is the single point
    ``fstart``. (Not copied from ngspice-39: ``lin 2`` sweeps both ends, ngspice only fstart.)
    Bad arguments (see :func:`ac_point_count`) raise :class:`NetlistError`.
    """
    import numpy as np

    count = ac_point_count(spacing, points, fstart, fstop)
    spacing = spacing.lower()
    if spacing == "lin":
        delta = (fstop - fstart) / (points - 1) if points > 1 else 0.0
        if delta == 0.0 or count == 1:
            return np.array([float(fstart)])
        steps = np.full(count + 2, delta)
        steps[0] = fstart
        f = np.add.accumulate(steps)  # sequential, as the C loop adds
        return f[f <= fstop + delta * SPICE_RELTOL]
    steps, span, limit = _log_grid(spacing, points, fstart, fstop)
    if span == 0:
        return np.array([float(fstart)])
    if spacing == "dec":
        ratio = fstop / fstart
        if math.isfinite(ratio):
            r = math.exp(math.log(ratio) / steps)
        else:  # (1e-300 .. 1e90): ngspice's quotient overflows; the same ratio without it
            r = math.exp((math.log(fstop) - math.log(fstart)) / steps)
    else:
        r = math.exp(math.log(2.0) / points)
    factors = np.full(count + 2, r)
    factors[0] = fstart
    f = np.multiply.accumulate(factors)  # sequential, as the C loop multiplies
    return f[f <= fstop + r * fstop * SPICE_RELTOL]
