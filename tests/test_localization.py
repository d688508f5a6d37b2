"""Position-resolved localization (localize.mode patch | zone): interpolation, cells, drive."""

from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.artifacts import atomic_artifact, put
from meso_macro.cli import main
from meso_macro.runner import run_stage
from meso_macro.progress import QUIET
from meso_macro.config import dump_config, resolve
from meso_macro.localization.cells import place_patch, place_zone
from meso_macro.localization.faces import contact_faces, locate
from meso_macro.localization.zone import drive_cells, tile_relation
from meso_macro.meso.asperities import AsperityParams
from meso_macro.meso.normal import solve_d
from meso_macro.meso.surface import surface_from_config

QUICK = Path(__file__).resolve().parents[1] / "configs" / "quick.yaml"
#: The quick scene's surface: 900 asperities on 0.3 x 0.3 mm (10^4 per mm^2).
SCENE = {"surface": {"n": 30, "side": 0.3, "rz": 0.02}, "fem": {"half": True}}


def grid_mesh(xs, ys):
    """A one-layer hex slab over the grid ``xs x ys`` at z in [0, 1]: nodes (n, 3), cells (m, 8)
    (VTK ordering) and the bottom nodes (the contact candidates)."""
    nx, ny = xs.size, ys.size
    X, Y = np.meshgrid(xs, ys, indexing="xy")
    bottom = np.c_[X.ravel(), Y.ravel(), np.zeros(X.size)]
    nodes = np.r_[bottom, bottom + [0.0, 0.0, 1.0]]
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="xy")
    n0 = (j * nx + i).ravel()
    quad = np.c_[n0, n0 + 1, n0 + 1 + nx, n0 + nx]
    cells = np.c_[quad, quad + nx * ny]
    return nodes, cells, np.arange(nx * ny)


def grid_fem(path, xs, ys, fn_of, u_of, T=2, cfg=None, time=None, plate_x=None):
    """A fem artifact on :func:`grid_mesh` with nodal ``fn = fn_of(t, x, y)`` (T, c) and
    ``u = u_of(t, x, y)`` (T, c, 2)."""
    nodes, cells, cn = grid_mesh(xs, ys)
    x, y = nodes[cn, 0], nodes[cn, 1]
    t = np.arange(T, dtype=float) if time is None else time
    fn = np.array([fn_of(k, x, y) for k in range(T)])
    u = np.array([u_of(k, x, y) for k in range(T)])
    with atomic_artifact(path, "fem", dump_config(cfg or resolve(SCENE))) as f:
        put(f, "mesh/nodes", nodes, "mm")
        put(f, "mesh/cells", cells, "-")
        put(f, "mesh/contact_nodes", cn, "-")
        put(f, "mesh/contact_area", np.ones(cn.size), "mm^2")
        put(f, "time", t, "s")
        put(f, "press", np.zeros(T), "mm")
        put(f, "plate_x", np.zeros(T) if plate_x is None else plate_x, "mm")
        put(f, "force", np.zeros((T, 3)), "N")
        put(f, "contact/fn", fn, "MPa")
        put(f, "contact/ft", np.zeros((T, cn.size, 2)), "MPa")
        put(f, "contact/u", u, "mm")
        for k in ("R", "p"):
            put(f, f"contact/{k}", np.zeros((T, cn.size)), "-")
        put(f, "newton/iterations", np.ones(T, dtype=np.int64), "-")
        put(f, "newton/residual", np.zeros(T), "-")
    return path


def hist_of(xs, ys, fn, u=None):
    """The FE arrays of :func:`grid_mesh` with given nodal histories (library-level tests)."""
    nodes, cells, cn = grid_mesh(xs, ys)
    fn = np.asarray(fn, float)
    return {"nodes": nodes, "cells": cells, "contact_nodes": cn, "fn": fn,
            "u": np.zeros(fn.shape + (2,)) if u is None else u}


def test_contact_faces_of_a_hex_slab_are_its_bottom_quads_and_bilinear_fields_interpolate_exactly():
    """f = 1 + 2x + 3y + 4xy is reproduced exactly by the bilinear shape functions on a
    distorted grid; every bottom quad is a contact face, no top or side face is."""
    xs, ys = np.array([0.0, 0.3, 0.7, 1.0]), np.array([0.0, 0.4, 1.0])
    nodes, cells, cn = grid_mesh(xs, ys)
    faces = contact_faces(cells, cn)
    assert faces.shape == (6, 4)
    rng = np.random.default_rng(3)
    p = rng.uniform(0.0, 1.0, (500, 2))
    inside, ip = locate(nodes[cn, :2], faces, p[:, 0], p[:, 1], half=False)
    assert inside.all()
    f = lambda x, y: 1 + 2 * x + 3 * y + 4 * x * y  # noqa: E731
    nodal = f(nodes[cn, 0], nodes[cn, 1])[None, :]
    assert np.allclose(ip.scalar(nodal)[0], f(p[:, 0], p[:, 1]), rtol=0, atol=1e-12)
    assert np.allclose(ip.weights.sum(axis=1), 1.0, atol=1e-14)


def test_a_mirrored_point_reads_the_field_at_minus_y_with_u_y_flipped_and_off_face_points_drop():
    """Half model: (x, -y) reads fn(x, y) and (u_x, -u_y)(x, y); points off the faces are out."""
    xs, ys = np.linspace(-1, 1, 5), np.linspace(0, 1, 3)
    nodes, cells, cn = grid_mesh(xs, ys)
    faces = contact_faces(cells, cn)
    x, y = np.array([0.3, 0.3, 1.5]), np.array([0.6, -0.6, 0.2])
    inside, ip = locate(nodes[cn, :2], faces, x, y, half=True)
    assert inside.tolist() == [True, True, False]
    v = np.stack([nodes[cn, 0], 1.0 + nodes[cn, 1]], axis=-1)[None]
    out = ip.vector(v)[0]
    assert np.allclose(out[0], [0.3, 1.6]) and np.allclose(out[1], [0.3, -1.6])


def test_the_tabulated_inverse_normal_relation_is_within_1e4_and_its_polish_is_exact():
    """D(fn) from the table: |fn(D) - fn| / fn <= 1e-4 from 1e-3 to 0.3 MPa; the polished root
    equals meso.normal.solve_d (one shared beta) to 1e-12 of the height scale."""
    cfg = resolve(SCENE)
    s = surface_from_config(cfg, 0)
    p = AsperityParams.from_config(cfg)
    tile = tile_relation(s, 0.01, p, 0.3)
    from meso_macro.localization.separation import lookup
    for fn in np.geomspace(1e-3, 0.3, 40):
        d = lookup(tile.table, fn)
        assert abs(tile.fn(d) / fn - 1) <= 1e-4
        assert abs(tile.exact(fn, d) - solve_d(s.z, fn, p)) <= 1e-12 * s.z.std()


def _patch_cfg(tmp_path, mode, **loc):
    data = dict(SCENE, localize=dict({"points": {"c": [0.4, 0.3]}, "mode": mode}, **loc))
    p = tmp_path / "loc.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def test_a_uniform_fe_field_makes_patch_equal_point_to_round_off(tmp_path):
    """Every node with the same fn(t), u(t): every cell's d is the point's d, every asperity
    takes the same du, so patch's mean Sr and ft equal point's (9 cells of 100 asperities)."""
    T = 30
    fn_t = np.r_[np.linspace(0.02, 0.2, 10), np.full(T - 10, 0.2)]
    ux = np.r_[np.zeros(10), np.linspace(0, 0.02, T - 10)]
    xs, ys = np.linspace(-1.0, 1.5, 11), np.linspace(0.0, 1.0, 5)
    fem = grid_fem(tmp_path / "fem.h5", xs, ys, lambda k, x, y: np.full(x.size, fn_t[k]),
                   lambda k, x, y: np.c_[np.full(x.size, ux[k]), np.full(x.size, 0.3 * ux[k])],
                   T=T, plate_x=ux)
    run_stage("localize", _patch_cfg(tmp_path, "patch"), tmp_path / "loc.h5",
              upstream={"fem": fem}, bars=QUIET)
    with h5py.File(tmp_path / "loc.h5") as f:
        pt, pa = f["points/c"], f["patch/c"]
        assert pa.attrs["n_cells"] == 9 and pa.attrs["n_asperities"] == 900
        assert np.allclose(pa["sr"][()], pt["sr"][()], rtol=1e-11, atol=0)
        scale = np.abs(pt["ft_meso"][()]).max()
        assert np.max(np.abs(pa["ft_meso"][()] - pt["ft_meso"][()])) <= 1e-11 * scale
        assert np.allclose(pa["fn_meso"][()], fn_t, rtol=1e-11)


def _hertz_zone(cell, a=1.0, p0=0.2, hm=0.025):
    """The quick surface tiled over the Hertz field p0 sqrt(1 - r²/a²) on a grid mesh of
    spacing hm (half model, mirrored)."""
    cfg = resolve(SCENE)
    xs = np.arange(-1.2, 1.2 + hm / 2, hm)
    ys = np.arange(0.0, 1.2 + hm / 2, hm)
    nodes, _, cn = grid_mesh(xs, ys)
    r2 = (nodes[cn, 0] ** 2 + nodes[cn, 1] ** 2) / a ** 2
    fn = p0 * np.sqrt(np.clip(1 - r2, 0, None))[None, :]
    hist = hist_of(xs, ys, fn)
    s = surface_from_config(cfg, 0)
    p = AsperityParams.from_config(cfg)
    pl = place_zone(hist, s, 0.01, cell, True)
    res = drive_cells(pl, tile_relation(s, 0.01, p, p0), fn, hist["u"], p, [0])
    w, _ = pl.interp.nodal_weights(fn.shape[1], pl.aper)
    return res, float(fn[0] @ w), 2.0 / 3.0 * np.pi * a * a * p0


def test_a_hertz_field_gives_the_hertz_force_within_the_cell_and_site_errors():
    """p(r) = p0 sqrt(1 - r²/a²): P = (2/3) π a² p0.  The interpolated stress summed on the
    asperity sites is within 0.5 % of P (bilinear mesh + site quadrature); the asperities'
    normal force is within 0.5 % of that sum for every cell size 0.3 .. 0.03 mm (no cell-size
    bias: a cell of the tile's population carries its stress on average)."""
    for cell in (0.3, 0.1, 0.03):
        res, quad, P = _hertz_zone(cell)
        assert abs(quad / P - 1) <= 5e-3
        assert abs(res.totals[0, 2] / quad - 1) <= 5e-3, cell


def test_the_real_contact_area_of_a_hertz_zone_converges_with_the_cell_size():
    """Real area ΣA_i against the gradient-resolved limit (one asperity per cell, d_i = D(fn_i)):
    the error falls with the cell side h: 0.48 %, 0.26 %, 0.13 % at h = 0.3, 0.15, 0.075 mm,
    observed order 0.93 (first order: the cells cut by the contact edge, where the stress has
    the Hertz square-root profile, dominate).  Asserted: monotone, order >= 0.8, < 1 % at
    0.3 mm."""
    ref = _hertz_zone(0.01)[0].totals[0, 3]
    hs = np.array([0.3, 0.15, 0.075])
    err = np.array([abs(_hertz_zone(h)[0].totals[0, 3] / ref - 1) for h in hs])
    assert np.all(np.diff(err) < 0), err
    order = np.polyfit(np.log(hs), np.log(err), 1)[0]
    assert order >= 0.8 and err[0] < 1e-2, (order, err)


def test_asperities_outside_the_fe_contact_zone_stay_open():
    """Only the nodes with x < 0 touch, and at step 1 none does.  The patch around (0, 0.15)
    keeps the 450 asperities with x < 0 (the faces beyond x = 0 never touch); at step 0 some
    of them touch, at step 1 every one is open with zero force."""
    xs, ys = np.linspace(-0.6, 0.6, 13), np.linspace(0.0, 0.6, 7)
    nodes, _, cn = grid_mesh(xs, ys)
    fn = np.where(nodes[cn, 0] < -1e-9, 0.15, 0.0)[None, :] * np.array([[1.0], [0.0]])
    u = np.zeros(fn.shape + (2,))
    u[1, :, 0] = 0.01
    hist = hist_of(xs, ys, fn, u)
    cfg = resolve(SCENE)
    s = surface_from_config(cfg, 0)
    p = AsperityParams.from_config(cfg)
    pl = place_patch(hist, s, 0.01, (0.0, 0.15), None, True)
    res = drive_cells(pl, tile_relation(s, 0.01, p, 0.15), fn, u, p, [0, 1])
    assert pl.n == 450 and np.all(pl.x < 0.0)
    assert np.any(res.state[0] > 0) and np.all(res.state[1] == 0)
    assert np.all(res.totals[1] == 0.0)


def test_a_step_slip_field_slides_only_the_slipping_nodes_tributary_asperities():
    """Uniform fn = 0.15 MPa; at step 1 the nodes with x >= 0.1 mm slip by u_x = 0.01 mm (many
    slip distances c/k = τ π sqrt(β δ) / (8 G*)) and those with x <= 0 stay put.  The FE's
    nodal quadrature gives the friction force τ ΣA_i over the slipping nodes' tributary areas
    (here the asperities with x > 0.05 mm, half-way to the stick node); every other asperity
    sticks with q = 0.  Bilinear interpolation of Δu across the face 0 < x < 0.1 would slide
    the asperities with 0 < x < 0.05 too (measured +46 % friction here: the bias of the quick
    scene's stick/slip transient)."""
    xs, ys = np.linspace(-0.6, 0.6, 13), np.linspace(0.0, 0.6, 7)
    nodes, _, cn = grid_mesh(xs, ys)
    fn = np.full((2, cn.size), 0.15)
    u = np.zeros(fn.shape + (2,))
    u[1, :, 0] = np.where(nodes[cn, 0] > 0.05, 0.01, 0.0)
    hist = hist_of(xs, ys, fn, u)
    cfg = resolve(SCENE)
    s = surface_from_config(cfg, 0)
    p = AsperityParams.from_config(cfg)
    tile = tile_relation(s, 0.01, p, 0.15)
    pl = place_patch(hist, s, 0.01, (0.0, 0.3), None, True)
    res = drive_cells(pl, tile, fn, u, p, [0, 1], exact=True)
    dl = np.maximum(pl.z - tile.exact(0.15), 0.0)
    slip = pl.x > 0.05
    expected = p.tau * np.pi * np.sum(pl.beta[slip] * dl[slip])
    assert 0 < expected and abs(res.totals[1, 0] / expected - 1) <= 1e-12
    assert np.all(res.state[0] == (dl > 0))
    on = dl > 0
    assert np.all(res.state[1][~slip & on] == 1) and np.all(res.state[1][slip & on] == 2)
    assert res.totals[1, 1] == 0.0


def test_zone_on_an_fem_artifact_without_hex_cells_is_refused_naming_the_key(tmp_path):
    """No mesh/cells, no contact faces: exit 2, one line naming localize.mode, nothing written."""
    from conftest import synthetic_fem

    fem = synthetic_fem(tmp_path / "fem.h5", np.full((3, 2), 0.1), np.zeros((3, 2, 2)),
                        cfg=resolve(SCENE))
    cfgp = _patch_cfg(tmp_path, "zone")
    cfgp.write_text(yaml.safe_dump(dict(SCENE, localize={"points": {"c": [0.0, 0.0]},
                                                         "mode": "zone"})))
    out = tmp_path / "loc.h5"
    r = CliRunner().invoke(main, ["localize", str(cfgp), "--fem", str(fem), "-o", str(out), "-q"])
    assert r.exit_code == 2 and not out.exists()
    assert "localize.mode" in r.stderr and "contact faces" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.fixture(scope="module")
def quick_fem(tmp_path_factory):
    """nft -> fit -> fem on configs/quick.yaml (the real FE run of `make demo`)."""
    d = tmp_path_factory.mktemp("quickfem")
    r = CliRunner()
    for args in (["nft", str(QUICK), "-o", str(d / "nft.h5"), "-q"],
                 ["fit", str(QUICK), "--nft", str(d / "nft.h5"), "-o", str(d / "fit.h5"), "-q"],
                 ["fem", str(QUICK), "--fit", str(d / "fit.h5"), "-o", str(d / "fem.h5"), "-q"]):
        res = r.invoke(main, args)
        assert res.exit_code == 0, (args[0], res.output, res.stderr)
    return d


def _zone_run(d, cell, name):
    out = d / f"{name}.h5"
    run_stage("localize", QUICK, out, sets=["localize.mode=zone", f"localize.cell={cell}"],
              upstream={"fem": d / "fem.h5", "nft": d / "nft.h5"}, bars=QUIET)
    with h5py.File(out) as f:
        return f["zone/force_meso"][()], f["zone/force_fem"][()], f["zone/map_times"][()]


def test_the_quick_scene_zone_force_matches_the_fe_force_at_a_b_c(quick_fem):
    """Full-body forces at A, B, C: normal within 0.5 % of the FE's (measured 0.06 %), friction
    within 6 % and, stricter, 4 % of the largest FE friction force (measured -0.32 %,
    +3.04 %, +2.17 % at A, B, C: the law's meso-macro closure, 1.3-1.4 % in the per-node
    sum, plus the resolved fn gradient; bilinear slip increments across the stick/slip faces
    gave -1.8 %, +7.7 %, +2.2 %).  That floor does not move with the cell size; the cell
    error itself shrinks: the friction force's distance to the one-asperity-per-cell limit
    (h = 0.01 mm) falls from h = 0.3 to 0.05 mm (measured 0.77 % -> 0.077 % of max F_x), and
    the normal force stays within 0.2 % of that limit (finite-population scatter, no cell
    bias)."""
    fm, ff, mt = _zone_run(quick_fem, 0.1, "zone")
    assert fm.shape == ff.shape == (3, 3) and mt.shape == (3,)
    assert np.all(np.abs(fm[:, 2] / ff[:, 2] - 1) <= 5e-3)
    fx = np.abs(ff[:, 0]).max()
    assert np.all(np.abs(fm[:, 0] - ff[:, 0]) <= 0.06 * fx)
    assert np.all(np.abs(fm[:, 0] - ff[:, 0]) <= 0.04 * fx)
    lim, _, _ = _zone_run(quick_fem, 0.01, "zone_limit")
    dist = {}
    for h in (0.3, 0.05):
        f, _, _ = _zone_run(quick_fem, h, f"zone_{h}")
        dist[h] = np.abs(f[:, 0] - lim[:, 0]).max() / fx
        assert np.all(np.abs(f[:, 2] / lim[:, 2] - 1) <= 2e-3), h
    assert dist[0.05] < 0.5 * dist[0.3] and dist[0.3] < 1e-2, dist


def test_the_quick_scene_zone_friction_follows_the_per_node_sum_over_the_whole_history(
        quick_fem):
    """The zone against the point localization of every contact node, summed with the FE's
    tributary areas (× 2 for the half model), ``F_x,nodes(t) = 2 Σ_a A_a ft_x,a(t)``: the
    same FE history under the FE's own nodal quadrature.  They differ only by the resolved
    gradient of fn within the tributary areas: measured max_t |ΔF_x| = 2.0 % of max F_x
    (at the stick/slip transient; 0.8 % in steady sliding); bilinear slip increments across
    the stick/slip faces gave 7.0 % and F_x(A) = -1.5 % (pressing, where by symmetry
    F_x ≈ 0: measured 0.02 %).  Asserted: 3 % over the whole history, 0.5 % at A, and the
    normal force within 0.5 % of the FE's at every loaded step."""
    out = quick_fem / "zone_nodes.h5"
    run_stage("localize", QUICK, out, sets=["localize.mode=zone", "localize.all_nodes=true"],
              upstream={"fem": quick_fem / "fem.h5", "nft": quick_fem / "nft.h5"}, bars=QUIET)
    with h5py.File(out) as f, h5py.File(quick_fem / "fem.h5") as e:
        fz = f["zone/force_meso_history"][()]
        ffe = f["zone/force_fem_history"][()]
        iA = int(f["zone/map_steps"][0])
        cand = f["field/candidates"][()]
        nodes = 2.0 * f["field/ft_meso"][()][:, :, 0] @ e["mesh/contact_area"][()][cand]
    scale = np.abs(nodes).max()
    assert np.abs(fz[:, 0] - nodes).max() <= 0.03 * scale
    assert abs(fz[iA, 0]) <= 5e-3 * scale
    loaded = ffe[:, 2] > 1e-3 * ffe[:, 2].max()
    assert np.all(np.abs(fz[loaded, 2] / ffe[loaded, 2] - 1) <= 5e-3)


def test_asperities_placed_at_the_contact_nodes_reproduce_each_nodes_point_localization(
        quick_fem):
    """The whole tile (900 asperities) at every touching node of the quick FE run, weight 1 on
    that node, one cell per node: with the exact separation, each cell's ``Σq / L²`` equals
    the point localization :func:`drive_node` of its node at every step (to 1e-12 of max |ft|):
    the zone drive adds nothing but the positions."""
    from meso_macro.artifacts import artifact_config
    from meso_macro.localization.cells import Placement
    from meso_macro.localization.faces import Interpolant
    from meso_macro.localization.history import drive_node

    with h5py.File(quick_fem / "fem.h5") as f:
        fn, u = f["contact/fn"][()], f["contact/u"][()]
    with h5py.File(quick_fem / "nft.h5") as f:
        cfg = artifact_config(f)
    s = surface_from_config(cfg, 0)
    p = AsperityParams.from_config(cfg)
    touch = np.flatnonzero((fn > 0).any(axis=0))
    N, nt, T = s.z.size, touch.size, fn.shape[0]
    z = np.tile(s.z, nt)
    w = np.zeros((z.size, 4))
    w[:, 0] = 1.0
    ip = Interpolant(w, np.repeat(touch, N)[:, None] * np.ones((1, 4), np.int64),
                     np.ones(z.size))
    pl = Placement(np.zeros(z.size), np.zeros(z.size), z, np.full(z.size, 0.01),
                   np.arange(nt + 1) * N, np.c_[np.arange(nt), np.zeros(nt, np.int64)],
                   np.zeros(2), s.side, s.area / N, ip)
    steps = np.arange(T)
    res = drive_cells(pl, tile_relation(s, 0.01, p, fn.max()), fn, u, p, steps, exact=True)
    cell_ft = res.cells[..., :2] / s.area                          # (T, nt, 2)
    point_ft = np.stack([drive_node(s, p, fn[:, j], u[:, j], steps)[0] for j in touch], 1)
    assert np.abs(point_ft).max() > 0.05
    assert np.abs(cell_ft - point_ft).max() <= 1e-12 * np.abs(point_ft).max()


def test_zone_and_patch_write_their_datasets_and_figures(quick_fem, tmp_path):
    """Fixed names zone/map_times (M,), force_meso (M, 3), force_fem (M, 3); maps under zone/;
    mmc plot draws the zone and patch figures."""
    d = quick_fem
    for mode in ("zone", "patch"):
        out = tmp_path / f"loc_{mode}.h5"
        run_stage("localize", QUICK, out, sets=[f"localize.mode={mode}",
                                                "localize.map_time=5.0"],
                  upstream={"fem": d / "fem.h5", "nft": d / "nft.h5"}, bars=QUIET)
        r = CliRunner().invoke(main, ["plot", str(out), "-d", str(tmp_path / "fig")])
        assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "loc_zone.h5") as f:
        g = f["zone"]
        M = g["map_times"].shape[0]
        assert M == 4 and g["force_meso"].shape == (M, 3) and g["force_fem"].shape == (M, 3)
        assert g["sr_map"].shape[0] == M and g["state"].shape == (M, g["x"].shape[0])
        assert g.attrs["n_asperities"] > 10 ** 5
        assert "points/center/ft_meso" in f and f["time"].shape[0] < g["x"].shape[0]
    with h5py.File(tmp_path / "loc_patch.h5") as f:
        assert set(f["patch"]) == {"center", "edge"}
    names = {p.name for p in (tmp_path / "fig").glob("*.png")}
    for n in ("loc_zone_zone_real_contact.png", "loc_zone_zone_force.png",
              "loc_zone_zone_maps.png", "loc_zone_zone_profiles.png",
              "loc_patch_patch_center_maps.png", "loc_patch_patch_vs_point.png"):
        assert n in names, n


def test_patch_friction_converges_as_the_cell_shrinks_on_the_quick_fe_run(quick_fem):
    """Patch at the quick scene's node (0.97, 0) (the contact edge region, where fn has its
    largest gradient) against one asperity per cell (h = 0.01 mm): the largest |Δft_x(t)| /
    max |ft_x| is small at every h and falls from the coarsest to the finest cells — measured
    0.121 %, 0.057 %, 0.061 %, 0.012 % at h = 0.3, 0.1, 0.075, 0.02 mm.  With the slip
    increments of the tributary nodes the cell error is no longer systematic: between 0.3 and
    0.02 mm it scatters at the 0.1 % level of the 900 asperities' contact thresholds
    (0.134 % at 0.15, 0.024 % at 0.06, 0.084 % at 0.05 mm), so it is bounded at every h and
    its trend over the whole range is asserted (observed order 0.85 from 0.3 to 0.02 mm);
    the bilinear slip increments measured 0.81 %, 0.16 %, 0.084 % at 0.3, 0.1, 0.075 mm
    (docs/accuracy.md: the order at (ii) on the paper scene)."""
    from meso_macro.artifacts import artifact_config
    from meso_macro.localization.history import nearest_node

    with h5py.File(quick_fem / "fem.h5") as f:
        h = {k: f[f"mesh/{k}"][()] for k in ("nodes", "cells", "contact_nodes")}
        h.update(fn=f["contact/fn"][()], u=f["contact/u"][()])
        cfg = artifact_config(f)
    s = surface_from_config(cfg, 0)
    p = AsperityParams.from_config(cfg)
    tile = tile_relation(s, 0.01, p, h["fn"].max())
    j, _ = nearest_node(h, (1.0, 0.0), "x")
    centre = h["nodes"][h["contact_nodes"][j], :2]

    def ft(cell):
        pl = place_patch(h, s, 0.01, centre, cell, True)
        return drive_cells(pl, tile, h["fn"], h["u"], p, [], exact=True).totals[:, 0]

    ref = ft(0.01)
    hs = np.array([0.3, 0.1, 0.075, 0.02])
    err = np.array([np.abs(ft(c) - ref).max() for c in hs]) / np.abs(ref).max()
    assert np.all(err < 2e-3) and err[-1] < 2e-4 and err[-1] < 0.25 * err[0], err
    assert np.log(err[0] / err[-1]) / np.log(hs[0] / hs[-1]) >= 0.6, err
