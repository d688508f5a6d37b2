"""Why nft warns below 3 pixels per contact radius: a Hertz cap's contact area on the BEM grid.

    python -m bench.bem_radius_px [--json bench/out/bem_radius_px.json]

One paraboloid cap (beta = 10 um, E 1.5 MPa, nu 0.49) on a periodic 40 um window, pressed to the
Hertz load of a 1 um contact radius, solved by meso_macro.meso.bem.solve_normal (tol 1e-8) at
1-8 pixels per radius.  Prints the contact area (pixels carrying pressure) over pi a^2 and the
time.  The threshold MIN_RADIUS_PX of meso_macro/stages/_bem.py is where this error stays
below about 15 %; docs/bem.md quotes the table.
"""
from __future__ import annotations

import time

import numpy as np

from bench import harness
from bench.studies._format import table
from meso_macro.meso import bem

E, NU, BETA, L, A = 1.5, 0.49, 0.01, 0.04, 0.001


def run(radii=(1, 2, 3, 4, 6, 8)) -> list[dict]:
    es = E / (1 - NU ** 2)
    fn = 4 * es * A ** 3 / (3 * BETA) / L ** 2
    rows = []
    for ppr in radii:
        px = int(round(L / (A / ppr)))
        h, dx = bem.lattice_map(np.array([0.0]), (np.array([L / 2]), np.array([L / 2])), BETA,
                                L, px)
        s = bem.map_surface(h, dx, dx, E, NU, 0.4)
        t = time.perf_counter()
        ns = bem.solve_normal(s, fn, 1e-8)
        rows.append({"px_per_radius": ppr, "pixels": px,
                     "area_over_hertz": float(ns.sr * L ** 2 / (np.pi * A ** 2)),
                     "time_s": time.perf_counter() - t})
    return rows


def main():
    a = harness.parser(__doc__, "bem_radius_px").parse_args()
    rows = run()
    print(table(["pixels per radius", "grid", "area / Hertz", "time (s)"],
                [[r["px_per_radius"], f"{r['pixels']}^2", f"{r['area_over_hertz']:.3f}",
                  f"{r['time_s']:.2f}"] for r in rows]), end="")
    harness.write_json(a.json, {"rows": rows, "machine": harness.machine()})


if __name__ == "__main__":
    main()
