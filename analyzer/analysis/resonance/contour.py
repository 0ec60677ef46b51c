"""Counting eigenvalues in a region of the complex plane: the argument principle on
det A(z) along a polygon, and the polygons (the search trapezoid, clipping, inclusion).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .pencil import _Pencil, _Singular, _Unreliable


def _winding_count(p: _Pencil, vertices: Sequence[complex], known: np.ndarray | None = None,
                   max_evals: int = 20000) -> int:
    """Winding number of ``g(z) = det A(z) / Π_k (z − known_k)`` around the polygon
    ``vertices`` (z units, counter-clockwise): the number of eigenvalues of the pencil
    inside it minus the number of ``known`` values inside it.

    det A comes from an LU factorisation at each point, independently of how ``known``
    was obtained. With every eigenvalue deflated, ``g`` is a constant and the contour is
    cheap to follow; a missed eigenvalue is a zero of ``g`` (winding +1), a spurious
    known value a pole (−1). Adaptive steps: each half-step must change arg g by less
    than π/4 and log|g| by less than 1 (a zero or pole near the contour forces small
    steps). Raises :class:`_Unreliable` if an eigenvalue lies on the contour.
    """
    known = np.zeros(0, dtype=complex) if known is None else np.asarray(known, dtype=complex)
    evals = 0
    cache: dict[complex, tuple[float, float]] = {}

    def at(z: complex) -> tuple[float, float]:
        nonlocal evals
        hit = cache.get(z)
        if hit is not None:
            return hit
        evals += 1
        if evals > max_evals:
            raise _Unreliable("too many evaluations")
        try:
            f = p.factor(z)
        except _Singular:
            raise _Unreliable("an eigenvalue lies on the contour") from None
        dz = z - known
        if np.any(dz == 0):
            raise _Unreliable("a known eigenvalue lies on the contour")
        ph = f.phase() - float(np.sum(np.angle(dz)))
        mag = float(np.sum(np.log(np.abs(f.diag)))) - float(np.sum(np.log(np.abs(dz))))
        cache[z] = (ph, mag)
        return cache[z]

    def wrap(d: float) -> float:
        return (d + math.pi) % (2 * math.pi) - math.pi

    total = 0.0
    nv = len(vertices)
    for k in range(nv):
        a, b = complex(vertices[k]), complex(vertices[(k + 1) % nv])
        ts = np.linspace(0.0, 1.0, 17)
        # segments [t0, t1] along the edge, processed from a to b
        stack = [(float(ts[i]), float(ts[i + 1])) for i in range(len(ts) - 1)][::-1]
        while stack:
            t0, t1 = stack.pop()
            tm = 0.5 * (t0 + t1)
            (p0, m0), (pm, mm), (p1, m1) = (at(a + t * (b - a)) for t in (t0, tm, t1))
            d1, d2 = wrap(pm - p0), wrap(p1 - pm)
            if (abs(d1) < math.pi / 4 and abs(d2) < math.pi / 4
                    and abs(mm - m0) < 1.0 and abs(m1 - mm) < 1.0):
                total += d1 + d2
            else:
                if t1 - t0 < 1e-13:
                    raise _Unreliable("an eigenvalue lies on the contour")
                stack.append((tm, t1))
                stack.append((t0, tm))
    turns = total / (2 * math.pi)
    count = int(round(turns))
    if abs(turns - count) > 0.05:
        raise _Unreliable(f"winding number {turns:.3f} is not an integer")
    return count


def _region(lo: float, hi: float, slope: float = 1.0) -> list[complex]:
    """The search trapezoid T = {lo ≤ Im z ≤ hi, |Re z| ≤ slope·Im z} (z units),
    counter-clockwise."""
    return [lo * (slope + 1j), hi * (slope + 1j), hi * (-slope + 1j), lo * (-slope + 1j)]


def _inside(poly: Sequence[complex], z: complex, rtol: float = 0.0) -> bool:
    """Point in convex counter-clockwise polygon (boundary included within rtol·|z|)."""
    n = len(poly)
    tol = rtol * abs(z)
    for k in range(n):
        a, b = poly[k], poly[(k + 1) % n]
        e = b - a
        cross = e.real * (z - a).imag - e.imag * (z - a).real
        if cross < -tol * abs(e):
            return False
    return True


def _clip(poly: Sequence[complex], axis: str, value: float, keep_below: bool) -> list[complex]:
    """Sutherland–Hodgman clip of a convex polygon by ``Re z ≤ value`` (axis "x") or
    ``Im z ≤ value`` (axis "y"); ``keep_below=False`` keeps the other side."""
    def coord(z: complex) -> float:
        return z.real if axis == "x" else z.imag

    def keep(z: complex) -> bool:
        return coord(z) <= value if keep_below else coord(z) >= value

    out: list[complex] = []
    n = len(poly)
    for k in range(n):
        a, b = poly[k], poly[(k + 1) % n]
        if keep(a):
            out.append(a)
        if keep(a) != keep(b):
            t = (value - coord(a)) / (coord(b) - coord(a))
            out.append(a + t * (b - a))
    return out
