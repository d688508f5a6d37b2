"""Study: the fitted law under the BEM's history protocols, per ``fit.memory`` (docs/model.md §7).

For each scene of :data:`SCENES`: ``mmc nft`` with ``nft.protocols`` on the BEM, then the
fit's identification (:func:`meso_macro.fit.identify_forms`), the memory
(:func:`meso_macro.fit.memory.apply_memory`) and the protocol errors
(:func:`meso_macro.fit.protocols.protocol_errors`), the functions ``mmc fit`` calls, for each
candidate of :data:`CANDIDATES` (the memory, and ``fit.k_max`` as configured or infinite).
Besides the per-level ``rms_rel`` it keeps, for ``curve``, what explains its errors: the
steady stress at the end of ``fn_step_up`` (macro over meso), at the turn of ``turn_90``
the meso's ``ft_x/ft_ss`` and its y-stiffness ``Δft_y/Δu_y`` over the NFT's ``kt``, and
the identified turning factors.  ``quick`` runs
the paper scene on 250 pixels and the self-affine one on 128 (a smoke run).

Run: ``python -m bench.studies bem_protocols [--quick]`` writes
``bench/results/bem_protocols.json``.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TARGET = 0.02
#: Scenes: the config and its ``--set`` overrides (the paper lattice on the grid its
#: ``nft.bem.pixels: auto`` picks, 1000² of 1 µm; the self-affine map: H 0.8, short cutoff
#: 8 pixels on 256² over 1 mm², its six levels from Sr ≈ 0.016 to 0.21, slid 60 µm so that
#: every level's monotone test reaches ft ≥ 0.99 τ Sr, ``validity/full_sliding_min``).
SCENES = {
    "paper-rz20-bem": ("paper-rz20-bem.yaml", ["nft.protocols=true"]),
    "self-affine": ("paper-rz20-bem.yaml", [
        "surface.source=self_affine", "surface.n=256", "surface.side=1.0",
        "surface.hurst=0.8", "surface.short_cutoff=0.03125", "nft.bem.pixels=256",
        "nft.protocols=true", "nft.fn=[0.0005,0.001,0.002,0.004,0.007,0.01]",
        "fit.fn_ref=0.004", "nft.u_max=0.06", "nft.n_u=121", "nft.light_contacts=0"]),
}
QUICK_PIXELS = {"paper-rz20-bem": 250, "self-affine": 128}
#: (name, fit.memory, fit.k_max infinite?, protocols given to the memory?): ``curve`` with the
#: protocols identifies its turning factors and carries the release (docs/model.md §7);
#: without them it is the plain element law on the NFT's curves.
CANDIDATES = (("none", "none", False, True), ("iwan", "iwan", False, True),
              ("iwan, k_max inf", "iwan", True, True),
              ("curve, plain elements", "curve", False, False),
              ("curve", "curve", False, True), ("curve, k_max inf", "curve", True, True))


def _overrides(name: str, quick: bool) -> list:
    sets = list(SCENES[name][1])
    if quick:
        px = "surface.n" if name == "self-affine" else "nft.bem.pixels"
        sets = [s for s in sets if not s.startswith(px + "=")] + [f"{px}={QUICK_PIXELS[name]}"]
    return sets


def fits(cfg_path, sets, nft_path) -> dict:
    """Every candidate's per-level errors on the BEM NFT ``nft_path`` (module docstring)."""
    import h5py

    from meso_macro.config.load import load_config
    from meso_macro.fit import FitOptions, identify_forms
    from meso_macro.fit.memory import apply_memory
    from meso_macro.fit.protocols import protocol_errors
    from meso_macro.stages._nft_levels import read_nft
    from meso_macro.stages.fit import k_max_of

    cfg = load_config(cfg_path, sets)
    out = {}
    with h5py.File(nft_path, "r") as nft:
        full = float(nft["validity"].attrs.get("full_sliding_min", float("nan")))
        for name, memory, inf, given in CANDIDATES:
            opts = FitOptions.from_section(cfg["fit"] | {"k_max": math.inf if inf
                                                         else k_max_of(cfg)})
            src = read_nft(nft, opts)
            res, _ = identify_forms(src.levels, opts, src.path)
            apply_memory(res, memory, protocols=nft["protocols"] if given else None)
            errs = protocol_errors(res.params, nft["protocols"], res.ft_ss_meso, res.substeps)
            out[name] = {
                "fn": [float(x) for x in res.fn],
                "curve_rms_rel": [float(x) for x in res.rms / res.ft_ss_meso],
                "protocols": {p: [float(x) for x in e.rms_rel] for p, e in errs.items()}}
            if name == "curve":
                out[name].update(_curve_diagnostics(res, errs) | {"full_sliding_min": full})
    return out


def _curve_diagnostics(res, errs) -> dict:
    """What explains ``curve``'s errors: the steady stress at the end of ``fn_step_up``
    (macro over meso), the meso's ``ft_x/ft_ss`` at the turn of ``turn_90`` and its
    y-stiffness over the first increment after it over the NFT's ``kt`` (the law's is
    ``kt`` less its turning), and the identified turning factors at the NFT's levels."""
    import numpy as np

    up, turn = errs["fn_step_up"], errs["turn_90"]
    i = int(np.argmax(turn.u[:, 1] > 0))
    du = float(turn.u[i, 1] - turn.u[i - 1, 1])
    ky = (turn.ft_meso[:, i, 1] - turn.ft_meso[:, i - 1, 1]) / du / np.asarray(res.kt)
    knots = np.asarray(res.params.get("fn_levels", res.fn), np.float64)
    phi = res.params.get("turn_levels")
    return {"step_up_end": [float(x) for x in up.ft_macro[:, -1, 0] / up.ft_meso[:, -1, 0]],
            "turn_R": [float(x) for x in turn.ft_meso[:, i - 1, 0] / res.ft_ss_meso],
            "turn_ky": [float(x) for x in ky], "turn_du_mm": du,
            "turn_phi": None if phi is None else
            [float(np.interp(f, knots, phi)) for f in res.fn]}


def run(quick: bool = False, nfts: dict | None = None) -> dict:
    """The candidates on every scene of :data:`SCENES`; ``nfts`` (scene -> nft.h5) reuses
    NFTs already computed with the scene's overrides instead of running them."""
    import time

    from meso_macro.progress import QUIET
    from meso_macro.runner import run_stage

    scenes = {}
    with tempfile.TemporaryDirectory(prefix="mmc-bem-protocols-") as d:
        for name, (cfg, _) in SCENES.items():
            sets = _overrides(name, quick)
            path = (nfts or {}).get(name)
            wall = None
            if path is None:
                path = Path(d) / f"nft-{name}.h5"
                t0 = time.perf_counter()
                run_stage("nft", ROOT / "configs" / cfg, path, sets, bars=QUIET)
                wall = time.perf_counter() - t0
            scenes[name] = {"config": cfg, "sets": sets, "nft_wall_s": wall,
                            "candidates": fits(ROOT / "configs" / cfg, sets, path)}
    return {"quick": bool(quick), "target": TARGET, "scenes": scenes}


def render(data: dict) -> str:
    """``## History protocols on the BEM``: worst level per protocol and candidate."""
    from meso_macro.meso.protocols import PROTOCOLS

    t = data["target"]
    L = ["## History protocols on the BEM", "",
         "The fitted law along the BEM's history protocols (docs/model.md §7): per scene and "
         "candidate memory the worst level's RMS of |ft_macro − ft_meso| over the steady "
         f"stress (its level in MPa), target ≤ {t:.0%}; `{data['_run']['command']}`"
         + (" (quick run)" if data["quick"] else "")
         + ", with the functions `mmc fit` calls. `curve` (what `fit.memory: auto` resolves "
         "to on a BEM NFT) is `iwan`'s elements with the skeleton of each level taken from "
         "the NFT's own mean curve and the NFT's kt as initial stiffness, with the release "
         "of force as `T` falls and the turning factors identified from `turn_90` "
         "(docs/model.md §7); `curve, plain elements` is the same without those two rules; "
         "`iwan` takes the fitted law's curve `T R(u)` with one `r` for all levels and "
         "`αt = c kt`; `k_max inf` refits without the FE's interface compliance in series.",
         ""]
    for s, sc in data["scenes"].items():
        head = f"**{s}** (`configs/{sc['config']}` with `" + " ".join(
            f"--set {x}" for x in sc["sets"]) + "`)"
        if sc.get("nft_wall_s"):
            head += f"; its NFT took {sc['nft_wall_s']:.0f} s"
        L += [head, "", "| candidate | monotone curve | " + " | ".join(PROTOCOLS) + " |",
              "|---|---|" + "---|" * len(PROTOCOLS)]
        for name, r in sc["candidates"].items():
            fn = r["fn"]

            def worst(v):
                i = max(range(len(v)), key=lambda k: v[k])
                return f"{v[i]:.2%} ({fn[i]:g})" + ("" if v[i] <= t else " ✗")

            L.append(f"| {name} | {worst(r['curve_rms_rel'])} | "
                     + " | ".join(worst(r["protocols"][p]) for p in PROTOCOLS) + " |")
        c = sc["candidates"]["curve"]
        fn = c["fn"]
        miss = [(p, i) for p in PROTOCOLS for i, v in enumerate(c["protocols"][p]) if v > t]
        L.append("")
        if not miss:
            L.append("`curve` meets the target on every protocol and level.")
        else:
            L.append("`curve` misses at: " + ", ".join(
                f"`{p}` {fn[i]:g} MPa {c['protocols'][p][i]:.2%}" for p, i in miss) + ".")
        L.append(_curve_lines(c, fn))
        L.append("")
    L.append(_winners(data))
    return "\n".join(L)


def _winners(data: dict) -> str:
    """The sentence naming the candidates within the target on every scene, protocol, level
    and on the monotone curve (why ``auto`` resolves to ``curve``)."""
    t = data["target"]
    names = list(next(iter(data["scenes"].values()))["candidates"])

    def within(name):
        for sc in data["scenes"].values():
            r = sc["candidates"][name]
            if max(r["curve_rms_rel"]) > t or any(max(v) > t for v in r["protocols"].values()):
                return False
        return True

    ok = [f"`{n}`" for n in names if within(n)]
    return ("Within the target on every scene, protocol and level: "
            + (", ".join(ok) if ok else "no candidate") + ".")


def _curve_lines(c: dict, fn) -> str:
    """The sentences of :func:`render` on ``curve``'s diagnostics (:func:`_curve_diagnostics`)."""
    def row(v, f="{:.2f}"):
        return ", ".join(f.format(x) for x in v)

    out = (f"The monotone tests reach `ft/(τ Sr)` ≥ {c['full_sliding_min']:.3f} by `u_max`. "
           "At the end of `fn_step_up` (sliding at 1.2 fn) the law's steady stress over the "
           f"meso's is {row(c['step_up_end'], '{:.4f}')} (levels {row(fn, '{:g}')}). At the "
           f"turn of `turn_90` the meso has `ft_x/ft_ss` {row(c['turn_R'])} and its "
           f"y-stiffness over the first {c['turn_du_mm'] * 1e3:.2g} µm after the turn is "
           f"{row(c['turn_ky'])} times the NFT's `kt`")
    if c.get("turn_phi") is not None:
        out += f"; the identified turning factors `φ` are {row(c['turn_phi'], '{:.3f}')}"
    return out + "."
