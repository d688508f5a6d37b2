"""The BEM as the judge of Greenwood-Williamson: GW summit model vs Tamaas on the same map.

    .venv/bin/python bench/gw_vs_bem.py [--quick] [--json bench/out/gw_vs_bem.json]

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

Tamaas is an oracle here, not a dependency of mmc.  Prints a Markdown table (the rows of
docs/accuracy.md) and the Sr up to which GW's contact fraction stays within 25 % of the BEM's.
Timings are single runs on a shared 2-core machine: compare the GW and BEM columns of one run.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from meso_macro.config import resolve
from meso_macro.meso import summits, topography
from meso_macro.meso.asperities import AsperityParams, totals
from meso_macro.meso.normal import solve_d
from meso_macro.meso.surface import surface_from_map

ROOT = Path(__file__).resolve().parents[1]
PLU = Path(__file__).resolve().parents[1] / "data" / "topography" / "plu-1.plu"
E, NU = 1.5, 0.49
#: Polonsky-Keer iterations per load (a quantised scan near full contact may stall: the
#: final error is recorded with each row, and a row above tolerance is marked).
MAX_ITER = 3000
#: GW is called trustworthy while its contact fraction is within AGREE of the BEM's and its
#: mean gap within AGREE_GAP.
AGREE = 0.25
AGREE_GAP = 0.10


def maps(quick: bool):
    """(name, HeightMap) of the three surfaces."""
    n = 256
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
            hm = topography.HeightMap(hm.h[:256, :256], hm.dx, hm.dy, False,
                                      hm.filled[:256, :256], hm.repairs, hm.info)
        out.append((f"plu-1.plu (measured), {hm.h.shape[1]}x{hm.h.shape[0]}", hm))
    return out


def gw(hm, fns):
    """GW on the summits of ``hm``: rows of (Sr, mean gap, time)."""
    t0 = time.perf_counter()
    s = resolve({})["surface"]
    surf = surface_from_map(hm, s, 0, 0)
    cfg = resolve({"material": {"E": E, "nu": NU}})
    p = AsperityParams.for_surface(cfg, surf)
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


def levels(hm):
    """fn levels spanning GW contact fractions of ~0.2 % to ~50 % (MPa)."""
    s = resolve({})["surface"]
    surf = surface_from_map(hm, s, 0, 0)
    p = AsperityParams.for_surface(resolve({"material": {"E": E, "nu": NU}}), surf)
    lo, hi = 1e-7, 10.0
    out = []
    for target in (0.002, 0.01, 0.03, 0.1, 0.2, 0.35, 0.5):
        a, b = lo, hi
        for _ in range(60):
            mid = np.sqrt(a * b)
            a, b = (mid, b) if totals(surf.z, solve_d(surf.z, mid, p), p).sr < target else (a, mid)
        out.append(float(np.sqrt(a * b)))
    return out


def run(quick: bool) -> dict:
    results = []
    for name, hm in maps(quick):
        fns = levels(hm)
        g, tg, n = gw(hm, fns)
        b, tb = bem(hm, fns)
        m0, m2, m4 = summits.profile_moments(hm.h, hm.dx, hm.dy, hm.periodic)
        results.append({"surface": name, "summits": n, "fn": fns, "gw": g, "bem": b,
                        "t_gw_s": tg, "t_bem_s": tb,
                        "nayak_alpha": summits.nayak(m0, m2, m4)["alpha"]})
    return {"results": results}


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


def table(res) -> str:
    lines = ["| surface | fn (MPa) | Sr GW | Sr BEM | Sr GW/BEM | mean gap GW (µm) | "
             "mean gap BEM (µm) | time GW / BEM (s) |", "|---|---|---|---|---|---|---|---|"]
    for r in res["results"]:
        for i, f in enumerate(r["fn"]):
            (sg, dg), (sb, db) = r["gw"][i], r["bem"][i][:2]
            t = f"{r['t_gw_s']:.2f} / {r['t_bem_s']:.1f}" if i == 0 else ""
            if len(r["bem"][i]) > 2 and r["bem"][i][2] > 1e-8:
                t += f" BEM not converged (error {r['bem'][i][2]:.1g})"
            lines.append(f"| {r['surface'] if i == 0 else ''} | {f:.3g} | {sg:.4f} | {sb:.4f} | "
                         f"{sg / sb if sb else float('inf'):.2f} | {dg * 1e3:.4g} | "
                         f"{db * 1e3:.4g} | {t} |")
    lines.append("")
    for r in res["results"]:
        lines.append(f"- {r['surface']} ({r['summits']} summits, Nayak alpha "
                     f"{r['nayak_alpha']:.3g}): GW's contact fraction within "
                     f"{100 * AGREE:.0f} % of the BEM's up to Sr = {trust_limit(r, 0, AGREE):.3g},"
                     f" its mean gap within {100 * AGREE_GAP:.0f} % up to Sr = "
                     f"{trust_limit(r, 1, AGREE_GAP):.3g} (Sr of the BEM)")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 256^2 crop of the scan")
    ap.add_argument("--json", default=str(ROOT / "bench" / "out" / "gw_vs_bem.json"))
    a = ap.parse_args()
    res = run(a.quick)
    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
    Path(a.json).write_text(json.dumps(res, indent=1))
    print(table(res))


if __name__ == "__main__":
    main()
