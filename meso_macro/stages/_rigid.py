"""A BEM localization where the interface is rigid for the FE (docs/model.md §3.6, §6.5).

Where the mesoscale's tangential stiffness exceeds the FE law's (its knots in series
with ``fit.k_max``), the FE's interface displacement is the penalty's, ``ft/alpha_t``, and a
mesoscale driven by it overshoots; :func:`rigid_warning` says so for a point.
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


def rigid_warning(name: str, fn_node, stiffer) -> str | None:
    """The line warning that point ``name``'s history enters levels where the mesoscale is
    :data:`RIGID_RATIO` times stiffer than the FE law (its kt in series with ``fit.k_max``), or
    None.  There the FE's interface displacement is the penalty's, ``ft/alpha_t``, and the
    mesoscale driven by it overshoots: a displacement-driven closure means nothing."""
    if stiffer is None:
        return None
    fn, ratio = stiffer
    rigid = fn[ratio > RIGID_RATIO]
    top = float(np.max(fn_node))
    if rigid.size == 0 or top < rigid[0]:
        return None
    return (f"{name}: its fn reaches {top:.3g} MPa, beyond {rigid[0]:g} MPa where the "
            f"mesoscale's kt is over {RIGID_RATIO:g} times the law's alpha_t (fit.k_max: a "
            "rigid interface for the FE); driven by the FE's penalty displacement, ft_meso "
            "there is no closure test")
