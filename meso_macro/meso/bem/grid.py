"""Height maps for the BEM: the paraboloid-cap lattice, measured/self-affine maps, memory.

``lattice_map`` renders GW's asperities as caps ``h(x) = max_i (z_i - |x - x_i|^2 / (2 beta))``
(minimum-image distance on the periodic square ``side x side``), the surface whose isolated
caps are exactly GW's Hertz spheres of tip radius ``beta`` (docs/model.md §6).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...errors import InputError
from .surface import BemSurface

#: Bytes per grid point the solver holds at its peak (float64 fields of the normal and the
#: tangential solve, their FFT half-spectra and the influence coefficients); measured with
#: tracemalloc by bench/bem.py (section ``scaling``: 518-556 bytes per point on 250^2-1000^2
#: with the tangential preconditioner's coefficients and transforms) and rounded up.
BYTES_PER_POINT = 8 * 72


def grid_bytes(ny: int, nx: int) -> int:
    """Estimated peak memory of a BEM solve on an ``ny x nx`` grid, bytes.

    Notes
    -----
    ``BYTES_PER_POINT * ny * nx``: the solver's float64 fields (heights, pressure, gap, the
    two traction and displacement components, the CG directions, the slip memory) and the
    real-FFT half spectra (``ny (nx//2 + 1)`` complex each) of the influence coefficients
    and the transforms in flight.
    """
    return int(BYTES_PER_POINT) * int(ny) * int(nx)


@njit(cache=True)
def _stamp(h, z, x, y, beta, rad, dx, side):
    """``h = max(h, z_i - r^2/(2 beta))`` over pixels within ``rad[i]`` of cap ``i``
    (minimum-image distance, pixel centres ``(j + 1/2) dx``)."""
    n = h.shape[0]
    for i in range(z.shape[0]):
        r = rad[i]
        if r <= 0.0:
            continue
        m = min(int(r / dx) + 1, n // 2)
        cx = x[i] / dx - 0.5
        cy = y[i] / dx - 0.5
        jx0 = int(math.floor(cx))
        jy0 = int(math.floor(cy))
        for a in range(jy0 - m, jy0 + m + 2):
            ja = a % n
            ddy = (ja + 0.5) * dx - y[i]
            ddy -= side * math.floor(ddy / side + 0.5)
            for b in range(jx0 - m, jx0 + m + 2):
                jb = b % n
                ddx = (jb + 0.5) * dx - x[i]
                ddx -= side * math.floor(ddx / side + 0.5)
                v = z[i] - (ddx * ddx + ddy * ddy) / (2.0 * beta)
                if v > h[ja, jb]:
                    h[ja, jb] = v


def lattice_map(z, xy, beta: float, side: float, pixels: int):
    """The caps of GW's asperities on a periodic ``pixels x pixels`` grid.

    Parameters
    ----------
    z : array_like, shape (N,)
        Asperity heights about their mean plane, mm.
    xy : tuple of two arrays, shape (N,) each
        Asperity positions ``x_i, y_i`` in ``[0, side)``, mm (:func:`~..surface.lattice_xy`).
    beta : float
        Tip radius, mm.
    side : float
        Side ``L`` of the periodic square, mm.
    pixels : int
        Grid points per side (``dx = side / pixels``).

    Returns
    -------
    heights : ndarray, shape (pixels, pixels)
        ``h(x) = max_i (z_i - |x - x_i|^2 / (2 beta))`` at the pixel centres, mm.
    dx : float
        Pixel size, mm.

    Notes
    -----
    Two compiled stamping passes: first every cap within ``1.5 L / sqrt(N)`` (the lattice's
    nearest-cap reach) gives a lower bound ``h_b = min h``; then every cap within
    ``sqrt(2 beta (z_i - h_b))``, beyond which it cannot be the maximum.  Cost
    ``O(N (2 beta (max z - h_b)) / dx^2)``.
    """
    z = np.ascontiguousarray(z, dtype=np.float64).reshape(-1)
    x = np.ascontiguousarray(xy[0], dtype=np.float64).reshape(-1)
    y = np.ascontiguousarray(xy[1], dtype=np.float64).reshape(-1)
    n = int(pixels)
    if n < 2:
        raise InputError(f"{pixels!r} must be an integer >= 2", key="nft.bem.pixels")
    if not (z.size and z.size == x.size == y.size and beta > 0 and side > 0):
        raise InputError("z, x, y must be (N,) arrays of one size, beta and side > 0",
                         key="surface")
    dx = side / n
    h = np.full((n, n), -np.inf)
    reach = 1.5 * side / math.sqrt(z.size) + dx
    _stamp(h, z, x, y, beta, np.full(z.size, reach), dx, side)
    hb = float(h.min()) if np.all(np.isfinite(h)) else float(z.min()) - side * side / (4 * beta)
    rad = np.sqrt(np.maximum(2.0 * beta * (z - hb), 0.0)) + dx
    _stamp(h, z, x, y, beta, rad, dx, side)
    return h, dx


def map_surface(h, dx: float, dy: float, E: float, nu: float, tau: float) -> BemSurface:
    """A measured or synthetic height map ``h`` (ny, nx) mm as a BEM surface.

    The map is taken as given (levelled and repaired, e.g. ``topography.read_scan``) and
    treated as one period of a periodic surface: a scan's opposite edges meet at a seam,
    which perturbs the contacts within a few correlation lengths of the edges only.
    Heights are shifted to zero mean.
    """
    h = np.asarray(h, dtype=np.float64)
    if h.ndim != 2 or min(h.shape) < 8 or not np.all(np.isfinite(h)):
        raise InputError("a BEM surface needs a finite height map of at least 8 x 8 points",
                         key="surface")
    return BemSurface(h - h.mean(), dx, dy, E, nu, tau)


def contact_radius_pixels(pressure) -> float:
    """Median equivalent radius of the contact islands of ``pressure`` (ny, nx), in pixels.

    Notes
    -----
    Islands: the 4-connected components of ``p > 0`` (periodic wrap ignored); each island's
    equivalent radius ``sqrt(n_pixels / pi)``; the median over islands (0 if no contact).
    The resolution check of a BEM level: Hertz needs >= 16 pixels per radius for 1 %
    (tests/test_bem_normal.py).
    """
    from scipy import ndimage

    lab, n = ndimage.label(np.asarray(pressure) > 0.0)
    if n == 0:
        return 0.0
    sizes = np.bincount(lab.ravel())[1:]
    return float(np.median(np.sqrt(sizes / math.pi)))
