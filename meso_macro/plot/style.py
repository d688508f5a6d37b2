"""One look for every ``mmc plot`` figure: paper-ready PNG from the Agg backend.

:func:`pyplot` imports matplotlib lazily (``mmc --help`` never does), selects Agg and sets the
shared style: 9 pt text, inward ticks on all four sides, a light grid, 200 dpi.  :func:`save`
writes a figure tightly cropped and closes it; :func:`start` opens a stage's ``plot``.
"""
from __future__ import annotations

from pathlib import Path

#: Resolution of every PNG (dots per inch).
DPI = 200

#: matplotlib rcParams shared by every figure.
STYLE = {"font.size": 9, "axes.labelsize": 10, "legend.fontsize": 7.5, "axes.linewidth": 0.8,
         "xtick.direction": "in", "ytick.direction": "in", "xtick.top": True,
         "ytick.right": True, "axes.grid": True, "grid.alpha": 0.3, "grid.linewidth": 0.5,
         "figure.dpi": 100, "savefig.dpi": DPI}


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend with :data:`STYLE` applied."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update(STYLE)
    return plt


def start(outdir):
    """:func:`pyplot` and ``outdir`` as a :class:`~pathlib.Path`, created if missing: the
    opening of every stage's ``plot``."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    return pyplot(), outdir


def shared_name(ds, suffix: str, shared: str) -> str:
    """File name of a figure over the loaded artifacts ``ds`` (dicts with a ``stem``):
    ``<stem>_<suffix>.png`` for one, ``shared`` for several."""
    return f"{ds[0]['stem']}_{suffix}.png" if len(ds) == 1 else shared


def save(fig, path) -> Path:
    """Write ``fig`` to ``path`` (PNG, :data:`DPI`, tight bounding box; atomically,
    :func:`meso_macro.diskio.atomic_path`), close it, return the path."""
    import matplotlib.pyplot as plt

    from ..diskio import atomic_path

    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=DPI, bbox_inches="tight", format=path.suffix.lstrip(".") or "png")
    finally:
        plt.close(fig)
    return path


def surface_label(surface: dict) -> str:
    """What a figure's title calls the surface of a resolved config's ``surface`` block:
    ``Rz = 20.0 µm`` for the generated ones, the file's name for a measured map (which has
    no Rz key of its own)."""
    if surface.get("source") == "file":
        return f"scan {Path(str(surface.get('file', ''))).name}"
    rz = surface.get("rz")
    return f"Rz = {float(rz) * 1e3:.1f} µm" if rz is not None else ""


def error_bars(ax, x, y, err, spread=None, **kw):
    """Points ``(x, y)`` with capped bars of ±1 estimated error ``err`` (NaN: no bar at that
    point; None or all NaN: the points alone) over pale uncapped bars of ±1 realization
    standard deviation ``spread`` (None or all 0: none); ``kw`` styles the points
    (``fmt``, ``color``, ``label``, ...).  Returns the estimated error's
    :class:`~matplotlib.container.ErrorbarContainer`."""
    import numpy as np

    color = kw.get("color")
    if spread is not None and np.nanmax(np.abs(spread), initial=0.0) > 0:
        ax.errorbar(x, y, yerr=spread, fmt="none", ecolor=color, elinewidth=3.0, alpha=0.3,
                    capsize=0, zorder=kw.get("zorder", 2) - 0.5)
    err = None if err is None else np.asarray(err, dtype=float)
    has = err is not None and np.isfinite(err).any()
    kw.setdefault("capsize", 2.5)
    kw.setdefault("elinewidth", 0.9)
    return ax.errorbar(x, y, yerr=err if has else None, **kw)


def error_caption(fig, errors, spread: bool, width: int = 100):
    """A caption under ``fig`` saying what its bars are.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    errors : iterable of (array_like, str, str)
        Each plotted estimated error, its ``method`` attribute and what it is the error of
        (e.g. ``"rz20 Sr"``).
    spread : bool
        Whether the figure has the pale bars of ±1 realization standard deviation.
    width : int
        Characters per caption line.

    Notes
    -----
    The caption names the method of the errors with a finite value ("Capped bars: ±1
    estimated error (...)"; each one once, prefixed by what it is the error of when they
    differ), says that points without a bar are not estimated when some error is NaN, and
    with no finite error at all names the reasons instead.
    """
    import textwrap

    import numpy as np

    errors = [(np.asarray(e, dtype=float), str(m), str(w)) for e, m, w in errors]
    finite = [(m, w) for e, m, w in errors if np.isfinite(e).any()]
    methods = list(dict.fromkeys(m for m, _ in finite))
    if len(methods) > 1:
        methods = [f"{w}: {m}" for m, w in finite]
    if methods:
        text = "Capped bars: ±1 estimated error (" + "; ".join(methods) + ")."
        if any(np.isnan(e).any() for e, _, _ in errors):
            text += " Points without a capped bar: error not estimated."
    else:
        text = ("No estimated-error bars: "
                + ("; ".join(dict.fromkeys(m for _, m, _ in errors)) or "not estimated") + ".")
    if spread:
        text += " Pale bars: ±1 standard deviation of the realizations."
    fig.text(0.01, 0.0, textwrap.fill(text, width), ha="left", va="top", fontsize=7)
