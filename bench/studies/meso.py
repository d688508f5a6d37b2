"""Mesoscale study (`nft`): asperities N, realizations K, sliding points n_u, and the exact
path against the incremental kernel, each against a stated reference.  Not a test.

    python -m bench.studies.meso [--quick]      # writes bench/results/meso.json
"""

from __future__ import annotations


import math

import numpy as np

from bench import harness
from bench.studies._format import fig_link, g, guide, loglog, mb, orders_table, pct, sec, table
from bench.studies._scene import (BASE_N, GW, LEVELS_SHOW, campaign, config,
                                  scaled_surface)

TITLE = "## Mesoscale (`nft`)"
#: Realizations of each lattice of the fixed-side comparison.
FIXED_K = 4
#: Side of the fixed-side comparison (mm).
FIXED_SIDE = 1.0
#: The (quantity, level) error series against N: the fitted orders and docs/accuracy/meso_N.png.
SERIES = ("sr@0.25", "kn@0.25", "mu_ss@0.25", "sr@0.01", "mu_ss@0.01")


def meso_N(quick):
    """Asperities N at the default density (side L = n/100 mm) against the GW integrals."""
    plan = ([(10, 32), (32, 16), (100, 8), (316, 4)] if quick else
            [(10, 64), (32, 32), (100, 16), (316, 8), (1000, 3)])
    rows, series = [], {}
    for n, K in plan:
        (cfg, r), t, mem = harness.measure(campaign, n, K)
        gw = GW(cfg)
        row = {"n": n, "N": n * n, "side_mm": n / BASE_N, "K": K, "time_s": t,
               "time_per_realization_s": t / K, "mem_mb": mem}
        for li, f in enumerate(r.fn):
            ref = gw.totals(float(f))
            ref["mu_ss"] = float(gw.ft(float(f), [r.u[-1]])[0]) / f
            for q in ("sr", "kn", "kt", "mu_ss"):
                v = getattr(r, q)[li]
                e = (v - ref[q]) / ref[q]
                key = f"{q}@{f:g}"
                if key in SERIES:
                    s = series.setdefault(key, {"N": [], "rms1": []})
                    s["N"].append(n * n)
                    s["rms1"].append(float(np.sqrt(np.mean(e ** 2))))
                if f in LEVELS_SHOW:
                    row[f"{q}_mean@{f:g}"] = float(v.mean())
                    row[f"{q}_gw@{f:g}"] = ref[q]
                    row[f"{q}_bias@{f:g}"] = float(e.mean())
                    row[f"{q}_se@{f:g}"] = float(e.std(ddof=1) / math.sqrt(K))
                    row[f"{q}_rms1@{f:g}"] = float(np.sqrt(np.mean(e ** 2)))
        rows.append(row)
        print(f"  meso N={n*n:>8d} K={K:>3d}  {t:6.2f} s  mu_ss@0.25 rms1 "
              f"{row['mu_ss_rms1@0.25']:.2e}  sr@0.01 rms1 {row['sr_rms1@0.01']:.2e}", flush=True)
    t_def = next((r_["time_per_realization_s"] for r_ in rows if r_["n"] == BASE_N), None)
    for r_ in rows:
        r_["time_ratio"] = r_["time_per_realization_s"] / t_def if t_def else float("nan")
    orders = []
    for key in SERIES:
        s = series[key]
        orders.append(harness.order(f"one realization's |error| vs GW, {key} MPa", s["N"],
                                    s["rms1"], -0.5,
                                    "sampling of N i.i.d. heights (central limit)", "N"))
    big = [r_ for r_ in rows if r_["N"] >= 10_000]
    orders.append(harness.order("time per realization (N >= 1e4)", [r_["N"] for r_ in big],
                        [r_["time_per_realization_s"] for r_ in big], 1.0,
                        "O(N log M) exact path, O(N) solve", "N"))
    # n at a fixed side L = 1 mm changes the asperity density: a change of physics
    fixed = []
    for n in (50, 100, 316):
        cfg, r = campaign(n, FIXED_K, side=FIXED_SIDE)
        fixed.append({"n": n, "N": n * n, "density_per_mm2": n * n / FIXED_SIDE ** 2,
                      "mu_ss@0.25": float(r.mu_ss[list(r.fn).index(0.25)].mean()),
                      "mu_ss@0.01": float(r.mu_ss[0].mean())})
    return {"rows": rows, "series": series, "orders": orders, "fixed_side": fixed,
            "fixed_side_K": FIXED_K, "fixed_side_mm": FIXED_SIDE,
            "reference": "Greenwood–Williamson continuum integrals (scipy quad over the "
                         "Gaussian) at the same asperity density 1e4/mm², same fn"}


def meso_K(quick):
    """Realizations K: error of the K-realization mean of mu_ss against a large pool."""
    P = 64 if quick else 256
    (cfg, r), t, _ = harness.measure(campaign, BASE_N, P)
    gw = GW(cfg)
    Ks = [1, 2, 4, 8, 16] + ([] if quick else [32, 64])
    rows, orders = [], []
    mu = r.mu_ss                                    # (L, P)
    pool = mu.mean(axis=1)
    cont = np.array([gw.ft(float(f), [r.u[-1]])[0] / f for f in r.fn])
    for K in Ks:
        G = P // K
        groups = mu[:, :G * K].reshape(mu.shape[0], G, K).mean(axis=2)    # (L, G)
        # E[(m_K - m_P)^2] = s^2 (1/K - 1/P): undo the pool's share of the spread
        rmsd = np.sqrt(np.mean((groups - pool[:, None]) ** 2, axis=1) / max(1 - K / P, 1e-12))
        se_formula = mu.std(axis=1, ddof=1) / math.sqrt(K)
        row = {"K": K, "time_s": t * K / P}
        for li, f in enumerate(r.fn):
            if f in LEVELS_SHOW:
                row[f"err@{f:g}"] = float(rmsd[li] / pool[li])
                row[f"se@{f:g}"] = float(se_formula[li] / pool[li])
        row["err_max"] = float(np.max(rmsd / pool))
        rows.append(row)
    fitk = [r_ for r_ in rows if P // r_["K"] >= 16]          # >= 16 groups per estimate
    for f in LEVELS_SHOW:
        orders.append(harness.order(f"error of the K-mean mu_ss, fn = {f:g} MPa (K <= {P // 16})",
                            [r_["K"] for r_ in fitk], [r_[f"err@{f:g}"] for r_ in fitk],
                            -0.5, "standard error of a mean of K i.i.d. realizations", "K"))
    bias = {f"{f:g}": float((pool[li] - cont[li]) / cont[li]) for li, f in enumerate(r.fn)}
    se_pool = {f"{f:g}": float(mu[li].std(ddof=1) / math.sqrt(P) / pool[li])
               for li, f in enumerate(r.fn)}
    print(f"  meso K: pool {P} realizations in {t:.2f} s; K=10-like error at 0.25: "
          f"{rows[3]['err@0.25']:.2e}", flush=True)
    return {"rows": rows, "orders": orders, "pool": P, "fn": r.fn.tolist(),
            "sigma_rel": (mu.std(axis=1, ddof=1) / pool).tolist(),
            "bias_vs_gw": bias, "se_pool": se_pool,
            "reference": f"mean of a pool of {P} realizations (N = 1e4); the pool's own "
                         "offset from GW is listed as the finite-N bias"}


def meso_nu(quick):
    """Sliding points n_u: the ft(u) curve against a 20x finer u grid."""
    from meso_macro.meso.asperities import AsperityParams
    from meso_macro.meso.exact import exact_path
    from meso_macro.meso.normal import solve_d
    from meso_macro.meso.surface import heights
    cfg = config()
    p = AsperityParams.from_config(cfg)
    u_max = cfg["nft"]["u_max"]
    K = 4 if quick else 10
    zs = [heights(cfg["surface"]["rz"], BASE_N, 0, k) for k in range(K)]
    nus = [6, 11, 21, 51, 101, 201, 401] + ([] if quick else [801])
    rows = []
    for nu in nus:
        u = np.linspace(0, u_max, nu)
        uf = np.linspace(0, u_max, (nu - 1) * 20 + 1)
        err_max, err_l2, err_mu, tt = 0.0, 0.0, 0.0, 0.0
        for fn in (0.01, 0.25):
            for z in zs:
                d = solve_d(z, fn, p)
                ep, t, _ = harness.measure(exact_path, z, d, u, p)
                tt += t
                ef = exact_path(z, d, uf, p)
                e = np.interp(uf, u, ep.ft) - ef.ft
                scale = ef.ft[-1]
                err_max = max(err_max, float(np.max(np.abs(e)) / scale))
                err_l2 = max(err_l2, float(np.sqrt(np.mean(e ** 2)) / scale))
                err_mu = max(err_mu, abs(ep.ft[-1] - ef.ft[-1]) / scale)
        rows.append({"n_u": nu, "err_max": err_max, "err_rms": err_l2, "err_mu_ss": err_mu,
                     "time_s": tt / (2 * K)})
    orders = [harness.order("ft(u) linear interpolation, max error", [r["n_u"] - 1 for r in rows],
                    [r["err_max"] for r in rows], -2.0,
                    "linear interpolation of a smooth curve, O(h^2) (a kink at full sliding "
                    "limits it to O(h))", "n_u"),
              harness.order("ft(u) linear interpolation, RMS error", [r["n_u"] - 1 for r in rows],
                    [r["err_rms"] for r in rows], -2.0, "as above", "n_u")]
    print(f"  meso n_u: err_max at 201 = {rows[nus.index(201)]['err_max']:.2e}", flush=True)
    return {"rows": rows, "orders": orders,
            "reference": "the exact path on a 20x finer u grid (same surfaces, fn = 0.01 and "
                         "0.25 MPa); the values at the grid points are exact for any n_u"}


def meso_exact_vs_incremental(quick):
    """The exact sorted-onset path against the incremental stick/slip kernel."""
    from meso_macro.meso.asperities import AsperityParams
    from meso_macro.meso.nft import friction_curve
    from meso_macro.meso.normal import solve_d
    from meso_macro.meso.surface import heights
    cfg = config()
    p0 = AsperityParams.from_config(cfg)
    u = np.linspace(0, cfg["nft"]["u_max"], cfg["nft"]["n_u"])
    rows = []
    ns = [100, 316] + ([] if quick else [1000])
    friction_curve(heights(0.02, 10, 0, 0), 0.0, u, p0, "incremental")     # compile
    for n in ns:
        s = scaled_surface(n)
        c = config({"surface": s})
        p = AsperityParams.from_config(c)
        z = heights(c["surface"]["rz"], n, 0, 0)
        for fn in (0.01, 0.25):
            d = solve_d(z, fn, p)
            (fe, _), te, me = harness.measure(friction_curve, z, d, u, p, "exact", repeat=3)
            (fi, _), ti, mi = harness.measure(friction_curve, z, d, u, p, "incremental", repeat=3)
            rows.append({"N": n * n, "fn": fn, "max_abs_diff_MPa": float(np.max(np.abs(fe - fi))),
                         "max_rel_diff": float(np.max(np.abs(fe - fi)) / np.max(np.abs(fe))),
                         "time_exact_s": te, "time_incremental_s": ti,
                         "ratio_incremental_over_exact": ti / te, "mem_exact_mb": me,
                         "mem_incremental_mb": mi})
    print(f"  meso exact vs incremental: max rel diff "
          f"{max(r['max_rel_diff'] for r in rows):.1e}", flush=True)
    return {"rows": rows,
            "reference": f"the exact path (docs/model.md §1), M = {u.size} points"}


def run(quick: bool = False) -> dict:
    """Every mesoscale sub-study (``quick``: fewer sizes and realizations)."""
    campaign(10, 1)                              # compile outside the timings
    return {"N": meso_N(quick), "K": meso_K(quick), "n_u": meso_nu(quick),
            "exact_vs_incremental": meso_exact_vs_incremental(quick)}


def render(data: dict) -> str:
    """The section: one table per sub-study, its figure and its fitted orders."""
    L = [TITLE, ""]
    N = data["N"]
    base = next(r for r in N["rows"] if r["n"] == BASE_N)
    n_def = f"N = {g(base['N'])}"
    L += ["### Asperities N", "",
          f"Reference: {N['reference']}. The lattice side n is varied at the default density "
          f"(side L = n/{base['n'] / base['side_mm']:g} mm, so {n_def} is the default "
          f"{base['side_mm']:g} × {base['side_mm']:g} mm surface): changing n at "
          "fixed L changes the asperity density, i.e. the physics, not the accuracy. "
          "'one real.' is the RMS over realizations of one realization's relative error "
          "(what a single test shows), 'bias' the error of the K-realization mean with its "
          "standard error.", ""]
    rows = []
    for r in N["rows"]:
        rows.append([g(r["N"]), g(r["K"]), g(r["side_mm"]),
                     pct(r["mu_ss_rms1@0.01"]), pct(r["mu_ss_rms1@0.25"]),
                     pct(r["sr_rms1@0.25"]), pct(r["kn_rms1@0.25"]),
                     f"{pct(r['mu_ss_bias@0.25'])} ± {pct(r['mu_ss_se@0.25'])}",
                     f"{pct(r['sr_bias@0.01'])} ± {pct(r['sr_se@0.01'])}",
                     sec(r["time_per_realization_s"]), f"×{r['time_ratio']:.2f}",
                     mb(r["mem_mb"])])
    L.append(table(["N", "K", "L (mm)", "μ_ss one real. @0.01", "μ_ss one real. @0.25",
                    "Sr one real. @0.25", "kn one real. @0.25", "μ_ss bias @0.25",
                    "Sr bias @0.01", "time / realization (all levels)", "time / default",
                    "peak mem"], rows))
    fx = N.get("fixed_side")
    if fx:
        base = next((r for r in fx if r["n"] == BASE_N), fx[0])
        L.append(f"Changing n at a fixed side L = {N['fixed_side_mm']:g} mm is not an accuracy "
                 "knob: it changes the "
                 f"asperity density and with it the friction ({g(N['fixed_side_K'])} "
                 "realizations each):\n")
        L.append(table(["n", "density (1/mm²)", "μ_ss @0.01", "μ_ss @0.25",
                        f"μ_ss @0.25 vs n = {base['n']}"],
                       [[r["n"], g(r["density_per_mm2"]), g(r["mu_ss@0.01"], 4),
                         g(r["mu_ss@0.25"], 4), pct(r["mu_ss@0.25"] / base["mu_ss@0.25"] - 1)]
                        for r in fx]))
    L.append(fig_link("meso_N.png", "N"))
    K = data["K"]
    L += ["### Realizations K", "",
          f"Reference: {K['reference']}. Error: RMS over disjoint groups of K realizations of "
          "the group mean's relative deviation from the pool mean (corrected for the pool's "
          "own share); 'σ/√K' is the formula from the realization spread.", ""]
    rows = [[r["K"], pct(r["err@0.01"]), pct(r["se@0.01"]), pct(r["err@0.05"]),
             pct(r["err@0.25"]), pct(r["se@0.25"]), sec(r["time_s"])] for r in K["rows"]]
    L.append(table(["K", "μ_ss error @0.01", "σ/√K @0.01", "μ_ss error @0.05",
                    "μ_ss error @0.25", "σ/√K @0.25", f"campaign time ({n_def}, all levels)"],
                   rows))
    b, se = K["bias_vs_gw"], K["se_pool"]
    L.append(f"Finite-N bias of the pool ({n_def}, {K['pool']} realizations) against the GW "
             "continuum, per level (± its standard error): " + ", ".join(
                 f"{f} MPa {pct(b[f])} ± {pct(se[f])}" for f in b) + ".\n")
    L.append(fig_link("meso_K.png", "K"))
    U = data["n_u"]
    L += ["### Sliding points n_u", "", f"Reference: {U['reference']}. Error: of the "
          "piecewise-linear curve through the n_u points, relative to ft(u_max).", ""]
    rows = [[r["n_u"], pct(r["err_max"]), pct(r["err_rms"]), g(r["err_mu_ss"]),
             sec(r["time_s"])] for r in U["rows"]]
    L.append(table(["n_u", "max error of ft(u)", "RMS error", "μ_ss error",
                    f"time of the path ({n_def})"], rows))
    L.append(fig_link("meso_nu.png", "n_u"))
    X = data["exact_vs_incremental"]
    L += ["### Exact path against the incremental kernel", "", f"Reference: {X['reference']}. "
          "Constant fn and monotone u: the incremental kernel is step-size exact too, so the "
          "difference measures round-off.", ""]
    rows = [[g(r["N"]), r["fn"], g(r["max_abs_diff_MPa"]), g(r["max_rel_diff"]),
             sec(r["time_exact_s"]), sec(r["time_incremental_s"]),
             f"×{r['ratio_incremental_over_exact']:.0f}"] for r in X["rows"]]
    L.append(table(["N", "fn (MPa)", "max |Δft| (MPa)", "relative", "exact", "incremental",
                    "incremental / exact"], rows))
    L += ["### Convergence orders, observed against expected", "",
          "Least-squares slope of log(error) against log(knob) over the rows of each table.", "",
          orders_table(N["orders"] + K["orders"] + U["orders"])]
    return "\n".join(L)


def figures(data: dict, figs) -> list:
    """docs/accuracy/meso_N.png, meso_K.png, meso_nu.png from the data."""
    s, K, U = data["N"]["series"], data["K"], data["n_u"]
    ks = [r["K"] for r in K["rows"]]
    nu = [r["n_u"] - 1 for r in U["rows"]]
    return [
        loglog(figs / "meso_N.png", "one realization against GW", "N (asperities)",
               "RMS relative error",
               [(k, s[k]["N"], s[k]["rms1"]) for k in ("mu_ss@0.01", "mu_ss@0.25", "sr@0.25",
                                                        "kn@0.25")],
               guide(s["mu_ss@0.01"]["N"], s["mu_ss@0.01"]["rms1"], -0.5)),
        loglog(figs / "meso_K.png", "K-realization mean of μ_ss", "K (realizations)",
               "RMS relative error",
               [(f"fn = {f} MPa", ks, [r[f"err@{f}"] for r in K["rows"]])
                for f in ("0.01", "0.05", "0.25")],
               guide(ks, [r["err@0.01"] for r in K["rows"]], -0.5)),
        loglog(figs / "meso_nu.png", "ft(u) against a 20x finer grid", "n_u − 1",
               "relative error", [("max", nu, [r["err_max"] for r in U["rows"]]),
                                  ("RMS", nu, [r["err_rms"] for r in U["rows"]])],
               guide(nu, [r["err_rms"] for r in U["rows"]], -2))]


if __name__ == "__main__":
    from bench.studies import run_module
    run_module(__file__)
