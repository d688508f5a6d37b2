"""Speed, memory and agreement of the BEM mesoscale against GW, side by side in one run.

    python -m bench.bem [--pixels 1000] [--n-u 201] [--levels 8]
        [--grids 250,354,500,707] [--realizations 2] [--scan-levels 3] [--tol 1e-6]
        [--json bench/out/bem.json]

Sections (each prints a Markdown table; everything goes to the JSON):

* ``lattice``: configs/paper-rz20.yaml's lattice (10^4 caps, Rz 20 um, beta 10 um, E 1.5 MPa,
  nu 0.49, tau 0.4 MPa) as caps on ``--pixels``^2, GW (exact method) and the BEM
  (:func:`meso_macro.meso.bem.run_campaign`) on the same levels and sliding path: Sr, steady
  ft, kn, kt, the mean gap; wall and CPU time of each; the cost of one sliding increment in
  units of the first (cold) normal solve.
* ``scaling``: one level (fn = 0.1 MPa), a cold normal solve and 8 sliding increments on
  grids ``--grids``: time, its exponent in the number of pixels, tracemalloc peak bytes per
  grid point (the calibration of ``grid.BYTES_PER_POINT``).
* ``realizations``: Sr and steady ft of realizations 0..K-1 at the lowest and highest level
  (coarser grid ``--pixels``/2): the relative std across realizations.
* ``scan``: data/topography/plu-1.plu levelled and repaired by ``topography.read_scan``, 3
  levels with the sliding path.
* ``coupling``: one level (fn = 0.1 MPa, ``--pixels``) uncoupled and with the coupled
  normal-tangential solve along the same sliding path: the largest relative differences of
  ft(u) and Sr(u).

The machine is shared: the load average is recorded beside every timing; compare the
columns of one run.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import tracemalloc
from pathlib import Path

import numpy as np

from bench import harness
from meso_macro.config import resolve
from meso_macro.meso import topography
from meso_macro.meso.asperities import AsperityParams
from meso_macro.meso.bem import (BemSurface, initial_state, lattice_map, map_surface,
                                 run_campaign, solve_normal, step)
from meso_macro.meso.nft import run_realization, sliding_points
from meso_macro.meso.surface import heights, lattice_xy

ROOT = Path(__file__).resolve().parents[1]
PLU = ROOT / "data" / "topography" / "plu-1.plu"


def paper_cfg():
    import yaml
    return resolve(yaml.safe_load((ROOT / "configs" / "paper-rz20.yaml").read_text()))


def lattice_surface(cfg, k, pixels):
    s, m = cfg["surface"], cfg["material"]
    z = heights(s["rz"], s["n"], s["seed"], k)
    h, dx = lattice_map(z, lattice_xy(s["n"], s["side"]), s["beta"], s["side"], pixels)
    return z, BemSurface(h, dx, dx, m["E"], m["nu"], m["tau"])


def timed(f, *a, **kw):
    t0, c0 = time.perf_counter(), time.process_time()
    out = f(*a, **kw)
    return out, time.perf_counter() - t0, time.process_time() - c0


def lattice(cfg, pixels, n_u, levels, tol):
    fns = np.asarray(cfg["nft"]["fn"])[:levels]
    u = sliding_points(cfg["nft"]["u_max"], n_u)
    z, surf = lattice_surface(cfg, 0, pixels)
    p = AsperityParams.from_config(cfg)
    gw, t_gw, c_gw = timed(run_realization, z, fns, u, p, "exact")
    ns, t_n, _ = timed(solve_normal, surf, float(fns[0]), tol)
    bem, t_b, c_b = timed(run_campaign, surf, fns, u, tol)
    steps = bem["iterations"].size
    per_step = t_b / steps                   # includes the presses, kn and kt
    rows = []
    for i, f in enumerate(fns):
        rows.append({"fn": float(f), "sr_gw": float(gw["sr"][i, -1]),
                     "sr_bem": float(bem["sr"][i, -1]), "ft_gw": float(gw["ft"][i, -1]),
                     "ft_bem": float(bem["ft"][i, -1]), "kt_gw": float(gw["kt"][i]),
                     "kt_bem": float(bem["kt"][i]), "kn_gw": float(gw["kn"][i]),
                     "kn_bem": float(bem["kn"][i]), "d_gw": float(gw["d"][i]),
                     "d_bem": float(bem["d"][i]), "time_bem_s": float(bem["time"][i])})
    return {"pixels": pixels, "n_u": n_u, "levels": int(fns.size), "tol": tol,
            "t_gw_s": t_gw, "cpu_gw_s": c_gw, "t_bem_s": t_b, "cpu_bem_s": c_b,
            "t_normal_cold_s": t_n, "normal_iterations_cold": ns.iterations,
            "t_per_increment_s": per_step,
            "increment_over_normal": per_step / t_n,
            "increment_over_normal_ffts": float(bem["applies"].mean()) / ns.iterations,
            "increment_over_normal_ffts_max": float(bem["applies"].max()) / ns.iterations,
            "rows": rows,
            "load": os.getloadavg()}


def scaling(cfg, grids, tol):
    out = []
    for px in grids:
        _, surf = lattice_surface(cfg, 0, px)
        tracemalloc.start()
        t0 = time.perf_counter()
        ns = solve_normal(surf, 0.1, tol)
        t_n = time.perf_counter() - t0
        st = initial_state(surf, ns.pressure)
        _, st = step(surf, st, 0.1, 0.0, 0.0, tol)
        t0 = time.perf_counter()
        for u in np.linspace(0, 0.004, 9)[1:]:
            _, st = step(surf, st, 0.1, u, 0.0, tol)
        t_s = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        out.append({"pixels": px, "points": px * px, "t_normal_s": t_n, "t_8_steps_s": t_s,
                    "peak_bytes": peak, "bytes_per_point": peak / (px * px),
                    "load": os.getloadavg()[0]})
    n = np.log([r["points"] for r in out])
    for key in ("t_normal_s", "t_8_steps_s"):
        e = float(np.polyfit(n, np.log([r[key] for r in out]), 1)[0]) if len(out) > 1 else 0
        for r in out:
            r[f"exponent_{key}"] = e
    return out


def realizations(cfg, pixels, K, tol):
    fns = np.asarray(cfg["nft"]["fn"])[[0, -1]]
    u = sliding_points(cfg["nft"]["u_max"], 11)
    sr, ft = [], []
    for k in range(K):
        _, surf = lattice_surface(cfg, k, pixels)
        b = run_campaign(surf, fns, u, tol)
        sr.append(b["sr"][:, -1])
        ft.append(b["ft"][:, -1])
    sr, ft = np.array(sr), np.array(ft)
    return {"pixels": pixels, "K": K, "fn": fns.tolist(), "sr": sr.tolist(), "ft": ft.tolist(),
            "sr_rel_std": (sr.std(0, ddof=1) / sr.mean(0)).tolist() if K > 1 else None,
            "ft_rel_std": (ft.std(0, ddof=1) / ft.mean(0)).tolist() if K > 1 else None}


def scan(levels, n_u, tol):
    s = resolve({"surface": {"source": "file", "file": str(PLU)}})["surface"]
    hm = topography.read_scan(s)
    m = resolve({})["material"]
    surf = map_surface(hm.h, hm.dx, hm.dy, m["E"], m["nu"], m["tau"])
    fns = np.geomspace(1e-3, 1e-1, levels) if levels > 1 else np.array([1e-2])
    u = np.linspace(0, 2e-4, n_u)
    b, t, c = timed(run_campaign, surf, fns, u, tol)
    return {"shape": list(hm.h.shape), "dx": hm.dx, "fn": fns.tolist(),
            "sr": b["sr"][:, -1].tolist(), "ft": b["ft"][:, -1].tolist(), "t_s": t,
            "cpu_s": c, "tol": tol, "load": os.getloadavg()}


def coupling(cfg, pixels, fn, tol, n_u=21):
    """Effect of the normal-tangential coupling on one level's friction test.

    The campaign of one level (press, kn, kt, the sliding path to 4 um) uncoupled and coupled
    (:func:`meso_macro.meso.bem.step` with ``coupled=True``: the pressure's tangential
    displacement and the traction's normal displacement, alternated to a fixed point each
    increment); returns both ``ft(u)``, ``Sr(u)``, their largest relative differences along
    the path and at its end, and the times.
    """
    _, surf = lattice_surface(cfg, 0, pixels)
    u = np.linspace(0, 0.004, n_u)[1:]
    out = {"pixels": pixels, "fn": fn, "tol": tol, "u": u.tolist()}
    for key, c in (("uncoupled", False), ("coupled", True)):
        b, t, _ = timed(run_campaign, surf, [fn], u, tol, coupled=c)
        out[key] = {"ft": b["ft"][0].tolist(), "sr": b["sr"][0].tolist(), "time_s": t}
    ft_u, ft_c = (np.array(out[k]["ft"]) for k in ("uncoupled", "coupled"))
    sr_u, sr_c = (np.array(out[k]["sr"]) for k in ("uncoupled", "coupled"))
    out["max_rel_diff_ft"] = float(np.max(np.abs(ft_c / ft_u - 1)))
    out["max_rel_diff_sr"] = float(np.max(np.abs(sr_c / sr_u - 1)))
    out["end_rel_diff_ft"] = float(ft_c[-1] / ft_u[-1] - 1)
    out["end_rel_diff_sr"] = float(sr_c[-1] / sr_u[-1] - 1)
    out["load"] = os.getloadavg()[0]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pixels", type=int, default=1000)
    ap.add_argument("--n-u", type=int, default=201)
    ap.add_argument("--levels", type=int, default=8)
    ap.add_argument("--grids", default="250,354,500,707")
    ap.add_argument("--realizations", type=int, default=2)
    ap.add_argument("--scan-levels", type=int, default=3)
    ap.add_argument("--tol", type=float, default=1e-6)
    ap.add_argument("--skip", default="", help="comma list of sections to skip")
    ap.add_argument("--json", default=str(harness.OUT / "bem.json"))
    a = ap.parse_args()
    cfg = paper_cfg()
    skip = set(a.skip.split(","))
    res = {}
    if "lattice" not in skip:
        res["lattice"] = lattice(cfg, a.pixels, a.n_u, a.levels, a.tol)
        print(json.dumps({k: v for k, v in res["lattice"].items() if k != "rows"}))
        print("| fn | Sr GW | Sr BEM | ft GW | ft BEM | kt GW | kt BEM | kn GW | kn BEM | "
              "d GW um | d BEM um | BEM s |\n|" + "---|" * 12)
        for r in res["lattice"]["rows"]:
            print(f"| {r['fn']:.3g} | {r['sr_gw']:.4f} | {r['sr_bem']:.4f} | {r['ft_gw']:.4f} |"
                  f" {r['ft_bem']:.4f} | {r['kt_gw']:.1f} | {r['kt_bem']:.1f} | "
                  f"{r['kn_gw']:.1f} | {r['kn_bem']:.1f} | {r['d_gw'] * 1e3:.3f} | "
                  f"{r['d_bem'] * 1e3:.3f} | {r['time_bem_s']:.1f} |", flush=True)
    if "scaling" not in skip:
        res["scaling"] = scaling(cfg, [int(g) for g in a.grids.split(",")], a.tol)
        for r in res["scaling"]:
            print(json.dumps(r), flush=True)
    if "realizations" not in skip:
        res["realizations"] = realizations(cfg, a.pixels // 2, a.realizations, a.tol)
        print(json.dumps(res["realizations"]), flush=True)
    if "coupling" not in skip:
        res["coupling"] = c = coupling(cfg, a.pixels, 0.1, a.tol)
        print(f"coupling at fn 0.1 MPa, {a.pixels}^2: max |rel diff| ft {c['max_rel_diff_ft']:.2e}"
              f", Sr {c['max_rel_diff_sr']:.2e}; at u_max ft {c['end_rel_diff_ft']:+.2e}, Sr "
              f"{c['end_rel_diff_sr']:+.2e}; time coupled/uncoupled "
              f"{c['coupled']['time_s'] / c['uncoupled']['time_s']:.2f}", flush=True)
    if "scan" not in skip:
        res["scan"] = scan(a.scan_levels, max(a.n_u // 10, 5), a.tol)
        print(json.dumps(res["scan"]), flush=True)
    res["machine"] = harness.machine()
    harness.write_json(a.json, res)


if __name__ == "__main__":
    main()
