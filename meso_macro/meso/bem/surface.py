"""The BEM surface: a periodic height map and the rubber's elastic constants (docs/model.md §6)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ...errors import InputError
from .influence import Influence


@dataclass(frozen=True, eq=False)
class BemSurface:
    """A rough elastic half-space under a rigid flat.

    Attributes
    ----------
    heights : ndarray, shape (ny, nx)
        Surface heights ``h`` (up, towards the flat), mm; row ``iy`` along y, column ``ix``
        along x; periodic in both directions.
    dx, dy : float
        Pixel sizes, mm.
    E, nu : float
        Young's modulus (MPa) and Poisson's ratio (0 <= nu < 0.5).
    tau : float
        Tresca shear strength of the real contact, MPa (``material.tau``, as GW's junctions).

    Notes
    -----
    ``ops`` (the :class:`~.influence.Influence` of the grid) is built on first use and kept.
    """

    heights: np.ndarray
    dx: float
    dy: float
    E: float
    nu: float
    tau: float

    def __post_init__(self):
        h = np.ascontiguousarray(self.heights, dtype=np.float64)
        if h.ndim != 2 or min(h.shape) < 2 or not np.all(np.isfinite(h)):
            raise InputError("must be a finite (ny, nx) array with ny, nx >= 2 (mm)",
                             key="surface/heights")
        object.__setattr__(self, "heights", h)
        for name in ("dx", "dy", "E"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0.0):
                raise InputError(f"{v!r} must be a finite number > 0", key=name)
            object.__setattr__(self, name, v)
        if not (math.isfinite(self.nu) and 0.0 <= self.nu < 0.5):
            raise InputError(f"{self.nu!r} must satisfy 0 <= nu < 0.5", key="material.nu")
        if not (math.isfinite(self.tau) and self.tau > 0.0):
            raise InputError(f"{self.tau!r} must be a finite number > 0 (MPa)",
                             key="material.tau")

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``."""
        return self.heights.shape

    @property
    def area(self) -> float:
        """Apparent area ``nx dx ny dy``, mm^2."""
        ny, nx = self.shape
        return nx * self.dx * ny * self.dy

    @property
    def E_star(self) -> float:
        """``E / (1 - nu^2)``, MPa."""
        return self.E / (1.0 - self.nu ** 2)

    @property
    def G(self) -> float:
        """Shear modulus ``E / (2 (1 + nu))``, MPa."""
        return self.E / (2.0 * (1.0 + self.nu))

    @cached_property
    def ops(self) -> Influence:
        """The grid's influence coefficients (built once)."""
        return Influence(self.shape, self.dx, self.dy, self.E, self.nu)
