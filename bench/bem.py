"""Cost of the BEM mesoscale against pixels, and the normal-tangential coupling, in one run.

    python -m bench.bem [--pixels 1000] [--grids 250,354,500,707] [--tol 1e-6]
        [--skip scaling,coupling] [--json bench/out/bem.json]

Sections on configs/paper-rz20.yaml's lattice (10^4 caps, Rz 20 um, beta 10 um, E 1.5 MPa,
nu 0.49, tau 0.4 MPa) rendered as caps on a grid (each prints its rows; everything goes to
the JSON):

* ``scaling``: one level (fn = 0.1 MPa), a cold normal solve and 8 sliding increments on
  grids ``--grids``: time, its exponent in the number of pixels, tracemalloc peak bytes per
  grid point (the calibration of ``grid.BYTES_PER_POINT``).
* ``coupling``: one level (fn = 0.1 MPa, ``--pixels``) uncoupled and with the coupled
  normal-tangential solve along the same sliding path: the largest relative differences of
  ft(u) and Sr(u).

The module also gives bench/bem_solvers.py its surfaces (the lattice, the scan
data/topography/plu-1.plu).  The machine is shared: the load average is recorded beside every
timing; compare the columns of one run.
"""

from __future__ import annotations

import json
import os
import time
import tracemalloc

import numpy as np

from bench import harness
from meso_macro.config import resolve
from meso_macro.meso import topography
from meso_macro.meso.bem import (BemSurface, initial_state, lattice_map, map_surface,
                                 run_campaign, solve_normal, step)
from meso_macro.meso.surface import heights, lattice_xy

ROOT = harness.ROOT
PLU = ROOT / "data" / "topography" / "plu-1.plu"


def paper_cfg():
    import yaml
    return resolve(yaml.safe_load((ROOT / "configs" / "paper-rz20.yaml").read_text()))


def lattice_surface(cfg, k, pixels):
    s, m = cfg["surface"], cfg["material"]
    z = heights(s["rz"], s["n"], s["seed"], k)
    h, dx = lattice_map(z, lattice_xy(s["n"], s["side"]), s["beta"], s["side"], pixels)
    return z, BemSurface(h, dx, dx, m["E"], m["nu"], m["tau"])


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


def scan_surface():
    """The scan plu-1 levelled and repaired by ``topography.read_scan`` and its BEM surface
    (the default material): ``(HeightMap, BemSurface)``."""
    hm = topography.read_scan(resolve({"surface": {"source": "file", "file": str(PLU)}})["surface"])
    m = resolve({})["material"]
    return hm, map_surface(hm.h, hm.dx, hm.dy, m["E"], m["nu"], m["tau"])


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
        t0 = time.perf_counter()
        b = run_campaign(surf, [fn], u, tol, coupled=c)
        out[key] = {"ft": b["ft"][0].tolist(), "sr": b["sr"][0].tolist(),
                    "time_s": time.perf_counter() - t0}
    ft_u, ft_c = (np.array(out[k]["ft"]) for k in ("uncoupled", "coupled"))
    sr_u, sr_c = (np.array(out[k]["sr"]) for k in ("uncoupled", "coupled"))
    out["max_rel_diff_ft"] = float(np.max(np.abs(ft_c / ft_u - 1)))
    out["max_rel_diff_sr"] = float(np.max(np.abs(sr_c / sr_u - 1)))
    out["end_rel_diff_ft"] = float(ft_c[-1] / ft_u[-1] - 1)
    out["end_rel_diff_sr"] = float(sr_c[-1] / sr_u[-1] - 1)
    out["load"] = os.getloadavg()[0]
    return out


def main():
    ap = harness.parser(__doc__, "bem", pixels=1000, grids="250,354,500,707", tol=1e-6)
    ap.add_argument("--skip", default="", help="comma list of sections to skip")
    a = ap.parse_args()
    cfg = paper_cfg()
    skip = set(a.skip.split(","))
    res = {}
    if "scaling" not in skip:
        res["scaling"] = scaling(cfg, [int(g) for g in a.grids.split(",")], a.tol)
        for r in res["scaling"]:
            print(json.dumps(r), flush=True)
    if "coupling" not in skip:
        res["coupling"] = c = coupling(cfg, a.pixels, 0.1, a.tol)
        print(f"coupling at fn 0.1 MPa, {a.pixels}^2: max |rel diff| ft {c['max_rel_diff_ft']:.2e}"
              f", Sr {c['max_rel_diff_sr']:.2e}; at u_max ft {c['end_rel_diff_ft']:+.2e}, Sr "
              f"{c['end_rel_diff_sr']:+.2e}; time coupled/uncoupled "
              f"{c['coupled']['time_s'] / c['uncoupled']['time_s']:.2f}", flush=True)
    res["machine"] = harness.machine()
    harness.write_json(a.json, res)


if __name__ == "__main__":
    main()
