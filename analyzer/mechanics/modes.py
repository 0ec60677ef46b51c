"""The :class:`Mode` result type and the normalisation shared by every method.

Normalisation (the same for ``analog``, ``lumped`` and ``exact``):

- the shape is the displacement at the stations 0..N, scaled so that the largest
  |y| is 1; the sprung masses' displacements get the same factor (so they may
  exceed 1);
- sign: the first station whose |y| exceeds :data:`SIGN_THRESHOLD` (after the
  scaling) is positive. For a free-free beam that is station 0 in practice (a free
  end always moves in an elastic mode); the threshold keeps round-off at a node
  from flipping the sign;
- nodes: sign changes along the stations, ignoring values with
  |y| ≤ :data:`NODE_THRESHOLD` (a node falling exactly on a station).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

SIGN_THRESHOLD = 1e-3
NODE_THRESHOLD = 1e-9


@dataclass(frozen=True, eq=False)
class Mode:
    """One natural mode of a beam with sprung masses.

    Attributes:
        omega: natural frequency, rad/s (mechanical).
        shape: displacement at stations 0..N [N+1], largest |y| = 1.
        sprung: displacement of each sprung mass [S], same scale as ``shape``.
        nodes: number of sign changes of ``shape`` along the stations.
        method: ``"analog"``, ``"lumped"`` or ``"exact"``.
    """

    omega: float
    shape: np.ndarray
    sprung: np.ndarray = field(default_factory=lambda: np.zeros(0))
    nodes: int = 0
    method: str = ""

    @property
    def hz(self) -> float:
        """Frequency in Hz."""
        return self.omega / (2.0 * math.pi)

    @property
    def cpm(self) -> float:
        """Frequency in cycles per minute."""
        return 60.0 * self.hz

    def to_dict(self) -> dict:
        """Plain JSON-friendly form."""
        return {
            "frequency_cpm": self.cpm,
            "frequency_hz": self.hz,
            "omega_rad_s": self.omega,
            "nodes": self.nodes,
            "shape": [float(v) for v in self.shape],
            "sprung": [float(v) for v in self.sprung],
        }


def count_nodes(shape: np.ndarray, threshold: float = NODE_THRESHOLD) -> int:
    """Sign changes along ``shape`` [N+1], ignoring |y| ≤ threshold·max|y|."""
    y = np.asarray(shape, dtype=float)
    scale = float(np.max(np.abs(y))) if y.size else 0.0
    if scale == 0.0:
        return 0
    s = np.sign(y[np.abs(y) > threshold * scale])
    return int(np.count_nonzero(s[1:] != s[:-1]))


def normalise(shape: np.ndarray, sprung: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Scale a real mode so that max|shape| = 1 with the sign rule of this module.

    ``shape`` [N+1] and ``sprung`` [S] are scaled by the same factor.
    """
    y = np.asarray(shape, dtype=float)
    z = np.zeros(0) if sprung is None else np.asarray(sprung, dtype=float)
    peak = float(np.max(np.abs(y)))
    if peak == 0.0 or not math.isfinite(peak):
        return y.copy(), z.copy()
    y = y / peak
    z = z / peak
    first = int(np.flatnonzero(np.abs(y) > SIGN_THRESHOLD)[0])
    if y[first] < 0:
        y, z = -y, -z
    return y, z


def make_mode(omega: float, shape: np.ndarray, sprung: np.ndarray | None, method: str) -> Mode:
    """A normalised :class:`Mode` from a raw real mode vector."""
    y, z = normalise(shape, sprung)
    return Mode(omega=float(omega), shape=y, sprung=z, nodes=count_nodes(y), method=method)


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
