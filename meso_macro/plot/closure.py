"""The closure split over the contact zone: the law's part and the sampling part.

docs/model.md §7.

``loc.h5`` written with ``localize.all_nodes`` and ``localize.realization: all`` holds per
contact node ``field/closure`` (the realization mean against the FE: the law's error) and
``field/closure_spread`` (the std over the realizations of their signed closures: the
surface's sampling).  One figure maps both.
"""

from __future__ import annotations

import numpy as np

from .style import save


def closure_figure(plt, f, stem, outdir):
    """``<stem>_closure_split.png``: two scatter maps over the touching nodes' ``xy`` (c', 2),
    colour = ``100 field/closure`` and ``100 field/closure_spread`` (%); NaN nodes (not in
    contact over the whole window) grey."""
    g = f["field"]
    xy = g["xy"][()]
    parts = (("closure", "law: mean over realizations vs FE"),
             ("closure_spread", "sampling: std over realizations"))
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 3.8), constrained_layout=True, sharey=True)
    for ax, (key, title) in zip(axes, parts):
        v = 100.0 * g[key][()]
        ok = np.isfinite(v)
        ax.scatter(xy[~ok, 0], xy[~ok, 1], c="0.8", s=10)
        sc = ax.scatter(xy[ok, 0], xy[ok, 1], c=v[ok], s=14, cmap="magma",
                        vmin=0.0, vmax=max(float(np.nanmax(v)) if ok.any() else 1.0, 1e-9))
        p95 = float(np.nanpercentile(v, 95)) if ok.any() else float("nan")
        ax.set_title(f"{title}\np95 {p95:.2f} %", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        fig.colorbar(sc, ax=ax, label="closure (%)", shrink=0.85)
    axes[0].set_ylabel("y (mm)")
    return save(fig, outdir / f"{stem}_closure_split.png")
