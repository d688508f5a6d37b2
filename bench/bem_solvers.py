"""The BEM solvers on 1 and 2 threads, and the plain against the preconditioned face CG.

    python -m bench.bem_solvers [--grids 250,500] [--scan] [--sections precond,threads]
        [--json bench/out/bem_solvers.json]

Both sections run the BEM NFT of configs/paper-rz20-bem.yaml (its levels and sliding path,
after a warm-up increment that compiles) on the paper lattice at each grid:

* ``precond`` (the default): the campaign on each grid (and, with ``--scan``, the scan
  data/topography/plu-1.plu at 0.005, 0.01 and 0.05 MPa along configs/measured-plu.yaml's
  path) with the plain and the preconditioned face CG (``TrescaOptions(precondition=False)``
  and the default, passed as ``BemOptions``) one after the other: wall and CPU time,
  applications per level (the preconditioner's included) and the largest increment against
  a cold normal solve of its level (one tangential application and one normal iteration are
  both 4 real FFTs: the increment's cost in normal solves), and the largest differences of ft
  and Sr.
* ``threads``: the campaign in child processes with ``NUMBA_NUM_THREADS`` and
  ``MMC_BEM_WORKERS`` 1 and 2, alternating: wall and CPU time and the largest relative
  differences of ft and Sr against the 2-thread run.

Same-run ratios hold on a loaded machine; the load average is recorded beside each row.
"""

from __future__ import annotations

import argparse
import os
import time
from functools import partial

import numpy as np

from bench import harness
from bench.bem import lattice_surface, paper_cfg, scan_surface
from bench.studies._format import table


def _bem_cfg():
    import yaml
    return yaml.safe_load((harness.ROOT / "configs" / "paper-rz20-bem.yaml").read_text())["nft"]


def _campaign_run(px, tol, options=None) -> dict:
    """The BEM NFT of configs/paper-rz20-bem.yaml on ``px``^2 (after a warm-up increment
    that compiles) with the solvers' ``options`` (a ``BemOptions``; None: the defaults):
    wall and CPU s, ``ft``, ``sr``, ``applies`` (L, n_u) (``--child-campaign``: in a child
    process)."""
    from meso_macro.meso.bem import initial_state, step
    from meso_macro.meso.nft import sliding_points
    nft = _bem_cfg()
    _, surf = lattice_surface(paper_cfg(), 0, px)
    _, st = step(surf, initial_state(surf), 0.1, 0.0, 0.0, tol)
    step(surf, st, 0.1, 2e-4, 0.0, tol)
    return _timed_campaign(surf, nft["fn"], sliding_points(nft["u_max"], nft["n_u"]), tol,
                           ("fn", "ft", "sr", "applies"), options)


def _timed_campaign(surf, fns, u, tol, keys, options=None) -> dict:
    """``run_campaign(surf, fns, u, tol, options=options)``: wall and CPU s, the load, and its
    ``keys`` as lists."""
    from meso_macro.meso.bem import run_campaign
    t0, c0 = time.perf_counter(), time.process_time()
    out = run_campaign(surf, fns, u, tol, options=options)
    return {"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
            "load": os.getloadavg()[0], **{k: np.asarray(out[k]).tolist() for k in keys}}


def _tresca(precondition: bool):
    """The solvers' options with the face CG preconditioned or plain (the rest default)."""
    from meso_macro.meso.bem.options import BemOptions, TrescaOptions
    return BemOptions(tresca=TrescaOptions(precondition=precondition))


def _scan_run(tol, options=None) -> dict:
    """The scan plu-1 at 0.005, 0.01 and 0.05 MPa along configs/measured-plu.yaml's path (41
    points to 2 um) as one BEM campaign with ``options``: wall and CPU s, ``ft``, ``sr``,
    ``applies`` (L, n_u), ``fn``."""
    from meso_macro.meso.nft import sliding_points
    return _timed_campaign(scan_surface()[1], [0.005, 0.01, 0.05], sliding_points(0.002, 41),
                           tol, ("fn", "ft", "sr", "applies"), options)


def _precond(label, run, surf, tol) -> dict:
    """A campaign (``run(options)``) with the plain and the preconditioned face CG, one after
    the other in this process: wall, CPU, applications per level (total and largest increment,
    the preconditioner's included) against a cold normal solve of the level, and the
    largest differences of ft (relative) and Sr."""
    from meso_macro.meso.bem import solve_normal
    out = {"surface": label}
    for key, flag in (("plain", False), ("precond", True)):
        out[key] = run(_tresca(flag))
    cold = [solve_normal(surf, fn, tol).iterations for fn in out["plain"]["fn"]]
    out["levels"] = [{"fn": fn, "normal_cold": c,
                      **{f"{k}_applies": int(sum(out[k]["applies"][i])) for k in
                         ("plain", "precond")},
                      **{f"{k}_max_over_cold": max(out[k]["applies"][i][1:]) / c for k in
                         ("plain", "precond")}}
                     for i, (fn, c) in enumerate(zip(out["plain"]["fn"], cold))]
    a, b = np.array(out["plain"]["ft"]), np.array(out["precond"]["ft"])
    out["ft_rel_diff"] = float(np.max(np.abs(b - a) / np.maximum(np.abs(a), 1e-12)))
    out["sr_diff"] = float(np.max(np.abs(np.array(out["plain"]["sr"])
                                         - np.array(out["precond"]["sr"]))))
    out["wall_ratio"] = out["plain"]["wall_s"] / out["precond"]["wall_s"]
    out["cpu_ratio"] = out["plain"]["cpu_s"] / out["precond"]["cpu_s"]
    return out


def _threads(px, tol) -> dict:
    """The campaign in child processes on 1 and 2 threads, alternating; wall and CPU s of
    each, ft and Sr against the 2-thread run."""
    runs = {f"{n} thread{'s' * (n > 1)}": harness.child_json(
        "bench.bem_solvers", "--child-campaign", px, tol, NUMBA_NUM_THREADS=n, MMC_BEM_WORKERS=n)
        for n in (1, 2)}
    ref = runs["2 threads"]
    rows = []
    for name, r in runs.items():
        ft, sr = np.array(r["ft"]), np.array(r["sr"])
        rows.append({"variant": name, "wall_s": r["wall_s"], "cpu_s": r["cpu_s"],
                     "load": r["load"], "applies": int(np.sum(r["applies"])),
                     "ft_rel_diff": float((np.abs(ft - ref["ft"]).max(1)
                                           / np.abs(ref["ft"]).max(1)).max()),
                     "sr_rel_diff": float(np.abs(sr / np.array(ref["sr"]) - 1.0).max())})
    return {"surface": f"lattice {px}²", "rows": rows}


def _print(title, header, rows):
    print("\n" + table([title] + header, rows).rstrip("\n"))


def main():
    ap = harness.parser(__doc__, "bem_solvers", grids="250,500", tol=1e-4)
    ap.add_argument("--scan", action="store_true", help="add the measured scan plu-1")
    ap.add_argument("--sections", default="precond", help="of precond, threads (the docstring)")
    ap.add_argument("--child-campaign", nargs=3, metavar=("PX", "TOL", "JSON"),
                    help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child_campaign:
        px, tol, path = a.child_campaign
        harness.write_json(path, _campaign_run(int(px), float(tol)))
        return
    cfg = paper_cfg()
    grids = [int(px) for px in a.grids.split(",")]
    res = {"tol": a.tol, "threads": [], "precond": [], "machine": harness.machine()}
    sections = a.sections.split(",")
    if "threads" in sections:
        res["threads"] = [_threads(px, a.tol) for px in grids]
    if "precond" in sections:
        for px in grids:
            res["precond"].append(_precond(f"lattice {px}²", partial(_campaign_run, px, a.tol),
                                           lattice_surface(cfg, 0, px)[1], a.tol))
        if a.scan:
            res["precond"].append(_precond("plu-1 576x768", partial(_scan_run, a.tol),
                                           scan_surface()[1], a.tol))
    for c in res["precond"]:
        pl, pc = c["plain"], c["precond"]
        _print(f"{c['surface']}: plain / preconditioned CG (wall {pl['wall_s']:.0f} / "
               f"{pc['wall_s']:.0f} s = {c['wall_ratio']:.2f}, CPU {c['cpu_ratio']:.2f}, load "
               f"{pc['load']:.1f}; ft {c['ft_rel_diff']:.1e}, Sr {c['sr_diff']:.1e}) fn",
               ["cold normal its", "applies plain / precond",
                "largest increment / cold normal solve plain / precond"],
               [[f"{lv['fn']:g}", lv["normal_cold"],
                 f"{lv['plain_applies']} / {lv['precond_applies']}",
                 f"{lv['plain_max_over_cold']:.2f} / {lv['precond_max_over_cold']:.2f}"]
                for lv in c["levels"]])
    for t in res["threads"]:
        _print(f"campaign {t['surface']}", ["wall s", "CPU s", "load", "applies",
                                            "ft rel diff", "Sr rel diff"],
               [[r["variant"], f"{r['wall_s']:.1f}", f"{r['cpu_s']:.1f}", f"{r['load']:.1f}",
                 r["applies"], f"{r['ft_rel_diff']:.1e}", f"{r['sr_rel_diff']:.1e}"]
                for r in t["rows"]])
    print(f"\nload average {os.getloadavg()}; JSON: {harness.write_json(a.json, res)}")


if __name__ == "__main__":
    main()
