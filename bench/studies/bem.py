"""The BEM mesoscale's accuracy for its cost: pixels per contact radius, window, tolerance.

``run(quick)`` computes rows on the paper lattice (configs/paper-rz20.yaml: Rz 20 um, beta
10 um, a 10 um lattice, E 1.5 MPa, nu 0.49, tau 0.4 MPa) at one level, ``fn`` = FN MPa: the
contact fraction ``Sr`` and the steady friction stress ``ft`` (after a sliding path to
U_MAX), their relative errors against a converged reference (the finest pixels, the
tightest tolerance, the same window; for the window rows the largest window) and the wall
time.  ``render(data)`` writes the Markdown section.  ``python -m bench.studies bem
[--quick]`` writes bench/results/bem.json.
"""

from __future__ import annotations

import time

import numpy as np

from bench.studies._format import table

FN = 0.1
U_MAX = 0.004
STEPS = 5


def _surface(side: float, pixels: int):
    from meso_macro.meso.bem import BemSurface, lattice_map
    from meso_macro.meso.surface import heights, lattice_xy
    n = int(round(100 * side))                       # the 10 um lattice
    z = heights(0.020, n, 0, 0)
    h, dx = lattice_map(z, lattice_xy(n, side), 0.010, side, pixels)
    return BemSurface(h, dx, dx, 1.5, 0.49, 0.4)


def _run(side: float, pixels: int, tol: float) -> dict:
    from meso_macro.meso.bem import run_campaign
    s = _surface(side, pixels)
    t0 = time.perf_counter()
    out = run_campaign(s, [FN], np.linspace(0, U_MAX, STEPS + 1)[1:], tol)
    t = time.perf_counter() - t0
    return {"side_mm": side, "pixels": pixels, "dx_um": 1e3 * side / pixels, "tol": tol,
            "sr": float(out["sr"][0, -1]), "ft": float(out["ft"][0, -1]),
            "kt": float(out["kt"][0]), "time_s": t}


def _errors(rows, ref):
    for r in rows:
        r["err_sr"] = r["sr"] / ref["sr"] - 1.0
        r["err_ft"] = r["ft"] / ref["ft"] - 1.0
    return rows


def run(quick: bool = False) -> dict:
    """Rows per knob; ``quick``: a 0.25 mm window for the pixel and tolerance rows and
    windows up to 0.5 mm."""
    side = 0.25 if quick else 0.5
    px = [int(side * 1e3 / d) for d in (2.0, 1.0, 0.5)]         # 2, 1, 0.5 um pixels
    ref = _run(side, px[-1], 1e-9)
    pixels = _errors([_run(side, p, 1e-6) for p in px[:-1]], ref)
    tols = _errors([_run(side, px[1], t) for t in (1e-3, 1e-4, 1e-5, 1e-6)],
                   _run(side, px[1], 1e-9))
    sides = (0.25, 0.5) if quick else (0.25, 0.5, 1.0)
    win = [_run(w, int(w * 1e3 / 2.0), 1e-6) for w in sides]
    win = _errors(win[:-1], win[-1]) + [dict(win[-1], err_sr=0.0, err_ft=0.0)]
    return {"quick": quick, "fn": FN, "u_max": U_MAX, "steps": STEPS, "reference": ref,
            "pixels": pixels, "tolerance": tols, "window": win}


def render(data: dict) -> str:
    """Markdown: one table per knob, every number from ``data``."""
    lines = ["## The BEM mesoscale: accuracy for cost", "",
             f"Paper lattice, fn = {data['fn']:g} MPa, {data['steps']} sliding increments to "
             f"u = {1e3 * data['u_max']:g} um; errors against the reference "
             f"({data['reference']['side_mm']:g} mm window, "
             f"{data['reference']['dx_um']:g} um pixels, tol "
             f"{data['reference']['tol']:g}){' (quick run)' if data['quick'] else ''}. "
             "That reference is itself a grid: its Sr carries the first-order grid error the "
             "next section measures against the zero-pixel limit, so the pixel rows here are "
             "differences between grids, not errors against the surface.", ""]
    for key, title in (("pixels", "pixel size"), ("tolerance", "tolerance (1 um pixels)"),
                       ("window", "window (2 um pixels; vs the largest window)")):
        lines += [f"**{title}**", "", table(
            ["window (mm)", "pixel (um)", "tol", "Sr", "err Sr", "ft (MPa)", "err ft", "time (s)"],
            [[f"{r['side_mm']:g}", f"{r['dx_um']:g}", f"{r['tol']:g}", f"{r['sr']:.4f}",
              f"{100 * r['err_sr']:+.2f} %", f"{r['ft']:.4f}", f"{100 * r['err_ft']:+.2f} %",
              f"{r['time_s']:.1f}"] for r in data[key]])]
    return "\n".join(lines)
