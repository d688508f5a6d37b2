"""The 8-node hexahedron: patch test, locking, rigid-body modes, symmetry, tributary areas."""
import numpy as np
import pytest
import scipy.sparse as sp

from meso_macro.errors import NumericalError
from meso_macro.fem import dirichlet, hex8, linalg
from meso_macro.fem.mesh import box_mesh, hemisphere_mesh

E = 1.5


def _linear_field(nodes):
    """u = A x + c with a general (non-symmetric) A: strain sym(A), plus a rigid rotation."""
    A = np.array([[1.0, 0.3, -0.2], [0.1, -0.5, 0.4], [0.25, -0.15, 0.7]]) * 1e-2
    c = np.array([0.01, -0.02, 0.03])
    return nodes @ A.T + c, 0.5 * (A + A.T)


def _boundary_nodes(mesh):
    lo, hi = mesh.nodes.min(axis=0), mesh.nodes.max(axis=0)
    on = np.any(np.isclose(mesh.nodes, lo) | np.isclose(mesh.nodes, hi), axis=1)
    return np.flatnonzero(on)


def _patch_solution(mesh, boundary, nu, formulation):
    """Solve with the linear field imposed on ``boundary``; return (u, exact u, exact strain)."""
    exact, eps = _linear_field(mesh.nodes)
    K = hex8.stiffness(mesh.nodes, mesh.cells, E, nu, formulation)
    dofs = dirichlet.node_dofs(boundary)
    red = dirichlet.reduce_dirichlet(K, dofs, exact[boundary].ravel())
    u = red.expand(linalg.factorize(red.K_ff).solve(red.lift)).reshape(-1, 3)
    return u, exact, eps


def _voigt(t):
    return np.array([t[0, 0], t[1, 1], t[2, 2], t[0, 1], t[1, 2], t[0, 2]])


@pytest.mark.parametrize("formulation", ["bbar", "full"])
@pytest.mark.parametrize("nu", [0.3, 0.4999])
def test_patch_test_reproduces_a_linear_displacement_field_on_a_distorted_box(formulation, nu):
    """Patch test: with u = A x + c on the boundary of a distorted mesh, the interior nodes
    take the same linear field and every Gauss point the uniform strain sym(A) and stress
    lam tr(eps) I + 2 mu eps, to 1e-10 relative."""
    mesh = box_mesh(4, 3, 3, 2.0, 1.5, 1.0, distort=0.3, seed=3)
    assert mesh.quality.min_scaled_jacobian < 0.8          # really distorted
    u, exact, eps = _patch_solution(mesh, _boundary_nodes(mesh), nu, formulation)
    assert np.abs(u - exact).max() <= 1e-10 * np.abs(exact).max()
    strain = hex8.strains(mesh.nodes, mesh.cells, u, formulation)
    assert strain.shape == (mesh.n_cells, 8, 6)
    assert np.abs(strain - _voigt(eps)).max() <= 1e-10 * np.abs(eps).max()
    lam, mu, _ = hex8.lame(E, nu)
    sigma = lam * np.trace(eps) * np.eye(3) + 2 * mu * eps
    stress = hex8.stresses(mesh.nodes, mesh.cells, u, E, nu, formulation)
    assert np.abs(stress - _voigt(sigma)).max() <= 1e-9 * np.abs(sigma).max()


def test_patch_test_passes_on_the_gmsh_hemisphere_mesh_with_bbar():
    """The tet-subdivided hexahedra of the hemisphere mesh also reproduce a linear field
    (imposed on the whole outer boundary) to 1e-10 with B-bar at nu = 0.49."""
    mesh = hemisphere_mesh(11.0, 1.0, 2.0, 3.0)
    boundary = np.unique(np.concatenate([mesh.top, mesh.symmetry, mesh.surface]))
    u, exact, eps = _patch_solution(mesh, boundary, 0.49, "bbar")
    assert np.abs(u - exact).max() <= 1e-10 * np.abs(exact).max()
    strain = hex8.strains(mesh.nodes, mesh.cells, u, "bbar")
    assert np.abs(strain - _voigt(eps)).max() <= 1e-10 * np.abs(eps).max()


# ---------------------------------------------------------------- locking: Lamé cylinder
def _quarter_annulus(a, b, nr, nt):
    """Quarter of a thick-walled tube, one hexahedron thick in z. Returns nodes, cells and
    the quads of the inner face."""
    r = np.linspace(a, b, nr + 1)
    th = np.linspace(0.0, np.pi / 2, nt + 1)
    R, T, Z = np.meshgrid(r, th, [0.0, 0.25], indexing="ij")
    nodes = np.column_stack([(R * np.cos(T)).ravel(), (R * np.sin(T)).ravel(), Z.ravel()])
    idx = np.arange(nodes.shape[0]).reshape(nr + 1, nt + 1, 2)
    c = idx[:-1, :-1, 0].ravel()
    di, dj = (nt + 1) * 2, 2
    cells = np.column_stack([c, c + di, c + di + dj, c + dj,
                             c + 1, c + di + 1, c + di + dj + 1, c + dj + 1])
    inner = idx[0]
    quads = np.column_stack([inner[:-1, 0], inner[:-1, 1], inner[1:, 1], inner[1:, 0]])
    return nodes, cells, quads


def _pressure_forces(nodes, quads, p):
    """Consistent nodal forces of a pressure p on the faceted inner face (pushing outward)."""
    x = nodes[quads]
    shape, dxi, deta = hex8._quad_shape()
    normal = np.cross(np.einsum("qa,fai->fqi", dxi, x), np.einsum("qa,fai->fqi", deta, x))
    sign = np.sign(np.einsum("fi,fi->f", normal.mean(axis=1)[:, :2], x.mean(axis=1)[:, :2]))
    f = np.zeros_like(nodes)
    np.add.at(f, quads, p * sign[:, None, None] * np.einsum("qa,fqi->fai", shape, normal))
    return f.ravel()


def _lame_cylinder_error(nr, nt, nu, formulation, a=1.0, b=2.0, p=1e-3):
    """Relative error of the FE radial displacement of the bore of a plane-strain tube."""
    nodes, cells, quads = _quarter_annulus(a, b, nr, nt)
    K = hex8.stiffness(nodes, cells, E, nu, formulation)
    on_x0 = np.flatnonzero(np.abs(nodes[:, 0]) < 1e-12)
    on_y0 = np.flatnonzero(np.abs(nodes[:, 1]) < 1e-12)
    fixed = np.concatenate([dirichlet.node_dofs(np.arange(nodes.shape[0]), [2]),
                            dirichlet.node_dofs(on_x0, [0]), dirichlet.node_dofs(on_y0, [1])])
    red = dirichlet.reduce_dirichlet(K, fixed, 0.0)
    f = _pressure_forces(nodes, quads, p)
    u = red.expand(linalg.factorize(red.K_ff).solve(f[red.free] + red.lift)).reshape(-1, 3)
    r = np.hypot(nodes[:, 0], nodes[:, 1])
    bore = np.abs(r - a) < 1e-9
    u_r = np.hypot(u[bore, 0], u[bore, 1]).mean()
    exact = (1 + nu) * p * a**2 / (E * (b**2 - a**2)) * ((1 - 2 * nu) * a + b**2 / a)
    return abs(u_r / exact - 1.0)


def test_bbar_does_not_lock_at_nu_04999_while_full_integration_does():
    """Thick-walled tube (a = 1, b = 2) under internal pressure p in plane strain, Lamé:
    u_r(a) = (1 + nu) p a^2 / (E (b^2 - a^2)) [(1 - 2 nu) a + b^2 / a].
    At nu = 0.4999 on an 8 x 16 mesh B-bar is within 2 % while full integration is more
    than 20 % too stiff (it is about 80 % off)."""
    assert _lame_cylinder_error(8, 16, 0.4999, "bbar") < 0.02
    assert _lame_cylinder_error(8, 16, 0.4999, "full") > 0.20


def test_both_formulations_agree_with_lame_for_a_compressible_material():
    """At nu = 0.3 full integration does not lock: both within 2 % of Lamé on 8 x 16."""
    assert _lame_cylinder_error(8, 16, 0.3, "full") < 0.02
    assert _lame_cylinder_error(8, 16, 0.3, "bbar") < 0.02


def test_bbar_error_converges_at_second_order_for_nu_04999():
    """Halving the element size divides the B-bar bore-displacement error by about 4
    (observed order between 1.7 and 2.3)."""
    e1 = _lame_cylinder_error(4, 8, 0.4999, "bbar")
    e2 = _lame_cylinder_error(8, 16, 0.4999, "bbar")
    order = np.log2(e1 / e2)
    assert 1.7 < order < 2.3


# ---------------------------------------------------------------- algebraic properties
def _rigid_modes(nodes):
    """Six rigid-body displacement fields, shape (3 n, 6)."""
    n = nodes.shape[0]
    modes = np.zeros((n, 3, 6))
    for i in range(3):
        modes[:, i, i] = 1.0
    x = nodes - nodes.mean(axis=0)
    for k, w in enumerate(np.eye(3)):
        modes[:, :, 3 + k] = np.cross(w, x)
    return modes.reshape(3 * n, 6)


@pytest.mark.parametrize("formulation", ["bbar", "full"])
def test_stiffness_is_exactly_symmetric(formulation):
    """K equals its transpose entry by entry (not just to round-off)."""
    mesh = box_mesh(3, 3, 2, 1.0, 1.0, 1.0, distort=0.3, seed=1)
    K = hex8.stiffness(mesh.nodes, mesh.cells, E, 0.49, formulation)
    assert K.shape == (3 * mesh.n_nodes,) * 2
    assert abs(K - K.T).max() == 0.0


@pytest.mark.parametrize("formulation", ["bbar", "full"])
def test_free_body_has_exactly_six_zero_energy_modes(formulation):
    """A free distorted body has six zero eigenvalues (the rigid motions) and the seventh is
    clearly positive; rigid translations and rotations store no energy."""
    mesh = box_mesh(2, 2, 2, 1.0, 1.2, 0.8, distort=0.25, seed=2)
    K = hex8.stiffness(mesh.nodes, mesh.cells, E, 0.49, formulation).toarray()
    w = np.linalg.eigvalsh(K)
    assert np.all(np.abs(w[:6]) < 1e-12 * w[-1])
    assert w[6] > 1e-6 * w[-1]
    modes = _rigid_modes(mesh.nodes)
    energy = np.einsum("ik,ij,jk->k", modes, K, modes)
    assert np.all(np.abs(energy) < 1e-12 * w[-1] * np.einsum("ik,ik->k", modes, modes))


def test_assembly_in_chunks_equals_assembly_in_one_piece():
    """The chunked assembly gives the same matrix as a single chunk."""
    mesh = box_mesh(3, 2, 2, 1.0, 1.0, 1.0, distort=0.2)
    K1 = hex8.stiffness(mesh.nodes, mesh.cells, E, 0.45)
    K2 = hex8.stiffness(mesh.nodes, mesh.cells, E, 0.45, chunk=5)
    assert abs(K1 - K2).max() <= 1e-14 * abs(K1).max()


def test_inverted_element_is_refused():
    """A cell with a negative Jacobian determinant raises NumericalError."""
    mesh = box_mesh(1, 1, 1, 1.0, 1.0, 1.0)
    cells = mesh.cells[:, [0, 3, 2, 1, 4, 7, 6, 5]]
    with pytest.raises(NumericalError):
        hex8.stiffness(mesh.nodes, cells, E, 0.3)


def test_unknown_formulation_and_bad_material_are_value_errors():
    mesh = box_mesh(1, 1, 1, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError):
        hex8.stiffness(mesh.nodes, mesh.cells, E, 0.3, "reduced")
    with pytest.raises(ValueError):
        hex8.stiffness(mesh.nodes, mesh.cells, E, 0.5)


# ---------------------------------------------------------------- tributary areas
def test_tributary_areas_of_a_flat_grid_are_the_nodal_shares():
    """On a uniform flat grid of cell area h^2 an interior node gets h^2, an edge node h^2/2,
    a corner h^2/4; true and projected areas coincide and sum to lx * ly."""
    mesh = box_mesh(4, 2, 1, 2.0, 1.0, 1.0)
    h2 = 0.25
    a = hex8.surface_tributary_areas(mesh.nodes, mesh.surface_quads, mesh.surface)
    ap = hex8.surface_tributary_areas(mesh.nodes, mesh.surface_quads, mesh.surface,
                                      projected=True)
    x, y = mesh.nodes[mesh.surface, 0], mesh.nodes[mesh.surface, 1]
    edges = sum(np.isclose(v, e).astype(int) for v, e in ((x, 0), (x, 2), (y, 0), (y, 1)))
    np.testing.assert_allclose(a, h2 / 2.0**edges, rtol=1e-14)
    np.testing.assert_allclose(ap, a, rtol=1e-14)
    assert a.sum() == pytest.approx(2.0, rel=1e-14)


def test_projected_area_of_a_tilted_plane_is_the_true_area_times_the_cosine():
    """Rotating the flat grid by 30 degrees about x scales the projected areas by cos 30."""
    mesh = box_mesh(3, 3, 1, 1.0, 1.0, 1.0)
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    nodes = mesh.nodes @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]]).T
    a = hex8.surface_tributary_areas(nodes, mesh.surface_quads, mesh.surface)
    ap = hex8.surface_tributary_areas(nodes, mesh.surface_quads, mesh.surface, projected=True)
    np.testing.assert_allclose(ap, c * a, rtol=1e-13)
    assert a.sum() == pytest.approx(1.0, rel=1e-14)


def test_nodes_on_no_quad_get_zero_area():
    mesh = box_mesh(1, 1, 1, 1.0, 1.0, 1.0)
    top = mesh.top
    assert np.all(hex8.surface_tributary_areas(mesh.nodes, mesh.surface_quads, top) == 0.0)


@pytest.mark.parametrize("formulation", ["bbar", "full"])
def test_compiled_assembly_equals_the_numpy_reference(formulation):
    """The numba kernel + block assembly reproduces the einsum closed form (element_stiffness)
    assembled naively with scipy COO, to 1e-13 relative."""
    mesh = box_mesh(3, 2, 2, 1.0, 1.3, 0.7, distort=0.3, seed=4)
    ke = hex8.element_stiffness(mesh.nodes, mesh.cells, E, 0.49, formulation)
    dofs = (3 * mesh.cells[:, :, None] + np.arange(3)).reshape(-1, 24)
    rows = np.repeat(dofs, 24, axis=1).ravel()
    cols = np.tile(dofs, (1, 24)).ravel()
    n = 3 * mesh.n_nodes
    ref = sp.coo_matrix((ke.ravel(), (rows, cols)), shape=(n, n)).tocsr()
    K = hex8.stiffness(mesh.nodes, mesh.cells, E, 0.49, formulation)
    assert abs(K - ref).max() <= 1e-13 * abs(ref).max()
