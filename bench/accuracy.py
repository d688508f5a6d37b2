"""Speed against accuracy: measure every knob, error against cost (issue 6).  Not a test.

    .venv/bin/python bench/accuracy.py [--quick] [--only meso,fit,fem,localize]
                                       [--report-only] [--json bench/out/accuracy.json]

Runs every study as a function, each measuring an error against a stated reference and its
cost (wall time, peak memory), then writes

* ``bench/out/accuracy.json``  every number measured (``--only`` merges into the existing file,
  so parts can be rerun one at a time);
* ``bench/out/presets.json``   ``{stage: {preset: {"error", "time_s", "mem_mb"}}}`` for
  ``mmc <stage> --help``;
* ``docs/accuracy.md`` and ``docs/accuracy/*.png``, regenerated from the JSON (never edited by
  hand; ``--report-only`` redraws them without measuring).

Costs.  Wall time with ``time.perf_counter``.  Peak memory is the growth of the process's
resident-set high-water mark over the call (Linux: ``/proc/self/clear_refs`` resets ``VmHWM``,
then ``VmHWM − VmRSS(before)``), which sees numpy, numba and CHOLMOD allocations alike;
whole-stage runs are child processes (``mmc <stage>``) measured by ``os.wait4``
(``ru_maxrss``).  The machine is shared: times are noisy, so every table also gives the time
relative to its row of the default setting.

Convergence orders are least-squares slopes of ``log(error)`` against ``log(knob)`` and are
printed next to the order expected from the method.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import platform
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"
WORK = OUT / "accuracy_work"
DOCS = ROOT / "docs"
FIGS = DOCS / "accuracy"
PARTS = ("meso", "fit", "fem", "localize")
PRESET_NAMES = ("fast", "default", "fine")
MMC = str(Path(sys.executable).with_name("mmc"))

# ============================================================================ measurement
from procmem import reset_peak, status_kb  # noqa: E402  (bench/ is sys.path[0])


def measure(fn, *args, repeat=1, **kwargs):
    """Run ``fn(*args, **kwargs)``; return ``(result, seconds, peak_mb)``.

    Time: best of ``repeat`` runs (the machine is shared: others only slow a run down).
    Memory: growth of the resident high-water mark over the first run, MB.
    """
    rss0 = status_kb("VmRSS")
    ok = reset_peak()
    t0 = time.perf_counter()
    res = fn(*args, **kwargs)
    best = time.perf_counter() - t0
    hwm = status_kb("VmHWM")
    mem = (hwm - rss0) / 1024.0 if (ok and hwm is not None and rss0 is not None) else float("nan")
    for _ in range(repeat - 1):
        t0 = time.perf_counter()
        res = fn(*args, **kwargs)
        best = min(best, time.perf_counter() - t0)
    return res, best, max(mem, 0.0)


def run_process(argv, cwd=ROOT, env=None, timeout=None):
    """Run a command; return ``(returncode, wall seconds, peak RSS MB, output tail)``.

    The child's own peak resident set comes from ``os.wait4``.  Past ``timeout`` seconds the
    child is killed (returncode -9)."""
    import tempfile
    t0 = time.perf_counter()
    with tempfile.TemporaryFile("w+") as log:
        p = subprocess.Popen(argv, cwd=cwd, env=env, stdout=log, stderr=subprocess.STDOUT,
                             text=True)
        while True:
            pid, status, ru = os.wait4(p.pid, os.WNOHANG)
            if pid:
                break
            if timeout is not None and time.perf_counter() - t0 > timeout:
                p.kill()
                pid, status, ru = os.wait4(p.pid, 0)
                break
            time.sleep(0.05)
        wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        log.seek(0)
        out = log.read()
    return p.returncode, wall, ru.ru_maxrss / 1024.0, out[-2000:]


def slope(x, y):
    """Least-squares slope of log y against log x over the finite positive points."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    m = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if m.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(x[m]), np.log(y[m]), 1)[0])


def order(name, x, y, expected, why, knob):
    """A fitted-order record."""
    return {"name": name, "knob": knob, "observed": slope(x, y), "expected": expected,
            "why": why}


def machine():
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    except (ValueError, OSError):
        mem = float("nan")
    try:
        load = os.getloadavg()
    except OSError:
        load = (float("nan"),) * 3
    import numba
    import scipy
    return {"nproc": os.cpu_count(), "cpu": cpu, "mem_gib": round(mem, 1),
            "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "numba": numba.__version__,
            "numba_threads": numba.get_num_threads(), "os": platform.platform(),
            "loadavg_start": [round(v, 2) for v in load]}


def rel(a, b):
    return abs(a - b) / abs(b) if b != 0 else float("nan")


def _cfg(overrides=None):
    from meso_macro.config import resolve
    return resolve(overrides or {})


# ============================================================================ GW continuum
class GW:
    """Greenwood–Williamson continuum over the Gaussian heights (model.md §1, density eta).

    With ``phi`` the Normal(0, sigma^2) density and ``I_p(d) = int_d^inf (z - d)^p phi dz``::

        fn = eta (4/3) E* sqrt(beta) I_1.5    Sr = eta pi beta I_1
        kn = eta 2 E* sqrt(beta) I_0.5         kt = eta 8 G* sqrt(beta) I_0.5

    and the friction curve of the exact path, asperities with ``delta < delta_c(u) =
    (8 G* u / (pi tau))^2 / beta`` sliding::

        ft(u) = eta [tau pi beta int_d^{d+delta_c} (z-d) phi dz
                     + 8 G* sqrt(beta) u int_{d+delta_c}^inf (z-d)^0.5 phi dz]

    The same integrals as tests/test_meso_continuum.py (scipy ``quad``), in the standardised
    variable ``s = z / sigma``.
    """

    def __init__(self, cfg):
        from meso_macro.meso.asperities import AsperityParams
        self.p = AsperityParams.from_config(cfg)
        s = cfg["surface"]
        self.sigma = s["rz"] / 6.0
        self.eta = s["n"] ** 2 / s["side"] ** 2
        self._d = {}

    def _mom(self, pw, d, upto=None):
        from scipy import integrate
        sg = self.sigma
        t = d / sg
        hi = t + 40.0 if upto is None else min(upto / sg + t, t + 40.0)
        if hi <= t:
            return 0.0
        f = lambda s: (s - t) ** pw * math.exp(-0.5 * s * s)
        v, _ = integrate.quad(f, t, hi, epsabs=0.0, epsrel=1e-12, limit=400)
        return sg ** pw * v / math.sqrt(2.0 * math.pi)

    def fn_of_d(self, d):
        p = self.p
        return self.eta * 4.0 / 3.0 * p.E_star * math.sqrt(p.beta) * self._mom(1.5, d)

    def d(self, fn):
        from scipy import optimize
        if fn not in self._d:
            sg = self.sigma
            self._d[fn] = optimize.brentq(lambda d: self.fn_of_d(d) - fn, -12 * sg, 12 * sg,
                                          xtol=1e-16, rtol=1e-15, maxiter=500)
        return self._d[fn]

    def totals(self, fn):
        p, d = self.p, self.d(fn)
        i05 = self._mom(0.5, d)
        sb = math.sqrt(p.beta)
        return {"d": d, "sr": self.eta * math.pi * p.beta * self._mom(1.0, d),
                "kn": self.eta * 2 * p.E_star * sb * i05, "kt": self.eta * 8 * p.G_star * sb * i05}

    def ft(self, fn, u):
        p, d = self.p, self.d(fn)
        out = []
        for uu in np.atleast_1d(u):
            dc = (8 * p.G_star * uu / (math.pi * p.tau)) ** 2 / p.beta
            slide = self._mom(1.0, d, upto=dc)
            stick = self._mom(0.5, d) - self._mom(0.5, d, upto=dc)
            out.append(self.eta * (p.tau * math.pi * p.beta * slide
                                   + 8 * p.G_star * math.sqrt(p.beta) * uu * stick))
        return np.asarray(out)


# ============================================================================ meso
BASE_N = 100           # the default lattice side n (density n^2 / L^2 = 1e4 / mm^2)
LEVELS_SHOW = (0.01, 0.05, 0.25)


def _scaled_surface(n):
    """Surface overrides keeping the default asperity density: side = n / 100 mm."""
    return {"n": int(n), "side": n / BASE_N}


def _campaign(n, K, n_u=None, side=None, fn=None, method="exact"):
    from meso_macro.stages.nft import campaign_from_config as campaign
    s = _scaled_surface(n) if side is None else {"n": int(n), "side": float(side)}
    nft = {"realizations": int(K), "method": method}
    if n_u is not None:
        nft["n_u"] = int(n_u)
    if fn is not None:
        nft["fn"] = list(fn)
    cfg = _cfg({"surface": s, "nft": nft})
    return cfg, campaign(cfg)


def meso_N(quick):
    """Asperities N at the default density (side L = n/100 mm) against the GW integrals."""
    plan = ([(10, 32), (32, 16), (100, 8), (316, 4)] if quick else
            [(10, 64), (32, 32), (100, 16), (316, 8), (1000, 3)])
    rows, series = [], {}
    for n, K in plan:
        (cfg, r), t, mem = measure(_campaign, n, K)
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
                series.setdefault(key, {"N": [], "rms1": [], "bias": [], "se": []})
                s = series[key]
                s["N"].append(n * n)
                s["rms1"].append(float(np.sqrt(np.mean(e ** 2))))
                s["bias"].append(float(abs(e.mean())))
                s["se"].append(float(e.std(ddof=1) / math.sqrt(K)))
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
    for key in ("sr@0.25", "kn@0.25", "mu_ss@0.25", "sr@0.01", "mu_ss@0.01"):
        s = series[key]
        orders.append(order(f"one realization's |error| vs GW, {key} MPa", s["N"], s["rms1"],
                            -0.5, "sampling of N i.i.d. heights (central limit)", "N"))
    big = [r_ for r_ in rows if r_["N"] >= 10_000]
    orders.append(order("time per realization (N >= 1e4)", [r_["N"] for r_ in big],
                        [r_["time_per_realization_s"] for r_ in big], 1.0,
                        "O(N log M) exact path, O(N) solve", "N"))
    # n at a fixed side L = 1 mm changes the asperity density: a change of physics
    fixed = []
    for n in (50, 100, 316):
        cfg, r = _campaign(n, 4, side=1.0)
        fixed.append({"n": n, "N": n * n, "density_per_mm2": n * n,
                      "mu_ss@0.25": float(r.mu_ss[list(r.fn).index(0.25)].mean()),
                      "mu_ss@0.01": float(r.mu_ss[0].mean())})
    return {"rows": rows, "series": series, "orders": orders, "fixed_side": fixed,
            "reference": "Greenwood–Williamson continuum integrals (scipy quad over the "
                         "Gaussian) at the same asperity density 1e4/mm², same fn"}


def meso_K(quick):
    """Realizations K: error of the K-realization mean of mu_ss against a large pool."""
    P = 64 if quick else 256
    (cfg, r), t, mem = measure(_campaign, BASE_N, P)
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
        orders.append(order(f"error of the K-mean mu_ss, fn = {f:g} MPa (K <= {P // 16})",
                            [r_["K"] for r_ in fitk], [r_[f"err@{f:g}"] for r_ in fitk],
                            -0.5, "standard error of a mean of K i.i.d. realizations", "K"))
    bias = {f"{f:g}": float((pool[li] - cont[li]) / cont[li]) for li, f in enumerate(r.fn)}
    se_pool = {f"{f:g}": float(mu[li].std(ddof=1) / math.sqrt(P) / pool[li])
               for li, f in enumerate(r.fn)}
    print(f"  meso K: pool {P} realizations in {t:.2f} s; K=10-like error at 0.25: "
          f"{rows[3]['err@0.25']:.2e}", flush=True)
    return {"rows": rows, "orders": orders, "pool": P, "pool_time_s": t, "pool_mem_mb": mem,
            "mu_pool": pool.tolist(), "mu_gw": cont.tolist(), "fn": r.fn.tolist(),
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
    cfg = _cfg()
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
                ep, t, _ = measure(exact_path, z, d, u, p)
                tt += t
                ef = exact_path(z, d, uf, p)
                e = np.interp(uf, u, ep.ft) - ef.ft
                scale = ef.ft[-1]
                err_max = max(err_max, float(np.max(np.abs(e)) / scale))
                err_l2 = max(err_l2, float(np.sqrt(np.mean(e ** 2)) / scale))
                err_mu = max(err_mu, abs(ep.ft[-1] - ef.ft[-1]) / scale)
        rows.append({"n_u": nu, "err_max": err_max, "err_rms": err_l2, "err_mu_ss": err_mu,
                     "time_s": tt / (2 * K)})
    orders = [order("ft(u) linear interpolation, max error", [r["n_u"] - 1 for r in rows],
                    [r["err_max"] for r in rows], -2.0,
                    "linear interpolation of a smooth curve, O(h^2) (a kink at full sliding "
                    "limits it to O(h))", "n_u"),
              order("ft(u) linear interpolation, RMS error", [r["n_u"] - 1 for r in rows],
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
    cfg = _cfg()
    p0 = AsperityParams.from_config(cfg)
    u = np.linspace(0, cfg["nft"]["u_max"], cfg["nft"]["n_u"])
    rows = []
    ns = [100, 316] + ([] if quick else [1000])
    friction_curve(heights(0.02, 10, 0, 0), 0.0, u, p0, "incremental")     # compile
    for n in ns:
        s = _scaled_surface(n)
        c = _cfg({"surface": s})
        p = AsperityParams.from_config(c)
        z = heights(c["surface"]["rz"], n, 0, 0)
        for fn in (0.01, 0.25):
            d = solve_d(z, fn, p)
            (fe, _), te, me = measure(friction_curve, z, d, u, p, "exact", repeat=3)
            (fi, _), ti, mi = measure(friction_curve, z, d, u, p, "incremental", repeat=3)
            rows.append({"N": n * n, "fn": fn, "max_abs_diff_MPa": float(np.max(np.abs(fe - fi))),
                         "max_rel_diff": float(np.max(np.abs(fe - fi)) / np.max(np.abs(fe))),
                         "time_exact_s": te, "time_incremental_s": ti,
                         "ratio_incremental_over_exact": ti / te, "mem_exact_mb": me,
                         "mem_incremental_mb": mi})
    print(f"  meso exact vs incremental: max rel diff "
          f"{max(r['max_rel_diff'] for r in rows):.1e}", flush=True)
    return {"rows": rows, "reference": "the exact path (model.md §1), M = 201 points"}


def part_meso(quick):
    _campaign(10, 1)                              # compile outside the timings
    out = {"N": meso_N(quick), "K": meso_K(quick), "n_u": meso_nu(quick),
           "exact_vs_incremental": meso_exact_vs_incremental(quick)}
    out["presets"] = {"nft": presets_nft(quick, out["K"])}
    return out


# ============================================================================ fit
FIT_KEYS = ("alpha_n", "alpha_t", "r", "b")


def _identify(r, substeps=20, fn_ref=0.25):
    from meso_macro.config import resolve
    from meso_macro.fit import FitOptions, LevelData, identify
    opts = FitOptions.from_section(resolve({"fit": {"fn_ref": fn_ref,
                                                     "substeps": substeps}})["fit"])
    return identify(LevelData(r.fn, r.u, r.ft_mean, r.kn.mean(axis=1), r.kt.mean(axis=1),
                              r.params.tau), opts)


def _params(f):
    return {k: float(getattr(f, k)) for k in FIT_KEYS}


def _moves(rows, ref):
    for row in rows:
        row["move"] = {k: (row["params"][k] - ref[k]) / ref[k] for k in FIT_KEYS}
        row["move_max"] = float(max(abs(v) for v in row["move"].values()))
        row["worst"] = max(row["move"], key=lambda k: abs(row["move"][k]))


def _extrapolated(rows):
    """First-order Richardson limit from the last two rows (the knob doubles between them)."""
    a, b = rows[-2]["params"], rows[-1]["params"]
    ext = {k: 2 * b[k] - a[k] for k in FIT_KEYS}
    for row in rows:
        row["move_ext"] = {k: (row["params"][k] - ext[k]) / ext[k] for k in FIT_KEYS}
    return ext


def _fit_orders(knob, rows, xkey, expected, why, ekey="move"):
    return [order(f"fitted {k} against {knob}", [r[xkey] for r in rows],
                  [abs(r[ekey][k]) for r in rows], expected, why, knob)
            for k in ("alpha_t", "r")]


def fit_knob(name, plan, quick):
    rows = []
    for knob, (n, K, nu) in plan:
        cfg, r = _campaign(n, K, n_u=nu)
        f, t, mem = measure(_identify, r)
        rows.append({name: knob, "N": n * n, "K": K, "n_u": nu, "params": _params(f),
                     "rms_ref_rel": f.residuals()["rms_ref_rel"], "time_s": t, "mem_mb": mem})
    _moves(rows, rows[-1]["params"])
    return rows


def part_fit(quick):
    out = {}
    Kmax = 32 if quick else 64
    # N at the default density, K chosen so N*K ~ const-ish (the finest is the reference)
    planN = ([(n * n, (n, K, 201)) for n, K in ((32, 16), (100, 8), (316, 4))] if quick else
             [(n * n, (n, K, 201)) for n, K in ((10, 64), (32, 32), (100, 16), (316, 8),
                                                 (1000, 3))])
    rows = fit_knob("N_knob", planN, quick)
    out["N"] = {"rows": rows, "reference": "the largest N of the sweep",
                "orders": _fit_orders("N", rows[:-1], "N", -0.5,
                                      "sampling spread and finite-N bias of kn, kt, the mean "
                                      "curve")}
    planK = [(K, (BASE_N, K, 201)) for K in ((1, 3, 10, 32) if quick else (1, 3, 10, 30, 64))]
    rows = fit_knob("K_knob", planK, quick)
    out["K"] = {"rows": rows, "reference": f"K = {planK[-1][0]} realizations (N = 1e4)",
                "orders": _fit_orders("K", rows[:-1], "K", -0.5, "sampling spread of the "
                                      "K-mean curve")}
    planU = [(nu, (BASE_N, 10, nu)) for nu in ((26, 51, 101, 201, 401) if quick else
                                               (11, 26, 51, 101, 201, 401, 801))]
    rows = fit_knob("n_u_knob", planU, quick)
    _extrapolated(rows)
    out["n_u"] = {"rows": rows, "reference": f"n_u = {planU[-1][0]} (N = 1e4, K = 10); "
                                             "'vs limit': against the Richardson limit of "
                                             "the last two rows",
                  "orders": _fit_orders("n_u", [r for r in rows[:-2] if r["n_u"] > 11],
                                        "n_u", -1.0, "the driver's backward-Euler step is "
                                        "u_max/((n_u-1) substeps): first order", "move_ext")}
    # substeps: backward-Euler step of the macro law along the NFT path
    from meso_macro.fit import macro_curves
    cfg, r = _campaign(BASE_N, 10)
    f = _identify(r)
    prm = f.params
    ref, _ = macro_curves(prm, r.fn, r.u, substeps=20 * 8 * 8)
    rows = []
    for ss in (1, 2, 5, 10, 20, 40, 80):
        c, t, _ = measure(macro_curves, prm, r.fn, r.u, substeps=ss)
        err = float(np.max(np.abs(c[0] - ref)) / np.max(np.abs(ref)))
        fi, tf, _ = measure(_identify, r, substeps=ss)
        rows.append({"substeps": ss, "curve_err": err, "time_curve_s": t, "time_fit_s": tf,
                     "params": _params(fi), "rms_ref_rel": fi.residuals()["rms_ref_rel"]})
    _moves(rows, rows[-1]["params"])
    _extrapolated(rows)
    out["substeps"] = {"rows": rows, "orders": [order(
        "macro curve at fixed parameters, max error", [r_["substeps"] for r_ in rows],
        [r_["curve_err"] for r_ in rows], -1.0, "backward Euler: first order in the step",
        "substeps")] + _fit_orders("substeps", rows[:-2], "substeps", -1.0,
                                   "backward Euler: first order in the step", "move_ext"),
        "reference": "macro curve: 1280 substeps per NFT interval (fixed parameters); "
                     "parameter moves relative to 80 substeps; 'vs limit': against the "
                     "Richardson limit of 40 and 80"}
    print("  fit: max parameter move at the default settings: "
          + ", ".join(f"{k} {next(r_['move_max'] for r_ in out[k]['rows'] if r_[k + '_knob'] == v):.2e}"
                      for k, v in (("N", 10000), ("K", 10), ("n_u", 201))), flush=True)
    out["presets"] = {"fit": presets_fit(quick)}
    return out


# ============================================================================ fem
PEER_P = {0.10: 0.297, 0.25: 1.231}        # N, full sphere, frictionless (FElupe, CalculiX)
E_MAT, NU_MAT, R_SPHERE = 1.5, 0.49, 11.0
FAST_MESH = {"h_contact": 0.4, "r_refine": 2.5, "h_far": 2.5}
_MODELS = {}


def _fem_ready():
    try:
        import meso_macro.fem.analysis  # noqa: F401
        return True
    except Exception:
        return False


def _model(h_contact, r_refine, h_far, half=True, press=0.25):
    """Mesh + stiffness + solver, cached (the costly, law-independent part)."""
    from meso_macro.fem.analysis import build_model
    from meso_macro.fem.contact import auto_contact_radius
    from meso_macro.fem.mesh import hemisphere_mesh
    key = (h_contact, r_refine, h_far, half, press)
    if key not in _MODELS:
        def build():
            m = hemisphere_mesh(R_SPHERE, h_contact, r_refine, h_far, half=half)
            return m, build_model(m, E_MAT, NU_MAT, auto_contact_radius(R_SPHERE, press,
                                                                         h_contact))
        (m, model), t, mem = measure(build)
        _MODELS.clear()          # keep one (memory)
        _MODELS[key] = (m, model, t, mem)
    return _MODELS[key]


def _coulomb(mu, h, factor=100.0):
    from meso_macro.friction.laws import make_law
    an = factor * E_MAT / h
    return make_law("coulomb", mu=mu, alpha_n=an, alpha_t=an)


_FIT_LAW = {}


def _fitted_law():
    """The subloading law fitted on the default NFT (N = 1e4, K = 10, rz 20 um)."""
    if "law" not in _FIT_LAW:
        from meso_macro.friction.laws import make_law
        _, r = _campaign(BASE_N, 10)
        f = _identify(r)
        _FIT_LAW["law"] = make_law("subloading", **f.params)
        _FIT_LAW["params"] = f.params
    return _FIT_LAW["law"]


class BudgetExceeded(RuntimeError):
    pass


#: Wall-time budget of one FE run (s); a run over it is reported, not waited for.
FE_BUDGET = float(os.environ.get("MMC_BENCH_FE_BUDGET", "240"))


_RUNS = {}


def fe_run(mesh=None, law=None, press=0.25, n_press=10, slide=0.0, dt=0.1, tol=1e-8,
           max_iter=25, half=True, budget=None, keep=False):
    """One FE run in-process.  Returns (hist arrays, model, costs dict).

    Raises BudgetExceeded when the run takes longer than ``budget`` seconds (checked after
    every converged step).  ``keep``: memoize the run (reused by a later identical call)."""
    mesh = dict(FAST_MESH if mesh is None else mesh)
    key = (tuple(sorted(mesh.items())), half, law.kind, json.dumps(law.params, sort_keys=True),
           press, n_press, slide, dt, tol, max_iter)
    if key in _RUNS:
        return _RUNS[key]
    out = _fe_run(mesh, law, press, n_press, slide, dt, tol, max_iter, half, budget)
    if keep:
        _RUNS[key] = out
    return out


def _fe_run(mesh, law, press, n_press, slide, dt, tol, max_iter, half, budget):
    from meso_macro.fem.analysis import Schedule, run
    m, model, t_build, mem_build = _model(mesh["h_contact"], mesh["r_refine"], mesh["h_far"],
                                          half)
    sch = Schedule(press=press, n_press=n_press, t_press=1.0, velocity=0.1, slide=slide,
                   dt=dt, dt_min=1e-6, dt_max=dt)
    budget = FE_BUDGET if budget is None else budget
    t_start = time.perf_counter()
    done = {"steps": 0, "t": 0.0}

    def guard(dt_step):
        done["steps"] += 1
        done["t"] += dt_step
        if time.perf_counter() - t_start > budget:
            raise BudgetExceeded(f"over the {budget:.0f} s budget after {done['steps']} steps, "
                                 f"t = {done['t']:.4g} s of {sch.t_end:.4g} s")

    hist, t_run, mem_run = measure(lambda: run(model, law, sch, tol=tol, max_iter=max_iter,
                                               progress=guard).arrays())
    costs = {"nodes": m.n_nodes, "cells": m.n_cells, "dofs": int(model.free.size),
             "candidates": model.contact.n, "time_build_s": t_build, "time_run_s": t_run,
             "mem_mb": max(mem_build, mem_run), "iterations": int(hist["iterations"].sum()),
             "steps": int(hist["time"].size - 1), "cutbacks": int(hist["cutbacks"].sum())}
    return hist, model, costs


def _hertz_at(hist, model, press):
    """FE force, contact radius (pressure moment) and profile error at the step nearest press."""
    i = int(np.argmin(np.abs(hist["press"] - press)))
    P = float(hist["force"][i, 2])
    cs = model.contact
    F = hist["fn"][i] * cs.area
    r = cs.r
    a_mom = math.sqrt(2.5 * np.sum(r ** 2 * F) / np.sum(F))     # int r^2 p dA = (2/5) a^2 P
    Es = E_MAT / (1 - NU_MAT ** 2)
    a_h = (3 * P * R_SPHERE / (4 * Es)) ** (1 / 3)
    a_area = math.sqrt(hist["contact_area"][i] / math.pi)
    p0 = 3 * P / (2 * math.pi * a_h ** 2)
    inner = r < 0.8 * a_h
    prof = np.sqrt(np.clip(1 - (r[inner] / a_h) ** 2, 0, None)) * p0
    prof_err = float(np.max(np.abs(hist["fn"][i][inner] - prof)) / p0) if inner.any() else \
        float("nan")
    # ring means (width 0.1 a): the smooth part of the profile error, without the node-to-node
    # scatter of fn = force / tributary area
    ring = []
    for lo in np.arange(0.0, 0.8, 0.1):
        m = (r >= lo * a_h) & (r < (lo + 0.1) * a_h)
        if m.any():
            ring.append(abs(float(np.mean(hist["fn"][i][m] - np.sqrt(np.clip(
                1 - (r[m] / a_h) ** 2, 0, None)) * p0))) / p0)
    ring_err = max(ring) if ring else float("nan")
    return {"P": P, "a_moment": a_mom, "a_area": a_area, "a_hertz": a_h,
            "a_err": a_mom / a_h - 1, "a_area_err": a_area / a_h - 1, "profile_err": prof_err,
            "profile_ring_err": ring_err,
            "P_err_peer": P / PEER_P.get(round(press, 2), float("nan")) - 1}


def fem_mesh(quick):
    """h_contact, h_far, r_refine against Hertz (frictionless, peer forces and a^3 = 3PR/4E*)."""
    law0 = lambda h: _coulomb(0.0, h)
    out = {}
    hs = [0.8, 0.57, 0.4, 0.28] + ([] if quick else [0.2])
    rows = []
    for h in hs:
        hist, model, c = fe_run({"h_contact": h, "r_refine": 3.0, "h_far": 1.5}, law0(h))
        row = {"h_contact": h, **c}
        for d in (0.10, 0.25):
            for k, v in _hertz_at(hist, model, d).items():
                row[f"{k}@{d:g}"] = v
        rows.append(row)
        print(f"  fem h_contact={h}: P(0.25)={row['P@0.25']:.4f} ({row['P_err_peer@0.25']:+.2%}"
              f" vs peer), a err {row['a_err@0.25']:+.2%}, {c['nodes']} nodes, "
              f"{c['time_build_s'] + c['time_run_s']:.1f} s", flush=True)
    ref = rows[-1]
    for row in rows:
        for d in (0.10, 0.25):
            row[f"P_err_finest@{d:g}"] = row[f"P@{d:g}"] / ref[f"P@{d:g}"] - 1
    coarse = rows[:-1]
    out["h_contact"] = {"rows": rows, "orders": [
        order(f"P(Δ = {d:g} mm) against the finest mesh", [r["h_contact"] for r in coarse],
              [abs(r[f"P_err_finest@{d:g}"]) for r in coarse], 2.0,
              "trilinear hexahedra: energy-norm O(h), force O(h^2) at best", "h_contact")
        for d in (0.10, 0.25)] + [
        order("contact radius a (pressure moment) against a^3 = 3PR/4E*",
              [r["h_contact"] for r in rows], [abs(r["a_err@0.25"]) for r in rows], 1.0,
              "the contact edge is resolved to one element: O(h)", "h_contact"),
        order("pressure profile, max nodal error for r < 0.8a", [r["h_contact"] for r in rows],
              [r["profile_err@0.25"] for r in rows], 1.0, "nodal tractions, O(h)",
              "h_contact"),
        order("pressure profile, ring-mean error for r < 0.8a", [r["h_contact"] for r in rows],
              [r["profile_ring_err@0.25"] for r in rows], 1.0, "nodal tractions, O(h)",
              "h_contact")],
        "reference": "peer P (FElupe/CalculiX, full sphere) 0.297 N at 0.10 mm, 1.231 N at "
                     "0.25 mm; Hertz a^3 = 3PR/(4E*) with the FE's own P; orders against "
                     "the finest mesh"}
    # uniform refinement: every size scaled together (r_refine fixed)
    scales = [2.0, 2 ** 0.5] + ([1.0] if quick else [1.0, 2 ** -0.5])
    rows = []
    for sc in scales:
        mesh = {"h_contact": round(0.2 * sc, 4), "r_refine": 3.0, "h_far": round(1.5 * sc, 4)}
        hist, model, c = fe_run(mesh, law0(mesh["h_contact"]))
        row = {"scale": sc, **mesh, **c}
        for d in (0.10, 0.25):
            for k, v in _hertz_at(hist, model, d).items():
                row[f"{k}@{d:g}"] = v
        rows.append(row)
    orders_u = []
    for d in (0.10, 0.25):
        P = [r_[f"P@{d:g}"] for r_ in rows]
        for r_ in rows:
            r_[f"P_err_finest@{d:g}"] = r_[f"P@{d:g}"] / P[-1] - 1
        # three finest grids, constant ratio sqrt(2): p = ln((P1-P2)/(P2-P3)) / ln(sqrt 2)
        p3 = float("nan")
        if len(P) >= 3 and (P[-2] - P[-1]) != 0 and (P[-3] - P[-2]) / (P[-2] - P[-1]) > 0:
            p3 = math.log((P[-3] - P[-2]) / (P[-2] - P[-1])) / math.log(2 ** 0.5)
        rows[-1][f"p_three_grid@{d:g}"] = p3
        orders_u.append(order(f"P(Δ = {d:g} mm), uniform refinement, against the finest",
                              [r_["h_contact"] for r_ in rows[:-1]],
                              [abs(r_[f"P_err_finest@{d:g}"]) for r_ in rows[:-1]], 2.0,
                              "trilinear hexahedra: force O(h^2) at best", "h (all sizes)"))
        orders_u.append({"name": f"P(Δ = {d:g} mm), uniform refinement, three finest grids",
                         "knob": "h (all sizes)", "observed": p3, "expected": 2.0,
                         "why": "Richardson: ln((P1 - P2)/(P2 - P3)) / ln(√2)"})
    # the scatter of unstructured meshes: sizes perturbed by a few per cent
    jit = []
    for sc in (0.95, 1.0, 1.05):
        mesh = {"h_contact": round(0.2 * sc, 4), "r_refine": 3.0, "h_far": round(1.5 * sc, 4)}
        hist, model, c = fe_run(mesh, law0(mesh["h_contact"]))
        jit.append({"scale": sc, **mesh, "nodes": c["nodes"],
                    "P@0.1": _hertz_at(hist, model, 0.10)["P"],
                    "P@0.25": _hertz_at(hist, model, 0.25)["P"]})
    spread = {f"{d:g}": float((max(j[f"P@{d:g}"] for j in jit) - min(j[f"P@{d:g}"] for j in jit))
                              / np.mean([j[f"P@{d:g}"] for j in jit])) for d in (0.10, 0.25)}
    out["uniform"] = {"rows": rows, "orders": orders_u, "jitter": jit, "jitter_spread": spread,
                      "reference": "the finest row; h_contact = 0.2 × scale, h_far = 1.5 × "
                                   "scale, r_refine = 3 mm, frictionless"}
    print("  fem uniform: " + ", ".join(f"s={r_['scale']:.2f} P {r_['P@0.25']:.5f}"
                                        for r_ in rows), flush=True)
    # the preset meshes and a globally refined reference (the far field matters for P)
    series = [(pr, _cfg({"preset": pr})["fem"]["mesh"]) for pr in PRESET_NAMES]
    if not quick:
        series.append(("reference", {"h_contact": 0.2, "r_refine": 5.0, "h_far": 0.75}))
    rows = []
    for label, mesh in series:
        hist, model, c = fe_run(mesh, law0(mesh["h_contact"]))
        row = {"mesh": label, **mesh, **c}
        for d in (0.10, 0.25):
            for k, v in _hertz_at(hist, model, d).items():
                row[f"{k}@{d:g}"] = v
        rows.append(row)
    for row in rows:
        for d in (0.10, 0.25):
            row[f"P_err_ref@{d:g}"] = row[f"P@{d:g}"] / rows[-1][f"P@{d:g}"] - 1
    out["global"] = {"rows": rows, "reference": f"the last row ({rows[-1]['mesh']}: "
                                                f"{json.dumps(series[-1][1])})"}
    print("  fem global mesh: " + ", ".join(f"{r['mesh']} {r['P_err_ref@0.25']:+.2%}"
                                            for r in rows), flush=True)
    hb = 0.4 if quick else 0.2
    for knob, vals, base in (("h_far", [3.0, 2.0, 1.5] + ([] if quick else [1.0]),
                              {"h_contact": hb, "r_refine": 3.0}),
                             ("r_refine", [1.5, 2.0, 3.0] + ([] if quick else [4.0]),
                              {"h_contact": hb, "h_far": 1.5})):
        rows = []
        for v in vals:
            mesh = dict(base, **{knob: v})
            hist, model, c = fe_run(mesh, law0(hb))
            row = {knob: v, **c}
            for d in (0.10, 0.25):
                for k, x in _hertz_at(hist, model, d).items():
                    row[f"{k}@{d:g}"] = x
            rows.append(row)
        ref = rows[-1] if knob == "r_refine" else rows[-1]
        for row in rows:
            row["P_err_ref@0.25"] = row["P@0.25"] / ref["P@0.25"] - 1
            row["P_err_ref@0.1"] = row["P@0.1"] / ref["P@0.1"] - 1
        out[knob] = {"rows": rows, "reference": f"the last row ({knob} = {vals[-1]}), "
                                                 f"h_contact = {hb} mm"}
        print(f"  fem {knob}: P(0.25) spread "
              f"{max(abs(r['P_err_ref@0.25']) for r in rows):.2%}", flush=True)
    return out


def _stick_radius(hist, model, i):
    from meso_macro.friction.laws import stick_slip
    cs = model.contact
    st = np.column_stack([hist["ft"][i], hist["R"][i]])
    kind = stick_slip(st, hist["fn"][i])
    f = 2.0 if cs.half else 1.0
    c = math.sqrt(f * cs.area[kind == 1].sum() / math.pi)
    a = math.sqrt(f * cs.area[kind > 0].sum() / math.pi)
    return c, a


def fem_cattaneo(quick):
    """Cattaneo–Mindlin (Coulomb mu = 0.5, constant press 0.25 mm): stick radius, spring, mu."""
    mu = 0.5
    hs = [0.57, 0.4] + ([] if quick else [0.28, 0.2])
    rows = []
    G = E_MAT / (2 * (1 + NU_MAT))
    for h in hs:
        try:
            hist, model, c = fe_run({"h_contact": h, "r_refine": 3.0, "h_far": 1.5},
                                    _coulomb(mu, h), slide=0.4, dt=0.05, n_press=10)
        except Exception as e:
            rows.append({"h_contact": h, "error": f"{type(e).__name__}: {str(e)[:200]}"})
            print(f"  fem CM h={h}: {rows[-1]['error']}", flush=True)
            continue
        sl = hist["plate_x"] > 0
        Q = hist["force"][:, 0]
        P = hist["force"][:, 2]
        i0 = int(np.flatnonzero(~sl)[-1])
        _, a0 = _stick_radius(hist, model, i0)
        P0 = P[i0]
        ratio = Q / (mu * P)
        row = {"h_contact": h, **c, "a_fe": a0}
        springs = {}
        for target in (0.3, 0.6):
            j = int(np.argmax(sl & (ratio >= target)))
            jm = j - 1
            w = (target - ratio[jm]) / (ratio[j] - ratio[jm])
            cj, _ = _stick_radius(hist, model, j)
            cm, _ = _stick_radius(hist, model, jm)
            c_fe = cm + w * (cj - cm)
            c_cm = a0 * (1 - target) ** (1 / 3)
            X = hist["plate_x"][jm] + w * (hist["plate_x"][j] - hist["plate_x"][jm])
            d_cm = 3 * mu * P0 * (2 - NU_MAT) / (16 * G * a0) * (1 - (1 - target) ** (2 / 3))
            springs[target] = (X - d_cm) / (target * mu * P0)          # compliance mm/N
            row[f"c_err_elems@{target:g}"] = (c_fe - c_cm) / h
            row[f"c_err@{target:g}"] = (c_fe - c_cm) / a0
        row["spring_spread"] = abs(springs[0.6] - springs[0.3]) / (0.5 * (springs[0.6] +
                                                                          springs[0.3]))
        row["compliance_mm_per_N"] = 0.5 * (springs[0.6] + springs[0.3])
        row["gross_mu_err"] = float(abs(Q[-1] / P[-1] - mu) / mu)
        rows.append(row)
        print(f"  fem CM h={h}: stick radius err {row['c_err_elems@0.3']:+.2f}/"
              f"{row['c_err_elems@0.6']:+.2f} elements, spring spread "
              f"{row['spring_spread']:.1%}, gross |Q/P-mu|/mu {row['gross_mu_err']:.1e}",
              flush=True)
    ok = [r for r in rows if "error" not in r]
    return {"rows": rows, "orders": [order(
        "stick-zone radius at Q/muP = 0.6 against c = a (1 - Q/muP)^(1/3)",
        [r["h_contact"] for r in ok], [abs(r["c_err@0.6"]) for r in ok], 1.0,
        "a zone boundary resolved to one element: O(h)", "h_contact")],
        "reference": "Cattaneo–Mindlin with the FE's own a and P (Coulomb mu = 0.5, "
                     "alpha_n = alpha_t = 100 E/h, press 0.25 mm); the plate displacement "
                     "minus the CM displacement should be a linear spring"}


#: Sliding distance of the dt-reference run (mm), shared with the localize study.
SLIDE_REF = {True: 0.3, False: 0.4}


def fem_dt(quick):
    """Sliding time step against a reference with an 8x finer step (friction-force history)."""
    law = _fitted_law()
    slide = SLIDE_REF[quick]
    ref_dt = 0.1 / 8
    dts = [0.4, 0.2, 0.1, 0.05] + ([] if quick else [0.025])
    href, _, cref = fe_run(None, law, n_press=5, slide=slide, dt=ref_dt, keep=True)
    tr, Fr = href["time"], href["force"][:, 0]
    scale = float(np.max(np.abs(Fr)))
    rows = []
    for dt in dts:
        try:
            h, _, c = fe_run(None, law, n_press=5, slide=slide, dt=dt)
        except Exception as e:
            rows.append({"dt": dt, "error": f"{type(e).__name__}: {str(e)[:200]}"})
            continue
        sl = h["plate_x"] > 0
        e = np.abs(h["force"][sl, 0] - np.interp(h["time"][sl], tr, Fr))
        rows.append({"dt": dt, **c, "err_max": float(e.max() / scale),
                     "err_end": float(abs(h["force"][-1, 0] - Fr[-1]) / abs(Fr[-1])),
                     "time_ratio": float("nan")})
    ok = [r for r in rows if "error" not in r]
    t_def = next((r["time_run_s"] for r in ok if r["dt"] == 0.1), float("nan"))
    for r in ok:
        r["time_ratio"] = r["time_run_s"] / t_def
    print(f"  fem dt: err at 0.1 s = "
          f"{next((r['err_max'] for r in ok if r['dt'] == 0.1), float('nan')):.2e}", flush=True)
    return {"rows": rows, "ref": {"dt": ref_dt, **cref}, "orders": [order(
        "friction force history, max error", [r["dt"] for r in ok],
        [r["err_max"] for r in ok], 1.0, "backward Euler: first order in dt", "dt")],
        "reference": f"dt = {ref_dt} s (8x finer than the default 0.1 s), fitted subloading "
                     f"law, fast mesh, press 0.25 mm, slide {slide} mm",
        "history": {"time": tr.tolist(), "Fx": Fr.tolist()}}


def fem_newton(quick):
    """Newton tolerance: friction-force error against tol = 1e-12, iterations, time."""
    law = _fitted_law()
    slide = 0.3
    tols = [1e-3, 1e-4, 1e-6, 1e-8, 1e-10] + ([] if quick else [1e-12])
    runs = {}
    for tol in tols:
        try:
            h, _, c = fe_run(None, law, n_press=5, slide=slide, dt=0.1, tol=tol)
            runs[tol] = (h, c)
        except Exception as e:   # a tolerance below round-off: report, do not crash
            runs[tol] = (None, {"error": f"{type(e).__name__}: {str(e)[:160]}"})
    ok = [t for t in tols if runs[t][0] is not None]
    if not ok:
        return {"rows": [{"tol": t, **runs[t][1]} for t in tols],
                "reference": "none: every run failed"}
    ref = runs[min(ok)][0]
    scale = float(np.max(np.abs(ref["force"][:, 0])))
    rows = []
    for tol in tols:
        h, c = runs[tol]
        row = {"tol": tol, **c}
        if h is not None:
            n = min(h["time"].size, ref["time"].size)
            row["err_max"] = float(np.max(np.abs(h["force"][:n, 0] - ref["force"][:n, 0])) /
                                   scale) if np.allclose(h["time"][:n], ref["time"][:n]) else \
                float(np.max(np.abs(h["force"][:, 0] - np.interp(h["time"], ref["time"],
                                                                  ref["force"][:, 0]))) / scale)
            res = [r_ for rs in h["residuals"] for r_ in rs]
            row["final_residual_max"] = float(np.max(h["residual"]))
        rows.append(row)
    print("  fem newton: iterations " + ", ".join(f"{r['tol']:.0e}:{r.get('iterations')}"
                                                   for r in rows), flush=True)
    return {"rows": rows, "reference": f"tol = {min(ok):.0e}; fitted subloading law, fast "
                                       "mesh, press 0.25 mm, slide 0.3 mm, dt 0.1 s"}


def fem_alpha_n(quick):
    """Penalty alpha_n (Coulomb mu = 0.5): force, penetration, iterations."""
    h = FAST_MESH["h_contact"]
    factors = [10, 30, 100, 300, 1000] + ([] if quick else [10000])
    rows = []
    for fct in factors:
        try:
            hist, _, c = fe_run(None, _coulomb(0.5, h, fct), n_press=5, slide=0.3, dt=0.1)
        except Exception as e:
            rows.append({"factor": fct, "alpha_n": fct * E_MAT / h,
                         "error": f"{type(e).__name__}: {str(e)[:160]}"})
            continue
        i = int(np.flatnonzero(hist["plate_x"] == 0)[-1])
        rows.append({"factor": fct, "alpha_n": fct * E_MAT / h, **c,
                     "P": float(hist["force"][i, 2]), "Q_end": float(hist["force"][-1, 0]),
                     "p_max_over_press": float(np.max(hist["p"]) / 0.25)})
    ok = [r for r in rows if "P" in r]
    if not ok:
        return {"rows": rows, "reference": "none: every run failed"}
    ref = ok[-1]
    for r in ok:
        r["P_err"] = r["P"] / ref["P"] - 1
    print("  fem alpha_n: " + ", ".join(f"x{r['factor']}: P {r.get('P_err', float('nan')):+.2%}"
                                         f" it {r.get('iterations')}" for r in rows), flush=True)
    return {"rows": rows, "orders": [order(
        "P against the stiffest penalty", [r["alpha_n"] for r in ok[:-1]],
        [abs(r["P_err"]) for r in ok[:-1]], -1.0, "penalty: penetration p = fn/alpha_n",
        "alpha_n")], "reference": f"alpha_n = {ref['factor']} E/h; Coulomb mu = 0.5, fast "
                                  "mesh, press 0.25 mm in 5 steps, slide 0.3 mm"}


def fem_half(quick):
    """Half against full model: frictionless P and the sliding friction-force history."""
    rows = []
    law = _fitted_law()
    meshes = [FAST_MESH] + ([] if quick else [{"h_contact": 0.2, "r_refine": 3.0,
                                               "h_far": 1.5}])
    for mesh in meshes:
        res = {}
        try:
            for half in (True, False):
                hp, model, cp = fe_run(mesh, _coulomb(0.0, mesh["h_contact"]), half=half)
                hs, _, cs = fe_run(mesh, law, n_press=5, slide=0.3, dt=0.1, half=half)
                res[half] = (hp, hs, cp, cs, model)
        except Exception as e:
            rows.append({"h_contact": mesh["h_contact"],
                         "error": f"{type(e).__name__}: {str(e)[:200]}"})
            continue
        (hp1, hs1, cp1, cs1, m1), (hp2, hs2, cp2, cs2, m2) = res[True], res[False]
        P1 = _hertz_at(hp1, m1, 0.25)["P"]
        P2 = _hertz_at(hp2, m2, 0.25)["P"]
        n = min(hs1["time"].size, hs2["time"].size)
        scale = float(np.max(np.abs(hs2["force"][:, 0])))
        rows.append({"h_contact": mesh["h_contact"], "P_half": P1, "P_full": P2,
                     "P_diff": P1 / P2 - 1,
                     "Fx_diff_max": float(np.max(np.abs(hs1["force"][:n, 0] -
                                                        hs2["force"][:n, 0])) / scale),
                     "Fy_full_max_over_Fx": float(np.max(np.abs(hs2["force"][:, 1])) / scale),
                     "nodes_half": cp1["nodes"], "nodes_full": cp2["nodes"],
                     "time_half_s": cp1["time_build_s"] + cs1["time_run_s"],
                     "time_full_s": cp2["time_build_s"] + cs2["time_run_s"],
                     "mem_half_mb": max(cp1["mem_mb"], cs1["mem_mb"]),
                     "mem_full_mb": max(cp2["mem_mb"], cs2["mem_mb"])})
        r = rows[-1]
        r["time_ratio_full_over_half"] = r["time_full_s"] / r["time_half_s"]
        print(f"  fem half/full h={mesh['h_contact']}: P diff {r['P_diff']:+.2%}, Fx diff "
              f"{r['Fx_diff_max']:.2%}, time x{r['time_ratio_full_over_half']:.1f}", flush=True)
    return {"rows": rows, "reference": "the full model (the half model's symmetry plane "
                                       "y = 0 is exact for sliding along x)"}


def part_fem(quick):
    if not _fem_ready():
        return {"skipped": "meso_macro.fem.analysis is not importable"}
    out = {}
    for name, fn in (("mesh", fem_mesh), ("cattaneo", fem_cattaneo), ("dt", fem_dt),
                     ("newton", fem_newton), ("alpha_n", fem_alpha_n), ("half", fem_half)):
        t0 = time.perf_counter()
        try:
            out[name] = fn(quick)
        except Exception as e:            # keep the other studies
            import traceback
            traceback.print_exc()
            out[name] = {"failed": f"{type(e).__name__}: {e}"}
        out[name]["_wall_s"] = time.perf_counter() - t0
    _MODELS.clear()
    p = presets_fem(quick, out)
    if p is not None:
        out["presets"] = {"fem": p}
    return out


# ============================================================================ localize
def part_localize(quick):
    """Time-step sub-sampling of the FE history (localize.subsample) against the full one."""
    if not _fem_ready():
        return {"skipped": "meso_macro.fem.analysis is not importable"}
    from meso_macro.meso.asperities import AsperityParams
    from meso_macro.meso.kernel import drive, new_state
    from meso_macro.meso.surface import surface_from_config
    law = _fitted_law()
    slide = SLIDE_REF[quick]
    hist, model, c = fe_run(None, law, n_press=5, slide=slide, dt=0.1 / 8, keep=True)
    cfg = _cfg()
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

        (ft_full, _, _), t_full, _ = measure(loc, fn, u, repeat=3)
        scale = float(np.max(np.linalg.norm(ft_full, axis=1)))
        # keep every step where this node's contact status changes (and the one before), so
        # that no increment carries displacement accumulated out of contact
        on = fn > 0
        change = np.flatnonzero(on[1:] != on[:-1])
        for k in (1, 2, 4, 8, 16, 32):
            idx = np.unique(np.r_[np.arange(0, T, k), T - 1])       # as stages/localize.py
            (ft, _, _), t, mem = measure(loc, fn[idx], u[idx], repeat=3)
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
        orders.append(order(f"meso friction stress at {name}, max error, contact-aware "
                            "subsample", [r_["subsample"] for r_ in sel],
                            [r_["err_max_aware"] for r_ in sel], 1.0,
                            "increments of u applied at the new fn: first order in the step",
                            "k"))
    print("  localize: err at k=8: " + ", ".join(
        f"{r_['point']} {r_['err_max']:.1e}" for r_ in rows if r_["subsample"] == 8), flush=True)
    out = {"rows": rows, "orders": orders, "fem": c,
            "reference": f"the full FE history (dt = 0.0125 s, {T} steps; fitted subloading "
                         f"law, fast mesh, press 0.25 mm, slide {slide} mm), N = 1e4 surface"}
    p = presets_localize(quick)
    if p is not None:
        out["presets"] = {"localize": p}
    return out


# ============================================================================ presets
SCENE = {
    "surface": {"rz": 0.020, "beta": 0.010, "seed": 0},
    "material": {"E": 1.5, "nu": 0.49, "tau": 0.4},
    "nft": {"fn": [0.01, 0.025, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3], "u_max": 0.02},
    "fit": {"fn_ref": 0.25},
    "fem": {"radius": 11.0, "press": 0.25, "velocity": 0.1, "slide": 1.0,
            "law": {"type": "subloading"}},
    "localize": {"points": {"center": [0.0, 0.0], "middle": [0.8, 0.0], "edge": [1.4, 0.0]}},
}


def scene_file(quick):
    """The paper scene (rz = 20 um, press 0.25 mm) with only physical keys, so that the
    preset decides every numerical one."""
    import yaml
    sc = json.loads(json.dumps(SCENE))
    if quick:
        sc["fem"]["slide"] = 0.3
    p = WORK / ("scene-quick.yaml" if quick else "scene.yaml")
    p.write_text("# bench/accuracy.py: paper scene, physics only (numerics from --preset)\n"
                 + yaml.safe_dump(sc, sort_keys=False))
    return p


def _preset_cfg(preset, quick):
    from meso_macro.config import load_config
    return load_config(scene_file(quick), preset=preset)


#: Wall-time limit of one ``mmc <stage>`` process of the preset table (s).
STAGE_TIMEOUT = float(os.environ.get("MMC_BENCH_STAGE_TIMEOUT", "900"))


def _stage(stage, preset, quick, *extra):
    out = WORK / f"{stage}-{preset}{'-quick' if quick else ''}.h5"
    argv = [MMC, stage, str(scene_file(quick)), "--preset", preset, "-q", "-o", str(out),
            *extra]
    rc, wall, mem, log = run_process(argv, timeout=STAGE_TIMEOUT)
    if rc != 0:
        why = f"killed after {STAGE_TIMEOUT:.0f} s" if rc == -9 else f"exited {rc}"
        raise RuntimeError(f"mmc {stage} --preset {preset} {why}: {log.strip()[-300:]}")
    return out, wall, mem


def _settings(cfg, keys):
    out = {}
    for k in keys:
        v = cfg
        for part in k.split("."):
            v = v[part]
        out[k] = v
    return out


def presets_nft(quick, kstudy):
    """Stage cost from ``mmc nft`` (best of 2); error: the standard error of the preset's
    K-realization mean of mu_ss, sigma/sqrt(K) with sigma per level from the K study's pool
    (its own few realizations would estimate sigma poorly)."""
    import h5py
    res = {}
    sig = np.asarray(kstudy["sigma_rel"])
    for pr in PRESET_NAMES:
        out, wall, mem = _stage("nft", pr, quick)
        _, wall2, _ = _stage("nft", pr, quick)
        wall = min(wall, wall2)
        with h5py.File(out, "r") as f:
            mu = f["mu_ss"][()]
            fn = f["fn"][()]
        K = mu.shape[1]
        cfg = _preset_cfg(pr, quick)
        if cfg["surface"]["n"] == BASE_N and list(fn) == list(kstudy["fn"]):
            rse = sig / math.sqrt(K)
        else:
            rse = mu.std(axis=1, ddof=1) / math.sqrt(K) / mu.mean(axis=1)
        i = int(np.nanargmax(rse))
        ir = int(np.argmin(np.abs(fn - 0.25)))
        res[pr] = {"error": f"μ_ss ±{pct_s(rse[i])} (1σ of the K = {K} mean, worst level "
                            f"{fn[i]:g} MPa), ±{pct_s(rse[ir])} at 0.25 MPa",
                   "time_s": round(wall, 2), "mem_mb": round(mem, 1),
                   "rel_se": rse.tolist(), "settings": _settings(
                       cfg, ("surface.n", "nft.realizations", "nft.n_u"))}
        print(f"  preset nft {pr}: {res[pr]['error']}, {wall:.1f} s, {mem:.0f} MB", flush=True)
    return res


def pct_s(v):
    if not math.isfinite(v):
        return "–"
    return f"{100 * v:.2f} %" if abs(v) >= 1e-4 else f"{100 * v:.1e} %"


def presets_fit(quick):
    """Stage cost from ``mmc fit``; error: parameter spread over surface seeds (1 sigma) and
    the backward-Euler step bias of r (Richardson against 4x the substeps)."""
    from meso_macro.stages.nft import campaign_from_config as campaign
    res = {}
    S = 6 if quick else 16
    for pr in PRESET_NAMES:
        nft = WORK / f"nft-{pr}{'-quick' if quick else ''}.h5"
        if not nft.exists():
            _stage("nft", pr, quick)
        out, wall, mem = _stage("fit", pr, quick, "--nft", str(nft))
        _, wall2, _ = _stage("fit", pr, quick, "--nft", str(nft))
        wall = min(wall, wall2)
        cfg = _preset_cfg(pr, quick)
        ss = cfg["fit"]["substeps"]
        P = []
        for seed in range(S):
            c = json.loads(json.dumps(cfg))
            c["surface"]["seed"] = 1000 + seed
            r = campaign(c)
            P.append(_params(_identify(r, substeps=ss)))
        spread = {k: float(np.std([p[k] for p in P], ddof=1) / np.mean([p[k] for p in P]))
                  for k in FIT_KEYS}
        fine = _params(_identify(r, substeps=4 * ss))
        step = {k: (P[-1][k] - fine[k]) / fine[k] * 4 / 3 for k in FIT_KEYS}
        w = max(spread, key=spread.get)
        ws = max(step, key=lambda k: abs(step[k]))
        res[pr] = {"error": f"{w} ±{pct_s(spread[w])} (1σ over seeds; αn ±"
                            f"{pct_s(spread['alpha_n'])}, b ±{pct_s(spread['b'])}), step bias "
                            f"{ws} {pct_s(abs(step[ws]))}",
                   "time_s": round(wall, 2), "mem_mb": round(mem, 1), "spread": spread,
                   "step_bias": step, "settings": _settings(
                       cfg, ("surface.n", "nft.realizations", "nft.n_u", "fit.substeps"))}
        print(f"  preset fit {pr}: {res[pr]['error']}, {wall:.1f} s, {mem:.0f} MB", flush=True)
    return res


def _stage_ready(stage):
    return (ROOT / "meso_macro" / "stages" / f"{stage}.py").exists()


def _upstream(stage, preset, quick):
    """The preset's nft/fit artifact, made if missing."""
    q = "-quick" if quick else ""
    nft = WORK / f"nft-{preset}{q}.h5"
    if not nft.exists():
        _stage("nft", preset, quick)
    if stage == "nft":
        return nft
    fit = WORK / f"fit-{preset}{q}.h5"
    if not fit.exists():
        _stage("fit", preset, quick, "--nft", str(nft))
    return fit


def _dt_error(studies, dt):
    """Fx(t) error of the dt study at ``dt`` (log-log interpolation), or None."""
    rows = [r for r in studies.get("dt", {}).get("rows", []) if "err_max" in r]
    if len(rows) < 2:
        return None
    x = np.log([r["dt"] for r in rows])
    y = np.log([max(r["err_max"], 1e-300) for r in rows])
    o = np.argsort(x)
    return float(np.exp(np.interp(math.log(dt), x[o], y[o], left=None, right=None)))


def presets_fem(quick, studies=None):
    """Stage cost from ``mmc fem`` on the paper scene; error: the preset mesh's P(0.25 mm)
    against the globally refined mesh (frictionless study), the dt study's Fx(t) error at the
    preset's dt, and the preset's Fx(t) against the fine preset's run."""
    import h5py
    studies = studies or {}
    glob = {r["mesh"]: r for r in studies.get("mesh", {}).get("global", {}).get("rows", [])}
    if not _stage_ready("fem"):
        return None
    runs, res = {}, {}
    for pr in PRESET_NAMES:
        if quick and pr == "fine":
            continue
        fit = _upstream("fit", pr, quick)
        try:
            out, wall, mem = _stage("fem", pr, quick, "--fit", str(fit))
        except Exception as e:
            res[pr] = {"error": f"failed: {str(e)[-300:]}", "time_s": float("nan"),
                       "mem_mb": float("nan")}
            print(f"  preset fem {pr}: {res[pr]['error']}", flush=True)
            continue
        with h5py.File(out, "r") as f:
            runs[pr] = {k: f[k][()] for k in ("time", "press", "plate_x", "force")}
        runs[pr].update(time_s=wall, mem_mb=mem)
        print(f"  preset fem {pr}: {wall:.1f} s, {mem:.0f} MB", flush=True)
    ref = runs.get("fine") or runs.get("default")
    if ref is None:
        return res
    scale = float(np.max(np.abs(ref["force"][:, 0])))
    for pr, r in runs.items():
        i = int(np.flatnonzero(r["plate_x"] == 0)[-1])
        P = float(r["force"][i, 2])
        sl = r["plate_x"] > 0
        cfg = _preset_cfg(pr, quick)
        parts = []
        if pr in glob:
            parts.append(f"mesh: P(0.25 mm) {glob[pr]['P_err_ref@0.25'] * 100:+.2f} % vs "
                         "refined")
        de = _dt_error(studies, cfg["fem"]["dt"])
        if de is not None:
            parts.append(f"dt: Fx(t) {pct_s(de)}")
        txt = "; ".join(parts + [f"P {(P / PEER_P[0.25] - 1) * 100:+.2f} % vs peer"])
        if r is not ref:
            e = np.max(np.abs(r["force"][sl, 0] - np.interp(r["time"][sl], ref["time"],
                                                            ref["force"][:, 0]))) / scale
            txt += (f"; Fx(t) within {pct_s(e)} of "
                    f"{'fine' if ref is runs.get('fine') else 'default'}")
        res[pr] = {"error": txt, "time_s": round(r["time_s"], 2),
                   "mem_mb": round(r["mem_mb"], 1), "P": P}
    return res


def presets_localize(quick):
    import h5py
    if not (_stage_ready("localize") and _stage_ready("fem")):
        return None
    res, runs = {}, {}
    for pr in PRESET_NAMES:
        fem = WORK / f"fem-{pr}{'-quick' if quick else ''}.h5"
        if (quick and pr == "fine") or not fem.exists():
            continue
        nft = _upstream("nft", pr, quick)
        try:
            out, wall, mem = _stage("localize", pr, quick, "--fem", str(fem), "--nft",
                                    str(nft))
            _, wall2, _ = _stage("localize", pr, quick, "--fem", str(fem), "--nft", str(nft))
            wall = min(wall, wall2)
        except Exception as e:
            res[pr] = {"error": f"failed: {str(e)[-300:]}", "time_s": float("nan"),
                       "mem_mb": float("nan")}
            continue
        with h5py.File(out, "r") as f:
            clo = {k: float(f["points"][k].attrs["closure"]) for k in f["points"]}
        worst = max(clo, key=clo.get)
        res[pr] = {"error": f"loop closure (meso vs macro friction: the model, not the "
                            f"numerics) {pct_s(clo[worst])} at {worst}, "
                            f"{pct_s(clo.get('center', float('nan')))} at center",
                   "time_s": round(wall, 2), "mem_mb": round(mem, 1), "closure": clo}
        print(f"  preset localize {pr}: {res[pr]['error']}, {wall:.1f} s", flush=True)
    return res


# ============================================================================ driver
def run_parts(parts, quick, results):
    t_all = time.perf_counter()
    for part in parts:
        t0 = time.perf_counter()
        print(f"[{part}]", flush=True)
        fn = globals()[f"part_{part}"]
        results[part] = fn(quick)
        results[part]["_wall_s"] = time.perf_counter() - t0
        results[part]["_quick"] = quick
        print(f"[{part}] {results[part]['_wall_s']:.1f} s", flush=True)
    return time.perf_counter() - t_all


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="smaller sweeps (about 3 minutes)")
    ap.add_argument("--only", default=",".join(PARTS),
                    help="comma list of parts to (re)measure: " + ",".join(PARTS))
    ap.add_argument("--report-only", action="store_true",
                    help="redraw docs/accuracy.md and the plots from the JSON")
    ap.add_argument("--json", default=str(OUT / "accuracy.json"))
    args = ap.parse_args(argv)
    parts = [p.strip() for p in args.only.split(",") if p.strip()]
    bad = [p for p in parts if p not in PARTS]
    if bad:
        ap.error(f"unknown part(s) {bad}; choose from {','.join(PARTS)}")
    jpath = Path(args.json)
    results = json.loads(jpath.read_text()) if jpath.exists() else {}
    if not args.report_only:
        OUT.mkdir(parents=True, exist_ok=True)
        WORK.mkdir(parents=True, exist_ok=True)
        cmd = "python bench/accuracy.py " + " ".join(shlex.quote(a) for a in (argv or sys.argv[1:]))
        meta = {"command": cmd.strip(), "date": _dt.datetime.now(_dt.timezone.utc)
                .strftime("%Y-%m-%d %H:%M UTC"), "machine": machine(), "quick": args.quick,
                "parts": parts}
        wall = run_parts(parts, args.quick, results)
        meta["wall_s"] = wall
        runs = results.setdefault("_runs", [])
        runs.append(meta)
        results["_runs"] = runs[-10:]
        jpath.write_text(json.dumps(results, indent=1, default=float))
        print(f"wrote {jpath} ({wall:.0f} s)")
    import report_accuracy
    report_accuracy.render(results, DOCS, FIGS, OUT / "presets.json")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    main()
