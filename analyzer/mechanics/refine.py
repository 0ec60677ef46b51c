"""Refinement of a station-table beam to any number of sections.

A station table is read as samples of continuous distributions along the beam
(x in ft from station 0):

- mass per length μ(x): m_n/Δx at the interior stations, 2·m_0/Δx and 2·m_N/Δx at
  the ends (they carry half a segment);
- bending flexibility per length 1/EI(x): (Δx/EI)_n/Δx at the interior stations,
  held constant from stations 1 and N−1 out to the free ends;
- shear flexibility per length 1/KAG(x) and rotary inertia per length ρI(x):
  (Δx/KAG)_k/Δx and J_k/Δx at the segment midpoints, held constant beyond the
  first and last midpoints.

Each distribution is the piecewise-linear interpolant of its samples; a refined
beam of N' sections samples them at its own stations and midpoints (mass μΔx',
half at the ends; Δx'/EI at the interior stations; Δx'/KAG and ρI·Δx' per segment).
Every level is then a lumped model of one and the same continuous beam, so the
levels converge to its frequencies as 1/N'² and can be Richardson-extrapolated.
The table is its own level: resampled at its own N it comes back unchanged (the
interpolants pass through the samples), and its stations stay stations at
N' = N·2^k.
"""
from __future__ import annotations

import numpy as np

from ..errors import ModelError
from .model import Beam


def _interp(x_new: np.ndarray, x: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.interp(x_new, x, v)  # constant beyond the samples


def refine_beam(beam: Beam, sections: int) -> Beam:
    """``beam`` resampled to ``sections`` sections (see the module docstring)."""
    if isinstance(sections, bool) or not isinstance(sections, (int, np.integer)) or sections < 2:
        raise ModelError(f"sections: must be an integer >= 2, got {sections!r}")
    n, dx, length = beam.sections, beam.dx, beam.length
    N = int(sections)
    dxn = length / N
    xs = np.arange(n + 1) * dx
    xm = (np.arange(n) + 0.5) * dx
    xs_new = np.arange(N + 1) * dxn
    xm_new = (np.arange(N) + 0.5) * dxn
    mu = beam.masses / dx
    mu[[0, -1]] *= 2.0
    m_new = _interp(xs_new, xs, mu) * dxn
    m_new[[0, -1]] *= 0.5
    b_new = _interp(xs_new[1:-1], xs[1:-1], beam.bending_flexibility / dx) * dxn
    shear = None
    if beam.shear_flexibility is not None:
        shear = _interp(xm_new, xm, beam.shear_flexibility / dx) * dxn
    rot = None
    if beam.rotary_inertia is not None:
        rot = _interp(xm_new, xm, beam.rotary_inertia / dx) * dxn
    return Beam.from_table(m_new, b_new, shear, rot, length=length, source=beam.source)
