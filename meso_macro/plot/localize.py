"""Figures of ``mmc localize``: the paper's Figs. 8B/10B/13B, 9/11/14 and 12B/14B analogs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .style import save, start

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


def _bem_map_figure(plt, g, stem, outdir, name):
    """The BEM's real-contact image at A, B, C: pressure (grey, bright = high) and the
    stick (blue) / slip (red) state of every pixel of the grid."""
    p, st = g["pressure"][()], g["state"][()]
    dx, dy = float(g["pressure"].attrs["dx"]), float(g["pressure"].attrs["dy"])
    ext = (0.0, p.shape[2] * dx, 0.0, p.shape[1] * dy)
    colours = np.array([[1.0, 1.0, 1.0], [0.12, 0.47, 0.71], [0.84, 0.15, 0.16]])
    fig, axes = plt.subplots(2, 3, figsize=(11, 7.0), constrained_layout=True, squeeze=False)
    vmax = max(float(np.percentile(p[p > 0], 99)) if np.any(p > 0) else 1.0, 1e-12)
    times, sr, t_all = g["map_times"][()], g["sr"][()], g["time"][()]
    for m, lab in enumerate(LABELS):
        im = axes[0, m].imshow(p[m], origin="lower", extent=ext, cmap="gray", vmin=0.0,
                               vmax=vmax, interpolation="nearest")
        i = int(np.argmin(np.abs(t_all - times[m])))
        axes[0, m].set_title(f"{lab}: t = {times[m]:.3g} s, $S_r$ = {sr[i]:.4f}", fontsize=9)
        axes[1, m].imshow(colours[st[m]], origin="lower", extent=ext, interpolation="nearest")
        axes[1, m].set_title(f"stick (blue) {int(np.sum(st[m] == 1))} px, slip (red) "
                             f"{int(np.sum(st[m] == 2))} px", fontsize=9)
        for ax in axes[:, m]:
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
            ax.grid(False)
    fig.colorbar(im, ax=axes[0], label="BEM contact pressure (MPa)", shrink=0.9)
    fig.suptitle(f"real contact at {name} (BEM, {p.shape[2]} x {p.shape[1]} pixels)",
                 fontsize=10)
    return save(fig, outdir / f"{stem}_{name}_contact_maps.png")


def _map_figure(plt, f, stem, outdir, name):
    g = f["points"][name]
    if "pressure" in g:
        return _bem_map_figure(plt, g, stem, outdir, name)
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
    """Friction stress vs sliding displacement, contact-area maps at A/B/C, the Sr field, and
    for ``patch``/``zone`` their maps, profiles, real-contact image and forces.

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

    plt, outdir = start(outdir)
    written = []
    for p in paths:
        with open_artifact(p, "localize") as f:
            stem = Path(p).stem
            written.append(_friction_figure(plt, f, stem, outdir))
            for name in f["points"]:
                written.append(_map_figure(plt, f, stem, outdir, name))
            if "field" in f:
                written.append(_field_figure(plt, f, stem, outdir))
            if "field/closure_spread" in f:
                from .closure import closure_figure

                written.append(closure_figure(plt, f, stem, outdir))
            written += plot_placements(plt, f, stem, outdir)
    return written


# ---------------------------------------------------------------- patch and zone
def _labels(g):
    return [s.decode() if isinstance(s, bytes) else str(s) for s in g.attrs["map_labels"]]


def _contact_image(g, m, pixel):
    """Real-contact fraction on a pixel grid (bright = contact): ``sum A_i / pixel²``."""
    x, y = g["x"][()], g["y"][()]
    beta = g["beta"][()].astype(float)
    area = np.pi * beta ** 2 * g["delta_beta"][m].astype(float)
    ex = np.arange(x.min(), x.max() + pixel, pixel)
    ey = np.arange(y.min(), y.max() + pixel, pixel)
    img, _, _ = np.histogram2d(y, x, bins=(ey, ex), weights=area)
    return img / pixel ** 2, (ex[0], ex[-1], ey[0], ey[-1])


def _bright(img):
    """Grey-scale ceiling: the 99th percentile of the touching pixels (a few saturate)."""
    on = img[img > 0]
    return max(float(np.percentile(on, 99)), 1e-12) if on.size else 1.0


def _state_image(x, y, state, pixel, ext):
    """RGB image of the per-asperity contact state: white open, blue stick, red slip."""
    nx = max(1, int(round((ext[1] - ext[0]) / pixel)))
    ny = max(1, int(round((ext[3] - ext[2]) / pixel)))
    ix = np.clip(((x - ext[0]) / pixel).astype(int), 0, nx - 1)
    iy = np.clip(((y - ext[2]) / pixel).astype(int), 0, ny - 1)
    code = np.zeros((ny, nx), dtype=np.int8)
    np.maximum.at(code, (iy, ix), state)
    colours = np.array([[1.0, 1.0, 1.0], [0.12, 0.47, 0.71], [0.84, 0.15, 0.16]])
    return colours[code]


def _map_panel(ax, g, key, m, label, cmap, vmax):
    data = g[key][m]
    if data.ndim == 3:
        data = data[..., 0]
    xs, ys = g["cell_x"][()], g["cell_y"][()]
    h = float(g.attrs["cell"])
    ext = (xs[0] - h / 2, xs[-1] + h / 2, ys[0] - h / 2, ys[-1] + h / 2)
    im = ax.imshow(data, origin="lower", extent=ext, cmap=cmap, vmin=0.0, vmax=vmax,
                   interpolation="nearest")
    ax.set_title(label, fontsize=8)
    ax.set_aspect("equal")
    ax.grid(False)
    return im


def _placement_figure(plt, g, title, out):
    """Rows: map times; columns: real-contact image, contact state, Sr and ft_x cell maps."""
    labels = _labels(g)
    times = g["map_times"][()]
    M = len(labels)
    fig, axes = plt.subplots(M, 4, figsize=(13, 3.0 * M), squeeze=False,
                             constrained_layout=True)
    pixel = float(np.sqrt(g.attrs["area_per_asperity"]))
    srmax = max(float(np.nanmax(g["sr_map"][()])), 1e-12)
    ftmax = max(float(np.nanmax(np.abs(g["ft_map"][..., 0]))), 1e-12)
    x, y = g["x"][()], g["y"][()]
    for m in range(M):
        img, ext = _contact_image(g, m, pixel)
        a = axes[m]
        a[0].imshow(img, origin="lower", extent=ext, cmap="gray", vmin=0.0,
                    vmax=_bright(img), interpolation="nearest")
        a[0].set_title(f"{labels[m]}: t = {times[m]:.3g} s, real contact (bright)", fontsize=8)
        a[0].grid(False)
        st = g["state"][m]
        a[1].imshow(_state_image(x, y, st, pixel, ext), origin="lower", extent=ext,
                    interpolation="nearest")
        a[1].grid(False)
        a[1].set_title(f"state: stick (blue) {int(np.sum(st == 1))}, "
                       f"slip (red) {int(np.sum(st == 2))}", fontsize=8)
        im_s = _map_panel(a[2], g, "sr_map", m, "$S_r$ per cell", "viridis", srmax)
        im_f = _map_panel(a[3], g, "ft_map", m, "$f_{t,x}$ per cell (MPa)", "magma", ftmax)
        for ax in a:
            ax.set_xlabel("x (mm)", fontsize=8)
        a[0].set_ylabel("y (mm)")
    fig.colorbar(im_s, ax=axes[:, 2], shrink=0.6, label="$S_r$")
    fig.colorbar(im_f, ax=axes[:, 3], shrink=0.6, label="$f_{t,x}$ (MPa)")
    fig.suptitle(title, fontsize=10)
    return save(fig, out)


def _zone_contact_figure(plt, g, stem, outdir):
    """The paper-like image of the whole zone (bright = real contact) beside the FE pressure."""
    labels = _labels(g)
    times = g["map_times"][()]
    M = len(labels)
    fig, axes = plt.subplots(2, M, figsize=(3.8 * M, 7.0), squeeze=False,
                             constrained_layout=True)
    xy, fem_fn = g["fem_xy"][()], g["fem_fn"][()]
    if g.attrs.get("half_mirrored", False):
        xy = np.r_[xy, xy * [1, -1]]
        fem_fn = np.c_[fem_fn, fem_fn]
    pmax = max(float(fem_fn.max()), 1e-12)
    pixel = 2.0 * float(np.sqrt(g.attrs["area_per_asperity"]))   # 2 x 2 asperities a pixel
    for m in range(M):
        ax = axes[0, m]
        tc = ax.tricontourf(xy[:, 0], xy[:, 1], fem_fn[m], levels=np.linspace(0, pmax, 21),
                            cmap="viridis")
        ax.set_aspect("equal")
        ax.set_title(f"{labels[m]}: t = {times[m]:.3g} s, FE pressure", fontsize=8)
        img, ext = _contact_image(g, m, pixel)
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
        ax2 = axes[1, m]
        ax2.imshow(img, origin="lower", extent=ext, cmap="gray", vmin=0.0, vmax=_bright(img),
                   interpolation="nearest")
        fm, ff = g["force_meso"][m], g["force_fem"][m]
        ax2.set_title(f"real contact; $F_z$ meso {fm[2]:.3g} / FE {ff[2]:.3g} N\n"
                      f"$F_x$ meso {fm[0]:.3g} / FE {ff[0]:.3g} N", fontsize=8)
        for a in (ax, ax2):
            a.grid(False)
            a.set_xlabel("x (mm)")
    axes[0, 0].set_ylabel("y (mm)")
    axes[1, 0].set_ylabel("y (mm)")
    fig.colorbar(tc, ax=axes[0, :], shrink=0.8, label="FE normal stress $f_n$ (MPa)")
    return save(fig, outdir / f"{stem}_zone_real_contact.png")


def _profiles_figure(plt, g, title, out):
    """Radial profiles of Sr, ft_x and fn at the map times."""
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.3), constrained_layout=True)
    r = g["profile_r"][()]
    for m, lab in enumerate(_labels(g)):
        axes[0].plot(r, g["sr_profile"][m], "-o", ms=2, label=lab)
        axes[1].plot(r, g["ft_profile"][m, :, 0], "-o", ms=2, label=lab)
        axes[2].plot(r, g["fn_profile"][m], "-o", ms=2, label=lab)
    for ax, yl in zip(axes, ("$S_r$", "$f_{t,x}$ (MPa)", "$f_n$ (MPa)")):
        ax.set_xlabel("r (mm)")
        ax.set_ylabel(yl)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    return save(fig, out)


def _zone_force_figure(plt, f, stem, outdir):
    """The zone's integrated normal and friction force against the FE's, over time."""
    g = f["zone"]
    t = f["time"][()]
    fm, ff = g["force_meso_history"][()], g["force_fem_history"][()]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.3), constrained_layout=True)
    for ax, j, name in zip(axes, (2, 0), ("normal force $F_z$", "friction force $F_x$")):
        ax.plot(t, ff[:, j], "o", mfc="none", color="C3", ms=3, label="FE (fem.h5 force)")
        ax.plot(t, fm[:, j], "-", color="C0", lw=1.4, label="zone (asperities)")
        for lab, i in zip(_labels(g), g["map_steps"][()]):
            ax.annotate(lab, (t[i], fm[i, j]), textcoords="offset points", xytext=(3, 4),
                        fontweight="bold")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"{name} (N)")
        ax.legend(fontsize=7)
    return save(fig, outdir / f"{stem}_zone_force.png")


def _patch_figures(plt, f, stem, outdir):
    written = []
    for name in f["patch"]:
        g = f["patch"][name]
        written.append(_placement_figure(plt, g, f"patch {name} (L x L around "
                                         f"{tuple(np.round(g.attrs['centre'], 3))} mm)",
                                         outdir / f"{stem}_patch_{name}_maps.png"))
        written.append(_profiles_figure(plt, g, f"patch {name}: radial profiles",
                                        outdir / f"{stem}_patch_{name}_profiles.png"))
    names = list(f["patch"])
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.3), constrained_layout=True)
    for k, name in enumerate(names):
        g, p = f["patch"][name], f["points"][name]
        t = g["time"][()]
        axes[0].plot(t, p["sr"][()], ":", color=f"C{k}", label=f"{name} point")
        axes[0].plot(t, g["sr"][()], "-", color=f"C{k}", label=f"{name} patch")
        axes[1].plot(t, p["ft_meso"][:, 0], ":", color=f"C{k}")
        axes[1].plot(t, g["ft_meso"][:, 0], "-", color=f"C{k}")
    axes[0].set_ylabel("mean $S_r$")
    axes[1].set_ylabel("mean $f_{t,x}$ (MPa)")
    for ax in axes:
        ax.set_xlabel("time (s)")
    axes[0].legend(fontsize=7)
    written.append(save(fig, outdir / f"{stem}_patch_vs_point.png"))
    return written


def plot_placements(plt, f, stem, outdir) -> list[Path]:
    """The patch and zone figures of one loc.h5 (none in point mode)."""
    written = []
    if "patch" in f:
        written += _patch_figures(plt, f, stem, outdir)
    if "zone" in f:
        g = f["zone"]
        written.append(_zone_contact_figure(plt, g, stem, outdir))
        written.append(_placement_figure(plt, g, "zone: contact state and cell maps",
                                         outdir / f"{stem}_zone_maps.png"))
        written.append(_profiles_figure(plt, g, "zone: radial profiles",
                                        outdir / f"{stem}_zone_profiles.png"))
        written.append(_zone_force_figure(plt, f, stem, outdir))
    return written
