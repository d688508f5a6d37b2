"""Where the interface is rigid for the FE, a BEM point is driven by traction (docs/model.md
§3.6, §6.5, §6.8).

Where the mesoscale's tangential stiffness exceeds the FE law's (its knots in series with
``fit.k_max``) :data:`RIGID_RATIO` times, the FE's interface displacement is the penalty's,
``ft/alpha_t``, and a mesoscale driven by it overshoots.  :func:`rigid_steps` marks the steps
of a node's history at such a level; ``mmc localize`` drives the BEM by the node's ``ft``
there (:mod:`meso_macro.localization.bem_point`).

The other input of a BEM drive read from the NFT is its carry to the zero-pixel values
(:func:`carry_of`, docs/model.md §6.8), recorded in loc.h5 by :func:`write_carry`.
"""

from __future__ import annotations

import numpy as np


#: A level whose mesoscale kt exceeds the FE law's alpha_t this many times is rigid for the FE.
RIGID_RATIO = 10.0


def stiffness_ratio(upstream):
    """``(fn (L,), kt_meso / alpha_t (L,))`` at the NFT's levels: the mesoscale's tangential
    stiffness over the FE law's (fem.h5 ``law`` attributes), or None without them."""
    nft, fem = upstream.get("nft"), upstream.get("fem")
    if nft is None or fem is None or "law" not in fem or "kt_mean" not in nft:
        return None
    a = fem["law"].attrs
    fn, kt = np.asarray(nft["fn"][()], float), np.asarray(nft["kt_mean"][()], float)
    if "alpha_t_levels" in a and "fn_levels" in a:
        at = np.interp(fn, np.asarray(a["fn_levels"], float), np.asarray(a["alpha_t_levels"],
                                                                        float))
    elif "alpha_t" in a:
        at = np.full(fn.size, float(a["alpha_t"]))
    else:
        return None
    return fn, kt / at


def rigid_steps(fn_node, stiffer) -> np.ndarray:
    """The steps of a node's history ``fn_node`` (T,) at which the interface is rigid for the
    FE: in contact and ``kt_meso / alpha_t > RIGID_RATIO`` there.

    Parameters
    ----------
    fn_node : array_like, shape (T,)
        The node's normal stress, MPa.
    stiffer : (fn (L,), ratio (L,)) or None
        :func:`stiffness_ratio`; None: no step is rigid.

    Returns
    -------
    ndarray of bool, shape (T,)

    Notes
    -----
    The ratio is interpolated in ``fn`` through its inverse, the compliance ratio
    ``alpha_t / kt_meso``, linear between the levels and constant beyond them: it is finite
    where ``kt_meso`` is infinite (full contact, 0) and continuous where a level's ratio
    jumps to infinity.
    """
    fn = np.asarray(fn_node, dtype=float)
    if stiffer is None:
        return np.zeros(fn.shape, bool)
    fl, ratio = (np.asarray(v, dtype=float) for v in stiffer)
    order = np.argsort(fl)
    with np.errstate(divide="ignore"):
        compliance = np.where(ratio > 0, 1.0 / ratio, np.inf)[order]
    return (fn > 0.0) & (np.interp(fn, fl[order], compliance) < 1.0 / RIGID_RATIO)


def carry_of(nft, k: int):
    """The carry of realization ``k`` of the BEM nft artifact ``nft`` to its zero-pixel
    values (:func:`meso_macro.localization.bem_carry.carry_from`); None when it was not
    extrapolated."""
    from ..localization.bem_carry import carry_from

    return carry_from(nft, k)


def write_carry(g, carry_ft, carry_sr, carry_u, shape) -> None:
    """``carry_ft``, ``carry_sr``, ``carry_u`` of ``shape`` in ``g`` (points/{point} or field,
    docs/outputs.md) and the attribute ``carried``: ones and False when the drive was not
    carried (None)."""
    from ..artifacts import write

    g.attrs["carried"] = carry_ft is not None
    for name, r in (("carry_ft", carry_ft), ("carry_sr", carry_sr), ("carry_u", carry_u)):
        write(g, "localize", name, np.ones(shape) if r is None else np.asarray(r, float))
