"""Per-level targets of the fitted macro law (issue 10) from fit artifacts.  Not a test.

    python -m bench.law_targets NAME=FIT.h5 [NAME=FIT.h5 ...] [--forms] [--json OUT.json]

For each fit artifact (today's or this version's: only ``fn, u, ft_meso, ft_macro,
ft_ss_meso`` and ``/params`` are read) and each level: the steady error (mean of the macro
curve over the steady window ``u ≥ (1 − steady_window) u_max`` over the NFT's steady stress,
minus 1) and the curve RMS ``rms_u(ft_macro − ft_meso)`` relative to the NFT's steady stress.
``--forms`` adds every form stored under ``forms/`` of a new artifact.  Prints a markdown
table; targets: |steady error| ≤ 1 %, curve RMS ≤ 2 % at every level.
"""

from __future__ import annotations

import argparse

import h5py
import numpy as np

from bench import harness


def level_errors(g, u, ft_meso, ft_ss, window):
    """(steady error (L,), curve rms relative (L,)) of the macro curves in group ``g``."""
    m = u >= (1.0 - window) * u[-1]
    m[-1] = True
    ftM = g["ft_macro"][()]
    ss = ftM[:, m].mean(axis=1) / ft_ss - 1.0
    rms = np.sqrt(np.mean((ftM - ft_meso) ** 2, axis=1)) / ft_ss
    return ss, rms


def rows(name, path, forms=False):
    """Markdown rows ``| name | form | worst |steady| | worst rms | per level |``."""
    out = []
    with h5py.File(path, "r") as f:
        u, fn = f["u"][()], f["fn"][()]
        ft_meso, ft_ss = f["ft_meso"][()], f["ft_ss_meso"][()]
        p = f["params"].attrs
        window = float(p.get("steady_window", 0.1))
        form = p.get("form", "exp-constant (today: fit at fn_ref)")
        form = form.decode() if isinstance(form, bytes) else str(form)
        groups = [(form, f)]
        if forms and "forms" in f:
            groups += [(k, f["forms"][k]) for k in f["forms"] if k != form
                       and "ft_macro" in f["forms"][k]]
        for fname, g in groups:
            ss, rms = level_errors(g, u, ft_meso, ft_ss, window)
            ok = np.all(np.abs(ss) <= 0.01) and np.all(rms <= 0.02)
            per = ", ".join(f"{x:g}: {100 * a:+.2f}/{100 * b:.2f}" for x, a, b in zip(fn, ss, rms))
            out.append(f"| {name} | {fname} | {100 * np.max(np.abs(ss)):.2f} % | "
                       f"{100 * np.max(rms):.2f} % | {'meets' if ok else 'misses'} | {per} |")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fits", nargs="+", help="NAME=FIT.h5")
    ap.add_argument("--forms", action="store_true")
    ap.add_argument("--json", default=None, help="also write the rows as JSON")
    a = ap.parse_args(argv)
    out = {}
    print("| config | form | worst steady error | worst curve RMS | targets | per level "
          "fn: steady % / RMS % |")
    print("|---|---|---|---|---|---|")
    for item in a.fits:
        name, path = item.split("=", 1)
        out[name] = rows(name, path, a.forms)
        for r in out[name]:
            print(r)
    if a.json:
        harness.write_json(a.json, out)


if __name__ == "__main__":
    main()
