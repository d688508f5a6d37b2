"""Benchmark of the mesoscale asperity kernels against memory bandwidth.  Not a test.

    python -m bench.nft [--quick] [--json bench/out/nft.json]

Measures, in one run on the same machine, asperity updates per second of the incremental
stick/slip kernel (numba), serial on one core (``numba.set_num_threads(1)``) and ``prange`` on
all cores, for three regimes at N ~ 1e5: the NFT path at fn = 0.25 MPa (13 % of the asperities
touch), every asperity in contact and sticking, every asperity in contact and sliding; and the
NFT path at N ~ 1e7 (working set far beyond the caches).  Interleaved with them, a
STREAM-triad-like probe ``a = b + s c`` (numba, serial and parallel) at the kernel's working
set sizes: its bandwidth and the fraction of it the kernel achieves.  STREAM counting: an
asperity update moves 40 B (reads z 8 B and q 16 B, writes q 16 B; 24 B for an asperity out
of contact, whose q is only written); a triad element 24 B.  Also the peak resident memory
(``resource.getrusage``).

Each timing is the best over 7 interleaved rounds (the machine is shared: other processes
only ever slow a run down).
"""

from __future__ import annotations

import time

import numba
import numpy as np
from numba import njit, prange

from bench import harness
from meso_macro.config import resolve
from meso_macro.meso import kernel
from meso_macro.meso.asperities import AsperityParams
from meso_macro.meso.normal import solve_d
from meso_macro.meso.surface import heights

BYTES_UPDATE = 40      # z read 8 B + q read 16 B + q write 16 B (every asperity: branch-free)
BYTES_TRIAD = 24       # b, c read + a write, 8 B each (STREAM convention)
ROUNDS = 7             # interleaved measurement rounds (best of)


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


def main(argv=None):
    ap = harness.parser(__doc__, "nft")
    ap.add_argument("--quick", action="store_true", help="smaller sizes (smoke run)")
    args = ap.parse_args(argv)

    threads = numba.config.NUMBA_NUM_THREADS
    n_side = 100 if args.quick else 316
    n_big = 1000 if args.quick else 3163
    cfg = resolve({"surface": {"n": n_side}})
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
        for rnd in range(ROUNDS):          # interleave: triad, kernels, triad, ...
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
    print(f"peak RSS {res['peak_rss_MiB']:.0f} MiB")
    harness.write_json(args.json, res)
    print(f"written {args.json}")
    return res


if __name__ == "__main__":
    main()
