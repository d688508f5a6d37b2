"""Meshes: the gmsh hemisphere (convention, node sets, quality, areas) and structured boxes."""
import numpy as np
import pytest

from meso_macro.errors import NumericalError
from meso_macro.fem import hex8
from meso_macro.fem.mesh import Mesh, box_mesh, hemisphere_mesh, orient_cells, scaled_jacobians

R = 11.0


@pytest.fixture(scope="module")
def half():
    return hemisphere_mesh(R, 0.5, 2.5, 3.0, half=True)


@pytest.fixture(scope="module")
def full():
    return hemisphere_mesh(R, 0.5, 2.5, 3.0, half=False)


@pytest.mark.parametrize("which", ["half", "full"])
def test_hemisphere_follows_the_fixed_geometry_convention(which, request):
    """Pole at the origin (a node there), centre (0, 0, R), top face z = R, body below it,
    y >= 0 for the half model."""
    mesh = request.getfixturevalue(which)
    x = mesh.nodes
    assert np.min(np.linalg.norm(x, axis=1)) == pytest.approx(0.0, abs=1e-12)
    assert x[:, 2].min() == pytest.approx(0.0, abs=1e-12)
    assert x[:, 2].max() == pytest.approx(R, abs=1e-12)
    assert np.all(np.linalg.norm(x - [0, 0, R], axis=1) <= R * (1 + 1e-12))
    if which == "half":
        assert x[:, 1].min() == pytest.approx(0.0, abs=1e-12)
    else:
        assert x[:, 1].min() == pytest.approx(-R, rel=1e-3)
        assert mesh.symmetry.size == 0


@pytest.mark.parametrize("which", ["half", "full"])
def test_hemisphere_is_all_valid_hex8_compactly_numbered(which, request):
    """int64 (m, 8) cells, every node used, no inverted element (worst scaled Jacobian > 0),
    and the reported counts match the arrays."""
    mesh = request.getfixturevalue(which)
    assert isinstance(mesh, Mesh)
    assert mesh.cells.dtype == np.int64 and mesh.cells.shape[1] == 8
    assert mesh.nodes.dtype == np.float64 and mesh.nodes.shape[1] == 3
    assert np.array_equal(np.unique(mesh.cells), np.arange(mesh.n_nodes))
    sj = scaled_jacobians(mesh.nodes, mesh.cells).min(axis=1)
    q = mesh.quality
    assert (q.n_nodes, q.n_cells) == (mesh.n_nodes, mesh.n_cells)
    assert q.min_scaled_jacobian == pytest.approx(sj.min()) and q.min_scaled_jacobian > 0.0
    assert 0.0 < q.min_scaled_jacobian <= q.mean_scaled_jacobian <= 1.0
    assert q.mesh_time > 0.0


@pytest.mark.parametrize("which", ["half", "full"])
def test_node_sets_are_the_nodes_on_their_faces(which, request):
    """surface = the nodes on the sphere |x - c| = R (to 1e-9 R), top = those on z = R,
    symmetry = those on y = 0 (half model); surface quads use only surface nodes and point
    outward."""
    mesh = request.getfixturevalue(which)
    x = mesh.nodes
    dist = np.linalg.norm(x - [0, 0, R], axis=1)
    assert np.array_equal(mesh.surface, np.flatnonzero(np.abs(dist - R) <= 1e-9 * R))
    assert np.array_equal(mesh.top, np.flatnonzero(x[:, 2] == R))
    if which == "half":
        assert np.array_equal(mesh.symmetry, np.flatnonzero(x[:, 1] == 0.0))
    assert np.array_equal(np.unique(mesh.surface_quads), mesh.surface)
    q = x[mesh.surface_quads]
    normal = np.cross(q[:, 1] - q[:, 0], q[:, 3] - q[:, 0])
    assert np.all(np.einsum("fk,fk->f", normal, q.mean(axis=1) - [0, 0, R]) > 0.0)


def test_refinement_gives_about_h_contact_near_the_pole_and_coarser_far_away(half):
    """Mean hex edge within r_refine of the pole is h_contact within a factor of 1.5
    (subdivided tetrahedra have edges of several lengths), and far larger near the top."""
    x, c = half.nodes, half.cells
    pairs = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4],
                      [0, 4], [1, 5], [2, 6], [3, 7]])
    edge = np.linalg.norm(x[c[:, pairs[:, 0]]] - x[c[:, pairs[:, 1]]], axis=-1).mean(axis=1)
    d = np.linalg.norm(x[c].mean(axis=1), axis=1)
    assert 0.5 / 1.5 < edge[d < 2.0].mean() < 0.5 * 1.5
    assert edge[d > 8.0].mean() > 2.0 * edge[d < 2.0].mean()


def test_peer_scene_mesh_has_13127_nodes_and_its_requested_edge_lengths():
    """Half hemisphere R = 11, hex edge 0.2 mm within 3 mm of the pole growing to 1.5 mm (the
    peer codes' size): the mesh is deterministic, 13,127 nodes and 10,852 hexahedra with
    gmsh 4.15 (within 2 % with another gmsh), all valid; the mean hex edge of the cells within
    2.5 mm of the pole is within [0.5, 1] h_contact (subdivision into hexahedra halves the
    seed edges), no cell's mean edge exceeds 1.2 h_far, and the cells beyond 8 mm have a mean
    edge above 0.5 h_far."""
    import gmsh

    mesh = hemisphere_mesh(R, 0.2, 3.0, 1.5)
    if gmsh.__version__.startswith("4.15."):
        assert (mesh.n_nodes, mesh.n_cells) == (13_127, 10_852)
    assert abs(mesh.n_nodes - 13_127) <= 0.02 * 13_127
    assert abs(mesh.n_cells - 10_852) <= 0.02 * 10_852
    assert mesh.quality.min_scaled_jacobian > 0.0
    x, c = mesh.nodes, mesh.cells
    pairs = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4],
                      [0, 4], [1, 5], [2, 6], [3, 7]])
    edges = np.linalg.norm(x[c[:, pairs[:, 0]]] - x[c[:, pairs[:, 1]]], axis=-1)
    mean = edges.mean(axis=1)
    d = np.linalg.norm(x[c].mean(axis=1), axis=1)
    assert 0.5 * 0.2 <= mean[d < 2.5].mean() <= 0.2
    assert mean.max() <= 1.2 * 1.5
    assert mean[d > 8.0].mean() > 0.5 * 1.5


def test_gmsh_is_quiet(capfd):
    """quiet=True prints nothing."""
    hemisphere_mesh(R, 2.0, 0.0, 3.0)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_an_open_gmsh_session_is_reused_and_left_open():
    """Meshing inside a caller's gmsh session leaves it initialised, with its model current
    and its options unchanged."""
    import gmsh

    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("caller")
        before = gmsh.option.getNumber("Mesh.SubdivisionAlgorithm")
        mesh = hemisphere_mesh(R, 2.0, 0.0, 3.0)
        assert mesh.n_cells > 0
        assert gmsh.isInitialized() and gmsh.model.getCurrent() == "caller"
        assert gmsh.option.getNumber("Mesh.SubdivisionAlgorithm") == before
    finally:
        gmsh.finalize()


def _areas(mesh):
    a = hex8.surface_tributary_areas(mesh.nodes, mesh.surface_quads, mesh.surface)
    ap = hex8.surface_tributary_areas(mesh.nodes, mesh.surface_quads, mesh.surface,
                                      projected=True)
    return a.sum(), ap.sum()


@pytest.mark.parametrize("half_model", [True, False])
def test_tributary_areas_sum_to_the_hemisphere_area_with_second_order_error(half_model):
    """Summed over the curved surface, the true areas tend to 2 pi R^2 (half: pi R^2) and the
    projected ones to pi R^2 (half: pi R^2 / 2), with errors below 1.5 % at h = 3 mm that
    fall with the square of the element size (observed order 1.6 to 2.4 for h 3 -> 1.5)."""
    f = 0.5 if half_model else 1.0
    errs = []
    for h in (3.0, 1.5):
        a, ap = _areas(hemisphere_mesh(R, h, 0.0, h, half=half_model))
        errs.append((abs(a / (2 * np.pi * R**2 * f) - 1), abs(ap / (np.pi * R**2 * f) - 1)))
    errs = np.array(errs)
    assert np.all(errs[0] < 0.015)
    order = np.log2(errs[0] / errs[1])
    assert np.all((1.6 < order) & (order < 2.4))


def test_invalid_sizes_are_value_errors():
    with pytest.raises(ValueError):
        hemisphere_mesh(R, 0.0, 1.0, 1.0)
    with pytest.raises(ValueError):
        hemisphere_mesh(R, 2.0, 1.0, 1.0)


# ---------------------------------------------------------------- boxes and orientation
def test_box_mesh_counts_sets_and_distortion():
    """(nx+1)(ny+1)(nz+1) nodes, nx ny nz cells, face node sets, distorted but valid."""
    mesh = box_mesh(4, 3, 2, 2.0, 1.5, 1.0, distort=0.3, seed=5)
    assert (mesh.n_nodes, mesh.n_cells) == (60, 24)
    assert mesh.top.size == 20 and mesh.surface.size == 20 and mesh.symmetry.size == 15
    assert np.all(mesh.nodes[mesh.top, 2] == 1.0) and np.all(mesh.nodes[mesh.surface, 2] == 0.0)
    assert 0.0 < mesh.quality.min_scaled_jacobian < 0.9
    regular = box_mesh(4, 3, 2, 2.0, 1.5, 1.0)
    assert regular.quality.min_scaled_jacobian == pytest.approx(1.0)


def test_left_handed_cells_are_renumbered_and_mixed_ones_refused():
    """A mirrored cell (negative Jacobian at every corner) is fixed by renumbering; a cell
    with one corner pushed through its opposite face raises NumericalError."""
    mesh = box_mesh(1, 1, 1, 1.0, 1.0, 1.0)
    mirrored = mesh.cells[:, [0, 3, 2, 1, 4, 7, 6, 5]]
    assert np.all(scaled_jacobians(mesh.nodes, mirrored) < 0)
    fixed, sj = orient_cells(mesh.nodes, mirrored)
    assert sj.min() == pytest.approx(1.0)
    bent = mesh.nodes.copy()
    bent[mesh.cells[0, 6]] = [0.2, 0.2, -0.5]
    with pytest.raises(NumericalError):
        orient_cells(bent, mesh.cells)
