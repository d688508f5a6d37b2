"""``localize.all_nodes`` on a BEM NFT (docs/bem.md, "All nodes on the BEM"): one BEM drive
per contact node into GW's ``field/``, split into node groups and merged, the refusals, and
the closure in the sparse limit where GW is exact.

Scenes are small: the 8 x 8 lattice of tests/test_bem_loop.py (64 pixels) under the coarse FE
of that file pressed 0.1 mm (about 20 touching nodes), and four equal caps 40 um apart (256 pixels, the sparse scene of
tests/test_bem_protocols.py) under a prescribed three-node FE history.
"""

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main
from meso_macro.config import load_config
from oracles import dataset_units

#: 8 x 8 asperities on 0.08 mm (10^4 /mm^2, as the paper), 64 pixels: 1.25 um each.
SCENE = {
    "surface": {"n": 8, "side": 0.08, "rz": 0.02, "beta": 0.01},
    "nft": {"fn": [0.05, 0.15, 0.3], "realizations": 1, "u_max": 0.005, "n_u": 21,
            "model": "bem", "protocols": False, "bem": {"pixels": 64, "tol": 1e-4}},
    "fem": {"press": 0.1, "slide": 0.3, "dt": 0.3, "n_press": 3, "field_every": 0,
            "xdmf": False, "mesh": {"h_contact": 0.5, "r_refine": 2.5, "h_far": 3.0}},
    "localize": {"points": {"center": [0.0, 0.0]}},
}
#: Four equal caps 40 um apart on 0.08 mm, 256 pixels at tol 1e-5 (the grid's contact
#: fraction within 1.4 % of Hertz's at 0.018-0.036 MPa: tests/test_bem_protocols.py).
SPARSE = {"surface": {"n": 2, "side": 0.08, "rz": 0.0, "beta": 0.01},
          "nft": {"fn": [0.03], "realizations": 1, "u_max": 0.03, "n_u": 5, "model": "bem",
                  "protocols": False, "light_contacts": 0,
                  "bem": {"pixels": 256, "tol": 1e-5}},
          "localize": {"points": {"center": [0.0, 0.0]}}}
TAU, E, NU = 0.4, 1.5, 0.49
FIELD = ("candidates", "nodes", "xy", "sr", "ft_meso", "closure_history", "closure",
         "map_steps")


def write_scene(folder, base):
    p = folder / "scene.yaml"
    p.write_text(yaml.safe_dump(base))
    return p


def mmc(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def ok(*args):
    res = mmc(*args)
    assert res.exit_code == 0, res.output
    return res


def localize(d, out, *sets, nft=True):
    """``mmc localize --all-nodes`` of d/scene.yaml on d/fem.h5 (and d/nft.h5) into d/out."""
    args = ["localize", d / "scene.yaml", "--fem", d / "fem.h5", "--all-nodes", "-o", d / out,
            "-q"]
    if nft:
        args += ["--nft", d / "nft.h5"]
    for s in sets:
        args += ["--set", s]
    return mmc(*args)


@pytest.fixture(scope="module")
def lattice(tmp_path_factory):
    """nft (bem) -> fit -> fem on SCENE, then all nodes in one process (whole.h5), in two
    node groups (g0.h5, g1.h5) merged (merged.h5), and on GW (gw.h5); the folder."""
    d = tmp_path_factory.mktemp("bemnodes")
    cfg = write_scene(d, SCENE)
    ok("nft", cfg, "-o", d / "nft.h5", "-q")
    ok("fit", cfg, "--nft", d / "nft.h5", "-o", d / "fit.h5", "-q")
    ok("fem", cfg, "--fit", d / "fit.h5", "-o", d / "fem.h5", "-q")
    assert localize(d, "whole.h5").exit_code == 0
    for g in (0, 1):
        res = localize(d, f"g{g}.h5", "localize.node_groups=2", f"localize.node_group={g}")
        assert res.exit_code == 0, res.output
    ok("localize", cfg, "--fem", d / "fem.h5", "--nft", d / "nft.h5", "--all-nodes", "--set",
       "localize.node_groups=2", "--merge", d / "g0.h5", "--merge", d / "g1.h5", "-o",
       d / "merged.h5", "-q")
    assert localize(d, "gw.h5", "nft.model=gw", nft=False).exit_code == 0
    return d


def test_all_nodes_on_a_bem_nft_writes_gws_field_layout_within_the_tresca_bound(lattice):
    """The BEM all-nodes artifact holds exactly the output table's datasets for its config
    (field/ included), field/ has the very datasets, shapes and nodes of GW's field on the
    same FE history (and the BEM's carry_ft, carry_sr, docs/model.md §6.8), and every node's friction stress obeys Tresca, |ft_meso| <= tau Sr
    (tau 0.4 MPa), with Sr = ft = 0 at the kept steps where its fn = 0; field/closure is
    finite exactly at the nodes in contact over the whole closure window."""
    from meso_macro.localization.history import window_start
    from meso_macro.outputs import expected

    d = lattice
    c = load_config(d / "scene.yaml", ["localize.all_nodes=true"])
    assert dataset_units(d / "whole.h5") == expected("localize", c)
    with h5py.File(d / "whole.h5") as b, h5py.File(d / "gw.h5") as g, \
            h5py.File(d / "fem.h5") as fem:
        assert b.attrs["model"] == "bem" and g.attrs["model"] == "gw"
        assert set(g["field"]) == set(FIELD)
        assert set(b["field"]) == set(FIELD) | {"carry_ft", "carry_sr", "carry_u"}
        for k in FIELD:
            assert b["field"][k].shape == g["field"][k].shape, k
            assert b["field"][k].attrs["units"] == g["field"][k].attrs["units"], k
        np.testing.assert_array_equal(b["field/candidates"][()], g["field/candidates"][()])
        cand, sr, ft = (b["field"][k][()] for k in ("candidates", "sr", "ft_meso"))
        clo, px = b["field/closure"][()], b["time"].size
        fn = fem["contact/fn"][()][:, cand]
        plate_x = fem["plate_x"][()]
    assert cand.size >= 4 and sr.shape == (px, cand.size)
    mag = np.linalg.norm(ft, axis=2)
    assert np.all(mag <= TAU * sr * (1 + 2e-3) + 1e-12)
    off = fn <= 0.0
    assert np.all(sr[off] == 0) and np.all(mag[off] == 0)
    held = np.all(fn[window_start(plate_x):] > 0.0, axis=0)
    np.testing.assert_array_equal(np.isfinite(clo), held)


def test_two_node_groups_merged_equal_the_single_process_field_bit_for_bit(lattice):
    """localize.node_groups 2: groups 0 and 1 hold the touching nodes 0 .. C//2 - 1 and
    C//2 .. C - 1 (root attributes node_group, node_groups), and mmc localize --merge of the
    two writes every dataset of field/ and points/ equal to the one-process run's, bit for
    bit (each node is its own drive from the unloaded surface)."""
    d = lattice
    with h5py.File(d / "whole.h5") as w, h5py.File(d / "merged.h5") as m, \
            h5py.File(d / "g0.h5") as g0, h5py.File(d / "g1.h5") as g1:
        C = w["field/candidates"].shape[0]
        assert [g0.attrs["node_group"], g1.attrs["node_group"]] == [0, 1]
        assert g0.attrs["node_groups"] == g1.attrs["node_groups"] == 2
        assert g0["field/candidates"].shape[0] == C // 2
        assert "node_group" not in m.attrs and "node_group" not in w.attrs
        names = []
        w.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        assert any(n.startswith("field/") for n in names)
        for n in names:
            np.testing.assert_array_equal(m[n][()], w[n][()], err_msg=n)


def test_a_merge_missing_or_repeating_a_group_exits_2_naming_merge(lattice, tmp_path):
    """--merge with group 0 only (missing 1), or group 0 twice: exit 2, one line naming
    --merge, no artifact."""
    d = lattice
    for parts, word in (([d / "g0.h5"], "missing"), ([d / "g0.h5", d / "g0.h5"], "twice")):
        merge = [a for p in parts for a in ("--merge", p)]
        res = mmc("localize", d / "scene.yaml", "--fem", d / "fem.h5", "--nft", d / "nft.h5",
                  "--all-nodes", "--set", "localize.node_groups=2", *merge,
                  "-o", tmp_path / "m.h5", "-q")
        assert res.exit_code == 2, res.output
        msg = res.output.strip()
        assert "\n" not in msg and "--merge" in msg and word in msg
        assert not (tmp_path / "m.h5").exists()


@pytest.mark.parametrize("sets, key", [(["localize.bem_max_nodes=1"], "localize.bem_max_nodes"),
                                       (["localize.node_groups=2", "localize.node_group=2"],
                                        "localize.node_group")])
def test_too_many_nodes_for_one_process_or_a_group_out_of_range_exit_2(lattice, tmp_path,
                                                                       sets, key):
    """More touching nodes in the group than localize.bem_max_nodes, or a localize.node_group
    outside 0 .. node_groups - 1: exit 2, one line naming the key, no artifact."""
    d = lattice
    args = [a for s in sets for a in ("--set", s)]
    res = mmc("localize", d / "scene.yaml", "--fem", d / "fem.h5", "--nft", d / "nft.h5",
              "--all-nodes", *args, "-o", tmp_path / "l.h5", "-q")
    assert res.exit_code == 2, res.output
    msg = res.output.strip()
    assert "\n" not in msg and key in msg
    assert not (tmp_path / "l.h5").exists()


def _hertz_sr(fn, n_caps, side, beta):
    """Sr of n_caps equal caps sharing fn side^2: pi a^2 n / side^2, a = (3 F beta /
    (4 E*))^(1/3), F = fn side^2 / n."""
    es = E / (1 - NU ** 2)
    a = (3 * fn * side ** 2 / n_caps * beta / (4 * es)) ** (1 / 3)
    return np.pi * a ** 2 * n_caps / side ** 2


def test_on_caps_far_apart_the_bem_field_closure_is_gws_within_2_percent(tmp_path):
    """Four equal caps 40 um apart (GW the BEM's sparse limit) under three nodes pressed at
    0.02, 0.03, 0.036 MPa and slid along +x in 7.5 um steps (3-4 slip distances: full
    sliding from the first step), the FE's friction stress the closed form tau Sr_Hertz(fn)
    along +x: GW's field/closure is 0 (full sliding: ft = tau Sr_Hertz; below 1e-3), the
    BEM's is within 0.02 of GW's at every node."""
    from conftest import synthetic_fem

    cfg = write_scene(tmp_path, SPARSE)
    ok("nft", cfg, "-o", tmp_path / "nft.h5", "-q")
    levels = np.array([0.02, 0.03, 0.036])
    T = 9
    fn = np.tile(levels, (T, 1))
    ux = 0.0075 * np.arange(T)
    u = np.zeros((T, 3, 2))
    u[:, :, 0] = ux[:, None]
    ft = np.zeros((T, 3, 2))
    ft[1:, :, 0] = TAU * _hertz_sr(levels, 4, 0.08, 0.01)
    synthetic_fem(tmp_path / "fem.h5", fn, u, ft=ft,
                  nodes_xy=np.c_[[0.0, 0.3, 0.6], np.zeros(3)],
                  plate_x=np.linspace(0.0, 1.0, T), cfg=load_config(cfg))
    assert localize(tmp_path, "bem.h5").exit_code == 0
    assert localize(tmp_path, "gw.h5", "nft.model=gw", nft=False).exit_code == 0
    with h5py.File(tmp_path / "bem.h5") as b, h5py.File(tmp_path / "gw.h5") as g:
        cb, cg = b["field/closure"][()], g["field/closure"][()]
    assert cb.shape == cg.shape == (3,) and np.all(np.isfinite(cb))
    assert np.all(cg < 1e-3)
    np.testing.assert_allclose(cb, cg, atol=0.02)


def test_the_sweep_runs_one_job_per_node_group_with_a_bem_surfaces_resources(tmp_path):
    """mmc sweep -n on SCENE with localize.all_nodes and localize.node_groups 3: three
    localize_nodes jobs, each with --set localize.node_group=g (g = 0, 1, 2), 2 threads
    (MMC_BEM_WORKERS=2) and mem_mb = 500 + grid_bytes(64, 64) in MB, and one localize job
    merging the three parts (--merge 3 times) with the same memory; nothing is run."""
    import subprocess
    import sys

    pytest.importorskip("snakemake")
    from meso_macro.meso.bem import grid_bytes

    write_scene(tmp_path, SCENE)
    (tmp_path / "sw.yaml").write_text(yaml.safe_dump(
        {"scene": "scene.yaml", "grid": {"localize.all_nodes": [True],
                                         "localize.node_groups": [3]}}))
    proc = subprocess.run([sys.executable, "-m", "meso_macro.cli", "sweep",
                           str(tmp_path / "sw.yaml"), "-d", str(tmp_path / "out"), "-n"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    blocks = (proc.stdout + proc.stderr).split("\nrule ")[1:]
    mem = 500 + -(-grid_bytes(64, 64) // 2 ** 20)
    groups = [b for b in blocks if b.startswith("localize_nodes:")]
    assert len(groups) == 3
    for g in range(3):
        b = [x for x in groups if f"localize.node_group={g} " in x]
        assert len(b) == 1 and "threads: 2" in b[0] and f"mem_mb={mem}" in b[0]
        assert "MMC_BEM_WORKERS=2" in b[0]
    merge = [b for b in blocks if b.startswith("localize:")]
    assert len(merge) == 1 and merge[0].count("--merge") == 3 and f"mem_mb={mem}" in merge[0]
    assert not list((tmp_path / "out").glob("**/*.h5"))
