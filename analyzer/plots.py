"""Figures (matplotlib, headless Agg backend). Imported only by commands that plot.

One style for every figure lives in :func:`style`; each ``*_figure`` function
returns a :class:`matplotlib.figure.Figure` and writes nothing itself.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import matplotlib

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
        label = None if many else f"v({node})"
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
    ax_mag.set_title(title or "AC sweep")
    if not many or resonances:
        ax_mag.legend(loc="best")
    return fig
