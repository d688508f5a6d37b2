"""Benchmark of the fem stage's output (issue 15, item 2): this tree against a baseline
revision, interleaved in one process.  Not a test.

    python -m bench.fem_output [--scenes peer,paper] [--baseline d80f217]
                               [--repeat 7] [--json bench/out/fem_output.json]

For each scene (:data:`bench.fem.SCENES`) the history is stepped once with this tree's
code; then the baseline's package (``git archive REV``, imported as ``meso_macro_base``) and
this tree's each build their own model, and their output code runs alternately ``--repeat``
times on the same history: ``_write_fields`` (the displacement fields' back-solves and the
``fem.h5`` writes) into a fresh artifact, then ``finalize`` (the XDMF side files).  Alternating
in one process keeps a loaded machine's drift out of the comparison; medians of the wall
times are reported, with the largest difference between the two ``displacement`` datasets.
The thread count is the stage's (``MMC_THREADS``, ``make -jN``, the CPU affinity).
"""

from __future__ import annotations

import argparse
import importlib
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench import fem as bench_fem
from bench import harness


def _baseline_package(rev, tmp, bench):
    """The ``meso_macro`` package of ``rev`` importable as ``meso_macro_base``."""
    (Path(tmp) / "src").mkdir()
    src = Path(bench.baseline_source(rev, Path(tmp) / "src"))
    dst = Path(tmp) / "pkg"
    shutil.copytree(src / "meso_macro", dst / "meso_macro_base")
    sys.path.insert(0, str(dst))
    return importlib.import_module("meso_macro_base.stages.fem")


def _history(cfg, upstream):
    """Step the scene once with this tree's code; returns ``History.arrays()``."""
    from meso_macro.fem.stepping import Schedule, run
    from meso_macro.stages import fem as stage

    law = stage.build_law(cfg, upstream)
    _, model, _, _ = stage.build(cfg)
    fem = cfg["fem"]
    return run(model, law, Schedule.from_config(fem), tol=fem["newton"]["tol"],
               max_iter=fem["newton"]["max_iter"]).arrays()


def _one(stage, built, cfg, hist, folder):
    """``_write_fields`` into a fresh artifact in ``folder``, then ``finalize``; returns the
    two wall times (s)."""
    from meso_macro.artifacts import atomic_artifact
    from meso_macro.config import dump_config

    mesh, model, rc, _ = built
    out = Path(folder) / "fem.h5"
    with atomic_artifact(out, "fem", dump_config(cfg)) as h5:
        stage._write_mesh(h5, mesh, model, rc)
        stage._write_history(h5, hist, model)
        t0 = time.perf_counter()
        stage._write_fields(h5, model, hist, cfg["fem"]["field_every"])
        t1 = time.perf_counter()
    t2 = time.perf_counter()
    stage.finalize(out, cfg)
    return t1 - t0, time.perf_counter() - t2


def scene_ab(name, stages, repeat, bench):
    """Alternate the output code of ``stages`` (``{"base": module, "head": module}``) on one
    scene; returns medians, the displacement difference and the side files' sizes."""
    import h5py

    from meso_macro.artifacts import open_artifact
    from meso_macro.config import load_config

    with tempfile.TemporaryDirectory() as tmp:
        cfg_path, up = bench.write_scene(tmp, json.loads(json.dumps(bench.SCENES[name])))
        cfg = load_config(cfg_path)
        upstream = {k: open_artifact(v, k) for k, v in up.items()}
        hist = _history(cfg, upstream)
        built = {v: st.build(cfg) for v, st in stages.items()}
        times = {v: [] for v in stages}
        for rep in range(repeat):
            for v, st in stages.items():
                folder = Path(tmp) / f"{v}{rep}"
                folder.mkdir()
                times[v].append(_one(st, built[v], cfg, hist, folder))
                if rep:
                    shutil.rmtree(folder)
        with h5py.File(Path(tmp) / "base0" / "fem.h5") as a, \
                h5py.File(Path(tmp) / "head0" / "fem.h5") as b:
            ua, ub = a["displacement"][()], b["displacement"][()]
        sizes = {v: {p.name: p.stat().st_size for p in (Path(tmp) / f"{v}0").iterdir()}
                 for v in stages}
        for f in upstream.values():
            f.close()
    med = {v: np.median(np.array(t), axis=0).tolist() for v, t in times.items()}
    return {"fields_s": {v: m[0] for v, m in med.items()},
            "xdmf_s": {v: m[1] for v, m in med.items()},
            "displacement_max_rel_diff": float(np.abs(ua - ub).max() / np.abs(ua).max()),
            "sizes": sizes, "repeat": repeat}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenes", default="peer,paper")
    p.add_argument("--baseline", default="d80f217", metavar="REV")
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--json", default=str(harness.OUT / "fem_output.json"))
    a = p.parse_args(argv)
    from meso_macro.fem.threads import limit_threads, thread_count
    from meso_macro.stages import fem as head

    bench = bench_fem
    report = {"machine": harness.machine(), "baseline": a.baseline, "threads": thread_count(),
              "scenes": {}}
    with tempfile.TemporaryDirectory() as tmp, limit_threads(thread_count()):
        stages = {"base": _baseline_package(a.baseline, tmp, bench), "head": head}
        for name in a.scenes.split(","):
            r = report["scenes"][name] = scene_ab(name, stages, a.repeat, bench)
            f, x = r["fields_s"], r["xdmf_s"]
            print(f"{name}: fields {f['base']:.3f} -> {f['head']:.3f} s, XDMF "
                  f"{x['base']:.3f} -> {x['head']:.3f} s, together "
                  f"{f['base'] + x['base']:.3f} -> {f['head'] + x['head']:.3f} s "
                  f"(medians of {a.repeat}, {report['threads']} threads); displacement "
                  f"max relative difference {r['displacement_max_rel_diff']:.1e}", flush=True)
    harness.write_json(a.json, report)
    print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
