"""Reproducible realizations: the random stream of realization ``k`` of a seed.

Every random surface of ``mmc`` (the Gaussian lattice of :mod:`.surface`, the self-affine maps
of :mod:`.topography`) draws realization ``k`` of seed ``s`` from
``numpy.random.default_rng([s, k])``, so a realization is reproducible on its own, independent
of how many others were drawn.  One module for it, which both import, so neither imports the
other for it.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def realization_rng(seed: int, realization: int) -> np.random.Generator:
    """The Generator of realization ``realization`` of ``seed``: ``default_rng([seed, k])``."""
    if int(seed) < 0 or int(realization) < 0:
        raise InputError(f"seed {seed!r} and realization {realization!r} must be >= 0",
                         key="surface.seed")
    return np.random.default_rng([int(seed), int(realization)])
