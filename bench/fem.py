"""Benchmark of the FE stage: solver variants side by side.  Not a test.

    python -m bench.fem [--scenes quick,paper,peer] [--variants condensed,refactor]
                        [--baseline REV] [--threads N] [--json bench/out/fem.json]

For each scene, in one run on the same machine, ``mmc fem`` (the library entry point
``run_stage``, artifact, fields and XDMF side files included) is run in a child process per
variant so that each gets its own peak resident memory (``ru_maxrss``) and its whole-process
wall time (interpreter start and imports included):

* a value of ``fem.solver_mode``: ``condensed`` (the default: the stiffness factorised once,
  Newton on the contact loads, each correction by GMRES preconditioned with a kept float32 LU
  of the contact block), ``condensed-lu`` (the same with a float64 LU of the contact block at
  every correction) or ``refactor`` (Newton on all free DOFs, ``K + Pᵀ k P`` factorised at
  every iteration);
* ``base`` (with ``--baseline REV``): the default mode of the package as it was at git revision
  REV (extracted with ``git archive``; or a folder holding ``meso_macro``), to compare a change
  against the code before it in the same run.

Scenes:

``quick``  h_contact 0.5 mm, r_refine 2.5 mm, h_far 3 mm, press 0.25 mm in 5 steps, 0.3 mm of
           sliding (dt 0.25 s, 12 steps); subloading law (parameters of a quick fit).
``paper``  the default mesh (0.2 mm within 3 mm of the pole, 1.5 mm far), press 0.45 mm in 10
           steps, 1 mm of sliding at 0.1 mm/s, dt 0.1 s (100 steps); subloading law.
``peer``   the same mesh, Coulomb μ = 0.5 (αn = αt = 100 E/h), press 0.25 mm in 10 increments,
           0.5 mm of sliding in 50 (dt 0.1 s).  FElupe 11.3 + pypardiso needed 596 s and 310
           Newton iterations for it (recorded once on this machine kind; not rerun here).
``deep``   the paper scene pressed 1.0 mm (about 3× the contact area), 0.3 mm of sliding: the
           time per Newton iteration against the contact-node count (observed exponent).
``fine``   a finer contact mesh (h_contact 0.11 mm within 3 mm of the pole: 164k free DOFs,
           c ≈ 2800 candidates) pressed 1.0 mm in 5 steps, 0.1 mm of sliding: the memory of
           the compliance ``S`` (3c × 3b) and of its set-up when c is in the thousands;
           the line ``S stored`` gives S's size per variant.

The refactorising runs of every scene but ``quick`` are cut after the pressing phase and
:data:`REFACTOR_STEPS` sliding steps; the speed-up is measured on exactly those steps.
Columns: nodes, free DOFs, candidates, most candidates in contact, steps, Newton iterations,
sparse factorisations, whole-process wall time, set-up (mesh + stiffness + solver), stepping,
displacement fields, publishing + XDMF, stepping time per Newton iteration, peak RSS,
candidates whose compliance columns are stored at the end (``Scols``, of ``cand``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from bench import harness

ROOT = harness.ROOT
#: FElupe 11.3 + pypardiso on the peer scene, measured once on this machine kind;
#: recorded, not rerun by this benchmark.
FELUPE_RECORDED_S = 596.0
FELUPE_ITERATIONS = 310
#: Sliding steps of the refactorising runs (but on ``quick``).
REFACTOR_STEPS = 20

#: Subloading parameters of the quick loop's fit (configs/quick.yaml, fit.h5), stand-ins.
SUBLOADING = {"alpha_n": 104.367, "alpha_t": 76.1989, "tau": 0.4, "b": 2.57516, "r": 1802.46,
              "fn_ref": 0.25, "evolution": "cot"}

SCENES = {
    "quick": {"fem": {"press": 0.25, "slide": 0.3, "dt": 0.25, "n_press": 5,
                      "mesh": {"h_contact": 0.5, "r_refine": 2.5, "h_far": 3.0},
                      "law": {"type": "subloading"}}},
    "paper": {"fem": {"press": 0.45, "slide": 1.0, "dt": 0.1, "n_press": 10,
                      "law": {"type": "subloading"}}},
    "peer": {"fem": {"press": 0.25, "slide": 0.5, "dt": 0.1, "n_press": 10,
                     "law": {"type": "coulomb", "mu": 0.5}}},
    "deep": {"fem": {"press": 1.0, "slide": 0.3, "dt": 0.1, "n_press": 10,
                     "law": {"type": "subloading"}}},
    "fine": {"fem": {"press": 1.0, "slide": 0.1, "dt": 0.1, "n_press": 5,
                     "mesh": {"h_contact": 0.11, "r_refine": 3.0, "h_far": 1.5},
                     "law": {"type": "subloading"}}},
}


# ------------------------------------------------------------------ child: one run
def write_scene(tmp, data):
    """``scene.yaml`` of ``data`` in ``tmp`` and, for the subloading law, a fit artifact with
    :data:`SUBLOADING`; returns ``(config path, upstream dict for run_stage)``."""
    from meso_macro.artifacts import atomic_artifact
    from meso_macro.config import dump_config, resolve

    cfg_path = Path(tmp) / "scene.yaml"
    cfg_path.write_text(yaml.safe_dump(data))
    upstream = {}
    if data["fem"]["law"]["type"] == "subloading":
        fit = Path(tmp) / "fit.h5"
        with atomic_artifact(fit, "fit", dump_config(resolve(data))) as f:
            g = f.create_group("params")
            for k, v in SUBLOADING.items():
                g.attrs[k] = v
        upstream["fit"] = str(fit)
    return cfg_path, upstream


def _child(scene, mode, slide, out_json):
    """Run one scene in one mode (in this process) and dump its metrics to ``out_json``."""
    from meso_macro.runner import run_stage
    from meso_macro.progress import QUIET

    data = json.loads(json.dumps(SCENES[scene]))
    data["fem"]["solver_mode"] = mode
    if slide is not None:
        data["fem"]["slide"] = slide
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cfg_path, upstream = write_scene(tmp, data)
        out = tmp / "fem.h5"
        t0 = time.perf_counter()
        summary = run_stage("fem", cfg_path, out, bars=QUIET, upstream=upstream)
        wall = time.perf_counter() - t0
        m = _metrics(out, wall, summary)
    m["peak_rss_mb"] = harness.peak_rss_mb()
    harness.write_json(out_json, m)


def _metrics(out, wall, summary):
    import h5py

    with h5py.File(out) as f:
        st = dict(f["solver"].attrs)
        timings = json.loads(st.pop("timings"))
        its = f["newton/iterations"][()]
        steps_wall = f["newton/wall"][()]
        m = {
            "nodes": int(f["mesh"].attrs["n_nodes"]), "cells": int(f["mesh"].attrs["n_cells"]),
            "dofs": int(f["mesh"].attrs["n_dofs_free"]),
            "candidates": int(f["mesh"].attrs["n_candidates"]),
            "steps": int(its.size - 1), "newton_iterations": int(its.sum()),
            "cutbacks": int(f["newton/cutbacks"][()].sum()),
            "factorizations": int(st["factorizations"]), "solves": int(st["solves"]),
            "backend": str(st["backend"]), "mode": str(st["mode"]),
            "time_factor_s": float(st["time_factor"]), "time_solve_s": float(st["time_solve"]),
            "time_setup_s": float(st["time_setup"]), "wall_s": wall,
            "timings": timings, "step_wall_s": steps_wall.tolist(),
            "force_end_N": f["force"][-1].tolist(),
            "max_active": int(f["contact/n_contact"][()].max()),
            "mean_active": float(f["contact/n_contact"][()][1:].mean()),
            "stage_s": float(f.attrs["wall_time_s"]),
            # candidates whose compliance columns are stored (a baseline that does not
            # record it stores all of them)
            "s_columns": int(st.get("s_columns", f["mesh"].attrs["n_candidates"])),
        }
    m["finalize_s"] = wall - m["stage_s"]          # publishing + XDMF side files
    # the stored compliance S (3c × 3b float64) at the end of the run
    m["s_mb"] = 3 * m["candidates"] * 3 * m["s_columns"] * 8 / 2**20
    m["setup_s"] = timings["mesh"] + timings["stiffness"] + timings["solver"]
    m["time_per_step_s"] = float(np.mean(steps_wall[1:])) if steps_wall.size > 1 else 0.0
    m["time_per_iteration_s"] = (float(np.sum(steps_wall[1:]) / max(its.sum(), 1)))
    m["summary"] = summary
    return m


# ------------------------------------------------------------------ parent
def baseline_source(rev, into):
    """The package ``meso_macro`` of git revision ``rev`` extracted into ``into`` (or ``rev``
    itself when it is a folder holding ``meso_macro``); returns the folder for PYTHONPATH."""
    if (Path(rev) / "meso_macro").is_dir():
        return str(Path(rev).resolve())
    arc = subprocess.run(["git", "archive", rev, "meso_macro"], cwd=ROOT, check=True,
                         capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=arc, check=True)
    return str(into)


def _run_case(scene, variant, slide=None, src=None, threads=None):
    """One child process: ``variant`` is a solver mode, or ``base`` (the condensed mode of
    the baseline source ``src``)."""
    base = variant == "base"
    t0 = time.perf_counter()
    m = harness.child_json("bench.fem", "--child", scene, "condensed" if base else variant,
                           slide, src=src if base else None,
                           **({"MMC_THREADS": threads} if threads else {}))
    m["process_s"] = time.perf_counter() - t0
    m["variant"] = variant
    return m


def _compare(cond, ref):
    """Speed-up of condensed over refactor on the steps both ran, and per iteration."""
    n = ref["steps"]
    cond_same = cond["setup_s"] + float(np.sum(cond["step_wall_s"][1:n + 1]))
    ref_same = ref["setup_s"] + float(np.sum(ref["step_wall_s"][1:]))
    return {"steps_compared": n, "condensed_s": cond_same, "refactor_s": ref_same,
            "speedup": ref_same / cond_same, "speedup_per_iteration": ref["time_per_iteration_s"]
            / max(cond["time_per_iteration_s"], 1e-12)}


def _table(results, variants):
    head = (f"{'scene':7} {'variant':10} {'nodes':>6} {'dofs':>6} {'cand':>5} {'maxA':>5} "
            f"{'steps':>5} {'iters':>5} {'fact':>4} {'proc s':>7} {'setup s':>7} "
            f"{'steps s':>7} {'fields':>6} {'xdmf':>5} {'s/iter':>7} {'RSS MB':>7} {'Scols':>5}")
    lines = [head, "-" * len(head)]
    for scene, r in results.items():
        for v in variants:
            m = r[v]
            t = m["timings"]
            lines.append(f"{scene:7} {v:10} {m['nodes']:6d} {m['dofs']:6d} "
                         f"{m['candidates']:5d} {m['max_active']:5d} {m['steps']:5d} "
                         f"{m['newton_iterations']:5d} {m['factorizations']:4d} "
                         f"{m['process_s']:7.2f} {m['setup_s']:7.2f} {t['steps']:7.2f} "
                         f"{t['fields']:6.2f} {m['finalize_s']:5.2f} "
                         f"{m['time_per_iteration_s']:7.4f} {m['peak_rss_mb']:7.0f} "
                         f"{m['s_columns']:5d}")
        c = r.get("comparison")
        if c:
            lines.append(f"{'':7} condensed over refactor on the {c['steps_compared']} steps "
                         f"both ran: {c['speedup']:.1f}x ({c['condensed_s']:.1f} s vs "
                         f"{c['refactor_s']:.1f} s); per iteration "
                         f"{c['speedup_per_iteration']:.1f}x")
        if "base" in r:
            for v in variants[1:]:
                lines.append(f"{'':7} {v} / base: whole process "
                             f"{r[v]['process_s'] / r['base']['process_s']:.3f}, stage "
                             f"{r[v]['stage_s'] / r['base']['stage_s']:.3f}, stepping "
                             f"{r[v]['timings']['steps'] / r['base']['timings']['steps']:.3f}")
    return "\n".join(lines)


def _scaling(results, variant):
    """Observed exponent of time per Newton iteration against the mean touching-node count,
    paper (press 0.45) → deep (press 1.0)."""
    a, b = results["paper"][variant], results["deep"][variant]
    ratio_t = b["time_per_iteration_s"] / a["time_per_iteration_s"]
    ratio_n = b["mean_active"] / a["mean_active"]
    return {"variant": variant, "contact_nodes": [a["mean_active"], b["mean_active"]],
            "s_per_iteration": [a["time_per_iteration_s"], b["time_per_iteration_s"]],
            "exponent": float(np.log(ratio_t) / np.log(ratio_n)), "target": "<= 1.5"}


def _targets(results, main_variant):
    out = {}
    if "peer" in results:
        m = results["peer"][main_variant]
        out["peer_whole_process"] = {
            "process_s": m["process_s"], "target_s": 6.0, "met": m["process_s"] <= 6.0,
            "felupe_recorded_s": FELUPE_RECORDED_S,
            "ratio_vs_felupe_recorded": FELUPE_RECORDED_S / m["process_s"],
            "newton_iterations": m["newton_iterations"],
            "felupe_recorded_iterations": FELUPE_ITERATIONS}
    if "paper" in results and "deep" in results:
        out["scaling"] = _scaling(results, main_variant)
    return out


def main(argv=None):
    p = harness.parser(__doc__, "fem", scenes="quick,paper,peer")
    p.add_argument("--variants", default="condensed,refactor",
                   help="solver modes to run side by side (fem.solver_mode values)")
    p.add_argument("--baseline", default=None, metavar="REV",
                   help="also run the condensed mode of git revision REV (or of a folder "
                        "holding meso_macro) as variant 'base'")
    p.add_argument("--threads", type=int, default=None, help="MMC_THREADS of the children")
    p.add_argument("--child", nargs=4, metavar=("SCENE", "MODE", "SLIDE", "OUT"),
                   help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.child:
        scene, mode, slide, out = a.child
        _child(scene, mode, None if slide == "None" else float(slide), out)
        return
    variants = (["base"] if a.baseline else []) + a.variants.split(",")
    results = {}
    machine0 = harness.machine()
    with tempfile.TemporaryDirectory() as tmp:
        src = baseline_source(a.baseline, tmp) if a.baseline else None
        for scene in a.scenes.split(","):
            r = results[scene] = {}
            for v in variants:
                slide = None
                if v == "refactor" and scene != "quick":
                    slide = REFACTOR_STEPS * SCENES[scene]["fem"]["dt"] * 0.1   # 0.1 mm/s
                print(f"[{scene}] {v}{'' if slide is None else f' (slide {slide:g} mm)'} ...",
                      flush=True)
                r[v] = _run_case(scene, v, slide, src, a.threads)
            if "condensed" in r and "refactor" in r:
                r["comparison"] = _compare(r["condensed"], r["refactor"])
    main_variant = next(v for v in variants if v != "base")
    report = {"machine": dict(machine0, mmc_threads=a.threads),
              "baseline": a.baseline, "variants": variants,
              "scenes": {k: v["fem"] for k, v in SCENES.items() if k in results},
              "subloading_parameters": SUBLOADING, "results": results,
              "targets": _targets(results, main_variant)}
    print(_table(results, variants))
    for scene, r in results.items():
        print(f"{scene:7} S stored (MB, 3c x 3b float64): "
              + ", ".join(f"{v} {r[v]['s_mb']:.0f}" for v in variants if v in r))
    t = report["targets"].get("peer_whole_process")
    if t:
        print(f"peer scene, whole process: {t['process_s']:.2f} s; FElupe 11.3 + pypardiso "
              f"needed {FELUPE_RECORDED_S:.0f} s (recorded on this machine kind, not rerun "
              f"here): {t['ratio_vs_felupe_recorded']:.0f}x")
    print(json.dumps(report["targets"], indent=1))
    harness.write_json(a.json, report)
    print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
