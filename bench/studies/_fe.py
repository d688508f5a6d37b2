"""The FE runs of the accuracy studies: the hemisphere scene, cached models and runs, a
wall-time budget per run, and the Hertz measures of a frictionless pressing
(:mod:`meso_macro.fem.hertz`).  Not a test."""

from __future__ import annotations

import json
import math
import os
import time

import numpy as np

from bench import harness
from meso_macro.fem.hertz import PEER_FORCE, hertz_measure

E_MAT, NU_MAT, R_SPHERE = 1.5, 0.49, 11.0
FAST_MESH = {"h_contact": 0.4, "r_refine": 2.5, "h_far": 2.5}
MODELS = {}


def model_of(h_contact, r_refine, h_far, half=True, press=0.25):
    """Mesh + stiffness + solver, cached (the costly, law-independent part)."""
    from meso_macro.fem.analysis import build_model
    from meso_macro.fem.contact import auto_contact_radius
    from meso_macro.fem.mesh import hemisphere_mesh
    key = (h_contact, r_refine, h_far, half, press)
    if key not in MODELS:
        def build():
            m = hemisphere_mesh(R_SPHERE, h_contact, r_refine, h_far, half=half)
            return m, build_model(m, E_MAT, NU_MAT, auto_contact_radius(R_SPHERE, press,
                                                                         h_contact))
        (m, model), t, mem = harness.measure(build)
        MODELS.clear()          # keep one (memory)
        MODELS[key] = (m, model, t, mem)
    return MODELS[key]


def coulomb(mu, h, factor=100.0):
    from meso_macro.friction.laws import make_law
    an = factor * E_MAT / h
    return make_law("coulomb", mu=mu, alpha_n=an, alpha_t=an)


class BudgetExceeded(RuntimeError):
    """An FE run went over its wall-time budget."""


#: Wall-time budget of one FE run (s); a run over it is reported, not waited for.
FE_BUDGET = float(os.environ.get("MMC_BENCH_FE_BUDGET", "240"))


_RUNS = {}


def fe_run(mesh=None, law=None, press=0.25, n_press=10, slide=0.0, dt=0.1, tol=1e-8,
           max_iter=25, half=True, budget=None, keep=False):
    """One FE run in-process.  Returns (hist arrays, model, costs dict).

    Raises BudgetExceeded when the run takes longer than ``budget`` seconds (checked after
    every converged step).  ``keep``: memoize the run (reused by a later identical call)."""
    mesh = dict(FAST_MESH if mesh is None else mesh)
    key = (tuple(sorted(mesh.items())), half, law.kind, json.dumps(law.params, sort_keys=True),
           press, n_press, slide, dt, tol, max_iter)
    if key in _RUNS:
        return _RUNS[key]
    out = _fe_run(mesh, law, press, n_press, slide, dt, tol, max_iter, half, budget)
    if keep:
        _RUNS[key] = out
    return out


def _fe_run(mesh, law, press, n_press, slide, dt, tol, max_iter, half, budget):
    from meso_macro.fem.analysis import Schedule, run
    m, model, t_build, mem_build = model_of(mesh["h_contact"], mesh["r_refine"], mesh["h_far"],
                                          half)
    sch = Schedule(press=press, n_press=n_press, t_press=1.0, velocity=0.1, slide=slide,
                   dt=dt, dt_min=1e-6, dt_max=dt)
    budget = FE_BUDGET if budget is None else budget
    t_start = time.perf_counter()
    done = {"steps": 0, "t": 0.0}

    def guard(dt_step):
        done["steps"] += 1
        done["t"] += dt_step
        if time.perf_counter() - t_start > budget:
            raise BudgetExceeded(f"over the {budget:.0f} s budget after {done['steps']} steps, "
                                 f"t = {done['t']:.4g} s of {sch.t_end:.4g} s")

    hist, t_run, mem_run = harness.measure(lambda: run(model, law, sch, tol=tol, max_iter=max_iter,
                                               progress=guard).arrays())
    costs = {"nodes": m.n_nodes, "cells": m.n_cells, "dofs": int(model.free.size),
             "candidates": model.contact.n, "time_build_s": t_build, "time_run_s": t_run,
             "mem_mb": max(mem_build, mem_run), "iterations": int(hist["iterations"].sum()),
             "steps": int(hist["time"].size - 1), "cutbacks": int(hist["cutbacks"].sum())}
    return hist, model, costs


def hertz_at(hist, model, press):
    """FE force, contact radii and profile errors at the step nearest ``press``
    (:func:`meso_macro.fem.hertz.hertz_measure`), with the force against the peer codes."""
    i = int(np.argmin(np.abs(hist["press"] - press)))
    P = float(hist["force"][i, 2])
    cs = model.contact
    h = hertz_measure(hist["fn"][i], cs.area, cs.r, P, R_SPHERE, E_MAT, NU_MAT)
    a_area = math.sqrt(hist["contact_area"][i] / math.pi)
    return {"P": P, "a_moment": h.a_moment, "a_area": a_area, "a_hertz": h.a_hertz,
            "a_err": h.a_err, "a_area_err": a_area / h.a_hertz - 1,
            "profile_err": h.profile_err, "profile_ring_err": h.profile_ring_err,
            "P_err_peer": P / PEER_FORCE.get(round(press, 2), float("nan")) - 1}


#: Sliding distance of the dt-reference run (mm), shared with the localize study.
SLIDE_REF = {True: 0.3, False: 0.4}
