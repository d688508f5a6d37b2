"""FE cost of the friction memories ``none`` and ``asperity`` on the paper scene.  Not a test.

    python -m bench.memory_cost [--repeat 2] [--json bench/out/memory_cost.json]

The price of the memory in docs/protocols.md (the stage times, Newton iterations, final Fx and
the law kernel alone).  One ``mmc nft`` of configs/paper-rz20.yaml and one ``mmc fit --set
fit.memory=M`` per memory; then ``mmc fem --set fem.press=0.45`` on each fit, the memories
alternated for ``--repeat`` rounds, each a whole process (wall time; peak resident set from
``os.wait4``).
From each ``fem.h5``: Newton iterations (``newton/iterations``), the final friction force
``force[-1, 0]`` and the nodes in contact at the last step.  Then the law alone: one
``law.update`` with tangent over that many contact states (each law's own state, driven by 20
random increments from its virgin state), the two laws interleaved, the best of 30 rounds of
200 calls.  Prints a table, writes JSON.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from bench import harness
from bench.law_forms import best_update

MEMORIES = ("none", "asperity")
CONFIG = harness.ROOT / "configs" / "paper-rz20.yaml"
PRESS = 0.45


def _fem_figures(path) -> dict:
    import h5py

    with h5py.File(path, "r") as f:
        return {"newton_iterations": int(f["newton/iterations"][()].sum()),
                "fx_N": float(f["force"][-1, 0]),
                "contact_nodes": int(np.count_nonzero(f["contact/fn"][-1] > 0))}


def law_times(fits: dict, n: int, calls=200, rounds=30) -> dict:
    """Best time of one ``law.update`` with tangent over ``n`` contact states of the law of
    each fit artifact (ms), interleaved; ``{name: {"ms", "n_state"}}``."""
    from meso_macro.stages.law import law_from_fit

    rng = np.random.default_rng(0)
    p = rng.uniform(1e-4, 4e-3, n)
    laws, states = {k: law_from_fit(v) for k, v in fits.items()}, {}
    for k, law in laws.items():
        st = law.initial_state(n)
        for _ in range(20):
            st = law.update(p, rng.normal(0.0, 2e-4, (n, 2)), st, tangent=False).state
        states[k] = st
    best = best_update(laws, p, rng.normal(0.0, 2e-4, (n, 2)), states, calls, rounds, 1e3)
    return {k: {"ms": best[k], "n_state": int(states[k].shape[1])} for k in laws}


def main(argv=None):
    a = harness.parser(__doc__, "memory_cost", repeat=2).parse_args(argv)
    cfg = CONFIG
    rows = {m: [] for m in MEMORIES}
    with tempfile.TemporaryDirectory(prefix="memory_cost-") as tmp:
        tmp = Path(tmp)
        harness.mmc("nft", cfg, "-o", tmp / "nft.h5")
        fits = {m: tmp / f"fit-{m}.h5" for m in MEMORIES}
        for m, fit in fits.items():
            harness.mmc("fit", cfg, "--nft", tmp / "nft.h5", "--set", f"fit.memory={m}", "-o", fit)
        for k in range(a.repeat):
            for m, fit in fits.items():
                fem = tmp / f"fem-{m}-{k}.h5"
                wall, rss = harness.mmc("fem", cfg, "--fit", fit, "--set", f"fem.press={PRESS}",
                                 "-o", fem)
                rows[m].append({"wall_s": wall, "peak_rss_mb": rss, **_fem_figures(fem)})
                print(f"{m:9s} round {k}: {wall:.2f} s, {rows[m][-1]}", flush=True)
        law = law_times(fits, rows["none"][0]["contact_nodes"])
    best = {m: min(r["wall_s"] for r in v) for m, v in rows.items()}
    print("\n| memory | fem wall (s), every round | best / none | Newton | Fx (N) | state per "
          "node | law.update (ms) |")
    print("|---|---|---|---|---|---|---|")
    for m, v in rows.items():
        walls = ", ".join(f"{r['wall_s']:.2f}" for r in v)
        print(f"| {m} | {walls} | "
              f"{best[m] / best['none']:.3f} | {v[0]['newton_iterations']} | "
              f"{v[0]['fx_N']:.4f} | {law[m]['n_state']} | {law[m]['ms']:.3f} |")
    harness.write_json(a.json, {"machine": harness.machine(), "config": str(cfg),
                                "press": PRESS, "rows": rows, "law_update": law,
                                "ratio": {m: best[m] / best["none"] for m in best}})


if __name__ == "__main__":
    main()
