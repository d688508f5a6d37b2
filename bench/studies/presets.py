"""Preset study: what `--preset fast | default | fine` leaves and costs, per stage, measured
with whole ``mmc <stage>`` processes on the paper scene.  Not a test.

    python -m bench.studies.presets [--quick]      # writes bench/results/presets.json

Its ``run`` reads the committed results of the meso study (the realization spread of the K
study's pool) and of the FE study (the preset meshes against a refined one, the dt study);
run those first (``NEEDS``).  :func:`rows` gives the ``{stage: {preset: {error, time_s,
mem_mb}}}`` that ``mmc <stage> --help`` quotes (meso_macro/presets.json, written by
``python -m bench.accuracy_doc``).
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from bench import harness
from bench.studies._format import mb, sec, table
from bench.studies._scene import BASE_N, FIT_KEYS, identify, params
from meso_macro.fem.hertz import PEER_FORCE

TITLE = "## Choose a preset"
NEEDS = ("meso", "fem")
STAGES = ("nft", "fit", "fem", "localize")
PRESET_NAMES = ("fast", "default", "fine")
WORK = harness.OUT / "accuracy_work"
MMC = str(Path(sys.executable).with_name("mmc"))
#: Wall-time limit of one ``mmc <stage>`` process (s).
STAGE_TIMEOUT = float(os.environ.get("MMC_BENCH_STAGE_TIMEOUT", "900"))
#: The paper scene with only physical keys, so that the preset decides every numerical one.
SCENE = {
    "surface": {"rz": 0.020, "beta": 0.010, "seed": 0},
    "material": {"E": 1.5, "nu": 0.49, "tau": 0.4},
    "nft": {"fn": [0.01, 0.025, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3], "u_max": 0.02},
    "fit": {"fn_ref": 0.25},
    "fem": {"radius": 11.0, "press": 0.25, "velocity": 0.1, "slide": 1.0,
            "law": {"type": "subloading"}},
    "localize": {"points": {"center": [0.0, 0.0], "middle": [0.8, 0.0], "edge": [1.4, 0.0]}},
}
#: Surface seeds of the fit preset's parameter spread.
SEEDS = {True: 6, False: 16}


def scene(quick):
    """The scene of this run (``quick``: a shorter slide)."""
    sc = json.loads(json.dumps(SCENE))
    if quick:
        sc["fem"]["slide"] = 0.3
    return sc


def scene_file(quick):
    import yaml
    p = WORK / ("scene-quick.yaml" if quick else "scene.yaml")
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text("# bench/studies/presets.py: paper scene, physics only (numerics from "
                 "--preset)\n" + yaml.safe_dump(scene(quick), sort_keys=False))
    return p


def preset_cfg(preset, quick):
    from meso_macro.config import load_config
    return load_config(scene_file(quick), preset=preset)


def _artifact(stage, preset, quick):
    return WORK / f"{stage}-{preset}{'-quick' if quick else ''}.h5"


def stage(name, preset, quick, *extra):
    """One ``mmc <name> --preset <preset>`` process: ``(artifact, wall s, peak MB)``."""
    out = _artifact(name, preset, quick)
    argv = [MMC, name, str(scene_file(quick)), "--preset", preset, "-q", "-o", str(out),
            *extra]
    rc, wall, mem, log = harness.run_process(argv, timeout=STAGE_TIMEOUT)
    if rc != 0:
        why = f"killed after {STAGE_TIMEOUT:.0f} s" if rc == -9 else f"exited {rc}"
        raise RuntimeError(f"mmc {name} --preset {preset} {why}: {log.strip()[-300:]}")
    return out, wall, mem


def best_of_two(name, preset, quick, *extra):
    out, wall, mem = stage(name, preset, quick, *extra)
    _, wall2, _ = stage(name, preset, quick, *extra)
    return out, min(wall, wall2), mem


def upstream(name, preset, quick):
    """The preset's nft (name "nft") or fit artifact, made if missing."""
    nft = _artifact("nft", preset, quick)
    if not nft.exists():
        stage("nft", preset, quick)
    if name == "nft":
        return nft
    fit = _artifact("fit", preset, quick)
    if not fit.exists():
        stage("fit", preset, quick, "--nft", str(nft))
    return fit


# ---------------------------------------------------------------- measurements
def measure_nft(quick, meso):
    """Cost of ``mmc nft``; error: the standard error of the preset's K-realization mean of
    mu_ss, sigma/sqrt(K), sigma per level from the meso K study's pool where the preset's
    surface and levels are the pool's (its own K realizations otherwise)."""
    import h5py
    k = (meso or {}).get("K", {})
    res = {}
    for pr in PRESET_NAMES:
        out, wall, mem = best_of_two("nft", pr, quick)
        with h5py.File(out, "r") as f:
            mu, fn = f["mu_ss"][()], f["fn"][()]
        K = mu.shape[1]
        cfg = preset_cfg(pr, quick)
        pooled = bool(k) and cfg["surface"]["n"] == BASE_N and list(fn) == list(k["fn"])
        if pooled:
            rse = np.asarray(k["sigma_rel"]) / math.sqrt(K)
        else:
            rse = mu.std(axis=1, ddof=1) / math.sqrt(K) / mu.mean(axis=1)
        res[pr] = {"K": K, "fn": fn.tolist(), "rel_se": rse.tolist(), "time_s": wall,
                   "mem_mb": mem}
        print(f"  preset nft {pr}: {wall:.1f} s, {mem:.0f} MB", flush=True)
    return res


def measure_fit(quick):
    """Cost of ``mmc fit``; error: parameter spread over surface seeds (1 sigma) and the
    backward-Euler step bias (Richardson against 4x the substeps)."""
    from meso_macro.stages.nft import campaign_from_config as campaign
    res = {}
    for pr in PRESET_NAMES:
        nft = upstream("nft", pr, quick)
        _, wall, mem = best_of_two("fit", pr, quick, "--nft", str(nft))
        cfg = preset_cfg(pr, quick)
        ss = cfg["fit"]["substeps"]
        P = []
        for seed in range(SEEDS[quick]):
            c = json.loads(json.dumps(cfg))
            c["surface"]["seed"] = 1000 + seed
            r = campaign(c)
            P.append(params(identify(r, substeps=ss)))
        spread = {k: float(np.std([p[k] for p in P], ddof=1) / np.mean([p[k] for p in P]))
                  for k in FIT_KEYS}
        fine = params(identify(r, substeps=4 * ss))
        step = {k: (P[-1][k] - fine[k]) / fine[k] * 4 / 3 for k in FIT_KEYS}
        res[pr] = {"seeds": SEEDS[quick], "spread": spread, "step_bias": step, "time_s": wall,
                   "mem_mb": mem}
        print(f"  preset fit {pr}: {wall:.1f} s, {mem:.0f} MB", flush=True)
    return res


def _dt_error(fem, dt):
    """Fx(t) error of the FE dt study at ``dt`` (log-log interpolation), or None."""
    rows = [r for r in (fem or {}).get("dt", {}).get("rows", []) if "err_max" in r]
    if len(rows) < 2:
        return None
    x = np.log([r["dt"] for r in rows])
    y = np.log([max(r["err_max"], 1e-300) for r in rows])
    o = np.argsort(x)
    return float(np.exp(np.interp(math.log(dt), x[o], y[o])))


def measure_fem(quick, fem):
    """Cost of ``mmc fem`` on the paper scene; error: the preset mesh's P(0.25 mm) against
    the globally refined mesh (FE study), the dt study's Fx(t) error at the preset's dt, P
    against the peer codes, and Fx(t) against the finest preset run."""
    import h5py
    glob = {r["mesh"]: r for r in (fem or {}).get("mesh", {}).get("global", {}).get("rows", [])}
    runs, res = {}, {}
    for pr in PRESET_NAMES:
        if quick and pr == "fine":
            continue
        fit = upstream("fit", pr, quick)
        try:
            out, wall, mem = stage("fem", pr, quick, "--fit", str(fit))
        except RuntimeError as e:
            res[pr] = {"failed": str(e)[-300:]}
            continue
        with h5py.File(out, "r") as f:
            runs[pr] = {k: f[k][()] for k in ("time", "press", "plate_x", "force")}
        res[pr] = {"time_s": wall, "mem_mb": mem}
        print(f"  preset fem {pr}: {wall:.1f} s, {mem:.0f} MB", flush=True)
    ref_name = "fine" if "fine" in runs else "default"
    ref = runs.get(ref_name)
    if ref is None:
        return res
    scale = float(np.max(np.abs(ref["force"][:, 0])))
    for pr, r in runs.items():
        i = int(np.flatnonzero(r["plate_x"] == 0)[-1])
        P = float(r["force"][i, 2])
        sl = r["plate_x"] > 0
        e = res[pr]
        e["P_err_peer"] = P / PEER_FORCE[0.25] - 1
        e["dt_err"] = _dt_error(fem, preset_cfg(pr, quick)["fem"]["dt"])
        if pr in glob:
            e["P_err_refined"] = glob[pr]["P_err_ref@0.25"]
        if pr != ref_name:
            e["Fx_err"] = float(np.max(np.abs(r["force"][sl, 0] - np.interp(
                r["time"][sl], ref["time"], ref["force"][:, 0]))) / scale)
            e["Fx_ref"] = ref_name
    return res


def measure_localize(quick):
    """Cost of ``mmc localize``; the loop closure it reports (the model, not numerics)."""
    import h5py
    res = {}
    for pr in PRESET_NAMES:
        fem = _artifact("fem", pr, quick)
        if not fem.exists():
            continue
        nft = upstream("nft", pr, quick)
        try:
            out, wall, mem = best_of_two("localize", pr, quick, "--fem", str(fem),
                                         "--nft", str(nft))
        except RuntimeError as e:
            res[pr] = {"failed": str(e)[-300:]}
            continue
        with h5py.File(out, "r") as f:
            clo = {k: float(f["points"][k].attrs["closure"]) for k in f["points"]}
        res[pr] = {"closure": clo, "time_s": wall, "mem_mb": mem}
        print(f"  preset localize {pr}: {wall:.1f} s", flush=True)
    return res


def run(quick: bool = False) -> dict:
    """Every stage under every preset (``quick``: no fine FE run, a shorter slide)."""
    from meso_macro.config import PRESETS
    meso, fem = harness.load_result("meso"), harness.load_result("fem")
    return {"scene": scene(quick), "definitions": {p: PRESETS.get(p, {}) for p in PRESET_NAMES},
            "nft": measure_nft(quick, meso), "fit": measure_fit(quick),
            "fem": measure_fem(quick, fem), "localize": measure_localize(quick)}


# ---------------------------------------------------------------- text
def pct_s(v):
    if v is None or not math.isfinite(v):
        return "–"
    return f"{100 * v:.2f} %" if abs(v) >= 1e-4 else f"{100 * v:.1e} %"


def error_text(name, e):
    """The one-line error of stage ``name``'s preset entry ``e``."""
    if "failed" in e:
        return f"failed: {e['failed']}"
    if name == "nft":
        rse, fn = e["rel_se"], e["fn"]
        i = int(np.nanargmax(rse))
        ir = int(np.argmin(np.abs(np.asarray(fn) - 0.25)))
        return (f"μ_ss ±{pct_s(rse[i])} (1σ of the K = {e['K']} mean, worst level {fn[i]:g} "
                f"MPa), ±{pct_s(rse[ir])} at {fn[ir]:g} MPa")
    if name == "fit":
        sp, st = e["spread"], e["step_bias"]
        w = max(sp, key=sp.get)
        ws = max(st, key=lambda k: abs(st[k]))
        return (f"{w} ±{pct_s(sp[w])} (1σ over {e['seeds']} seeds; αn ±{pct_s(sp['alpha_n'])}, "
                f"b ±{pct_s(sp['b'])}), step bias {ws} {pct_s(abs(st[ws]))}")
    if name == "fem":
        parts = []
        if "P_err_refined" in e:
            parts.append(f"mesh: P(0.25 mm) {e['P_err_refined'] * 100:+.2f} % vs refined")
        if e.get("dt_err") is not None:
            parts.append(f"dt: Fx(t) {pct_s(e['dt_err'])}")
        if "P_err_peer" in e:
            parts.append(f"P {e['P_err_peer'] * 100:+.2f} % vs peer")
        if "Fx_err" in e:
            parts.append(f"Fx(t) within {pct_s(e['Fx_err'])} of {e['Fx_ref']}")
        return "; ".join(parts)
    clo = e["closure"]
    worst = max(clo, key=clo.get)
    return (f"loop closure (meso vs macro friction: the model, not the numerics) "
            f"{pct_s(clo[worst])} at {worst}, {pct_s(clo.get('center', float('nan')))} at "
            "center")


def rows(data: dict) -> dict:
    """``{stage: {preset: {"error", "time_s", "mem_mb"}}}`` (meso_macro/presets.json)."""
    out = {}
    for st in STAGES:
        d = data.get(st) or {}
        if d:
            out[st] = {pr: {"error": error_text(st, e),
                            "time_s": round(e.get("time_s", math.nan), 2),
                            "mem_mb": round(e.get("mem_mb", math.nan), 1)}
                       for pr, e in d.items()}
    return out


def render(data: dict) -> str:
    """The section: one row per stage and preset, and what each preset sets."""
    sc = data["scene"]
    L = [TITLE, "",
         "`--preset fast | default | fine` on every stage sets its knobs over the config "
         "file's values (`--set` still wins); a `preset:` key in a config applies under "
         "the file's own values. Error: what the preset leaves, measured as stated; time "
         "and memory: the whole `mmc <stage>` process on the paper scene (rz = "
         f"{sc['surface']['rz'] * 1e3:g} µm, press {sc['fem']['press']:g} mm, slide "
         f"{sc['fem']['slide']:g} mm; `bench/studies/presets.py` `SCENE`).", ""]
    tab = []
    for st, d in rows(data).items():
        t_def = d.get("default", {}).get("time_s")
        for pr in PRESET_NAMES:
            e = d.get(pr)
            if e:
                ratio = e["time_s"] / t_def if t_def else float("nan")
                tab.append([f"`{st}`", f"**{pr}**", e["error"], sec(e["time_s"]),
                            mb(e["mem_mb"]), f"×{ratio:.2f}" if math.isfinite(ratio) else "–"])
    L.append(table(["stage", "preset", "error", "time", "peak memory", "time / default"], tab))
    L.append("What each preset sets on top of the schema defaults (`PRESETS` of "
             "`meso_macro.config`):\n")
    for pr in PRESET_NAMES:
        L.append(f"- **{pr}**: `{json.dumps(data['definitions'].get(pr, {}))}`")
    L.append("")
    return "\n".join(L)


if __name__ == "__main__":
    from bench.studies import run_module
    run_module(__file__)
