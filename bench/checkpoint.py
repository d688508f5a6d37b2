"""Benchmark of `mmc fem` checkpointing and `--resume` (issue 6).  Not a test.

    python -m bench.checkpoint [--scenes quick,paper] [--json bench/out/checkpoint.json]

For each scene (those of ``bench.fem``), in one run on the same machine, one child process
per variant (its own peak resident memory, ``ru_maxrss``):

``off``        ``fem.checkpoint_every = 0``: no periodic checkpoint (the reference);
``10 s``       the default cadence scaled down (every 10 s of wall time);
``every step`` ``fem.checkpoint_every = 1e-9``: a checkpoint after every converged step, the
               worst case (the whole history is rewritten each time);
``resume``     interrupted (KeyboardInterrupt, as Ctrl-C) after half of the steps, then
               ``--resume``: wall time of both parts, and the largest difference of any
               dataset against ``off`` (expected: exactly 0).

Columns: steps, checkpoints written, size of the last checkpoint (MB), mean time per checkpoint
(ms), wall time of the stage, its ratio to ``off``, peak RSS.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench import fem as _bench_fem
from bench import harness

SCENES = _bench_fem.SCENES

VARIANTS = {"off": 0.0, "10 s": 10.0, "every step": 1e-9, "resume": 0.0}


def _setup(tmp, scene, every):
    data = json.loads(json.dumps(SCENES[scene]))
    data["fem"]["checkpoint_every"] = every
    data["fem"]["field_every"] = 0
    return _bench_fem.write_scene(tmp, data)


def _child(scene, variant, out_json, ref_path):
    """One variant in this process; metrics to ``out_json`` (artifact kept at ``ref_path`` for
    ``off``, compared against it for ``resume``)."""
    import h5py

    import meso_macro.stages.fem as stage
    from meso_macro.runner import run_stage
    from meso_macro.fem import checkpoint as ck
    from meso_macro.testing import StopAfter

    sizes, save_s = [], []
    real_save = ck.save

    def timed_save(path, *a, **k):
        t0 = time.perf_counter()
        real_save(path, *a, **k)
        save_s.append(time.perf_counter() - t0)
        sizes.append(os.path.getsize(path))
    ck.save = timed_save
    m = {"scene": scene, "variant": variant}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cfg_path, upstream = _setup(tmp, scene, VARIANTS[variant])
        out = tmp / "fem.h5"
        opts = {"output": out, "resume": False}
        t0 = time.perf_counter()
        if variant == "resume":
            with h5py.File(ref_path) as f:
                half = int(f["time"].size // 2)
            real_bar = stage._bar
            stage._bar = lambda total, progress: StopAfter(half)
            try:
                run_stage("fem", cfg_path, out, quiet=True, upstream=upstream, options=opts)
            except KeyboardInterrupt:
                pass
            stage._bar = real_bar
            m["interrupted_s"] = time.perf_counter() - t0
            t1 = time.perf_counter()
            summary = run_stage("fem", cfg_path, out, quiet=True, upstream=upstream,
                                options={"output": out, "resume": True})
            m["resumed_s"] = time.perf_counter() - t1
            m["resumed_from_step"] = summary.get("resumed_from_step")
        else:
            summary = run_stage("fem", cfg_path, out, quiet=True, upstream=upstream,
                                options=opts)
        m["wall_s"] = time.perf_counter() - t0
        with h5py.File(out) as f:
            m["steps"] = int(f["time"].size - 1)
            m["saves"] = int(f["checkpoint"].attrs["saves"])
            if variant == "resume":
                m["max_abs_diff"] = _max_diff(ref_path, f)
        if variant == "off":
            os.replace(out, ref_path)
    m["checkpoints"] = len(save_s)
    m["ckpt_mb"] = sizes[-1] / 1e6 if sizes else 0.0
    m["save_ms"] = 1e3 * float(np.mean(save_s)) if save_s else 0.0
    m["save_total_s"] = float(np.sum(save_s))
    m["peak_rss_mb"] = harness.peak_rss_mb()
    harness.write_json(out_json, m)


def _max_diff(ref_path, f):
    import h5py

    worst = 0.0
    with h5py.File(ref_path) as r:
        names = []
        r.visit(lambda n: names.append(n) if isinstance(r[n], h5py.Dataset) else None)
        for n in names:
            if n == "newton/wall":
                continue
            a, b = np.asarray(r[n][()], float), np.asarray(f[n][()], float)
            if a.shape != b.shape:
                return float("inf")
            if a.size:
                worst = max(worst, float(np.max(np.abs(a - b))))
    return worst


def _run(scene, variant, ref_path):
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as tf:
        out_json = tf.name
    subprocess.run(harness.child_argv("bench.checkpoint", "--child", scene, variant, out_json,
                                      ref_path), check=True, cwd=harness.child_cwd(),
                   env=harness.child_env())
    m = json.loads(Path(out_json).read_text())
    os.unlink(out_json)
    return m


def _table(rows):
    head = (f"{'scene':6} {'variant':11} {'steps':>5} {'ckpts':>5} {'ckpt MB':>8} "
            f"{'ms/ckpt':>8} {'wall s':>7} {'/off':>6} {'RSS MB':>7}  note")
    lines = [head, "-" * len(head)]
    off = {r["scene"]: r["wall_s"] for r in rows if r["variant"] == "off"}
    for r in rows:
        note = ""
        if r["variant"] == "resume":
            note = (f"stopped {r['interrupted_s']:.1f} s + resumed from step "
                    f"{r['resumed_from_step']} {r['resumed_s']:.1f} s; max |diff| "
                    f"{r['max_abs_diff']:.1e}")
        lines.append(f"{r['scene']:6} {r['variant']:11} {r['steps']:5d} {r['checkpoints']:5d} "
                     f"{r['ckpt_mb']:8.2f} {r['save_ms']:8.1f} {r['wall_s']:7.1f} "
                     f"{r['wall_s'] / off[r['scene']]:6.2f} {r['peak_rss_mb']:7.0f}  {note}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="quick,paper")
    ap.add_argument("--json", default=str(harness.OUT / "checkpoint.json"))
    a = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as keep:
        for scene in a.scenes.split(","):
            ref = Path(keep) / f"{scene}-off.h5"
            for variant in VARIANTS:
                rows.append(_run(scene, variant, ref))
                print(f"  {scene} {variant}: {rows[-1]['wall_s']:.1f} s", file=sys.stderr)
    print(_table(rows))
    out = harness.write_json(a.json, {"machine": harness.machine(), "rows": rows})
    print(f"wrote {out}")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        _child(sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5])
    else:
        main()
