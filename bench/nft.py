"""Benchmark of the mesoscale model and the ``nft`` stage.  Not a test.

    python -m bench.nft [--quick] [--no-cli] [--json bench/out/nft.json]

Measures, in one run on the same machine:

* asperity updates per second of the incremental stick/slip kernel (numba), serial on one
  core (``numba.set_num_threads(1)``) and ``prange`` on all cores, for three regimes at
  N ~ 1e5: the NFT path at fn = 0.25 MPa (13 % of the asperities touch), every asperity in
  contact and sticking, every asperity in contact and sliding; and the NFT path at N ~ 1e7
  (working set far beyond the caches);
* the same incremental work in plain numpy (vectorised over asperities, one step at a time);
* a STREAM-triad-like probe ``a = b + s c`` (numba, serial and parallel) at the kernel's working
  set sizes: its bandwidth and the fraction of it the kernel achieves.  STREAM counting: an
  asperity update moves 40 B (reads z 8 B and q 16 B, writes q 16 B; 24 B for an asperity out
  of contact, whose q is only written); a triad element 24 B;
* the exact NFT path per realization (heights + normal solve + sorted-onset path, 8 levels);
* the whole campaign N ~ 1e5 x 8 levels x 10 realizations: the library ``campaign`` (exact
  and incremental), the plain-numpy computation of the same campaign (numpy normal solve and
  numpy incremental steps) and, if the CLI exists, the whole process ``mmc nft``;
* peak resident memory (``resource.getrusage``).

Kernel timings are the best of 5 repeats (the machine is shared: other processes only ever
slow a run down); campaign and process timings are single runs (median of 3 for the process).
"""

from __future__ import annotations

import argparse
import math
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit, prange

from bench import harness
from meso_macro.config import resolve
from meso_macro.meso import kernel
from meso_macro.meso.asperities import AsperityParams
from meso_macro.meso.exact import exact_path
from meso_macro.meso.nft import sliding_points
from meso_macro.stages.nft import campaign_from_config as campaign
from meso_macro.meso.normal import solve_d
from meso_macro.meso.surface import heights

ROOT = harness.ROOT

BYTES_UPDATE = 40      # z read 8 B + q read 16 B + q write 16 B (every asperity: branch-free)
BYTES_TRIAD = 24       # b, c read + a write, 8 B each (STREAM convention)


# ------------------------------------------------------------------ timing helpers
def best_time(fn, repeats=5, min_time=0.1):
    """Best (minimum) wall time of ``fn()`` over ``repeats`` runs, each repeated to last
    >= ``min_time``: the robust estimator of throughput on a shared machine."""
    fn()
    reps = 1
    while True:
        t = time.perf_counter()
        for _ in range(reps):
            fn()
        dt = time.perf_counter() - t
        if dt >= min_time or reps > 1 << 20:
            break
        reps *= 2
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(reps):
            fn()
        times.append((time.perf_counter() - t) / reps)
    return min(times)


# ------------------------------------------------------------------ the bandwidth probe
@njit(cache=True)
def _triad_serial(a, b, c, s):
    for i in range(a.shape[0]):
        a[i] = b[i] + s * c[i]


@njit(cache=True, parallel=True)
def _triad_parallel(a, b, c, s):
    for i in prange(a.shape[0]):
        a[i] = b[i] + s * c[i]


# ------------------------------------------------------------------ plain numpy reference
def numpy_update(q, z, d, du, p):
    """The stick/slip law of kernel.update in plain numpy (same arithmetic, vectorised)."""
    delta = z - d
    on = delta > 0.0
    dp = np.where(on, delta, 0.0)
    k = 8.0 * p.G_star * np.sqrt(p.beta * dp)
    c = p.tau * math.pi * p.beta * dp
    qs = q + k[:, None] * du[None, :]
    qs[~on] = 0.0
    nrm = np.sqrt(np.einsum("ij,ij->i", qs, qs))
    slide = nrm > c
    qs[slide] *= (c[slide] / nrm[slide])[:, None]
    q[...] = qs
    return q.sum(axis=0) / p.area, math.pi * p.beta * dp.sum() / p.area


def numpy_solve_d(z, fn, p, rtol=1e-13):
    """Bracketed Newton on g = fn^(2/3) in numpy (the algorithm of normal.solve_d)."""
    coef = p.coef_w
    zmax = z.max()
    d1 = (fn / coef) ** (2 / 3)
    lo, hi = zmax - d1, zmax - d1 * z.size ** (-2 / 3)
    d, t23 = lo, fn ** (2 / 3)
    for _ in range(100):
        dl = np.maximum(z - d, 0.0)
        r = np.sqrt(dl)
        f = coef * np.dot(dl, r)
        if abs(f - fn) <= rtol * fn:
            break
        if f > fn:
            lo = d
        else:
            hi = d
        kn = 1.5 * coef * r.sum()
        dn = d + 1.5 * f ** (1 / 3) * (f ** (2 / 3) - t23) / kn if kn > 0 else 0.5 * (lo + hi)
        if not lo < dn < hi:
            dn = 0.5 * (lo + hi)
        if dn == d:
            break
        d = dn
    return d


def numpy_campaign(cfg):
    """The campaign of ``cfg`` in plain numpy: numpy normal solve + numpy incremental steps."""
    s, c = cfg["surface"], cfg["nft"]
    p = AsperityParams.from_config(cfg)
    u = sliding_points(c["u_max"], c["n_u"])
    du = np.zeros((u.size, 2))
    du[1:, 0] = np.diff(u)
    L, K = len(c["fn"]), c["realizations"]
    ft = np.empty((L, K, u.size))
    for k in range(K):
        z = heights(s["rz"], s["n"], s["seed"], k)
        for l, fn in enumerate(c["fn"]):
            d = numpy_solve_d(z, fn, p)
            q = np.zeros((z.size, 2))
            for j in range(u.size):
                ft[l, k, j] = numpy_update(q, z, d, du[j], p)[0][0]
    return ft


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes (smoke run)")
    ap.add_argument("--no-cli", action="store_true", help="skip the whole-process mmc nft run")
    ap.add_argument("--json", default=str(harness.OUT / "nft.json"))
    ap.add_argument("--rounds", type=int, default=7,
                    help="interleaved measurement rounds (best of)")
    ap.add_argument("--numpy-campaign", choices=("run", "estimate"), default="run",
                    help="run the plain-numpy campaign (minutes) or estimate it from the "
                         "measured numpy step rate")
    args = ap.parse_args(argv)

    threads = numba.config.NUMBA_NUM_THREADS
    n_side = 100 if args.quick else 316
    n_big = 1000 if args.quick else 3163
    K = 3 if args.quick else 10
    cfg = resolve({"surface": {"n": n_side}, "nft": {"realizations": K}})
    p = AsperityParams.from_config(cfg)
    rz = cfg["surface"]["rz"]
    z = heights(rz, n_side, 0, 0)
    N = z.size
    d = solve_d(z, 0.25, p)
    d_all = z.min() - 1e-3
    machine = harness.machine()
    res = {"machine": dict(machine, numba_threads=threads, numba_threading_layer=None),
           "N": N, "bytes_per_update": BYTES_UPDATE, "bytes_per_triad_element": BYTES_TRIAD}
    frac_on = float(np.mean(z > d))
    res["contact_fraction_at_0.25MPa"] = frac_on

    # --- bandwidth probe and incremental kernel, measured interleaved per thread count so
    # that each ratio compares runs made under the same machine load
    zb = heights(rz, n_big, 0, 0)
    pb = AsperityParams(p.beta, p.E_star, p.G_star, p.tau, p.area * (n_big / n_side) ** 2)
    db = solve_d(zb, 0.25, pb)
    regimes = {"nft_fn0.25": (z, d, np.array([1e-4, 0.0]), p, 50),
               "all_contact_stick": (z, d_all, np.array([1e-12, 0.0]), p, 50),
               "all_contact_slide": (z, d_all, np.array([1.0, 0.0]), p, 50),
               f"nft_fn0.25_N{zb.size:.0e}": (zb, db, np.array([1e-4, 0.0]), pb,
                                               12 if args.quick else 32)}
    sizes = {"cache": N, "dram": zb.size}     # triad elements: 24 B each, vs 40 B/asperity
    arrays = {k: (np.zeros(n), np.random.default_rng(0).random(n),
                  np.random.default_rng(1).random(n)) for k, n in sizes.items()}
    probe, kern = {}, {}
    for par in (False, True):
        tag = "all" if par else "1"
        numba.set_num_threads(threads if par else 1)
        tri = _triad_parallel if par else _triad_serial
        best = {}
        for rnd in range(args.rounds):          # interleave: triad, kernels, triad, ...
            for k, (aa, bb, cc) in arrays.items():
                t = best_time(lambda: tri(aa, bb, cc, 1.5), repeats=1)
                best[("triad", k)] = min(best.get(("triad", k), np.inf), t)
            for name, (zz, dd, du, pp, steps) in regimes.items():
                dds, dus = np.full(steps, dd), np.tile(du, (steps, 1))
                q = kernel.new_state(zz.size)
                t = best_time(lambda: kernel.path(q, zz, dds, dus, pp, parallel=par),
                              repeats=1)
                best[("path", name)] = min(best.get(("path", name), np.inf), t / steps)
                t = best_time(lambda: kernel.update(q, zz, dd, du, pp, parallel=par),
                              repeats=1)
                best[("sweep", name)] = min(best.get(("sweep", name), np.inf), t)
        for k, n in sizes.items():
            probe[f"{k}_{tag}"] = BYTES_TRIAD * n / best[("triad", k)]
        for name, (zz, dd, *_rest) in regimes.items():
            for kind in ("path", "sweep"):
                rate = zz.size / best[(kind, name)]
                bw = rate * BYTES_UPDATE
                kern[f"{kind}_{name}_{tag}"] = {
                    "updates_per_s": rate, "GBps": bw / 1e9,
                    "contact_updates_per_s": rate * float(np.mean(zz > dd)),
                    "fraction_of_dram_triad": bw / probe[f"dram_{tag}"],
                    "fraction_of_cache_triad": bw / probe[f"cache_{tag}"]}
    numba.set_num_threads(threads)
    del zb, arrays
    res["triad_GBps"] = {k: v / 1e9 for k, v in probe.items()}
    res["triad_elements"] = sizes
    res["kernel"] = kern
    res["machine"]["numba_threading_layer"] = numba.threading_layer()

    # --- plain numpy, same incremental work
    q = np.zeros((N, 2))
    t = best_time(lambda: numpy_update(q, z, d, np.array([1e-4, 0.0]), p), repeats=5)
    q = np.zeros((N, 2))
    t_all = best_time(lambda: numpy_update(q, z, d_all, np.array([1.0, 0.0]), p), repeats=5)
    res["numpy_updates_per_s"] = {"nft_path_fn0.25": N / t, "all_contact_slide": N / t_all}

    # --- exact path per realization (8 levels)
    u = sliding_points(0.02, 201)
    fns = cfg["nft"]["fn"]

    def one_realization():
        zz = heights(rz, n_side, 0, 1)
        dprev = None
        for f in fns:
            dd = solve_d(zz, f, p, d0=dprev)
            dprev = dd
            exact_path(zz, dd, u, p)

    res["exact_per_realization_s"] = best_time(one_realization, repeats=5)
    res["exact_per_realization_breakdown_s"] = {
        "heights": best_time(lambda: heights(rz, n_side, 0, 1)),
        "solve_d": best_time(lambda: solve_d(z, 0.25, p)),
        "exact_path": best_time(lambda: exact_path(z, d, u, p))}

    # --- campaigns
    L = len(fns)
    camp = {"levels": L, "realizations": K, "N": N, "n_u": 201}
    t = time.perf_counter()
    campaign(cfg)
    camp["library_exact_s"] = time.perf_counter() - t
    cfg_inc = resolve({"surface": {"n": n_side}, "nft": {"realizations": K,
                                                         "method": "incremental"}})
    t = time.perf_counter()
    campaign(cfg_inc)
    camp["library_incremental_s"] = time.perf_counter() - t
    if args.numpy_campaign == "run":
        t = time.perf_counter()
        ft_np = numpy_campaign(cfg)
        camp["numpy_incremental_s"] = time.perf_counter() - t
        ex = campaign(cfg)
        camp["numpy_vs_exact_max_abs_diff_MPa"] = float(np.max(np.abs(ft_np - ex.ft)))
    else:
        camp["numpy_incremental_estimated_s"] = (
            L * K * 201 * N / res["numpy_updates_per_s"]["nft_path_fn0.25"])
    mmc = str(Path(sys.executable).with_name("mmc"))
    mmc = mmc if Path(mmc).exists() else shutil.which("mmc")
    if mmc and (ROOT / "meso_macro" / "cli.py").exists() and not args.no_cli:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "nft.h5"
            cmd = [mmc, "nft", str(ROOT / "configs" / "paper-rz20.yaml"), "-o", str(out),
                   "--set", f"surface.n={n_side}", "--set", f"nft.realizations={K}", "-q"]
            times = []
            for _ in range(3):
                t = time.perf_counter()
                pr = subprocess.run(cmd, capture_output=True, text=True)
                times.append(time.perf_counter() - t)
            camp["mmc_nft_process_s"] = harness.median(times)
            camp["mmc_nft_returncode"] = pr.returncode
            if pr.returncode:
                camp["mmc_nft_stderr"] = pr.stderr[-2000:]
            camp["mmc_nft_cmd"] = " ".join(cmd[1:])
        camp["children_peak_rss_MiB"] = resource.getrusage(
            resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    res["campaign"] = camp
    res["peak_rss_MiB"] = harness.peak_rss_mb()

    # --- report
    print(f"mmc nft benchmark: N = {N} asperities, {threads} numba threads "
          f"({res['machine']['numba_threading_layer']})")
    print(f"bytes per asperity update: {BYTES_UPDATE} B (z 8 B read, q 16 B read + 16 B "
          f"written); triad element 24 B; at 0.25 MPa {frac_on:.1%} of the asperities touch")
    print()
    print("path = cache-blocked multi-step kernel.path; sweep = one kernel.update step")
    print(f"{'measurement':44s} {'rate':>14s} {'GB/s':>8s} {'of DRAM':>8s} {'of cache':>8s}"
          "   (fraction of the triad with the same threads)")
    for k, v in probe.items():
        print(f"{'triad ' + k:44s} {'':>14s} {v / 1e9:8.2f}")
    for k, v in kern.items():
        print(f"{'kernel ' + k:44s} {v['updates_per_s'] / 1e6:10.0f} M/s {v['GBps']:8.2f} "
              f"{v['fraction_of_dram_triad']:8.0%} {v['fraction_of_cache_triad']:8.0%}")
    for k, v in res["numpy_updates_per_s"].items():
        print(f"{'numpy ' + k:44s} {v / 1e6:10.0f} M/s")
    print()
    print(f"exact path, one realization x {L} levels: "
          f"{res['exact_per_realization_s'] * 1e3:.1f} ms  "
          + ", ".join(f"{k} {v * 1e3:.2f} ms" for k, v in
                      res["exact_per_realization_breakdown_s"].items()))
    print(f"campaign N={N} x {L} levels x {K} realizations x 201 points:")
    for k in ("library_exact_s", "library_incremental_s", "numpy_incremental_s",
              "numpy_incremental_estimated_s", "mmc_nft_process_s"):
        if k in camp:
            print(f"  {k:28s} {camp[k]:8.2f} s")
    if "numpy_vs_exact_max_abs_diff_MPa" in camp:
        print(f"  numpy vs exact max |dft| = {camp['numpy_vs_exact_max_abs_diff_MPa']:.2e} MPa")
    print(f"peak RSS {res['peak_rss_MiB']:.0f} MiB"
          + (f", mmc children {camp['children_peak_rss_MiB']:.0f} MiB"
             if "children_peak_rss_MiB" in camp else ""))
    harness.write_json(args.json, res)
    print(f"written {args.json}")
    return res


if __name__ == "__main__":
    main()
