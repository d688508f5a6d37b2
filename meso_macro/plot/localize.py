"""Figures of ``mmc localize``: the paper's Figs. 8B/10B/13B, 9/11/14 and 12B/14B analogs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .style import pyplot, save

LABELS = ("A", "B", "C")



def _friction_figure(plt, f, stem, outdir):
    names = list(f["points"])
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.4), squeeze=False)
    for ax, name in zip(axes[0], names):
        g = f["points"][name]
        ux = g["u"][:, 0]
        ax.plot(ux * 1e3, g["ft_meso"][:, 0], "-", color="C0", lw=1.6, label="meso (asperities)")
        ax.plot(ux * 1e3, g["ft_macro"][:, 0], "o", mfc="none", color="C3", ms=4,
                label="macro (FE node)")
        for lab, i in zip(LABELS, g["map_steps"][()]):
            ax.annotate(lab, (ux[i] * 1e3, g["ft_meso"][i, 0]), textcoords="offset points",
                        xytext=(4, -12), fontweight="bold")
            ax.plot(ux[i] * 1e3, g["ft_meso"][i, 0], "k.", ms=8)
        # frame the stick-to-slip transient: up to 4x the slip at which |ft| reaches 98 % of
        # its final value (the steady plateau beyond adds nothing but width)
        mag = np.linalg.norm(g["ft_meso"][()], axis=1)
        reach = np.flatnonzero(mag >= 0.98 * mag[-1])
        iA = int(g["map_steps"][0])
        if reach.size and mag[-1] > 0:
            span = abs(ux[reach[0]] - ux[iA])
            lo, hi = min(ux.min(), ux[iA]), ux[iA] + 4.0 * span
            if span > 0 and hi < ux.max():
                ax.set_xlim(lo * 1e3 - 0.02 * (hi - lo) * 1e3, hi * 1e3)
        xy = g.attrs["xy_node"]
        c = float(g.attrs["closure"])
        ctext = f"{100 * c:.2f} %" if np.isfinite(c) else "n/a (no macro friction)"
        ax.set_title(f"{name}: node at ({xy[0]:.2f}, {xy[1]:.2f}) mm\n"
                     f"steady-sliding closure error {ctext}", fontsize=9)
        ax.set_xlabel("sliding displacement $u_x$ at the node (µm)")
        ax.set_ylabel("friction stress $f_{t,x}$ (MPa)")
        ax.legend(fontsize=8, loc="lower right")
    out = outdir / f"{stem}_friction_vs_slip.png"
    return save(fig, out)


def _map_figure(plt, f, stem, outdir, name):
    g = f["points"][name]
    maps = g["maps"][()]
    vmax = max(float(maps.max()), 1e-12)
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.6), constrained_layout=True)
    L = 1.0
    try:
        import yaml
        L = yaml.safe_load(f.attrs["config"])["surface"]["side"]
    except Exception:  # noqa: BLE001 - cosmetic only
        pass
    xy = f["asperity_xy"][()] if maps.ndim == 2 else None   # summits, not a lattice
    for ax, lab, m, t in zip(axes, LABELS, maps, g["map_times"][()]):
        if xy is None:
            im = ax.imshow(m, origin="lower", extent=(0, L, 0, L), vmin=0.0, vmax=vmax,
                           cmap="inferno", interpolation="nearest")
        else:
            im = ax.scatter(xy[:, 0], xy[:, 1], c=m, s=3, vmin=0.0, vmax=vmax, cmap="inferno",
                            linewidths=0)
            ax.set_aspect("equal")
        ax.set_title(f"{lab}: t = {t:.3g} s, $S_r$ = "
                     f"{g['sr'][int(np.argmin(np.abs(g['time'][()] - t)))]:.4f}", fontsize=9)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.grid(False)
    fig.colorbar(im, ax=axes, label=r"$A_i/(\pi\beta^2)$", shrink=0.9)
    fig.suptitle(f"real contact at {name}", fontsize=10)
    out = outdir / f"{stem}_{name}_contact_maps.png"
    return save(fig, out)


def _field_figure(plt, f, stem, outdir):
    g = f["field"]
    xy, sr, steps = g["xy"][()], g["sr"][()], g["map_steps"][()]
    time = f["time"][()]
    vmax = max(float(sr[steps].max()), 1e-12)
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.6), constrained_layout=True, sharey=True)
    for ax, lab, i in zip(axes, LABELS, steps):
        sc = ax.scatter(xy[:, 0], xy[:, 1], c=sr[i], s=14, vmin=0.0, vmax=vmax, cmap="viridis")
        ax.set_aspect("equal")
        ax.set_title(f"{lab}: t = {time[i]:.3g} s", fontsize=9)
        ax.set_xlabel("x (mm)")
    axes[0].set_ylabel("y (mm)")
    fig.colorbar(sc, ax=axes, label="real contact ratio $S_r$", shrink=0.9)
    out = outdir / f"{stem}_sr_field.png"
    return save(fig, out)


def plot(paths, outdir) -> list[Path]:
    """Friction stress vs sliding displacement, contact-area maps at A/B/C, the Sr field.

    Parameters
    ----------
    paths : list of Path
        loc.h5 artifacts.
    outdir : Path

    Returns
    -------
    list of Path
        The PNG files written.
    """
    from ..artifacts import open_artifact

    plt = pyplot()
    outdir = Path(outdir)
    written = []
    for p in paths:
        with open_artifact(p, "localize") as f:
            stem = Path(p).stem
            written.append(_friction_figure(plt, f, stem, outdir))
            for name in f["points"]:
                written.append(_map_figure(plt, f, stem, outdir, name))
            if "field" in f:
                written.append(_field_figure(plt, f, stem, outdir))
    return written
