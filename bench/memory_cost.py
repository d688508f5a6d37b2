"""Side-by-side FE cost of the friction memories ``none`` and ``asperity`` (issue 22).  Not a test.

    python -m bench.memory_cost [--config configs/paper-rz20.yaml] [--press 0.45]
        [--repeat 2] [--threads N] [--baseline-root DIR] [--profile]
        [--json bench/out/memory_cost.json]

One NFT artifact of the config is made, then one fit per memory (``fit.memory=none``, the
paper's law form, and ``fit.memory=asperity``, what ``auto`` picks on a GW NFT).  Then, in
child processes alternating the memories on the same machine in one run, ``mmc fem`` (library
entry point ``run_stage``) on each fit.  Each child reports the stage's wall and CPU time
(``time.process_time``, less sensitive to a loaded machine), the time and count of
``Law.update`` calls and the law's *replayed* cost (every twentieth call's inputs kept, replayed
after the run seven times, the best of each, times the number of calls: little affected by
other jobs, unlike the run's own times), Newton iterations, GMRES iterations (``solver`` attribute
``krylov_iterations``), dense factorisations, row updates, the final force and its peak
resident set (``os.wait4``; it includes the kept inputs, ``kept_mb``).  The table gives the best of the repeats and the ratios to
``none``.  The law kernels are compiled (or loaded from numba's cache) before anything is
timed.

``--baseline-root DIR`` (repeatable): one more row, ``asperity@DIR``, the fem of the package
under ``DIR`` (e.g. ``git archive main | tar -x -C DIR``) on the same asperity fit.
``--threads N``: the children run with ``MMC_THREADS=N``.  ``--profile``: one more child per
memory under cProfile, the top functions by own time.
Target (issue 22): asperity ≤ 1.10× none.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from bench import harness

ROOT = harness.ROOT
MEMORIES = ("none", "asperity")

CHILD = r"""
import cProfile, io, json, pstats, sys, time
import h5py
import numpy as np
from meso_macro.cli import run_stage
from meso_macro.friction import laws
cfg, fit, fem, press, prof = sys.argv[1:6]
calls = {"n": 0, "s": 0.0}
kept = []
_update = laws.Law.update
def update(self, p, du, state, tangent=True):
    if calls["n"] % EVERY == 0:
        kept.append((self, np.array(p), np.array(du), np.array(state), tangent))
    t = time.perf_counter()
    r = _update(self, p, du, state, tangent)
    calls["s"] += time.perf_counter() - t
    calls["n"] += 1
    return r
laws.Law.update = update
EVERY, REPLAYS = 20, 7
def _timed(law, p, du, state, tangent):
    t = time.perf_counter()
    _update(law, p, du, state, tangent)
    return time.perf_counter() - t
pr = cProfile.Profile() if prof == "1" else None
t0, c0 = time.perf_counter(), time.process_time()
if pr is not None:
    pr.enable()
s = run_stage("fem", cfg, fem, [f"fem.press={press}"], None, True, {"fit": fit})
if pr is not None:
    pr.disable()
out = {"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
       "stage_wall_s": s["wall_s"], "newton_iterations": s["newton_iterations"],
       "steps": s["steps"], "force_N": s["force_N"], "mu_final": s["mu_final"],
       "law_calls": calls["n"], "law_s": calls["s"]}
best = [min(_timed(*c) for _ in range(REPLAYS)) for c in kept]
out["law_replay_s"] = float(np.mean(best)) * calls["n"]
out["kept_mb"] = sum(c[3].nbytes + c[1].nbytes + c[2].nbytes for c in kept) / 2**20
with h5py.File(fem, "r") as f:
    a = f["solver"].attrs
    for k in ("krylov_iterations", "dense_factorizations", "row_updates",
              "time_contact_solve"):
        out[k] = a[k].item() if hasattr(a[k], "item") else a[k]
    out["timings"] = json.loads(a["timings"])
if pr is not None:
    b = io.StringIO()
    pstats.Stats(pr, stream=b).sort_stats("tottime").print_stats(25)
    out["profile"] = b.getvalue()
print(json.dumps(out))
"""


def _stage(stage, cfg, out, sets, up):
    code = ("from meso_macro.cli import run_stage; import json, sys; "
            "run_stage(sys.argv[1], sys.argv[2], sys.argv[3], json.loads(sys.argv[4]), None,"
            " True, json.loads(sys.argv[5]))")
    subprocess.run([sys.executable, "-c", code, stage, cfg, str(out), json.dumps(sets),
                    json.dumps(up)], env=harness.child_env(), cwd=harness.child_cwd(),
                   check=True)


def _env(threads, src=None):
    return harness.child_env(src, **({"MMC_THREADS": threads} if threads else {}))


def _fem(cfg, fit, fem, press, threads=None, src=None):
    """One timed fem child (the package under ``src``, default this one): its JSON line (the
    last of its output) and peak RSS (MB)."""
    rc, wall, rss, tail = harness.run_process(
        [sys.executable, "-c", CHILD, cfg, str(fit), str(fem), str(press), "0"],
        cwd=harness.child_cwd(), env=_env(threads, src))
    if rc != 0:
        raise RuntimeError(f"fem child failed ({rc}):\n{tail}")
    return json.loads(tail.strip().splitlines()[-1]), rss


WARM = r"""
import sys
import numpy as np
from meso_macro.stages.law import law_from_fit
for fit in sys.argv[1:]:
    law = law_from_fit(fit)
    st = law.initial_state(2)
    for tangent in (True, False):
        law.update(np.array([1e-3, -1e-3]), np.zeros((2, 2)), st, tangent=tangent)
"""


def _warm(fits, src=None):
    """Compile (or load from numba's cache) the law kernels of ``fits`` for the package under
    ``src`` before anything is timed."""
    subprocess.run([sys.executable, "-c", WARM, *map(str, fits)], cwd=harness.child_cwd(),
                   env=_env(None, src), check=True)


def _profile(cfg, fit, fem, press, threads=None):
    """One fem child under cProfile, through a pipe (its JSON is longer than a tail)."""
    p = subprocess.run([sys.executable, "-c", CHILD, cfg, str(fit), str(fem), str(press),
                        "1"], cwd=harness.child_cwd(), env=_env(threads), capture_output=True,
                       text=True, check=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper-rz20.yaml"))
    ap.add_argument("--press", type=float, default=0.45)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--threads", type=int, default=None, help="MMC_THREADS of the children")
    ap.add_argument("--baseline-root", action="append", default=[],
                    help="a folder holding another meso_macro: its fem on the asperity fit")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--json", default=str(harness.OUT / "memory_cost.json"))
    a = ap.parse_args(argv)
    cfg = str(Path(a.config).resolve())
    load0 = harness.loadavg()
    runs = [(m, m, None) for m in MEMORIES]
    for root in a.baseline_root:
        runs.append((f"asperity@{Path(root).name}", "asperity", Path(root).resolve()))
    rows = {name: [] for name, _, _ in runs}
    profiles = {}
    with tempfile.TemporaryDirectory(prefix="memory_cost-") as tmp:
        tmp = Path(tmp)
        nft = tmp / "nft.h5"
        _stage("nft", cfg, nft, [], {})
        for m in MEMORIES:
            _stage("fit", cfg, tmp / f"fit-{m}.h5", [f"fit.memory={m}"], {"nft": str(nft)})
        for src in {src for _, _, src in runs}:
            _warm([tmp / f"fit-{m}.h5" for m in MEMORIES], src)
        for k in range(a.repeat):
            for name, m, src in runs:
                r, rss = _fem(cfg, tmp / f"fit-{m}.h5", tmp / f"fem-{name}-{k}.h5", a.press,
                              a.threads, src)
                r["peak_rss_mb"] = rss
                rows[name].append(r)
                print(f"{name:17s} run {k}: fem {r['wall_s']:.2f} s wall, "
                      f"{r['cpu_s']:.2f} s CPU, "
                      f"law {r['law_s']:.2f} s in {r['law_calls']} calls "
                      f"(replayed {r['law_replay_s']:.3f} s), "
                      f"{r['newton_iterations']} Newton, {r['krylov_iterations']} GMRES, "
                      f"{rss:.0f} MB, F {r['force_N']}, load {harness.loadavg()}", flush=True)
        if a.profile:
            for m in MEMORIES:
                profiles[m] = _profile(cfg, tmp / f"fit-{m}.h5", tmp / f"fem-{m}-p.h5",
                                       a.press, a.threads)["profile"]
                print(f"\n--- profile {m}\n{profiles[m]}")
    best = {m: min(r["wall_s"] for r in v) for m, v in rows.items()}
    cpu = {m: min(r["cpu_s"] for r in v) for m, v in rows.items()}
    law = {m: min(r["law_replay_s"] for r in v) for m, v in rows.items()}
    print(f"\nload before {load0}, after {harness.loadavg()}")
    print("| memory | best fem wall (s) | ratio | best CPU (s) | ratio | law replayed (s) | "
          "Newton | GMRES | peak RSS (MB) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for m, v in rows.items():
        print(f"| {m} | {best[m]:.2f} | {best[m] / best['none']:.3f} | {cpu[m]:.2f} | "
              f"{cpu[m] / cpu['none']:.3f} | {law[m]:.2f} | {v[0]['newton_iterations']} | "
              f"{v[0]['krylov_iterations']} | {max(r['peak_rss_mb'] for r in v):.0f} |")
    harness.write_json(a.json, {"machine": harness.machine(), "config": a.config,
                                "press": a.press, "threads": a.threads,
                                "load_before": load0, "rows": rows,
                                "ratio": {m: best[m] / best["none"] for m in best},
                                "cpu_ratio": {m: cpu[m] / cpu["none"] for m in cpu},
                                "profiles": profiles})


if __name__ == "__main__":
    main()
