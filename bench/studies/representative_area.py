"""Representative-area study: how large may the mesoscale patch be?  Not a test.

    python -m bench.studies.representative_area   # writes bench/results/representative_area.json

Scene: the paper scene (Rz 20 um) at press 0.45 mm, ``fem-rz20-p0.45.h5`` and ``nft-rz20.h5``
in ``$MMC_BENCH_PAPER_DIR`` (default ``results/paper``; ``make results/paper/fem-rz20-p0.45.h5``
makes them), points (i)-(iii) at x = 0, 1.0,
1.8 mm as the Makefile's ``loc-...-points`` rule.  For each patch side L = 0.25, 0.5, 1, 2 mm
a surface of side L at the paper's density (spacing 0.01 mm: n = L / 0.01, same seed,
realization 0) is localized

* ``point`` (uniform, the paper): the nearest node's fn(t), u(t) drive every asperity;
* ``patch`` (gradient-resolving): the L x L patch centred on that node, every asperity
  driven by the FE fields interpolated at its position, one separation per cell of ~100
  asperities (``localize.cell`` null: h = 0.1 mm).

At the characteristic times A, B, C (of the L = 1 mm point run) it reports the difference
of the mean real contact ratio, ``(Sr_patch - Sr_point) / Sr_point``, and of the mean friction
stress, ``(ft_patch - ft_point) / |ft_point(C)|`` (x components; at A the friction stress is
near zero, so its steady value is the scale), and recommends per point the largest L for which
both stay within 1 % at A, B and C.  Then the cell size: the patch at (ii), L = 1 mm, for
h = 0.5 .. 0.025 mm against one asperity per cell (h = 0.01 mm, ``d_i = D(fn_i)``), with the
observed order; and the zone's force against the FE force for h = 0.3, 0.1, 0.05 mm.

``quick``: the same (the study takes about as long as one FE stage of the paper scene).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from bench import harness
from bench.studies._format import table
from meso_macro.artifacts import artifact_config
from meso_macro.localization.cells import place_patch, place_zone
from meso_macro.localization.history import characteristic_times, drive_node, nearest_node
from meso_macro.localization.zone import drive_cells, tile_relation
from meso_macro.meso.asperities import AsperityParams
from meso_macro.meso.surface import Surface, heights

POINTS = {"i": (0.0, 0.0), "ii": (1.0, 0.0), "iii": (1.8, 0.0)}
SIDES = (0.25, 0.5, 1.0, 2.0)
CELLS = (0.5, 0.25, 0.1, 0.05, 0.025)
ZONE_CELLS = (0.3, 0.1, 0.05)
TOL = 0.01
LABELS = ("A", "B", "C")
TITLE = HEADING = "## Representative area (`localize.mode: patch`) and the cell size"
#: Press of the paper run the study reads (mm), its file name's ``p0.45``.
PRESS = 0.45
#: Patch side of the cell study, and the side whose point run gives A, B, C (mm).
CELL_L = TIMES_L = 1.0
#: The one-asperity-per-cell reference of the cell study (mm).
CELL_REF = 0.01
#: The cell side ``localize.cell: null`` means at the paper's density (mm).
DEFAULT_CELL = 0.1


def load(d):
    """FE arrays of fem-rz20-p0.45.h5 and the surface/material config of nft-rz20.h5."""
    import h5py

    with h5py.File(d / f"fem-rz20-p{PRESS:g}.h5") as f:
        h = {k: f[k][()] for k in ("time", "plate_x", "force")}
        h.update(fn=f["contact/fn"][()], u=f["contact/u"][()])
        for k in ("nodes", "cells", "contact_nodes"):
            h[k] = f[f"mesh/{k}"][()]
        h["half"] = bool(artifact_config(f)["fem"]["half"])
    with h5py.File(d / "nft-rz20.h5") as f:
        cfg = artifact_config(f)
    return h, cfg


def surface_of(cfg, side):
    """The paper surface's density on a side ``side`` (mm): n = side / spacing."""
    s = cfg["surface"]
    n = int(round(side * s["n"] / s["side"]))
    return Surface(heights(s["rz"], n, s["seed"], 0), n, float(side), int(s["seed"]), 0)


def params_of(cfg, side):
    m, s = cfg["material"], cfg["surface"]
    return AsperityParams.from_material(m["E"], m["nu"], s["beta"], m["tau"], side)


def point_run(h, cfg, side, j):
    surf = surface_of(cfg, side)
    idx = np.arange(h["time"].size)
    ft, sr, _ = drive_node(surf, params_of(cfg, side), h["fn"][:, j], h["u"][:, j], idx)
    return sr, ft


def patch_run(h, cfg, side, centre, cell, steps):
    surf = surface_of(cfg, side)
    p = params_of(cfg, side)
    beta = float(cfg["surface"]["beta"])
    pl = place_patch(h, surf, beta, centre, cell, h["half"])
    tile = tile_relation(surf, beta, p, h["fn"].max())
    res = drive_cells(pl, tile, h["fn"], h["u"], p, steps, exact=True)
    return res.totals[:, 3] / surf.area, res.totals[:, :2] / surf.area, pl


def area_study(h, cfg):
    rows = []
    for name, xy in POINTS.items():
        j, _ = nearest_node(h, xy, name)
        centre = h["nodes"][h["contact_nodes"][j], :2]
        sr1, ft1 = point_run(h, cfg, TIMES_L, j)
        abc, _ = characteristic_times(h["time"], h["plate_x"], np.linalg.norm(ft1, axis=1))
        for L in SIDES:
            t0 = time.perf_counter()
            sr_pt, ft_pt = point_run(h, cfg, L, j)
            sr_pa, ft_pa, pl = patch_run(h, cfg, L, centre, None, list(abc))
            scale = abs(ft_pt[abc[2], 0])
            dsr = [(sr_pa[i] - sr_pt[i]) / sr_pt[i] for i in abc]
            dft = [(ft_pa[i, 0] - ft_pt[i, 0]) / scale for i in abc]
            rows.append({"point": name, "x_node": float(centre[0]), "L": L, "n": pl.n,
                         "cells": pl.n_cells, "sr_point": [float(sr_pt[i]) for i in abc],
                         "sr_patch": [float(sr_pa[i]) for i in abc], "dsr": dsr, "dft": dft,
                         "time_s": time.perf_counter() - t0})
            print(f"{name} L={L}: dSr {np.round(np.array(dsr) * 100, 3)} %, dft "
                  f"{np.round(np.array(dft) * 100, 3)} %", flush=True)
    return rows


def recommend(rows):
    rec = {}
    for name in POINTS:
        ok = [r["L"] for r in rows if r["point"] == name
              and max(map(abs, r["dsr"] + r["dft"])) <= TOL]
        # the largest L such that it and every smaller L hold
        good = None
        for L in SIDES:
            if L in ok:
                good = L
            else:
                break
        rec[name] = good
    return rec


def cell_study(h, cfg):
    j, _ = nearest_node(h, POINTS["ii"], "ii")
    centre = h["nodes"][h["contact_nodes"][j], :2]
    _, ft1 = point_run(h, cfg, CELL_L, j)
    abc, _ = characteristic_times(h["time"], h["plate_x"], np.linalg.norm(ft1, axis=1))
    sr_ref, ft_ref, _ = patch_run(h, cfg, CELL_L, centre, CELL_REF, list(abc))
    scale = abs(ft_ref[abc[2], 0])
    rows = []
    for c in CELLS:
        sr, ft, pl = patch_run(h, cfg, CELL_L, centre, c, list(abc))
        rows.append({"cell": c, "per_cell": pl.n / pl.n_cells,
                     "esr": [float(abs(sr[i] / sr_ref[i] - 1)) for i in abc],
                     "eft": [float(abs(ft[i, 0] - ft_ref[i, 0]) / scale) for i in abc]})
    hs = np.array(CELLS)
    e = np.array([max(r["esr"] + r["eft"]) for r in rows])
    fit = e > 0
    order = float(np.polyfit(np.log(hs[fit]), np.log(e[fit]), 1)[0]) if fit.sum() > 1 \
        else float("nan")
    return rows, order


def zone_study(h, cfg):
    s = cfg["surface"]
    surf = Surface(heights(s["rz"], s["n"], s["seed"], 0), s["n"], s["side"], s["seed"], 0)
    p = AsperityParams.from_config(cfg)
    F = h["force"]
    abc, _ = characteristic_times(h["time"], h["plate_x"], np.hypot(F[:, 0], F[:, 1]))
    tile = tile_relation(surf, s["beta"], p, h["fn"].max())
    rows = []
    for c in ZONE_CELLS:
        t0 = time.perf_counter()
        pl = place_zone(h, surf, s["beta"], c, h["half"])
        res = drive_cells(pl, tile, h["fn"], h["u"], p, list(abc))
        fm = res.totals[list(abc)]
        ff = F[list(abc)]
        rows.append({"cell": c, "n": pl.n, "cells": pl.n_cells,
                     "ez": [float(fm[k, 2] / ff[k, 2] - 1) for k in range(3)],
                     "ex": [float((fm[k, 0] - ff[k, 0]) / abs(ff[:, 0]).max())
                            for k in range(3)], "time_s": time.perf_counter() - t0})
    return rows


def paper_dir() -> Path:
    return Path(os.environ.get("MMC_BENCH_PAPER_DIR", harness.ROOT / "results" / "paper"))


def run(quick: bool = False) -> dict:
    """The patch sides, the cell sizes and the zone's force on the paper artifacts."""
    d = paper_dir()
    h, cfg = load(d)
    area = area_study(h, cfg)
    cells, order = cell_study(h, cfg)
    s = cfg["surface"]
    return {"points": {k: list(v) for k, v in POINTS.items()}, "tol": TOL,
            "spacing_mm": s["side"] / s["n"], "rz_mm": s["rz"], "press_mm": PRESS,
            "area": area, "recommend": recommend(area), "cells": cells,
            "cell_ref_mm": CELL_REF, "cell_side_mm": CELL_L,
            "cell_order": order, "zone": zone_study(h, cfg)}


def _pct(v):
    return f"{100 * v:+.2f} %"


def _abc(*quantities):
    return [f"{q} {t}" for q in quantities for t in LABELS]


def render(data: dict) -> str:
    """The section: patch against point per side, the cell size, the zone's force."""
    pts = ", ".join(f"({k}) x = {v[0]:g}" for k, v in data["points"].items())
    tol = f"{100 * data['tol']:g} %"
    L = [HEADING, "",
         "The paper localizes one node's stress on the whole 1 x 1 mm surface and warns that "
         "the representative area must be small enough for the macroscale stress to be "
         "uniform across it. `patch` resolves the gradient (each asperity at its own "
         "position, the FE stress interpolated with the contact faces' shape functions, the "
         "slip increment of its tributary node, one separation per cell); `point` assumes "
         f"uniformity. Scene: paper Rz {data['rz_mm'] * 1e3:g} µm, press "
         f"{data['press_mm']:g} mm, nodes {pts} mm; surface of side L at the paper's density "
         f"(spacing {data['spacing_mm']:g} mm). ΔSr = (Sr_patch − Sr_point) / Sr_point; "
         "Δft = (ft_patch − ft_point) / |ft_point(C)| (x components).", ""]
    L.append(table(["point", "x node (mm)", "L (mm)", "asperities", "cells"]
                   + _abc("ΔSr", "Δft") + [f"within {tol}"],
                   [[r["point"], f"{r['x_node']:.2f}", f"{r['L']:g}", r["n"], r["cells"]]
                    + [_pct(v) for v in r["dsr"] + r["dft"]]
                    + ["yes" if max(map(abs, r["dsr"] + r["dft"])) <= data["tol"] else "no"]
                    for r in data["area"]]))
    rec = ", ".join(f"({k}) {('L = %g mm' % v) if v else 'none of the sides'}"
                    for k, v in data["recommend"].items())
    L.append(f"**Recommendation** (largest L for which the uniform assumption holds to {tol} "
             f"at A, B and C, and at every smaller L): {rec}.")
    L.append("")
    mid = next(k for k in data["points"] if k == "ii")
    L.append(f"**Cell size.** Patch at ({mid}), L = {data['cell_side_mm']:g} mm, against one "
             "asperity per cell "
             f"(h = {data['cell_ref_mm']:g} mm, each asperity at d_i = D(fn_i)); error = "
             "|ΔSr| / Sr and |Δft| / |ft(C)| at A, B, C. Observed order (log fit of the "
             f"largest error): **{data['cell_order']:.2f}**.")
    L.append("")
    L.append(table(["h (mm)", "asperities per cell"] + _abc("Sr", "ft"),
                   [[f"{r['cell']:g}", f"{r['per_cell']:.0f}"]
                    + [f"{100 * v:.3f} %" for v in r["esr"] + r["eft"]] for r in data["cells"]]))
    L.append("**Zone force against the FE force** (whole contact zone, mirrored half model, "
             f"press {data['press_mm']:g} mm): (F_meso − F_FE) / F_FE for the normal force, "
             "/ max |F_x,FE| for the friction force.")
    L.append("")
    L.append(table(["h (mm)", "asperities", "cells"] + _abc("Fz", "Fx") + ["time"],
                   [[f"{r['cell']:g}", r["n"], r["cells"]]
                    + [_pct(v) for v in r["ez"] + r["ex"]] + [f"{r['time_s']:.1f} s"]
                    for r in data["zone"]]))
    L.append("**Slip of the tributary node.** Each asperity takes the slip increment of the "
             "face corner whose quadrant holds it (the FE's nodal contact quadrature: the law "
             "is evaluated at the nodes, each over its tributary area), or, when that node is "
             "open but the interpolated stress is not, the shape-function mean of the face's "
             "touching nodes; the stress stays bilinear (its integral is the FE force). A "
             "bilinear slip increment across a face whose nodes straddle the stick/slip "
             "boundary would slide almost the whole face and move the stick boundary by up to "
             "a face toward the stick node.")
    L.append("")
    L.append(_cell_choice(data))
    L.append("")
    L.append("![representative area](accuracy/representative_area.png)")
    L.append("")
    return "\n".join(L)


def _cell_choice(data):
    """The cell-size paragraph: the default cell's errors, read from the tables above."""
    c = next((r for r in data["cells"] if abs(r["cell"] - DEFAULT_CELL) < 1e-12), None)
    z = {r["cell"]: r for r in data["zone"]}
    finest = z[min(z)]
    zd = z.get(DEFAULT_CELL)
    parts = [f"Cell-size choice: `localize.cell` null is h = {DEFAULT_CELL:g} mm "
             f"(about {c['per_cell']:.0f} asperities per cell at the paper's density)" if c
             else f"Cell-size choice: `localize.cell` null is h = {DEFAULT_CELL:g} mm"]
    if c:
        parts.append(f"the patch means' cell error is at most "
                     f"{100 * max(c['esr'] + c['eft']):.3f} % there")
    if zd and zd is not finest:
        dz = max(abs(a - b) for a, b in zip(zd["ez"] + zd["ex"], finest["ez"] + finest["ex"]))
        parts.append(f"the zone forces are within {100 * dz:.2f} % of those of "
                     f"h = {finest['cell']:g} mm")
    return ("; ".join(parts) + ". The separation is a table lookup per cell (`D(fn_c)`), the "
            "work is per asperity. tests/test_localization.py verifies the patch and the zone "
            "against closed forms: a uniform FE field gives patch = point, a Hertz field "
            "gives the Hertz force (2/3) π a² p0 for every cell size, and the whole tile "
            "placed at each contact node reproduces that node's point localization.")


def figure(res, path):
    from meso_macro.plot.style import pyplot, save

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 3.4), constrained_layout=True)
    for k, name in enumerate(POINTS):
        rr = [r for r in res["area"] if r["point"] == name]
        Ls = [r["L"] for r in rr]
        axes[0].loglog(Ls, [max(map(abs, r["dsr"])) for r in rr], "-o", color=f"C{k}",
                       label=f"({name}) Sr")
        axes[0].loglog(Ls, [max(map(abs, r["dft"])) for r in rr], "--s", color=f"C{k}",
                       mfc="none", label=f"({name}) ft")
    axes[0].axhline(TOL, color="k", lw=0.8, ls=":")
    axes[0].set_xlabel("patch side L (mm)")
    axes[0].set_ylabel("max over A, B, C of |patch − point|")
    axes[0].legend(fontsize=7)
    hs = [r["cell"] for r in res["cells"]]
    axes[1].loglog(hs, [max(r["esr"]) for r in res["cells"]], "-o", label="Sr")
    axes[1].loglog(hs, [max(r["eft"]) for r in res["cells"]], "--s", mfc="none", label="ft")
    axes[1].set_xlabel("cell side h (mm)")
    axes[1].set_ylabel("error vs one asperity per cell")
    axes[1].set_title(f"patch (ii), L = 1 mm: order {res['cell_order']:.2f}", fontsize=9)
    axes[1].legend(fontsize=7)
    for ax, ticks in ((axes[0], SIDES), (axes[1], CELLS)):
        ax.xaxis.set_minor_formatter(plt.NullFormatter())
        ax.set_xticks(ticks)
        ax.set_xticklabels([f"{v:g}" for v in ticks])
    return save(fig, path)


def figures(data: dict, figs) -> list:
    """docs/accuracy/representative_area.png: |patch − point| against L, the cell error
    against h."""
    return [figure(data, figs / "representative_area.png")]


if __name__ == "__main__":
    from bench.studies import run_module
    run_module(__file__)
