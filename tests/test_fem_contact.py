"""Node-to-rigid-plane contact: kinematics, forces and the consistent tangent (fem/contact.py)."""

import numpy as np
import pytest

from meso_macro.fem.contact import (ContactSet, auto_contact_radius, candidate_set, evaluate,
                                    kinematics, tangent_matrix)
from meso_macro.fem.mesh import box_mesh, hemisphere_mesh
from meso_macro.friction.laws import make_law

LAWS = {
    "coulomb": make_law("coulomb", mu=0.5, alpha_n=200.0, alpha_t=150.0),
    "subloading": make_law("subloading", alpha_n=60.0, alpha_t=40.0, tau=0.4, b=6.0, r=400.0),
}


def _toy_set():
    """Five candidates: z slightly above the plate, areas, one node on the symmetry plane."""
    xyz = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.004], [0.1, 0.25, 0.003],
                    [-0.2, 0.2, 0.006], [0.5, 0.4, 0.03]])
    free = np.ones((5, 3), dtype=bool)
    free[1, 1] = False                                  # on y = 0 of a half model
    return ContactSet(nodes=np.arange(5), xyz=xyz, area=np.array([0.02, 0.01, 0.03, 0.025,
                      0.02]), free=free, radius=1.0, half=True)


def _state(law, cs, rng):
    """A loaded committed state: press and drag the nodes once."""
    a0 = np.column_stack([rng.uniform(-2e-3, 2e-3, (cs.n, 2)), np.full(cs.n, -0.01)])
    a0[~cs.free] = 0.0
    r = evaluate(law, cs, a0, 0.0, np.zeros((cs.n, 2)), law.initial_state(cs.n))
    return r.u, r.state


def test_kinematics_are_penetration_minus_z_plus_uz_and_plate_minus_node_displacement():
    """p = −(z + a_z), u = X e_x − (a_x, a_y)."""
    cs = _toy_set()
    a = np.arange(15, dtype=float).reshape(5, 3) * 1e-3
    p, u = kinematics(cs, a, 0.07)
    np.testing.assert_allclose(p, -(cs.xyz[:, 2] + a[:, 2]))
    np.testing.assert_allclose(u, np.column_stack([0.07 - a[:, 0], -a[:, 1]]))


def test_nodal_force_is_traction_times_area_and_pushes_the_body_off_the_plate():
    """F = A (ft_x, ft_y, fn) with fn = αn p ≥ 0 (+z), and the plate moving +x drags the node +x."""
    law = LAWS["coulomb"]
    cs = _toy_set()
    a = np.zeros((5, 3))
    a[:, 2] = -0.005                                    # the body moved down onto the plate
    r = evaluate(law, cs, a, 1e-4, np.zeros((5, 2)), law.initial_state(5))
    touching = r.p > 0
    np.testing.assert_allclose(r.fn[touching], 200.0 * r.p[touching])
    assert np.all(r.fn[~touching] == 0.0)
    np.testing.assert_allclose(r.force, cs.area[:, None] * np.column_stack([r.ft, r.fn]))
    assert np.all(r.force[touching, 2] > 0.0) and np.all(r.force[touching, 0] > 0.0)
    assert r.load[1, 1] == 0.0                          # no load on a non-DOF component


@pytest.mark.parametrize("kind", ["coulomb", "subloading"])
@pytest.mark.parametrize("drag", [2e-4, 3e-2], ids=["stick", "slip"])
def test_contact_tangent_matches_central_finite_differences(kind, drag):
    """∂load/∂a = −k, k = A C with ∂p/∂a_z = −1 and ∂u/∂(a_x, a_y) = −I, to 1e-6 (central FD)."""
    law = LAWS[kind]
    cs = _toy_set()
    rng = np.random.default_rng(3)
    u_n, state_n = _state(law, cs, rng)
    a = np.column_stack([rng.uniform(-1e-3, 1e-3, (cs.n, 2)), np.full(cs.n, -0.012)])
    a[~cs.free] = 0.0
    X = drag
    r = evaluate(law, cs, a, X, u_n, state_n)
    assert np.sum(r.fn > 0) >= 3
    eps = 1e-7
    fd = np.zeros((cs.n, 3, 3))
    for j in range(3):
        d = np.zeros((cs.n, 3))
        d[:, j] = eps
        lp = evaluate(law, cs, a + d, X, u_n, state_n, tangent=False).load
        lm = evaluate(law, cs, a - d, X, u_n, state_n, tangent=False).load
        fd[:, :, j] = (lp - lm) / (2 * eps)
    fd *= cs.free[:, None, :]                           # no perturbation of a non-DOF component
    scale = np.abs(r.k).max()
    np.testing.assert_allclose(-r.k, fd, atol=1e-6 * scale, rtol=0)
    if drag > 1e-2 and kind == "coulomb":               # sliding: the tangent is not symmetric
        assert np.abs(r.k - r.k.transpose(0, 2, 1)).max() > 1e-3 * scale


def test_open_candidates_carry_no_force_and_no_stiffness():
    """p ≤ 0 (node above the plate): F = 0, k = 0, the law's state reset to zero."""
    law = LAWS["subloading"]
    cs = _toy_set()
    state = np.tile([0.1, 0.0, 0.5], (5, 1))
    r = evaluate(law, cs, np.zeros((5, 3)) + [0, 0, 0.01], 0.1, np.zeros((5, 2)), state)
    assert np.all(r.force == 0.0) and np.all(r.k == 0.0) and np.all(r.state == 0.0)
    assert r.active().size == 0


def test_tangent_matrix_scatters_the_node_blocks_and_skips_non_dofs():
    """Pᵀ k P: block (i, i) at the candidate's DOFs; negative DOF numbers are left out."""
    k = np.arange(18, dtype=float).reshape(2, 3, 3) + 1.0
    dofs = np.array([[0, 1, 2], [6, -1, 7]])
    M = tangent_matrix(k, dofs, 9).toarray()
    np.testing.assert_array_equal(M[:3, :3], k[0])
    np.testing.assert_array_equal(M[np.ix_([6, 7], [6, 7])], k[1][np.ix_([0, 2], [0, 2])])
    assert M.sum() == k[0].sum() + k[1][np.ix_([0, 2], [0, 2])].sum()


def _shadow(nodes, quads):
    """Projected (x, y) area of each quad by the shoelace formula: a bilinear quad has straight
    edges, so its shadow on the plate is the planar quadrilateral of its projected corners."""
    x, y = nodes[quads, 0], nodes[quads, 1]
    return 0.5 * np.abs(np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1))


def test_candidates_of_the_half_hemisphere_cover_the_projected_disc():
    """R = 11, h_contact = 0.5, r_c = 2.

    Set: the candidates are exactly the curved-surface nodes with sqrt(x² + y²) ≤ r_c (none
    outside), all on the sphere |X − (0, 0, R)| = R and below the cap height R − sqrt(R² −
    r_c²).  Area, exact: the areas are ∫ φ |n_z| dA with φ = Σ_candidates N_i, the bilinear
    interpolant of the candidates' indicator (0 ≤ φ ≤ 1, 1 on a quad whose four corners are
    candidates), so their sum lies between the shadows of those quads and of the quads with at
    least one candidate corner.  Area vs the half disc: φ falls from 1 to 0 across the ring
    between the outermost candidate (r_max) and the nearest excluded node sharing a quad with
    one (r_out), so the sum is the half disc π ρ²/2 of a ρ in [r_max, r_out]; that ring is
    narrower than h_contact (here 1.96 to 2.09 mm: the sum, 6.42 mm², within 7 % of π r_c²/2
    either way)."""
    R, r_c, h = 11.0, 2.0, 0.5
    mesh = hemisphere_mesh(R, h, 2.5, 3.0)
    cs = candidate_set(mesh, r_c)
    surf = np.asarray(mesh.surface)
    r_surf = np.hypot(mesh.nodes[surf, 0], mesh.nodes[surf, 1])
    assert set(cs.nodes.tolist()) == set(surf[r_surf <= r_c].tolist())
    assert cs.nodes.size == np.unique(cs.nodes).size and np.all(np.diff(cs.r) >= 0)
    np.testing.assert_allclose(np.linalg.norm(cs.xyz - [0.0, 0.0, R], axis=1), R, rtol=1e-12)
    assert np.all(cs.xyz[:, 2] <= R - np.sqrt(R ** 2 - r_c ** 2) + 1e-12)

    quads = np.asarray(mesh.surface_quads)
    corner = np.isin(quads, cs.nodes)
    shadow = _shadow(mesh.nodes, quads)
    total = cs.area.sum()
    assert shadow[corner.all(axis=1)].sum() <= total <= shadow[corner.any(axis=1)].sum()

    r_max = float(cs.r.max())
    ring = np.setdiff1d(quads[corner.any(axis=1)], cs.nodes)
    r_out = float(np.hypot(mesh.nodes[ring, 0], mesh.nodes[ring, 1]).min())
    assert r_max <= r_c < r_out and r_out - r_max < h
    assert 0.5 * np.pi * r_max ** 2 <= total <= 0.5 * np.pi * r_out ** 2

    on_sym = np.isin(cs.nodes, mesh.symmetry)
    assert on_sym.any()
    np.testing.assert_array_equal(cs.free[:, 1], ~on_sym)
    F = np.ones((cs.n, 3))
    np.testing.assert_allclose(cs.body_force(F), [2 * cs.n, 0.0, 2 * cs.n])


def test_tributary_areas_of_a_flat_face_sum_to_its_area():
    """On the bottom face of a box (the plate plane) the projected areas add up to lx ly."""
    mesh = box_mesh(4, 3, 2, 2.0, 1.5, 1.0)
    cs = candidate_set(mesh, 10.0)
    assert cs.area.sum() == pytest.approx(3.0, rel=1e-12)


def test_default_candidate_radius_grows_with_the_hertz_radius():
    """r_c = min(0.9 R, 1.3 sqrt(R Δ) + 3 h)."""
    assert auto_contact_radius(11.0, 0.25, 0.2) == pytest.approx(1.3 * np.sqrt(2.75) + 0.6)
    assert auto_contact_radius(11.0, 0.0, 0.2) == pytest.approx(0.6)
    assert auto_contact_radius(11.0, 10.0, 0.2) == pytest.approx(9.9)
