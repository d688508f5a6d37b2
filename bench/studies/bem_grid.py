"""The BEM's grid error on the paper's lattice, its extrapolation and its error estimate.

    python -m bench.studies bem_grid [--quick]      # writes bench/results/bem_grid.json

Realization 0 of configs/paper-rz20-bem.yaml (Rz 20 um, beta 10 um, 10^4 caps per mm^2, E 1.5
MPa, nu 0.49) on a ``side`` window, at its 8 levels: Sr, kn and kt of the pressed contact
(normal solve, kn's central difference, the full-stick kt; solver tolerance 1e-5) on every
grid of ``--pixels`` and on the ``--reference`` grid.  For each pair of successive grids
(h, 2h) it prints the first-order Richardson limit and the estimate
:func:`meso_macro.meso.bem.convergence.estimate` writes into nft.h5 ``error/``, and against
the reference limit (the Richardson limit of the two finest grids) the true error of the raw
and of the extrapolated value: the estimate should bracket it.  docs/model.md §6.6 and
docs/bem.md quote its tables.
"""

from __future__ import annotations

import time

import numpy as np

from meso_macro.config.load import load_config
from meso_macro.meso import bem
from meso_macro.meso.bem.campaign import normal_stiffness
from meso_macro.meso.bem.convergence import estimate, richardson
from meso_macro.meso.bem.tangential import stick_response
from meso_macro.meso.surface import surface_from_config
from meso_macro.stages._bem import radius_px
from meso_macro.stages._grid_error import spots

FN = (0.01, 0.025, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
TOL = 1e-5


def pressed(bs, fns, tol) -> np.ndarray:
    """(L, 4): Sr, kn, kt and the spots of the contact of ``bs`` pressed to each level in
    turn (each normal solve warm from the level before)."""
    p, rows = None, []
    for f in fns:
        sol = bem.solve_normal(bs, f, tol, p)
        p = sol.pressure
        kt, _ = stick_response(bs, p, tol)
        rows.append((sol.sr, normal_stiffness(bs, f, p, tol), kt,
                     spots(np.count_nonzero(p > 0), radius_px(p))))
    return np.array(rows)


def solve_grid(surf, side: float, px: int) -> dict:
    """Sr, kn, kt and the spots of every level on ``px`` pixels per side."""
    t0 = time.perf_counter()
    h, dx = bem.lattice_map(surf.z, surf.xy(), 0.01, side, px)
    a = pressed(bem.map_surface(h, dx, dx, 1.5, 0.49, 0.4), FN, TOL)
    return {"pixels": px, "dx_um": 1e3 * side / px, "sr": a[:, 0].tolist(),
            "kn": a[:, 1].tolist(), "kt": a[:, 2].tolist(), "spots": a[:, 3].tolist(),
            "time_s": time.perf_counter() - t0}


def study(side: float, pixels, reference: int) -> dict:
    cfg = load_config("configs/paper-rz20-bem.yaml")
    n = int(round(100 * side))
    cfg["surface"].update(n=n, side=side)
    surf = surface_from_config(cfg, 0)
    grids = [solve_grid(surf, side, p) for p in sorted(set(pixels) | {reference})]
    by = {g["pixels"]: g for g in grids}
    ref_pair = sorted(by)[-2:]
    ref = {q: richardson(by[ref_pair[1]][q], by[ref_pair[0]][q]) for q in ("sr",)}
    for q in ("kn", "kt"):
        ref[q] = np.asarray(by[ref_pair[1]][q])
    pairs = []
    for fine in sorted(by)[1:]:
        coarse = max(p for p in by if p < fine)
        row = {"fine": fine, "coarse": coarse}
        for q in ("sr", "kn", "kt"):
            e = estimate(q, by[fine][q], by[coarse][q], fine / coarse, True, by[fine]["spots"])
            raw = np.asarray(by[fine][q])
            row[q] = {"value": e.value.tolist(), "estimate": e.error.tolist(),
                      "true": (np.abs(e.value - ref[q]) / ref[q]).tolist(),
                      "raw_estimate": e.grid_error.tolist(),
                      "raw_true": (np.abs(raw - ref[q]) / ref[q]).tolist()}
        pairs.append(row)
    return {"side_mm": side, "fn": list(FN), "tol": TOL, "grids": grids,
            "gw": gw_against(cfg, surf, ref),
            "reference": {"pixels": ref_pair, **{q: np.asarray(v).tolist()
                                                  for q, v in ref.items()}},
            "pairs": pairs}


def gw_against(cfg, surf, ref) -> dict:
    """GW on the same caps at the levels (realization 0, the config's path): the ratios of its
    Sr, kn, kt and cell-carried kn, kt (:func:`meso_macro.stages._auto.cell_stiffness`) to the
    converged BEM ``ref``, with the compliance differences ``1/k_GW - 1/k_BEM``."""
    from meso_macro.meso.asperities import AsperityParams
    from meso_macro.meso.nft import run_realization, sliding_points
    from meso_macro.stages._auto import cell_stiffness

    u = sliding_points(cfg["nft"]["u_max"], cfg["nft"]["n_u"])
    g = run_realization(surf.z, np.asarray(FN), u, AsperityParams.for_surface(cfg, surf),
                        "exact")
    val, out = {"sr": g["sr"][:, -1], "kn": g["kn"], "kt": g["kt"]}, {}
    for q, normal in (("kn", True), ("kt", False)):
        val[q + "_cell"] = cell_stiffness(g[q], g["n_contact"], surf.area, 1.5, 0.49, normal)
        out[q + "_compliance_diff"] = (1 / g[q] - 1 / np.asarray(ref[q])).tolist()
    for q in ("sr", "kn", "kt", "kn_cell", "kt_cell"):
        out[q + "_ratio"] = (np.asarray(val[q]) / np.asarray(ref[q.split("_")[0]])).tolist()
    return out


#: GW contact fractions the map levels aim at (a subset of the gw_vs_bem study's).
MAP_SR_TARGETS = (0.01, 0.05, 0.2)


def maps_against(quick: bool) -> list:
    """GW against the converged BEM on the maps of the gw_vs_bem study (two self-affine maps
    and the measured scan plu-1): per level Sr, kn, kt of GW (summits, the cell-carried
    stiffnesses beside) and of mmc's BEM on the map and its companion grid
    (:func:`meso_macro.stages._bem.companion_map`: half the pixels for the band-limited
    self-affine maps, twice for the scan), extrapolated, with the estimated errors."""
    from bench.studies import gw_vs_bem as gvb
    from meso_macro.meso.asperities import totals
    from meso_macro.meso.normal import solve_d
    from meso_macro.stages._auto import cell_stiffness
    from meso_macro.stages._bem import Grid, companion_map

    out = []
    for name, hm in gvb.maps(quick):
        t0 = time.perf_counter()
        surf, p = gvb.gw_surface(hm)
        fns = gvb.fn_for_sr(surf, p, MAP_SR_TARGETS)
        gw = [totals(surf.z, solve_d(surf.z, f, p), p) for f in fns]
        bs = bem.map_surface(hm.h, hm.dx, hm.dy, 1.5, 0.49, 0.4)
        hc, dxc, dyc, ratio = companion_map({"surface": {}}, surf, bs.heights, bs.dx, bs.dy,
                                            Grid(None, 1))
        cs = bem.map_surface(hc, dxc, dyc, 1.5, 0.49, 0.4)
        g, c = pressed(bs, fns, 1e-4), pressed(cs, fns, 1e-4)
        fine_spots = g[:, 3] if ratio >= 1 else c[:, 3]
        est = {q: estimate(q, g[:, i], c[:, i], ratio, True, fine_spots)
               for i, q in ((0, "sr"), (1, "kn"), (2, "kt"))}
        gsr = np.array([t.sr for t in gw])
        gkn, gkt = np.array([t.kn for t in gw]), np.array([t.kt for t in gw])
        ncon = np.array([t.n_contact for t in gw])
        out.append({"name": name, "shape": list(hm.h.shape), "companion_ratio": ratio,
                    "fn": fns, "spots": fine_spots.tolist(),
                    "bem": {q: e.value.tolist() for q, e in est.items()},
                    "bem_error": {q: e.error.tolist() for q, e in est.items()},
                    "bem_raw": {q: e.grid.tolist() for q, e in est.items()},
                    "gw": {"sr": gsr.tolist(), "kn": gkn.tolist(), "kt": gkt.tolist()},
                    "gw_cell": {"kn": cell_stiffness(gkn, ncon, surf.area, 1.5, 0.49,
                                                     True).tolist(),
                                "kt": cell_stiffness(gkt, ncon, surf.area, 1.5, 0.49,
                                                     False).tolist()},
                    "time_s": time.perf_counter() - t0})
    return out


TITLE = "## The BEM's grid error, its extrapolation and GW against the converged BEM"


def run(quick: bool = False) -> dict:
    """The study (module docstring); ``quick``: the 0.25 mm window."""
    if quick:
        return {"quick": True, **study(0.25, [62, 125, 250], 500),
                "maps": maps_against(True)}
    return {"quick": False, **study(1.0, [125, 250, 500, 1000], 2000),
            "maps": maps_against(False)}


def _pct(x) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{100 * x:.2f} %"


def render(data: dict) -> str:
    """Markdown: the grids, the estimate against the true error per pair, GW against the
    converged BEM; every number from ``data``."""
    side = data["side_mm"]
    ref = data["reference"]["pixels"]
    L = [TITLE, "",
         f"Realization 0 of `configs/paper-rz20-bem.yaml` on a {side:g} mm window, its "
         f"{len(data['fn'])} levels, solver tolerance {data['tol']:g}: Sr, kn and kt of the "
         "pressed contact on each grid. The reference is the first-order Richardson limit of "
         f"the {1e3 * side / ref[1]:g} and {1e3 * side / ref[0]:g} um grids for Sr and the "
         f"{1e3 * side / ref[1]:g} um grid for kn, kt; each pair (h, 2h) gives the value "
         "`mmc nft` reports with `nft.bem.extrapolate` and its estimated error "
         "(`error/`; docs/model.md §6.6), set against its true error, and the raw grid value's "
         f"estimate and true error.{' (quick run)' if data['quick'] else ''}", "",
         "| pixel (um) | time (s) | " + " | ".join(f"Sr {f:g}" for f in data["fn"]) + " |",
         "|---|---|" + "---|" * len(data["fn"])]
    for g in data["grids"]:
        L.append(f"| {g['dx_um']:g} | {g['time_s']:.0f} | "
                 + " | ".join(f"{x:.5f}" for x in g["sr"]) + " |")
    L.append("| limit | – | " + " | ".join(f"{x:.5f}" for x in ref_sr(data)) + " |")
    for row in data["pairs"]:
        if row["fine"] == ref[1]:
            continue
        h = 1e3 * side / row["fine"]
        L += ["", f"**{h:g} um with its {1e3 * side / row['coarse']:g} um companion**", "",
              "| fn (MPa) | Sr raw: true | estimate | Sr extrapolated: true | estimate | "
              "kt: true | estimate | kn: true | estimate |", "|---|---|---|---|---|---|---|---|---|"]
        for i, f in enumerate(data["fn"]):
            s, k, n = row["sr"], row["kt"], row["kn"]
            L.append(f"| {f:g} | {_pct(s['raw_true'][i])} | {_pct(s['raw_estimate'][i])} | "
                     f"{_pct(s['true'][i])} | {_pct(s['estimate'][i])} | "
                     f"{_pct(k['true'][i])} | {_pct(k['estimate'][i])} | "
                     f"{_pct(n['true'][i])} | {_pct(n['estimate'][i])} |")
    g = data["gw"]
    L += ["", "**GW against the converged BEM** (the same caps; ratios GW/BEM; `cell`: GW's "
          "stiffness carried to the BEM's mean-plane reference by the periodic cell's term, "
          "docs/model.md §6.7; compliance differences `1/k_GW - 1/k_BEM` in mm/MPa)", "",
          "| fn (MPa) | Sr | kn | kt | kn cell | kt cell | 1/kn diff | 1/kt diff |",
          "|---|---|---|---|---|---|---|---|"]
    for i, f in enumerate(data["fn"]):
        L.append(f"| {f:g} | {g['sr_ratio'][i]:.3f} | {g['kn_ratio'][i]:.3f} | "
                 f"{g['kt_ratio'][i]:.3f} | {g['kn_cell_ratio'][i]:.3f} | "
                 f"{g['kt_cell_ratio'][i]:.3f} | {g['kn_compliance_diff'][i]:.4f} | "
                 f"{g['kt_compliance_diff'][i]:.4f} |")
    for m in data.get("maps", []):
        L += ["", f"**GW against the converged BEM on {m['name']}** (the BEM extrapolated from "
              f"the map and its companion at {m['companion_ratio']:g} x its pixel, with its "
              "estimated error; ratios GW/BEM)", "",
              "| fn (MPa) | BEM Sr | BEM kt (MPa/mm) | spots | GW/BEM Sr | kn | kt | kn cell | "
              "kt cell |", "|---|---|---|---|---|---|---|---|---|"]
        b, e, g, gc = m["bem"], m["bem_error"], m["gw"], m["gw_cell"]
        for i, f in enumerate(m["fn"]):
            L.append(f"| {f:.3g} | {b['sr'][i]:.4f} ± {_pct(e['sr'][i])} | "
                     f"{b['kt'][i]:.4g} ± {_pct(e['kt'][i])} | {m['spots'][i]:.0f} | "
                     f"{g['sr'][i] / b['sr'][i]:.3f} | {g['kn'][i] / b['kn'][i]:.3f} | "
                     f"{g['kt'][i] / b['kt'][i]:.3f} | {gc['kn'][i] / b['kn'][i]:.3f} | "
                     f"{gc['kt'][i] / b['kt'][i]:.3f} |")
    return "\n".join(L) + "\n"


def ref_sr(data) -> list:
    return data["reference"]["sr"]


if __name__ == "__main__":
    from bench.studies import run_module
    run_module(__file__)
