"""Where the FE set-up's peak memory comes from: stages in a fresh process.  Not a test.

    python -m bench.setup_memory [--scenes paper,deep,fine] [--baseline REV]
                                 [--json bench/out/setup_memory.json]

For each scene of ``bench.fem`` and each variant (``head``: this tree's ``meso_macro``;
``base``: the package of git revision ``REV``), one child process builds the model as the
``fem`` stage does (mesh, B-bar stiffness, Dirichlet reduction, candidates, condensed solver)
and reads ``VmHWM`` (peak resident set) and ``VmRSS`` from ``/proc/self/status`` after each
stage: ``imports``, ``mesh``, ``stiffness`` (assembly + reduction + candidates), ``factor``
(right after CHOLMOD's numerical factorisation returns, inside the solver's set-up; the
function ``sksparse.cholmod.cholesky`` is wrapped to sample), ``solver`` (set-up done: ``S``
built).  ``solver HWM − factor RSS`` is what the compliance set-up adds on top of the factor
(``Factor.L()``'s copy, dense blocks, ``S``).  tracemalloc does not see CHOLMOD's memory,
hence ``/proc``.  One thread per child (``MMC_THREADS=1``) unless set.
"""
from __future__ import annotations

import argparse
import os
import re
import tempfile
import time
from pathlib import Path

from bench import fem as bench_fem
from bench import harness

ROOT = harness.ROOT


def _status():
    txt = Path("/proc/self/status").read_text()
    return {k: int(re.search(rf"{k}:\s+(\d+)", txt).group(1)) / 1024.0
            for k in ("VmHWM", "VmRSS")}


def _child(scene, out_json):
    """Build the model of ``scene`` in this process, sampling memory between the stages."""
    import numpy as np
    import sksparse.cholmod as chm

    from meso_macro.config import resolve
    from meso_macro.fem.contact import auto_contact_radius, candidate_set
    from meso_macro.fem.hex8 import stiffness
    from meso_macro.fem.dirichlet import node_dofs, reduce_dirichlet
    from meso_macro.fem.threads import limit_threads

    t0 = time.perf_counter()
    stages = []

    def sample(name):
        stages.append({"stage": name, "t_s": time.perf_counter() - t0, **_status()})

    original = chm.cholesky

    def cholesky(*args, **kwargs):
        f = original(*args, **kwargs)
        sample("factor")
        return f

    chm.cholesky = cholesky
    from meso_macro.fem.analysis import make_solver
    from meso_macro.fem.mesh import hemisphere_mesh

    cfg = resolve(bench_fem.SCENES[scene])
    fem, m = cfg["fem"], cfg["fem"]["mesh"]
    sample("imports")
    with limit_threads():
        mesh = hemisphere_mesh(fem["radius"], m["h_contact"], m["r_refine"], m["h_far"],
                               half=fem["half"])
        sample("mesh")
        K = stiffness(mesh.nodes, mesh.cells, cfg["material"]["E"], cfg["material"]["nu"])
        top = np.asarray(mesh.top, dtype=np.int64)
        fixed = np.concatenate([node_dofs(top, (0, 1, 2)), node_dofs(mesh.symmetry, (1,))])
        values = np.concatenate([np.tile([0.0, 0.0, -1.0], top.size),
                                 np.zeros(len(mesh.symmetry))])
        red = reduce_dirichlet(K, fixed, values)
        del K
        cs = candidate_set(mesh, auto_contact_radius(fem["radius"], fem["press"],
                                                     m["h_contact"]))
        sample("stiffness")
        solver = make_solver("condensed", red.K_ff, red.lift, red.free, cs, fem["solver"])
        sample("solver")
    st = solver.stats
    harness.write_json(out_json, {
        "stages": stages, "dofs": int(red.K_ff.shape[0]), "candidates": int(cs.n),
        "s_shape": list(solver.S.shape), "s_mb": solver.S.nbytes / 2**20,
        "nnz_factor": int(st.nnz_factor), "time_factor_s": float(st.time_factor),
        "time_setup_s": float(st.time_setup)})


def _run(scene, src):
    one = {} if "MMC_THREADS" in os.environ else {"MMC_THREADS": "1"}
    return harness.child_json("bench.setup_memory", "--child", scene,
                              src=None if src == str(ROOT) else src, **one)


def _report(scene, variant, r):
    s = {x["stage"]: x for x in r["stages"]}
    lines = [f"[{scene}] {variant}: {r['dofs']} free DOFs, c = {r['candidates']}, "
             f"nnz(L) = {r['nnz_factor']}, S {r['s_shape'][0]} x {r['s_shape'][1]} = "
             f"{r['s_mb']:.0f} MB, factor {r['time_factor_s']:.2f} s, "
             f"S set-up {r['time_setup_s']:.2f} s"]
    for x in r["stages"]:
        lines.append(f"    {x['stage']:10} HWM {x['VmHWM']:8.1f}  RSS {x['VmRSS']:8.1f} MB"
                     f"  t {x['t_s']:7.2f} s")
    lines.append(f"    set-up peak {s['solver']['VmHWM']:.0f} MB; added after the factor "
                 f"{s['solver']['VmHWM'] - s['factor']['VmRSS']:.0f} MB")
    return "\n".join(lines)


def main(argv=None):
    p = harness.parser(__doc__, "setup_memory", scenes="paper,deep,fine")
    p.add_argument("--baseline", default=None, metavar="REV")
    p.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.child:
        _child(*a.child)
        return
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        srcs = {"head": str(ROOT)}
        if a.baseline:
            srcs = {"base": bench_fem.baseline_source(a.baseline, tmp), **srcs}
        for scene in a.scenes.split(","):
            for variant, src in srcs.items():
                r = results.setdefault(scene, {})[variant] = _run(scene, src)
                print(_report(scene, variant, r), flush=True)
    harness.write_json(a.json, {"machine": harness.machine(), "baseline": a.baseline,
                                "results": results})
    print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
