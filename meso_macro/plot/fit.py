"""Figures of the ``fit`` stage: the paper's Figs. 3 and 4 with the macro law on the NFT.

* ``<stem>_fig3_ft_u.png`` — friction stress against sliding displacement at every normal-stress
  level: NFT mean curves (solid lines, ±1 std band; dotted for a level left out of the
  alpha_t, r fit, fit.h5 ``fitted``) and the fitted macro law driven along the same path (open
  circles).
* ``<stem>_fig4_mu_fn.png`` — steady friction coefficient against normal stress: NFT (closed
  circles; capped bars ±1 estimated error, fit.h5 ``errors/mu_ss``, none where NaN; pale bars
  ±1 realization std) and macro law (open circles at the levels, dashed ``T(fn)/fn`` of the
  fitted form between and beyond them); a caption names the errors' ``method``.
* ``<stem>_forms.png`` — every fitted form (``forms/*``): curve RMS and |steady error| per level
  against the targets (2 %, 1 %), the law's form drawn thick.
* ``fit_fig4_mu_fn.png`` — with several artifacts, Fig. 4 with every surface on one axis.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .style import error_bars, error_caption, save, start, surface_label



def _load(path):
    from ..artifacts import artifact_config, open_artifact

    with open_artifact(path, "fit") as f:
        d = {k: f[k][()] for k in ("fn", "u", "ft_meso", "ft_macro", "ft_ss_meso",
                                   "ft_ss_macro", "rms") if k in f}
        for k in ("ft_meso_std", "mu_ss_meso_std"):
            d[k] = f[k][()] if k in f else None
        d["errors"] = {k: _error(f, k, d["fn"].size) for k in ("T", "mu_ss")}
        d["params"] = {k: (v.decode() if isinstance(v, bytes) else v)
                       for k, v in f["params"].attrs.items() if k != "units"}
        d["law"] = _law(f)
        d["forms"] = {k: {q: g[q][()] for q in ("rms_rel", "steady_err")}
                      for k, g in f["forms"].items() if "rms_rel" in g} if "forms" in f else {}
        cfg = artifact_config(f)
        d["fitted"] = f["fitted"][()].astype(bool) if "fitted" in f else None
    d["surface"] = surface_label(cfg.get("surface", {}))
    return d


def _error(f, name: str, L: int) -> tuple[np.ndarray, str]:
    """fit.h5 ``errors/<name>`` (L,) and its ``method``; NaN and why for a fit.h5 without them."""
    key = f"errors/{name}"
    if key not in f:
        return np.full(L, np.nan), "not estimated (the fit artifact has no errors/)"
    method = f[key].attrs.get("method", "")
    return (np.asarray(f[key][()], dtype=np.float64),
            (method.decode() if isinstance(method, bytes) else str(method)) or
            "method not stated")


def _law(f):
    """The fitted law (its T(fn) draws the dashed line of Fig. 4), or None."""
    from ..errors import ArtifactError
    from ..stages.law import law_from_fit

    try:
        return law_from_fit(f)
    except ArtifactError:
        return None


def _label(d):
    return d["surface"]


def _fig3(plt, d, out: Path) -> Path:
    fn, u = d["fn"], d["u"] * 1e3  # µm
    L, M = d["ft_meso"].shape
    cmap = plt.get_cmap("viridis")
    fig, ax = plt.subplots(figsize=(5.2, 3.9))
    step = max(1, M // 18)
    for lvl in range(L - 1, -1, -1):
        c = cmap(lvl / max(L - 1, 1) * 0.9)
        left = d.get("fitted") is not None and not d["fitted"][lvl]
        ax.plot(u, d["ft_meso"][lvl], ":" if left else "-", color=c, lw=1.3,
                label=f"{fn[lvl]:g} MPa" + (" (not in αt, r fit)" if left else ""))
        if d.get("ft_meso_std") is not None:
            s = d["ft_meso_std"][lvl]
            ax.fill_between(u, d["ft_meso"][lvl] - s, d["ft_meso"][lvl] + s, color=c,
                            alpha=0.15, lw=0)
        ax.plot(u[::step], d["ft_macro"][lvl, ::step], "o", mfc="none", mec=c, ms=4.0,
                mew=0.9)
    ax.plot([], [], "k-", lw=1.3, label="NFT (mean)")
    ax.plot([], [], "ko", mfc="none", ms=4.0, label="macro FM (fit)")
    ax.set_xlabel("sliding displacement u (µm)")
    ax.set_ylabel("friction stress $f_t$ (MPa)")
    ax.set_xlim(0, u[-1])
    ax.set_ylim(0, None)
    p = d["params"]
    title = _label(d)
    form = str(p.get("form", "exp-constant"))
    at = (f"αt = {p['alpha_t_scale']:.3g} kt(fn)" if "alpha_t_scale" in p
          else f"αt = {p['alpha_t']:.3g} MPa/mm")
    sl = "T = PCHIP(τ Sr)" if form.startswith("table") else f"b = {p['b']:.3g} /MPa"
    ax.set_title((title + "   " if title else "") + f"{form}: {at}, r = {p['r']:.3g} /mm, "
                 + sl, fontsize=8)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False,
              title="$f_n$", title_fontsize=8)
    fig.tight_layout()
    return save(fig, out)


def _mu_axes(plt, ax, d, color, marker="o", label=""):
    """One surface on Fig. 4: the NFT's ``mu_ss`` with its bars, the law's at the levels and
    its ``T(fn)/fn``; returns the plotted estimated error, its method and the series' name."""
    fn = d["fn"]
    mu = d["ft_ss_meso"] / fn
    std = d.get("mu_ss_meso_std")
    err, method = d.get("errors", {}).get("mu_ss", (None, "not estimated"))
    error_bars(ax, fn, mu, err, std, fmt=marker, color=color, ms=5, lw=0.8,
               label=f"NFT {label}".strip())
    ax.plot(fn, d["ft_ss_macro"] / fn, marker, mfc="white", mec=color, ms=8, mew=1.0,
            label=f"macro FM {label}".strip(), zorder=1)
    if d.get("law") is not None:
        x = np.linspace(fn[0] * 0.8, fn[-1] * 1.05, 200)
        ax.plot(x, d["law"].strength(x) / x, "--", color=color, lw=0.8, zorder=0)
    return (np.full(fn.size, np.nan) if err is None else err), method, label or "mu_ss"


def _fig4(plt, ds, out: Path) -> Path:
    fig, ax = plt.subplots(figsize=(4.6, 3.6))
    colors = plt.get_cmap("tab10")
    markers = "osD^v"
    errors = [_mu_axes(plt, ax, d, colors(i), markers[i % len(markers)], _label(d))
              for i, d in enumerate(ds)]
    ax.set_xlabel("normal stress $f_n$ (MPa)")
    ax.set_ylabel(r"friction coefficient $\mu_{ss} = f_t/f_n$")
    ax.set_xlim(0, None)
    ax.legend(frameon=False)
    fig.tight_layout()
    spread = any(d.get("mu_ss_meso_std") is not None and np.any(d["mu_ss_meso_std"] > 0)
                 for d in ds)
    error_caption(fig, errors, spread, width=80)
    return save(fig, out)


def _forms(plt, d, out: Path) -> Path:
    """Per-level curve RMS and steady error of every fitted form, with the targets."""
    fig, axes = plt.subplots(1, 2, figsize=(7.6, 3.2))
    fn = d["fn"]
    chosen = str(d["params"].get("form", ""))
    for i, (name, r) in enumerate(sorted(d["forms"].items())):
        kw = {"lw": 2.0 if name == chosen else 1.0, "marker": "os^D"[i % 4], "ms": 4,
              "label": name + (" (law)" if name == chosen else "")}
        axes[0].plot(fn, 100 * r["rms_rel"], **kw)
        axes[1].plot(fn, 100 * np.abs(r["steady_err"]), **kw)
    for ax, tgt, lab in ((axes[0], 2.0, "curve RMS / steady stress (%)"),
                         (axes[1], 1.0, "|steady error| (%)")):
        ax.axhline(tgt, color="k", ls="--", lw=0.8)
        ax.set_xscale("log")
        ax.set_xlabel("normal stress $f_n$ (MPa)")
        ax.set_ylabel(lab)
        ax.set_ylim(0, None)
    axes[0].legend(frameon=False, fontsize=7)
    axes[0].set_title(_label(d) + " forms of the law against the NFT (dashed: target)",
                      fontsize=8, loc="left")
    fig.tight_layout()
    return save(fig, out)


def plot(paths, outdir) -> list[Path]:
    """Draw the fit figures of one or more ``fit.h5`` artifacts.

    Parameters
    ----------
    paths : list of path-like
        Fit artifacts.
    outdir : path-like
        Output folder (created).

    Returns
    -------
    list of Path
        The PNG files written.
    """
    plt, outdir = start(outdir)
    ds, written = [], []
    for p in paths:
        d = _load(p)
        ds.append(d)
        stem = Path(p).stem
        written.append(_fig3(plt, d, outdir / f"{stem}_fig3_ft_u.png"))
        written.append(_fig4(plt, [d], outdir / f"{stem}_fig4_mu_fn.png"))
        if d["forms"]:
            written.append(_forms(plt, d, outdir / f"{stem}_forms.png"))
    if len(ds) > 1:
        written.append(_fig4(plt, ds, outdir / "fit_fig4_mu_fn.png"))
    return written


__all__ = ["plot"]
