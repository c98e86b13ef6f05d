"""One plotting style per optimiser, fixed by name across every figure and every report.

An optimiser's :class:`Style` (colour, marker, line style, readable label) is a pure function
of its name, so ``pso`` looks the same in the convergence plot, the ECDFs and the CD diagram
of one report, and in the next report too, whatever else was run:

* the optimisers registered with metaopt have fixed entries in :data:`KNOWN` (no two alike);
* any other name (a plug-in, an optimiser variant such as ``pso(space=native)``) is placed by
  a stable hash of the name (CRC-32, the same in every process and on every platform) into
  the product ``PALETTE x MARKERS x LINESTYLES``; a variant keeps the colour of its base
  optimiser when that one is known, and gets its marker and line style from the hash.

Colours are the Okabe-Ito palette (Okabe & Ito, "Color Universal Design", 2008; Wong,
Nature Methods 8:441, 2011), distinguishable with the common forms of colour blindness; the
marker and line style make the lines distinct in greyscale print as well. Two names outside
:data:`KNOWN` can share a style by hash collision (1 in 360); :func:`styles` then moves the
later one (in sorted order) to the next free entry, for that report only, and says so in
:attr:`Style.collided`.

:data:`DIVERGING_CMAP` is the colour map of the win-rate matrix: ColorBrewer's ``PuOr``,
a diverging map that is safe for colour-blind readers (no red against green).
"""

from __future__ import annotations

import re
import zlib
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

PALETTE: tuple[str, ...] = (
    "#0072B2",  # blue
    "#E69F00",  # orange
    "#009E73",  # bluish green
    "#D55E00",  # vermillion
    "#CC79A7",  # reddish purple
    "#56B4E9",  # sky blue
    "#000000",  # black
    "#999999",  # grey
    "#F0E442",  # yellow (last: weak on white)
)
"""The Okabe-Ito colour-blind-safe palette, with the grey of its common variant."""

MARKERS: tuple[str, ...] = ("o", "s", "^", "D", "v", "P", "X", "<", ">", "*")
LineStyle = str | tuple[float, tuple[float, ...]]
LINESTYLES: tuple[LineStyle, ...] = ("-", "--", "-.", (0, (1, 1.5)))
LINESTYLE_NAMES = {"-": "solid", "--": "dashed", "-.": "dashdot"}

DIVERGING_CMAP = "PuOr"
"""Colour map of the win-rate matrix (ColorBrewer PuOr: diverging and colour-blind safe)."""


@dataclass(frozen=True)
class Style:
    """How one optimiser is drawn."""

    name: str
    label: str
    color: str
    marker: str
    linestyle: LineStyle
    known: bool = False
    collided: bool = False

    def line_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for ``Axes.plot`` / ``Axes.step``."""
        return {"color": self.color, "marker": self.marker, "linestyle": self.linestyle, "label": self.label}


# name: (readable label, colour index, marker index, line-style index); every triple distinct
KNOWN: dict[str, tuple[str, int, int, int]] = {
    # the paper comparison's optimisers (conf/experiment/paper_comparison.yaml): 8 distinct colours
    "hod": ("HOD", 0, 0, 0),
    "pso": ("PSO", 1, 1, 0),
    "random_search": ("Random search", 6, 2, 3),
    "ng_cma": ("CMA-ES (Nevergrad)", 4, 3, 1),
    "ng_de": ("DE (Nevergrad)", 2, 4, 1),
    "pymoo_de": ("DE (pymoo)", 3, 5, 2),
    "scipy_de": ("DE (SciPy)", 7, 6, 2),
    "pyswarms_gbest": ("Global-best PSO (PySwarms)", 5, 7, 1),
    # the convergent HOD variants: HOD's colour, their own markers and line styles
    "hod_adaptive": ("HOD, adaptive (not the paper's)", 0, 8, 1),
    "hod_annealed": ("HOD, annealed (not the paper's)", 0, 6, 3),
    "hod_scaled": ("HOD, scaled (not the paper's)", 0, 9, 2),
    # the others
    "lm": ("Levenberg-Marquardt", 2, 3, 0),
    "nelder_mead": ("Nelder-Mead (SciPy)", 3, 4, 1),
    "lbfgsb": ("L-BFGS-B (SciPy)", 4, 5, 0),
    "dual_annealing": ("Dual annealing (SciPy)", 7, 8, 1),
    "ng": ("Nevergrad", 3, 0, 2),
    "ng_pso": ("PSO (Nevergrad)", 1, 3, 2),
    "ng_oneplusone": ("(1+1)-ES (Nevergrad)", 0, 4, 2),
    "ng_ngopt": ("NGOpt (Nevergrad)", 2, 5, 2),
    "pymoo_ga": ("GA (pymoo)", 3, 6, 3),
    "pymoo_pso": ("PSO (pymoo)", 1, 8, 3),
    "pymoo_cmaes": ("CMA-ES (pymoo)", 0, 9, 3),
    "pyswarms_lbest": ("Local-best PSO (PySwarms)", 5, 9, 0),
}
"""Fixed styles of the optimisers metaopt registers (label, palette, marker, line-style index)."""

_N_COMBOS = len(PALETTE) * len(MARKERS) * len(LINESTYLES)


def _base(name: str) -> tuple[str, str]:
    """``"pso(space=native)"`` -> ``("pso", "space=native")``."""
    m = re.fullmatch(r"([^()]+)\((.*)\)", name)
    return (m.group(1), m.group(2)) if m else (name, "")


def _combo(index: int) -> tuple[int, int, int]:
    c, rest = divmod(index % _N_COMBOS, len(MARKERS) * len(LINESTYLES))
    m, ls = divmod(rest, len(LINESTYLES))
    return c, m, ls


def _readable(name: str) -> str:
    return name.replace("_", " ").capitalize() if name.islower() else name


def optimizer_label(name: str) -> str:
    """Readable name: ``"ng_cma"`` -> ``"CMA-ES (Nevergrad)"``, ``"pso(space=native)"`` -> ``"PSO [space=native]"``."""
    base, extra = _base(name)
    label = KNOWN[base][0] if base in KNOWN else _readable(base)
    return f"{label} [{extra}]" if extra else label


def style_for(name: str) -> Style:
    """The style of optimiser ``name``: its fixed entry when known, else a stable hash of the name."""
    label = optimizer_label(name)
    if name in KNOWN:
        _, c, m, ls = KNOWN[name]
        return Style(name, label, PALETTE[c], MARKERS[m], LINESTYLES[ls], known=True)
    base, _ = _base(name)
    h = zlib.crc32(name.encode("utf-8"))
    c, m, ls = _combo(h)
    if base in KNOWN:  # a variant of a known optimiser keeps its colour
        c = KNOWN[base][1]
        m, ls = divmod(h % (len(MARKERS) * len(LINESTYLES)), len(LINESTYLES))
    return Style(name, label, PALETTE[c], MARKERS[m], LINESTYLES[ls])


def styles(names: Iterable[str]) -> dict[str, Style]:
    """Styles of all optimisers of one report, ``{name: Style}``, pairwise distinct.

    Each is :func:`style_for` of its name; a hashed name whose (colour, marker, line style)
    is already taken moves to the next free combination (names in sorted order, known first).
    """
    out: dict[str, Style] = {}
    taken: set[tuple[str, str, object]] = set()
    ordered = sorted(set(names), key=lambda n: (n not in KNOWN, n))
    for name in ordered:
        s = style_for(name)
        key = (s.color, s.marker, s.linestyle)
        if key in taken:
            start = zlib.crc32(name.encode("utf-8"))
            for step in range(1, _N_COMBOS + 1):
                c, m, ls = _combo(start + step)
                key = (PALETTE[c], MARKERS[m], LINESTYLES[ls])
                if key not in taken:
                    s = Style(name, s.label, *key, known=False, collided=True)
                    break
        taken.add(key)
        out[name] = s
    return out


def style_table(names: Iterable[str]) -> list[dict[str, str]]:
    """Rows ``optimizer, label, color, marker, linestyle`` for the report's style table."""
    rows = []
    for name, s in sorted(styles(names).items()):
        ls = LINESTYLE_NAMES.get(s.linestyle, "dotted") if isinstance(s.linestyle, str) else "dotted"
        rows.append({"optimizer": name, "label": s.label, "color": s.color, "marker": s.marker, "linestyle": ls})
    return rows


__all__ = [
    "DIVERGING_CMAP",
    "KNOWN",
    "LINESTYLES",
    "MARKERS",
    "PALETTE",
    "Style",
    "optimizer_label",
    "style_for",
    "style_table",
    "styles",
]
