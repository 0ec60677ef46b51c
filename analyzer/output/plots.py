"""Figures (matplotlib, headless Agg backend). Imported only by commands that plot.

One style for every figure lives in :func:`style`; each ``*_figure`` function
returns a :class:`matplotlib.figure.Figure` and writes nothing itself; :func:`png_bytes`
renders one for the output writer (:mod:`analyzer.output.files`).
"""
from __future__ import annotations

import math
from typing import Mapping, Sequence

import matplotlib
import matplotlib.ticker  # noqa: F401  (FixedLocator, FuncFormatter)

matplotlib.use("Agg")  # headless: no display needed, ever

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

#: figure width in inches at DPI gives >= 1000 px
DPI = 150
WIDTH_IN = 8.0

_STYLE = {
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
    "font.size": 10,
    "axes.titlesize": 10,
    "axes.labelsize": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "legend.fontsize": 8,
    "legend.frameon": False,
    "lines.linewidth": 1.4,
    "axes.prop_cycle": matplotlib.cycler(
        color=["#1f4e79", "#c0392b", "#2e8b57", "#8e44ad", "#d35400", "#555555"]),
}


def style() -> None:
    """Apply the project's figure style (idempotent)."""
    plt.rcParams.update(_STYLE)


def png_bytes(fig: Figure) -> bytes:
    """Render ``fig`` to PNG bytes (and release it): figures are rendered before any
    output is written, so a rendering failure leaves every file as it was."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def wrap_title(text: str, width: int = 90) -> str:
    """Break a long title into lines of at most ``width`` characters."""
    import textwrap

    return "\n".join(textwrap.wrap(text, width)) if len(text) > width else text


def new_figure(nrows: int = 1, ncols: int = 1, height_in: float = 5.0, **kw):
    style()
    fig, axes = plt.subplots(nrows, ncols, figsize=(WIDTH_IN, height_in), squeeze=False,
                             layout="constrained", **kw)
    return fig, axes


def sweep_figure(frequency_hz: np.ndarray, voltages: Mapping[str, np.ndarray], *,
                 title: str = "", log_x: bool = False,
                 resonances: Sequence[float] | None = None) -> Figure:
    """Bode plot: |V| in dB re 1 V and phase in degrees against frequency (Hz).

    ``voltages`` maps node name to an ``(F,)`` complex array.
    """
    fig, axes = new_figure(2, 1, height_in=6.0, sharex=True)
    ax_mag, ax_ph = axes[0, 0], axes[1, 0]
    tiny = np.finfo(float).tiny
    many = len(voltages) > 8
    for node, v in voltages.items():
        v = np.asarray(v)
        label = None if many else (node if "(" in node else f"v({node})")  # (a probe: as given)
        ax_mag.plot(frequency_hz, 20 * np.log10(np.maximum(np.abs(v), tiny)), label=label)
        ax_ph.plot(frequency_hz, np.degrees(np.angle(v)), label=label)
    if resonances:
        for f in resonances:
            for ax in (ax_mag, ax_ph):
                ax.axvline(f, color="#888888", linestyle=":", linewidth=0.9)
        ax_mag.plot([], [], color="#888888", linestyle=":", label="resonance")
    if log_x:
        ax_mag.set_xscale("log")
    ax_mag.set_ylabel("magnitude (dB re 1 V)")
    ax_ph.set_ylabel("phase (degrees)")
    ax_ph.set_yticks(range(-180, 181, 90))
    ax_ph.set_xlabel("frequency (Hz)")
    ax_mag.set_title(wrap_title(title or "AC sweep"))
    if not many or resonances:
        ax_mag.legend(loc="best")
    return fig


def probe_figure(frequency_hz: np.ndarray, series: Sequence[tuple[str, str, np.ndarray]], *,
                 title: str = "", log_x: bool = False, degrees: bool = False,
                 resonances: Sequence[float] | None = None) -> Figure:
    """The requested quantities against frequency (Hz). ``series``: ``(label, quantity,
    (F,) values)`` with the quantities of :mod:`analyzer.analysis.probes`. Only complex
    values: the Bode plot of :func:`sweep_figure`. Otherwise one panel per unit: dB
    (``vdb``; complex values as 20·log10|v|), phase (``vp``, radians unless ``degrees``;
    complex values too), and the real quantities ``vm vr vi`` in volts."""
    if all(q == "complex" for _, q, _ in series):
        return sweep_figure(frequency_hz, {lab: v for lab, _, v in series},
                            title=title, log_x=log_x, resonances=resonances)
    tiny = np.finfo(float).tiny
    panels: dict[str, list[tuple[str, np.ndarray]]] = {}
    for label, q, v in series:
        v = np.asarray(v)
        label = label if "(" in label else f"v({label})"  # a bare node
        if q == "complex":
            panels.setdefault("db", []).append((label, 20 * np.log10(np.maximum(np.abs(v), tiny))))
            ph = np.angle(v)
            panels.setdefault("phase", []).append((label, np.degrees(ph) if degrees else ph))
        elif q in ("db", "phase"):
            panels.setdefault(q, []).append((label, v))
        else:
            panels.setdefault("volts", []).append((label, v))
    units = {"db": "dB", "phase": "phase (degrees)" if degrees else "phase (radians)", "volts": "value (V or A)"}
    keys = [k for k in ("db", "phase", "volts") if k in panels]
    fig, axes = new_figure(len(keys), 1, height_in=3.0 * len(keys), sharex=True)
    for row, key in enumerate(keys):
        ax = axes[row, 0]
        for label, v in panels[key]:
            ax.plot(frequency_hz, v, label=label)
        for f in resonances or ():
            ax.axvline(f, color="#888888", linestyle=":", linewidth=0.9)
        ax.set_ylabel(units[key])
        if len(panels[key]) <= 8:
            ax.legend(loc="best")
    if log_x:
        axes[0, 0].set_xscale("log")
    axes[-1, 0].set_xlabel("frequency (Hz)")
    axes[0, 0].set_title(wrap_title(title or "AC sweep"))
    return fig


# ---------------------------------------------------------------------------
# shared pieces
# ---------------------------------------------------------------------------
#: colours with a fixed meaning in every figure
PRIMARY = "#1f4e79"
COMPARE = "#c0392b"
SPRUNG = "#2e8b57"
MARK = "#888888"
EXTRA = ("#8e44ad", "#d35400", "#555555")


def _grid_figure(count: int, ncols: int, row_height_in: float, **kw):
    """A grid of ``count`` panels (``ncols`` across); unused cells are hidden."""
    nrows = max(1, -(-count // ncols))
    fig, axes = new_figure(nrows, ncols, height_in=row_height_in * nrows + 0.6, **kw)
    for ax in axes.flat[count:]:
        ax.set_visible(False)
    return fig, axes


def _break_at_poles(x: np.ndarray, y: np.ndarray, increasing: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Insert NaN where ``y`` jumps through a pole so the line is not drawn across it.

    A function increasing between its poles (a receptance, an effective mass) only
    ever goes from + to − at a pole; a decreasing one from − to +. Returns new
    ``(x, y)`` arrays with one NaN point per pole.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if increasing:
        jumps = np.flatnonzero((y[:-1] > 0) & (y[1:] < 0))
    else:
        jumps = np.flatnonzero((y[:-1] < 0) & (y[1:] > 0))
    if jumps.size == 0:
        return x, y
    xm = 0.5 * (x[jumps] + x[jumps + 1])
    return np.insert(x, jumps + 1, xm), np.insert(y, jumps + 1, np.nan)


def _signed_log_axis(ax, values: Sequence[np.ndarray], must_show: Sequence[float] = (),
                     pad: float = 3.0, quantile: float = 0.9) -> None:
    """A symlog-like (asinh) y axis showing zero crossings and compressing poles.

    asinh(y/a) is linear for |y| << a and logarithmic for |y| >> a, and smooth in
    between (symlog's kinks at ±linthresh read as features of the curve). ``a``: a
    low quantile of |y|, so the band around zero is legible; limits: ``pad`` × the
    ``quantile`` of |y| so that the curves near poles run off the axis instead of
    flattening everything else, but wide enough for every value in ``must_show``.
    """
    a = np.abs(np.concatenate([np.asarray(v, dtype=float).ravel() for v in values]))
    a = a[np.isfinite(a) & (a > 0)]
    if a.size == 0:
        return
    top = float(np.quantile(a, quantile)) * pad
    show = np.abs(np.asarray(must_show, dtype=float))
    if show.size:
        top = max(top, 2.0 * float(show.max()))
    width = max(float(np.quantile(a, 0.05)), top * 1e-5)
    ax.set_yscale("asinh", linear_width=width)
    ax.set_ylim(-top, top)
    # decade ticks only where the scale is logarithmic (≥ 2 a), plus zero: the
    # default asinh ticks crowd around zero
    lo = math.ceil(math.log10(2.0 * width))
    hi = math.floor(math.log10(top))
    decades = [10.0**k for k in range(lo, hi + 1)]
    if len(decades) > 6:  # keep at most ~6 per sign
        decades = decades[::-(-len(decades) // 6)]
    ticks = sorted([-d for d in decades] + [0.0] + decades)
    ax.yaxis.set_major_locator(matplotlib.ticker.FixedLocator(ticks))
    ax.yaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(_signed_decade))


def _signed_decade(value: float, _pos: int | None = None) -> str:
    """Tick label ±10^k (mathtext), 0 for zero."""
    if value == 0:
        return "0"
    k = round(math.log10(abs(value)))
    return f"${'-' if value < 0 else ''}10^{{{k}}}$"


# ---------------------------------------------------------------------------
# mode shapes (the report's Figures 3-5)
# ---------------------------------------------------------------------------
def mode_shapes_figure(modes: Sequence, *, title: str = "", label: str = "",
                       sprung_stations: Sequence[int] = (),
                       compare: Sequence | None = None, compare_label: str = "",
                       compare_sprung_stations: Sequence[int] = (),
                       ncols: int | None = None) -> Figure:
    """One panel per mode: displacement against station along the hull.

    ``modes`` are :class:`~analyzer.mechanics.modes.Mode` objects (shape over
    stations 0..N, max |y| = 1; ``sprung`` the sprung masses' displacements on the
    same scale). Each panel shows the shape, its nodes (zero crossings,
    interpolated between stations), the station of every sprung mass and its
    displacement, and a title with the frequency (cpm), the node count (or "sprung
    masses only (hull at rest)") and, for a mode the sprung masses add (more than
    half its kinetic energy in them), "added".
    ``compare`` (same length as ``modes``, entries ``Mode`` or ``None``) overlays a
    matched mode of a second model, dashed, with its frequency in the title.
    """
    from ..mechanics.shapes import aligned, node_positions

    count = len(modes)
    if count == 0:
        raise ValueError("mode_shapes_figure: no modes to draw")
    if ncols is None:
        ncols = 1 if count == 1 else (2 if count <= 8 else 3)
    fig, axes = _grid_figure(count, ncols, row_height_in=2.1, sharex=True, sharey=True)
    n_st = modes[0].shape.size
    st = np.arange(n_st)
    ylim = 1.35
    for k, mode in enumerate(modes):
        ax = axes.flat[k]
        ax.axhline(0.0, color="black", linewidth=0.6)
        ax.plot(st, mode.shape, "-o", color=PRIMARY, markersize=2.5, label=label or "mode shape")
        nodes = node_positions(mode.shape, scale=mode.amplitude) if not mode.hull_at_rest else np.zeros(0)
        ax.plot(nodes, np.zeros_like(nodes), "o", markerfacecolor="white", markeredgecolor=PRIMARY,
                markersize=5, zorder=3, label="node")
        head = f"mode {k + 1}: {mode.cpm:.1f} cpm, {_nodes_text(mode)}"
        if mode.added and not mode.hull_at_rest:
            head += f", added ({100 * mode.sprung_energy_fraction:.0f} % of KE sprung)"
        other = compare[k] if compare is not None else None
        if other is not None:
            shape, sprung = aligned(mode, other)
            ax.plot(st, shape, "--", color=COMPARE, label=compare_label or "compared")
            cn = node_positions(shape, scale=other.amplitude) if not other.hull_at_rest else np.zeros(0)
            ax.plot(cn, np.zeros_like(cn), "x", color=COMPARE, markersize=5, zorder=3,
                    label="node (compared)")
            head += f"\n(compared: {other.cpm:.1f} cpm, {_nodes_text(other)})"
            _sprung_marks(ax, compare_sprung_stations, sprung, COMPARE, ylim, filled=False)
        elif compare is not None:
            head += "\n(no matching mode)"
        _sprung_marks(ax, sprung_stations, mode.sprung, SPRUNG, ylim, filled=True)
        ax.set_title(head)
        ax.set_ylim(-ylim, ylim)
        ax.set_xlim(-0.5, n_st - 0.5)
    step = 2 if n_st <= 31 else max(2, (n_st - 1) // 10)
    for ax in axes.flat:
        ax.set_xticks(range(0, n_st, step))
    for ax in axes[-1, :]:
        ax.set_xlabel("station")
    fig.supylabel("displacement (largest |y| = 1)", fontsize=10)
    # the bottom row may be partly hidden: label the last visible panel of each column too
    for c in range(ncols):
        col = [ax for ax in axes[:, c] if ax.get_visible()]
        if col:
            col[-1].set_xlabel("station")
            col[-1].tick_params(labelbottom=True)
    _figure_legend(fig, axes.flat[:count], ncols=3)
    fig.suptitle(wrap_title(title or "mode shapes", 80))
    return fig


def _nodes_text(mode) -> str:
    """``4 nodes`` / ``1 node``, or the sprung masses' own mode with the hull at rest."""
    if mode.hull_at_rest:
        return "sprung masses only (hull at rest)"
    return f"{mode.nodes} node{'s' if mode.nodes != 1 else ''}"


def _sprung_marks(ax, stations: Sequence[int], displacements: np.ndarray, color: str,
                  ylim: float, filled: bool) -> None:
    """A vertical line at each sprung mass's station and a marker at its displacement.

    A displacement beyond the axis is drawn at the edge as a triangle with its value.
    """
    for i, s in enumerate(stations):
        ax.axvline(s, color=color, linestyle=":", linewidth=1.0,
                   label="sprung-mass station" if filled else None)
        if i >= len(displacements):
            continue
        z = float(displacements[i])
        face = color if filled else "white"
        lab = "sprung mass displacement" if filled else None
        if abs(z) <= 0.95 * ylim:
            ax.plot([s], [z], "s", color=color, markerfacecolor=face, markersize=5, zorder=4, label=lab)
        else:
            edge = np.sign(z) * 0.92 * ylim
            ax.plot([s], [edge], "^" if z > 0 else "v", color=color, markerfacecolor=face,
                    markersize=6, zorder=4, label=lab)
            ax.annotate(f"{z:+.2f}", (s, edge), textcoords="offset points",
                        xytext=(5 if filled else -5, -3 if z > 0 else 0),
                        ha="left" if filled else "right", va="center", fontsize=7, color=color)


# ---------------------------------------------------------------------------
# receptance curves (the report's Figures 2 and 13)
# ---------------------------------------------------------------------------
def response_figure(curves, *, title: str = "") -> Figure:
    """Point receptance of the bare beam and the sprung masses' receptances, with intersections.

    ``curves`` is a :class:`~analyzer.mechanics.receptance.ResponseCurves`. Top
    panel: y_p/F_p (ft/ton) against frequency (cpm) on a symlog axis (poles run off
    the axis, zero crossings stay visible), the intersections marked and labelled
    with their frequencies. Bottom panel (when a sprung mass is at the station): its
    effective mass m_e(ω) (ton-sec²/ft), symlog too.
    """
    f = curves.frequency_cpm
    have_sprung = bool(curves.sprung)
    fig, axes = new_figure(2 if have_sprung else 1, 1, height_in=7.0 if have_sprung else 4.5,
                           sharex=True, **({"height_ratios": [2.2, 1]} if have_sprung else {}))
    ax = axes[0, 0]
    series = [curves.beam] + [c.receptance for c in curves.sprung]
    _signed_log_axis(ax, series, must_show=curves.intersections_receptance)
    ax.axhline(0.0, color="black", linewidth=0.6)
    x, y = _break_at_poles(f, curves.beam)
    ax.plot(x, y, color=PRIMARY, label="bare beam, from the analog")
    if curves.exact is not None:
        x, y = _break_at_poles(f, curves.exact)
        ax.plot(x, y, color=MARK, linestyle="--", linewidth=1.0, label="continuous beam (exact theory)")
    for j, c in enumerate(curves.sprung):
        color = SPRUNG if j == 0 else EXTRA[(j - 1) % len(EXTRA)]
        ax.plot(f, c.receptance, color=color, label=f"required by {c.label}")
        ax.axvline(c.sprung.f0_cpm, color=color, linestyle=":", linewidth=0.9)
    if curves.combined is not None:
        x, y = _break_at_poles(f, curves.combined, increasing=False)
        ax.plot(x, y, color="black", linestyle="-.", linewidth=1.0, label="required by all sprung masses here")
    for p in curves.poles_cpm:
        ax.axvline(p, color=MARK, linestyle=(0, (1, 3)), linewidth=0.8)
    if curves.poles_cpm.size:
        ax.plot([], [], color=MARK, linestyle=(0, (1, 3)), linewidth=0.8, label="bare-beam resonance (pole)")
    for u in curves.unchanged_cpm:
        ax.axvline(u, color=EXTRA[0], linestyle="-.", linewidth=0.8)
    if curves.unchanged_cpm.size:
        ax.plot([], [], color=EXTRA[0], linestyle="-.", linewidth=0.8,
                label="mode with a node here (unchanged)")
    for u in curves.sprung_only_cpm:
        ax.axvline(u, color=EXTRA[1], linestyle="--", linewidth=0.8)
    if curves.sprung_only_cpm.size:
        ax.plot([], [], color=EXTRA[1], linestyle="--", linewidth=0.8,
                label="sprung masses alone (hull at rest)")
    if curves.intersections_cpm.size:
        ax.plot(curves.intersections_cpm, curves.intersections_receptance, "o", color=COMPARE,
                markerfacecolor="white", markersize=6, zorder=5, label="intersection = natural frequency")
        for k, (fi, ri) in enumerate(zip(curves.intersections_cpm, curves.intersections_receptance)):
            ax.annotate(f"{fi:.1f}", (fi, ri), textcoords="offset points", xytext=(6, -1),
                        ha="left", va="top", fontsize=7, color=COMPARE,
                        bbox=dict(boxstyle="square,pad=0.1", facecolor="white", edgecolor="none", alpha=0.8))
    ax.set_xlim(0.0, float(f[-1]))
    ax.set_ylabel("receptance $y_p/F_p$ (ft/ton, asinh scale)")
    ax.set_title(wrap_title(title or f"point receptance at station {curves.station}"))
    if have_sprung:
        ax2 = axes[1, 0]
        me = [c.effective_mass for c in curves.sprung]
        _signed_log_axis(ax2, me, must_show=[c.sprung.mass for c in curves.sprung], pad=4.0,
                         quantile=0.95)
        ax2.axhline(0.0, color="black", linewidth=0.6)
        for j, c in enumerate(curves.sprung):
            color = SPRUNG if j == 0 else EXTRA[(j - 1) % len(EXTRA)]
            x, y = _break_at_poles(f, c.effective_mass)
            ax2.plot(x, y, color=color, label=f"$m_e$ of {c.name}")
            ax2.axhline(c.sprung.mass, color=color, linestyle=":", linewidth=0.8)
            ax2.axvline(c.sprung.f0_cpm, color=color, linestyle=":", linewidth=0.9)
        ax2.plot([], [], color=MARK, linestyle=":", linewidth=0.8, label="static mass m; $f_0$")
        ax2.set_ylabel("effective mass $m_e$\n(ton-sec²/ft, asinh scale)")
        axes[-1, 0].set_xlabel("frequency (cpm)")
    else:
        ax.set_xlabel("frequency (cpm)")
    _figure_legend(fig, axes.flat, ncols=2)
    return fig


def appendix_f_figure(result, *, title: str = "") -> Figure:
    """The report's Figure 13: the Appendix F correction of the added-mode frequency.

    ``result`` is an :class:`~analyzer.mechanics.appendix_f.AppendixF`. Linear axes
    (the construction is a straight line in them): Curve A (the reference bare beam:
    exact theory or converged), Curve B (the analog's bare beam), the sprung mass's
    required receptance S, and the line from (f0, 0) through the analog intersection,
    extended to Curve A; the analog, corrected and exact frequencies marked.
    """
    r = result
    f = r.grid_cpm
    fig, axes = new_figure(1, 1, height_in=5.5)
    ax = axes[0, 0]
    marks = [abs(r.analog_receptance), abs(r.corrected_receptance), abs(r.exact_receptance)]
    top = 3.0 * max(marks)
    ax.axhline(0.0, color="black", linewidth=0.6)
    name = "exact theory" if r.reference == "exact" else "converged lumped model"
    for curve, color, style, label in ((r.curve_a, PRIMARY, "-", f"Curve A: bare beam, {name}"),
                                       (r.curve_b, COMPARE, "--", "Curve B: bare beam, the analog")):
        x, y = _break_at_poles(f, curve)
        ax.plot(x, np.clip(y, -10 * top, 10 * top), color=color, linestyle=style, label=label)
    ax.plot(f, r.curve_s, color=SPRUNG, label=f"required by the sprung mass ($f_0$ = {r.f0_cpm:.4g} cpm)")
    ax.plot(f, r.line, color=MARK, linestyle="-.", linewidth=1.0,
            label="line from ($f_0$, 0) through the analog intersection")
    ax.plot([r.f0_cpm], [0.0], "o", color=SPRUNG, markerfacecolor="white", zorder=5)
    for x, y, marker, color, label in (
            (r.analog_cpm, r.analog_receptance, "o", COMPARE, f"analog intersection {r.analog_cpm:.2f} cpm"),
            (r.corrected_cpm, r.corrected_receptance, "*", PRIMARY, f"corrected {r.corrected_cpm:.2f} cpm"),
            (r.exact_cpm, r.exact_receptance, "s", EXTRA[0], f"Equation 3 ({r.reference}) {r.exact_cpm:.2f} cpm")):
        ax.plot([x], [y], marker, color=color, markersize=9 if marker == "*" else 7, label=label,
                markerfacecolor="white" if marker == "s" else color, zorder=7 if marker == "*" else 6)
    for p in (*r.branch_reference_cpm, *r.branch_analog_cpm):
        if p > 0:
            ax.axvline(p, color=MARK, linestyle=(0, (1, 3)), linewidth=0.8)
    ax.plot([], [], color=MARK, linestyle=(0, (1, 3)), linewidth=0.8, label="bare-beam resonances (A, B)")
    ax.set_xlim(float(f[0]), float(f[-1]))
    ax.set_ylim(-top, top)
    ax.set_xlabel("frequency (cpm)")
    ax.set_ylabel("receptance $y_p/F_p$ (ft/ton)")
    ax.set_title(wrap_title(title or f"Appendix F at station {r.station} (the report's Figure 13)"))
    _figure_legend(fig, [ax], ncols=2)
    return fig


def _figure_legend(fig: Figure, axes, ncols: int = 3) -> None:
    """One legend below all panels, each label once (keeps the curves uncovered)."""
    handles, labels = [], []
    for ax in axes:
        for h, l in zip(*ax.get_legend_handles_labels()):
            if l not in labels and not l.startswith("_"):
                handles.append(h)
                labels.append(l)
    if labels:
        fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), ncols))
