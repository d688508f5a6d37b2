"""``nft.model: auto``: model only what the scene requires (docs/bem.md, docs/model.md §6.7).

Before the campaign, GW and the BEM run on realization 0 at the judged levels: the lowest of
``nft.fn``, ``fit.fn_ref`` and the highest, along the campaign's own sliding path.  The BEM is
the campaign's (``nft.bem``: its grid, its companion grid and, with ``nft.bem.extrapolate``,
its zero-pixel values, :func:`meso_macro.stages._grid_error.extrapolated`).  Compared are the four
numbers the law is built from: the contact fraction Sr and the steady ft (the sliding stress
T), kn (αn) and kt (αt, r).  GW's stiffnesses are first carried to the BEM's reference: GW
measures each contact from a point at infinity, the periodic BEM from the half-space's mean
plane, which in the sparse limit adds the periodic cell's term to each contact's compliance
(:func:`cell_stiffness`).  Each ratio GW/BEM is judged against
``max(nft.model_tol, the BEM's estimated error of that quantity at that level)``; GW is kept
when every ratio is within its tolerance, otherwise the campaign runs on the BEM.
"""

from __future__ import annotations

import math

import numpy as np

from ..meso.bem.influence import LATTICE_C

#: The columns of ``auto/gw_vs_bem``.
QUANTITIES = ("sr", "ft", "kn", "kt")
_LABEL = {"sr": "Sr", "ft": "steady ft", "kn": "kn", "kt": "kt"}


def cell_stiffness(k, n_contact, area: float, E: float, nu: float, normal: bool):
    """GW's stiffness as the periodic BEM measures it: each contact's compliance plus the
    periodic cell's term.

    Parameters
    ----------
    k : array_like
        GW's ``kn`` (``normal``) or ``kt``, MPa/mm (sums of isolated Hertz/Mindlin contacts,
        each measured from a point at infinity).
    n_contact : array_like
        GW's contacts at each level.
    area : float
        The apparent area, mm^2.   E, nu : the rubber's moduli.

    Returns
    -------
    ndarray
        ``1 / (1/k + c l)`` with ``l = sqrt(area / n_contact)`` the mean contact spacing and
        ``c = C / (pi E*)`` (normal) or ``c = (2 - nu) C / (4 pi G)`` (tangential),
        ``C = LATTICE_C`` (negative: the mean-free periodic field lowers each contact's
        compliance).  Exact for equal contacts far apart (radius ``a << l``) on a square
        lattice of period ``l``; as the contacts crowd (``a -> l / 2``) the term outgrows
        their own compliance and the result tends to ``inf``, a rigid interface, which
        GW's independent contacts cannot follow (docs/model.md §6.7).  ``k`` unchanged
        where there is no contact.
    """
    k = np.asarray(k, dtype=np.float64)
    n = np.asarray(n_contact, dtype=np.float64)
    G = E / (2.0 * (1.0 + nu))
    c = LATTICE_C * (1.0 - nu ** 2) / (math.pi * E) if normal else \
        (2.0 - nu) * LATTICE_C / (4.0 * math.pi * G)
    with np.errstate(divide="ignore", invalid="ignore"):
        ell = np.sqrt(area / n)
        comp = 1.0 / k + c * ell
        out = np.where(comp > 0.0, 1.0 / comp, np.inf)
    return np.where((n > 0) & (k > 0) & np.isfinite(k), out, k)


def ratios(gw, bem) -> np.ndarray:
    """``gw / bem`` elementwise (a BEM value 0 gives ``inf``, or 1 when GW's is 0 too; both
    ``inf``: 1)."""
    a, b = np.asarray(gw, float), np.asarray(bem, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = a / b
    return np.where(a == b, 1.0, q)


def decide(gw_vs_bem, tol) -> str:
    """``"gw"`` if every ratio is within its tolerance (``|r - 1| <= tol``, ``tol`` a number or
    an array of the ratios' shape), else ``"bem"``."""
    r = np.asarray(gw_vs_bem, float)
    t = np.broadcast_to(np.asarray(tol, float), r.shape)
    return "gw" if bool(np.all(np.isfinite(r)) and np.all(np.abs(r - 1.0) <= t)) else "bem"


def worst(gw_vs_bem, tol, fn) -> tuple[str, float, float, float]:
    """``(quantity label, ratio, fn, tolerance)`` of the ratio farthest outside (or nearest to)
    its tolerance, by ``|r - 1| / tol``."""
    r = np.asarray(gw_vs_bem, float)
    t = np.broadcast_to(np.asarray(tol, float), r.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        score = np.where(np.isfinite(r), np.abs(r - 1.0) / t, np.inf)
    i, j = np.unravel_index(int(np.argmax(score)), r.shape)
    return _LABEL[QUANTITIES[j]], float(r[i, j]), float(fn[i]), float(t[i, j])


def judged_levels(cfg: dict) -> np.ndarray:
    """The judged levels (J,): the lowest of ``nft.fn``, ``fit.fn_ref`` (when inside the
    levels' range) and the highest, increasing and distinct."""
    from ..meso.nft import check_levels

    fn = check_levels(cfg["nft"]["fn"])
    ref = float(cfg.get("fit", {}).get("fn_ref", fn[0]))
    picks = [fn[0], fn[-1]] + ([ref] if fn[0] <= ref <= fn[-1] else [])
    return np.unique(np.asarray(picks, dtype=np.float64))


def choose(cfg: dict, progress=None, grid=None) -> dict:
    """Run GW and the BEM on realization 0 at the judged levels and decide.

    Parameters
    ----------
    cfg : dict
        Resolved config.
    progress : callable, optional
        Called with 1 after each BEM level (of the campaign grid and of its companion).
    grid : meso_macro.stages._bem.Grid, optional
        The BEM's grid (``nft.bem.pixels: auto`` resolved).

    Returns
    -------
    dict
        ``choice`` ("gw" | "bem"), ``gw_vs_bem`` (J, 4) (columns Sr, ft, kn, kt GW/BEM),
        ``tolerance`` (J, 4), ``sr``, ``ft``, ``kn``, ``kt`` (J, 2) (columns GW, BEM; GW's
        stiffnesses with the cell's term), ``fn`` (J,), ``tol`` (``nft.model_tol``), the
        BEM's map ``heights, dx, dy``, ``line`` (what ``mmc nft`` prints), ``worst``;
        ``bem`` the BEM's :func:`meso_macro.meso.bem.run_campaign` output on the campaign
        grid (its lowest level is the campaign's).
    """
    from ..meso.asperities import AsperityParams
    from ..meso.nft import run_realization, sliding_points
    from . import _bem
    from ._grid_error import companion_levels, extrapolated, spots

    c = cfg["nft"]
    fn = judged_levels(cfg)
    u = sliding_points(c["u_max"], c["n_u"])
    grid = _bem.grid_of(cfg) if grid is None else grid
    bs, surf = _bem.bem_surface(cfg, 0, grid)
    p = AsperityParams.for_surface(cfg, surf)
    g = run_realization(surf.z, fn, u, p, c["method"])
    b = _bem.run_levels(cfg, bs, fn, u, progress)
    cs, ratio = _bem.companion_surface(cfg, surf, bs, grid)
    bc = companion_levels(cfg, cs, fn, b, progress)
    res = {"ft": b["ft"][:, None, :].copy(), "sr": b["sr"][:, None, :].copy(),
           "kn": b["kn"][:, None].copy(), "kt": b["kt"][:, None].copy()}
    comp = {q: v[:, None] for q, v in bc.items()}
    conv = extrapolated(res, comp, u, ratio, bool(c["bem"]["extrapolate"]),
                        spots(b["n_contact"], b["radius_px"])[:, None])
    m = cfg["material"]
    E, nu, area = float(m["E"]), float(m["nu"]), float(surf.area)
    gw = {"sr": g["sr"][:, -1], "ft": g["ft"][:, -1],
          "kn": cell_stiffness(g["kn"], g["n_contact"], area, E, nu, True),
          "kt": cell_stiffness(g["kt"], g["n_contact"], area, E, nu, False)}
    be = {"sr": res["sr"][:, 0, -1], "ft": res["ft"][:, 0, -1], "kn": res["kn"][:, 0],
          "kt": res["kt"][:, 0]}
    err = {"sr": "sr", "ft": "ft_ss", "kn": "kn", "kt": "kt"}
    r = np.column_stack([ratios(gw[q], be[q]) for q in QUANTITIES])
    tol = float(c["model_tol"])
    tolerance = np.column_stack([np.fmax(tol, conv["estimates"][err[q]].error)
                                 for q in QUANTITIES])
    choice = decide(r, tolerance)
    w = worst(r, tolerance, fn)
    spans = "; ".join(f"{_LABEL[q]} {_span(r[:, j])}" for j, q in enumerate(QUANTITIES))
    line = (f"nft.model auto: GW/BEM at fn = {', '.join(f'{x:g}' for x in fn)} MPa: {spans}; "
            f"worst {w[0]} {w[1]:.3f} at fn = {w[2]:g} MPa (tolerance {w[3]:.3g}) -> {choice}")
    pairs = {q: np.column_stack([gw[q], be[q]]) for q in QUANTITIES}
    return {"choice": choice, "gw_vs_bem": r, "tolerance": tolerance, "fn": fn, "tol": tol,
            "heights": bs.heights, "dx": bs.dx, "dy": bs.dy, "line": line, "worst": w,
            "bem": b["raw"], **pairs}


def _span(r) -> str:
    r = np.asarray(r, float)
    return f"{r.min():.3f}" if r.size == 1 or np.ptp(r) < 5e-4 else \
        f"{r.min():.3f}-{r.max():.3f}"


def write_auto(out, auto: dict) -> str:
    """Write the group ``auto/`` (attribute ``choice``; datasets ``gw_vs_bem``, ``tolerance``,
    ``sr``, ``ft``, ``kn``, ``kt``) into the open artifact ``out``; returns the decision's
    line."""
    from ..artifacts import write

    g = out.require_group("auto")
    g.attrs.update(choice=auto["choice"], tol=auto["tol"], fn=np.asarray(auto["fn"], float),
                   line=auto["line"], worst=auto["worst"][0],
                   columns=", ".join(_LABEL[q] for q in QUANTITIES))
    write(g, "nft", "gw_vs_bem", auto["gw_vs_bem"])
    write(g, "nft", "tolerance", auto["tolerance"])
    for q in QUANTITIES:
        write(g, "nft", q, auto[q])
    return auto["line"]
