"""Reading an nft artifact into the fit's level data (the ``fit`` stage's input).

:func:`read_nft` checks that the artifact holds the datasets the fit needs and a frictional
recorded ``material.tau``, and returns the level means as :class:`~meso_macro.fit.LevelData`
with the NFT's own steady-friction statistics beside them (:class:`NftLevels`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..artifacts import artifact_config
from ..errors import ArtifactError, InputError
from ..fit import FitOptions, LevelData, check_levels, steady_mu_std

#: Datasets of the nft artifact the fit reads.
NFT_NEEDED = ("fn", "u", "ft_mean", "kn", "kt", "mu_ss")


@dataclass
class NftLevels:
    """The fit's input read from an nft artifact.

    Attributes
    ----------
    levels : LevelData
        Level means: ``fn`` (L,), ``u`` (M,), ``ft_meso`` (L, M), ``kn``, ``kt`` (L,), ``tau``,
        ``ft_std`` (L, M) or None, ``K``, ``T_full = τ Sr_l`` at full sliding (L,) or None.
    mu_ss_nft : (L,) the realization mean of the NFT's ``mu_ss``.
    mu_ss_meso_std : (L,) realization std of the steady-window mean ``ft/fn`` (zeros, K < 2).
    path : str or None, the artifact's file name (error messages).
    """

    levels: LevelData
    mu_ss_nft: np.ndarray
    mu_ss_meso_std: np.ndarray
    path: str | None


def _level_means(nft, name):
    a = np.asarray(nft[name][()], dtype=np.float64)
    return a.mean(axis=1) if a.ndim == 2 else a


def _tau(nft, path) -> float:
    try:
        tau = float(artifact_config(nft)["material"]["tau"])
    except (KeyError, TypeError, ValueError):
        raise ArtifactError("no material.tau in the recorded config", path=path,
                            key="config") from None
    if not tau > 0.0:
        # ft = 0 at every level for any b, alpha_t, r: none of them is identifiable, so the
        # stage refuses rather than write arbitrary numbers as "fitted" parameters.
        raise InputError(f"{tau!r} MPa in the NFT's recorded config: the test is frictionless "
                         "(ft = 0 at every level), which determines none of b, alpha_t, r; "
                         "for a frictionless FE use mmc fem --law coulomb --set fem.law.mu=0",
                         path=path, key="material.tau")
    return tau


def _light(nft, tau) -> dict | None:
    """The light levels of ``light/`` (docs/model.md §7) as :class:`LevelData` reads them."""
    if "light/fn" not in nft or nft["light/fn"].size == 0:
        return None
    g = nft["light"]
    return {"fn": g["fn"][()], "T": tau * _level_means(g, "sr"), "kt": _level_means(g, "kt"),
            "ft": g["ft_mean"][()], "d": _level_means(g, "d")}


def read_nft(nft, opts: FitOptions) -> NftLevels:
    """The fit's input from an open nft artifact (``τ`` from its recorded config).

    Parameters
    ----------
    nft : h5py.File
        Open nft artifact (:func:`meso_macro.artifacts.open_artifact`).
    opts : FitOptions
        ``fn_ref`` (checked against the levels) and ``steady_window``.

    Returns
    -------
    NftLevels

    Raises
    ------
    ArtifactError
        Missing datasets or recorded config.
    InputError
        Too few levels, ``fn_ref`` outside them, or a frictionless NFT
        (``material.tau = 0``: ft = 0 identifies none of ``b, αt, r``).
    """
    path = getattr(nft, "filename", None)
    for k in NFT_NEEDED:
        if k not in nft:
            raise ArtifactError(f"missing dataset '{k}' (not a complete nft artifact)",
                                path=path, key=k)
    tau = _tau(nft, path)
    fn = nft["fn"][()]
    check_levels(fn, opts.fn_ref, path)
    u = nft["u"][()]
    ft_std = nft["ft_std"][()] if "ft_std" in nft else None
    K = int(nft["ft"].shape[1]) if "ft" in nft and nft["ft"].ndim == 3 else 1
    T_full = None
    if "sr" in nft and nft["sr"].ndim == 3:
        T_full = tau * np.asarray(nft["sr"][:, :, -1], dtype=np.float64).mean(axis=1)
    levels = LevelData(fn, u, nft["ft_mean"][()], _level_means(nft, "kn"),
                       _level_means(nft, "kt"), tau, ft_std=ft_std, K=K, T_full=T_full,
                       light=_light(nft, tau) if T_full is not None else None)
    std = (steady_mu_std(nft["ft"][()], u, fn, opts.steady_window) if "ft" in nft
           else np.zeros(fn.size))
    return NftLevels(levels, _level_means(nft, "mu_ss"), std, path)
