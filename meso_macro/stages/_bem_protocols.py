"""The history protocols on the BEM surface of a campaign (docs/model.md §7, docs/bem.md).

``nft.protocols`` with ``nft.model: bem`` (or ``auto`` choosing it) runs the protocols of
:mod:`meso_macro.meso.protocols` on the boundary-element surface of every realization, on
the campaign grid: at level ``fn_l`` the surface is pressed to ``fn(t) = fn_l s(t)`` and slid
along ``u(t)`` by the incremental Tresca solver, each increment warm-started from the last
(:func:`meso_macro.meso.bem.history.drive_histories`).  The result has GW's layout
(:class:`~meso_macro.meso.protocols.ProtocolResult`), so nft.h5 ``protocols/{name}/`` is
written alike and ``mmc fit`` reads it unchanged.

Carried to the campaign's values.  With ``nft.bem.extrapolate`` the campaign's monotone
curves are carried from the grid to the zero-pixel values of their level (docs/model.md
§6.6): ``ft_0(u) = a ft_h(c u)``, ``a = ft_0,ss / ft_h,ss``, ``c = (kt_0/ft_0,ss) /
(kt_h/ft_h,ss)``, ``sr`` scaled by ``Sr_0 / Sr_h``.  The protocols are carried by the same
level factors: the grid is driven along ``c u(t)`` and its ``ft`` scaled by ``a``, its
``sr`` by ``Sr_0 / Sr_h`` (a monotone history so reproduces the carried curve; the factors
are the level's, also where ``fn(t)`` leaves it).  Without extrapolation, or at a level
kept at its grid values, ``a = c = 1``.
"""

from __future__ import annotations

import numpy as np

from ..errors import NumericalError
from ..meso.protocols import PROTOCOLS, ProtocolResult, history


def carry_factors(r, extra: dict) -> dict:
    """The level factors ``a`` (ft), ``c`` (u) and ``b`` (sr), each (L, K), that carry the
    campaign grid's curves to the campaign's values (module docstring).

    Parameters
    ----------
    r : meso_macro.meso.nft.NFTResult
        The campaign (:func:`meso_macro.stages._bem.campaign`).
    extra : dict
        Its ``extra``; ``convergence["grid"]`` holds the raw grid values (absent: all 1).

    Notes
    -----
    ``a`` and ``c`` are :func:`meso_macro.meso.bem.convergence.rise_factors` of the grid's
    and the campaign's ``kt`` and steady ``ft``.
    """
    from ..meso.bem.convergence import rise_factors

    L, K = r.kt.shape
    one = np.ones((L, K))
    conv = extra.get("convergence")
    if conv is None:
        return {"a": one, "b": one.copy(), "c": one.copy()}
    g = conv["grid"]
    ft_h, kt_h, sr_h = (np.asarray(g[q], float) for q in ("ft_ss", "kt", "sr"))
    a, c = rise_factors(kt_h, r.kt, ft_h, r.ft[:, :, -1])
    with np.errstate(divide="ignore", invalid="ignore"):
        b = np.where(sr_h > 0, r.sr[:, :, -1] / sr_h, 1.0)
    return {"a": a, "b": b, "c": c}


def _surfaces(cfg: dict, extra: dict, ks):
    """The campaign grid's BemSurface of each realization of ``ks``: the first one's map is
    the campaign's ``extra["heights"]``, the others are rendered again on ``extra["grid"]``
    (:func:`meso_macro.stages._bem.bem_surface`)."""
    from ._bem import bem_surface, solve_surface

    for j, k in enumerate(ks):
        if j == 0:
            yield solve_surface(cfg, None, extra["grid"],
                                heights=(extra["heights"], extra["dx"], extra["dy"]))
        else:
            yield bem_surface(cfg, k, extra["grid"])[0]


def run(cfg: dict, r, extra: dict, levels=None, realizations=None, progress=None) -> dict:
    """The protocols on the BEM campaign ``r`` of ``cfg``.

    Parameters
    ----------
    cfg : dict
        Resolved config (``nft.u_max``, ``nft.n_u``, ``nft.bem.tol``).
    r : meso_macro.meso.nft.NFTResult
        The campaign, L levels and K realizations.
    extra : dict
        Its ``extra`` (``grid``, ``heights``, ``dx``, ``dy``, ``convergence``).
    levels : sequence of int, optional
        The levels' indices into ``nft.fn`` (for messages; default ``0 .. L-1``).
    realizations : sequence of int, optional
        The realizations ``k`` (default ``0 .. K-1``): the first ``len(realizations)`` columns
        of ``r`` are driven.
    progress : callable, optional
        Called with 1 after every (protocol, level, realization): ``P L K`` in all.

    Returns
    -------
    dict
        ``name -> ProtocolResult`` (``fn`` (L, T), ``u`` (T, 2), ``ft`` (L, K, T, 2),
        ``sr`` (L, K, T)), in the order of :data:`~meso_macro.meso.protocols.PROTOCOLS`.

    Raises
    ------
    NumericalError
        A protocol increment that fails after its cut-backs: ``BEM protocol failed at level
        l (fn = ... MPa), realization k, <protocol> step i of T (fn = ..., u = ...): ...``.
    """
    from ..meso.bem.history import drive_histories

    c = cfg["nft"]
    tol = float(c["bem"]["tol"])
    fn = np.asarray(r.fn, float)
    L, K = r.kt.shape
    li = list(range(L)) if levels is None else [int(i) for i in levels]
    ks = list(range(K)) if realizations is None else [int(k) for k in realizations]
    K = min(K, len(ks))
    hist = {n: history(n, c["u_max"], c["n_u"]) for n in PROTOCOLS}
    out = {n: ProtocolResult(n, fn[:, None] * s[None, :], u, np.empty((L, K, u.shape[0], 2)),
                             np.empty((L, K, u.shape[0]))) for n, (s, u) in hist.items()}
    f = carry_factors(r, extra)
    for j, bs in enumerate(_surfaces(cfg, extra, ks)):
        warm = None
        for i in range(L):
            drive = {n: (fn[i] * s, f["c"][i, j] * u) for n, (s, u) in hist.items()}
            try:
                res, warm = drive_histories(bs, drive, tol, warm, progress)
            except NumericalError as e:
                raise NumericalError(f"BEM protocol failed at level {li[i]} (fn = {fn[i]:g} "
                                     f"MPa), realization {ks[j]}, {e}") from e
            for n, (ft, sr) in res.items():
                out[n].ft[i, j] = f["a"][i, j] * ft
                out[n].sr[i, j] = f["b"][i, j] * sr
        del bs
    return out

