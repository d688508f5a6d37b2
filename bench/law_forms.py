"""Side-by-side FE cost of two friction-law forms (issue 10).  Not a test.

    python -m bench.law_forms [--config configs/paper-rz20.yaml] [--press 0.45]
        [--baseline-root DIR] [--repeat 1] [--json bench/out/law_forms.json]

One NFT artifact of the config is made, then, alternating in child processes on the same
machine in one run, ``mmc fit`` + ``mmc fem`` (library entry point ``run_stage``) for:

* ``baseline``: the package under ``--baseline-root`` — skipped if that root is this
  worktree;
* ``exp-constant``: this package with ``fit.sliding=exp fit.stiffness=constant``;
* ``table-kt``: this package's default (PCHIP T(fn), αt = c kt(fn)).

Each fem run reports its wall and CPU time (``time.process_time``, less sensitive to a loaded
machine), Newton iterations and steps; the table gives the best of the repeats and the ratios to
the baseline.  Then the law alone: one ``law.update`` with tangent over 826 random contact
states (the paper mesh's candidate count) for each fitted law, interleaved.  Target (issue
10): table-kt ≤ 1.1× the baseline.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from bench import harness

ROOT = harness.ROOT

CHILD = r"""
import json, sys, time
import meso_macro
from meso_macro.cli import run_stage
cfg, nft, fit, fem, press, sets = sys.argv[1:7]
sets = json.loads(sets)
run_stage("fit", cfg, fit, sets, None, True, {"nft": nft})
t0, c0 = time.perf_counter(), time.process_time()
s = run_stage("fem", cfg, fem, sets + [f"fem.press={press}"], None, True, {"fit": fit})
print(json.dumps({"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
                  "stage_wall_s": s["wall_s"],
                  "newton_iterations": s["newton_iterations"], "steps": s["steps"],
                  "mu_final": s["mu_final"], "package": meso_macro.__file__}))
"""


def _run(root, cfg, nft, tmp, tag, press, sets):
    env = dict(os.environ, PYTHONPATH=str(root))
    fit, fem = Path(tmp) / f"fit-{tag}.h5", Path(tmp) / f"fem-{tag}.h5"
    # cwd=root: ``python -c`` puts the working directory first on sys.path
    out = subprocess.run([sys.executable, "-c", CHILD, str(Path(cfg).resolve()), str(nft),
                          str(fit), str(fem), str(press), json.dumps(sets)], env=env, cwd=root,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def kernel_times(fits: dict, n=826, calls=200, rounds=30) -> dict:
    """Best time of one ``law.update`` (with tangent) over ``n`` random contact states for the
    law of each fit artifact, interleaved in this process (µs)."""
    import time

    import numpy as np

    from meso_macro.stages.law import law_from_fit

    laws = {k: law_from_fit(v) for k, v in fits.items()}
    rng = np.random.default_rng(0)
    p = rng.uniform(-0.0005, 0.004, n)
    du = rng.normal(0.0, 2e-4, (n, 2))
    st = np.zeros((n, 3))
    st[:, 0] = rng.uniform(0.0, 0.05, n)
    st[:, 2] = rng.uniform(0.0, 1.0, n)
    best = {k: np.inf for k in laws}
    for law in laws.values():
        law.update(p, du, st)
    for _ in range(rounds):
        for k, law in laws.items():
            t0 = time.perf_counter()
            for _ in range(calls):
                law.update(p, du, st)
            best[k] = min(best[k], (time.perf_counter() - t0) / calls * 1e6)
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper-rz20.yaml"))
    ap.add_argument("--press", type=float, default=0.45)
    ap.add_argument("--baseline-root", default=None,
                    help="a folder holding another meso_macro to compare against")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--json", default=str(harness.OUT / "law_forms.json"))
    a = ap.parse_args(argv)
    variants = [("exp-constant", ROOT, ["fit.sliding=exp", "fit.stiffness=constant"]),
                ("table-kt", ROOT, [])]
    base = Path(a.baseline_root).resolve() if a.baseline_root else ROOT
    if base != ROOT and (base / "meso_macro").is_dir():
        variants.insert(0, ("baseline", base, []))
    rows = {name: [] for name, _, _ in variants}
    with tempfile.TemporaryDirectory() as tmp:
        nft = Path(tmp) / "nft.h5"
        subprocess.run([sys.executable, "-c", "from meso_macro.cli import run_stage; import sys;"
                        " run_stage('nft', sys.argv[1], sys.argv[2], [], None, True, {})",
                        a.config, str(nft)], env=dict(os.environ, PYTHONPATH=str(ROOT)),
                       check=True)
        for k in range(a.repeat):
            for name, root, sets in variants:
                r = _run(root, a.config, nft, tmp, f"{name}-{k}", a.press, sets)
                rows[name].append(r)
                print(f"{name:13s} run {k}: fem {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU, "
                      f"{r['steps']} steps, "
                      f"{r['newton_iterations']} Newton iterations, mu {r['mu_final']:.4f} "
                      f"({r['package']})", flush=True)
        kt = kernel_times({name: Path(tmp) / f"fit-{name}-0.h5" for name, _, _ in variants})
    ref = "baseline" if "baseline" in rows else "exp-constant"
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
    harness.write_json(a.json, {"machine": harness.machine(), "config": a.config,
                                "press": a.press, "rows": rows,
                                "ratio": {n: best[n] / best[ref] for n in best},
                                "cpu_ratio": {n: cpu[n] / cpu[ref] for n in cpu},
                                "law_update_us": kt, "reference": ref})


if __name__ == "__main__":
    main()
