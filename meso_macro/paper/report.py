"""``python -m meso_macro.paper DIR``: the paper's study as one Markdown report.

Reads the artifacts ``make paper`` writes into DIR (``nft-rz20.h5``, ``fit-rz56.h5``,
``fem-rz20-p0.45.h5``, ``loc-rz20-p0.45-points.h5`` ...), draws every figure with the stages'
own plot functions into ``DIR/figures``, and writes ``DIR/report.md``: the figures (analogs of the
paper's Figs. 3, 4, 6-11, 13, 14), every level's mesoscale figures (μ_ss, Sr, T, kn, kt) with
their estimated errors (nft.h5 ``error/``, printed ``0.412 ± 0.006``; none for an artifact
without ``error/``), the fitted parameters, the FE forces, the loop-closure table, the run
times, and one sentence per figure with the verdict on the paper's stated tendency (holds,
within error or fails, :mod:`meso_macro.paper.tendencies`) and its margin, decided from the
numbers (not asserted).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import sys
from pathlib import Path

import numpy as np

from .. import __version__
from ..artifacts import open_artifact
from ..diskio import atomic_path
from .nft_figures import QUANTITIES, errors_sentence, pm
from .rate import rate_section
from .tendencies import COUNT, Verdict, evaluate, loc_points, nft_levels


def _attr(f, name, default=float("nan")):
    return f.attrs.get(name, default)


def _verdict(v: Verdict) -> str:
    return f"**{v}**"


def _holds(ok: bool) -> str:
    """The verdict on a check of FE or localization numbers with no error estimate."""
    return _verdict(Verdict.HOLDS if ok else Verdict.FAILS)


def _is_artifact(path) -> bool:
    """mmc artifacts only (not the XDMF side files' heavy-data .h5)."""
    from ..errors import ArtifactError

    try:
        open_artifact(path, None).close()
    except ArtifactError:
        return False
    return path.stem.split("-")[0] in ("nft", "fit", "fem", "loc")


class Study:
    """The artifacts of one study folder, by name (stem)."""

    def __init__(self, folder: Path):
        self.dir = Path(folder)
        self.paths = {p.stem: p for p in sorted(self.dir.glob("*.h5")) if _is_artifact(p)}

    def has(self, name):
        return name in self.paths

    def open(self, name, stage):
        return open_artifact(self.paths[name], stage)

    def names(self, prefix):
        return [n for n in self.paths if n.startswith(prefix + "-")]


def _figures(study: Study, outdir: Path) -> dict[str, list[Path]]:
    """Draw every figure; returns {role: [png, ...]}."""
    import importlib

    outdir.mkdir(parents=True, exist_ok=True)
    figs: dict[str, list[Path]] = {}

    def draw(role, stage, names):
        names = [n for n in names if study.has(n)]
        if not names:
            return
        mod = importlib.import_module(f"meso_macro.plot.{stage}")
        sub = outdir / role          # one folder per figure group: shared names never collide
        sub.mkdir(parents=True, exist_ok=True)
        figs[role] = list(mod.plot([study.paths[n] for n in names], sub))

    draw("nft", "nft", study.names("nft"))
    draw("fit", "fit", study.names("fit"))
    draw("fem-p0.25", "fem", ["fem-rz20-p0.25", "fem-rz56-p0.25"])
    draw("fem-rz20-press", "fem", ["fem-rz20-p0.25", "fem-rz20-p0.45"])
    draw("fem-p0.35", "fem", ["fem-rz20-p0.35", "fem-rz56-p0.35"])
    draw("fem-p0.45", "fem", ["fem-rz20-p0.45"])
    for n in study.names("loc"):
        draw(n, "localize", [n])
    return figs


def _img(p: Path, base: Path) -> str:
    return f"![{p.stem}]({os.path.relpath(p, base)})"


def _say(lines, tends, section) -> None:
    """One sentence per tendency of ``section``: claim, verdict, margin, numbers."""
    for t in tends:
        if t.section == section:
            lines.append(f"*{t.claim}*: {_verdict(t.verdict)} ({t.margin}) — {t.detail}.")


#: Decimal places of each mesoscale figure (None: 4 significant digits).
_DECIMALS = {"mu_ss": 3, "sr": 4, "T": None, "kn": None, "kt": None}


def _fig(lv, q, i) -> str:
    """Level ``i``'s figure ``q`` of ``lv`` with its estimated error."""
    return pm(lv.value[q][i], lv.rel[q][i], _DECIMALS[q])


def _nft_section(study, lines, tends, bem=None):
    """``## 1``: how the mesoscale errors were estimated (for the NFTs of ``study`` and of
    the BEM study ``bem``), then every level's μ_ss, Sr, T, kn, kt with their errors, and the
    tendencies of the NFT."""
    levels = nft_levels(study)
    named = dict(levels)
    if bem is not None:
        named.update({f"bem/{n}": lv for n, lv in nft_levels(bem).items()})
    if named:
        lines += [errors_sentence(named), ""]
    if not levels:
        return
    lines.append("| surface | Rz (µm) | fn (MPa) | μ_ss | Sr | T = τ Sr (MPa) | "
                 "kn (MPa/mm) | kt (MPa/mm) |")
    lines.append("|---|---|---|---|---|---|---|---|")
    for n, lv in levels.items():
        for i, fn in enumerate(lv.fn):
            lines.append(f"| {n} | {lv.rz * 1e3:.1f} | {fn:g} | "
                         + " | ".join(_fig(lv, q, i) for q in QUANTITIES) + " |")
    lines.append("")
    _say(lines, tends, "nft")
    lines.append("")


def _table(study, kind, lines, columns):
    """The study's runs of ``kind``; if there are any, the head of their Markdown table (the
    ``columns`` and the separator row) is appended to ``lines``."""
    names = study.names(kind)
    if names:
        lines.append("| " + " | ".join(columns) + " |")
        lines.append("|" + "---|" * len(columns))
    return names


def _fit_section(study, lines):
    names = _table(study, "fit", lines, ("fit", "form", "αn (MPa/mm)", "αt (MPa/mm)",
                                          "r (1/mm)", "b (1/MPa)", "τ (MPa)", "evolution",
                                          "max rms / τSr", "steady residual"))
    if not names:
        return
    for n in names:
        with study.open(n, "fit") as f:
            p = dict(f["params"].attrs)
            rms = f["rms"][()]
            ss_m, ss_M = f["ft_ss_meso"][()], f["ft_ss_macro"][()]
            rel = np.max(np.abs(ss_M - ss_m) / np.maximum(np.abs(ss_m), 1e-300))
            scale = np.max(np.abs(ss_m))
        form = str(p.get("form", "exp-constant"))
        # b parametrises T(fn) only in the exp sliding form; a table form's T is the NFT's
        b = f"{p['b']:.4g}" if form.startswith("exp") else "– (table)"
        at = f"{p['alpha_t']:.4g}" + (" at fn_ref" if form.endswith("kt") else "")
        lines.append(f"| {n} | {form} | {p['alpha_n']:.4g} | {at} | {p['r']:.4g} | "
                     f"{b} | {p['tau']:.4g} | {p['evolution']} | "
                     f"{np.max(rms) / scale:.2%} | {rel:.2%} |")
    lines.append("")


def _centre_index(f):
    nodes = f["mesh/nodes"][()]
    cn = f["mesh/contact_nodes"][()]
    return int(np.argmin(np.hypot(nodes[cn, 0], nodes[cn, 1])))


def _fem_section(study, lines, tends):
    names = _table(study, "fem", lines, ("run", "steps", "Newton iterations",
                                          "Fz end of pressing (N)", "Fx steady (N)", "Fx/Fz",
                                          "wall time (s)"))
    if not names:
        return {}
    steady = {}
    for n in names:
        with study.open(n, "fem") as f:
            force, px = f["force"][()], f["plate_x"][()]
            its = int(np.sum(f["newton/iterations"][()]))
            iA = int(np.flatnonzero(px <= 0)[-1]) if np.any(px <= 0) else 0
            fz, fx = abs(force[iA, 2]), abs(force[-1, 0])
            steady[n] = fx
            lines.append(f"| {n} | {px.size} | {its} | {fz:.4g} | {fx:.4g} | "
                         f"{fx / max(abs(force[-1, 2]), 1e-300):.3f} | "
                         f"{float(_attr(f, 'wall_time_s')):.1f} |")
    lines.append("")
    _say(lines, tends, "fem")
    lines.append("")
    return steady


def _loc_section(study, lines, tends):
    names = _table(study, "loc", lines, ("localization", "point", "node (x, y) mm",
                                          "distance (mm)", "fn at C (MPa)", "Sr at C",
                                          "steady closure", "history closure"))
    if not names:
        return
    info = loc_points(study)
    for n in names:
        with study.open(n, "localize") as f:
            for pt in f["points"]:
                g = f["points"][pt]
                xy = g.attrs["xy_node"]
                rec = info[(n, pt)]
                lines.append(f"| {n} | {pt} | ({xy[0]:.2f}, {xy[1]:.2f}) | "
                             f"{float(g.attrs['distance']):.3f} | {rec['fn_C']:.4f} | "
                             f"{rec['sr_C']:.4f} | {rec['closure']:.2%} | "
                             f"{float(g.attrs['closure_history']):.2%} |")
    lines.append("")
    _say(lines, tends, "loc")
    lines.append("")


def _closure_section(study, lines, worst_n=5):
    """The per-node loop closure of every loc artifact with a field: p50, p95, worst, and the
    worst nodes with the NFT protocol their FE history over the closure window resembles
    (:func:`meso_macro.localization.resemble.resemble`)."""
    import h5py
    import numpy as np

    from ..localization.history import window_start
    from ..localization.resemble import resemble

    rows = []
    for n in study.names("loc"):
        with study.open(n, "localize") as f:
            if "field/closure" not in f:
                continue
            c = f["field/closure"][()]
            cand, xy = f["field/candidates"][()], f["field/xy"][()]
            spread = f["field/closure_spread"][()] if "field/closure_spread" in f else None
            fem_path = json.loads(f.attrs["inputs"])[0]["path"]
            rows.append((n, str(f.attrs.get("realization", 0)), c, cand, xy, spread,
                         fem_path))
    if not rows:
        return
    lines.append("| localization | realization | nodes | p50 | p95 | worst | sampling p95 |")
    lines.append("|---|---|---|---|---|---|---|")
    for n, real, c, _, _, spread, _ in rows:
        ok = c[np.isfinite(c)]
        sp = "" if spread is None else f"{np.nanpercentile(spread, 95):.2%}"
        lines.append(f"| {n} | {real} | {ok.size} | {np.percentile(ok, 50):.2%} | "
                     f"{np.percentile(ok, 95):.2%} | {ok.max():.2%} | {sp} |")
    lines.append("")
    for n, _, c, cand, xy, _, fem_path in rows:
        with h5py.File(fem_path, "r") as fem:
            fn, u = fem["contact/fn"][()], fem["contact/u"][()]
            R = fem["contact/R"][()] if "contact/R" in fem else None
            i_w = window_start(fem["plate_x"][()])
        order = [int(i) for i in np.argsort(np.where(np.isfinite(c), -c, np.inf))[:worst_n]]
        names = [resemble(fn[i_w:, cand[k]], u[i_w:, cand[k]],
                          None if R is None else R[i_w:, cand[k]]) for k in order]
        lines.append(f"Worst nodes of {n} (closure, position mm, mean FE R over the window, "
                     "the protocol the history resembles): " + "; ".join(
                         f"{c[k]:.2%} at ({xy[k, 0]:.2f}, {xy[k, 1]:.2f}), R "
                         f"{np.nan if R is None else R[i_w:, cand[k]].mean():.2f}, {p}"
                         for k, p in zip(order, names)) + ".")
        lines.append("")


def _times_section(study, lines):
    lines.append("| artifact | stage | wall time (s) |")
    lines.append("|---|---|---|")
    total = 0.0
    for n, p in study.paths.items():
        with open_artifact(p, None) as f:
            t = float(_attr(f, "wall_time_s"))
            total += 0 if np.isnan(t) else t
            lines.append(f"| {n} | {f.attrs['stage']} | {t:.1f} |")
    lines.append(f"| **total** | | **{total:.1f}** |")
    lines.append("")


# ---------------------------------------------------------------- the BEM mesoscale
def _bem_centre(path):
    """(Sr at C, steady closure, fn at C) of the centre point of a localization."""
    with open_artifact(path, "localize") as f:
        g = f["points"]["center"]
        iC = int(g["map_steps"][2])
        return float(g["sr"][iC]), float(g.attrs["closure"]), float(g["fn"][iC])


def _bem_figures(folder: Path, bem: Study, gw: Study) -> list[Path]:
    import importlib

    out = folder / "figures" / "bem"
    pngs = []
    if gw.has("nft-rz20") and bem.has("nft-rz20"):
        from ..plot.bem import plot_models
        pngs += plot_models({"GW": gw.paths["nft-rz20"], "BEM": bem.paths["nft-rz20"]}, out)
    for name, stage in (("fit-rz20", "fit"), ("fem-rz20-p0.45", "fem"),
                        ("loc-rz20-p0.45-center", "localize")):
        if bem.has(name):
            mod = importlib.import_module(f"meso_macro.plot.{stage}")
            pngs += list(mod.plot([bem.paths[name]], out / stage))
    return pngs


def _ratio(g, b, q, j, i) -> str:
    """GW's figure ``q`` at level ``j`` over the BEM's at level ``i``, with the combined
    relative error of the two."""
    return pm(g.value[q][j] / b.value[q][i], np.hypot(g.rel[q][j], b.rel[q][i]), 3)


def _bem_mu_table(bem: Study, gw: Study, lines) -> None:
    """μ_ss and Sr of each surface's NFT on both mesoscales, level by level, with their
    estimated errors (the errors of section 1)."""
    lines.append("| surface | fn (MPa) | μ_ss GW | μ_ss BEM | Sr GW | Sr BEM | Sr GW/BEM |")
    lines.append("|---|---|---|---|---|---|---|")
    times = []
    lv_b, lv_g = nft_levels(bem), nft_levels(gw)
    for rz in ("rz20", "rz56"):
        name = f"nft-{rz}"
        if name not in lv_b:
            continue
        b = lv_b[name]
        times.append(f"{name} (model `{b.model}`) {b.wall_time_s:.1f} s")
        g = lv_g.get(name)
        for i, f in enumerate(b.fn):
            if g is None:
                cells = ["–", _fig(b, "mu_ss", i), "–", _fig(b, "sr", i), "–"]
            else:
                j = int(np.argmin(np.abs(g.fn - f)))
                cells = [_fig(g, "mu_ss", j), _fig(b, "mu_ss", i), _fig(g, "sr", j),
                         _fig(b, "sr", i), _ratio(g, b, "sr", j, i)]
            lines.append(f"| {rz} | {f:g} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("The BEM NFTs (`configs/paper-<rz>-bem.yaml`) took " + ", ".join(times) + ".")


def _cells(t) -> str:
    """``verdict | margin`` cells of a tendency (``not run`` when ``t`` is None)."""
    return f"{_verdict(t.verdict)} | {t.margin}" if t else "not run | –"


def _tendencies_beside(other: Study, gw_tends, lines, label: str, under: str,
                       folder: str, numbers: str) -> None:
    """Every tendency of the paper decided on the main runs (``gw_tends``, column ``GW``) and
    on the folder of ``other`` (column ``label``): one row each, with the verdict and the
    margin (the deciding difference against its combined error) of each; then the count
    ("Under ``under`` ... the runs `make paper` writes into ``folder``")."""
    t_b = {t.claim: t for t in evaluate(other)}
    t_g = {t.claim: t for t in gw_tends}
    claims = list(t_g) + [c for c in t_b if c not in t_g]
    lines += ["", f"| tendency | GW | GW margin | {label} | {label} margin | {numbers} |",
              "|---|---|---|---|---|---|"]
    for c in claims:
        g, b = t_g.get(c), t_b.get(c)
        lines.append(f"| {c} | {_cells(g)} | {_cells(b)} | {b.detail if b else '–'} |")
    n = {v: sum(t.verdict == v for t in t_b.values()) for v in Verdict}
    lines += ["", f"Under {under} {len(t_b)} of the paper's {COUNT} tendencies were evaluated "
              f"(the runs `make paper` writes into {folder}): {n[Verdict.HOLDS]} hold, "
              f"{n[Verdict.WITHIN_ERROR]} within error, {n[Verdict.FAILS]} fail.", ""]


def _bem_section(gw: Study, bem: Study, lines, gw_tends) -> None:
    """``## 6``: the paper's study on the BEM mesoscale beside GW: μ_ss and Sr of both NFTs,
    the laws fitted on them, the FE and the centre localization at press 0.45 mm, and the
    table of every tendency of the paper decided on both mesoscales (``gw`` the folder's
    study, ``bem`` its bem/ study, ``gw_tends`` the folder's tendencies)."""
    folder = gw.dir
    if not bem.has("nft-rz20"):
        lines += ["No BEM run in this folder (make paper writes them into bem/).", ""]
        return
    _bem_mu_table(bem, gw, lines)
    _bem_fits(bem, gw, lines)
    _bem_fem_loc(bem, gw, lines)
    _tendencies_beside(bem, gw_tends, lines, "BEM", "the BEM", "bem/", "the BEM's numbers")
    for p in _bem_figures(folder, bem, gw):
        lines.append(_img(p, folder))
    lines.append("")


def _bem_fits(bem: Study, gw: Study, lines) -> None:
    """The law fitted on each NFT: one row per surface and model."""
    rows = [(f"{label} {rz}", st, f"fit-{rz}") for rz in ("rz20", "rz56")
            for label, st in (("GW", gw), ("BEM", bem)) if st.has(f"fit-{rz}")]
    if not rows:
        return
    lines += ["", "| law fitted on | form | αn (MPa/mm) | αt (MPa/mm) | r (1/mm) | "
              "T(fn_ref)/fn_ref |", "|---|---|---|---|---|---|"]
    for label, st, name in rows:
        with st.open(name, "fit") as f:
            p = dict(f["params"].attrs)
            fn, ss = f["fn"][()], f["ft_ss_macro"][()]
        j = int(np.argmin(np.abs(fn - float(p["fn_ref"]))))
        lines.append(f"| {label} | {p.get('form', '')} | {p['alpha_n']:.4g} | "
                     f"{p['alpha_t']:.4g} | {p['r']:.4g} | {ss[j] / fn[j]:.3f} |")
    lines.append("")


def _bem_fem_loc(bem: Study, gw: Study, lines) -> None:
    """The FE force and the centre's Sr and closure on the BEM-fitted law against GW's."""
    name = "fem-rz20-p0.45"
    if bem.has(name):
        with bem.open(name, "fem") as f:
            fx_b, fz_b = abs(f["force"][-1, 0]), abs(f["force"][-1, 2])
        text = f"FE at press 0.45 mm on the BEM-fitted law: Fx = {fx_b:.4g} N, Fx/Fz = " \
               f"{fx_b / max(fz_b, 1e-300):.3f}"
        if gw.has(name):
            with gw.open(name, "fem") as f:
                fx_g, fz_g = abs(f["force"][-1, 0]), abs(f["force"][-1, 2])
            text += f" (GW law: {fx_g:.4g} N, {fx_g / max(fz_g, 1e-300):.3f})"
        lines.append(text + ".")
    name = "loc-rz20-p0.45-center"
    if not bem.has(name):
        lines.append("Centre localization on the BEM surface: not in this folder "
                     "(`make paper-bem` writes bem/loc-rz20-p0.45-center.h5).")
    else:
        sr_c, clo, fn_c = _bem_centre(bem.paths[name])
        text = (f"Centre localization on the BEM surface at press 0.45 mm: fn at C = "
                f"{fn_c:.4f} MPa, Sr at C = {sr_c:.4f}, steady loop closure {clo:.2%}")
        if gw.has("loc-rz20-p0.45-center"):
            s_g, c_g, _ = _bem_centre(gw.paths["loc-rz20-p0.45-center"])
            text += f" (GW: Sr {s_g:.4f}, closure {c_g:.2%})"
        lines.append(text + f". *The loop closes under the BEM* (closure below 5 %): "
                     f"{_holds(clo < 0.05)}.")


def write_report(folder) -> Path:
    """Draw the figures and write ``folder/report.md``; returns its path."""
    folder = Path(folder)
    study = Study(folder)
    bem = Study(folder / "bem")
    figs = _figures(study, folder / "figures")
    tends = evaluate(study)
    L = ["# The paper's study: meso–macro coupled analysis (Ozaki et al. 2020)", "",
         f"Generated {_dt.datetime.now(_dt.timezone.utc).isoformat(timespec='seconds')} by "
         f"mmc {__version__} (`make paper`) on {platform.node()} ({os.cpu_count()} cores, "
         f"Python {platform.python_version()}). Stand-in values replace the paper's lost "
         "Table 1 (see configs/paper-*.yaml); compare tendencies, not numbers.", ""]

    def add(role, title):
        if role in figs:
            L.append(f"### {title}")
            L.append("")
            L.extend(_img(p, folder) for p in figs[role])
            L.append("")

    L += ["## 1. Numerical friction test (Figs. 3, 4)", ""]
    _nft_section(study, L, tends, bem)
    add("nft", "NFT curves and μ_ss(fn)")
    L += ["## 2. Identified macroscale law", ""]
    _fit_section(study, L)
    add("fit", "Macro law (open circles) on the NFT (Figs. 3, 4 analogs)")
    L += ["## 3. Finite element analysis (Figs. 6, 7, 8A, 10A, 13A)", ""]
    _fem_section(study, L, tends)
    add("fem-p0.25", "Press 0.25 mm, both roughness levels (Figs. 6, 7)")
    add("fem-rz20-press", "Rz 20 µm, press 0.25 vs 0.45 mm (Fig. 8A)")
    add("fem-p0.35", "Press 0.35 mm, both roughness levels (Fig. 10A)")
    add("fem-p0.45", "Press 0.45 mm, Rz 20 µm (Fig. 13A)")
    L += ["## 4. Localization and loop closure (Figs. 8B, 9, 10B, 11, 13B, 14)", ""]
    _loc_section(study, L, tends)
    for n in study.names("loc"):
        add(n, n)
    L += ["### Closure per contact node", ""]
    _closure_section(study, L)
    L += ["## 5. Run times", ""]
    _times_section(study, L)
    L += ["## 6. The boundary-element mesoscale (docs/bem.md)", ""]
    _bem_section(study, bem, L, tends)
    L += ["## 7. Friction in time (docs/rate.md)", ""]
    rate_section(folder / "rate", L, folder)
    L += ["The paper's tendencies with rate effects on (configs/paper-<rz>-rate.yaml at the "
          "paper's velocity, rate/tend/), beside the rate-free ones of sections 1–4:"]
    _tendencies_beside(Study(folder / "rate" / "tend"), tends, L, "rate on", "rate effects",
                       "rate/tend/", "the numbers with rate on")
    out = folder / "report.md"
    with atomic_path(out) as tmp:
        tmp.write_text("\n".join(L) + "\n")
    return out


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m meso_macro.paper DIR", file=sys.stderr)
        return 2
    print(write_report(argv[0]))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
