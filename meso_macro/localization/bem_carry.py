"""The BEM localization carried to the NFT's zero-pixel values (docs/model.md §6.6, §6.8).

With ``nft.bem.extrapolate`` the NFT reports each level's steady ``ft`` and ``Sr`` at zero
pixel size (the Richardson limit of the campaign grid and its companion), and the law is
fitted on those; a BEM localization drives the campaign grid, whose steady values are the raw
ones (nft.h5 ``bem/grid/``).  :class:`Carry` holds the level ratios ``ft_0 / ft_h`` and
``Sr_0 / Sr_h`` that carry a drive's ``ft`` and ``Sr`` to the zero-pixel values, and the
slide's scale ``(kt_0 / ft_0,ss) / (kt_h / ft_h,ss)`` that keeps the NFT's initial stiffness
``kt_0`` (:func:`meso_macro.meso.bem.convergence.rise_factors`), as the protocols are carried
(:mod:`meso_macro.stages._bem_protocols`).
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
    u : ndarray, shape (L,)
        ``(kt_0 / ft_0,ss) / (kt_h / ft_h,ss)``, the factor on the grid's slide increments
        (1 where a value is not finite or not positive, or without the ``kt``).
    """

    fn: np.ndarray
    ft: np.ndarray
    sr: np.ndarray
    u: np.ndarray | None = None

    @classmethod
    def of_levels(cls, fn, ft_0, ft_h, sr_0, sr_h, kt_0=None, kt_h=None) -> "Carry":
        """The carry of levels ``fn`` (L,) with zero-pixel ``ft_0``, ``sr_0``, ``kt_0`` and
        grid ``ft_h``, ``sr_h``, ``kt_h`` (each (L,)); a ratio is 1 where a grid value is not
        positive or a value is not finite (full contact keeps its grid value); without the
        ``kt`` the slide is not scaled."""
        from ..meso.bem.convergence import rise_factors

        fn = np.asarray(fn, dtype=np.float64).reshape(-1)
        o = np.argsort(fn)
        if kt_0 is None or kt_h is None:
            u = np.ones(fn.size)
        else:
            u = rise_factors(*(np.asarray(v, dtype=np.float64).reshape(-1)
                               for v in (kt_h, kt_0, ft_h, ft_0)))[1]
        return cls(fn[o], _ratio(ft_0, ft_h)[o], _ratio(sr_0, sr_h)[o], u[o])

    def at(self, fn) -> tuple[np.ndarray, np.ndarray]:
        """``(r_ft, r_sr)`` at the normal stresses ``fn`` (any shape), MPa.

        Notes
        -----
        Linear in ``log fn`` between the levels (the levels are geometric) and constant
        beyond the ends, the lowest level's also out of contact (``fn <= 0``: there ``ft``
        and ``Sr`` are 0 and the ratio multiplies nothing).
        """
        return self._interp(self.ft, fn), self._interp(self.sr, fn)

    def slide_at(self, fn) -> np.ndarray:
        """The slide's scale at ``fn`` (any shape), interpolated as :meth:`at`."""
        return self._interp(np.ones(self.fn.size) if self.u is None else self.u, fn)

    def _interp(self, values, fn) -> np.ndarray:
        x = np.log(np.maximum(np.asarray(fn, dtype=np.float64), self.fn[0]))
        return np.interp(x, np.log(self.fn), values)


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
        ``bem/grid/ft_ss`` and ``bem/grid/sr``, and, where nft.h5 holds ``light/grid/``, the
        light levels' below the lowest configured level (``light/ft_mean`` at ``u_max`` over
        the realization mean of ``light/grid/ft_ss``: ``light/`` keeps the mean ``ft`` only;
        ``Sr`` per realization).  Without ``light/grid/`` the lowest configured level's
        ratio holds below it.  The slide's scale takes ``kt`` and ``bem/grid/kt`` (and
        ``light/kt``, ``light/grid/kt``).
    """
    if "bem" not in nft or "grid" not in nft["bem"]:
        return None
    if not bool(nft["bem"].attrs.get("extrapolate", False)):
        return None
    g = nft["bem"]["grid"]
    fn, ft_0 = np.asarray(nft["fn"][()]), np.asarray(nft["ft"][()])[:, k, -1]
    ft_h, sr_0 = np.asarray(g["ft_ss"][()])[:, k], np.asarray(nft["sr"][()])[:, k, -1]
    sr_h = np.asarray(g["sr"][()])[:, k]
    kt_0, kt_h = np.asarray(nft["kt"][()])[:, k], np.asarray(g["kt"][()])[:, k]
    if "light" in nft and "grid" in nft["light"] and nft["light"]["fn"].shape[0] > 0:
        lg, lt = nft["light"]["grid"], nft["light"]
        fn = np.concatenate([np.asarray(lt["fn"][()]), fn])
        ft_0 = np.concatenate([np.asarray(lt["ft_mean"][()])[:, -1], ft_0])
        ft_h = np.concatenate([np.asarray(lg["ft_ss"][()]).mean(axis=1), ft_h])
        sr_0 = np.concatenate([np.asarray(lt["sr"][()])[:, k], sr_0])
        sr_h = np.concatenate([np.asarray(lg["sr"][()])[:, k], sr_h])
        kt_0 = np.concatenate([np.asarray(lt["kt"][()])[:, k], kt_0])
        kt_h = np.concatenate([np.asarray(lg["kt"][()])[:, k], kt_h])
    return Carry.of_levels(fn, ft_0, ft_h, sr_0, sr_h, kt_0, kt_h)
