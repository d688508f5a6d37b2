"""Figures of the ``nft`` stage: the paper's Fig. 3 and Fig. 4 analogs.

* ``<stem>_ft_u.png`` (one per artifact): friction stress against sliding displacement, one
  curve per normal-stress level, realization mean with a +-1 standard deviation band.
* ``<stem>_mu_ss.png`` (one artifact) or ``mu_ss_vs_fn.png`` (several): steady friction
  coefficient ``mu_ss = ft(u_max)/fn`` against ``fn``, one series per artifact labelled by its
  roughness Rz, error bars +-1 standard deviation over realizations.
* for a height-map surface (``surface.source`` self_affine or file) the height map with its
  summits, the PSD and the summit histograms (:mod:`meso_macro.plot.surface`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .style import save, shared_name, start, surface_label

from ..artifacts import artifact_config, open_artifact


def _load(path):
    with open_artifact(path, "nft") as f:
        cfg = artifact_config(f)
        data = {k: f[k][()] for k in ("fn", "u", "ft_mean", "ft_std", "mu_ss")}
        n_asp = int(f["params"].attrs["N"]) if "params" in f else 0
    data["rz"] = float(cfg["surface"]["rz"])
    data["surface"] = surface_label(cfg["surface"])
    data["N"] = n_asp or int(cfg["surface"]["n"]) ** 2
    data["K"] = data["mu_ss"].shape[1]
    data["stem"] = Path(path).stem
    return data


def _fig_ft_u(plt, d, outdir: Path) -> Path:
    fig, ax = plt.subplots(figsize=(7.2, 4.6))
    L = d["fn"].size
    cmap = plt.get_cmap("viridis")
    u_um = d["u"] * 1e3
    for l in range(L):
        col = cmap(l / max(L - 1, 1) * 0.9)
        m, s = d["ft_mean"][l], d["ft_std"][l]
        ax.fill_between(u_um, m - s, m + s, color=col, alpha=0.25, lw=0)
        ax.plot(u_um, m, color=col, lw=1.6, label=f"{d['fn'][l]:g}")
    ax.set_xlabel("sliding displacement u (µm)")
    ax.set_ylabel("friction stress $f_t$ (MPa)")
    ax.set_title(f"Numerical friction test, {d['surface']}\n"
                 f"mean ± 1 s.d. of {d['K']} realizations, N = {d['N']} asperities",
                 fontsize=10)
    ax.set_xlim(u_um[0], u_um[-1])
    ax.set_ylim(bottom=0.0)
    ax.legend(title="$f_n$ (MPa)", fontsize=8, title_fontsize=8, loc="upper left",
              bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    p = outdir / f"{d['stem']}_ft_u.png"
    return save(fig, p)


def _fig_mu(plt, datas, outdir: Path) -> Path:
    fig, ax = plt.subplots(figsize=(6.0, 4.4))
    markers = "osD^v<>"
    for i, d in enumerate(sorted(datas, key=lambda x: x["rz"])):
        mu = d["mu_ss"]
        mean = mu.mean(axis=1)
        std = mu.std(axis=1, ddof=1) if mu.shape[1] > 1 else np.zeros_like(mean)
        ax.errorbar(d["fn"], mean, yerr=std, marker=markers[i % len(markers)], ms=5,
                    capsize=3, lw=1.3, label=d["surface"] + f" ({d['stem']})")
    ax.set_xlabel("normal stress $f_n$ (MPa)")
    ax.set_ylabel(r"steady friction coefficient $\mu_{ss} = f_t(u_{max})/f_n$ (-)")
    ax.set_title("Pressure dependence of friction (NFT, mean ± 1 s.d.)", fontsize=10)
    ax.set_xlim(left=0.0)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save(fig, outdir / shared_name(datas, "mu_ss", "mu_ss_vs_fn.png"))


def plot(paths, outdir) -> list[Path]:
    """Write the NFT figures of the artifacts ``paths`` into ``outdir``.

    Parameters
    ----------
    paths : sequence of path-like
        ``nft`` artifacts (checked with :func:`meso_macro.artifacts.open_artifact`).
    outdir : path-like
        Destination folder (created if missing).

    Returns
    -------
    list of Path
        One ``<stem>_ft_u.png`` per artifact, then the shared mu_ss figure.

    Notes
    -----
    Fig. 3 analog: ``ft_mean[l]`` (M,) against ``u`` (µm) with the band
    ``ft_mean +- ft_std``.  Fig. 4 analog: ``mean_k mu_ss[l, k]`` against ``fn[l]`` with
    ``std_k`` error bars, one series per artifact.  matplotlib (Agg) is imported here only.
    """
    plt, outdir = start(outdir)
    datas = [_load(p) for p in paths]
    out = [_fig_ft_u(plt, d, outdir) for d in datas]
    if datas:
        out.append(_fig_mu(plt, datas, outdir))
    from .surface import plot_surface

    for p in paths:
        with open_artifact(p, "nft") as f:
            out.extend(plot_surface(plt, f, Path(p).stem, outdir))
    return out
