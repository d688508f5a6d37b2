"""The FE runs of the accuracy studies: the hemisphere scene, cached models and runs, a
wall-time budget per run, and the Hertz measures of a frictionless pressing.  Not a test."""

from __future__ import annotations

import json
import math
import os
import time

import numpy as np

from bench import harness

PEER_P = {0.10: 0.297, 0.25: 1.231}        # N, full sphere, frictionless (FElupe, CalculiX)
E_MAT, NU_MAT, R_SPHERE = 1.5, 0.49, 11.0
#: The pressure profile is compared for r < PROFILE_INNER a, ring means over PROFILE_RING a.
PROFILE_INNER, PROFILE_RING = 0.8, 0.1
FAST_MESH = {"h_contact": 0.4, "r_refine": 2.5, "h_far": 2.5}
MODELS = {}


def fe_ready():
    try:
        import meso_macro.fem.analysis  # noqa: F401
        return True
    except Exception:
        return False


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
    """FE force, contact radius (pressure moment) and profile error at the step nearest press."""
    i = int(np.argmin(np.abs(hist["press"] - press)))
    P = float(hist["force"][i, 2])
    cs = model.contact
    F = hist["fn"][i] * cs.area
    r = cs.r
    a_mom = math.sqrt(2.5 * np.sum(r ** 2 * F) / np.sum(F))     # int r^2 p dA = (2/5) a^2 P
    Es = E_MAT / (1 - NU_MAT ** 2)
    a_h = (3 * P * R_SPHERE / (4 * Es)) ** (1 / 3)
    a_area = math.sqrt(hist["contact_area"][i] / math.pi)
    p0 = 3 * P / (2 * math.pi * a_h ** 2)
    inner = r < PROFILE_INNER * a_h
    prof = np.sqrt(np.clip(1 - (r[inner] / a_h) ** 2, 0, None)) * p0
    prof_err = float(np.max(np.abs(hist["fn"][i][inner] - prof)) / p0) if inner.any() else \
        float("nan")
    # ring means (width 0.1 a): the smooth part of the profile error, without the node-to-node
    # scatter of fn = force / tributary area
    ring = []
    for lo in np.arange(0.0, PROFILE_INNER, PROFILE_RING):
        m = (r >= lo * a_h) & (r < (lo + PROFILE_RING) * a_h)
        if m.any():
            ring.append(abs(float(np.mean(hist["fn"][i][m] - np.sqrt(np.clip(
                1 - (r[m] / a_h) ** 2, 0, None)) * p0))) / p0)
    ring_err = max(ring) if ring else float("nan")
    return {"P": P, "a_moment": a_mom, "a_area": a_area, "a_hertz": a_h,
            "a_err": a_mom / a_h - 1, "a_area_err": a_area / a_h - 1, "profile_err": prof_err,
            "profile_ring_err": ring_err,
            "P_err_peer": P / PEER_P.get(round(press, 2), float("nan")) - 1}


#: Sliding distance of the dt-reference run (mm), shared with the localize study.
SLIDE_REF = {True: 0.3, False: 0.4}
