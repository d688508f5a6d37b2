"""``nft.model: auto``: model only what the scene requires (docs/bem.md, docs/model.md §6).

Before the campaign, GW and the BEM run on realization 0 at the lowest and the highest level
of ``nft.fn``, along the campaign's own sliding path.  If GW's real contact ratio and steady
friction stress (both at ``u_max``) are within ``nft.model_tol`` of the BEM's at both levels,
the campaign runs on GW, otherwise on the BEM.  The BEM judging here is the campaign's BEM
(``nft.bem.pixels``, ``nft.bem.tol``): the accuracy-for-cost rows of docs/accuracy.md say how
far a coarser one would move the ratios.
"""

from __future__ import annotations

import numpy as np


def ratios(sr_gw, ft_gw, sr_bem, ft_bem) -> np.ndarray:
    """``gw_vs_bem`` (2, 2): rows the lowest and highest level, columns Sr GW/BEM and steady ft
    GW/BEM (inputs (2,) each; a BEM value 0 gives ``inf``, or 1 when GW's is 0 too)."""
    def div(a, b):
        a, b = np.asarray(a, float), np.asarray(b, float)
        with np.errstate(divide="ignore", invalid="ignore"):
            q = a / b
        return np.where((a == 0) & (b == 0), 1.0, q)

    return np.column_stack([div(sr_gw, sr_bem), div(ft_gw, ft_bem)])


def decide(gw_vs_bem, tol: float) -> str:
    """``"gw"`` if every ratio is within ``tol`` of 1 (``|r - 1| <= tol``), else ``"bem"``."""
    r = np.asarray(gw_vs_bem, float)
    return "gw" if bool(np.all(np.isfinite(r)) and np.all(np.abs(r - 1.0) <= tol)) else "bem"


def choose(cfg: dict, progress=None) -> dict:
    """Run GW and the BEM on realization 0 at the lowest and highest level and decide.

    ``progress`` (optional) is called with 1 after each of the two BEM levels.

    Returns
    -------
    dict
        ``choice`` ("gw" | "bem"), ``gw_vs_bem`` (2, 2), ``sr`` and ``ft`` (2, 2) (rows the two
        levels, columns GW, BEM), ``fn`` (2,), ``tol``, the BEM's map ``heights, dx, dy``
        and ``line`` (the one line ``mmc nft`` prints); ``bem`` the BEM's
        :func:`meso_macro.meso.bem.run_campaign` output (its lowest level is the campaign's).
    """
    from ..meso.asperities import AsperityParams
    from ..meso.nft import check_levels, run_realization, sliding_points
    from . import _bem

    c = cfg["nft"]
    fn_all = check_levels(c["fn"])
    fn = fn_all[[0, -1]] if fn_all.size > 1 else fn_all[[0, 0]]
    u = sliding_points(c["u_max"], c["n_u"])
    bs, surf = _bem.bem_surface(cfg, 0)
    g = run_realization(surf.z, fn, u, AsperityParams.for_surface(cfg, surf), c["method"])
    b = _bem.run_levels(cfg, bs, fn, u, progress)
    sr = np.column_stack([g["sr"][:, -1], b["sr"][:, -1]])
    ft = np.column_stack([g["ft"][:, -1], b["ft"][:, -1]])
    r = ratios(sr[:, 0], ft[:, 0], sr[:, 1], ft[:, 1])
    tol = float(c["model_tol"])
    choice = decide(r, tol)
    line = (f"nft.model auto: GW/BEM Sr {r[0, 0]:.3f} at fn = {fn[0]:g} MPa, {r[1, 0]:.3f} at "
            f"{fn[1]:g} MPa; steady ft {r[0, 1]:.3f}, {r[1, 1]:.3f}; tolerance {tol:g} -> "
            f"{choice}")
    return {"choice": choice, "gw_vs_bem": r, "sr": sr, "ft": ft, "fn": fn, "tol": tol,
            "heights": bs.heights, "dx": bs.dx, "dy": bs.dy, "line": line, "bem": b["raw"]}


def write_auto(out, auto: dict) -> str:
    """Write the group ``auto/`` (attribute ``choice``, datasets ``gw_vs_bem``, ``sr``, ``ft``)
    into the open artifact ``out``; returns the decision's line."""
    from ..artifacts import write

    g = out.require_group("auto")
    g.attrs.update(choice=auto["choice"], tol=auto["tol"], fn=np.asarray(auto["fn"], float),
                   line=auto["line"])
    write(g, "nft", "gw_vs_bem", auto["gw_vs_bem"])
    write(g, "nft", "sr", auto["sr"])
    write(g, "nft", "ft", auto["ft"])
    return auto["line"]
