"""Loop closure at every contact node.  Not a test.

    python -m bench.closure FEM.h5 LOC.h5 [--window 0.2] [--json OUT.json]

``LOC.h5`` from ``mmc localize --all-nodes`` on ``FEM.h5``.  For every contact node in contact
(fn > 0) at every step of the last ``window`` of the sliding distance, the closure is
``mean_t |ft_meso − ft_macro| / mean_t |ft_macro|`` over that window (``ft_meso`` the
mesoscale friction stress under the node's FE history, ``field/ft_meso``; ``ft_macro`` the FE's
own, ``contact/ft``).  Prints the count, median, 95th percentile and worst, the worst node's
position and normal-stress range, and how many of the window's node-steps had fn outside the
NFT range (``law/nft_range`` of the fem artifact when recorded).  The closure is computed
here from ``field/ft_meso``.  Targets: 95th percentile ≤ 2 %, worst ≤ 5 %.
"""

from __future__ import annotations

import h5py
import numpy as np

from bench import harness


def node_closure(fem_path, loc_path, window=0.2) -> dict:
    """Per-node window closure and its statistics (see the module docstring)."""
    with h5py.File(loc_path, "r") as g:
        cand = g["field/candidates"][()]
        ftm = g["field/ft_meso"][()]
        t_loc = g["time"][()]
    with h5py.File(fem_path, "r") as f:
        t = f["time"][()]
        steps = np.searchsorted(t, t_loc)
        px = f["plate_x"][()][steps]
        fn = f["contact/fn"][()][steps][:, cand]
        ftM = f["contact/ft"][()][steps][:, cand]
        xy = f["mesh/nodes"][()][f["mesh/contact_nodes"][()][cand], :2]
        rng = f["law"].attrs.get("nft_range") if "law" in f else None
    i_w = int(np.argmax(px >= (1.0 - window) * px[-1]))
    held = np.all(fn[i_w:] > 0.0, axis=0)
    diff = np.linalg.norm(ftm[i_w:] - ftM[i_w:], axis=2).mean(axis=0)
    mag = np.linalg.norm(ftM[i_w:], axis=2).mean(axis=0)
    c = np.where(held, diff / np.where(mag > 0, mag, np.nan), np.nan)
    ok = np.isfinite(c)
    k = int(np.nanargmax(c))
    out = {"nodes": int(ok.sum()), "median": float(np.nanmedian(c)),
           "p95": float(np.nanpercentile(c, 95)), "worst": float(c[k]),
           "worst_xy_mm": xy[k].tolist(),
           "worst_fn_MPa": [float(fn[i_w:, k].min()), float(fn[i_w:, k].max())],
           "window_steps": int(fn.shape[0] - i_w)}
    if rng is not None and np.all(np.isfinite(rng)):
        w = fn[i_w:][:, held]
        out["window_node_steps_outside_nft"] = int(np.count_nonzero((w < rng[0]) |
                                                                    (w > rng[1])))
        out["window_node_steps"] = int(w.size)
    return out


def main(argv=None):
    ap = harness.parser(__doc__, window=0.2)
    ap.add_argument("fem")
    ap.add_argument("loc")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    r = node_closure(a.fem, a.loc, a.window)
    print(f"{r['nodes']} nodes in contact over the last {a.window:g} of sliding: closure median "
          f"{100 * r['median']:.2f} %, 95th percentile {100 * r['p95']:.2f} %, worst "
          f"{100 * r['worst']:.2f} % at xy = ({r['worst_xy_mm'][0]:.3f}, "
          f"{r['worst_xy_mm'][1]:.3f}) mm, fn {r['worst_fn_MPa'][0]:.4g}-"
          f"{r['worst_fn_MPa'][1]:.4g} MPa")
    if "window_node_steps_outside_nft" in r:
        print(f"window node-steps outside the NFT range: {r['window_node_steps_outside_nft']} of "
              f"{r['window_node_steps']}")
    if a.json:
        harness.write_json(a.json, r)


if __name__ == "__main__":
    main()
