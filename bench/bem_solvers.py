"""The BEM solvers' cost on the paper lattice, and the plain against the preconditioned face CG.

    python -m bench.bem_solvers [--grids 250,500] [--scan] [--baseline REV]
        [--sections campaign,threads,precond] [--json bench/out/bem_solvers.json]

* ``campaign``: the BEM NFT of configs/paper-rz20-bem.yaml (its levels and
  sliding path) on each grid: per level the pressing solve's iterations (warm from the level
  before), a cold normal solve's iterations at the level, the mean and the largest
  applications of an increment, and the largest over the cold solve (one tangential
  application and one normal iteration are both 4 real FFTs: the increment's cost in normal
  solves).
* ``threads``: that campaign in child processes with ``NUMBA_NUM_THREADS`` and
  ``MMC_BEM_WORKERS`` 1 and 2 (and on ``--baseline`` with 2), alternating: wall and CPU time
  and the largest relative differences of ft and Sr against the 2-thread run.
* ``precond``: the campaign on each grid (and, with ``--scan``, the scan
  data/topography/plu-1.plu at 0.005, 0.01 and 0.05 MPa along configs/measured-plu.yaml's
  path) with the plain and the preconditioned face CG (``TrescaOptions(precondition=False)``
  and the default, passed as ``BemOptions``) one after the other: wall and CPU time,
  applications per level (the preconditioner's included) and the largest increment against
  a cold normal solve of its level, and the largest differences of ft and Sr.
* ``baseline`` (``--baseline REV``: a git revision, or a folder holding another
  ``meso_macro`` and no ``bench``, as ``bench.fem.baseline_source`` takes it): 16 sliding
  increments to 4 um at fn = 0.1 MPa in child processes on that package and on this one,
  alternating: CPU time (best of the warm runs) and applications.

Same-run ratios hold on a loaded machine; the load average is recorded beside each row.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from bench import harness
from bench.bem import PLU, lattice_surface, paper_cfg


def _scan_surface():
    from meso_macro.config import resolve
    from meso_macro.meso import topography
    from meso_macro.meso.bem import map_surface
    s = resolve({"surface": {"source": "file", "file": str(PLU)}})["surface"]
    hm = topography.read_scan(s)
    m = resolve({})["material"]
    return map_surface(hm.h, hm.dx, hm.dy, m["E"], m["nu"], m["tau"])


#: The sliding path of ``baseline``: 16 increments to 4 um along +x.
SLIDE = [(float(u), 0.0) for u in np.linspace(0, 0.004, 17)[1:]]


def _slide(surf, pressure, fn, tol, moves):
    """Press at ``fn`` (warm from ``pressure``), then move the flat through ``moves``
    ((s_x, s_y) pairs, mm); returns (applications per move, ft (n, 2), wall s, CPU s)."""
    from meso_macro.meso.bem import initial_state, step
    st = initial_state(surf, pressure)
    _, st = step(surf, st, fn, 0.0, 0.0, tol)
    applies, ft = [], []
    t0, c0 = time.perf_counter(), time.process_time()
    for sx, sy in moves:
        r, st = step(surf, st, fn, sx, sy, tol)
        applies.append(r.applies)
        ft.append((r.ftx, r.fty))
    return applies, np.array(ft), time.perf_counter() - t0, time.process_time() - c0


def _path_cpu(px, fn, tol) -> dict:
    """CPU time and applications of the 16 sliding increments on the lattice (``--child``:
    with whatever ``meso_macro`` is first on the path); the best of three runs, the first of
    which compiles and warms."""
    from meso_macro.meso.bem import solve_normal
    _, surf = lattice_surface(paper_cfg(), 0, px)
    ns = solve_normal(surf, fn, tol)
    runs = [_slide(surf, ns.pressure, fn, tol, SLIDE) for _ in range(3)]
    return {"cpu_s": min(r[3] for r in runs), "applies": sum(runs[-1][0])}


def _bem_cfg():
    import yaml

    from bench.bem import ROOT
    return yaml.safe_load((ROOT / "configs" / "paper-rz20-bem.yaml").read_text())["nft"]


def _campaign_run(px, tol, options=None) -> dict:
    """The BEM NFT of configs/paper-rz20-bem.yaml on ``px``^2 (after a warm-up increment
    that compiles) with the solvers' ``options`` (a ``BemOptions``; None: the defaults):
    wall and CPU s, ``ft``, ``sr``, ``applies`` (L, n_u), ``normal_iterations`` (L,)
    (``--child-campaign``: with whatever ``meso_macro`` is first on the path)."""
    from meso_macro.meso.bem import initial_state, step
    from meso_macro.meso.nft import sliding_points
    nft = _bem_cfg()
    _, surf = lattice_surface(paper_cfg(), 0, px)
    _, st = step(surf, initial_state(surf), 0.1, 0.0, 0.0, tol)
    step(surf, st, 0.1, 2e-4, 0.0, tol)
    return _timed_campaign(surf, nft["fn"], sliding_points(nft["u_max"], nft["n_u"]), tol,
                           ("fn", "ft", "sr", "applies", "normal_iterations"), options)


def _timed_campaign(surf, fns, u, tol, keys, options=None) -> dict:
    """``run_campaign(surf, fns, u, tol, options=options)``: wall and CPU s, the load, and its
    ``keys`` as lists."""
    from meso_macro.meso.bem import run_campaign
    t0, c0 = time.perf_counter(), time.process_time()
    out = run_campaign(surf, fns, u, tol, options=options)
    return {"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
            "load": os.getloadavg()[0], **{k: np.asarray(out[k]).tolist() for k in keys}}


def _campaign(px, tol) -> dict:
    """Per level of the campaign: the increments' applications against the level's normal
    solves (the pressing one, warm, and a cold one)."""
    from meso_macro.meso.bem import solve_normal
    run = _campaign_run(px, tol)
    _, surf = lattice_surface(paper_cfg(), 0, px)
    levels = []
    for fn, a, warm in zip(run["fn"], run["applies"], run["normal_iterations"]):
        cold = solve_normal(surf, fn, tol).iterations
        inc = a[1:]                                 # the sliding increments (a[0]: u = 0)
        levels.append({"fn": fn, "normal_warm": warm, "normal_cold": cold,
                       "applies_mean": float(np.mean(inc)), "applies_max": int(max(inc)),
                       "max_over_cold": max(inc) / cold, "max_over_warm": max(inc) / warm,
                       "mean_over_cold": float(np.mean(inc)) / cold})
    return {"surface": f"lattice {px}²", "wall_s": run["wall_s"], "cpu_s": run["cpu_s"],
            "load": run["load"], "levels": levels}


def _tresca(precondition: bool):
    """The solvers' options with the face CG preconditioned or plain (the rest default)."""
    from meso_macro.meso.bem.options import BemOptions, TrescaOptions
    return BemOptions(tresca=TrescaOptions(precondition=precondition))


def _scan_run(tol, options=None) -> dict:
    """The scan plu-1 at 0.005, 0.01 and 0.05 MPa along configs/measured-plu.yaml's path (41
    points to 2 um) as one BEM campaign with ``options``: wall and CPU s, ``ft``, ``sr``,
    ``applies`` (L, n_u), ``fn``."""
    from meso_macro.meso.nft import sliding_points
    return _timed_campaign(_scan_surface(), [0.005, 0.01, 0.05], sliding_points(0.002, 41),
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


def _threads(px, tol, tree) -> dict:
    """The campaign in child processes on 1 and 2 threads (and the baseline tree on 2),
    alternating; wall and CPU s of each, ft and Sr against the 2-thread run."""
    import json
    import tempfile
    from pathlib import Path
    import subprocess

    runs = {}
    variants = [("this, 1 thread", None, 1), ("this, 2 threads", None, 2)]
    variants += [("baseline, 2 threads", tree, 2)] if tree else []
    for name, src, n in variants:
        with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as tf:
            path = Path(tf.name)
        subprocess.run(harness.child_argv("bench.bem_solvers", "--child-campaign", px, tol,
                                          path), check=True, cwd=harness.child_cwd(),
                       env=harness.child_env(src, NUMBA_NUM_THREADS=n, MMC_BEM_WORKERS=n))
        runs[name] = json.loads(path.read_text())
        path.unlink()
    ref = runs["this, 2 threads"]
    rows = []
    for name, r in runs.items():
        ft, sr = np.array(r["ft"]), np.array(r["sr"])
        rows.append({"variant": name, "wall_s": r["wall_s"], "cpu_s": r["cpu_s"],
                     "load": r["load"], "applies": int(np.sum(r["applies"])),
                     "ft_rel_diff": float((np.abs(ft - ref["ft"]).max(1)
                                           / np.abs(ref["ft"]).max(1)).max()),
                     "sr_rel_diff": float(np.abs(sr / np.array(ref["sr"]) - 1.0).max())})
    return {"surface": f"lattice {px}²", "rows": rows}


def _baseline(px, fn, tol, tree) -> dict:
    """The sliding path in two child processes, the baseline tree's meso_macro and this one,
    alternating (twice each); best CPU time of each."""
    import json
    import subprocess
    import tempfile
    from pathlib import Path

    out = {"baseline": [], "this": []}
    for _ in range(2):
        for key, src in (("baseline", tree), ("this", None)):
            with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as tf:
                path = Path(tf.name)
            subprocess.run(harness.child_argv("bench.bem_solvers", "--child", px, fn, tol,
                                              path), check=True, cwd=harness.child_cwd(),
                           env=harness.child_env(src))
            out[key].append(json.loads(path.read_text()))
            path.unlink()
    row = {"surface": f"lattice {px}²", "fn": fn, "tree": str(tree)}
    for key, runs in out.items():
        row[key] = {"cpu_s": min(r["cpu_s"] for r in runs), "applies": runs[0]["applies"]}
    row["cpu_ratio"] = row["baseline"]["cpu_s"] / row["this"]["cpu_s"]
    row["load"] = os.getloadavg()[0]
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grids", default="250,500")
    ap.add_argument("--scan", action="store_true", help="add the measured scan plu-1")
    ap.add_argument("--tol", type=float, default=1e-4)
    ap.add_argument("--baseline", metavar="REV",
                    help="a git revision (or a folder with its meso_macro) to compare with")
    ap.add_argument("--json", default=str(harness.OUT / "bem_solvers.json"))
    ap.add_argument("--sections", default="campaign",
                    help="of campaign, threads, precond (the docstring)")
    ap.add_argument("--child", nargs=4, metavar=("PX", "FN", "TOL", "JSON"),
                    help=argparse.SUPPRESS)
    ap.add_argument("--child-campaign", nargs=3, metavar=("PX", "TOL", "JSON"),
                    help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        px, fn, tol, path = a.child
        harness.write_json(path, _path_cpu(int(px), float(fn), float(tol)))
        return
    if a.child_campaign:
        px, tol, path = a.child_campaign
        harness.write_json(path, _campaign_run(int(px), float(tol)))
        return
    cfg = paper_cfg()
    res = {"tol": a.tol, "baseline": [], "campaign": [], "threads": [], "precond": [],
           "machine": harness.machine()}
    sections = a.sections.split(",")
    if "campaign" in sections:
        res["campaign"] = [_campaign(int(px), a.tol) for px in a.grids.split(",")]
    import tempfile

    from bench.fem import baseline_source
    with tempfile.TemporaryDirectory() as tmp:
        src = baseline_source(a.baseline, tmp) if a.baseline else None
        if a.baseline:
            res["baseline"] = [_baseline(int(px), 0.1, a.tol, src)
                               for px in a.grids.split(",")]
        if "threads" in sections:
            res["threads"] = [_threads(int(px), a.tol, src) for px in a.grids.split(",")]
    if "precond" in sections:
        from functools import partial
        for px in a.grids.split(","):
            res["precond"].append(_precond(f"lattice {px}²", partial(_campaign_run, int(px),
                                                                       a.tol),
                                           lattice_surface(cfg, 0, int(px))[1], a.tol))
        if a.scan:
            res["precond"].append(_precond("plu-1 576x768", partial(_scan_run, a.tol),
                                           _scan_surface(), a.tol))
    if res["baseline"]:
        print("\n| sliding path vs --baseline | fn | CPU baseline / this (s) | ratio | "
              "applies baseline / this |\n|---|---|---|---|---|")
        for r in res["baseline"]:
            print(f"| {r['surface']} | {r['fn']:g} | {r['baseline']['cpu_s']:.2f} / "
                  f"{r['this']['cpu_s']:.2f} | {r['cpu_ratio']:.2f} | "
                  f"{r['baseline']['applies']} / {r['this']['applies']} |")
    for c in res["campaign"]:
        print(f"\n| campaign {c['surface']} (wall {c['wall_s']:.0f} s, CPU {c['cpu_s']:.0f} s, "
              f"load {c['load']:.1f}) fn | normal its warm / cold | increment applies mean / "
              "max | max / cold | max / warm |\n|---|---|---|---|---|")
        for lv in c["levels"]:
            print(f"| {lv['fn']:g} | {lv['normal_warm']} / {lv['normal_cold']} | "
                  f"{lv['applies_mean']:.1f} / {lv['applies_max']} | "
                  f"{lv['max_over_cold']:.2f} | {lv['max_over_warm']:.2f} |")
    for c in res["precond"]:
        pl, pc = c["plain"], c["precond"]
        print(f"\n| {c['surface']}: plain / preconditioned CG (wall {pl['wall_s']:.0f} / "
              f"{pc['wall_s']:.0f} s = {c['wall_ratio']:.2f}, CPU {c['cpu_ratio']:.2f}, load "
              f"{pc['load']:.1f}; ft {c['ft_rel_diff']:.1e}, Sr {c['sr_diff']:.1e}) fn | cold "
              "normal its | applies plain / precond | largest increment / cold normal solve "
              "plain / precond |\n|---|---|---|---|")
        for lv in c["levels"]:
            print(f"| {lv['fn']:g} | {lv['normal_cold']} | {lv['plain_applies']} / "
                  f"{lv['precond_applies']} | {lv['plain_max_over_cold']:.2f} / "
                  f"{lv['precond_max_over_cold']:.2f} |")
    for t in res["threads"]:
        print(f"\n| campaign {t['surface']} | wall s | CPU s | load | applies | ft rel diff | "
              "Sr rel diff |\n|---|---|---|---|---|---|---|")
        for r in t["rows"]:
            print(f"| {r['variant']} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['load']:.1f} | "
                  f"{r['applies']} | {r['ft_rel_diff']:.1e} | {r['sr_rel_diff']:.1e} |")
    print(f"\nload average {os.getloadavg()}; JSON: {harness.write_json(a.json, res)}")


if __name__ == "__main__":
    main()
