"""The HTML report's forced-response section, for models with ``[[force]]`` entries.

At the model's ``[forced] rpm`` list or, without one, at each (damped) natural frequency
of the modes table (an undamped model is unbounded there: its band is swept instead and
the response peaks are drawn): the steady response by both methods (``lumped`` and
``analog``, :mod:`analyzer.mechanics.forced`), their largest difference, a table of the
peak amplitudes and the amplitude-profile figure (the TMB report's Figure 6).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

#: the report shows displacements in mils (0.001 in), as vibration surveys do
UNITS = "mils"
#: points of the band swept for an undamped model without an rpm list
BAND_POINTS = 400


def forced_section(k: int, slug: str, model, modes: list, files: dict[str, bytes], say: Callable[[str], None],
                   table: Callable[..., str], figure: Callable[[str, str], str]) -> str:
    """HTML of the section (heading, notes, table, figure); the figure is added to
    ``files`` (name -> PNG bytes).

    ``modes``: the modes table's lumped modes (their frequencies are used without an rpm
    list); ``table``, ``figure``: the report's table and figure helpers (they escape).
    """
    from ..mechanics.forced import forced_response, response_peaks, sprung_names
    from .forced_plots import forced_figure
    from .plots import png_bytes

    band = False
    if model.forced_rpm:
        cpm = np.array(model.forced_rpm)
        where = "at the model's speeds ([forced] rpm; a force at R rpm has R cpm)"
    elif model.damped:
        cpm = np.array([m.cpm for m in modes])
        where = "at each damped natural frequency of the modes table (lumped)"
    else:
        top = 1.05 * modes[-1].cpm
        cpm = np.linspace(top / BAND_POINTS, top, BAND_POINTS)
        band = True
        where = (f"over 0 .. {top:.6g} cpm ({BAND_POINTS} points): the model is undamped, so the response is "
                 "unbounded at its natural frequencies; the profiles are those of the band's response peaks")
    say("forced response (lumped, banded solve)")
    lumped = forced_response(model, cpm, method="lumped")
    say("forced response (analog, the circuit driven by current sources)")
    analog = forced_response(model, cpm, method="analog")
    scale = np.max(np.abs(lumped.hull), axis=1)
    diff = float(np.max(np.max(np.abs(analog.hull - lumped.hull), axis=1) / scale))
    hull, sprung = lumped.values("displacement", UNITS)
    ahull, _ = analog.values("displacement", UNITS)
    names = sprung_names(model)
    shown = response_peaks(lumped.hull) if band else np.arange(cpm.size)
    rows = []
    for i in shown:
        amp = np.abs(hull[i])
        j = int(np.argmax(amp))
        rows.append([f"{cpm[i]:.2f}", f"{amp[j]:.4g}", str(j), f"{model.beam.x[j]:.2f}",
                     f"{np.degrees(np.angle(hull[i, j])):.1f}", f"{np.abs(ahull[i, j]):.4g}"]
                    + [f"{abs(sprung[i, s]):.4g}" for s in range(len(names))])
    forces = "; ".join(f"force {j + 1}: {f.description}" for j, f in enumerate(model.forces))
    damping = (f"hull loss factor η = {model.loss_factor:g} (every beam stiffness k·(1 + jη))"
               if model.loss_factor else "no hull loss factor")
    dampers = [i + 1 for i, s in enumerate(model.sprung_masses) if s.damping is not None]
    if dampers:
        damping += "; dampers on sprung mass " + ", ".join(f"#{i}" for i in dampers)
    notes = (f"{forces}. Damping: {damping}. Response {where}. Both methods: lumped (the dynamic stiffness "
             f"K(1 + jη) + jωC − ω²M, banded LU) and analog (the compiled circuit driven by currents λν·F, "
             f"hysteretic inductors L/(1 + jη)); largest difference over the frequencies "
             f"{diff:.1e} of the peak. Phases in degrees from force 1; amplitudes in {UNITS} (0.001 in).")
    head = (["cpm", f"peak ({UNITS}, lumped)", "station", "x (ft)", "phase (deg)", f"peak ({UNITS}, analog)"]
            + [f"|{n}| ({UNITS})" for n in names])
    html = ["<h3>Forced response</h3>",
            table(f"forced-{k}", "Forced response: largest displacement along the hull", head, rows, notes)]
    name = f"{slug}-forced.png"
    natural = [m.cpm for m in modes]
    fig = forced_figure(lumped, quantity="displacement", units=UNITS,
                        title=f"{model.title}: forced displacement (lumped)", band=band,
                        natural_cpm=natural, natural_label="natural frequency (lumped)",
                        profiles=list(shown))
    files[name] = png_bytes(fig)
    html.append(figure(name, "Amplitude profiles along the hull (the TMB report's Figure 6): the in-phase "
                             "profile, its envelope ±|y|, nodes, force stations and sprung masses"))
    return "\n".join(html)
