"""Benchmark: subloading-friction return mapping throughput (contact points per second).

Runs the numba kernels (with and without the consistent tangent) and a plain-numpy vectorised
implementation of the same algorithm on the same 10⁶ points in the same run, checks they
agree, and reports the throughput and the peak extra memory of each variant (``VmHWM`` of the
process above the inputs, reset before each variant; Linux only).  Writes ``bench/out/law.json``.

The points are an FE-like mix: 10 % open (``p ≤ 0``), the rest in contact at
``fn ∈ (0, 0.36] MPa`` with ``R_n`` uniform in [0, 1] and increments of log-uniform length
between 1e-3 and 2 elastic slip lengths ``T/αt`` in uniformly random directions relative to
``ft_n`` (the printed table gives the resulting open / elastic / plastic counts).

Usage::

    python -m bench.law [--n 1000000] [--repeat 5] [--evolution cot|log]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bench import harness
from bench.harness import reset_peak, status_kb
from meso_macro.friction.laws import make_law

PRM = dict(alpha_n=60.0, alpha_t=35.0, tau=0.4, b=4.0, r=400.0)


def inputs(n, seed=0):
    """(p, du, state) of ``n`` FE-like contact points."""
    rng = np.random.default_rng(seed)
    p = rng.uniform(-0.0006, 0.006, n)
    fn = PRM["alpha_n"] * np.maximum(p, 0)
    T = -PRM["tau"] * np.expm1(-PRM["b"] * fn)
    R = rng.uniform(0, 1, n)
    th = rng.uniform(0, 2 * np.pi, n)
    state = np.empty((n, 3))
    state[:, 0] = R * T * np.cos(th)
    state[:, 1] = R * T * np.sin(th)
    state[:, 2] = R
    state[p <= 0] = 0.0
    mag = 10.0 ** rng.uniform(-3, 0.3, n) * np.maximum(T, 1e-3) / PRM["alpha_t"]
    ph = th + rng.uniform(-np.pi, np.pi, n)
    du = np.c_[mag * np.cos(ph), mag * np.sin(ph)]
    return p, du, state


def numpy_update(p, du, state, alpha_n, alpha_t, tau, b, r, evolution="cot", tangent=True,
                 max_iter=100):
    """Plain-numpy vectorised version of the same return mapping and tangent (reference)."""
    n = p.shape[0]
    contact = p > 0
    fn = np.where(contact, alpha_n * p, 0.0)
    T = -tau * np.expm1(-b * fn)
    Tp = tau * b * np.exp(-b * fn)
    Rn = np.clip(state[:, 2], 0.0, 1.0)
    sx = state[:, 0] + alpha_t * du[:, 0]
    sy = state[:, 1] + alpha_t * du[:, 1]
    s = np.hypot(sx, sy)
    plastic = contact & (s > Rn * T) & (T > 0)
    elastic = contact & ~plastic & (T > 0)
    kappa = r / alpha_t
    ip = np.nonzero(plastic)[0]
    Rn_p, s_p, T_p = Rn[ip], s[ip], T[ip]
    lo = Rn_p.copy()
    hi = np.minimum(s_p / T_p, 1.0)
    x = hi.copy()

    def weighted(x, Rn_, s_, T_):
        g = np.maximum(s_ - x * T_, 0.0)
        if evolution == "cot":
            big = x > 0.5
            d = 0.5 * np.pi * (1.0 - x)
            S = np.where(big, np.cos(d), np.sin(0.5 * np.pi * x))
            C = np.where(big, np.sin(d), np.cos(0.5 * np.pi * x))
            wb = kappa * S * C
            a = S * S * (x - Rn_)
            whp = S * S + kappa * 0.5 * np.pi * g + wb * T_
        else:
            with np.errstate(divide="ignore", invalid="ignore"):
                xL = np.where(x > 0, -x * np.log(x), 0.0)
            wb = kappa * xL
            a = x * (x - Rn_)
            whp = x + kappa * g + wb * T_
        bb = wb * g
        return a - bb, whp, wb * T_, np.abs(a) + np.abs(bb)

    active = np.arange(ip.size)[hi > lo]
    for _ in range(max_iter):
        if active.size == 0:
            break
        xa = x[active]
        wh, whp, _, mag = weighted(xa, Rn_p[active], s_p[active], T_p[active])
        dx = -wh / whp
        done = (wh == 0) | (np.abs(dx) <= 4e-16 * (mag / whp + xa))
        xa_new = np.where(done & (wh != 0), xa + dx, xa)
        neg = wh < 0
        lo_a = np.where(neg, xa, lo[active])
        hi_a = np.where(neg, hi[active], xa)
        xn = xa + dx
        bad = ~((xn > lo_a) & (xn < hi_a))
        xn = np.where(bad, 0.5 * (lo_a + hi_a), xn)
        collapsed = hi_a - lo_a <= 4e-16 * hi_a
        x[active] = np.where(done, xa_new, xn)
        lo[active] = lo_a
        hi[active] = hi_a
        active = active[~(done | collapsed)]
    x = np.clip(x, Rn_p, 1.0)
    _, whp, wUT, _ = weighted(np.where(x > 0, x, 1.0), Rn_p, s_p, T_p)
    q = np.where(x >= 1.0, 0.0, np.where(x <= 0.0, 1.0, wUT / whp))
    R = np.zeros(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        R[elastic] = s[elastic] / T[elastic]
    R[plastic] = x
    R[contact & (T <= 0) & (s > 0)] = 1.0
    nx = np.zeros(n)
    ny = np.zeros(n)
    nx[ip] = sx[ip] / s_p
    ny[ip] = sy[ip] / s_p
    ft = np.zeros((n, 2))
    ft[elastic, 0] = sx[elastic]
    ft[elastic, 1] = sy[elastic]
    m = x * T_p
    ft[ip, 0] = m * nx[ip]
    ft[ip, 1] = m * ny[ip]
    new_state = np.c_[ft, R]
    if not tangent:
        return fn, ft, None, new_state
    C = np.zeros((n, 3, 3))
    C[contact, 2, 2] = alpha_n
    C[elastic, 0, 0] = alpha_t
    C[elastic, 1, 1] = alpha_t
    aa = alpha_t * q
    cc = alpha_t * x * T_p / s_p
    nxp, nyp = nx[ip], ny[ip]
    C[ip, 0, 0] = aa * nxp * nxp + cc * (1 - nxp * nxp)
    C[ip, 1, 1] = aa * nyp * nyp + cc * (1 - nyp * nyp)
    C[ip, 0, 1] = C[ip, 1, 0] = (aa - cc) * nxp * nyp
    gp = alpha_n * Tp[ip] * x * (1 - q)
    C[ip, 0, 2] = gp * nxp
    C[ip, 1, 2] = gp * nyp
    return fn, ft, C, new_state


def _vm(key):
    """A /proc/self/status field in bytes, or None."""
    kb = status_kb(key)
    return None if kb is None else kb * 1024


def _variant(name, p, du, state, law, evolution):
    with_t, without_t, args = law.kernels()
    return {
        "numba, tangent": lambda: with_t(p, du, state, *args),
        "numba, no tangent": lambda: without_t(p, du, state, *args),
        "numpy, tangent": lambda: numpy_update(p, du, state, **PRM, evolution=evolution),
        "numpy, no tangent": lambda: numpy_update(p, du, state, **PRM, evolution=evolution,
                                                  tangent=False),
    }[name]


VARIANTS = ("numba, tangent", "numba, no tangent", "numpy, tangent", "numpy, no tangent")


def measure(name, n, evolution, repeat):
    """Run one variant in this (fresh) process: (best s, median s, peak extra bytes).

    The peak is ``VmHWM`` after the first call minus ``VmRSS`` just before it, with the
    high-water mark reset in between (inputs and compiled code excluded).
    """
    law = make_law("subloading", **PRM, evolution=evolution)
    p, du, state = inputs(n)
    _variant(name, p[:10], du[:10], state[:10], law, evolution)()  # compile / load cache
    f = _variant(name, p, du, state, law, evolution)
    base = _vm("VmRSS")
    ok = reset_peak()
    times, peak = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
        if peak is None and ok:
            hwm = _vm("VmHWM")
            peak = None if hwm is None or base is None else max(hwm - base, 0)
        del out
    return min(times), harness.median(times), peak


def _child(args):
    return measure(*args)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--evolution", choices=("cot", "log"), default="cot")
    ap.add_argument("--out", default=str(harness.OUT / "law.json"))
    a = ap.parse_args(argv)
    law = make_law("subloading", **PRM, evolution=a.evolution)
    p, du, state = inputs(a.n)
    with_t, without_t, args = law.kernels()
    t0 = time.perf_counter()
    with_t(p[:10], du[:10], state[:10], *args)
    without_t(p[:10], du[:10], state[:10], *args)
    warm = time.perf_counter() - t0
    ref = numpy_update(p, du, state, **PRM, evolution=a.evolution)
    got = law.update(p, du, state)
    scale = np.abs(got.C).max()
    agree = {"ft": float(np.abs(ref[1] - got.ft).max()),
             "R": float(np.abs(ref[3][:, 2] - got.state[:, 2]).max()),
             "C_rel": float(np.abs(ref[2] - got.C).max() / scale)}
    del ref, got
    kinds = {"open": int(np.sum(p <= 0))}
    fn_ = PRM["alpha_n"] * np.maximum(p, 0)
    T = -PRM["tau"] * np.expm1(-PRM["b"] * fn_)
    s = np.hypot(state[:, 0] + PRM["alpha_t"] * du[:, 0], state[:, 1] + PRM["alpha_t"] * du[:, 1])
    kinds["plastic"] = int(np.sum((p > 0) & (s > state[:, 2] * T)))
    kinds["elastic"] = a.n - kinds["open"] - kinds["plastic"]
    import multiprocessing as mp

    rows = []
    ctx = mp.get_context("spawn")
    for name in VARIANTS:
        with ctx.Pool(1) as pool:  # a fresh process per variant: clean peak-memory figures
            best, med, peak = pool.apply(_child, ((name, a.n, a.evolution, a.repeat),))
        rows.append({"variant": name, "best_s": best, "median_s": med,
                     "points_per_s": a.n / best, "ns_per_point": 1e9 * best / a.n,
                     "peak_extra_MB": None if peak is None else peak / 2**20})
    base = {r["variant"]: r["points_per_s"] for r in rows}
    for r in rows:
        other = r["variant"].replace("numba", "numpy") if "numba" in r["variant"] else None
        r["speedup_vs_numpy"] = base[r["variant"]] / base[other] if other else None
    print(f"subloading return mapping, U = {a.evolution}, n = {a.n:,} points "
          f"({kinds['open']:,} open, {kinds['elastic']:,} elastic, {kinds['plastic']:,} "
          f"plastic), 1 thread, best of {a.repeat}")
    print(f"{'variant':<20}{'Mpoints/s':>11}{'ns/point':>10}{'median s':>10}"
          f"{'peak MB':>9}{'vs numpy':>10}")
    for r in rows:
        pk = "-" if r["peak_extra_MB"] is None else f"{r['peak_extra_MB']:.0f}"
        sp = "" if r["speedup_vs_numpy"] is None else f"{r['speedup_vs_numpy']:.1f}x"
        print(f"{r['variant']:<20}{r['points_per_s'] / 1e6:>11.2f}{r['ns_per_point']:>10.0f}"
              f"{r['median_s']:>10.3f}{pk:>9}{sp:>10}")
    print(f"numba vs numpy agreement: max|dft| = {agree['ft']:.2e} MPa, max|dR| = "
          f"{agree['R']:.2e}, max|dC|/max|C| = {agree['C_rel']:.2e}; compile/cache load "
          f"{warm:.2f} s; inputs {(p.nbytes + du.nbytes + state.nbytes) / 2**20:.0f} MB")
    out = {"n": a.n, "evolution": a.evolution, "repeat": a.repeat, "mix": kinds,
           "results": rows, "agreement": agree, "warmup_s": warm,
           "machine": harness.machine()}
    harness.write_json(a.out, out)
    print(f"wrote {a.out}")
    return out


if __name__ == "__main__":
    main()
