"""`mmc fem` end to end on the coarse hemisphere: datasets, fields, XDMF, laws, failures, plots."""

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.artifacts import atomic_artifact
from meso_macro.cli import main
from meso_macro.config import dump_config, resolve
from meso_macro.stages.fem import REQUIRED

SCENE = {"fem": {"press": 0.25, "slide": 0.1, "dt": 0.25, "n_press": 3,
                 "mesh": {"h_contact": 0.5, "r_refine": 2.5, "h_far": 3.0},
                 "law": {"type": "coulomb", "mu": 0.5}}}


def _cfg(tmp_path, data=SCENE, name="fem.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def _fem(tmp_path, *args, cfg=None, out="fem.h5"):
    cfg = cfg or _cfg(tmp_path)
    r = CliRunner().invoke(main, ["fem", str(cfg), "-o", str(tmp_path / out), "-q", *args])
    return r, tmp_path / out


@pytest.fixture(scope="module")
def artifact(tmp_path_factory):
    d = tmp_path_factory.mktemp("fem")
    r, out = _fem(d)
    assert r.exit_code == 0, (r.output, r.stderr)
    return out


def test_the_artifact_holds_the_interface_datasets_with_units_and_consistent_shapes(artifact):
    """docs/outputs.md's fem.h5 datasets, each with a units attribute; T steps, c candidates."""
    with h5py.File(artifact) as f:
        assert f.attrs["schema"] == "mmc.fem/1"
        for name in REQUIRED:
            assert name in f and "units" in f[name].attrs, name
        T, c, n = f["time"].shape[0], f["mesh/contact_nodes"].shape[0], f["mesh/nodes"].shape[0]
        assert f["mesh/cells"].shape[1] == 8 and f["mesh/nodes"].shape[1] == 3
        assert f["force"].shape == (T, 3)
        for k, shape in {"fn": (T, c), "ft": (T, c, 2), "u": (T, c, 2), "R": (T, c),
                         "p": (T, c), "velocity": (T, c, 2)}.items():
            assert f[f"contact/{k}"].shape == shape, k
        assert f["newton/iterations"].shape == (T,) and f["newton/residual"].shape == (T,)
        assert f["displacement"].shape == (f["displacement_steps"].shape[0], n, 3)
        assert f["time"][0] == 0.0 and f["time"][-1] == pytest.approx(1.0 + 0.1 / 0.1)
        assert np.all(f["newton/residual"][()] <= 1e-8)
        off = f["newton/history_offsets"][()]
        assert off[-1] == f["newton/history"].shape[0]
        np.testing.assert_array_equal(np.diff(off)[1:] - 1, f["newton/iterations"][1:])
        assert f["mesh"].attrs["min_scaled_jacobian"] > 0 and f["solver"].attrs[
            "factorizations"] == 1


def test_force_is_the_whole_body_sum_of_the_nodal_contact_forces(artifact):
    """force = 2 Σ A (ft_x, 0, fn) for the half model; stick + slip = touching nodes."""
    with h5py.File(artifact) as f:
        A = f["mesh/contact_area"][()]
        fn, ft = f["contact/fn"][()], f["contact/ft"][()]
        F = f["force"][()]
        np.testing.assert_allclose(F[:, 2], 2 * (fn * A).sum(axis=1), rtol=1e-12)
        np.testing.assert_allclose(F[:, 0], 2 * (ft[:, :, 0] * A).sum(axis=1), rtol=1e-12,
                                   atol=1e-15)
        assert np.all(F[:, 1] == 0.0)
        n_touch = (fn > 0).sum(axis=1)
        np.testing.assert_array_equal(f["contact/n_contact"][()], n_touch)
        np.testing.assert_array_equal(f["contact/n_stick"][()] + f["contact/n_slip"][()],
                                      n_touch)
        assert np.all(np.diff(f["contact/area"][()][:4]) > 0)


def test_displacement_fields_reproduce_the_contact_kinematics(artifact):
    """At the candidates p = −(z + u_z) and u = X e_x − (u_x, u_y) of the stored fields; the
    top face moved by (0, 0, −press)."""
    with h5py.File(artifact) as f:
        steps = f["displacement_steps"][()]
        U = f["displacement"][()]
        cn = f["mesh/contact_nodes"][()]
        z = f["mesh/nodes"][()][cn, 2]
        np.testing.assert_allclose(-(z + U[:, cn, 2]), f["contact/p"][()][steps], atol=1e-10)
        u = f["plate_x"][()][steps, None, None] * [1.0, 0.0] - U[:, cn, :2]
        np.testing.assert_allclose(u, f["contact/u"][()][steps], atol=1e-10)
        top = f["mesh/top"][()]
        np.testing.assert_allclose(U[:, top, 2], np.broadcast_to(-f["press"][()][steps, None],
                                   (steps.size, top.size)), atol=1e-14)


def test_xdmf_time_series_is_written_beside_the_artifact_and_reads_back(artifact):
    """fem_fields.xdmf (+ .h5, .vtu): the static mesh once and the displacement per step."""
    import meshio

    x = artifact.with_name("fem_fields.xdmf")
    assert x.exists() and x.with_suffix(".vtu").exists()
    assert "fem_fields.h5" in x.read_text() and str(artifact.parent) not in x.read_text()
    with h5py.File(artifact) as f:
        U = f["displacement"][()]
    with meshio.xdmf.TimeSeriesReader(x) as reader:
        points, cells = reader.read_points_cells()
        assert reader.num_steps == U.shape[0]
        t, pd, _ = reader.read_data(reader.num_steps - 1)
    np.testing.assert_allclose(pd["displacement"], U[-1])


def test_every_xdmf_step_holds_the_artifact_fields_bit_for_bit(artifact):
    """Each step of fem_fields.xdmf (meshio's reader) is the artifact's float64 displacement
    of that stored step and its fn, ft (x, y, 0), R on the candidates, 0 on the other nodes;
    the step times are the artifact's."""
    import meshio

    with h5py.File(artifact) as f:
        steps, U = f["displacement_steps"][()], f["displacement"][()]
        cn, n = f["mesh/contact_nodes"][()], f["mesh/nodes"].shape[0]
        times = f["time"][()][steps]
        contact = {k: f[f"contact/{k}"][()][steps] for k in ("fn", "ft", "R")}
    off = np.setdiff1d(np.arange(n), cn)
    with meshio.xdmf.TimeSeriesReader(artifact.with_name("fem_fields.xdmf")) as reader:
        reader.read_points_cells()
        assert reader.num_steps == steps.size
        for k in range(steps.size):
            t, pd, _ = reader.read_data(k)
            assert t == times[k]
            assert np.array_equal(pd["displacement"], U[k])
            assert np.array_equal(pd["fn"][cn], contact["fn"][k])
            assert np.array_equal(pd["R"][cn], contact["R"][k])
            assert np.array_equal(pd["ft"][cn, :2], contact["ft"][k])
            assert not pd["ft"][:, 2].any()
            assert not (pd["fn"][off].any() or pd["R"][off].any() or pd["ft"][off].any())


def test_half_and_full_model_give_the_same_whole_body_force(tmp_path, artifact):
    """The full hemisphere (another mesh) reports the half model's forces within 3 % (after
    0.05 mm of sliding)."""
    data = yaml.safe_load(yaml.safe_dump(SCENE))
    data["fem"].update({"half": False, "field_every": 0, "slide": 0.05})
    r, out = _fem(tmp_path, cfg=_cfg(tmp_path, data))
    assert r.exit_code == 0, r.stderr
    with h5py.File(out) as f, h5py.File(artifact) as g:
        T = f["time"].shape[0]
        Ff, Fh = f["force"][-1], g["force"][T - 1]
        assert g["plate_x"][T - 1] == pytest.approx(0.05)
        assert "displacement" not in f
    assert Ff[2] == pytest.approx(Fh[2], rel=0.03)
    assert Ff[0] == pytest.approx(Fh[0], rel=0.03)
    assert abs(Ff[1]) < 0.01 * Ff[2]


def test_refactorising_mode_reproduces_the_condensed_artifact(tmp_path, artifact):
    """fem.solver_mode=refactor: same forces, one factorisation per Newton solve."""
    r, out = _fem(tmp_path, "--set", "fem.solver_mode=refactor", "--set", "fem.xdmf=false",
                  "--set", "fem.slide=0.05")
    assert r.exit_code == 0, r.stderr
    with h5py.File(out) as f, h5py.File(artifact) as g:
        T = f["time"].shape[0]
        np.testing.assert_allclose(f["force"][()], g["force"][:T], atol=1e-7)
        assert f["solver"].attrs["factorizations"] > f["newton/iterations"][()].sum() - 1
    assert not out.with_name("fem_fields.xdmf").exists()


def test_subloading_law_from_a_fit_artifact(tmp_path):
    """--fit fit.h5: the law's parameters come from /params; fem.law.alpha_n overrides."""
    data = yaml.safe_load(yaml.safe_dump(SCENE))
    data["fem"]["law"] = {"type": "subloading", "alpha_n": 150.0}
    data["fem"]["field_every"] = 0
    cfg_file = _cfg(tmp_path, data)
    cfg = resolve(data)
    fit = tmp_path / "fit.h5"
    with atomic_artifact(fit, "fit", dump_config(cfg)) as f:
        g = f.create_group("params")
        for k, v in {"alpha_n": 60.0, "alpha_t": 40.0, "r": 400.0, "b": 6.0, "tau": 0.4,
                     "fn_ref": 0.25, "evolution": "cot"}.items():
            g.attrs[k] = v
    r, out = _fem(tmp_path, "--fit", str(fit), cfg=cfg_file)
    assert r.exit_code == 0, r.stderr
    with h5py.File(out) as f:
        law = dict(f["law"].attrs)
        assert law["kind"] == "subloading" and law["alpha_n"] == 150.0 and law["r"] == 400.0
        R = f["contact/R"][()]
        assert np.all((R >= 0) & (R <= 1)) and 0 < R[-1].max()


def test_subloading_without_a_fit_exits_2(tmp_path):
    data = yaml.safe_load(yaml.safe_dump(SCENE))
    data["fem"]["law"] = {"type": "subloading"}
    r, out = _fem(tmp_path, cfg=_cfg(tmp_path, data))
    assert r.exit_code == 2 and "fem.law.type" in r.stderr and not out.exists()


def test_a_candidate_radius_smaller_than_the_contact_exits_2_and_writes_nothing(tmp_path):
    """fem.contact_radius = 0.8 mm < the contact radius ~1.7 mm: exit 2, message names the key."""
    r, out = _fem(tmp_path, "--set", "fem.contact_radius=0.8")
    assert r.exit_code == 2, r.output
    assert "fem.contact_radius" in r.stderr and "increase" in r.stderr
    assert not out.exists() and not list(tmp_path.glob("*.h5"))


def test_a_numerical_failure_exits_1_saying_where_and_writes_nothing(tmp_path):
    """One Newton iteration and no room to cut back: exit 1, 'step ... t = ...' in the message."""
    r, out = _fem(tmp_path, "--set", "fem.newton.max_iter=1", "--set", "fem.dt_min=0.2")
    assert r.exit_code == 1, r.output
    assert "step" in r.stderr and "t = " in r.stderr and "Newton" in r.stderr
    assert not out.exists() and not list(tmp_path.glob("*.h5"))


def test_plots_show_friction_force_mu_and_histories(tmp_path, artifact):
    """mmc plot fem.h5 fem2.h5: one joint friction-force figure and two per artifact."""
    import shutil

    second = tmp_path / "fem2.h5"
    shutil.copy(artifact, second)
    r = CliRunner().invoke(main, ["plot", str(artifact), str(second), "-d", str(tmp_path / "f")])
    assert r.exit_code == 0, r.output
    pngs = sorted(p.name for p in (tmp_path / "f").glob("*.png"))
    assert pngs == ["fem2_histories.png", "fem2_mu_fn.png", "fem_friction_force.png",
                    "fem_histories.png", "fem_mu_fn.png"]
    assert all((tmp_path / "f" / p).stat().st_size > 10_000 for p in pngs)
