"""Figures of the ``nft`` stage: the paper's Fig. 3 and Fig. 4 analogs.

* ``<stem>_ft_u.png`` (one per artifact): friction stress against sliding displacement, one
  curve per normal-stress level, realization mean with a +-1 standard deviation band.
* ``<stem>_mu_ss.png`` (one artifact) or ``mu_ss_vs_fn.png`` (several): two panels against
  ``fn``, the steady friction coefficient ``mu_ss = ft(u_max)/fn`` and the real contact ratio
  ``Sr`` at ``u_max``, realization means, one series per artifact labelled by its surface;
  capped bars +-1 estimated error (nft.h5 ``error/ft_ss``, ``error/sr`` times the value; none
  where NaN or for an artifact without ``error/``), pale bars +-1 standard deviation over the
  realizations, and a caption naming the errors' ``method``.
* for a height-map surface (``surface.source`` self_affine or file) the height map with its
  summits, the PSD and the summit histograms (:mod:`meso_macro.plot.surface`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .style import error_bars, error_caption, save, shared_name, start, surface_label

from ..artifacts import artifact_config, open_artifact


#: The method of an error an nft artifact without ``error/`` does not hold.
NOT_ESTIMATED = "not estimated (the nft artifact has no error/)"


def _relative(f, name: str, L: int) -> tuple[np.ndarray, str]:
    """nft.h5 ``error/<name>`` (L,) and its ``method``; NaN and why without it."""
    key = f"error/{name}"
    if key not in f:
        return np.full(L, np.nan), (NOT_ESTIMATED if "error" not in f
                                    else f"not estimated (the nft artifact has no {key})")
    rel = np.asarray(f[key][()], dtype=np.float64).reshape(-1)
    method = f[key].attrs.get("method", "")
    method = method.decode() if isinstance(method, bytes) else str(method)
    return (rel if rel.size == L else np.full(L, np.nan)), method or "method not stated"


def _sr_end(f) -> tuple[np.ndarray, np.ndarray] | None:
    """Realization mean and standard deviation of ``Sr`` at ``u_max`` (L,), or None."""
    if "sr" in f and f["sr"].ndim == 3:
        sr = np.asarray(f["sr"][:, :, -1], dtype=np.float64)
        return sr.mean(axis=1), (sr.std(axis=1, ddof=1) if sr.shape[1] > 1
                                 else np.zeros(sr.shape[0]))
    if "sr_mean" in f:
        std = f["sr_std"][:, -1] if "sr_std" in f else np.zeros(f["fn"].size)
        return np.asarray(f["sr_mean"][:, -1], dtype=np.float64), std
    return None


def _load(path):
    with open_artifact(path, "nft") as f:
        cfg = artifact_config(f)
        data = {k: f[k][()] for k in ("fn", "u", "ft_mean", "ft_std", "mu_ss")}
        n_asp = int(f["params"].attrs["N"]) if "params" in f else 0
        L = data["fn"].size
        data["err_ft_ss"], data["method_ft_ss"] = _relative(f, "ft_ss", L)
        data["err_sr"], data["method_sr"] = _relative(f, "sr", L)
        data["sr_end"] = _sr_end(f)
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
    """``mu_ss(fn)`` and ``Sr(fn)`` at ``u_max`` of every artifact, with error bars."""
    with_sr = all(d["sr_end"] is not None for d in datas)
    fig, axes = plt.subplots(1, 2 if with_sr else 1, figsize=(8.6 if with_sr else 5.0, 3.8),
                             squeeze=False)
    ax_mu, ax_sr = axes[0, 0], (axes[0, 1] if with_sr else None)
    markers = "osD^v<>"
    colors = plt.get_cmap("tab10")
    errors, spread = [], False
    for i, d in enumerate(sorted(datas, key=lambda x: x["rz"])):
        kw = {"fmt": markers[i % len(markers)] + "-", "color": colors(i), "ms": 4.5, "lw": 1.1,
              "label": d["surface"] + f" ({d['stem']})"}
        mu = d["mu_ss"]
        mean = mu.mean(axis=1)
        std = mu.std(axis=1, ddof=1) if mu.shape[1] > 1 else None
        err = d["err_ft_ss"] * mean
        error_bars(ax_mu, d["fn"], mean, err, std, **kw)
        errors.append((err, d["method_ft_ss"], f"{d['stem']} mu_ss"))
        spread |= std is not None
        if ax_sr is not None:
            sr, sr_std = d["sr_end"]
            err = d["err_sr"] * sr
            error_bars(ax_sr, d["fn"], sr, err, sr_std if mu.shape[1] > 1 else None, **kw)
            errors.append((err, d["method_sr"], f"{d['stem']} Sr"))
    ax_mu.set_ylabel(r"steady friction coefficient $\mu_{ss} = f_t(u_{max})/f_n$ (-)")
    ax_mu.set_title("Pressure dependence of friction (NFT, realization mean)", fontsize=9)
    ax_mu.legend(fontsize=7.5)
    if ax_sr is not None:
        ax_sr.set_ylabel("real contact ratio $S_r$ at $u_{max}$ (-)")
        ax_sr.set_title("Real contact area (NFT, realization mean)", fontsize=9)
        ax_sr.set_ylim(bottom=0.0)
    for ax in axes[0]:
        ax.set_xlabel("normal stress $f_n$ (MPa)")
        ax.set_xlim(left=0.0)
    fig.tight_layout()
    error_caption(fig, errors, spread, width=150 if with_sr else 90)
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
    ``ft_mean +- ft_std``.  Fig. 4 analog: ``mean_k mu_ss[l, k]`` and ``mean_k Sr[l, k, -1]``
    against ``fn[l]``, capped bars ``error/ft_ss[l]`` and ``error/sr[l]`` times the mean (1
    estimated error; none where NaN), pale bars ``std_k``, one series per artifact.
    matplotlib (Agg) is imported here only.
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
