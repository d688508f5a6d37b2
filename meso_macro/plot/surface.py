"""Figures of an nft artifact's ``surface/`` group (height-map sources only).

* ``<stem>_surface_map.png``: the levelled height map (µm) with its summits (the asperities),
  interpolated points hatched in grey;
* ``<stem>_surface_psd.png``: the radially averaged 2-D power spectral density of the map
  (SurfaceTopography, Hann window on a scan) with the spectral moments and Nayak's alpha;
* ``<stem>_surface_hist.png``: histograms of the summit heights and tip radii, with the counted
  means and the McCool/Nayak values (:mod:`meso_macro.meso.summits`).

The Gaussian lattice has no map: no figure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .style import save


def load(f) -> dict | None:
    """The ``surface/`` group of an open nft artifact as arrays, or None without a map."""
    if "surface" not in f or "heights" not in f["surface"]:
        return None
    g = f["surface"]
    d = {k: g[k][()] for k in ("x", "y", "z", "beta", "heights")}
    # the lattice's BEM caps (nft.model bem) have no filled points
    d["filled"] = g["filled"][()] if "filled" in g else np.zeros(d["heights"].shape, bool)
    d["dx"], d["dy"] = float(g["heights"].attrs["dx"]), float(g["heights"].attrs["dy"])
    d["attrs"] = dict(g.attrs)
    return d


def _fig_map(plt, d, stem, outdir):
    h = d["heights"] * 1e3
    ny, nx = h.shape
    lx, ly = nx * d["dx"], ny * d["dy"]
    fig, ax = plt.subplots(figsize=(6.4, 6.4 * min(max(ly / lx, 0.4), 2.5) * 0.85 + 0.6))
    im = ax.imshow(h, origin="lower", extent=(0, lx, 0, ly), cmap="gray", aspect="equal",
                   interpolation="nearest")
    if d["filled"].any():
        ax.contourf(np.linspace(0, lx, nx), np.linspace(0, ly, ny), d["filled"], levels=[0.5, 1.5],
                    colors="none", hatches=["////"])
    ax.scatter(d["x"], d["y"], s=max(0.5, 30.0 / np.sqrt(d["z"].size)), c="tab:red",
               linewidths=0, label=f"{d['z'].size} summits")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.grid(False)
    ax.legend(loc="upper right", fontsize=7, markerscale=4)
    fig.colorbar(im, ax=ax, label="height (µm)", shrink=0.8)
    ax.set_title(f"{stem}: levelled height map, {nx} x {ny} px, "
                 f"dx = {d['dx'] * 1e3:.3g} µm, dy = {d['dy'] * 1e3:.3g} µm", fontsize=9)
    return save(fig, outdir / f"{stem}_surface_map.png")


def _psd(d):
    import SurfaceTopography as st

    a = d["attrs"]
    ny, nx = d["heights"].shape
    t = st.Topography(np.ascontiguousarray(d["heights"].T), (nx * d["dx"], ny * d["dy"]),
                      periodic=str(a.get("source")) == "self_affine")
    q, C = t.power_spectrum_from_area()
    ok = np.isfinite(C) & (C > 0) & (q > 0)
    q, C = q[ok], C[ok]
    keep = C > 1e-12 * C.max() if C.size else C > 0   # drop the round-off floor past a cutoff
    return q[keep], C[keep]


def _fig_psd(plt, d, stem, outdir):
    q, C = _psd(d)
    a = d["attrs"]
    fig, ax = plt.subplots(figsize=(6.0, 4.4))
    ax.loglog(q, C, lw=1.4)
    ax.set_xlabel("wavevector q (1/mm)")
    ax.set_ylabel(r"radial 2-D PSD $C(q)$ (mm$^4$)")
    if float(a.get("short_cutoff", -1.0)) > 0:
        ax.axvline(2 * np.pi / float(a["short_cutoff"]), color="k", ls=":", lw=1,
                   label="short cutoff")
        ax.legend(fontsize=7)
    ax.set_title(f"{stem}: $m_0$ = {a['m0']:.3g} mm², $m_2$ = {a['m2']:.3g}, "
                 f"$m_4$ = {a['m4']:.3g} 1/mm², Nayak α = {a['nayak_alpha']:.3g}", fontsize=9)
    return save(fig, outdir / f"{stem}_surface_psd.png")


def _fig_hist(plt, d, stem, outdir):
    a = d["attrs"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9.6, 3.8))
    z = d["z"] * 1e3
    ax1.hist(z, bins=max(10, min(80, int(np.sqrt(z.size)))), density=True, color="tab:blue",
             alpha=0.7)
    s_n = float(a["height_std_nayak"]) * 1e3
    if np.isfinite(s_n) and s_n > 0:
        zz = np.linspace(z.min(), z.max(), 200)
        ax1.plot(zz, np.exp(-0.5 * ((zz - z.mean()) / s_n) ** 2) / (s_n * np.sqrt(2 * np.pi)),
                 "k--", lw=1, label=f"Gaussian, Nayak std {s_n:.3g} µm")
    ax1.set_xlabel("summit height z (µm)")
    ax1.set_ylabel("probability density (1/µm)")
    ax1.set_title(f"std counted {z.std():.3g} µm", fontsize=9)
    ax1.legend(fontsize=7)
    b = d["beta"] * 1e3
    ax2.hist(b, bins=np.geomspace(b.min(), b.max() * 1.0001, 40), color="tab:orange", alpha=0.7)
    ax2.set_xscale("log")
    ax2.axvline(b.mean(), color="k", lw=1, label=f"mean counted {b.mean():.3g} µm")
    ax2.axvline(float(a["mean_radius_nayak"]) * 1e3, color="k", ls="--", lw=1,
                label=f"Nayak 1/mean curvature {float(a['mean_radius_nayak']) * 1e3:.3g} µm")
    ax2.set_xlabel(r"summit tip radius $\beta_i$ (µm)")
    ax2.set_ylabel("summits")
    ax2.legend(fontsize=7)
    fig.suptitle(f"{stem}: {z.size} summits, density {a['density_counted']:.4g}/mm² counted, "
                 f"{a['density_nayak']:.4g}/mm² Nayak", fontsize=9)
    fig.tight_layout()
    return save(fig, outdir / f"{stem}_surface_hist.png")


def plot_surface(plt, f, stem: str, outdir: Path) -> list[Path]:
    """The three surface figures of the open nft artifact ``f`` (none for the lattice)."""
    d = load(f)
    if d is None:
        return []
    if "m0" not in d["attrs"]:          # the lattice's BEM caps: a map, no spectrum
        return [_fig_map(plt, d, stem, outdir)]
    return [_fig_map(plt, d, stem, outdir), _fig_psd(plt, d, stem, outdir),
            _fig_hist(plt, d, stem, outdir)]
