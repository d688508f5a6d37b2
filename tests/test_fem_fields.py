"""Displacement fields of converged steps: the block back-solves against a direct sparse solve.

The scene is the coarse hemisphere (hex edge 0.5 mm at the pole, 1.8k nodes); the contact
loads are arbitrary (the fields are linear in them), so no Newton run is needed.
"""

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from meso_macro.fem.analysis import (FIELD_BLOCK_BYTES, build_model, displacement_fields,
                                     field_blocks)
from meso_macro.fem.hex8 import stiffness
from meso_macro.fem.dirichlet import reduce_dirichlet
from meso_macro.fem.mesh import hemisphere_mesh
from meso_macro.fem.solver import dof_map

E, NU = 1.5, 0.49


@pytest.fixture(scope="module")
def mesh():
    return hemisphere_mesh(11.0, 0.5, 2.5, 3.0)


def _history(model, n_steps=5, seed=0):
    """Random contact loads on the candidates' free components and random presses."""
    rng = np.random.default_rng(seed)
    free = dof_map(model.contact, model.free).reshape(-1) >= 0
    x = rng.standard_normal((n_steps, free.size)) * free
    x[0] = 0.0
    return {"time": np.arange(n_steps, dtype=float), "x": x,
            "press": np.r_[0.0, rng.uniform(0.05, 0.3, n_steps - 1)]}


def _direct(mesh, model, hist):
    """``u`` (T, n, 3) from a direct sparse solve of ``K_ff u_f = press l + Pᵀ f`` with
    ``u = press (0, 0, −1)`` on the top face (and ``u_y = 0`` on the symmetry plane)."""
    red = reduce_dirichlet(stiffness(mesh.nodes, mesh.cells, E, NU, "bbar"), *model.lift_dofs)
    lu = spla.splu(red.K_ff.tocsc())
    dofs = dof_map(model.contact, red.free).reshape(-1)
    comp = np.flatnonzero(dofs >= 0)
    out = []
    for f, press in zip(hist["x"], hist["press"]):
        b = press * red.lift
        b[dofs[comp]] += f[comp]
        u = np.zeros(3 * mesh.n_nodes)
        u[red.free] = lu.solve(b)
        u[red.fixed] = press * red.values
        out.append(u.reshape(-1, 3))
    return np.array(out)


@pytest.mark.parametrize("backend", ["cholmod", "splu"])
def test_block_back_solved_fields_equal_a_direct_sparse_solve(mesh, backend):
    """u_f = press w + K⁻¹ Pᵀ f (the CHOLMOD factor's rows in its own order, the candidates
    last; or the identity order of splu) equals the direct solve of
    K_ff u_f = press l + Pᵀ f to 1e-10 of the largest displacement, in blocks of 2 steps and
    in one block alike; the unloaded step 0 is exactly zero.  With CHOLMOD the right-hand
    sides on the trailing candidate rows skip the forward solve of the interior (one dense
    triangular solve with the last supernode, then ``Lᵀ x = z``)."""
    model = build_model(mesh, E, NU, 3.0, backend=backend)
    hist = _history(model)
    ref = _direct(mesh, model, hist)
    for block in (2, None):
        got = np.concatenate([u for _, u in displacement_fields(model, hist, block=block)])
        assert np.max(np.abs(got - ref)) <= 1e-10 * np.max(np.abs(ref))
        assert not got[0].any()
    assert model.solver.stats.solves >= 2 * hist["time"].size
    if backend == "cholmod":
        assert model.solver.factor.half_solves == 2 * hist["time"].size


def test_fields_blocks_fit_the_byte_budget_and_are_as_few_as_possible():
    """Steps per block: block · 8 nf ≤ FIELD_BLOCK_BYTES (at least one step), the fewest
    blocks ⌈T / most⌉, split evenly (no block smaller than necessary)."""
    for T, nf in ((111, 37614), (61, 37614), (111, 400_000), (7, 10**9), (1, 10)):
        block = field_blocks(T, nf)
        most = max(1, FIELD_BLOCK_BYTES // (8 * nf))
        assert 1 <= block <= most
        assert -(-T // block) == -(-T // most)
        assert block * (-(-T // block) - 1) < T
    assert field_blocks(111, 37614) == 111
