"""Law-forms study (`fit.sliding`, `fit.stiffness`): the macro law against the NFT at every
level, its extrapolation beyond the levels, the loop closure on the paper scene and the FE
cost of two forms.  Not a test.

    python -m bench.studies.law_forms [--quick]      # writes bench/results/law_forms.json

For each scene config: ``mmc nft`` and ``mmc fit`` (every form under ``forms/``), then per
form and level the steady error and the curve RMS (:func:`level_errors`).  The extrapolation:
extra NFT levels of the Rz 20 µm surface against the fitted tables.  The closure: every contact
node of the paper run at press 0.45 mm (``fem-rz20-p0.45.h5`` and ``loc-rz20-p0.45-points.h5``,
``--all-nodes``, in ``$MMC_BENCH_PAPER_DIR``, default ``results/paper``; bench/closure.py).
The FE cost: ``mmc fit`` + ``mmc fem`` of two forms in this process after a warm-up, and one
``law.update`` of each fitted law interleaved in this process (bench/law_forms.py).
``quick``: no FE cost runs.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np

from bench import harness
from bench.studies._format import fig_link, pct, sec, table
from meso_macro.config import load_config

TITLE = ("## Law forms (`fit.sliding`, `fit.stiffness`): the macro law against the NFT at "
         "every level")
CONFIGS = ("paper-rz20", "paper-rz56", "wide")
#: |steady error| and curve RMS targets at every level.
TARGETS = {"steady": 0.01, "rms": 0.02}
#: Extra NFT levels of the extrapolation check (MPa), below and above paper-rz20's.
EXTRA_FN = (0.003, 0.005, 0.007, 0.35, 0.4, 0.5)
#: Closure: the last share of the sliding distance averaged over, and its targets.
CLOSURE_WINDOW = 0.2
CLOSURE_TARGETS = {"p95": 0.02, "worst": 0.05}
FIGURE_CONFIG = "wide"
WORK = harness.OUT / "law_forms"
DEFAULT_FORM = "table-kt"


def level_errors(g, u, ft_meso, ft_ss, window):
    """(steady error (L,), curve rms relative (L,)) of the macro curves ``g["ft_macro"]``: the
    mean over the steady window ``u >= (1 - window) u_max`` over the NFT's steady stress,
    minus 1, and ``rms_u(ft_macro - ft_meso)`` over the NFT's steady stress."""
    m = u >= (1.0 - window) * u[-1]
    m[-1] = True
    ftM = g["ft_macro"][()]
    ss = ftM[:, m].mean(axis=1) / ft_ss - 1.0
    rms = np.sqrt(np.mean((ftM - ft_meso) ** 2, axis=1)) / ft_ss
    return ss, rms


def forms_of(name):
    """nft + fit of ``configs/<name>.yaml``; per form and level the steady error and curve
    RMS, the fitted parameters of the artifact's own form."""
    import h5py

    cfg = harness.ROOT / "configs" / f"{name}.yaml"
    nft, fit = WORK / f"nft-{name}.h5", WORK / f"fit-{name}.h5"
    WORK.mkdir(parents=True, exist_ok=True)
    harness.mmc("nft", cfg, "-o", nft)
    harness.mmc("fit", cfg, "--nft", nft, "-o", fit)
    c = load_config(cfg)
    with h5py.File(fit, "r") as f:
        u, fn = f["u"][()], f["fn"][()]
        ft_meso, ft_ss = f["ft_meso"][()], f["ft_ss_meso"][()]
        p = f["params"].attrs
        window = float(p.get("steady_window", 0.1))
        forms = {}
        for k in f["forms"]:
            ss, rms = level_errors(f["forms"][k], u, ft_meso, ft_ss, window)
            forms[k] = {"steady_err": ss.tolist(), "rms_rel": rms.tolist()}
        own = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in p.items()
               if k in ("form", "alpha_t_scale", "r", "alpha_n", "b")}
    return {"config": name, "fn": fn.tolist(), "steady_window": window, "forms": forms,
            "fitted": own, "rz_um": 1e3 * c["surface"]["rz"],
            "scene": {k: c[s][k] for s, k in (("surface", "rz"), ("surface", "beta"),
                                               ("material", "E"), ("material", "nu"),
                                               ("material", "tau"), ("nft", "u_max"),
                                               ("fit", "fn_ref"))},
            "nft": {"realizations": c["nft"]["realizations"], "n_u": c["nft"]["n_u"],
                    "N": c["surface"]["n"] ** 2}}


def extrapolation(name="paper-rz20"):
    """T(fn) and αt(fn)/c of the fitted table-kt law against extra NFT levels (same seed)."""
    import h5py

    from meso_macro.stages.law import law_from_fit
    from meso_macro.stages.nft import campaign_from_config as campaign

    cfg = load_config(harness.ROOT / "configs" / f"{name}.yaml")
    law = law_from_fit(WORK / f"fit-{name}.h5")
    c = json.loads(json.dumps(cfg))
    c["nft"]["fn"] = list(EXTRA_FN)
    r = campaign(c)
    T_nft = r.mu_ss.mean(axis=1) * np.asarray(r.fn)     # the NFT's steady stress
    kt = r.kt.mean(axis=1)
    with h5py.File(WORK / f"fit-{name}.h5", "r") as f:
        scale = float(f["params"].attrs["alpha_t_scale"])
    T = np.asarray(law.strength(np.asarray(EXTRA_FN)))
    at = np.asarray(law.parameters.stiffness_at(np.asarray(EXTRA_FN)))
    return {"config": name, "fn": list(EXTRA_FN), "levels": list(cfg["nft"]["fn"]),
            "T_err": (T / T_nft - 1).tolist(), "alpha_t_scale": scale,
            "alpha_t_err": (at / scale / kt - 1).tolist()}


def closure():
    """Per-node loop closure of the paper run (bench/closure.py), or None without it."""
    from bench.closure import node_closure

    from bench.studies.representative_area import paper_dir

    d = paper_dir()
    fem, loc = d / "fem-rz20-p0.45.h5", d / "loc-rz20-p0.45-points.h5"
    if not (fem.exists() and loc.exists()):
        return None
    return {"scene": "paper-rz20, press 0.45 mm", "window": CLOSURE_WINDOW,
            **node_closure(fem, loc, CLOSURE_WINDOW)}


def fe_cost(config="paper-rz20", press=0.45):
    """``mmc fit`` + ``mmc fem`` of exp-constant and table-kt in this process, after a warm-up
    of the first (bench/law_forms.py), and one ``law.update`` of each fitted law interleaved."""
    from bench import law_forms as lf

    cfg = harness.ROOT / "configs" / f"{config}.yaml"
    variants = {"exp-constant": ["fit.sliding=exp", "fit.stiffness=constant"],
                "table-kt": ["fit.sliding=table", "fit.stiffness=kt"]}
    with tempfile.TemporaryDirectory() as tmp:
        nft = WORK / f"nft-{config}.h5"
        lf._run(cfg, nft, tmp, "warm-up", press, variants["exp-constant"])
        rows = {k: lf._run(cfg, nft, tmp, k, press, v) for k, v in variants.items()}
        kt = lf.kernel_times({k: Path(tmp) / f"fit-{k}.h5" for k in variants})
    return {"config": config, "press": press, "rows": rows, "law_update_us": kt,
            "reference": "exp-constant"}


def run(quick: bool = False) -> dict:
    """Every scene's forms, the extrapolation, the closure and (not quick) the FE cost."""
    out = {"targets": TARGETS, "closure_targets": CLOSURE_TARGETS, "default_form": DEFAULT_FORM,
           "scenes": [forms_of(c) for c in CONFIGS]}
    out["extrapolation"] = extrapolation()
    out["closure"] = closure()
    out["fe_cost"] = None if quick else fe_cost()
    return out


# ---------------------------------------------------------------- text
def _meets(f, t):
    return (max(abs(v) for v in f["steady_err"]) <= t["steady"]
            and max(f["rms_rel"]) <= t["rms"])


def render(data: dict) -> str:
    """The section: the targets table, the extrapolation, the closure and the FE cost."""
    t = data["targets"]
    sc = data["scenes"]
    nan = float("nan")
    n0 = sc[0]["nft"]
    L = [TITLE, "",
         f"Each NFT (`mmc nft`, N = {n0['N']:,}, K = {n0['realizations']}, {n0['n_u']} sliding "
         "points) is fitted in the four forms (`fit.sliding` exp | table × `fit.stiffness` "
         "constant | kt), all of them over all levels weighted by the standard errors of the "
         "level means. Per level: *steady error* = mean of the macro curve over the steady "
         "window (`fit.steady_window`, the last "
         f"{100 * sc[0]['steady_window']:g} % of `u_max`) over the NFT's steady stress, minus "
         "1; *curve RMS* = RMS of macro − meso along `u` over the NFT's steady stress. "
         f"Targets: |steady error| ≤ {100 * t['steady']:g} % and curve RMS ≤ "
         f"{100 * t['rms']:g} % at every level.", ""]
    for s in sc:
        p = s["scene"]
        L.append(f"- `configs/{s['config']}.yaml`: Rz {1e3 * p['rz']:g} µm, β "
                 f"{1e3 * p['beta']:g} µm, E {p['E']:g} MPa, ν {p['nu']:g}, τ {p['tau']:g} MPa, "
                 f"fn {s['fn'][0]:g}–{s['fn'][-1]:g} MPa ({len(s['fn'])} levels), u_max "
                 f"{p['u_max']:g} mm, fn_ref {p['fn_ref']:g} MPa")
    L.append("")
    rows = []
    for s in sc:
        for name, f in sorted(s["forms"].items(), key=lambda kv: kv[0] != data["default_form"]):
            per = ", ".join(f"{x:g}: {100 * a:+.2f}/{100 * b:.2f}"
                            for x, a, b in zip(s["fn"], f["steady_err"], f["rms_rel"]))
            rows.append([s["config"], name, pct(max(abs(v) for v in f["steady_err"])),
                         pct(max(f["rms_rel"])), "meets" if _meets(f, t) else "misses", per])
    L.append(table(["config", "form", "worst steady error", "worst curve RMS", "targets",
                    "per level fn: steady % / RMS %"], rows))
    meets = sorted({n for s in sc for n, f in s["forms"].items()
                    if all(_meets(s2["forms"][n], t) for s2 in sc)})
    L.append("Forms meeting both targets at every level of every scene: "
             + (", ".join(f"`{m}`" for m in meets) if meets else "none") + ". Fitted "
             + "; ".join(f"{s['config']}: αt/kt = {s['fitted'].get('alpha_t_scale', nan):.3f}, "
                         f"r = {s['fitted'].get('r', nan):.0f} /mm" for s in sc) + f" ({data['default_form']}).\n")
    L.append(fig_link(f"law_forms_{FIGURE_CONFIG}.png", f"forms on configs/{FIGURE_CONFIG}.yaml"))
    L += _extrapolation_text(data["extrapolation"])
    L += _closure_text(data.get("closure"), data["closure_targets"])
    L += _cost_text(data.get("fe_cost"))
    return "\n".join(L)


def _extrapolation_text(e):
    fn = e["fn"]
    lo = [i for i, f in enumerate(fn) if f < e["levels"][0]]
    hi = [i for i, f in enumerate(fn) if f > e["levels"][-1]]
    order = lo + [None] + hi
    head = ["fn (MPa)"] + [f"{fn[i]:g}" if i is not None else
                           f"(levels {e['levels'][0]:g}–{e['levels'][-1]:g})" for i in order]
    rows = [[lab] + [f"{100 * e[k][i]:+.2f} %" if i is not None else "" for i in order]
            for lab, k in (("T(fn)", "T_err"), ("αt(fn)/c against kt(fn)", "alpha_t_err"))]
    return ["**Extrapolation** beyond the levels (the power-law tangent in log–log coordinates "
            f"at the end levels), checked against extra NFT levels of `configs/{e['config']}.yaml` "
            "(same seed): relative error of the fitted table against the NFT's steady stress and kt "
            f"(c = αt/kt = {e['alpha_t_scale']:.3f}).", "", table(head, rows)]


def _closure_text(c, t):
    if not c:
        return ["**Closure on the paper scene**: not measured (no paper run at press 0.45 mm "
                "with `--all-nodes`).", ""]
    out = ["**Closure on the paper scene** "
           f"({c['scene']}, `mmc localize --all-nodes`, realization 0): for every contact "
           f"node in contact over the last {100 * c['window']:g} % of the sliding distance, "
           "mean |ft_meso − ft_macro| / mean |ft_macro| over that window "
           f"(bench/closure.py). Targets: 95th percentile ≤ {100 * t['p95']:g} %, worst ≤ "
           f"{100 * t['worst']:g} %.", "",
           table(["nodes", "median", "95th percentile", "worst", "worst node (x, y) mm",
                  "fn over the window (MPa)"],
                 [[c["nodes"], pct(c["median"]), pct(c["p95"]), pct(c["worst"]),
                   f"({c['worst_xy_mm'][0]:.2f}, {c['worst_xy_mm'][1]:.2f})",
                   f"{c['worst_fn_MPa'][0]:.4f}–{c['worst_fn_MPa'][1]:.4f}"]])]
    if "window_node_steps_outside_nft" in c:
        out.append(f"{c['window_node_steps_outside_nft']} of the window's "
                   f"{c['window_node_steps']:,} node-steps have fn outside the NFT levels.\n")
    return out


def _cost_text(fc):
    if not fc:
        return ["**FE cost of the forms**: not measured in this run (`--quick`).", ""]
    ref = fc["reference"]
    rows = fc["rows"]
    kt = fc["law_update_us"]
    tab = [[n, sec(r["wall_s"]), f"{r['wall_s'] / rows[ref]['wall_s']:.3f}", sec(r["cpu_s"]),
            f"{r['cpu_s'] / rows[ref]['cpu_s']:.3f}", r["newton_iterations"], r["steps"],
            f"{kt[n]:.1f} µs", f"{kt[n] / kt[ref]:.3f}"] for n, r in rows.items()]
    return [f"**FE cost** (`configs/{fc['config']}.yaml`, press {fc['press']:g} mm: one NFT, "
            "then `mmc fit` + `mmc fem` of each form in one process after a warm-up, "
            "bench/law_forms.py; one `law.update` with tangent over the paper mesh's contact "
            "candidates, interleaved in one process):", "",
            table(["form", "fem wall", f"wall / {ref}", "fem CPU", "CPU ratio",
                   "Newton iterations", "steps", "law.update", "ratio"], tab)]


def figures(data: dict, figs) -> list:
    """docs/accuracy/law_forms_<config>.png: curve RMS and |steady error| per level of every
    form (meso_macro.plot.fit's forms figure, drawn from the data)."""
    from meso_macro.plot import fit as pf
    from meso_macro.plot.style import pyplot

    s = next(s for s in data["scenes"] if s["config"] == FIGURE_CONFIG)
    d = {"fn": np.asarray(s["fn"]), "params": {"form": data["default_form"]},
         "surface": f"Rz = {s['rz_um']:.1f} µm",
         "forms": {k: {q: np.asarray(v[q]) for q in ("rms_rel", "steady_err")}
                   for k, v in s["forms"].items()}}
    return [pf._forms(pyplot(), d, figs / f"law_forms_{FIGURE_CONFIG}.png")]


if __name__ == "__main__":
    from bench.studies import run_module
    run_module(__file__)
