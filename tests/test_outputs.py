"""The declarative output table (meso_macro/outputs/): documented, and enforced on read.

The quick-scene check that the artifacts hold exactly the table's datasets is in test_loop.py
(it reuses that module's run of the whole loop).
"""

from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.artifacts import atomic_artifact, check_required, open_artifact, put
from meso_macro.cli import main
from meso_macro.config import dump_config, resolve
from meso_macro.errors import ArtifactError
from meso_macro.outputs import FORMS, OUTPUTS, expected, outputs_markdown, required
from meso_macro.runner import run_stage
from meso_macro.progress import QUIET

#: The datasets docs/outputs.md says every stage must write (the contract with other people's
#: scripts); the table must list each with the interface's shape.
INTERFACE = {
    "nft": {"fn": "(L,)", "u": "(M,)", "ft": "(L, K, M)", "sr": "(L, K, M)",
            "ft_mean": "(L, M)", "ft_std": "(L, M)", "mu_ss": "(L, K)", "kn": "(L, K)",
            "kt": "(L, K)", "d": "(L, K)"},
    "fit": {"fn": "(L,)", "ft_ss_meso": "(L,)", "ft_ss_macro": "(L,)", "u": "(M,)",
            "ft_meso_ref": "(M,)", "ft_macro_ref": "(M,)", "rms": "(L,)"},
    "fem": {"mesh/nodes": "(n, 3)", "mesh/cells": "(m, 8)", "mesh/contact_nodes": "(c,)",
            "mesh/contact_area": "(c,)", "time": "(T,)", "press": "(T,)", "plate_x": "(T,)",
            "force": "(T, 3)", "contact/fn": "(T, c)", "contact/ft": "(T, c, 2)",
            "contact/u": "(T, c, 2)", "contact/R": "(T, c)", "contact/p": "(T, c)",
            "newton/iterations": "(T,)", "newton/residual": "(T,)"},
    "localize": {f"points/{{point}}/{k}": s for k, s in (
        ("time", "(T,)"), ("fn", "(T,)"), ("u", "(T, 2)"), ("ft_meso", "(T, 2)"),
        ("sr", "(T,)"), ("ft_macro", "(T, 2)"), ("map_times", "(3,)"), ("maps", "(3, s, s)"))},
}


def test_docs_outputs_md_is_the_table():
    """docs/outputs.md's tables are generated from meso_macro/outputs/tables.py; they must
    not drift."""
    text = (Path(__file__).resolve().parents[1] / "docs" / "outputs.md").read_text()
    table = text.split("<!-- outputs:begin -->\n", 1)[1].split("<!-- outputs:end -->", 1)[0]
    assert table == outputs_markdown(), "run: python tools/docs_outputs.py"


@pytest.mark.parametrize("stage", list(INTERFACE))
def test_the_table_holds_every_dataset_of_the_interface_with_its_shape(stage):
    rows = {o.name: o for o in OUTPUTS[stage]}
    for name, shape in INTERFACE[stage].items():
        assert name in rows and rows[name].shape == shape and not rows[name].when, name
    assert len(rows) == len(OUTPUTS[stage])                        # no name listed twice
    assert all(o.units and o.doc for o in OUTPUTS[stage])


def test_conditional_datasets_follow_their_config_switch():
    """fem.field_every = 0 drops the displacement fields; localize.all_nodes adds field/*."""
    cfg = resolve({"fem": {"field_every": 0}, "localize": {"all_nodes": True}})
    assert "displacement" not in expected("fem", cfg) and "mesh/nodes" in expected("fem", cfg)
    loc = expected("localize", cfg, points=["a", "b"])
    assert "field/sr" in loc and "points/a/ft_meso" in loc and "points/b/maps" in loc
    assert "displacement" in expected("fem", resolve({}))


def _partial_nft(path, cfg, drop):
    """An nft artifact holding every dataset fit reads except ``drop``."""
    shapes = {"fn": (3,), "u": (5,), "ft_mean": (3, 5), "kn": (3, 2), "kt": (3, 2),
              "mu_ss": (3, 2)}
    with atomic_artifact(path, "nft", dump_config(cfg)) as f:
        for o in OUTPUTS["nft"]:
            if o.name in shapes and o.name != drop:
                put(f, o.name, np.ones(shapes[o.name]), o.units)
    return path


@pytest.mark.parametrize("drop", required("nft", "fit"))
def test_fit_refuses_an_nft_artifact_missing_a_dataset_it_reads_before_running(tmp_path, drop):
    """Each dataset the table marks as read by fit: without it, run_stage raises
    ArtifactError naming the file and the dataset, and writes nothing."""
    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text("{}\n")
    nft = _partial_nft(tmp_path / "nft.h5", resolve({}), drop)
    with pytest.raises(ArtifactError, match=rf"nft\.h5: {drop}: missing dataset '{drop}'"):
        run_stage("fit", cfg_file, tmp_path / "fit.h5", bars=QUIET, upstream={"nft": nft})
    assert not (tmp_path / "fit.h5").exists()


def test_fem_refuses_a_fit_artifact_without_a_fitted_parameter_in_one_line(tmp_path):
    """/params without alpha_t: `mmc fem --fit` exits 2, one line naming params.alpha_t."""
    cfg = resolve({})
    fit = tmp_path / "fit.h5"
    with atomic_artifact(fit, "fit", dump_config(cfg)) as f:
        g = f.create_group("params")
        for k, v in dict(alpha_n=60.0, tau=0.4, b=6.0, r=400.0).items():
            g.attrs[k] = v
    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text(yaml.safe_dump({}))
    r = CliRunner().invoke(main, ["fem", str(cfg_file), "--fit", str(fit), "-o",
                                  str(tmp_path / "fem.h5"), "-q"])
    assert r.exit_code == 2, r.output
    line = r.stderr.strip()
    assert "\n" not in line and "fit.h5" in line and "params.alpha_t" in line
    assert "Traceback" not in r.output and not (tmp_path / "fem.h5").exists()


def test_a_complete_upstream_artifact_passes_the_check(tmp_path):
    nft = _partial_nft(tmp_path / "nft.h5", resolve({}), drop=None)
    with open_artifact(nft, "nft") as f:
        check_required(f, "nft", "fit")
        check_required(f, "nft", "localize")        # localize reads only the nft's config


def test_the_tables_forms_are_every_choice_of_fit_sliding_and_fit_stiffness():
    """outputs.FORMS (fit.h5 forms/<sliding>-<stiffness>) is the product of the schema's
    choices of fit.sliding and fit.stiffness (docs/model.md §2.3: sliding x stiffness), each
    once, the schema's default first."""
    from meso_macro.config import SCHEMA

    sliding, stiffness = SCHEMA["fit"]["sliding"], SCHEMA["fit"]["stiffness"]
    assert len(FORMS) == len(set(FORMS))
    assert set(FORMS) == {f"{a}-{b}" for a in sliding.choices for b in stiffness.choices}
    assert FORMS[0] == f"{sliding.default}-{stiffness.default}"


#: The known law of each half of a form name (docs/model.md §2.3), on the levels below:
#: sliding T(fn) and the law's keywords; stiffness alpha_t(fn) and the law's keywords.
_FN = np.array([0.01, 0.025, 0.05, 0.1, 0.2, 0.3])
_KT = 240.0 * _FN ** 0.8
_TAU, _B, _C, _ALPHA_T, _R = 0.4, 4.0, 1.09, 35.0, 1500.0
_T_TABLE = 0.24 * _FN ** 0.9
_SLIDING = {"table": (_T_TABLE, {"sliding": "table", "T_levels": list(_T_TABLE)}),
            "exp": (-_TAU * np.expm1(-_B * _FN), {"sliding": "exp"})}
_STIFFNESS = {"kt": {"stiffness": "table", "alpha_t_levels": list(_C * _KT)},
              "constant": {"stiffness": "constant"}}


@pytest.mark.parametrize("form", FORMS)
def test_every_form_the_table_names_is_fitted_back_from_curves_of_its_own_law(form):
    """For each name <sliding>-<stiffness> of outputs.FORMS, the subloading law of that form
    with known parameters (T = 0.24 fn^0.9 or tau (1 - exp(-b fn)), b = 4 /MPa; alpha_t =
    c kt(fn), c = 1.09, kt = 240 fn^0.8, or alpha_t = 35 MPa/mm; r = 1500 /mm, cot) driven on
    4001 points of u with 50 substeps and sampled at 201 is fitted by fit.identify with that
    form and 40 substeps (no inverse crime): c or alpha_t within 0.5 %, r within 1 %, b within
    1 % (exp) and T(fn) of the law within 1 % at the levels.  The error of r is the fit's
    backward Euler: first order, it halves from 20 to 40 substeps (order 1 +- 0.15; measured
    0.3-1.2 % at 20 substeps over the four forms, table-constant the largest)."""
    from meso_macro.fit import FitOptions, LevelData, identify
    from meso_macro.friction.driver import drive
    from meso_macro.friction.laws import make_law

    sl, st = form.split("-")
    T, sliding_kw = _SLIDING[sl]
    law = make_law("subloading", alpha_n=50.0, alpha_t=_ALPHA_T, tau=_TAU, b=_B, r=_R,
                   evolution="cot", fn_levels=list(_FN), **sliding_kw, **_STIFFNESS[st])
    u = np.linspace(0.0, 0.02, 4001)
    U = np.zeros((u.size, _FN.size, 2))
    U[:, :, 0] = u[:, None]
    ft = drive(law, U, fn=_FN[None, :], substeps=50).ft[::20, :, 0].T
    data = LevelData(_FN, u[::20], ft, kn=np.full(_FN.size, 50.0), kt=_KT, tau=_TAU,
                     T_full=_T_TABLE)
    coarse, res = (identify(data, FitOptions.from_section(resolve({"fit": {
        "fn_ref": 0.1, "substeps": n, "sliding": sl, "stiffness": st}})["fit"])) for n in (20, 40))
    assert (res.sliding, res.stiffness) == (sl, st)
    order = np.log2(abs(coarse.r / _R - 1) / abs(res.r / _R - 1))
    assert abs(order - 1) < 0.15, (form, order)
    scale = res.alpha_t_scale / _C if st == "kt" else res.alpha_t / _ALPHA_T
    assert abs(scale - 1) < 0.005, (form, scale)
    assert abs(res.r / _R - 1) < 0.01, (form, res.r)
    assert sl != "exp" or abs(res.b / _B - 1) < 0.01, (form, res.b)
    np.testing.assert_allclose(res.ft_ss_macro, T, rtol=0.01)


def _all_rows():
    from meso_macro.outputs import ATTRIBUTES

    for stage, rows in OUTPUTS.items():
        yield from ((stage, o.name, o) for o in rows)
    for stage, rows in ATTRIBUTES.items():
        yield from ((stage, f"{a.group}.{a.name}", a) for a in rows)


def test_every_when_names_a_schema_key_and_an_allowed_choice():
    """Each condition of a `when` is a key of the config schema; for key=value / key!=value
    on a choice key, the value is one of its choices (a typo would silently drop rows)."""
    from meso_macro.config import SCHEMA
    from meso_macro.outputs import conditions

    for stage, name, row in _all_rows():
        for key, op, value in conditions(row.when):
            node = SCHEMA
            for part in key.split("."):
                assert part in node, (stage, name, key)
                node = node[part]
            if op != "on" and node.choices:
                assert value in node.choices, (stage, name, row.when)


def test_when_conditions_compare_flags_counts_and_choice_values():
    """"k" is true for a true flag / a count > 0; "k=v" / "k!=v" compare str(value) with v;
    "a | b" holds when either holds; "" always."""
    from meso_macro.outputs import enabled

    cfg = {"a": {"flag": False, "n": 3, "mode": "zone"}}
    assert enabled(cfg, "") and enabled(cfg, "a.n") and not enabled(cfg, "a.flag")
    assert enabled(cfg, "a.mode=zone") and not enabled(cfg, "a.mode=patch")
    assert enabled(cfg, "a.mode!=patch") and not enabled(cfg, "a.mode!=zone")
    assert enabled(cfg, "a.mode=patch | a.n") and not enabled(cfg, "a.flag | a.mode=point")


def test_localize_modes_and_height_maps_select_their_rows():
    """mode patch adds patch/<point>/* only, zone adds zone/* only; a height-map source adds
    nft surface/heights, surface/filled and loc asperity_xy; {form} expands over the forms."""
    base = expected("localize", resolve({}))
    patch = expected("localize", resolve({"localize": {"mode": "patch"}}))
    zone = expected("localize", resolve({"localize": {"mode": "zone"}}))
    assert set(patch) - set(base) == {n for n in patch if n.startswith("patch/center/")}
    assert set(zone) - set(base) == {n for n in zone if n.startswith("zone/")}
    assert "patch/center/force_fem" in patch and "zone/force_fem_history" in zone
    sa = resolve({"surface": {"source": "self_affine"}})
    assert {"surface/heights", "surface/filled"} <= set(expected("nft", sa))
    assert "surface/heights" not in expected("nft", resolve({}))
    assert "asperity_xy" in expected("localize", sa) and "asperity_xy" not in base
    fit = expected("fit", resolve({}))
    assert all(f"forms/{f}/ft_macro" in fit for f in FORMS)
    assert not any("{" in n for n in fit)


def test_a_height_map_nft_and_its_localization_hold_exactly_the_tables_datasets(tmp_path):
    """self_affine surface (summits of a 128 x 128 map): nft.h5 holds exactly the table's
    datasets for it (surface/heights, surface/filled included) and the table's attributes
    (heights dx, dy); localize on a synthetic FE history (constant fn, sliding u) holds
    asperity_xy and maps (3, N) per summit."""
    from conftest import synthetic_fem

    from meso_macro.config import load_config

    data = {"surface": {"source": "self_affine", "n": 128, "side": 0.3, "rz": 0.02},
            "nft": {"fn": [0.05, 0.1, 0.25], "realizations": 1, "n_u": 21},
            "localize": {"points": {"c": [0.0, 0.0]}, "times": [1.0, 2.0, 4.0]}}
    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text(yaml.safe_dump(data))
    cfg = load_config(cfg_file)
    run_stage("nft", cfg_file, tmp_path / "nft.h5", bars=QUIET)
    T = 6
    u = np.zeros((T, 2, 2))
    u[:, :, 0] = np.linspace(0.0, 0.02, T)[:, None]
    synthetic_fem(tmp_path / "fem.h5", np.full((T, 2), 0.1), u, cfg=cfg)
    run_stage("localize", cfg_file, tmp_path / "loc.h5", bars=QUIET,
              upstream={"fem": tmp_path / "fem.h5", "nft": tmp_path / "nft.h5"})
    from meso_macro.outputs import expected_attributes

    for stage, name in (("nft", "nft.h5"), ("localize", "loc.h5")):
        got = {}
        with h5py.File(tmp_path / name) as f:
            f.visititems(lambda n, o: got.__setitem__(n, str(o.attrs.get("units", "")))
                         if isinstance(o, h5py.Dataset) else None)
            attrs_ok = all(g in f and a in f[g].attrs for g, a in expected_attributes(stage, cfg))
            if stage == "localize":
                n = f["asperity_xy"].shape[0]
                assert f["points/c/maps"].shape == (3, n) and n >= 10
        assert got == expected(stage, cfg), name
        assert attrs_ok, name


def test_write_takes_units_and_doc_from_the_table_row_and_refuses_unlisted_names(tmp_path):
    """artifacts.write(group, stage, name, data): the dataset at group/name gets the units and
    doc of the row whose name matches ({point}, {form}: one path component); a name the table
    does not list raises KeyError naming it."""
    from meso_macro.artifacts import write
    from meso_macro.outputs import row

    with h5py.File(tmp_path / "x.h5", "w") as f:
        ds = write(f.create_group("forms/exp-kt"), "fit", "rms", np.zeros(3))
        assert ds.attrs["units"] == "MPa" and ds.attrs["doc"] == row("fit", "forms/x/rms").doc
        ds = write(f.require_group("points/p1"), "localize", "u", np.zeros((2, 2)))
        assert ds.name == "/points/p1/u" and ds.attrs["units"] == "mm"
        with pytest.raises(KeyError, match="not_listed"):
            write(f, "fit", "not_listed", np.zeros(1))
