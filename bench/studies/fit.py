"""Fit study (`fit`): how the identified parameters move with N, K, n_u and the
backward-Euler substeps.  Not a test.

    python -m bench.studies.fit [--quick]      # writes bench/results/fit.json
"""

from __future__ import annotations

import numpy as np

from bench import harness
from bench.studies._format import fig_link, g, loglog, orders_table, pct, sec, table
from bench.studies._scene import (BASE_N, campaign, extrapolated, fit_orders, identify, moves,
                                  params)

TITLE = "## Fit (`fit`): how the identified parameters move"
KNOBS = (("N", "Asperities N (default density)"), ("K", "Realizations K"),
         ("n_u", "Sliding points n_u"),
         ("substeps", "Backward-Euler substeps per NFT interval (fit.substeps)"))


def fit_knob(name, plan, quick):
    rows = []
    for knob, (n, K, nu) in plan:
        cfg, r = campaign(n, K, n_u=nu)
        f, t, mem = harness.measure(identify, r)
        rows.append({name: knob, "N": n * n, "K": K, "n_u": nu, "params": params(f),
                     "rms_ref_rel": f.residuals()["rms_ref_rel"], "time_s": t, "mem_mb": mem})
    moves(rows, rows[-1]["params"])
    return rows


def _move_at(rows, knob, value):
    return next(r["move_max"] for r in rows if r[knob + "_knob"] == value)


def run(quick: bool = False) -> dict:
    """Every fit sub-study: N, K, n_u and the backward-Euler substeps."""
    out = {}
    # N at the default density, K chosen so N*K ~ const-ish (the finest is the reference)
    planN = ([(n * n, (n, K, 201)) for n, K in ((32, 16), (100, 8), (316, 4))] if quick else
             [(n * n, (n, K, 201)) for n, K in ((10, 64), (32, 32), (100, 16), (316, 8),
                                                 (1000, 3))])
    rows = fit_knob("N_knob", planN, quick)
    out["N"] = {"rows": rows, "reference": "the largest N of the sweep",
                "orders": fit_orders("N", rows[:-1], "N", -0.5,
                                      "sampling spread and finite-N bias of kn, kt, the mean "
                                      "curve")}
    planK = [(K, (BASE_N, K, 201)) for K in ((1, 3, 10, 32) if quick else (1, 3, 10, 30, 64))]
    rows = fit_knob("K_knob", planK, quick)
    out["K"] = {"rows": rows, "reference": f"K = {planK[-1][0]} realizations (N = 1e4)",
                "orders": fit_orders("K", rows[:-1], "K", -0.5, "sampling spread of the "
                                      "K-mean curve")}
    planU = [(nu, (BASE_N, 10, nu)) for nu in ((26, 51, 101, 201, 401) if quick else
                                               (26, 51, 101, 201, 401, 801))]
    rows = fit_knob("n_u_knob", planU, quick)
    extrapolated(rows)
    out["n_u"] = {"rows": rows, "reference": f"n_u = {planU[-1][0]} (N = 1e4, K = 10); "
                                             "'vs limit': against the Richardson limit of "
                                             "the last two rows",
                  "orders": fit_orders("n_u", [r for r in rows[:-2] if r["n_u"] > 11],
                                        "n_u", -1.0, "the driver's backward-Euler step is "
                                        "u_max/((n_u-1) substeps): first order", "move_ext")}
    # substeps: backward-Euler step of the macro law along the NFT path
    from meso_macro.fit import macro_curves
    cfg, r = campaign(BASE_N, 10)
    f = identify(r)
    prm = f.params
    ref, _ = macro_curves(prm, r.fn, r.u, substeps=20 * 8 * 8)
    rows = []
    for ss in (1, 2, 5, 10, 20, 40, 80):
        c, t, _ = harness.measure(macro_curves, prm, r.fn, r.u, substeps=ss)
        err = float(np.max(np.abs(c[0] - ref)) / np.max(np.abs(ref)))
        fi, tf, _ = harness.measure(identify, r, substeps=ss)
        rows.append({"substeps": ss, "curve_err": err, "time_curve_s": t, "time_fit_s": tf,
                     "params": params(fi), "rms_ref_rel": fi.residuals()["rms_ref_rel"]})
    moves(rows, rows[-1]["params"])
    extrapolated(rows)
    out["substeps"] = {"rows": rows, "orders": [harness.order(
        "macro curve at fixed parameters, max error", [r_["substeps"] for r_ in rows],
        [r_["curve_err"] for r_ in rows], -1.0, "backward Euler: first order in the step",
        "substeps")] + fit_orders("substeps", rows[:-2], "substeps", -1.0,
                                   "backward Euler: first order in the step", "move_ext"),
        "reference": "macro curve: 1280 substeps per NFT interval (fixed parameters); "
                     "parameter moves relative to 80 substeps; 'vs limit': against the "
                     "Richardson limit of 40 and 80"}
    print("  fit: max parameter move at the default settings: "
          + ", ".join(f"{k} {_move_at(out[k]['rows'], k, v):.2e}"
                      for k, v in (("N", 10000), ("K", 10), ("n_u", 201))), flush=True)
    return out


def _knob(r, knob):
    return r.get(f"{knob}_knob", r.get(knob))


def render(data: dict) -> str:
    """The section: one table and figure per knob, then the fitted orders."""
    L = [TITLE, "",
         "Relative change of each parameter against the study's finest setting (last row). "
         "αn = kn(fn_ref) and b come from the NFT statistics; αt and r from the curve fit at "
         "fn_ref.", ""]
    orders = []
    for knob, label in KNOBS:
        st = data[knob]
        orders += st["orders"]
        L += [f"### {label}", "", f"Reference: {st['reference']}.", ""]
        rows = []
        for r in st["rows"]:
            extra = [pct(r["curve_err"])] if knob == "substeps" else []
            ext = [pct(r["move_ext"]["r"])] if "move_ext" in r else []
            rows.append([g(_knob(r, knob))] + extra
                        + [pct(r["move"][k]) for k in ("alpha_n", "alpha_t", "r", "b")]
                        + ext + [pct(r["rms_ref_rel"]),
                                 sec(r.get("time_s", r.get("time_fit_s")))])
        hdr = ([knob] + (["macro curve error"] if knob == "substeps" else [])
               + ["Δαn", "Δαt", "Δr", "Δb"]
               + (["Δr vs limit"] if "move_ext" in st["rows"][0] else [])
               + ["fit residual at fn_ref", "fit time"])
        L.append(table(hdr, rows))
        L.append(fig_link(f"fit_{knob}.png", f"fit {knob}"))
    L += ["### Convergence orders, observed against expected", "",
          "Least-squares slope of log(|parameter change|) against log(knob).", "",
          orders_table(orders)]
    return "\n".join(L)


def figures(data: dict, figs) -> list:
    """docs/accuracy/fit_<knob>.png: |relative change| of each parameter against the knob."""
    out = []
    for knob, _ in KNOBS:
        rows = data[knob]["rows"][:-1]
        x = [_knob(r, knob) for r in rows]
        out.append(loglog(figs / f"fit_{knob}.png", f"fitted parameters against {knob}", knob,
                          "|relative change| vs finest",
                          [(k, x, [abs(r["move"][k]) for r in rows])
                           for k in ("alpha_n", "alpha_t", "r", "b")]))
    return out


if __name__ == "__main__":
    from bench.studies import run_module
    run_module(__file__)
