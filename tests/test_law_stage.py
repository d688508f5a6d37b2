"""The stages build the FE law from the fit artifact, and the FE is honest about its range.

:mod:`meso_macro.stages.law`: ``law_from_fit`` reads ``/params`` with the tables of the
table-kt form, ``fem.law.alpha_t`` replaces a tabulated stiffness by that constant,
``count_outside`` counts the contact node-steps with ``fn`` outside ``[fn_1, fn_L]``; the fem
stage records that count (``law/n_outside_nft_range``) and warns once on stderr.
"""

from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from meso_macro.cli import main
from meso_macro.stages.law import count_outside, law_from_config, law_from_fit

QUICK = Path(__file__).resolve().parents[1] / "configs" / "quick.yaml"

TABLE = {"alpha_n": 100.0, "alpha_t": 70.0, "tau": 0.4, "b": 2.5, "r": 1800.0,
         "evolution": "cot", "sliding": "table", "stiffness": "table",
         "fn_levels": [0.05, 0.1, 0.25, 0.3], "T_levels": [0.045, 0.085, 0.19, 0.22],
         "alpha_t_levels": [20.0, 35.0, 70.0, 80.0]}


def test_law_from_fit_rebuilds_the_tables_and_an_alpha_t_override_makes_it_constant():
    """The mapping of a table-kt fit gives a law with the same T(fn), αt(fn); with
    fem.law.alpha_t = 50 the stiffness is the constant 50 and T(fn) is kept."""
    law = law_from_fit(TABLE)
    assert law.params["sliding"] == "table" and law.params["stiffness"] == "table"
    assert np.allclose(law.strength(TABLE["fn_levels"]), TABLE["T_levels"], rtol=1e-14)
    over = law_from_fit(TABLE, alpha_t=50.0)
    assert over.params["stiffness"] == "constant" and "alpha_t_levels" not in over.params
    assert np.all(over.parameters.stiffness_at([0.01, 0.2, 1.0]) == 50.0)
    assert np.allclose(over.strength([0.07, 0.5]), law.strength([0.07, 0.5]), rtol=1e-14)


def test_the_coulomb_penalty_default_is_derived_in_the_stage():
    """fem.law.type = coulomb with null stiffnesses: αn = αt = 100 E/h_contact."""
    cfg = {"material": {"E": 1.5}, "fem": {"mesh": {"h_contact": 0.2},
                                           "law": {"type": "coulomb", "mu": 0.3,
                                                   "alpha_n": None, "alpha_t": None}}}
    law = law_from_config(cfg)
    assert law.params == {"mu": 0.3, "alpha_n": 750.0, "alpha_t": 750.0}


def test_count_outside_counts_only_touching_node_steps_beyond_the_levels():
    """fn = 0 (open) is never counted; the range ends are inside (inclusive)."""
    fn = np.array([[0.0, 0.05, 0.3, 0.31], [0.01, 0.2, 0.0, 0.049]])
    assert count_outside(fn, (0.05, 0.3)) == 3
    assert count_outside(fn, None) == 0


@pytest.fixture(scope="module")
def quick_fem(tmp_path_factory):
    d = tmp_path_factory.mktemp("range")
    r = CliRunner()
    for args in (["nft", str(QUICK), "-o", str(d / "nft.h5"), "-q"],
                 ["fit", str(QUICK), "--nft", str(d / "nft.h5"), "-o", str(d / "fit.h5"), "-q"]):
        res = r.invoke(main, args)
        assert res.exit_code == 0, res.output
    res = r.invoke(main, ["fem", str(QUICK), "--fit", str(d / "fit.h5"), "-o",
                          str(d / "fem.h5"), "-q", "--set", "fem.slide=0.2",
                          "--set", "fem.xdmf=false"])
    assert res.exit_code == 0, res.output
    return d, res


def test_fem_records_and_warns_once_how_often_fn_left_the_nft_levels(quick_fem):
    """The quick scene's contact edge has fn below the lowest knot of the law's tables (the
    NFT's lightest light level, below the first configured level 0.05 MPa): fem.h5's
    law/n_outside_nft_range equals the count from contact/fn and that range, and stderr
    carries exactly one warning with that number."""
    d, res = quick_fem
    with h5py.File(d / "fit.h5") as f:
        lv = f["fn"][()]
        lo = float(np.min(f["params"].attrs["fn_levels"]))
        assert f["params"].attrs["form"] == "table-kt" and lo < lv[0]
    with h5py.File(d / "fem.h5") as f:
        n = int(f["law"].attrs["n_outside_nft_range"])
        fn = f["contact/fn"][()]
        assert np.allclose(f["law"].attrs["nft_range"], [lo, lv[-1]])
        assert f["law"].attrs["sliding"] == "table"
    expected = int(np.count_nonzero((fn > 0) & ((fn < lo) | (fn > lv[-1]))))
    assert n == expected and n > 0
    warnings = [x for x in res.stderr.splitlines() if "outside the NFT" in x]
    assert len(warnings) == 1 and f" {n} of " in warnings[0]


def test_localize_all_nodes_stores_the_per_node_closure_of_the_last_fifth_of_sliding(quick_fem):
    """loc.h5 field/closure (c') = mean|ft_meso − ft_macro| / mean|ft_macro| over the steps with
    plate_x ≥ 0.8 X_end, for nodes in contact over that whole window (NaN otherwise),
    recomputed here from field/ft_meso and the FE's contact/ft."""
    d, _ = quick_fem
    res = CliRunner().invoke(main, ["localize", str(QUICK), "--fem", str(d / "fem.h5"), "--nft",
                                    str(d / "nft.h5"), "--all-nodes", "-o", str(d / "loc.h5"),
                                    "-q"])
    assert res.exit_code == 0, res.output
    with h5py.File(d / "loc.h5") as g, h5py.File(d / "fem.h5") as f:
        cand, clo = g["field/candidates"][()], g["field/closure"][()]
        ftm = g["field/ft_meso"][()]
        steps = np.searchsorted(f["time"][()], g["time"][()])
        px = f["plate_x"][()][steps]
        fn = f["contact/fn"][()][steps][:, cand]
        ftM = f["contact/ft"][()][steps][:, cand]
    i = int(np.argmax(px >= 0.8 * px[-1]))
    held = np.all(fn[i:] > 0, axis=0)
    num = np.linalg.norm(ftm[i:] - ftM[i:], axis=2).mean(axis=0)
    den = np.linalg.norm(ftM[i:], axis=2).mean(axis=0)
    assert clo.shape == cand.shape and held.any()
    assert np.array_equal(np.isnan(clo), ~held)
    assert np.allclose(clo[held], (num / den)[held], rtol=1e-12)


def test_the_friction_package_defines_no_artifact_or_config_builders():
    """The builders that read fit artifacts and config defaults live in the stage
    (:mod:`meso_macro.stages.law`); the friction package neither defines nor re-exports them
    (a lazy redirect there would close an import cycle friction.laws -> stages.law)."""
    import meso_macro.friction.laws as laws

    for name in ("law_from_fit", "law_from_config"):
        assert name not in vars(laws)
        with pytest.raises(AttributeError):
            getattr(laws, name)
