r"""Model assembly of the hemisphere-on-plate scene and its displacement fields.

The scene of docs/model.md §4:

:func:`build_model`
    Mesh → B-bar stiffness → Dirichlet conditions (top face ``u = (0, 0, −press)``,
    ``u_y = 0`` on the symmetry plane of the half model) → contact candidates → the solver
    (:func:`make_solver`: factorise once and condense, or refactorise).
:func:`field_steps`, :func:`field_blocks`, :func:`displacement_fields`
    Which steps store a displacement field, how many are back-solved together, and those
    fields from the converged unknowns.

The load stepping is :mod:`meso_macro.fem.stepping` (:class:`Schedule`, :func:`run`), its data
:mod:`meso_macro.fem.state` (:class:`History`); all three are importable from here too.

Notes
-----
Shapes: ``T`` steps (including step 0), ``c`` candidates, ``n`` nodes.
"""
from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field

import numpy as np

from . import contact as _contact
from .condensed import CondensedSolver
from .hex8 import stiffness
from .dirichlet import node_dofs, reduce_dirichlet
from .refactor import RefactorSolver
from .state import History
from .stepping import FORCE_FLOOR, Schedule, run

__all__ = ["Model", "Schedule", "History", "build_model", "make_solver", "SOLVER_MODES", "run",
           "field_steps", "field_blocks", "displacement_fields", "FORCE_FLOOR"]

#: The solvers by ``fem.solver_mode`` (:mod:`meso_macro.fem.solver`): the condensed one with
#: GMRES corrections (default) or a dense LU at every iteration, and the refactorising one.
SOLVERS = {"condensed": functools.partial(CondensedSolver, inner="krylov"),
           "condensed-lu": functools.partial(CondensedSolver, inner="lu"),
           "refactor": RefactorSolver}
SOLVER_MODES = tuple(SOLVERS)


def make_solver(mode, K, lift, free, cs, backend="auto", options=None):
    """The solver of ``mode`` (:data:`SOLVER_MODES`) on the free-DOF stiffness ``K``
    (nf × nf), unit-press load ``lift`` (nf,), free DOFs ``free`` (nf,) and candidates ``cs``;
    ``options`` (:class:`~meso_macro.fem.options.CondensedOptions`) tunes the condensed modes.

    Raises
    ------
    ValueError
        For an unknown mode.
    """
    if mode not in SOLVERS:
        raise ValueError(f"solver mode must be one of {SOLVER_MODES}, got {mode!r}")
    if mode == "refactor":
        return SOLVERS[mode](K, lift, free, cs, backend)
    return SOLVERS[mode](K, lift, free, cs, backend, options=options)


# ---------------------------------------------------------------- model
@dataclass
class Model:
    """The discretised scene.

    Attributes
    ----------
    mesh : meso_macro.fem.mesh.Mesh
    E, nu : float
        Young's modulus (MPa) and Poisson's ratio.
    free : ndarray, shape (nf,)
        Free global DOFs.
    contact : meso_macro.fem.contact.ContactSet
    solver : meso_macro.fem.solver.Solver
    lift_dofs : ndarray
        Prescribed DOFs and their values for a unit pressing displacement (−1 on the top
        face's z, 0 else), as two arrays ``(fixed, values)``.
    timings : dict
        Wall times (s) of the set-up phases: ``stiffness``, ``solver``.
    """

    mesh: object
    E: float
    nu: float
    free: np.ndarray
    contact: _contact.ContactSet
    solver: object
    lift_dofs: tuple
    timings: dict = field(default_factory=dict)


def build_model(mesh, E, nu, contact_radius, mode="condensed", backend="auto",
                formulation="bbar", options=None) -> Model:
    """Stiffness, boundary conditions, contact candidates and solver of a hemisphere mesh.

    Parameters
    ----------
    mesh : meso_macro.fem.mesh.Mesh
        Hemisphere (pole at the origin, top face ``mesh.top`` on ``z = R``).
    E, nu : float
        Young's modulus (MPa) and Poisson's ratio.
    contact_radius : float
        Candidate radius (mm), see :func:`~meso_macro.fem.contact.candidate_set`.
    mode : {"condensed", "condensed-lu", "refactor"}
    backend : {"auto", "cholmod", "pardiso", "splu"}
    formulation : {"bbar", "full"}
    options : meso_macro.fem.options.CondensedOptions, optional
        Tuning of the condensed modes (default: its defaults).

    Returns
    -------
    Model

    Notes
    -----
    ``K`` (3n × 3n) from :func:`~.hex8.stiffness`; prescribed: all components of the top face
    (value ``(0, 0, −1)`` per unit pressing displacement) and ``u_y`` on the symmetry plane
    (half model); ``K_ff`` (nf × nf) and the unit-press lift ``l = −K_fc g`` (nf,) from
    :func:`~.dirichlet.reduce_dirichlet`.  The solver is built on ``K_ff`` (the condensed one
    factorises it here, once).
    """
    t0 = time.perf_counter()
    K = stiffness(mesh.nodes, mesh.cells, E, nu, formulation)
    t1 = time.perf_counter()
    top = np.asarray(mesh.top, dtype=np.int64)
    fixed = [node_dofs(top, (0, 1, 2))]
    values = [np.tile([0.0, 0.0, -1.0], top.size)]
    if mesh.half and len(mesh.symmetry):
        fixed.append(node_dofs(mesh.symmetry, (1,)))
        values.append(np.zeros(len(mesh.symmetry)))
    red = reduce_dirichlet(K, np.concatenate(fixed), np.concatenate(values))
    cs = _contact.candidate_set(mesh, contact_radius)
    solver = make_solver(mode, red.K_ff, red.lift, red.free, cs, backend, options)
    t2 = time.perf_counter()
    return Model(mesh=mesh, E=float(E), nu=float(nu), free=red.free, contact=cs,
                 solver=solver, lift_dofs=(red.fixed, red.values),
                 timings={"stiffness": t1 - t0, "solver": t2 - t1})


def field_steps(n_steps, every):
    """Steps that store a displacement field: every ``every``-th of ``n_steps`` (``every`` at
    least 1) and always the last, sorted, (k,) int."""
    return np.unique(np.r_[np.arange(0, n_steps, max(1, int(every))), n_steps - 1])


#: Right-hand sides of one block back-solve of the displacement fields: as many steps as fit
#: in this many bytes (nf float64 each).  The transient memory of a block is about four times
#: this.
FIELD_BLOCK_BYTES = 32 << 20


def field_blocks(n_steps, nf):
    """Steps per block back-solve: the fewest blocks whose (nf, block) float64 right-hand
    side fits in :data:`FIELD_BLOCK_BYTES`, split evenly (at least 1)."""
    most = max(1, FIELD_BLOCK_BYTES // (8 * max(int(nf), 1)))
    n_blocks = max(1, -(-int(n_steps) // most))
    return max(1, -(-int(n_steps) // n_blocks))


def displacement_fields(model: Model, hist: dict, every=1, block=None):
    """Nodal displacement fields of the recorded steps, in blocks.

    Parameters
    ----------
    model : Model
    hist : dict
        :meth:`History.arrays` of the run.
    every : int, optional
        Keep every ``every``-th step (:func:`field_steps`).
    block : int, optional
        Steps per block back-solve; default :func:`field_blocks`.

    Yields
    ------
    steps : ndarray of int, shape (k,)
        Step numbers of the block.
    u : ndarray, shape (k, n, 3)
        Nodal displacements (mm).

    Notes
    -----
    Condensed solver: ``u_f = press w + K⁻¹ Pᵀ f`` with one block back-solve per ``block``
    steps; refactorising solver: the stored ``u_f``.  The solver's rows (its own DOF order,
    :meth:`~meso_macro.fem.solver.Solver.fields`) are scattered straight into ``u``.
    """
    steps = field_steps(hist["time"].size, every)
    xs, press = hist["x"][steps], hist["press"][steps]
    n = model.mesh.n_nodes
    fixed, values = model.lift_dofs
    if block is None:
        block = field_blocks(steps.size, model.free.size)
    for start, rows, u_f in model.solver.fields(press, xs, block=block):
        k = u_f.shape[1]
        dofs = model.free[rows]
        u = np.zeros((k, 3 * n))
        for j in range(k):                     # step by step: contiguous rows of u
            u[j, dofs] = u_f[:, j]
        u[:, fixed] = press[start:start + k, None] * values[None, :]
        yield steps[start:start + k], u.reshape(k, n, 3)
