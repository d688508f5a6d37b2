"""Side-by-side FE cost of two friction-law forms.  Not a test.

    python -m bench.law_forms [--repeat 1] [--json bench/out/law_forms.json]

One NFT artifact of configs/paper-rz20.yaml is made, then, alternating in this process,
``mmc fit`` + ``mmc fem`` at press 0.45 mm (library entry point ``run_stage``) for:

* ``exp-constant``: ``fit.sliding=exp fit.stiffness=constant`` (the paper's form);
* ``table-kt``: the default (PCHIP T(fn), αt = c kt(fn)).

A warm-up fit + fem of the first form compiles the kernels before anything is timed.  Each
fem run reports its wall and CPU time (``time.process_time``), Newton iterations and steps; the
table gives the best of the repeats and the ratio to ``exp-constant``.  Then the law alone:
one ``law.update`` with tangent over 826 random contact states (the paper mesh's candidate
count) for each fitted law, interleaved.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from bench import harness
from meso_macro.progress import QUIET
from meso_macro.runner import run_stage


def _run(cfg, nft, tmp, tag, press, sets):
    """``mmc fit`` then a timed ``mmc fem`` of one form; the fem's figures."""
    fit, fem = Path(tmp) / f"fit-{tag}.h5", Path(tmp) / f"fem-{tag}.h5"
    run_stage("fit", cfg, fit, sets, upstream={"nft": nft}, bars=QUIET)
    t0, c0 = time.perf_counter(), time.process_time()
    s = run_stage("fem", cfg, fem, sets + [f"fem.press={press}"], upstream={"fit": fit},
                  bars=QUIET)
    return {"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
            "stage_wall_s": s["wall_s"], "newton_iterations": s["newton_iterations"],
            "steps": s["steps"], "mu_final": s["mu_final"]}


def best_update(laws, p, du, states, calls=200, rounds=30, unit=1e6) -> dict:
    """Best time of one ``law.update(p, du, states[k])`` (with tangent) of each law, the laws
    interleaved: ``rounds`` rounds of ``calls`` calls, in seconds / ``unit``."""
    best = {k: np.inf for k in laws}
    for _ in range(rounds):
        for k, law in laws.items():
            t0 = time.perf_counter()
            for _ in range(calls):
                law.update(p, du, states[k])
            best[k] = min(best[k], (time.perf_counter() - t0) / calls * unit)
    return best


def kernel_times(fits: dict, n=826, calls=200, rounds=30) -> dict:
    """Best time of one ``law.update`` (with tangent) over ``n`` random contact states for the
    law of each fit artifact, interleaved in this process (µs)."""
    from meso_macro.stages.law import law_from_fit

    laws = {k: law_from_fit(v) for k, v in fits.items()}
    rng = np.random.default_rng(0)
    p = rng.uniform(-0.0005, 0.004, n)
    du = rng.normal(0.0, 2e-4, (n, 2))
    st = np.zeros((n, 3))
    st[:, 0] = rng.uniform(0.0, 0.05, n)
    st[:, 2] = rng.uniform(0.0, 1.0, n)
    for law in laws.values():
        law.update(p, du, st)
    return best_update(laws, p, du, {k: st for k in laws}, calls, rounds)


def main(argv=None):
    a = harness.parser(__doc__, "law_forms", repeat=1).parse_args(argv)
    config, press = str(harness.ROOT / "configs" / "paper-rz20.yaml"), 0.45
    variants = [("exp-constant", ["fit.sliding=exp", "fit.stiffness=constant"]),
                ("table-kt", [])]
    rows = {name: [] for name, _ in variants}
    with tempfile.TemporaryDirectory() as tmp:
        nft = Path(tmp) / "nft.h5"
        run_stage("nft", config, nft, bars=QUIET)
        _run(config, nft, tmp, "warm-up", press, variants[0][1])
        for k in range(a.repeat):
            for name, sets in variants:
                r = _run(config, nft, tmp, f"{name}-{k}", press, sets)
                rows[name].append(r)
                print(f"{name:13s} run {k}: fem {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU, "
                      f"{r['steps']} steps, {r['newton_iterations']} Newton iterations, "
                      f"mu {r['mu_final']:.4f}", flush=True)
        kt = kernel_times({name: Path(tmp) / f"fit-{name}-0.h5" for name, _ in variants})
    ref = "exp-constant"
    print("\nlaw.update with tangent, 826 points: " + ", ".join(
        f"{n} {t:.1f} µs ({t / kt[ref]:.3f}x)" for n, t in kt.items()))
    best = {n: min(r["wall_s"] for r in v) for n, v in rows.items()}
    cpu = {n: min(r["cpu_s"] for r in v) for n, v in rows.items()}
    print(f"\n| form | best fem wall (s) | wall ratio to {ref} | best fem CPU (s) | CPU ratio | "
          "Newton iterations |")
    print("|---|---|---|---|---|---|")
    for n, v in rows.items():
        print(f"| {n} | {best[n]:.1f} | {best[n] / best[ref]:.3f} | {cpu[n]:.1f} | "
              f"{cpu[n] / cpu[ref]:.3f} | {v[0]['newton_iterations']} |")
    harness.write_json(a.json, {"machine": harness.machine(), "config": config,
                                "press": press, "rows": rows,
                                "ratio": {n: best[n] / best[ref] for n in best},
                                "cpu_ratio": {n: cpu[n] / cpu[ref] for n in cpu},
                                "law_update_us": kt, "reference": ref})


if __name__ == "__main__":
    main()
