"""The report's friction-in-time section: ``make paper-rate``'s artifacts in ``DIR/rate/``.

``make paper-rate`` (docs/rate.md) writes into ``DIR/rate/``: ``nft.h5`` and ``fit.h5`` of
``configs/paper-rz20-rate.yaml``, the FE at several plate velocities (``fem-v<v>.h5``,
``fem.protocol: slide``), one slide-hold-slide FE (``fem-shs.h5``, ``fem.holds``) and the centre
node localized in time under it (``loc-shs-center.h5``).  :func:`rate_section` puts beside each
other

- the hemisphere's steady ``F_t/F_n`` at each velocity (fem.h5 ``force`` at the last step) and
  the NFT's ``μ_ss(v)`` at the FE's mean contact pressure (nft.h5 ``rate/mu_ss`` interpolated
  linearly over ``fn`` and over ``ln v``; a speed outside ``rate/v`` extrapolated from its last
  two speeds, and marked);
- the FE's static peak after each hold over its steady force before the first hold
  (fem.h5 ``phase``) and the NFT's ``peak(t_hold)/steady`` (``protocols/slide_hold_slide``) at
  that pressure;
- the localization's closure under the slide-hold-slide (``points/center``: the steady and the
  history closure, the meso and FE peaks after each hold);

and draws them in one figure.  Every number names the dataset it is read from.  Without the
artifacts the section says how to make them.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..artifacts import artifact_config, open_artifact
from ..localization.time_point import hold_peaks, steady_before_holds

#: What the section says when ``DIR/rate/`` holds no rate run.
MISSING = ("No rate runs in this folder: `make paper-rate` writes them into rate/ "
           "(configs/paper-rz20-rate.yaml's NFT and fit, the FE at 0.01, 0.1, 1 and 10 mm/s "
           "and after holds of 1-1000 s, the centre node localized in time; docs/rate.md).")


def _velocity_runs(folder: Path) -> list[tuple[float, Path]]:
    """``(v, path)`` of every ``fem-v<v>.h5`` in ``folder``, slowest first."""
    runs = []
    for p in folder.glob("fem-v*.h5"):
        m = re.fullmatch(r"fem-v([0-9.eE+-]+)", p.stem)
        if m:
            runs.append((float(m.group(1)), p))
    return sorted(runs)


def mean_pressure(fem) -> float:
    """The FE's mean contact pressure at its last step, MPa: ``Σ fn_c A_c / Σ A_c`` over the
    contact nodes with ``fn > 0`` (fem.h5 ``contact/fn``, ``mesh/contact_area``)."""
    fn = fem["contact/fn"][-1]
    area = fem["mesh/contact_area"][()]
    on = fn > 0.0
    return float(np.sum(fn[on] * area[on]) / np.sum(area[on])) if on.any() else 0.0


def _at_pressure(fn_levels, table, p):
    """Row of ``table`` (L, ...) interpolated linearly at ``fn = p`` (clamped to the levels);
    and whether ``p`` lies inside them."""
    fn_levels = np.asarray(fn_levels, float)
    table = np.asarray(table, float)
    inside = bool(fn_levels[0] <= p <= fn_levels[-1])
    cols = table.reshape(table.shape[0], -1)
    row = np.array([np.interp(p, fn_levels, c) for c in cols.T])
    return row.reshape(table.shape[1:]), inside


def mu_at(nft, p, v) -> tuple[float, bool]:
    """The NFT's steady ``μ`` at pressure ``p`` (MPa) and speed ``v`` (mm/s), and whether
    ``v`` is inside ``rate/v``: ``rate/mu_ss`` linear in ``fn``, then linear in ``ln v``
    (outside the speeds: from the last two)."""
    vs = nft["rate/v"][()]
    mu, _ = _at_pressure(nft["fn"][()], nft["rate/mu_ss"][()], p)
    x, lx = np.log(vs), np.log(v)
    if x[0] <= lx <= x[-1]:
        return float(np.interp(lx, x, mu)), True
    i = (0, 1) if lx < x[0] else (-2, -1)
    slope = (mu[i[1]] - mu[i[0]]) / (x[i[1]] - x[i[0]])
    return float(mu[i[0]] + slope * (lx - x[i[0]])), False


def nft_peak_ratios(nft, p) -> tuple[np.ndarray, np.ndarray]:
    """``(t_hold (H,), peak/steady (H,))`` of the NFT's slide-hold-slide at pressure ``p``:
    ``protocols/slide_hold_slide/peak`` over ``|ft_mean|`` at the last point before the first
    hold (the end of the first leg: the first point at which ``u`` stops), each interpolated
    linearly over ``fn``."""
    g = nft["protocols/slide_hold_slide"]
    u = g["u"][()][:, 0]
    first = int(np.flatnonzero(np.diff(u) == 0.0)[0])
    steady = np.linalg.norm(g["ft_mean"][:, first, :], axis=-1)
    peak = g["peak"][()]
    ratio, _ = _at_pressure(nft["fn"][()], peak / steady[:, None], p)
    return g["t_hold"][()], np.atleast_1d(ratio)


def fem_peak_ratios(fem) -> tuple[np.ndarray, np.ndarray, float]:
    """``(holds (H,), peak/steady (H,), steady Fx N)`` of a slide-hold-slide FE: the largest
    ``|F_x|`` over the sliding after each hold over ``|F_x|`` at the end of the first
    sliding phase (fem.h5 ``force``, ``phase``, ``holds``)."""
    fx = np.abs(fem["force"][:, 0])
    phase = fem["phase"][()]
    steady = steady_before_holds(phase, fx)
    return fem["holds"][()], fx[hold_peaks(phase, fx)] / steady, steady


def rate_numbers(folder: Path) -> dict:
    """Every number of the section, read from ``folder`` (``DIR/rate``); keys absent for the
    runs missing."""
    out: dict = {}
    nft_p = folder / "nft.h5"
    nft = open_artifact(nft_p, "nft") if nft_p.exists() else None
    try:
        rows = []
        for v, p in _velocity_runs(folder):
            with open_artifact(p, "fem") as f:
                F = f["force"][-1]
                pm = mean_pressure(f)
                vcfg = float(artifact_config(f)["fem"]["velocity"])
            row = {"v": vcfg, "name": p.stem, "Fx": abs(float(F[0])), "Fz": abs(float(F[2])),
                   "p": pm}
            row["ratio"] = row["Fx"] / max(row["Fz"], 1e-300)
            if nft is not None and "rate/mu_ss" in nft:
                row["mu"], row["inside"] = mu_at(nft, pm, vcfg)
            rows.append(row)
        if rows:
            out["velocity"] = rows
        shs = folder / "fem-shs.h5"
        if shs.exists():
            with open_artifact(shs, "fem") as f:
                holds, ratio, steady = fem_peak_ratios(f)
                pm = mean_pressure(f)
                vcfg = float(artifact_config(f)["fem"]["velocity"])
            rec = {"holds": holds, "fem": ratio, "steady_Fx": steady, "p": pm, "v": vcfg}
            if nft is not None and "protocols/slide_hold_slide" in nft:
                th, r = nft_peak_ratios(nft, pm)
                rec["nft"] = np.array([np.interp(np.log(h), np.log(th), r) for h in holds])
            out["shs"] = rec
    finally:
        if nft is not None:
            nft.close()
    loc = folder / "loc-shs-center.h5"
    if loc.exists():
        out["loc"] = _loc_numbers(loc, shs)
    return out


def _loc_numbers(loc: Path, shs: Path) -> dict:
    """The localization's closure, and its meso and FE peaks after each hold over their
    steady values before the first hold (the FE's ``phase`` at the kept steps, from
    ``fem-shs.h5``, when present)."""
    with open_artifact(loc, "localize") as f:
        name = next(iter(f["points"]))
        g = f["points"][name]
        rec = {"point": name, "closure": float(g.attrs["closure"]),
               "closure_history": float(g.attrs["closure_history"])}
        if "peak_meso" not in g or not shs.exists():
            return rec
        meso = np.linalg.norm(g["ft_meso"][()], axis=1)
        macro = np.linalg.norm(g["ft_macro"][()], axis=1)
        t = g["time"][()]
        rec.update(peak_meso=g["peak_meso"][()], peak_macro=g["peak_macro"][()],
                   hold_times=g["hold_times"][()])
    with open_artifact(shs, "fem") as f:
        ft, ph = f["time"][()], f["phase"][()]
    phase = ph[np.clip(np.searchsorted(ft, t), 0, ft.size - 1)]
    rec.update(steady_meso=steady_before_holds(phase, meso),
               steady_macro=steady_before_holds(phase, macro))
    return rec


def rate_figure(nums: dict, path: Path) -> Path | None:
    """One PNG: (a) the FE's steady ``F_t/F_n`` and the NFT's ``μ_ss`` against the plate
    velocity, (b) peak/steady against the hold time for the FE, the NFT and the localized
    node; None when there is nothing to draw."""
    if "velocity" not in nums and "shs" not in nums:
        return None
    from ..plot.style import pyplot, save

    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(7.4, 2.8), gridspec_kw={"wspace": 0.38})
    rows = nums.get("velocity", [])
    if rows:
        v = [r["v"] for r in rows]
        a.semilogx(v, [r["ratio"] for r in rows], "o-", label="FE hemisphere $F_t/F_n$")
        if all("mu" in r for r in rows):
            a.semilogx(v, [r["mu"] for r in rows], "s--", mfc="none",
                       label="NFT $\\mu_{ss}(v)$ at the FE's mean pressure")
        a.legend()
    a.set_xlabel("plate velocity (mm/s)")
    a.set_ylabel("steady friction coefficient")
    shs = nums.get("shs")
    if shs is not None:
        b.semilogx(shs["holds"], shs["fem"], "o-", label="FE hemisphere")
        if "nft" in shs:
            b.semilogx(shs["holds"], shs["nft"], "s--", mfc="none", label="NFT at that pressure")
        loc = nums.get("loc", {})
        if "peak_meso" in loc and loc["peak_meso"].size == shs["holds"].size:
            b.semilogx(shs["holds"], loc["peak_meso"] / loc["steady_meso"], "^:",
                       label=f"node {loc['point']}, localized (meso)")
            b.semilogx(shs["holds"], loc["peak_macro"] / loc["steady_macro"], "v:",
                       mfc="none", label=f"node {loc['point']}, FE")
        b.legend()
    b.set_xlabel("hold time (s)")
    b.set_ylabel("static peak / steady")
    return save(fig, path)


def _f(x, spec=".4g") -> str:
    return "–" if x is None or not np.isfinite(x) else format(x, spec)


def rate_section(folder: Path, lines: list, base: Path) -> dict:
    """Append the section's tables, sentences and figure (``base``: the report's folder, for
    the image link) for the rate runs in ``folder``; returns :func:`rate_numbers`."""
    nums = rate_numbers(folder) if folder.is_dir() else {}
    if not nums:
        lines += [MISSING, ""]
        return nums
    rows = nums.get("velocity")
    if rows:
        lines += ["Steady sliding (fem-v<v>.h5 `force` at the last step; NFT: rate/nft.h5 "
                  "`rate/mu_ss` interpolated over `fn` at the FE's mean contact pressure "
                  "`Σ fn A / Σ A` of `contact/fn` over the touching nodes, and over ln v):", "",
                  "| run | v (mm/s) | Fz (N) | Fx (N) | F_t/F_n | mean pressure (MPa) | "
                  "NFT μ_ss(v) | F_t/F_n over μ_ss |", "|---|---|---|---|---|---|---|---|"]
        for r in rows:
            mu = r.get("mu")
            flag = "" if r.get("inside", True) else " (extrapolated)"
            lines.append(f"| {r['name']} | {r['v']:g} | {r['Fz']:.4g} | {r['Fx']:.4g} | "
                         f"{r['ratio']:.4f} | {r['p']:.4f} | {_f(mu, '.4f')}{flag if mu else ''}"
                         f" | {_f(r['ratio'] / mu if mu else None, '.3f')} |")
        lo, hi = rows[0], rows[-1]
        text = (f"From {lo['v']:g} to {hi['v']:g} mm/s the hemisphere's F_t/F_n goes from "
                f"{lo['ratio']:.4f} to {hi['ratio']:.4f} ({hi['ratio'] / lo['ratio'] - 1:+.2%})")
        if "mu" in lo and "mu" in hi:
            text += (f"; the NFT's μ_ss at the same pressures from {lo['mu']:.4f} to "
                     f"{hi['mu']:.4f} ({hi['mu'] / lo['mu'] - 1:+.2%})")
        lines += ["", text + ".", ""]
    shs = nums.get("shs")
    if shs is not None:
        lines += [f"Slide-hold-slide at {shs['v']:g} mm/s (fem-shs.h5: the largest |Fx| of "
                  "`force` over the sliding after each hold of `holds`, `phase`, over |Fx| = "
                  f"{shs['steady_Fx']:.4g} N at the end of the first sliding; NFT: rate/nft.h5 "
                  "`protocols/slide_hold_slide/peak` over |ft_mean| before its first hold, "
                  f"interpolated over `fn` at the FE's mean pressure {shs['p']:.4f} MPa):", "",
                  "| hold (s) | FE peak / steady | NFT peak / steady |", "|---|---|---|"]
        nft = shs.get("nft", np.full(shs["holds"].size, np.nan))
        for h, r, n in zip(shs["holds"], shs["fem"], nft):
            lines.append(f"| {h:g} | {r:.4f} | {_f(n, '.4f')} |")
        lines.append("")
    loc = nums.get("loc")
    if loc is not None:
        text = (f"The centre node localized in time under the slide-hold-slide "
                f"(loc-shs-center.h5 `points/{loc['point']}`): steady loop closure "
                f"{loc['closure']:.2%}, over the whole history {loc['closure_history']:.2%}")
        lines.append(text + ".")
        if "peak_meso" in loc:
            lines += ["", "| hold (s) | meso peak (MPa) | meso peak / steady | FE peak (MPa) | "
                      "FE peak / steady | peak closure |", "|---|---|---|---|---|---|"]
            holds = shs["holds"] if shs is not None else np.full(loc["peak_meso"].size, np.nan)
            for h, pm_, pM in zip(holds, loc["peak_meso"], loc["peak_macro"]):
                lines.append(f"| {h:g} | {pm_:.4g} | {pm_ / loc['steady_meso']:.4f} | "
                             f"{pM:.4g} | {pM / loc['steady_macro']:.4f} | "
                             f"{abs(pm_ - pM) / pM:.2%} |")
            lines += ["", f"(`peak_meso`, `peak_macro` at `hold_steps`; steady: |ft_meso| = "
                      f"{loc['steady_meso']:.4g} MPa and |ft_macro| = {loc['steady_macro']:.4g} "
                      "MPa at the end of the first sliding; peak closure "
                      "|peak_meso − peak_macro| / peak_macro.)"]
        lines.append("")
    png = rate_figure(nums, base / "figures" / "rate" / "rate.png")
    if png is not None:
        import os
        lines += [f"![rate]({os.path.relpath(png, base)})", ""]
    return nums
