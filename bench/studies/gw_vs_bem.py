"""The BEM as the judge of Greenwood-Williamson: GW summit model vs Tamaas on the same map.

    python -m bench.studies.gw_vs_bem [--quick]     # writes bench/results/gw_vs_bem.json

For each surface (two synthetic self-affine maps of 256^2 pixels and the measured scan
plu-1.plu, 768 x 576, whole or a 256^2 crop with --quick) and each normal stress fn, on the
SAME levelled height map:

* GW (this tool's mesoscale model): the strict 8-neighbour summits with their own radii
  beta_i (meso_macro.meso.summits), d solved for fn (meso_macro.meso.normal.solve_d), the
  real-contact fraction Sr = pi sum beta_i delta_i / Aa and the mean gap = d (the distance of
  the flat from the mean plane of the heights: GW has no bulk deformation);
* BEM: Tamaas ``PolonskyKeerRey`` (elastic half-space, E* = E/(1-nu^2), periodic FFT
  influence, tolerance 1e-10) pressed to the mean pressure fn on the map itself; the contact
  fraction is the share of pixels carrying pressure, the mean gap mean(u - h) over the map.

Tamaas is an oracle here, not a dependency of mmc.  Timings are single runs: compare the GW
and BEM columns of one run.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from meso_macro.config import resolve
from meso_macro.meso import summits, topography
from meso_macro.meso.asperities import AsperityParams, totals
from meso_macro.meso.normal import solve_d
from meso_macro.meso.surface import surface_from_map

ROOT = Path(__file__).resolve().parents[2]
PLU = ROOT / "data" / "topography" / "plu-1.plu"
E, NU = 1.5, 0.49
#: Polonsky-Keer iterations per load (a quantised scan near full contact may stall: the
#: final error is recorded with each row, and a row above tolerance is marked).
MAX_ITER = 3000
#: GW is called trustworthy while its contact fraction is within AGREE of the BEM's and its
#: mean gap within AGREE_GAP.
TITLE = "## Mesoscale model: Greenwood–Williamson against the BEM"
#: The GW contact fractions the load levels aim at.
SR_TARGETS = (0.002, 0.01, 0.03, 0.1, 0.2, 0.35, 0.5)
#: Side of the synthetic maps and of the scan's crop with ``quick`` (pixels).
N_PX = 256
AGREE = 0.25
AGREE_GAP = 0.10


def maps(quick: bool):
    """(name, HeightMap) of the three surfaces."""
    n = N_PX
    out = []
    for name, hurst, cut in (("self-affine H=0.8, cutoff 8 px", 0.8, 8),
                             ("self-affine H=0.5, cutoff 16 px", 0.5, 16)):
        s = resolve({"surface": {"source": "self_affine", "n": n, "side": 1.0, "rz": 0.012,
                                 "hurst": hurst, "short_cutoff": cut / n}})["surface"]
        out.append((f"{name}, {n}^2", topography.synthesize(s, 0, 0)))
    if PLU.is_file():
        s = resolve({"surface": {"source": "file", "file": str(PLU)}})["surface"]
        hm = topography.read_scan(s)
        if quick:
            hm = topography.HeightMap(hm.h[:n, :n], hm.dx, hm.dy, False,
                                      hm.filled[:n, :n], hm.repairs, hm.info)
        out.append((f"plu-1.plu (measured), {hm.h.shape[1]}x{hm.h.shape[0]}", hm))
    return out


def gw_surface(hm):
    """The summits of ``hm`` (:func:`surface_from_map`) and their asperity parameters."""
    surf = surface_from_map(hm, resolve({})["surface"], 0, 0)
    return surf, AsperityParams.for_surface(resolve({"material": {"E": E, "nu": NU}}), surf)


def gw(hm, fns):
    """GW on the summits of ``hm``: rows of (Sr, mean gap, time)."""
    t0 = time.perf_counter()
    surf, p = gw_surface(hm)
    rows = []
    for f in fns:
        d = solve_d(surf.z, f, p)
        rows.append((totals(surf.z, d, p).sr, d))
    return rows, time.perf_counter() - t0, surf.z.size


def bem(hm, fns, tol=1e-10):
    """Tamaas PolonskyKeerRey on ``hm``: rows of (contact fraction, mean gap), time."""
    import tamaas as tm

    tm.set_log_level(tm.LogLevel.error)
    ny, nx = hm.h.shape
    lx, ly = hm.sizes
    m = tm.ModelFactory.createModel(tm.model_type.basic_2d, [ly, lx], [ny, nx])
    m.E, m.nu = E, NU
    h = np.ascontiguousarray(hm.h - hm.h.max())
    solver = tm.PolonskyKeerRey(m, h, tol)
    solver.max_iter = MAX_ITER
    rows = []
    t0 = time.perf_counter()
    for f in fns:
        err = float(solver.solve(float(f)))
        p = np.array(m.traction)
        u = np.array(m.displacement)
        rows.append((float((p > 0).mean()), float(np.mean(u - h)), err))
        print(f"  BEM fn = {f:.3g} MPa: contact fraction {rows[-1][0]:.4f}, error {err:.2g} "
              f"({time.perf_counter() - t0:.1f} s)", file=sys.stderr, flush=True)
    return rows, time.perf_counter() - t0


def fn_for_sr(surf, p, targets=SR_TARGETS) -> list:
    """fn (MPa) at which GW's Sr is each of ``targets`` (bisection in log fn): by default
    levels spanning GW contact fractions of ~0.2 % to ~50 %."""
    out = []
    for target in targets:
        a, b = 1e-7, 10.0
        for _ in range(60):
            mid = np.sqrt(a * b)
            a, b = (mid, b) if totals(surf.z, solve_d(surf.z, mid, p), p).sr < target else (a, mid)
        out.append(float(np.sqrt(a * b)))
    return out


def run(quick: bool = False) -> dict:
    """GW and the BEM on every surface at every level (``quick``: a crop of the scan)."""
    import tamaas as tm

    results = []
    for name, hm in maps(quick):
        fns = fn_for_sr(*gw_surface(hm))
        g, tg, n = gw(hm, fns)
        b, tb = bem(hm, fns)
        m0, m2, m4 = summits.profile_moments(hm.h, hm.dx, hm.dy, hm.periodic)
        results.append({"surface": name, "summits": n, "fn": fns, "gw": g, "bem": b,
                        "t_gw_s": tg, "t_bem_s": tb,
                        "nayak_alpha": summits.nayak(m0, m2, m4)["alpha"]})
    return {"results": results, "tamaas": tm.__version__, "E": E, "nu": NU, "tol": 1e-10,
            "max_iter": MAX_ITER, "agree": AGREE, "agree_gap": AGREE_GAP,
            "sr_targets": list(SR_TARGETS), "quick": quick}


def trust_limit(r, which: int, tol: float) -> float:
    """Largest BEM contact fraction up to which GW's quantity ``which`` (0: contact fraction,
    1: mean gap) stays within ``tol`` of the BEM's, level by level from the lowest."""
    ok = 0.0
    for g, b in zip(r["gw"], r["bem"]):
        if b[which] > 0 and abs(g[which] / b[which] - 1) <= tol:
            ok = b[0]
        else:
            break
    return ok


def _rng(vals, fmt="{:.2f}"):
    vals = [v for v in vals if np.isfinite(v)]
    if not vals:
        return "–"
    lo, hi = min(vals), max(vals)
    return fmt.format(lo) if fmt.format(lo) == fmt.format(hi) else \
        f"{fmt.format(lo)}–{fmt.format(hi)}"


def _table(results, tol, max_iter):
    lines = ["| surface | fn (MPa) | Sr GW | Sr BEM | Sr GW/BEM | mean gap GW (µm) | "
             "mean gap BEM (µm) | time GW / BEM (s) |", "|---|---|---|---|---|---|---|---|"]
    for r in results:
        for i, f in enumerate(r["fn"]):
            (sg, dg), (sb, db) = r["gw"][i], r["bem"][i][:2]
            t = f"{r['t_gw_s']:.2f} / {r['t_bem_s']:.1f}" if i == 0 else ""
            if len(r["bem"][i]) > 2 and r["bem"][i][2] > tol:
                t += (f" BEM stopped at the {max_iter}-iteration cap (error "
                      f"{r['bem'][i][2]:.2g})")
            lines.append(f"| {r['surface'] if i == 0 else ''} | {f:.3g} | {sg:.4f} | {sb:.4f} | "
                         f"{sg / sb if sb else float('inf'):.2f} | {dg * 1e3:.4g} | "
                         f"{db * 1e3:.4g} | {t} |")
    return "\n".join(lines) + "\n"


def _ratios(r, lo=0.0, hi=np.inf):
    """Sr GW/BEM at the levels whose GW Sr is in [lo, hi]."""
    eps = 1e-6                                # the levels hit their Sr targets to ~1e-9
    return [g[0] / b[0] for g, b in zip(r["gw"], r["bem"])
            if lo * (1 - eps) <= g[0] <= hi * (1 + eps) and b[0] > 0]


def render(data: dict) -> str:
    """The section: per surface and level GW against the BEM, GW's trust limits and the
    ranges of the ratios, all from the data."""
    res = data["results"]
    E_star = data["E"] / (1 - data["nu"] ** 2)
    synth = [r for r in res if "measured" not in r["surface"]]
    meas = [r for r in res if "measured" in r["surface"]]
    srt = data["sr_targets"]
    L = [TITLE, "",
         "GW treats every summit as an independent Hertz asperity; the real surface is one "
         "elastic body whose contacts interact. The boundary-element solution (Tamaas "
         f"{data['tamaas']} `PolonskyKeerRey`, periodic elastic half-space, E* = E/(1−ν²) = "
         f"{E_star:.3g} MPa, tolerance {data['tol']:g}) on the **same levelled map** is the "
         "reference: this is the error of the mesoscale model itself, which no numerical knob "
         "removes. GW: the strict 8-neighbour summits with their own βᵢ, d solved for fn, "
         "Sr = π Σ βᵢ δᵢ / Aa, mean gap = d (the flat's distance from the mean plane; GW has "
         "no bulk deformation). BEM: contact fraction = the share of pixels carrying pressure, "
         "mean gap = mean(u − h). The levels put GW's Sr at "
         + ", ".join(f"{v:g}" for v in srt) + ". Times are for all levels of a surface"
         + (" (`--quick`: a crop of the scan)" if data.get("quick") else "") + ".", "",
         _table(res, data["tol"], data["max_iter"])]
    for r in res:
        L.append(f"- {r['surface']} ({r['summits']} summits, Nayak α {r['nayak_alpha']:.3g}): "
                 f"GW's contact fraction within {100 * data['agree']:.0f} % of the BEM's up to "
                 f"Sr = {trust_limit(r, 0, data['agree']):.3g}, its mean gap within "
                 f"{100 * data['agree_gap']:.0f} % up to Sr = "
                 f"{trust_limit(r, 1, data['agree_gap']):.3g} (Sr of the BEM)")
    L.append("")
    lo_sr, hi_sr = srt[1], srt[3]
    light = [x for r in synth for x in _ratios(r, hi=lo_sr)]
    heavy = [x for r in synth for x in _ratios(r, lo=hi_sr)]
    neg = [next((g[0] for g in r["gw"] if g[1] < 0), None) for r in synth]
    L.append("Reading the rows:")
    L.append("")
    if synth:
        L.append(f"- Synthetic maps, GW Sr ≤ {lo_sr:g}: GW's contact fraction is {_rng(light)} × "
                 f"the BEM's; GW Sr ≥ {hi_sr:g}: {_rng(heavy)} × (neighbouring asperities merge "
                 "into patches that GW cannot represent).")
        if any(v is not None for v in neg):
            bem_pos = all(b[1] > 0 for r in synth for g, b in zip(r["gw"], r["bem"]) if g[1] < 0)
            L.append("- GW's mean gap d turns negative (the flat below the mean plane) from GW "
                     "Sr = " + ", ".join(f"{v:g}" for v in neg if v is not None)
                     + " on the synthetic maps"
                     + (", where the BEM's gap stays positive: GW's load–separation law "
                        "means nothing there." if bem_pos else "."))
    for r in meas:
        L.append(f"- {r['surface']}: GW's contact fraction is {_rng(_ratios(r))} × the BEM's "
                 "over all levels.")
    if synth:
        lim = min(min(trust_limit(r, 0, data["agree"]), trust_limit(r, 1, data["agree_gap"]))
                  for r in synth)
        above = [g[0] / b[0] for r in synth for g, b in zip(r["gw"], r["bem"]) if b[0] > lim]
        L += ["", f"Verdict: on the synthetic maps GW's contact fraction and mean gap are "
              f"within {100 * data['agree']:.0f} % and {100 * data['agree_gap']:.0f} % of the "
              f"BEM's up to a BEM contact fraction of {lim:.3g} on every map"
              + (f"; above it GW's contact fraction is {_rng(above)} × the BEM's"
                 if above else "") + "."]
    L.append("")
    return "\n".join(L)


if __name__ == "__main__":
    from bench.studies import run_module
    run_module(__file__)
