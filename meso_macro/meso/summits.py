"""Summits of a height map as Greenwood-Williamson asperities, and their statistics.

The definition (the default, so that results can be checked exactly):

* a summit is a strict 8-neighbour maximum of the height map ``h`` (ny, nx): ``h[iy, ix]``
  greater than each of its 8 neighbours (ties are not summits);
* its curvature is ``kappa = -(h_xx + h_yy) / 2`` from central second differences, each
  direction with its own pixel size,
  ``h_xx = (h[iy, ix+1] - 2 h[iy, ix] + h[iy, ix-1]) / dx^2`` (and ``h_yy`` with ``dy``);
  a strict maximum has ``h_xx < 0`` and ``h_yy < 0``, so ``kappa > 0``;
* its tip radius is ``beta = 1 / kappa``; its height ``z = h[iy, ix]`` (about the mean plane
  of the levelled map) and position the pixel centre ``((ix + 1/2) dx, (iy + 1/2) dy)`` are
  kept.

Edges: a periodic map wraps around; on a scan the border pixels have no full stencil and are
never summits.  Summits whose 3 x 3 stencil touches an interpolated (missing or spike) point
are dropped.  Optionally the map is first smoothed (``surface.lowpass``, :func:`lowpass`).

Statistics (Nayak 1971, McCool 1986), from the profile spectral moments ``m0, m2, m4`` of the
map (SurfaceTopography's isotropic moments ``M_k`` converted: ``m0 = M0, m2 = M2/2,
m4 = 3 M4/8``) and ``alpha = m0 m4 / m2^2``: summit density ``eta = m4 / (6 pi sqrt(3) m2)``,
mean summit curvature ``(8/3) sqrt(m4 / pi)`` (mean radius ``(3/8) sqrt(pi / m4)``) and
summit-height standard deviation ``sqrt(1 - 0.8968 / alpha) sqrt(m0)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: Fewer summits than this cannot stand for a rough surface: exit 2.
MIN_SUMMITS = 10


@dataclass(frozen=True)
class Summits:
    """Summits of one map, shapes (N,): position ``x, y`` (mm), height ``z`` (mm), curvature
    ``kappa`` (1/mm), tip radius ``beta = 1/kappa`` (mm), pixel indices ``ix, iy``."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    kappa: np.ndarray
    ix: np.ndarray
    iy: np.ndarray

    @property
    def beta(self) -> np.ndarray:
        """Tip radii ``1 / kappa``, mm (N,)."""
        return 1.0 / self.kappa


def _shift(h, dy, dx, periodic):
    """``h[iy + dy, ix + dx]`` on the interior (ny-2, nx-2), or wrapped (periodic, full)."""
    if periodic:
        return np.roll(h, (-dy, -dx), axis=(0, 1))
    ny, nx = h.shape
    return h[1 + dy:ny - 1 + dy, 1 + dx:nx - 1 + dx]


def find_summits(h, dx: float, dy: float, periodic: bool = False, exclude=None) -> Summits:
    """The strict 8-neighbour maxima of ``h`` and their curvatures (module docstring).

    Parameters
    ----------
    h : ndarray, shape (ny, nx)
        Heights, mm; finite.
    dx, dy : float
        Pixel sizes, mm.
    periodic : bool
        Wrap around the edges; else border pixels are never summits.
    exclude : ndarray of bool, shape (ny, nx), optional
        Points that must not enter any summit's stencil (interpolated points).

    Returns
    -------
    Summits
        Row-major order of the pixels.

    Notes
    -----
    Vectorised over the map: eight comparisons of shifted views, then the second differences
    at the maxima only.  O(nx ny).
    """
    h = np.asarray(h, dtype=float)
    if h.ndim != 2 or min(h.shape) < 3:
        raise InputError(f"a height map must be 2-D with at least 3 x 3 pixels, got shape "
                         f"{h.shape}", key="surface")
    c = _shift(h, 0, 0, periodic)
    peak = np.ones(c.shape, dtype=bool)
    for sy in (-1, 0, 1):
        for sx in (-1, 0, 1):
            if sy or sx:
                peak &= c > _shift(h, sy, sx, periodic)
    if exclude is not None and np.any(exclude):
        near = np.zeros(c.shape, dtype=bool)
        ex = np.asarray(exclude, dtype=bool)
        for sy in (-1, 0, 1):
            for sx in (-1, 0, 1):
                near |= _shift(ex, sy, sx, periodic)
        peak &= ~near
    iy, ix = np.nonzero(peak)
    off = 0 if periodic else 1
    iy, ix = iy + off, ix + off
    ny, nx = h.shape
    hc = h[iy, ix]
    hxx = (h[iy, (ix + 1) % nx] - 2.0 * hc + h[iy, ix - 1]) / (dx * dx)
    hyy = (h[(iy + 1) % ny, ix] - 2.0 * hc + h[iy - 1, ix]) / (dy * dy)
    kappa = -0.5 * (hxx + hyy)
    return Summits((ix + 0.5) * dx, (iy + 0.5) * dy, hc, kappa, ix, iy)


def lowpass(h, dx: float, dy: float, wavelength: float, periodic: bool) -> np.ndarray:
    """Gaussian low-pass of ``h`` (ny, nx) whose transfer is 1/2 at ``wavelength`` (mm).

    Notes
    -----
    ``h <- G_s * h`` with the Gaussian of standard deviation
    ``s = sqrt(2 ln 2) lambda / (2 pi)`` (in pixels ``s / dx``, ``s / dy``): its transfer
    ``exp(-q^2 s^2 / 2)`` is 1/2 at ``q = 2 pi / lambda``, so wavelengths much shorter than
    ``lambda`` are removed and much longer ones kept, without the ringing of a sharp cutoff.
    Edges: wrapped for a periodic map, reflected for a scan.
    """
    from scipy.ndimage import gaussian_filter

    s = math.sqrt(2.0 * math.log(2.0)) * float(wavelength) / (2.0 * math.pi)
    return gaussian_filter(np.asarray(h, dtype=float), (s / dy, s / dx),
                           mode="wrap" if periodic else "reflect")


def profile_moments(h, dx: float, dy: float, periodic: bool) -> tuple[float, float, float]:
    """Profile spectral moments ``(m0, m2, m4)`` of the map ``h`` (ny, nx), mm^2, -, 1/mm^2.

    Notes
    -----
    SurfaceTopography's ``moment_power_spectrum(order=k)`` gives the isotropic moments ``M_k``
    of the 2-D PSD (a Hann window on a non-periodic scan); the profile moments of an
    isotropic surface are ``m0 = M0``, ``m2 = M2 / 2``, ``m4 = 3 M4 / 8``.
    """
    import SurfaceTopography as st

    ny, nx = h.shape
    t = st.Topography(np.ascontiguousarray(np.asarray(h, dtype=float).T), (nx * dx, ny * dy),
                      periodic=bool(periodic))
    M = [float(t.moment_power_spectrum(order=k)) for k in (0, 2, 4)]
    return M[0], M[1] / 2.0, 3.0 * M[2] / 8.0


def nayak(m0: float, m2: float, m4: float) -> dict:
    """Nayak's bandwidth and the McCool/Nayak summit statistics of an isotropic Gaussian
    surface with profile moments ``m0, m2, m4`` (module docstring).

    Returns
    -------
    dict
        ``alpha`` (-), ``density`` (1/mm^2), ``mean_curvature`` (1/mm), ``mean_radius`` (mm),
        ``height_std`` (mm; NaN when ``alpha <= 0.8968``).
    """
    alpha = m0 * m4 / (m2 * m2) if m2 > 0 else float("nan")
    curv = 8.0 / 3.0 * math.sqrt(m4 / math.pi)
    std = math.sqrt(1.0 - 0.8968 / alpha) * math.sqrt(m0) if alpha > 0.8968 else float("nan")
    return {"alpha": alpha, "density": m4 / (6.0 * math.pi * math.sqrt(3.0) * m2),
            "mean_curvature": curv, "mean_radius": 1.0 / curv if curv > 0 else float("inf"),
            "height_std": std}


def counted(sm: Summits, area: float) -> dict:
    """The summits' own statistics: ``count``, ``density`` (1/mm^2), ``mean_curvature``
    (1/mm), ``mean_radius`` (mm: the mean of ``beta_i``), ``height_std`` (mm, ddof 0)."""
    n = int(sm.z.size)
    return {"count": n, "density": n / area,
            "mean_curvature": float(sm.kappa.mean()) if n else float("nan"),
            "mean_radius": float(sm.beta.mean()) if n else float("nan"),
            "height_std": float(sm.z.std()) if n else float("nan")}


def require_enough(sm: Summits, where=None, key="surface.source") -> Summits:
    """``sm`` if it has at least ``MIN_SUMMITS`` summits, else an InputError (exit 2)."""
    if sm.z.size < MIN_SUMMITS:
        raise InputError(f"only {sm.z.size} summits on the height map (at least {MIN_SUMMITS} "
                         "needed): the map is too small, too smooth or too quantised; use a "
                         "larger scan or a smaller surface.lowpass", path=where, key=key)
    return sm
