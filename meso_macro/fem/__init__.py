r"""The FE of the hemisphere on a rigid plate (docs/model.md §4), in layers (one flat namespace).

Layers, lowest first: a module imports only from its own layer or those listed before it
(:data:`LAYERS`; tests/test_architecture.py checks it)::

    mesh, hex8, contact, threads,        the discretisation (mesh, stiffness, node-to-plane
    dirichlet, cholmod_struct            contact, thread policy, prescribed DOFs, reading
                                         CHOLMOD's factor in place)
    linalg                               the sparse factorisations: one Factor type
    compliance                           the candidates' compliance at set-up
    krylov, preconditioner, newton,      GMRES and its preconditioners, Newton's method on any
    options                              ``evaluate(x) -> Linearization``, the condensed tuning
    state                                the data: Committed, StepRecord, History, Snapshot
    solver                               the linear solvers' protocol and bookkeeping
    columns, inner, backsolve            the condensed solver's pieces: the store of S, the
                                         inner solve of a correction, the field back-solves
    condensed, refactor                  the two solvers (factorise once / every iteration)
    stepping                             Schedule, the stepper and its observers, run()
    checkpoint                           snapshots on disk (an observer) and resuming
    analysis                             build_model(), the displacement fields
    output, hertz                        XDMF for ParaView; the Hertz measure of a pressing

``from meso_macro.fem import build_model, Schedule, run`` works for every public name below;
the submodule is imported on first use (so importing one layer does not import them all).
"""
from __future__ import annotations

import importlib

#: The layers above, top first (a module imports from its own layer or those before it).
LAYERS = (
    ("mesh", "hex8", "contact", "threads", "dirichlet", "cholmod_struct"),
    ("linalg",),
    ("compliance",),
    ("krylov", "preconditioner", "newton", "options"),
    ("state",),
    ("solver",),
    ("columns", "inner", "backsolve"),
    ("condensed", "refactor"),
    ("stepping",),
    ("checkpoint",),
    ("analysis",),
    ("output", "hertz"),
)

#: Public name → submodule that defines it.
_EXPORTS = {
    "Mesh": "mesh", "hemisphere_mesh": "mesh", "box_mesh": "mesh",
    "stiffness": "hex8", "factorize": "linalg", "Factor": "linalg",
    "reduce_dirichlet": "dirichlet",
    "ContactSet": "contact", "candidate_set": "contact", "auto_contact_radius": "contact",
    "Linearization": "newton", "NewtonResult": "newton", "NewtonError": "newton",
    "newton": "newton",
    "Committed": "state", "LoadPoint": "state", "StepRecord": "state", "History": "state",
    "Snapshot": "state",
    "Solver": "solver", "SolverStats": "solver",
    "CondensedSolver": "condensed", "RefactorSolver": "refactor",
    "CondensedOptions": "options", "ColumnStore": "columns", "InnerSolve": "inner",
    "Schedule": "stepping", "Phase": "stepping", "Stepper": "stepping", "run": "stepping",
    "Checkpointer": "checkpoint",
    "Model": "analysis", "build_model": "analysis", "make_solver": "analysis",
    "displacement_fields": "analysis", "field_steps": "analysis",
    "write_xdmf": "output", "OnNodes": "output",
    "hertz_measure": "hertz", "HertzMeasure": "hertz",
    "thread_count": "threads", "limit_threads": "threads",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
