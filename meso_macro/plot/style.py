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

