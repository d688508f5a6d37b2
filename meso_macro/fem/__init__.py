r"""The FE of the hemisphere on a rigid plate, in layers (FElupe style: one flat namespace).

Layers, each importing only those above it::

    mesh, hex8, linalg, contact          the discretisation (mesh, stiffness, sparse solves,
                                         node-to-plane contact)
    newton                               Newton's method on any ``evaluate(x) -> Linearization``
    state                                the data: Committed, StepRecord, History, Snapshot
    solver                               the linear solvers' protocol and bookkeeping
    condensed, refactor                  the two solvers (factorise once / every iteration)
    stepping                             Schedule, the stepper and its observers, run()
    checkpoint                           snapshots on disk (an observer) and resuming
    analysis                             build_model(), the displacement fields
    output                               XDMF for ParaView

``from meso_macro.fem import build_model, Schedule, run`` works for every public name below;
the submodule is imported on first use (so importing one layer does not import them all).
"""
from __future__ import annotations

import importlib

#: Public name → submodule that defines it.
_EXPORTS = {
    "Mesh": "mesh", "hemisphere_mesh": "mesh", "box_mesh": "mesh",
    "stiffness": "hex8", "factorize": "linalg", "reduce_dirichlet": "linalg",
    "ContactSet": "contact", "candidate_set": "contact", "auto_contact_radius": "contact",
    "Linearization": "newton", "NewtonResult": "newton", "NewtonError": "newton",
    "newton": "newton",
    "Committed": "state", "LoadPoint": "state", "StepRecord": "state", "History": "state",
    "Snapshot": "state",
    "Solver": "solver", "SolverStats": "solver",
    "CondensedSolver": "condensed", "RefactorSolver": "refactor",
    "Schedule": "stepping", "Phase": "stepping", "Stepper": "stepping", "run": "stepping",
    "Checkpointer": "checkpoint",
    "Model": "analysis", "build_model": "analysis", "make_solver": "analysis",
    "displacement_fields": "analysis", "field_steps": "analysis",
    "write_xdmf": "output", "OnNodes": "output",
    "thread_count": "threads", "limit_threads": "threads",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
