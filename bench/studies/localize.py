"""Localization study (`localize`): sub-sampling the FE history (``localize.subsample``)
against the full one.  Not a test.

    python -m bench.studies.localize [--quick]      # writes bench/results/localize.json
"""

from __future__ import annotations

import numpy as np

from bench import harness
from bench.studies._fe import SLIDE_REF, fe_run
from bench.studies._format import fig_link, g, loglog, orders_table, pct, sec, table
from bench.studies._scene import config, fitted_law

TITLE = "## Localization (`localize`): sub-sampling the FE history"


def run(quick: bool = False) -> dict:
    """Time-step sub-sampling of the FE history (localize.subsample) against the full one."""
    from meso_macro.meso.asperities import AsperityParams
    from meso_macro.meso.kernel import drive, new_state
    from meso_macro.meso.surface import surface_from_config
    law = fitted_law()
    slide = SLIDE_REF[quick]
    hist, model, _ = fe_run(None, law, n_press=5, slide=slide, dt=0.1 / 8, keep=True)
    cfg = config()
    surf = surface_from_config(cfg, 0)
    prm = AsperityParams.from_config(cfg)
    cs = model.contact
    ever = np.flatnonzero(np.any(hist["fn"] > 0, axis=0))
    r = cs.r
    pts = {"center": int(ever[np.argmin(r[ever])])}
    for target in (0.8, 1.4):
        pts[f"r={target:g}"] = int(ever[np.argmin(np.abs(r[ever] - target))])
    T = hist["time"].size
    sliding = hist["plate_x"] > 0
    rows = []
    for name, j in pts.items():
        fn, u = hist["fn"][:, j], hist["u"][:, j]
        def loc(f, uu):             # a fresh state per call (drive updates it in place)
            return drive(new_state(surf.z.size), surf.z, f, uu, prm)

        (ft_full, _, _), t_full, _ = harness.measure(loc, fn, u, repeat=3)
        scale = float(np.max(np.linalg.norm(ft_full, axis=1)))
        # keep every step where this node's contact status changes (and the one before), so
        # that no increment carries displacement accumulated out of contact
        on = fn > 0
        change = np.flatnonzero(on[1:] != on[:-1])
        for k in (1, 2, 4, 8, 16, 32):
            idx = np.unique(np.r_[np.arange(0, T, k), T - 1])       # as stages/localize.py
            (ft, _, _), t, mem = harness.measure(loc, fn[idx], u[idx], repeat=3)
            e = np.linalg.norm(ft - ft_full[idx], axis=1)
            idx2 = np.unique(np.r_[idx, change, change + 1])
            ft2, _, _ = drive(new_state(surf.z.size), surf.z, fn[idx2], u[idx2], prm)
            e2 = np.linalg.norm(ft2 - ft_full[idx2], axis=1)
            rows.append({"point": name, "r_mm": float(r[j]), "subsample": k,
                         "steps": int(idx.size), "err_max": float(e.max() / scale),
                         "err_slide_max": float(e[sliding[idx]].max() / scale),
                         "err_end": float(e[-1] / scale),
                         "err_max_aware": float(e2.max() / scale),
                         "steps_aware": int(idx2.size), "time_s": t,
                         "time_ratio": t / t_full, "mem_mb": mem})
    orders = []
    for name in pts:
        sel = [r_ for r_ in rows if r_["point"] == name and r_["subsample"] > 1]
        orders.append(harness.order(f"meso friction stress at {name}, max error, contact-aware "
                            "subsample", [r_["subsample"] for r_ in sel],
                            [r_["err_max_aware"] for r_ in sel], 1.0,
                            "increments of u applied at the new fn: first order in the step",
                            "k"))
    print("  localize: err at k=8: " + ", ".join(
        f"{r_['point']} {r_['err_max']:.1e}" for r_ in rows if r_["subsample"] == 8), flush=True)
    out = {"rows": rows, "orders": orders,
           "reference": f"the full FE history (dt = {0.1 / 8:g} s, {T} steps; fitted subloading "
                        f"law, fast mesh, press 0.25 mm, slide {slide} mm), N = 1e4 surface"}
    return out


def render(data: dict) -> str:
    """The section: the sub-sampling table, its figure and the fitted orders."""
    lo = data
    L = [TITLE, "",
         f"Reference: {lo['reference']}. `localize.subsample = k` keeps every k-th FE step "
         "(and the last), as stages/localize.py does; error: max over the kept steps of "
         "|ft_meso − ft_meso(full)| relative to max |ft_meso(full)|. 'contact-aware' also "
         "keeps the steps where the node's contact status changes: without them, the first "
         "kept step in contact applies the displacement the node made *out of* contact as "
         "slip (a spurious friction stress that decays only with further sliding).", ""]
    rows = [[r["point"], f"{r['r_mm']:.2f}", r["subsample"], r["steps"], pct(r["err_max"]),
             pct(r.get("err_slide_max")), pct(r["err_end"]), pct(r.get("err_max_aware")),
             g(r.get("steps_aware")), sec(r["time_s"]), g(r["time_ratio"])]
            for r in lo["rows"]]
    L.append(table(["point", "r (mm)", "k", "steps", "max error", "max while sliding",
                    "error at the end", "max error, contact-aware", "steps (aware)", "time",
                    "time / full"], rows))
    L.append(fig_link("localize_k.png", "k"))
    L += ["### Convergence orders, observed against expected", "", orders_table(lo["orders"])]
    return "\n".join(L)


def figures(data: dict, figs) -> list:
    """docs/accuracy/localize_k.png: the error against the subsample k, per point."""
    if "rows" not in data:
        return []
    rows = data["rows"]
    pts = sorted({r["point"] for r in rows})
    return [loglog(figs / "localize_k.png", "sub-sampled FE history", "k (subsample)",
                   "relative error",
                   [(f"{pt} {lab}", [r["subsample"] for r in rows if r["point"] == pt],
                     [r.get(key) for r in rows if r["point"] == pt])
                    for pt in pts for key, lab in (("err_max", "as stage"),
                                                   ("err_max_aware", "contact-aware"))])]


if __name__ == "__main__":
    from bench.studies import run_module
    run_module(__file__)
