"""The BEM localization carried to the NFT's zero-pixel values (docs/model.md §6.6, §6.8).

With ``nft.bem.extrapolate`` the NFT reports each level's steady ``ft`` and ``Sr`` at zero
pixel size (the Richardson limit of the campaign grid and its companion), and the law is
fitted on those; a BEM localization drives the campaign grid, whose steady values are the raw
ones (nft.h5 ``bem/grid/``).  :class:`Carry` holds the level ratios ``ft_0 / ft_h`` and
``Sr_0 / Sr_h`` that carry a drive's ``ft`` and ``Sr`` to the zero-pixel values, as the
protocols are carried (:mod:`meso_macro.stages._bem_protocols`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _ratio(to, frm) -> np.ndarray:
    """``to / frm``; 1 where ``frm`` is not positive or either value is not finite."""
    t, f = (np.asarray(v, dtype=np.float64).reshape(-1) for v in (to, frm))
    with np.errstate(divide="ignore", invalid="ignore"):
        r = t / f
    return np.where(np.isfinite(t) & np.isfinite(f) & (f > 0.0) & np.isfinite(r), r, 1.0)


@dataclass(frozen=True)
class Carry:
    """The ratios of the zero-pixel steady values over the campaign grid's at the levels.

    Attributes
    ----------
    fn : ndarray, shape (L,)
        The NFT's levels, MPa, increasing.
    ft : ndarray, shape (L,)
        ``ft_0,ss / ft_h,ss`` at each level (1 where the level kept its grid value).
    sr : ndarray, shape (L,)
        ``Sr_0 / Sr_h`` (at ``u_max``).
    """

    fn: np.ndarray
    ft: np.ndarray
    sr: np.ndarray

    @classmethod
    def of_levels(cls, fn, ft_0, ft_h, sr_0, sr_h) -> "Carry":
        """The carry of levels ``fn`` (L,) with zero-pixel ``ft_0``, ``sr_0`` and grid
        ``ft_h``, ``sr_h`` (each (L,)); the ratio is 1 where a grid value is not positive or
        a value is not finite (full contact keeps its grid value)."""
        fn = np.asarray(fn, dtype=np.float64).reshape(-1)
        o = np.argsort(fn)
        return cls(fn[o], _ratio(ft_0, ft_h)[o], _ratio(sr_0, sr_h)[o])

    def at(self, fn) -> tuple[np.ndarray, np.ndarray]:
        """``(r_ft, r_sr)`` at the normal stresses ``fn`` (any shape), MPa.

        Notes
        -----
        Linear in ``log fn`` between the levels (the levels are geometric) and constant
        beyond the ends, the lowest level's also out of contact (``fn <= 0``: there ``ft``
        and ``Sr`` are 0 and the ratio multiplies nothing).
        """
        x = np.log(np.maximum(np.asarray(fn, dtype=np.float64), self.fn[0]))
        lv = np.log(self.fn)
        return np.interp(x, lv, self.ft), np.interp(x, lv, self.sr)


def carry_from(nft, k: int) -> Carry | None:
    """The carry of realization ``k`` of a BEM NFT, or None when it is not extrapolated.

    Parameters
    ----------
    nft : mapping
        The nft.h5 file (or any mapping of its dataset paths to arrays, with ``bem`` holding
        the attribute ``extrapolate``).
    k : int
        The realization localized on (``localize.realization``).

    Returns
    -------
    Carry or None
        None unless ``bem/grid/`` exists and ``nft.bem.extrapolate`` was true: then the
        ratios of the top-level ``ft`` and ``sr`` at ``u_max`` (the campaign's values) over
        ``bem/grid/ft_ss`` and ``bem/grid/sr``.  The light levels (``light/``) hold no grid
        values: below the lowest configured level the ratio is that level's.
    """
    if "bem" not in nft or "grid" not in nft["bem"]:
        return None
    if not bool(nft["bem"].attrs.get("extrapolate", False)):
        return None
    g = nft["bem"]["grid"]
    return Carry.of_levels(np.asarray(nft["fn"][()]), np.asarray(nft["ft"][()])[:, k, -1],
                           np.asarray(g["ft_ss"][()])[:, k], np.asarray(nft["sr"][()])[:, k, -1],
                           np.asarray(g["sr"][()])[:, k])
