"""Grid convergence of a BEM level: the companion grid, Richardson extrapolation in the pixel
size and the estimated errors (docs/model.md §6.6).

A boundary-element solution on pixels of size ``h`` counts each contact spot in whole pixels:
its area is off by a fraction of the spot's perimeter times ``h``, so the contact fraction
``Sr`` and the full-sliding friction ``ft = tau Sr`` carry a grid error of first order in
``h``.  The same level solved on a companion grid of pixel ``rho h`` (``rho = 2``: half the
pixels per side) gives the limit by one Richardson step,

    X_0 = X_h + (X_h - X_rho_h) / (rho^p - 1),      p = ORDER = 1,

and the raw value's error ``X_h - X_0``.  The stiffnesses ``kn`` and ``kt`` integrate the
pressure and the stick tractions over the whole spots and are grid-converged to the scatter
of the pixel sampling (no consistent order from 8 to 1 um pixels on the paper's lattice,
``python -m bench.studies bem``): they are the campaign grid's values, with the two grids'
difference as their error.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: Order of the grid error of Sr and ft in the pixel size.
ORDER = 1.0
#: The extrapolated Sr, ft: estimated relative error ``REMAINDER c^2``, ``c = |X_h - X_0| / X_0``
#: the relative Richardson correction: the next order's remainder, of the second order in
#: ``h`` as ``c^2`` is.  Measured on the paper's lattice against the limit of the 0.5 and 1 um
#: grids (``python -m bench.studies bem_grid``): the remainder is 1.1-1.4 c^2 at 4 um pixels,
#: where the correction is 18-27 %, and at most 0.1-0.9 c^2 at 2 and 1 um.
REMAINDER = 1.5
#: Fewest contact spots for which a level's Sr, ft are extrapolated.  The first-order
#: constant of one spot depends on where its edge falls between the pixels (a single Hertz
#: cap at 8 pixels per radius: Sr +2.0 to +4.0 % over sub-pixel offsets); over many spots at
#: random offsets it averages, over a few it does not, and a level with fewer spots keeps its
#: grid value with the whole correction as its error.
MIN_SPOTS = 50
#: Quantities of a level that are extrapolated (first order) and that are only estimated.
EXTRAPOLATED = ("sr", "ft_ss")
CONVERGED = ("kn", "kt")
QUANTITIES = EXTRAPOLATED + CONVERGED


class GridEstimate(NamedTuple):
    """One quantity of every level on the campaign grid and its companion.

    value : (L,) what the campaign reports (the limit where extrapolated, else the grid's);
    grid : (L,) the campaign grid's raw value; companion : (L,) the companion grid's;
    error : (L,) estimated relative error of ``value``; grid_error : (L,) estimated relative
    error of ``grid``; extrapolated : (L,) bool, the levels whose ``value`` is the limit;
    method : str (how ``error`` is estimated).
    """

    value: np.ndarray
    grid: np.ndarray
    companion: np.ndarray
    error: np.ndarray
    grid_error: np.ndarray
    extrapolated: np.ndarray
    method: str


def richardson(fine, coarse, ratio: float = 2.0, order: float = ORDER) -> np.ndarray:
    """The zero-pixel limit ``X_h + (X_h - X_{rho h}) / (rho^p - 1)`` of a first-order
    sequence.

    Parameters
    ----------
    fine, coarse : array_like
        The values on pixels ``h`` and ``rho h``.
    ratio : float
        ``rho`` > 1, the companion's pixel over the fine one.
    order : float
        ``p``, the order of the grid error.

    Returns
    -------
    ndarray
        The limit; where either value is not finite (``inf``: full contact), the fine value.
    """
    f = np.asarray(fine, dtype=np.float64)
    c = np.asarray(coarse, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        x = f + (f - c) / (float(ratio) ** float(order) - 1.0)
    return np.where(np.isfinite(f) & np.isfinite(c), x, f)


def _rel(x, ref) -> np.ndarray:
    """``|x - ref| / |ref|``: 0 where equal (``inf`` included), NaN where undefined (one side
    infinite)."""
    x = np.asarray(x, dtype=np.float64)
    r = np.asarray(ref, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.abs(x - r) / np.abs(r)
    out = np.where(x == r, 0.0, out)
    return np.where(np.isfinite(out), out, np.nan)


def fine_and_coarse(grid, companion, ratio: float):
    """``(fine, coarse, rho)``: the pair ordered by pixel size, ``rho >= 1`` their ratio
    (``ratio`` is the companion's pixel over the campaign's: below 1 the companion is the
    finer)."""
    if ratio < 1.0:
        return companion, grid, 1.0 / ratio
    return grid, companion, ratio


def estimate(name: str, grid, companion, ratio: float, extrapolate: bool,
             spots=None) -> GridEstimate:
    """The grid estimate of the quantity ``name`` (:data:`QUANTITIES`) of every level.

    Parameters
    ----------
    name : str
        ``sr``, ``ft_ss`` (first order: extrapolated when ``extrapolate``), ``kn`` or ``kt``
        (converged: never extrapolated).
    grid, companion : (L,) array_like
        The campaign grid's and the companion's values (``inf`` allowed: full contact).
    ratio : float
        Companion pixel over campaign pixel (2: a coarser companion, 0.5: a finer one).
    extrapolate : bool
        ``nft.bem.extrapolate``.
    spots : (L,) array_like, optional
        Contact spots of each level on the campaign grid; levels with fewer than
        :data:`MIN_SPOTS` are not extrapolated.  None: every level has enough.

    Returns
    -------
    GridEstimate

    Notes
    -----
    With ``X_h`` the finer of the two, ``X_H`` the coarser and ``X_0`` the limit
    (:func:`richardson`):

    * first order, extrapolated: ``value = X_0``, error :data:`REMAINDER` ``c^2`` with
      ``c = |X_h - X_0| / X_0``;
    * first order, not extrapolated (``extrapolate`` false, or too few spots): ``value`` the
      campaign grid's, error its distance to ``X_0`` (too few spots: at least the whole
      two-grid difference ``|X_h - X_H| / X_h``);
    * converged: ``value`` the finer grid's (extrapolated) or the campaign's, error the two
      grids' difference over the value.

    ``grid_error`` is the campaign grid's own (first order: its distance to ``X_0``).  Levels
    in full contact on both grids (``inf`` stiffness, ``Sr = 1``) have error 0; on one grid
    only, NaN (not estimated).
    """
    if name not in QUANTITIES:
        raise ValueError(f"{name!r} is not one of {QUANTITIES}")
    g = np.asarray(grid, dtype=np.float64).reshape(-1)
    c = np.asarray(companion, dtype=np.float64).reshape(-1)
    fine, coarse, rho = fine_and_coarse(g, c, ratio)
    pair = f"a companion grid at {ratio:g} x the campaign's pixel"
    no = np.zeros(g.shape, dtype=bool)
    if name in EXTRAPOLATED:
        lim = richardson(fine, coarse, rho)
        both = (np.isfinite(fine) & np.isfinite(coarse)) | (fine == coarse)
        grid_err = np.where(both, _rel(g, lim), np.nan)
        many = np.ones(g.shape, bool) if spots is None else \
            np.asarray(spots, dtype=np.float64).reshape(-1) >= MIN_SPOTS
        few_err = np.fmax(grid_err, _rel(coarse, fine))
        if extrapolate:
            err = np.where(many, REMAINDER * np.where(both, _rel(fine, lim), np.nan) ** 2,
                           few_err)
            return GridEstimate(np.where(many, lim, g), g, c, err, grid_err, many & both,
                                f"grid: first-order Richardson limit of the campaign grid and "
                                f"{pair}, error {REMAINDER:g} x the square of the relative "
                                f"correction; levels with fewer than {MIN_SPOTS} contact spots "
                                "not extrapolated, error the two grids' difference")
        return GridEstimate(g, g, c, np.where(many, grid_err, few_err), grid_err, no,
                            f"grid: the campaign grid's distance to the first-order Richardson "
                            f"limit with {pair}")
    value = fine if extrapolate else g
    err = _rel(coarse, fine) if extrapolate else _rel(c, g)
    return GridEstimate(value, g, c, err, _rel(c, g), no,
                        f"grid: difference of the campaign grid and {pair} (converged in "
                        "the pixel size; not extrapolated)")


def rise_factors(kt_from, kt_to, ft_from, ft_to):
    """``(a, s)``: the factors carrying a friction rise of initial slope ``kt_from`` and
    plateau ``ft_from`` to ``kt_to``, ``ft_to`` (elementwise; :func:`scale_rise`).

    Returns
    -------
    a : ndarray
        ``ft_to / ft_from``, the values' scale; 1 where ``ft_from`` is 0 or either plateau is
        not finite.
    s : ndarray
        ``(kt_to / ft_to) / (kt_from / ft_from)``, the displacement's scale; 1 where a ``kt``
        or ``ft`` is infinite or not positive.
    """
    kf, kt, ff, ftt = (np.asarray(v, dtype=np.float64) for v in (kt_from, kt_to, ft_from, ft_to))
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where((ff != 0.0) & np.isfinite(ftt) & np.isfinite(ff), ftt / ff, 1.0)
        s = (kt / ftt) / (kf / ff)
    good = np.all([np.isfinite(v) & (v > 0.0) for v in (kf, kt, ff, ftt)], axis=0)
    return a, np.where(good & np.isfinite(s), s, 1.0)


def scale_rise(u, ft, kt_from: float, kt_to: float, ft_from: float, ft_to: float) -> np.ndarray:
    """The friction rise ``ft(u)`` carried to another slope and plateau.

    Parameters
    ----------
    u : (M,) mm, non-decreasing from 0.   ft : (M,) MPa, the rise on the campaign grid.
    kt_from, ft_from : its initial slope (MPa/mm) and steady value (MPa).
    kt_to, ft_to : the slope and plateau to carry it to.

    Returns
    -------
    (M,) ndarray
        ``a ft(u s)`` with the factors of :func:`rise_factors`, ``a = ft_to / ft_from``,
        ``s = (kt_to / ft_to) / (kt_from / ft_from)``, linear in ``u`` between the path's
        points and constant past ``u_max``: the rise keeps its shape in the units of its slip
        onset ``ft_ss / kt`` (Cattaneo-Mindlin's shape depends on ``kt u / ft_ss`` alone), its
        initial slope becomes ``kt_to`` and its plateau ``ft_to``.  An infinite or
        non-positive ``kt`` or ``ft`` scales the values only.
    """
    u = np.asarray(u, dtype=np.float64).reshape(-1)
    ft = np.asarray(ft, dtype=np.float64).reshape(-1)
    a, s = (float(x) for x in rise_factors(kt_from, kt_to, ft_from, ft_to))
    return a * ft if s == 1.0 else a * np.interp(u * s, u, ft)


def resample_map(h, shape) -> np.ndarray:
    """The band-limited resampling of the periodic map ``h`` (ny, nx) onto ``shape``.

    Parameters
    ----------
    h : (ny, nx) array_like
    shape : (my, mx)
        The new grid over the same period (finer or coarser).

    Returns
    -------
    (my, mx) ndarray
        The trigonometric interpolant of ``h`` (its discrete Fourier series, the Nyquist
        mode of an even side split between its two frequencies) sampled at the new grid's
        pixel centres ``(j + 1/2) L / m``: a finer grid adds no Fourier coefficient, a
        coarser one keeps those up to its Nyquist frequency (the two at its Nyquist folded
        into one) and drops those above.  The mean is kept;
        a finer grid and back returns ``h`` to rounding.
    """
    a = np.asarray(h, dtype=np.float64)
    a = _resample_axis(a, int(shape[0]), 0)
    return _resample_axis(a, int(shape[1]), 1)


def _resample_axis(a, m: int, axis: int) -> np.ndarray:
    """:func:`resample_map` along one axis of ``a`` to ``m`` points."""
    n = a.shape[axis]
    if m == n:
        return a.copy()
    A = np.moveaxis(np.fft.fft(a, axis=axis), axis, 0)
    k = np.fft.fftfreq(n, 1.0 / n).round().astype(int)
    B = np.zeros((m,) + A.shape[1:], dtype=np.complex128)

    def phase(q):
        # centres (j + 1/2) L / n -> (j + 1/2) L / m
        return np.exp(1j * np.pi * q * (1.0 / m - 1.0 / n))

    for i, q in enumerate(k):
        if 2 * abs(q) < min(n, m):
            B[q % m] += A[i] * phase(q)
        elif n % 2 == 0 and 2 * abs(q) == n and m > n:
            B[(n // 2) % m] += 0.5 * A[i] * phase(n // 2)
            B[(-n // 2) % m] += 0.5 * A[i] * phase(-n // 2)
        elif m % 2 == 0 and 2 * abs(q) == m and m < n:
            B[m // 2] += A[i] * phase(q)
    out = np.real(np.fft.ifft(B, axis=0)) * (m / n)
    return np.moveaxis(out, 0, axis)


def band_fraction(h) -> float:
    """The fraction of the map's height variance above half its Nyquist frequency along
    either axis: what a companion at half the pixels per side would drop."""
    h = np.asarray(h, dtype=np.float64)
    ny, nx = h.shape
    P = np.abs(np.fft.fft2(h - h.mean())) ** 2
    total = float(P.sum())
    if total == 0.0:
        return 0.0
    ky = np.abs(np.fft.fftfreq(ny, 1.0 / ny))[:, None]
    kx = np.abs(np.fft.fftfreq(nx, 1.0 / nx))[None, :]
    high = (ky >= ny / 4.0) | (kx >= nx / 4.0)
    return float(P[high].sum() / total)
