"""A self-contained HTML report of beam / sprung-mass models (``analyzer report``).

:func:`report_files` renders it (name -> bytes); the command writes those through the one
output writer.

The report is a folder: ``index.html`` and the PNG figures beside it, readable
offline (inline CSS, no scripts, no external resources). Per model:

- a summary of the beam, the scaling and the sprung masses;
- the analog circuit's component table in electrical units (µF, H, turns ratios),
  as the TMB report's Table 3 lists them, read from the compiled circuit itself,
  with the report's settings beside them for the shipped GOPHER MARINER models;
- the natural frequencies by every applicable method (analog, lumped, exact) side by
  side with percent differences, and the published values where there are some;
- for each station carrying a sprung mass, the receptance intersections against
  the analog's modes of the beam with that station's sprung masses alone (like for
  like: with sprung masses at several stations the full model is another system);
- the mode-shape figure (with vs without the sprung masses) and the receptance
  figure of every sprung-mass station (station 0 for a bare beam).

Percent differences are 100·(a − b)/b with b named in the column heading.

Writing is all-or-nothing, through the one output writer
(:meth:`analyzer.output.files.Outputs.folder`): every file is rendered first, then all
are written together with a manifest (``.analyzer-manifest.json``) naming them. A rerun
replaces exactly the files of the previous report and refuses a folder holding anything
else, naming the file. (A report written before manifests existed is recognised by its
``index.html`` and the figures it shows.)
"""
from __future__ import annotations

import html
import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from ..errors import AnalyzerError
from ..inputs import InputReader

GENERATOR = "analyzer report"
_MARKER = f'<meta name="generator" content="{GENERATOR}">'

Progress = Callable[[str], None]


class ReportError(AnalyzerError):
    """The report cannot be written (target folder problems)."""


# ---------------------------------------------------------------------------
# formatting
# ---------------------------------------------------------------------------
def _e(text: object) -> str:
    return html.escape(str(text), quote=True)


def _num(x: float | None, digits: int = 4) -> str:
    """A number for a table cell ('' for missing)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return f"{x:.{digits}f}"


def _sig(x: float | None, digits: int = 5) -> str:
    if x is None:
        return ""
    return f"{x:.{digits}g}"


def _pct(a: float | None, b: float | None) -> str:
    """100·(a − b)/b, signed; tiny values in scientific notation so they stay honest."""
    if a is None or b is None or b == 0:
        return ""
    p = 100.0 * (a - b) / b
    if p == 0:
        return "0"
    return f"{p:+.1e}" if abs(p) < 1e-3 else f"{p:+.3f}"


def _table(table_id: str, caption: str, head: Sequence[str], rows: Sequence[Sequence[str]],
           note: str = "") -> str:
    """An HTML table; ``rows`` hold already formatted (unescaped) cell texts."""
    out = [f'<table id="{_e(table_id)}">', f"<caption>{_e(caption)}</caption>",
           "<thead><tr>" + "".join(f"<th>{_e(h)}</th>" for h in head) + "</tr></thead>", "<tbody>"]
    for r in rows:
        out.append("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in r) + "</tr>")
    out.append("</tbody></table>")
    if note:
        out.append(f'<p class="note">{_e(note)}</p>')
    return "\n".join(out)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower() or "model"


# ---------------------------------------------------------------------------
# per-model content
# ---------------------------------------------------------------------------
@dataclass
class _Methods:
    """Modes by method (first n each); ``notes`` says why a method is missing."""

    modes: dict[str, list] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)


def _description(text: str) -> str:
    """The model file's ``description`` (its TOML ``text``, already validated by load_model)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError:  # pragma: no cover - load_model has read it
        return ""
    d = doc.get("description", "")
    return d if isinstance(d, str) else ""


def _solve_all(model, n_modes: int, say: Progress) -> _Methods:
    from ..mechanics.banded import banded_modes
    from ..mechanics.lumped import lumped_modes
    from ..mechanics.solve import represented_beam, solve_modes

    out = _Methods()
    damped = model.damped
    say("lumped modes (K - w^2 M)")
    eta = model.loss_factor
    if damped:  # complex modes, dense (size-checked)
        out.modes["lumped"] = lumped_modes(model.beam, model.sprung_masses, loss_factor=eta)[:n_modes]
        rep = lumped_modes(represented_beam(model), model.sprung_masses, loss_factor=eta)
    else:  # the first n by the band solver
        out.modes["lumped"] = banded_modes(model.beam, model.sprung_masses, n_modes=n_modes)
        rep = banded_modes(represented_beam(model), model.sprung_masses, n_modes=n_modes)
    say("analog modes (compiled circuit, resonance finder)")
    top = rep[min(n_modes, len(rep)) - 1].cpm
    out.modes["analog"] = solve_modes(model, "analog", max_cpm=1.02 * top)[:n_modes]
    if damped:
        what = "dampers" if not eta else ("a hull loss factor" if not model.has_dampers
                                          else "dampers and a hull loss factor")
        out.notes["exact"] = ("exact, converged: not applicable (the continuous theory and the refinement "
                              f"here are undamped; this model has {what})")
    elif model.beam.is_uniform:
        from ..mechanics.continuous import timoshenko_model_modes

        say("exact modes (continuous beam theory, Wittrick-Williams)")
        out.modes["exact"] = timoshenko_model_modes(model, n_modes=n_modes)
    else:
        from ..mechanics.converged import converged_model_modes

        say("converged modes (refined lumped models, Richardson extrapolation)")
        out.modes["converged"] = converged_model_modes(model, n_modes=n_modes)
        out.notes["exact"] = ("exact: not applicable (continuous theory covers uniform beams; this beam is a "
                              "station table): the converged column is the continuum limit of the table's "
                              "interpolated distributions (docs/theory.md §5.7), with its error estimate")
    return out


def _summary_table(k: int, path: Path, model, description: str) -> str:
    b, sc = model.beam, model.scaling
    kind = (f"uniform: EI = {b.EI:.6g} ton-ft², μ = {b.mu:.6g} ton-sec²/ft²" if b.is_uniform
            else f"station table ({b.source or 'inline'})")
    rows = [
        ("model file", str(path)),
        ("description", description or "—"),
        ("beam", kind),
        ("sections N", str(b.sections)),
        ("length l (ft)", _sig(b.length, 6)),
        ("station spacing Δx (ft)", _sig(b.dx, 6)),
        ("total beam mass (ton-sec²/ft)", _sig(b.total_mass, 6)),
        ("shear flexibility", "yes (Δx/KAG per segment)" if b.has_shear else "no (bending only)"),
        ("rotary inertia", "yes" if b.has_rotary_inertia else "no"),
        ("sprung masses", str(len(model.sprung_masses))),
        ("scaling λ (F per ton-sec²/ft)", _sig(sc.lam, 6)),
        ("scaling ν (ω'/ω)", _sig(sc.nu, 6)),
        ("scaling τ (ft)", _sig(sc.tau, 6)),
        ("α (H per (ton-ft)⁻¹); derived τ²/(λν²)", f"{sc.alpha:.6g}; {sc.alpha_derived:.6g}"),
        ("β (H per ft/ton); derived 1/(λν²)", f"{sc.beta:.6g}; {sc.beta_derived:.6g}"),
    ]
    return _table(f"summary-{k}", "Model summary", ("quantity", "value"), rows)


def _sprung_table(k: int, model, compiled, published) -> str:
    if not model.sprung_masses:
        return ""
    c = compiled.circuit
    pub = published.sprung if published is not None else ()
    head = ["#", "name", "station", "m (ton-sec²/ft)", "fraction of station mass", "K (ton/ft)",
            "f0 (cpm)", "(m_s)' = Cs (µF)", "(1/K)' = Lk (H)"]
    if pub:
        head += ["report (m_s)' (µF)", "Cs − report (%)", "report (1/K)' (H)", "Lk − report (%)"]
    rows = []
    for i, s in enumerate(model.sprung_masses):
        cs = c[f"Cs{i}"].value * 1e6
        lk = c[f"Lk{i}"].value
        row = [str(i + 1), s.name or "", str(s.station), _sig(s.mass, 6),
               _sig(s.mass / float(model.beam.masses[s.station]), 4), _sig(s.K, 6), _num(s.f0_cpm, 3),
               _sig(cs, 5), _sig(lk, 5)]
        if pub:
            pc, pl = pub[i] if i < len(pub) else (None, None)
            row += [_sig(pc, 5), _pct(cs, pc), _sig(pl, 5), _pct(lk, pl)]
        rows.append(row)
    return _table(f"sprung-{k}", "Sprung masses and their analog elements", head, rows)


def _component_table(k: int, model, compiled, published) -> str:
    """Table 3 of the report: the analog's settings, read from the compiled circuit."""
    b = model.beam
    c = compiled.circuit
    n = b.sections
    pub_m = published.mass_uF if published is not None else None
    pub_b = published.bending_H if published is not None else None
    pub_s = published.shear_H if published is not None else None
    pub_t = published.turns_ratio if published is not None else None
    rot = b.rotary_inertia is not None and any(f"Cj{j}" in c for j in range(n))
    head = ["station n", "m'_n = Cm (µF)"] + (["report (µF)"] if pub_m else [])
    head += ["(Δx/EI)'_n = Lb (H)"] + (["report (H)"] if pub_b else [])
    head += ["segment k"]
    if b.has_shear:
        head += ["(Δx/KAG)'_k = Ls (H)"] + (["report (H)"] if pub_s else [])
    head += ["transformer Nt ratio"] + (["report ratio"] if pub_t else [])
    if rot:
        head += ["J'_k = Cj (µF)"]
    rows = []
    for i in range(n + 1):
        row = [str(i), _sig(c[f"Cm{i}"].value * 1e6, 5)]
        if pub_m:
            row.append(_sig(pub_m[i], 5))
        interior = 1 <= i <= n - 1
        row.append(_sig(c[f"Lb{i}"].value, 5) if interior else "")
        if pub_b:
            row.append(_sig(pub_b[i - 1], 5) if interior else "")
        seg = i < n
        row.append(str(i) if seg else "")
        if b.has_shear:
            row.append(_sig(c[f"Ls{i}"].value, 5) if seg else "")
            if pub_s:
                row.append(_sig(pub_s[i], 5) if seg else "")
        row.append(_sig(c[f"Nt{i}"].ratio, 6) if seg else "")
        if pub_t:
            row.append(_sig(pub_t[i], 6) if seg else "")
        if rot:
            row.append(_sig(c[f"Cj{i}"].value * 1e6, 5) if seg and f"Cj{i}" in c else "")
        rows.append(row)
    note = ("Capacitors to ground at the station nodes (masses), inductors between the rotation nodes "
            "(bending flexibility at the interior stations), ideal transformers per segment (lever arm Δx/τ)"
            + (", shear inductors in series with the transformer windings" if b.has_shear else "")
            + ". Values are those of the compiled circuit (analyzer build).")
    if pub_m:
        note += " 'report' columns: the settings printed in the TMB report."
    return _table(f"components-{k}", "Analog circuit components (electrical units, cf. the report's Table 3)",
                  head, rows, note)


def _modes_table(k: int, methods: _Methods, published, n_modes: int, sections: int,
                 sprung: bool = False, damped: bool = False) -> str:
    an = methods.modes.get("analog", [])
    lu = methods.modes.get("lumped", [])
    ref_name = "exact" if "exact" in methods.modes else "converged"
    ex = methods.modes.get(ref_name)
    pub_cols = list(published.frequencies_cpm.items()) if published is not None else []
    head = ["mode", "nodes"]
    if sprung:
        head += ["sprung KE (%)", "added"]
    head += ["analog (cpm)", "lumped (cpm)", "analog − lumped (%)"]
    if damped:
        head += ["ζ analog", "ζ lumped", "Q lumped"]
    if ex is not None:
        head += [f"{ref_name} (cpm)"] + (["± estimate (cpm)"] if ref_name == "converged" else [])
        head += [f"lumped − {ref_name} (%)", f"analog − {ref_name} (%)"]
    for label, _ in pub_cols:
        against = published.compare_with.get(label, "analog")
        head += [f"{label} (cpm)", f"{against} − {label} (%)"]
    rows = []
    # the lumped model (and its analog) has N - 1 + S elastic modes; continuous theory has
    # infinitely many: a row per lumped/analog mode
    count = min(max(len(an), len(lu)), n_modes)

    def cpm(lst, i):
        return lst[i].cpm if lst is not None and i < len(lst) else None

    for i in range(count):
        a, l = cpm(an, i), cpm(lu, i)
        mode = an[i] if i < len(an) else lu[i]
        row = [str(i + 1), "—" if mode.nodes is None else str(mode.nodes)]
        if sprung:
            row += [f"{100 * mode.sprung_energy_fraction:.1f}",
                    "added, hull at rest" if mode.hull_at_rest else ("added" if mode.added else "")]
        row += [_num(a), _num(l), _pct(a, l)]
        if damped:
            za = an[i].damping_ratio if i < len(an) else None
            zl = lu[i].damping_ratio if i < len(lu) else None
            ql = lu[i].q if i < len(lu) else None
            row += [_sig(za, 6), _sig(zl, 6), "∞" if ql == math.inf else _sig(ql, 5)]
        if ex is not None:
            e = cpm(ex, i)
            row += [_num(e)]
            if ref_name == "converged":
                row += [_sig(ex[i].error_estimate_cpm, 2) if i < len(ex) else ""]
            row += [_pct(l, e), _pct(a, e)]
        for label, values in pub_cols:
            p = values[i] if i < len(values) else None
            ours = {"analog": a, "lumped": l, "exact": cpm(methods.modes.get("exact"), i)}[
                published.compare_with.get(label, "analog")]
            row += [_sig(p, 6) if p is not None else "", _pct(ours, p)]
        rows.append(row)
    notes = list(methods.notes.values())
    notes.append("analog: the compiled circuit's resonances (f_mech = f_elec/ν); lumped: the same "
                 f"{sections}-section model solved as K − ω²M; exact: continuous theory; converged: the lumped "
                 "model refined to N·2^k sections and Richardson-extrapolated. Published values are readings of the "
                 "1950s analyzer, with its component errors: shown side by side, not fitted.")
    if damped:
        notes.append("With dampers or a hull loss factor, analog and lumped give the damped natural frequency "
                     "Im(s)/2π of each complex mode; ζ = σ/|s| and Q = 1/(2ζ) (∞: the dampers do not move in "
                     "that mode).")
    else:
        notes.append("Frequencies are undamped natural frequencies.")
    if sprung:
        notes.append("sprung KE: the sprung masses' share of the mode's kinetic energy; added: more than half of it, "
                     "the mode a sprung mass adds (the report's Mode 3a), which explains two modes with the same "
                     "number of nodes; nodes — : the hull is at rest (the sprung masses' own mode).")
    return _table(f"modes-{k}", "Natural frequencies by method", head, rows, " ".join(notes))


def _intersections_table(k: int, curves, analog) -> str:
    """Equation 3 at one station against the analog's modes of the beam with *that
    station's* sprung masses only (like for like: the intersections know nothing of
    sprung masses elsewhere). Both lists are complete in the band, so they pair in order."""
    rows = []
    kinds = ([(f, "intersection") for f in curves.intersections_cpm]
             + [(f, "unchanged (node at the station)") for f in curves.unchanged_cpm]
             + [(f, "sprung masses only (hull at rest)") for f in curves.sprung_only_cpm])
    kinds.sort()
    paired = len(analog) == len(kinds)
    for i, (f, how) in enumerate(kinds):
        near = (analog[i] if paired else min(analog, key=lambda m: abs(m.cpm - f))) if analog else None
        rows.append([_num(f), how, _num(near.cpm if near else None), _pct(f, near.cpm if near else None)])
    others = len(curves.other_sprung)
    note = (f"The station's sprung masses only: the analog's modes in the last column are those of the beam "
            f"carrying the sprung mass(es) at station {curves.station} alone"
            + (f" ({others} sprung mass(es) elsewhere left out of both)" if others else "")
            + f". {curves.count} natural frequencies up to {curves.frequency_cpm[-1]:.6g} cpm by the inertia count "
              "of K − ω²M, every one found in a bracket that count proves.")
    if curves.damped_ignored:
        note += " Dampers ignored on both sides (Equation 3 is undamped)."
    if curves.model.loss_factor:
        note += " The hull loss factor is ignored on both sides (undamped natural frequencies)."
    return _table(f"intersections-{k}-{curves.station}",
                  f"Receptance intersections at station {curves.station} (Equation 3 on the analog) "
                  "against the analog's modes of the beam with this station's sprung masses",
                  ("natural frequency (cpm)", "found as", "analog mode, this station's sprung masses (cpm)",
                   "difference (%)"), rows, note)


# ---------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------
def _modes_figure(model, methods: _Methods, say: Progress) -> tuple[str, bytes]:
    from . import plots
    from ..mechanics.receptance import bare_model
    from ..mechanics.shapes import match_modes
    from ..mechanics.solve import solve_modes

    modes = methods.modes["analog"] or methods.modes["lumped"]
    method = "analog" if methods.modes["analog"] else "lumped"
    compare = None
    label = ""
    if model.sprung_masses:
        say("bare-beam modes for the comparison figure")
        bare = solve_modes(bare_model(model), method, max_cpm=1.3 * modes[-1].cpm)
        compare = [None if j is None else bare[j] for j in match_modes(modes, bare)]
        label = "bare beam"
    fig = plots.mode_shapes_figure(
        modes, title=f"{model.title}: mode shapes ({method})",
        label="with sprung masses" if model.sprung_masses else "mode shape",
        sprung_stations=[s.station for s in model.sprung_masses], compare=compare, compare_label=label)
    what = "with (solid) and without (dashed) the sprung masses, paired by shape" if compare else ""
    return f"Mode shapes ({method}) {what}".strip(), plots.png_bytes(fig)


def _response_figure(model, curves) -> tuple[str, bytes]:
    from . import plots

    fig = plots.response_figure(curves, title=f"{model.title}: point receptance at station {curves.station}")
    return (f"Point receptance of the bare beam at station {curves.station} from the analog"
            + (", the sprung masses' receptances and their intersections (natural frequencies); "
               "effective mass below" if curves.sprung else "")), plots.png_bytes(fig)


def _figure(file: str, caption: str) -> str:
    return (f'<figure><img src="{_e(file)}" alt="{_e(caption)}">'
            f"<figcaption>{_e(caption)}</figcaption></figure>")


# ---------------------------------------------------------------------------
# page
# ---------------------------------------------------------------------------
_CSS = """
body { font-family: Georgia, 'Times New Roman', serif; max-width: 1250px; margin: 2em auto;
       padding: 0 1em; color: #222; line-height: 1.4; }
h1 { font-size: 1.6em; } h2 { font-size: 1.3em; border-bottom: 1px solid #999; margin-top: 2em; }
h3 { font-size: 1.05em; margin-top: 1.5em; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.85em; }
caption { text-align: left; font-weight: bold; padding: 0.3em 0; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: right; }
th { background: #eef1f5; } td:first-child, th:first-child { text-align: left; }
#toc td, table[id^="summary"] td { text-align: left; }
p.note { font-size: 0.8em; color: #555; max-width: 60em; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #444; }
"""


def _page(sections: list[tuple[str, str, str]], models: Sequence[Path]) -> str:
    toc = "".join(f'<li><a href="#{_e(a)}">{_e(t)}</a></li>' for a, t, _ in sections)
    body = "\n".join(s for _, _, s in sections)
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
{_MARKER}
<title>Network-analyzer emulation report</title>
<style>{_CSS}</style>
</head>
<body>
<h1>Natural modes of beams with sprung masses: network-analyzer emulation</h1>
<p>Models: {_e(", ".join(str(p) for p in models))}. Frequencies in cycles per minute (cpm); masses in
ton-sec²/ft, flexibilities in (ton-ft)⁻¹ and ft/ton, springs in ton/ft; electrical values in µF, H.</p>
<ol>{toc}</ol>
{body}
</body>
</html>
"""


def _model_section(k: int, path: Path, model, description: str, files: dict[str, bytes], n_modes: int,
                   say: Progress) -> tuple[str, str, str]:
    """The HTML section of model ``k``; its figures are added to ``files`` (name -> PNG)."""
    from ..mechanics.compile import compile_model
    from ..mechanics.published import published_for
    from ..mechanics.receptance import response_curves

    compiled = compile_model(model)
    published = published_for(model)
    methods = _solve_all(model, n_modes, say)
    slug = f"{k}-{_slug(path.stem)}"
    parts = [f'<h2 id="{_e(slug)}">{k}. {_e(model.title)}</h2>',
             _summary_table(k, path, model, description)]
    if published is not None:
        parts.append(f'<p class="note">Recognised as a shipped GOPHER MARINER model: {_e(published.description)}.</p>')
    parts.append(_sprung_table(k, model, compiled, published))
    parts.append("<h3>Analog circuit</h3>")
    parts.append(_component_table(k, model, compiled, published))
    parts.append("<h3>Natural frequencies</h3>")
    damped = model.damped
    parts.append(_modes_table(k, methods, published, n_modes, model.beam.sections,
                              sprung=bool(model.sprung_masses), damped=damped))

    stations = sorted({s.station for s in model.sprung_masses}) or [0]
    figures = []
    say("mode-shape figure")
    name = f"{slug}-modes.png"
    caption, files[name] = _modes_figure(model, methods, say)
    figures.append(_figure(name, caption))
    for st in stations:
        say(f"receptance at station {st} (analog sweep, intersections)")
        curves = response_curves(model, st)
        if curves.sprung:
            say(f"analog modes of the beam with the sprung mass(es) at station {st} only")
            parts.append(_intersections_table(k, curves, _station_analog(model, st, curves)))
        name = f"{slug}-response-station{st}.png"
        caption, files[name] = _response_figure(model, curves)
        figures.append(_figure(name, caption))
        if len(curves.sprung) == 1:
            say(f"Appendix F at station {st}")
            table, fig = _appendix_f(k, model, curves, f"{slug}-appendix-f-station{st}.png", files)
            parts.append(table)
            if fig:
                figures.append(fig)
    parts.append("<h3>Figures</h3>")
    parts.extend(figures)
    if model.forces:
        from .report_forced import forced_section

        parts.append(forced_section(k, slug, model, methods.modes["lumped"], files, say, _table, _figure))
    return slug, model.title, "\n".join(p for p in parts if p)


def _appendix_f(k: int, model, curves, name: str, files: dict[str, bytes]) -> tuple[str, str]:
    """The report's Appendix F at one station: a table and Figure 13 (added to ``files``
    as ``name``), or a note why not."""
    from . import plots
    from ..errors import ModelError
    from ..mechanics.appendix_f import appendix_f

    st = curves.station
    try:
        corr = appendix_f(model, st, curves)
    except ModelError as exc:
        return f'<p class="note">Appendix F at station {st}: not applicable ({_e(exc.message)}).</p>', ""
    ex = corr.exact_cpm
    rows = [["analog intersection (Curve B)", _num(corr.analog_cpm), _pct(corr.analog_cpm, ex)],
            ["corrected: the line from (f0, 0) through it, extended to Curve A", _num(corr.corrected_cpm),
             _pct(corr.corrected_cpm, ex)],
            [f"Equation 3 on Curve A ({corr.reference})", _num(ex), ""]]
    ref = ("exact theory" if corr.reference == "exact" else
           f"the converged lumped model ({corr.sections[-1]} sections, extrapolated; estimates "
           f"±{corr.corrected_error_cpm:.1g} and ±{corr.exact_error_cpm:.1g} cpm)")
    table = _table(f"appendix-f-{k}-{st}", f"Appendix F at station {st}: the added-mode frequency corrected",
                   ("", "cpm", "− Equation 3 (%)"), rows,
                   f"The report's graphical correction (its Figure 13): Curve A is the bare beam by {ref}, "
                   f"Curve B the analog's; f0 = {corr.f0_cpm:.4g} cpm.")
    fig = plots.appendix_f_figure(corr, title=f"{model.title}: Appendix F at station {st} (the report's Figure 13)")
    files[name] = plots.png_bytes(fig)
    return table, _figure(name, f"Appendix F at station {st}: Curve A (reference bare beam), Curve B (analog), "
                                     "the sprung mass's curve and the line from (f0, 0) through the analog "
                                     "intersection, extended to Curve A (the report's Figure 13)")


def _station_analog(model, station: int, curves) -> list:
    """The analog's (undamped) modes of the beam with the sprung masses of ``station``
    alone, up to the top of the intersections' band."""
    from ..mechanics.intersections import replace_undamped
    from ..mechanics.model import Model
    from ..mechanics.solve import solve_modes

    here = tuple(replace_undamped(s) for s in model.sprung_masses if s.station == station)
    sub = Model(f"{model.title} (station {station} only)", model.beam, here, model.scaling)
    return solve_modes(sub, "analog", max_cpm=float(curves.frequency_cpm[-1]))


def adopt_legacy_report(folder: str) -> set[str]:
    """The files of a report written before manifests existed: ``index.html`` with this
    generator's marker, and the figures it shows (plain names beside it). Empty if the
    folder holds no such report. (For :meth:`~analyzer.output.files.Outputs.folder`.)"""
    index = os.path.join(folder, "index.html")
    try:
        text = InputReader(limit=16 * 2**20).read(index).text
    except AnalyzerError:
        return set()
    if _MARKER not in text[:2000]:
        return set()
    names = set(re.findall(r'<img src="([^"/\\]+)"', text))
    return {"index.html"} | {html.unescape(n) for n in names}


def report_files(models: Sequence[tuple[Path, object, str]], *, n_modes: int = 8,
                 progress: Progress | None = None) -> dict[str, bytes]:
    """The report's files, name -> bytes: ``index.html`` and its PNG figures.

    ``models``: ``(path, Model, TOML text)`` of each model file, as loaded (the text
    gives the description). ``n_modes``: modes per table; ``progress`` receives one line
    per step. Nothing is written here.
    """
    say = progress or (lambda _msg: None)
    if n_modes < 1:
        raise ReportError(f"modes: need at least 1, got {n_modes}")
    files: dict[str, bytes] = {}
    sections = []
    for k, (path, model, text) in enumerate(models, 1):
        def step(msg: str, _k: int = k, _p: Path = path) -> None:
            say(f"[{_k}/{len(models)}] {_p}: {msg}")
        sections.append(_model_section(k, path, model, _description(text), files, n_modes, step))
    files["index.html"] = _page(sections, [p for p, _, _ in models]).encode("utf-8")
    return files


__all__ = ["GENERATOR", "ReportError", "adopt_legacy_report", "report_files"]
