"""Rough-surface realizations: the asperities the mesoscale model presses and slides.

Three sources (``surface.source``): ``gaussian`` (the default, below), and ``self_affine``
and ``file``, whose asperities are the summits of a height map (:mod:`.topography`,
:mod:`.summits`): ``N`` summits with their own heights ``z_i``, tip radii ``beta_i`` and
positions ``(x_i, y_i)`` over the map's area ``Aa = Lx Ly``.

Realizations.  ``gaussian`` and ``self_affine``: realization ``k`` of seed ``s`` is drawn from
``default_rng([s, k])``.  ``file``: the one scan is the one realization (``k = 0``); a scan is
what it is, so more realizations of it would only repeat it (``nft.realizations`` must be 1,
``localize.realization`` 0).

Gaussian lattice.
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
from .realizations import realization_rng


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
        Heights, mm (row-major over the ``n x n`` lattice; for a height map the summits in
        row-major pixel order, about the mean plane of the levelled map).
    n : int
        Lattice side (0 for the summits of a height map).
    side : float
        ``L``, mm; ``Aa = L^2`` (a height map: ``Lx``, with ``side_y = Ly``).
    seed, realization : int
        Its reproducibility key.
    beta : ndarray, shape (N,), or None
        Per-asperity tip radius, mm; None: every asperity has the config's ``surface.beta``.
    x, y : ndarray, shape (N,), or None
        Asperity positions in ``[0, L)^2``, mm; None: the lattice cell centres
        (:func:`lattice_xy`).
    side_y : float or None
        ``Ly`` of a height map, mm (``Aa = L Ly``); None: square.
    heightmap : HeightMap or None
        The levelled map the summits were found on (``self_affine``, ``file``).
    """

    z: np.ndarray
    n: int
    side: float
    seed: int
    realization: int
    beta: np.ndarray | None = None
    x: np.ndarray | None = None
    y: np.ndarray | None = None
    side_y: float | None = None
    heightmap: object = None

    @property
    def area(self) -> float:
        """Apparent area ``Aa = L^2`` (``L Ly`` for a height map), mm^2."""
        if self.side_y is not None:
            return self.side * self.side_y
        return self.side ** 2

    @property
    def is_lattice(self) -> bool:
        """Whether the asperities sit on the ``n x n`` lattice (:meth:`grid` applies)."""
        return self.x is None and self.n * self.n == self.z.size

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
    """Realization ``realization`` of the config's surface.

    ``gaussian``: ``surface.rz, n, side, seed`` (the lattice, uniform ``surface.beta``).
    ``self_affine`` / ``file``: the summits of the height map (:func:`surface_from_map`).
    """
    s = cfg["surface"]
    source = s.get("source", "gaussian")
    if source == "gaussian":
        z = heights(s["rz"], s["n"], s["seed"], realization)
        return Surface(z, int(s["n"]), float(s["side"]), int(s["seed"]), int(realization))
    from . import topography

    if source == "file":
        if int(realization) != 0:
            raise InputError(f"realization {realization} does not exist: a file source has one "
                             "realization, the scan (0)", key="surface.source")
        hm = topography.read_scan(s)
    else:
        hm = topography.synthesize(s, int(s["seed"]), int(realization))
    return surface_from_map(hm, s, int(s["seed"]), int(realization))


def surface_from_map(hm, s: dict, seed: int, realization: int) -> Surface:
    """The summits of the height map ``hm`` as a :class:`Surface` (``s``: the ``surface``
    section, for ``lowpass``).

    Notes
    -----
    ``surface.lowpass > 0`` first smooths the map (:func:`.summits.lowpass`; recorded in the
    map's ``repairs``); then :func:`.summits.find_summits`.  The surface's ``z, beta, x, y``
    are the summits' (N,), ``side, side_y = Lx, Ly``; fewer than
    :data:`.summits.MIN_SUMMITS` summits: InputError (exit 2).
    """
    import dataclasses

    from . import summits

    lam = float(s.get("lowpass") or 0.0)
    if lam > 0.0:
        h = summits.lowpass(hm.h, hm.dx, hm.dy, lam, hm.periodic)
        hm = dataclasses.replace(hm, h=h, repairs=hm.repairs + (
            f"low-pass: Gaussian filter with transfer 1/2 at {lam:g} mm",))
    sm = summits.require_enough(summits.find_summits(hm.h, hm.dx, hm.dy, hm.periodic,
                                                     hm.filled), hm.info.get("file"))
    lx, ly = hm.sizes
    return Surface(sm.z, 0, float(lx), int(seed), int(realization), beta=sm.beta, x=sm.x,
                   y=sm.y, side_y=float(ly), heightmap=hm)
