"""The log-log Allan plot of a noise model (``allan.png`` beside ``calibration.yaml``).

matplotlib (Agg) is imported when a plot is drawn, not with the module, and without the property tables
of its artists' ``set`` docstrings (:func:`_matplotlib`). Its text is plain Unicode (``m/s²``, ``√s``,
``τ``, tick labels ``10⁻²``), not mathtext: parsing ``$...$`` was a third of the plot's time, and the plot
a quarter of the complete calibration command's.
"""

from __future__ import annotations

import io
import math
import sys
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from metaopt.analysis.style import PALETTE
from metaopt.result import write_atomic
from metaopt.space import FloatArray
from problems.imu.model.noise import (
    BIAS_INSTABILITY_FACTOR,
    RRW_READ_TAU,
    UNITS,
    WHITE_READ_TAU,
    NoiseModel,
    SensorNoise,
)

AXIS_COLOURS = (PALETTE[0], PALETTE[1], PALETTE[4])  # Okabe-Ito blue, orange, reddish purple: no red against green


def save_allan_plot(model: NoiseModel, path: str | PathLike[str], *, dpi: int = 120) -> Path:
    """Write the log-log Allan plot of ``model`` (:func:`allan_figure`) as a PNG at ``path`` (atomically)."""
    out = Path(path)
    fig = allan_figure(model)
    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format="png", pil_kwargs={"compress_level": 1})  # zlib level 6 took 7 % more
    write_atomic(out, buf.getvalue())  # synced and renamed into place, as every file metaopt writes
    return out


def allan_figure(model: NoiseModel) -> Any:
    """The log-log Allan plot of ``model``: a matplotlib ``Figure`` (Agg canvas).

    One panel per sensor, the three axes in each in the colour-blind-safe palette of the report
    figures (:data:`metaopt.analysis.style.PALETTE`), with the fitted -1/2 and +1/2 lines (dashed
    and dotted), the white-noise density marked at tau = 1 s, the bias-instability minimum (an
    open triangle, ``0.664 B``), the rate random walk at tau = 3 s and each periodic component's
    Allan bump (a cross at ``tau = 0.371 / f``). The legend lists what is drawn and only that: a
    mark appears in it only when some axis of the panel has one. The y ticks are labelled at 1, 2
    and 5 of each decade, so that a panel spanning less than a decade still has numbers.
    """
    FigureCanvasAgg, Figure, Line2D, FuncFormatter, LogLocator, NullFormatter = _matplotlib()
    sensors = model.sensors
    fig = Figure(figsize=(6.4 * len(sensors), 5.2))  # fixed margins: constrained layout was 30 % of the plot's time
    fig.subplots_adjust(left=0.1 / len(sensors) + 0.04, right=0.98, bottom=0.1, top=0.88, wspace=0.28)
    FigureCanvasAgg(fig)
    for k, s in enumerate(sensors):
        ax = fig.add_subplot(1, len(sensors), k + 1)
        u = UNITS[s.sensor]
        t_line = np.geomspace(float(s.tau[0]), max(float(s.tau[-1]), RRW_READ_TAU), 50)
        drawn: set[str] = set()
        for a, c in zip(s.axes, AXIS_COLOURS, strict=True):
            parts = []
            if a.white_density is not None:
                parts.append(f"N={a.white_density:.3g}")
            bound = "<" if a.bias_instability_is_bound else "="
            parts.append(f"B{bound}{a.bias_instability:.3g}")
            if a.rate_random_walk is not None:
                parts.append(f"K={a.rate_random_walk:.3g}")
            shown = [p for p in a.periodic if s.tau[0] <= p.allan_tau_s <= s.tau[-1]]  # bumps inside the plot
            if shown:
                parts.append(f"periodic {', '.join(f'{p.frequency_hz:.3g}' for p in shown)} Hz")
            ax.loglog(a.tau, a.adev, "o-", color=c, ms=3.5, lw=1.4, label=f"{a.axis}: " + ", ".join(parts))
            if a.white_density is not None:
                ax.loglog(t_line, a.white_density / np.sqrt(t_line), "--", color=c, lw=0.9, alpha=0.8)
                ax.plot([WHITE_READ_TAU], [a.white_density], "s", color=c, ms=6, mfc="none", mew=1.5)
                drawn.add("white")
            ax.plot(
                [a.bias_instability_tau], [a.bias_instability * BIAS_INSTABILITY_FACTOR], "v", color=c, ms=8, mfc="none"
            )
            drawn.add("bias")
            if a.rate_random_walk is not None:
                ax.loglog(t_line, a.rate_random_walk * np.sqrt(t_line / 3.0), ":", color=c, lw=1.2)
                ax.plot([RRW_READ_TAU], [a.rate_random_walk], "D", color=c, ms=6, mfc="none", mew=1.5)
                drawn.add("rrw")
            for p in shown:
                ax.plot([p.allan_tau_s], [np.interp(np.log(p.allan_tau_s), np.log(a.tau), a.adev)], "x",
                        color=c, ms=9, mew=2)  # fmt: skip
                drawn.add("periodic")
        _label_slopes(ax, s, t_line)
        ax.set_xlabel("averaging time τ [s]")
        ax.set_ylabel(f"Allan deviation σ(τ) [{_tex_unit(s.units)}]")
        title = f"{s.sensor}: {s.n_samples} still samples, {s.duration:.4g} s at {s.rate:.4g} Hz"
        ax.set_title(title, fontsize=10, y=1.0)  # placed, not fitted above the tick labels: 20 % of the draw
        ax.xaxis.set_major_formatter(FuncFormatter(_power_of_ten))
        ax.xaxis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:.2g}"))
        ax.yaxis.set_minor_locator(LogLocator(subs=tuple(float(m) for m in range(1, 10))))
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.tick_params(axis="y", labelsize=8)
        ax.grid(True, which="major", lw=0.3, alpha=0.6)
        marks = {
            "white": Line2D([], [], ls="--", marker="s", mfc="none", color="0.3",
                            label=f"N {u['white_name']} [{_tex_unit(u['white'])}]: dashed -1/2, square at 1 s"),
            "bias": Line2D([], [], ls="none", marker="v", mfc="none", color="0.3",
                           label=f"B bias instability [{_tex_unit(u['bias'])}]: triangle at min = 0.664 B"),
            "rrw": Line2D([], [], ls=":", marker="D", mfc="none", color="0.3",
                          label=f"K {u['rrw_name']} [{_tex_unit(u['rrw'])}]: dotted +1/2, diamond at 3 s"),
            "periodic": Line2D([], [], ls="none", marker="x", mew=2, color="0.3",
                               label="periodic component: its Allan bump at tau = 0.371 / f"),
        }  # fmt: skip
        handles, _ = ax.get_legend_handles_labels()
        handles += [marks[m] for m in ("white", "bias", "rrw", "periodic") if m in drawn]
        ax.legend(handles=handles, fontsize=7.5, loc="best")
    names = " + ".join(Path(p).name for p in model.source.split(" + "))
    fig.suptitle(f"Allan deviation of the initial still period of {names}", fontsize=10)
    return fig


def _matplotlib() -> tuple[Any, ...]:
    """matplotlib's Agg canvas, ``Figure``, ``Line2D``, ``FuncFormatter``, ``LogLocator``, ``NullFormatter``.

    On matplotlib's first import, every ``Artist`` subclass builds the property table of its ``set``
    docstring (``matplotlib.artist.kwdoc``): a quarter of the import's CPU, about 0.3 s of a complete
    calibration command, for text nothing reads here. While these modules are first imported, ``kwdoc``
    gives an empty table (the docstrings of the ``set`` methods and of ``Line2D``'s keyword list stay
    without it in this process); an already imported matplotlib is used as it is."""
    patched = None
    if "matplotlib.figure" not in sys.modules:
        import matplotlib.artist as artist

        if callable(getattr(artist, "kwdoc", None)):
            patched, artist.kwdoc = artist.kwdoc, lambda artist: ""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
        from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    finally:
        if patched is not None:
            artist.kwdoc = patched
    return FigureCanvasAgg, Figure, Line2D, FuncFormatter, LogLocator, NullFormatter


def _label_slopes(ax: Any, s: SensorNoise, t_line: FloatArray) -> None:
    """Write "slope -1/2" and "slope +1/2" beside the first fitted line of each kind."""
    white = [a.white_density for a in s.axes if a.white_density is not None]
    rrw = [a.rate_random_walk for a in s.axes if a.rate_random_walk is not None]
    if white:
        t0 = float(t_line[0]) * 1.3
        ax.annotate(
            "slope -1/2",
            (t0, max(white) / math.sqrt(t0)),
            xytext=(6, 6),
            textcoords="offset points",
            fontsize=8,
            color="0.25",
        )
    if rrw:
        t1 = float(t_line[-1])
        ax.annotate(
            "slope +1/2",
            (t1, max(rrw) * math.sqrt(t1 / 3.0)),
            xytext=(-58, 6),
            textcoords="offset points",
            fontsize=8,
            color="0.25",
        )


def _tex_unit(unit: str) -> str:
    """``m/s^2`` as ``m/s²``, ``sqrt(s)`` as ``√s``, for the plot's labels (Unicode, no mathtext)."""
    return unit.replace("^2", "²").replace("sqrt(s)", "√s")


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _power_of_ten(value: float, _pos: int | None = None) -> str:
    """``10⁻²`` for a decade tick of a log axis (what matplotlib writes in mathtext), else nothing."""
    if not value > 0:
        return ""
    k = round(math.log10(value))
    if not math.isclose(value, 10.0**k, rel_tol=1e-9):
        return ""
    return "10" + str(k).translate(_SUPERSCRIPT)


__all__ = ["AXIS_COLOURS", "allan_figure", "save_allan_plot"]
