"""The veering diagram of a parameter study (matplotlib, lazy, the style of :mod:`.plots`).

Frequencies (cpm) against the first varied parameter, one line per mode number (ascending
order within each configuration), each point coloured by its node count; the added modes
(the sprung masses hold most of the kinetic energy) ringed in black; each sprung mass's f0
dashed and the bare beam's natural frequencies dotted, as references: where the lines veer
apart instead of crossing, f0 repels the beam's frequencies (docs/theory.md §1, the report's
Figure 2 argument). With two or more varied parameters, one panel per value of the second
(at most :data:`MAX_PANELS`, evenly chosen; an lhs design: bins of it). Parameters past the
second draw more lines in each panel (one per combination).
"""
from __future__ import annotations

import numpy as np

from .plots import MARK, _grid_figure, new_figure, plt, wrap_title

MAX_PANELS = 9
#: node counts get these colours in turn (a qualitative map; the legend says which is which)
NODE_COLOURS = plt.get_cmap("tab10").colors
AT_REST = "#bbbbbb"


def _panels(y: np.ndarray, design: str) -> list[tuple[str, np.ndarray]]:
    """``(label, mask over configurations)`` per panel of the second parameter's values ``y``."""
    if np.all(np.isnan(y)):
        return [("", np.ones(y.size, dtype=bool))]
    if design == "lhs":
        edges = np.quantile(y, np.linspace(0, 1, min(MAX_PANELS, max(1, y.size // 50)) + 1))
        edges = np.unique(edges)
        if edges.size < 2:
            return [("", np.ones(y.size, dtype=bool))]
        out = []
        for i, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
            m = (y >= a) & ((y <= b) if i == edges.size - 2 else (y < b))
            out.append((f"{a:.3g} .. {b:.3g}", m))
        return out
    values = np.unique(y)
    if values.size > MAX_PANELS:
        values = values[np.unique(np.round(np.linspace(0, values.size - 1, MAX_PANELS)).astype(int))]
    return [(f"{v:.4g}", y == v) for v in values]


def veering_figure(data: dict, paths: list[str], refs: dict, *, title: str = "", max_cpm: float | None = None,
                   design: str = "grid"):
    """The veering diagram. ``data``: row arrays ``config``, ``mode``, ``frequency_cpm``,
    ``nodes`` (−1: hull at rest), ``added`` and the first path's values; ``refs``: per
    configuration (index = config) ``x``, ``y``, ``f0_cpm`` [C, S], ``bare_cpm`` [C, B]."""
    x_all, y_all = refs["x"], refs["y"]
    panels = _panels(y_all, design)
    n_unique_y = np.unique(y_all[~np.isnan(y_all)]).size
    ncols = min(3, len(panels))
    if len(panels) == 1:
        fig, axes = new_figure(1, 1, height_in=5.0)
    else:
        fig, axes = _grid_figure(len(panels), ncols, 2.6, sharex=True, sharey=True)
    config = data["config"]
    f = data["frequency_cpm"]
    nodes = data["nodes"]
    added = data["added"].astype(bool)
    xr = x_all[config]
    top = max_cpm if max_cpm else float(np.nanmax(f)) * 1.05
    many = config.size > 20000
    size = 3 if many else 9
    seen_nodes: set[int] = set()
    # a line per (mode number, configuration of the parameters other than the first)
    if design == "grid":
        n_first = np.unique(x_all).size
        rest = config % max(1, x_all.size // max(n_first, 1))
    else:
        rest = None
    for ax, (label, mask) in zip(axes.flat, panels):
        in_panel = mask[config]
        if rest is not None:
            key = rest[in_panel] * 1000 + data["mode"][in_panel]
            xs, fs = xr[in_panel], f[in_panel]
            order = np.lexsort((xs, key))
            k, xs, fs = key[order], xs[order], fs[order]
            breaks = np.flatnonzero(k[1:] != k[:-1]) + 1
            xs = np.insert(xs, breaks, np.nan)
            fs = np.insert(fs, breaks, np.nan)
            ax.plot(xs, fs, color="#999999", linewidth=0.6, zorder=1)
        nd = nodes[in_panel]
        colours = np.array([AT_REST if n < 0 else NODE_COLOURS[n % len(NODE_COLOURS)] for n in nd.tolist()],
                           dtype=object)
        ax.scatter(xr[in_panel], f[in_panel], c=list(colours), s=size, linewidths=0, zorder=2)
        seen_nodes.update(int(n) for n in np.unique(nd))
        ad = in_panel & added
        ax.scatter(xr[ad], f[ad], s=size * 4, facecolors="none", edgecolors="black", linewidths=0.7, zorder=3)
        _references(ax, x_all[mask], refs["f0_cpm"][mask], refs["bare_cpm"][mask], top)
        ax.set_ylim(0, top)
        if label:
            ax.set_title(f"{paths[1]} = {label}", fontsize=8)
    for ax in axes[-1, :]:
        ax.set_xlabel(paths[0])
    for ax in axes[:, 0]:
        ax.set_ylabel("frequency (cpm)")
    handles = [plt.Line2D([], [], marker="o", linestyle="", color=NODE_COLOURS[n % len(NODE_COLOURS)],
                          label=f"{n} node" + ("" if n == 1 else "s")) for n in sorted(n for n in seen_nodes if n >= 0)]
    if -1 in seen_nodes:
        handles.append(plt.Line2D([], [], marker="o", linestyle="", color=AT_REST, label="hull at rest"))
    handles += [plt.Line2D([], [], marker="o", linestyle="", markerfacecolor="none", markeredgecolor="black",
                           label="added mode"),
                plt.Line2D([], [], color="#c0392b", linestyle="--", label="f0 of the sprung mass"),
                plt.Line2D([], [], color=MARK, linestyle=":", label="bare beam")]
    fig.legend(handles=handles, loc="outside lower center", ncol=min(6, len(handles)), fontsize=7)
    note = ""
    if len(panels) > 1 and design == "grid" and n_unique_y > len(panels):
        note = f" ({len(panels)} of {n_unique_y} values of {paths[1]} shown)"
    fig.suptitle(wrap_title((title or "parameter study") + note), fontsize=10)
    return fig


def _references(ax, x: np.ndarray, f0: np.ndarray, bare: np.ndarray, top: float) -> None:
    """Each sprung mass's f0 (dashed) and the bare beam's frequencies (dotted) against x."""
    order = np.argsort(x, kind="stable")
    xs = x[order]
    ux, first = np.unique(xs, return_index=True)
    for i in range(f0.shape[1]):
        ax.plot(ux, _mean_by(xs, f0[order, i], first), color="#c0392b", linestyle="--", linewidth=0.9, zorder=0)
    for j in range(bare.shape[1]):
        col = bare[order, j]
        if np.all(np.isnan(col)) or np.nanmin(col) > top:
            continue
        ax.plot(ux, _mean_by(xs, col, first), color=MARK, linestyle=":", linewidth=0.8, zorder=0)


def _mean_by(xs: np.ndarray, v: np.ndarray, first: np.ndarray) -> np.ndarray:
    """The mean of ``v`` over each run of equal ``xs`` (sorted); one value per unique x."""
    sums = np.add.reduceat(np.nan_to_num(v), first)
    counts = np.add.reduceat(~np.isnan(v), first)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
