"""The NFT in time on the BEM and on GW against their rate-free campaigns.  Not a test.

    python -m bench.bem_time [--repeat 2] [--json bench/out/bem_time.json]

The cost of friction in time on each mesoscale model, quoted in docs/rate.md ("On the
BEM").  Four ``mmc nft`` processes of configs/paper-rz20-rate.yaml (Prony terms and
rate-and-state junctions) on a 10 x 10 lattice of the paper's caps over 0.1 mm (the BEM on
100² pixels of 1 µm), three levels (0.05, 0.1, 0.2 MPa), two realizations, no history
protocols:

* ``gw`` and ``bem`` in time: the monotone campaign, then the time protocols
  (``velocity_step``, ``slide_hold_slide``, steady sliding at 7 speeds) on realization 0;
* ``gw, rate-free`` and ``bem, rate-free``: the same with ``material.viscoelastic: []`` and
  ``material.junction: tresca``, the campaign alone.

The four alternate for ``--repeat`` rounds after one round that is not kept (it fills
numba's cache), each a whole process (wall time and peak resident set from ``os.wait4``);
the table gives every round, the best, and the in-time over the rate-free ratio of each
model from the same round, which holds on a loaded machine where an absolute time does not.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from bench import harness

CONFIG = harness.ROOT / "configs" / "paper-rz20-rate.yaml"
#: The scene: a small lattice, three levels, two realizations, the history protocols off.
SCENE = ["surface.n=10", "surface.side=0.1", "nft.bem.pixels=100", "nft.realizations=2",
         "nft.fn=[0.05,0.1,0.2]", "fit.fn_ref=0.1", "nft.protocols=false"]
RATE_FREE = ["material.viscoelastic=[]", "material.junction=tresca"]
#: name -> the overrides beyond SCENE.
VARIANTS = {"gw": ["nft.model=gw"], "gw, rate-free": ["nft.model=gw", *RATE_FREE],
            "bem": ["nft.model=bem"], "bem, rate-free": ["nft.model=bem", *RATE_FREE]}


def _sets(extra) -> list:
    return [x for s in (*SCENE, *extra) for x in ("--set", s)]


def main(argv=None):
    a = harness.parser(__doc__, "bem_time", repeat=2).parse_args(argv)
    rows = {name: [] for name in VARIANTS}
    with tempfile.TemporaryDirectory(prefix="bem_time-") as tmp:
        for k in range(a.repeat + 1):              # round 0 warms numba's cache: not kept
            for name, extra in VARIANTS.items():
                out = Path(tmp) / f"nft-{k}-{name.replace(', ', '-')}.h5"
                wall, rss = harness.mmc("nft", CONFIG, *_sets(extra), "-o", out)
                if k:
                    rows[name].append({"wall_s": wall, "peak_rss_mb": rss})
                print(f"{name:15s} round {k}: {wall:.2f} s, {rss:.0f} MB", flush=True)
    ratio = {m: [rows[m][k]["wall_s"] / rows[f"{m}, rate-free"][k]["wall_s"]
                 for k in range(a.repeat)] for m in ("gw", "bem")}
    print("\n| variant | wall (s), every round | best (s) | peak RSS (MB) | in time / rate-free, "
          "per round |")
    print("|---|---|---|---|---|")
    for name, v in rows.items():
        walls = ", ".join(f"{r['wall_s']:.2f}" for r in v)
        rs = ", ".join(f"{x:.2f}" for x in ratio[name]) if name in ratio else ""
        print(f"| {name} | {walls} | {min(r['wall_s'] for r in v):.2f} | "
              f"{max(r['peak_rss_mb'] for r in v):.0f} | {rs} |")
    harness.write_json(a.json, {"machine": harness.machine(), "config": str(CONFIG),
                                "scene": SCENE, "rows": rows, "ratio": ratio})


if __name__ == "__main__":
    main()
