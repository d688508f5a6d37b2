"""The whole loop on configs/quick.yaml, in-process, exactly as `make demo` runs it.

nft -> fit -> fem -> localize -> plot.  The loop closes when the mesoscale friction stress
under the FE history matches the FE's own macroscale friction stress at that node: in steady
sliding the macro law gives its sliding stress T(fn) and the asperities tau Sr(fn), so the
closure error is bounded by the fit's own steady-state misfit at that fn plus the realization
spread of the NFT.
"""

from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from meso_macro.cli import main
from oracles import dataset_units

QUICK = Path(__file__).resolve().parents[1] / "configs" / "quick.yaml"


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    d = tmp_path_factory.mktemp("loop")
    r = CliRunner()
    steps = [["nft", str(QUICK), "-o", str(d / "nft.h5"), "-q"],
             ["fit", str(QUICK), "--nft", str(d / "nft.h5"), "-o", str(d / "fit.h5"), "-q"],
             ["fem", str(QUICK), "--fit", str(d / "fit.h5"), "-o", str(d / "fem.h5"), "-q"],
             ["localize", str(QUICK), "--fem", str(d / "fem.h5"), "--nft", str(d / "nft.h5"),
              "-o", str(d / "loc.h5"), "-q"],
             ["plot", *(str(d / f"{s}.h5") for s in ("nft", "fit", "fem", "loc")), "-d",
              str(d / "figures")]]
    for args in steps:
        res = r.invoke(main, args)
        assert res.exit_code == 0, (args[0], res.output, res.stderr)
    return d


def test_the_quick_loop_writes_every_artifact_and_figure(loop):
    for s in ("nft", "fit", "fem", "loc"):
        with h5py.File(loop / f"{s}.h5") as f:
            assert f.attrs["schema"].startswith("mmc.")
    assert len(list((loop / "figures").glob("*.png"))) >= 6


def test_the_loop_closes_at_the_centre_within_the_fits_own_residual(loop):
    """closure(centre) < 5 % and <= steady misfit of the fit at fn + 3 x realization spread."""
    with h5py.File(loop / "fit.h5") as f:
        fn_lv = f["fn"][()]
        mis = np.abs(f["ft_ss_macro"][()] - f["ft_ss_meso"][()]) / f["ft_ss_meso"][()]
    with h5py.File(loop / "nft.h5") as f:
        spread = f["ft_std"][:, -1] / f["ft_mean"][:, -1]
    with h5py.File(loop / "loc.h5") as f:
        g = f["points/center"]
        closure = float(g.attrs["closure"])
        fn_c = float(g["fn"][int(g["map_steps"][2])])
    bound = np.interp(fn_c, fn_lv, mis) + 3.0 * np.interp(fn_c, fn_lv, spread) + 5e-3
    assert closure < 0.05
    assert closure <= bound, (closure, bound)


def test_the_fem_force_of_the_quick_loop_slides_at_the_macro_law_limit(loop):
    """In gross sliding every touching node is on its limit surface, |ft_i| = T(fn_i) (R = 1)
    with T the fitted law's sliding stress (``fit.sliding``: the PCHIP table of the NFT's
    tau Sr by default, tau (1 - exp(-b fn)) for ``exp``), and along +x, so the plate force is
    the sum of the nodal contact forces A_i (ft_i, fn_i) (x2 for the half model) and

        Fx/Fz = sum_i A_i T(fn_i) / sum_i A_i fn_i,

    the law rebuilt from fit.h5.  The quick loop slides 1 mm, far past gross sliding at the
    centre: the last step meets the limit to 1e-6 (backward Euler leaves 1 - R ~ 1/(r du),
    r ~ 2e3 /mm).  The limit is the (A_i fn_i)-weighted mean of the nodes' T(fn_i)/fn_i, so it
    lies strictly between their smallest and largest value (the law is pressure dependent:
    T(fn)/fn falls as fn grows)."""
    from meso_macro.stages.law import law_from_fit

    law = law_from_fit(loop / "fit.h5")
    with h5py.File(loop / "fem.h5") as f:
        F = f["force"][-1]
        fn, ft, R = f["contact/fn"][-1], f["contact/ft"][-1], f["contact/R"][-1]
        A = f["mesh/contact_area"][()]
        half = bool(f["mesh"].attrs["half"])
    touch = fn > 0
    assert touch.sum() >= 10 and np.all(R[touch] > 1 - 1e-6)
    T = law.parameters.strength(fn)
    np.testing.assert_allclose(np.hypot(ft[:, 0], ft[:, 1])[touch], T[touch], rtol=1e-6)
    sym = 2.0 if half else 1.0
    np.testing.assert_allclose(F[[0, 2]], sym * np.array([A @ ft[:, 0], A @ fn]), rtol=1e-9)
    limit = (A @ T) / (A @ fn)
    assert F[0] / F[2] == pytest.approx(limit, rel=1e-6)
    ratio = T[touch] / fn[touch]
    assert ratio.min() < limit < ratio.max()
    assert ratio[np.argmax(fn[touch])] == pytest.approx(ratio.min())   # T(fn)/fn falls with fn


def test_the_quick_loop_artifacts_hold_exactly_the_datasets_of_the_output_table(loop):
    """meso_macro/outputs/ lists every dataset each stage writes (docs/outputs.md): the
    four artifacts of the quick scene, and localize runs with --all-nodes (the field/*
    datasets), localize.mode=patch (patch/<point>/*) and localize.mode=zone (zone/*), hold
    exactly those names, each with the table's units, and every attribute the table lists
    for their config -- the writers and the table cannot drift apart.  Every stage writes
    through artifacts.write, so each dataset's doc is the table row's."""
    from meso_macro.config import load_config
    from meso_macro.outputs import expected, expected_attributes, row

    runs = [("nft", "nft.h5", []), ("fit", "fit.h5", []), ("fem", "fem.h5", []),
            ("localize", "loc.h5", [])]
    for name, sets in (("loc_all.h5", ["localize.all_nodes=true"]),
                       ("loc_patch.h5", ["localize.mode=patch"]),
                       ("loc_zone.h5", ["localize.mode=zone"])):
        args = [a for kv in sets for a in ("--set", kv)]
        res = CliRunner().invoke(main, ["localize", str(QUICK), "--fem", str(loop / "fem.h5"),
                                        *args, "-o", str(loop / name), "-q"])
        assert res.exit_code == 0, res.output
        runs.append(("localize", name, sets))
    for stage, path, sets in runs:
        c = load_config(QUICK, sets)
        assert dataset_units(loop / path) == expected(stage, c), path
        with h5py.File(loop / path) as f:
            missing = [(g, a) for g, a in expected_attributes(stage, c)
                       if g not in f or a not in f[g].attrs]
        assert not missing, (path, missing)
        with h5py.File(loop / path) as f:     # written through artifacts.write: table docs
            stale = [n for n in expected(stage, c)
                     if f[n].attrs.get("doc") != row(stage, n).doc]
        assert not stale, (path, stale)
