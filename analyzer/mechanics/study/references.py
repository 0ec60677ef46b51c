"""The reference lines of a veering diagram: each configuration's f0 and its bare beam's frequencies."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..lumped import lumped_modes
from ..solve import represented_beam
from ..paths import apply_beam, sprung_arrays
from .solve import StudyContext

#: bare-beam frequencies drawn up to this × max_cpm
BARE_MARGIN = 1.0


def config_references(ctx: StudyContext, values: np.ndarray, cache: dict) -> dict:
    """For configurations ``values`` [C, P]: ``x`` and ``y`` (the first two paths' values, ``y``
    NaN with one path), ``f0_cpm`` [C, S] (each sprung mass's f0 = sqrt(K/m)/2π·60) and
    ``bare_cpm`` [C, B] (the bare beam's natural frequencies up to max_cpm, NaN-padded to the
    most any beam has; B ≤ the beam's elastic modes). ``cache``: bare frequencies by beam."""
    C = values.shape[0]
    beam_cols = [j for j, p in enumerate(ctx.paths) if p.on_beam]
    keys = [tuple(values[k, beam_cols].tolist()) for k in range(C)] if beam_cols else [()] * C
    f0 = np.full((C, len(ctx.model.sprung_masses)), np.nan)
    for key in sorted(set(keys)):
        idx = np.array([k for k in range(C) if keys[k] == key])
        beam = apply_beam(ctx.model.beam, ctx.paths, values[idx[0]]) if beam_cols else ctx.model.beam
        with np.errstate(all="ignore"):
            sp = sprung_arrays(ctx.model, beam, ctx.paths, values[idx])
            f0[idx] = np.sqrt(sp.K / sp.mass) * 60.0 / (2.0 * math.pi)
        if key not in cache:
            top = None if ctx.max_cpm is None else BARE_MARGIN * ctx.max_cpm
            if ctx.method == "analog":  # the beam the circuit represents (given alpha, beta)
                beam = represented_beam(replace(ctx.model, beam=beam))
            cache[key] = np.array([m.cpm for m in lumped_modes(beam, (), max_cpm=top)])
    # every beam of one study has the same DOFs: at most 2N + 1 − 2 elastic modes
    width = 2 * ctx.model.beam.sections + 1
    bare_arr = np.full((C, width), np.nan)
    for k in range(C):
        b = cache[keys[k]]
        bare_arr[k, : b.size] = b
    return {"x": values[:, 0].astype(float),
            "y": values[:, 1].astype(float) if values.shape[1] > 1 else np.full(C, np.nan),
            "f0_cpm": f0, "bare_cpm": bare_arr}
