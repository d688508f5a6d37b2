"""Benchmark of the measured-surface path (issue 12).  Not a test.

    python -m bench.surface [--json bench/out/surface.json]

Measures, in one run on the same machine (best of 5; the machine is shared):

* the SurfaceTopography import (once per process; mmc imports it only for self_affine and
  file sources);
* reading a 2048 x 2048 height map from a file (npy through SurfaceTopography's reader),
  levelling (plane), the spike test, and the summit search: :func:`read_scan` +
  :func:`find_summits`, the target being <= 2 s; with 1 % of the points missing (harmonic
  fill) as well, and the fill alone: SurfaceTopography's ``interpolate_undefined_data`` (the
  definition; what mmc used before) against :func:`meso_macro.meso.fill.harmonic_fill` on the
  same map, with their largest difference;
* the NFT of one realization (8 levels, 201 sliding points; exact and incremental) on 10^5
  summits with per-asperity radii beta_i against the lattice of the same size (316^2 =
  99,856 asperities, one beta): the ratio is the cost of per-asperity radii.  The two are
  timed alternately (lattice, summits, lattice, ...) so that a change of load hits both.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from bench import harness

ROOT = harness.ROOT


def best(fn, repeat=5):
    out, ts = None, []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return min(ts), out


def bench_read(tmp: Path) -> dict:
    """Import, then read + level + summits on 2048^2 (and with 1 % missing points)."""
    t0 = time.perf_counter()
    import SurfaceTopography  # noqa: F401
    t_import = time.perf_counter() - t0
    from meso_macro.config import resolve
    from meso_macro.meso import summits, topography

    s = resolve({"surface": {"source": "self_affine", "n": 2048, "side": 2.0,
                             "short_cutoff": 8 * 2.0 / 2048}})["surface"]
    h = topography.synthesize(s, 0, 0).h
    X = np.arange(2048)[None, :] * 1e-6
    out = {"import_s": t_import}
    for name, m in (("clean", h + X), ("missing_1pct", h + X)):
        if name == "missing_1pct":
            m = m.copy()
            m.ravel()[np.random.default_rng(0).choice(m.size, m.size // 100, replace=False)] \
                = np.nan
        f = tmp / f"{name}.npy"
        np.save(f, np.ascontiguousarray(m.T))
        cfg = resolve({"surface": {"source": "file", "file": str(f), "file_lx": 2.0,
                                   "file_ly": 2.0, "file_unit": "mm"}})["surface"]

        def once():
            hm = topography.read_scan(cfg)
            return hm, summits.find_summits(hm.h, hm.dx, hm.dy, hm.periodic, hm.filled)

        t_all, (hm, sm) = best(once)
        t_sum, _ = best(lambda: summits.find_summits(hm.h, hm.dx, hm.dy, hm.periodic, hm.filled))
        out[name] = {"read_level_summits_s": t_all, "summits_only_s": t_sum,
                     "summits": int(sm.z.size), "repairs": list(hm.repairs)}
    out["fill"] = bench_fill(h + X)
    return out


def bench_fill(h) -> dict:
    """The harmonic fill alone, 1 % missing: SurfaceTopography against meso.fill."""
    import SurfaceTopography as st

    from meso_macro.meso.fill import harmonic_fill

    filled = np.zeros(h.shape, dtype=bool)
    filled.ravel()[np.random.default_rng(0).choice(h.size, h.size // 100, replace=False)] = True
    ny, nx = h.shape

    def old():
        t = st.Topography(np.ma.masked_array(h.T, mask=filled.T), (float(nx), float(ny)),
                          periodic=False)
        return np.asarray(t.interpolate_undefined_data().heights(), dtype=float).T

    t_old, ref = best(old, 3)
    t_new, ours = best(lambda: harmonic_fill(h, filled), 3)
    return {"surface_topography_s": t_old, "meso_fill_s": t_new, "speedup": t_old / t_new,
            "max_abs_diff_over_ptp": float(np.max(np.abs(ours - ref)) / np.ptp(h))}


def bench_nft() -> dict:
    """One realization's NFT on 10^5 summits (per-asperity beta) vs the 316^2 lattice."""
    from meso_macro.meso.asperities import AsperityParams
    from meso_macro.meso.nft import run_realization, sliding_points
    from meso_macro.meso.surface import heights

    n = 316
    fn = np.array([0.01, 0.025, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3])
    u = sliding_points(0.02, 201)
    p = AsperityParams.from_material(1.5, 0.49, 0.010, 0.4, 3.16)
    z_lat = heights(0.02, n, 0, 0)
    rng = np.random.default_rng(1)
    z_sum = heights(0.02, n, 0, 1)                  # 99,856 summits (same N as the lattice)
    p_sum = p.with_radii(0.010 * np.exp(0.3 * rng.standard_normal(z_sum.size)))
    out = {"N": int(z_lat.size)}
    for method in ("exact", "incremental"):
        run_realization(z_lat, fn[:1], u[:3], p, method)          # compile both variants
        run_realization(z_sum, fn[:1], u[:3], p_sum, method)
        t_lat, t_sum = np.inf, np.inf
        for _ in range(7):                                        # alternate, best of 7
            t_lat = min(t_lat, best(lambda: run_realization(z_lat, fn, u, p, method), 1)[0])
            t_sum = min(t_sum, best(lambda: run_realization(z_sum, fn, u, p_sum, method), 1)[0])
        out[method] = {"lattice_s": t_lat, "summits_s": t_sum, "ratio": t_sum / t_lat}
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(harness.OUT / "surface.json"))
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        res = {"read": bench_read(Path(tmp)), "nft": bench_nft(), "machine": harness.machine()}
    harness.write_json(a.json, res)
    r, n = res["read"], res["nft"]
    print(f"SurfaceTopography import: {r['import_s']:.2f} s (once per process)")
    for k in ("clean", "missing_1pct"):
        print(f"2048^2 {k:<13} read+level+summits {r[k]['read_level_summits_s']:.2f} s "
              f"(summit search alone {r[k]['summits_only_s']:.2f} s; {r[k]['summits']} summits)")
    f = r["fill"]
    print(f"2048^2 harmonic fill of 1 % missing: SurfaceTopography {f['surface_topography_s']:.3f}"
          f" s, meso.fill {f['meso_fill_s']:.3f} s (x{f['speedup']:.1f}); largest difference "
          f"{f['max_abs_diff_over_ptp']:.1e} of the height range")
    for m in ("exact", "incremental"):
        print(f"NFT {m:<11} N = {n['N']}: lattice {n[m]['lattice_s']:.3f} s, summits with "
              f"beta_i {n[m]['summits_s']:.3f} s, ratio {n[m]['ratio']:.2f}")


if __name__ == "__main__":
    main()
