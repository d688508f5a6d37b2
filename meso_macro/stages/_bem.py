"""The boundary-element NFT of a resolved config: its surfaces and its campaign (docs/bem.md).

``nft.model: bem`` (docs/model.md §6) replaces the independent asperities by the elastic
half-space on the height map (:mod:`meso_macro.meso.bem`):

* the surface of realization ``k`` is a height map: a ``file`` source's levelled, repaired
  scan, the ``self_affine`` map itself, or the Gaussian lattice rendered as paraboloid caps
  ``h(x) = max_i (z_i - |x - x_i|^2 / (2 beta))`` on ``nft.bem.pixels`` per side
  (:func:`meso_macro.meso.bem.lattice_map`);
* per level the normal solve is pressure controlled at ``fn`` and the flat slides along +x
  through the incremental Tresca solver (:func:`meso_macro.meso.bem.run_campaign`);
* the results fill the arrays of GW's :class:`meso_macro.meso.nft.NFTResult`, so the stage
  writes the same datasets (``fn u ft sr ft_mean ft_std mu_ss kn kt d ...``).

This module knows the config; the numerics (``meso.bem``) do not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..meso.bem.convergence import QUANTITIES
from ..resources import require_memory
from ._grid_error import level_index

#: A map with fewer pixels than this along a side is not a usable BEM surface (exit 2).
MIN_SIDE_PX = 16
#: Below this mean contact-spot radius in pixels at the lowest level nft warns: a Hertz cap's
#: contact area on the grid is off by up to 27 % at 1-3 pixels per radius and by 3-6 % at 4-8
#: (bench/bem_radius_px.py, docs/bem.md).
MIN_RADIUS_PX = 3.0
_PIXELS_KEY = "nft.bem.pixels"
#: A map with more than this fraction of its height variance above half its Nyquist frequency
#: has roughness that half its pixels would lose: its companion grid is the finer one.
BAND_TOL = 1e-4


@dataclass(frozen=True)
class Grid:
    """The campaign's grid: ``pixels`` per side of the rendered lattice (a gaussian source) or
    ``refine``, the factor by which a height map's pixels per side are multiplied (its
    band-limited interpolant, :func:`meso_macro.meso.bem.convergence.resample_map`; 1: the
    map as given)."""

    pixels: int | None = None
    refine: int = 1

    def text(self, shape, dx: float) -> str:
        """``"1000 x 1000 pixels of 1 um"`` (and the map's refinement)."""
        ny, nx = shape
        ref = f" (the map refined {self.refine}x)" if self.refine > 1 else ""
        return f"{ny} x {nx} pixels of {dx * 1e3:.3g} um{ref}"


def grid_of(cfg: dict) -> Grid:
    """The grid of ``nft.bem.pixels`` when it is a number (``auto``: :func:`choose_grid`)."""
    px = cfg["nft"]["bem"]["pixels"]
    if px == "auto":
        raise InputError("auto is resolved by a whole mmc nft campaign; a campaign split into "
                         "parts (mmc nft --part, mmc sweep) needs a number of pixels",
                         key=_PIXELS_KEY)
    return Grid(int(px) if cfg["surface"]["source"] == "gaussian" else None, 1)


def grid_in(nft, cfg: dict) -> Grid:
    """The grid a BEM nft artifact ran on: ``nft.bem.pixels`` of ``cfg``, or with ``auto``
    the one it chose (the ``bem`` group's attributes ``pixels``, ``refine``)."""
    if cfg["nft"]["bem"]["pixels"] != "auto" or "bem" not in nft:
        return grid_of(cfg)
    a = nft["bem"].attrs
    if cfg["surface"]["source"] == "gaussian":
        return Grid(int(np.asarray(a["pixels"]).reshape(-1)[0]), 1)
    return Grid(None, int(a.get("refine", 1)))


def map_of(cfg: dict, surf, grid: Grid | None = None):
    """The height map the BEM solves for the surface realization ``surf`` (of ``cfg``).

    Parameters
    ----------
    cfg : dict
    surf : meso_macro.meso.surface.Surface
    grid : Grid, optional
        Default :func:`grid_of` ``(cfg)``.

    Returns
    -------
    heights : ndarray, shape (ny, nx), mm
    dx, dy : float, mm

    Raises
    ------
    InputError
        A map with fewer than :data:`MIN_SIDE_PX` pixels along a side (naming the file or key).
    ConfigError
        The grid would not fit in memory (:func:`require_memory`, naming ``nft.bem.pixels``).
    """
    from ..meso import bem
    from ..meso.bem.convergence import resample_map

    grid = grid_of(cfg) if grid is None else grid
    s = cfg["surface"]
    hm = surf.heightmap
    if hm is None:
        px = int(grid.pixels)
        require_memory(bem.grid_bytes(px, px), f"the BEM grid of {px} x {px} pixels",
                       _PIXELS_KEY)
        h, dx = bem.lattice_map(surf.z, surf.xy(), float(s["beta"]), float(s["side"]), px)
        return np.asarray(h, dtype=float), float(dx), float(dx)
    ny, nx = hm.h.shape
    check_map((ny, nx), s)
    f = int(grid.refine)
    what = f"the BEM grid of the {ny} x {nx} height map" + (f" refined {f}x" if f > 1 else "")
    require_memory(bem.grid_bytes(f * ny, f * nx), what,
                   "surface.file" if s.get("file") else "surface.n")
    h = np.asarray(hm.h, dtype=float)
    if f > 1:
        h = resample_map(h, (f * ny, f * nx))
    return h, float(hm.dx) / f, float(hm.dy) / f


def companion_map(cfg: dict, surf, heights, dx: float, dy: float, grid: Grid):
    """The companion grid of the campaign's map: the same surface on other pixels.

    Returns
    -------
    heights : (my, mx) ndarray, mm;  dx, dy : float, mm
    ratio : float
        Companion pixel over campaign pixel: about 2 (half the pixels per side: the lattice
        re-rendered, or a map whose roughness lies below half its Nyquist frequency,
        resampled), or 0.5 (twice the pixels: a map with roughness up to its Nyquist
        frequency, which half the pixels would smooth away, on its band-limited interpolant).

    Notes
    -----
    A map carrying more than :data:`BAND_TOL` of its variance above half its Nyquist
    frequency (a measured scan) gets the finer companion when its memory is available, else
    the coarser one (its estimate then includes the octave the coarse grid drops).
    """
    from ..meso import bem
    from ..meso.bem.convergence import band_fraction, resample_map
    from ..resources import available_memory

    ny, nx = np.asarray(heights).shape
    if surf.heightmap is None:
        pc = max(int(grid.pixels) // 2, MIN_SIDE_PX // 2)
        h, dxc = bem.lattice_map(surf.z, surf.xy(), float(cfg["surface"]["beta"]),
                                 float(cfg["surface"]["side"]), pc)
        return np.asarray(h, float), float(dxc), float(dxc), float(dxc / dx)
    avail = available_memory()
    fine_fits = avail is None or bem.grid_bytes(2 * ny, 2 * nx) <= avail
    if grid.refine == 1 and band_fraction(heights) > BAND_TOL and fine_fits:
        return resample_map(heights, (2 * ny, 2 * nx)), dx / 2, dy / 2, 0.5
    my, mx = ny // 2, nx // 2
    ratio = float(np.sqrt((ny / my) * (nx / mx)))
    return resample_map(heights, (my, mx)), dx * nx / mx, dy * ny / my, ratio


def _map_surface(cfg: dict, k: int):
    """A height-map source's realization ``k``, its map checked (:func:`check_map`) before
    the summit search, as :func:`meso_macro.meso.surface.surface_from_config` builds it."""
    from ..meso import topography
    from ..meso.surface import surface_from_config, surface_from_map

    s = cfg["surface"]
    if s["source"] != "file" or int(k) != 0:
        return surface_from_config(cfg, k)
    hm = topography.read_scan(s)
    check_map(hm.h.shape, s)
    return surface_from_map(hm, s, int(s["seed"]), 0)


def check_map(shape, s: dict) -> None:
    """Refuse a map with fewer than :data:`MIN_SIDE_PX` pixels along a side (InputError
    naming the file and ``surface.file``, or ``surface.n``)."""
    ny, nx = shape
    if min(ny, nx) >= MIN_SIDE_PX:
        return
    where = s.get("file") if s.get("source") == "file" else None
    raise InputError(f"a {ny} x {nx} map is not usable as a BEM surface: it needs at least "
                     f"{MIN_SIDE_PX} pixels along each side", path=where,
                     key="surface.file" if where else "surface.n")


def realization(cfg: dict, k: int):
    """Realization ``k`` of ``cfg``'s surface as GW asperities (a height-map source's map
    checked first, :func:`check_map`)."""
    from ..meso.surface import surface_from_config

    if cfg["surface"]["source"] == "gaussian":
        return surface_from_config(cfg, k)
    return _map_surface(cfg, k)


def solve_surface(cfg: dict, surf, grid: Grid | None = None, heights=None):
    """The :class:`meso_macro.meso.bem.BemSurface` of the realization ``surf`` on ``grid``
    (the map of :func:`map_of`, or ``heights = (h, dx, dy)`` given), with ``material.E, nu,
    tau`` (``E`` the relaxed modulus of a viscoelastic rubber: the campaign is elastic, its
    time protocols relax from it, :mod:`meso_macro.stages._bem_time`), shifted to zero mean (:func:`meso_macro.meso.bem.map_surface`): ``d`` is the
    flat's height above it."""
    from ..meso import bem

    m = cfg["material"]
    h, dx, dy = map_of(cfg, surf, grid) if heights is None else heights
    return bem.map_surface(h, dx, dy, float(m["E"]), float(m["nu"]), float(m["tau"]))


def bem_surface(cfg: dict, k: int, grid: Grid | None = None):
    """Realization ``k`` as a :class:`meso_macro.meso.bem.BemSurface` and as GW asperities.

    Returns
    -------
    bs : BemSurface
        :func:`solve_surface` on ``grid`` (default :func:`grid_of`).
    surf : meso_macro.meso.surface.Surface
        The same realization's asperities (what ``surface/`` records).
    """
    surf = realization(cfg, k)
    return solve_surface(cfg, surf, grid), surf


def companion_surface(cfg: dict, surf, bs, grid: Grid):
    """``(BemSurface, ratio)``: the companion grid of ``bs`` (:func:`companion_map`)."""
    hc, dxc, dyc, ratio = companion_map(cfg, surf, bs.heights, bs.dx, bs.dy, grid)
    return solve_surface(cfg, surf, grid, heights=(hc, dxc, dyc)), ratio


def radius_px(pressure) -> float:
    """Mean contact-spot radius in pixels, ``sqrt(n_contact / (pi n_spots))``.

    Parameters
    ----------
    pressure : ndarray, shape (ny, nx)

    Notes
    -----
    Spots are the 4-connected components of ``p > 0`` (:func:`scipy.ndimage.label`; the map's
    periodic wrap is not joined, so a spot across an edge counts twice: a small bias to fewer
    pixels).  ``inf`` without contact.
    """
    from scipy import ndimage

    c = np.asarray(pressure) > 0.0
    n = int(c.sum())
    if n == 0:
        return float("inf")
    _, spots = ndimage.label(c)
    return float(np.sqrt(n / (np.pi * max(spots, 1))))


def run_levels(cfg: dict, bs, fn, u, progress=None, first=None, realization: int = 0):
    """The BEM NFT of one surface at the levels ``fn`` (L,) along ``u`` (M,).

    Parameters
    ----------
    cfg : dict
    bs : BemSurface
    fn : (L,) MPa;  u : (M,) mm
    progress : callable, optional
        Called with 1 after each level's slide.
    first : dict, optional
        See :func:`meso_macro.meso.bem.run_campaign`.
    realization : int
        The surface's realization ``k``, named when a solve fails.

    Returns
    -------
    dict
        ``ft, sr`` (L, M); ``kn, kt, d, n_contact, radius_px, iterations, full_contact``
        (L,) (``d``: the mean gap, the flat's height above the map's mean plane;
        ``iterations``: of the normal solve; ``full_contact``: every pixel touches,
        ``kn = kt = inf``); ``pressure`` (ny, nx) at the first level at the end of sliding;
        ``raw`` the :func:`meso_macro.meso.bem.run_campaign` output (``first`` of a later
        call).

    Raises
    ------
    meso_macro.meso.bem.campaign.SolveError
        A BEM solve failed (a :class:`~meso_macro.errors.NumericalError`, exit 1): one line
        naming the level (its index in ``nft.fn``), ``fn``, the realization and the solve
        (pressing, kn, kt or the sliding point and its ``u``).

    Notes
    -----
    :func:`meso_macro.meso.bem.run_campaign` (levels warm started from each other);
    ``n_contact`` counts the pixels carrying pressure at ``u_max``.
    """
    from ..meso import bem
    from ..meso.bem.campaign import SolveError

    last = len(u) - 1

    def done(level, j):
        if progress is not None and j == last:
            progress(1)

    try:
        r = bem.run_campaign(bs, np.asarray(fn, float), np.asarray(u, float),
                             float(cfg["nft"]["bem"]["tol"]), progress=done, first=first)
    except SolveError as e:
        raise e.placed(level_index(cfg, e.fn), f"realization {int(realization)}") \
            from (e.__cause__ or e)
    L = len(fn)
    press = np.asarray(r["pressure"], float).reshape((L,) + bs.shape)
    out = {"ft": np.asarray(r["ft"], float).reshape(L, -1),
           "sr": np.asarray(r["sr"], float).reshape(L, -1),
           "kn": np.asarray(r["kn"], float).reshape(L), "kt": np.asarray(r["kt"], float).reshape(L),
           "d": np.asarray(r["d"], float).reshape(L),
           "n_contact": np.array([int(np.count_nonzero(p > 0)) for p in press], dtype=np.int64),
           "radius_px": np.array([radius_px(p) for p in press]),
           "iterations": np.asarray(r["normal_iterations"], dtype=np.int64).reshape(L),
           "full_contact": np.asarray(r["full_contact"], dtype=bool).reshape(L),
           "pressure": press[0], "raw": r}
    return out


def pixel_warning(radius_lowest: float, fn0: float):
    """The one-line warning when the lowest level's contacts span too few pixels, or None."""
    if radius_lowest >= MIN_RADIUS_PX:
        return None
    return (f"the BEM's contact spots at fn = {fn0:g} MPa are {radius_lowest:.2g} pixels in "
            f"radius (< {MIN_RADIUS_PX:g}): Sr and kt there are grid-limited; raise "
            f"{_PIXELS_KEY} (lattice) or measure finer")


def full_contact_warning(fn, full) -> list:
    """One line (in a list) naming the levels in full contact on the BEM, or ``[]``.

    Parameters
    ----------
    fn : (L,) MPa; full : (L, K) bool, every pixel touching.
    """
    on = np.asarray(full, bool).reshape(len(fn), -1).any(axis=1)
    if not on.any():
        return []
    lv = ", ".join(f"{f:g}" for f in np.asarray(fn)[on])
    return [f"full contact on the BEM at fn = {lv} MPa (every pixel touches): Sr = 1, "
            "ft = tau, kn = kt = inf (a rigid interface; the fit gives them fit.k_max)"]


def campaign(cfg: dict, levels=None, realizations=None, progress=None, judged=None,
             grid: Grid | None = None):
    """The BEM campaign of ``cfg``: levels x realizations, as GW's arrays, with each level's
    grid estimate.

    Parameters
    ----------
    cfg : dict
        Resolved config.
    levels : sequence of int, optional
        Indices into ``nft.fn`` (default: all).  ``realizations``: indices ``k`` (default
        ``range(nft.realizations)``).
    progress : callable, optional
        Called with 1 after every (level, realization) pair of the campaign grid and of its
        companion (:data:`TESTS_PER_PAIR` calls per pair).
    judged : dict, optional
        A :func:`run_levels` ``raw`` output of realization 0 starting at this campaign's first
        level (``nft.model: auto``'s judgement): that level is not solved again.
    grid : Grid, optional
        The campaign grid (default :func:`grid_of`; ``nft.bem.pixels: auto`` resolves it
        first, :func:`choose_grid`).

    Returns
    -------
    result : meso_macro.meso.nft.NFTResult
        ``method = "bem"``; ``delta_max`` the highest point of the map above ``d``.  With
        ``nft.bem.extrapolate`` ``sr``, ``ft``, ``kn``, ``kt`` and ``mu_ss`` are the
        zero-pixel values (:func:`~meso_macro.stages._grid_error.extrapolated`), else the
        campaign grid's.
    extra : dict
        ``radius_px, iterations, full_contact`` (L, K); ``heights`` (ny, nx), ``dx, dy`` of
        the first realization's map; ``grid`` (the :class:`Grid`); ``convergence`` (the
        :func:`~meso_macro.stages._grid_error.extrapolated` record: the raw grid values, the
        companion's, the estimates);
        ``warnings`` (list of str).
    """
    from ..meso.asperities import AsperityParams
    from ..meso.nft import NFTResult, check_levels, sliding_points
    from ._grid_error import companion_levels, extrapolated, spots

    c = cfg["nft"]
    grid = grid_of(cfg) if grid is None else grid
    fn_all = check_levels(c["fn"])
    li = list(range(fn_all.size)) if levels is None else [int(i) for i in levels]
    ks = list(range(int(c["realizations"]))) if realizations is None else list(realizations)
    K_all = int(c["realizations"])
    if not all(0 <= i < fn_all.size for i in li) or not all(0 <= k < K_all for k in ks):
        raise InputError(f"levels {li} and realizations {ks} must index nft.fn "
                         f"({fn_all.size} levels) and nft.realizations ({K_all})", key="--part")
    fn, u = fn_all[li], sliding_points(c["u_max"], c["n_u"])
    L, K, M = len(li), len(ks), u.size
    res = {n: np.empty((L, K, M)) for n in ("ft", "sr")}
    res.update({n: np.empty((L, K)) for n in ("kn", "kt", "d", "delta_max", "radius_px")})
    res["n_contact"] = np.empty((L, K), dtype=np.int64)
    res["iterations"] = np.empty((L, K), dtype=np.int64)
    res["full_contact"] = np.empty((L, K), dtype=bool)
    comp = {n: np.empty((L, K)) for n in QUANTITIES}
    seeds, counts, first = np.empty((K, 2), dtype=np.int64), np.empty(K, dtype=np.int64), None
    ratio = 2.0
    for j, k in enumerate(ks):
        bs, surf = bem_surface(cfg, k, grid)
        first = first or (bs, surf)
        r = run_levels(cfg, bs, fn, u, progress, judged if k == 0 else None, realization=k)
        for n in ("ft", "sr", "kn", "kt", "d", "n_contact", "radius_px", "iterations",
                  "full_contact"):
            res[n][:, j] = r[n]
        res["delta_max"][:, j] = float(np.max(bs.heights)) - r["d"]
        seeds[j], counts[j] = (surf.seed, surf.realization), surf.z.size
        cs, ratio = companion_surface(cfg, surf, bs, grid)
        for n, v in companion_levels(cfg, cs, fn, r, progress, realization=k).items():
            comp[n][:, j] = v
        del cs
    bs, surf = first
    conv = extrapolated(res, comp, u, ratio, bool(c["bem"]["extrapolate"]),
                        spots(res["n_contact"], res["radius_px"]))
    warn = pixel_warning(float(np.min(res["radius_px"][0])), float(fn[0])) if li[0] == 0 \
        else None
    full = res.pop("full_contact")
    extra = {"radius_px": res.pop("radius_px"), "iterations": res.pop("iterations"),
             "full_contact": full, "heights": bs.heights, "dx": bs.dx, "dy": bs.dy,
             "grid": grid, "convergence": conv,
             "warnings": ([warn] if warn else []) + full_contact_warning(fn, full)}
    r = NFTResult(fn=fn, u=u, mu_ss=res["ft"][:, :, -1] / fn[:, None], seeds=seeds,
                  method="bem", params=AsperityParams.for_surface(cfg, surf), n=int(surf.n),
                  n_asperities=counts, surface=surf, delta_over_beta=np.full((L, K), np.nan),
                  **res)
    return r, extra


#: ``progress`` calls per (level, realization) pair of :func:`campaign`: the campaign grid
#: and its companion.
TESTS_PER_PAIR = 2
