"""Rough-surface realizations: Gaussian asperity heights on a square lattice.

``N = n * n`` asperities sit on the cell centres of an ``n x n`` lattice over the apparent area
``Aa = L x L``.  Asperity ``i = iy * n + ix`` (row-major) is at
``((ix + 1/2) L/n, (iy + 1/2) L/n)``; ``z.reshape(n, n)[iy, ix]`` is its height.  Heights are
i.i.d. ``Normal(0, sigma^2)`` with ``sigma = Rz / 6`` (the paper takes the maximum height Rz as
6 sigma).  Realization ``k`` of seed ``s`` is drawn from ``numpy.random.default_rng([s, k])``,
so any realization is reproducible on its own, independent of how many others were drawn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError


def realization_rng(seed: int, realization: int) -> np.random.Generator:
    """The Generator of realization ``realization`` of ``seed``: ``default_rng([seed, k])``."""
    if int(seed) < 0 or int(realization) < 0:
        raise InputError(f"seed {seed!r} and realization {realization!r} must be >= 0",
                         key="surface.seed")
    return np.random.default_rng([int(seed), int(realization)])


def heights(rz: float, n: int, seed: int, realization: int) -> np.ndarray:
    """Asperity heights of one realization.

    Parameters
    ----------
    rz : float
        Maximum roughness height Rz, mm (>= 0); ``sigma = rz / 6``.
    n : int
        Lattice side (>= 1): ``N = n * n``.
    seed, realization : int
        Reproducibility key ``(seed, k)``.

    Returns
    -------
    z : ndarray, shape (N,), float64
        Heights about the mean plane, mm, row-major over the lattice.

    Notes
    -----
    ``z = sigma * g`` with ``g = default_rng([seed, k]).standard_normal(N)``.
    """
    if not (math.isfinite(rz) and rz >= 0.0):
        raise InputError(f"{rz!r} must be a finite number >= 0 (mm)", key="surface.rz")
    if int(n) < 1:
        raise InputError(f"{n!r} must be an integer >= 1", key="surface.n")
    n = int(n)
    g = realization_rng(seed, realization).standard_normal(n * n)
    return (rz / 6.0) * g


def lattice_xy(n: int, side: float) -> tuple[np.ndarray, np.ndarray]:
    """Asperity positions ``x, y`` (each shape (N,), mm): cell centres, row-major."""
    if int(n) < 1 or not (side > 0.0):
        raise InputError(f"n={n!r} must be >= 1 and side={side!r} > 0", key="surface")
    h = side / n
    c = (np.arange(n) + 0.5) * h
    yy, xx = np.meshgrid(c, c, indexing="ij")
    return xx.ravel(), yy.ravel()


@dataclass(frozen=True)
class Surface:
    """One surface realization.

    Attributes
    ----------
    z : ndarray, shape (N,)
        Heights, mm (row-major over the ``n x n`` lattice).
    n : int
        Lattice side.
    side : float
        ``L``, mm; ``Aa = L^2``.
    seed, realization : int
        Its reproducibility key.
    beta : ndarray, shape (N,), or None
        Per-asperity tip radius, mm; None: every asperity has the config's ``surface.beta``.
    x, y : ndarray, shape (N,), or None
        Asperity positions in ``[0, L)^2``, mm; None: the lattice cell centres
        (:func:`lattice_xy`).
    """

    z: np.ndarray
    n: int
    side: float
    seed: int
    realization: int
    beta: np.ndarray | None = None
    x: np.ndarray | None = None
    y: np.ndarray | None = None

    @property
    def area(self) -> float:
        """Apparent area ``Aa = L^2``, mm^2."""
        return self.side * self.side

    def xy(self) -> tuple[np.ndarray, np.ndarray]:
        """Asperity positions ``(x, y)``, each (N,) mm: stored ones, else the lattice centres."""
        if self.x is not None:
            return self.x, self.y
        return lattice_xy(self.n, self.side)

    def tip_radii(self, beta: float) -> np.ndarray:
        """Per-asperity tip radii (N,) mm: the stored ones, else ``beta`` for every asperity."""
        if self.beta is not None:
            return self.beta
        return np.full(self.z.shape, float(beta))

    def grid(self, values) -> np.ndarray:
        """Reshape a per-asperity array (N, ...) to the lattice (n, n, ...), row ``iy``."""
        v = np.asarray(values)
        return v.reshape((self.n, self.n) + v.shape[1:])


def surface_from_config(cfg: dict, realization: int) -> Surface:
    """Realization ``realization`` of the config's surface (``surface.rz, n, side, seed``)."""
    s = cfg["surface"]
    z = heights(s["rz"], s["n"], s["seed"], realization)
    return Surface(z, int(s["n"]), float(s["side"]), int(s["seed"]), int(realization))
