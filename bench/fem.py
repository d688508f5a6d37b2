"""Benchmark of the FE stage (issue 4): factorise once (condensed) vs refactorise.  Not a test.

    .venv/bin/python bench/fem.py [--scenes quick,paper,peer] [--refactor-steps 20] [--full]
                                  [--json bench/out/fem.json]

For each scene, in one run on the same machine, ``mmc fem`` (the library entry point
``run_stage``, artifact and fields included) is run in a child process per solver mode so that
each gets its own peak resident memory (``ru_maxrss``):

* ``condensed`` (``fem.solver_mode=condensed``, the default): the stiffness factorised once
  with the candidates' DOFs ordered last, Newton on the contact loads through the compliance
  ``S = P K⁻¹ Pᵀ`` (see ``meso_macro/fem/newton.py``);
* ``refactor``: Newton on all free DOFs, ``K + Pᵀ k P`` assembled and factorised at every
  iteration (CHOLMOD with a reused analysis when symmetric, SuperLU on a METIS order when not).

Scenes:

``quick``  h_contact 0.5 mm, r_refine 2.5 mm, h_far 3 mm, press 0.25 mm in 5 steps, 0.3 mm of
           sliding (dt 0.25 s, 12 steps); subloading law (parameters of a quick fit).
``paper``  the default mesh (0.2 mm within 3 mm of the pole, 1.5 mm far), press 0.45 mm in 10
           steps, 1 mm of sliding at 0.1 mm/s, dt 0.1 s (100 steps); subloading law.
``peer``   the same mesh, Coulomb μ = 0.5 (αn = αt = 100 E/h), press 0.25 mm in 10 increments,
           0.5 mm of sliding in 50 (dt 0.1 s).  FElupe 11.3 needed ~330 Newton iterations and
           400-800 s for it.

The refactorising runs of ``paper`` and ``peer`` are cut after the pressing phase and
``--refactor-steps`` sliding steps (``--full``: the whole history); the speed-up is measured on
exactly those steps: ``(setup + those steps)`` of both modes, from the artifacts' per-step
wall times; the full refactorising time is also extrapolated (setup + mean step time × all
steps).  Targets: peer ≥ 20× faster than FElupe (≤ 20 s), paper < 5 min, condensed ≥ 5×
faster than refactorising.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
FELUPE_S = (400.0, 800.0)
FELUPE_ITERATIONS = 330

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

    data = json.loads(json.dumps(SCENES[scene]))
    data["fem"]["solver_mode"] = mode
    if slide is not None:
        data["fem"]["slide"] = slide
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cfg_path, upstream = write_scene(tmp, data)
        out = tmp / "fem.h5"
        t0 = time.perf_counter()
        summary = run_stage("fem", cfg_path, out, quiet=True, upstream=upstream)
        wall = time.perf_counter() - t0
        m = _metrics(out, wall, summary)
    m["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    Path(out_json).write_text(json.dumps(m))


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
        }
    m["setup_s"] = timings["mesh"] + timings["stiffness"] + timings["solver"]
    m["time_per_step_s"] = float(np.mean(steps_wall[1:])) if steps_wall.size > 1 else 0.0
    m["time_per_iteration_s"] = (float(np.sum(steps_wall[1:]) / max(its.sum(), 1)))
    m["summary"] = summary
    return m


# ------------------------------------------------------------------ parent
def _run_case(scene, mode, slide=None):
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as tf:
        out_json = tf.name
    cmd = [sys.executable, __file__, "--child", scene, mode, str(slide), out_json]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT)
    m = json.loads(Path(out_json).read_text())
    os.unlink(out_json)
    m["process_s"] = time.perf_counter() - t0
    return m


def _compare(cond, ref):
    """Speed-up of condensed over refactor on the steps both ran (and extrapolated)."""
    n = ref["steps"]
    cond_same = cond["setup_s"] + float(np.sum(cond["step_wall_s"][1:n + 1]))
    ref_same = ref["setup_s"] + float(np.sum(ref["step_wall_s"][1:]))
    ref_full = ref["setup_s"] + ref["time_per_step_s"] * cond["steps"]
    return {"steps_compared": n, "condensed_s": cond_same, "refactor_s": ref_same,
            "speedup": ref_same / cond_same,
            "refactor_full_extrapolated_s": ref_full,
            "speedup_full_extrapolated": ref_full / (cond["setup_s"]
                                                     + float(np.sum(cond["step_wall_s"][1:]))),
            "speedup_per_iteration": ref["time_per_iteration_s"]
            / max(cond["time_per_iteration_s"], 1e-12)}


def _table(results):
    head = (f"{'scene':7} {'mode':9} {'nodes':>6} {'dofs':>6} {'cand':>5} {'steps':>5} "
            f"{'iters':>5} {'fact':>5} {'wall s':>8} {'setup s':>8} {'s/step':>7} "
            f"{'s/iter':>7} {'RSS MB':>7}")
    lines = [head, "-" * len(head)]
    for scene, r in results.items():
        for mode in ("condensed", "refactor"):
            m = r.get(mode)
            if m is None:
                continue
            lines.append(f"{scene:7} {mode:9} {m['nodes']:6d} {m['dofs']:6d} "
                         f"{m['candidates']:5d} {m['steps']:5d} {m['newton_iterations']:5d} "
                         f"{m['factorizations']:5d} {m['wall_s']:8.2f} {m['setup_s']:8.2f} "
                         f"{m['time_per_step_s']:7.3f} {m['time_per_iteration_s']:7.3f} "
                         f"{m['peak_rss_mb']:7.0f}")
        c = r.get("comparison")
        if c:
            lines.append(f"{'':7} speed-up over the {c['steps_compared']} steps both ran: "
                         f"{c['speedup']:.1f}x ({c['condensed_s']:.1f} s vs "
                         f"{c['refactor_s']:.1f} s); full history (refactor extrapolated "
                         f"{c['refactor_full_extrapolated_s']:.0f} s): "
                         f"{c['speedup_full_extrapolated']:.1f}x; per iteration "
                         f"{c['speedup_per_iteration']:.1f}x")
    return "\n".join(lines)


def _targets(results):
    out = {}
    if "peer" in results:
        w = results["peer"]["condensed"]["wall_s"]
        out["peer_vs_felupe"] = {"wall_s": w, "speedup_vs_400s": FELUPE_S[0] / w,
                                 "speedup_vs_800s": FELUPE_S[1] / w, "target": ">= 20x",
                                 "met": FELUPE_S[0] / w >= 20.0,
                                 "newton_iterations": results["peer"]["condensed"][
                                     "newton_iterations"],
                                 "felupe_iterations": FELUPE_ITERATIONS}
    if "paper" in results:
        w = results["paper"]["condensed"]["wall_s"]
        out["paper_under_5_min"] = {"wall_s": w, "met": w < 300.0}
    sp = {s: r["comparison"]["speedup_full_extrapolated"] for s, r in results.items()
          if "comparison" in r}
    out["condensed_vs_refactor"] = {"speedup_full": sp, "target": ">= 5x",
                                    "met": all(v >= 5.0 for v in sp.values())}
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenes", default="quick,paper,peer")
    p.add_argument("--refactor-steps", type=int, default=20,
                   help="sliding steps of the refactorising runs of paper and peer")
    p.add_argument("--full", action="store_true", help="refactorising runs over the whole history")
    p.add_argument("--no-refactor", action="store_true")
    p.add_argument("--json", default=str(ROOT / "bench" / "out" / "fem.json"))
    p.add_argument("--child", nargs=4, metavar=("SCENE", "MODE", "SLIDE", "OUT"),
                   help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.child:
        scene, mode, slide, out = a.child
        _child(scene, mode, None if slide == "None" else float(slide), out)
        return
    results = {}
    load0 = os.getloadavg()
    for scene in a.scenes.split(","):
        r = results[scene] = {}
        print(f"[{scene}] condensed ...", flush=True)
        r["condensed"] = _run_case(scene, "condensed")
        if a.no_refactor:
            continue
        slide = None
        if scene != "quick" and not a.full:
            f = SCENES[scene]["fem"]
            slide = a.refactor_steps * f["dt"] * 0.1          # velocity 0.1 mm/s
        print(f"[{scene}] refactor{'' if slide is None else f' (slide {slide:g} mm)'} ...",
              flush=True)
        r["refactor"] = _run_case(scene, "refactor", slide)
        r["comparison"] = _compare(r["condensed"], r["refactor"])
    report = {"machine": {"platform": platform.platform(), "python": platform.python_version(),
                          "cpus": os.cpu_count(), "loadavg_start": load0,
                          "loadavg_end": os.getloadavg(),
                          "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS")},
              "scenes": {k: v["fem"] for k, v in SCENES.items() if k in results},
              "subloading_parameters": SUBLOADING, "results": results,
              "targets": _targets(results)}
    table = _table(results)
    print(table)
    print(json.dumps(report["targets"], indent=1))
    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
    Path(a.json).write_text(json.dumps(report, indent=1))
    print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
