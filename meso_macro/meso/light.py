r"""Light levels of the NFT: normal stresses below the lowest ``nft.fn`` (docs/model.md §7).

The FE's contact edge carries normal stresses far below any level one would configure; there
the macro law's tables ``T(fn)``, ``kt(fn)`` (and the asperity memory's ``e(fn)``) would be
extrapolated.  ``nft.light_contacts = n`` adds levels below ``fn_1 = min(nft.fn)`` down to
the load at which ``n`` asperities touch, so that the law interpolates there.

For realization ``k`` with heights sorted ``z_(1) ≥ z_(2) ≥ …``, the flat at ``d = z_(n+1)``
touches exactly the ``n`` highest asperities and carries (§1.2)

    fn_k(n) = (4/3) E* Σ_{i ≤ n} sqrt(β_i) (z_(i) − z_(n+1))^{3/2} / Aa;

the lightest level is the median over the realizations, ``fn_min = median_k fn_k(n)``.  The
light levels are geometric from ``fn_min`` up to (excluding) ``fn_1`` with ratio at most
:data:`LIGHT_RATIO`: ``fn_min (fn_1/fn_min)^(i/m)``, ``i = 0..m−1``,
``m = ceil(log(fn_1/fn_min)/log LIGHT_RATIO)``.  None when ``fn_min ≥ fn_1/LIGHT_RATIO``
or ``n = 0``.
"""

from __future__ import annotations

import math

import numpy as np

from .asperities import AsperityParams
from .normal import normal_stress

#: Largest ratio of two neighbouring light levels.
LIGHT_RATIO = 2.0


def contact_load(z, p: AsperityParams, n: int) -> float:
    """``fn`` (MPa) at which the flat touches exactly the ``n`` highest asperities of ``z``
    (N,) mm (module Notes); the load at ``d = z_(n+1)``, 0 for ``n < 1``, and ``n ≥ N`` gives
    the load at ``d = min z``."""
    z = np.asarray(z, dtype=np.float64)
    if n < 1 or z.size < 2:
        return 0.0
    d = float(np.partition(z, z.size - 1 - min(n, z.size - 1))[z.size - 1 - min(n, z.size - 1)])
    return float(normal_stress(z, d, p))


def light_levels(fn_1: float, loads, ratio: float = LIGHT_RATIO) -> np.ndarray:
    """The light levels (m,) MPa, increasing, all ``< fn_1`` (module Notes).

    Parameters
    ----------
    fn_1 : float, the lowest configured level (MPa).
    loads : (K,) the per-realization :func:`contact_load` (MPa).
    ratio : float > 1, the largest ratio of neighbouring levels.
    """
    loads = np.asarray(loads, dtype=np.float64)
    loads = loads[loads > 0.0]
    if loads.size == 0:
        return np.zeros(0)
    fn_min = float(np.median(loads))
    if not fn_min * ratio <= fn_1:
        return np.zeros(0)
    m = math.ceil(math.log(fn_1 / fn_min) / math.log(ratio) - 1e-12)
    return fn_min * (fn_1 / fn_min) ** (np.arange(m) / m)


__all__ = ["LIGHT_RATIO", "contact_load", "light_levels"]
