"""GW against the BEM mesoscale on the same surface: μ_ss(fn) and Sr(fn) of two NFT artifacts
(``make paper``'s ``nft-rz20.h5`` and ``bem/nft-rz20.h5``; docs/bem.md)."""

from __future__ import annotations

from pathlib import Path

from .style import save, start


def plot_models(paths: dict, outdir) -> list[Path]:
    """One figure, two panels: ``mu_ss`` and ``Sr`` at ``u_max`` against ``fn``, one line per
    model (realization mean, bars: standard deviation).

    Parameters
    ----------
    paths : dict of str to Path
        ``{label: nft.h5}``, e.g. ``{"GW": ..., "BEM": ...}``.
    outdir : Path

    Returns
    -------
    list of Path
        The PNG written.
    """
    from ..artifacts import open_artifact

    plt, outdir = start(outdir)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    for (label, p), mk in zip(paths.items(), ("o-", "s--", "^:")):
        with open_artifact(p, "nft") as f:
            fn = f["fn"][()]
            a.errorbar(fn, f["mu_ss_mean"][()], yerr=f["mu_ss_std"][()], fmt=mk, ms=4,
                       capsize=2, label=f"{label} ({f.attrs.get('model', 'gw')})")
            b.errorbar(fn, f["sr_mean"][:, -1], yerr=f["sr_std"][:, -1], fmt=mk, ms=4,
                       capsize=2, label=label)
    a.set_xlabel("normal stress $f_n$ (MPa)")
    a.set_ylabel(r"steady friction coefficient $\mu_{ss}$")
    b.set_xlabel("normal stress $f_n$ (MPa)")
    b.set_ylabel("real contact ratio $S_r$")
    a.legend(fontsize=8)
    b.legend(fontsize=8)
    fig.suptitle("the same Rz 20 µm surface: independent asperities (GW) vs the elastic "
                 "half-space (BEM)", fontsize=9)
    return [save(fig, Path(outdir) / "gw_vs_bem_mu_sr.png")]
