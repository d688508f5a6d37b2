"""The mesh part of the FE study: h_contact, uniform refinement, the preset meshes against a
globally refined one, h_far and r_refine, all frictionless against Hertz and the peer codes.
Not a test."""

from __future__ import annotations

import json
import math

import numpy as np

from bench import harness
from bench.studies._fe import coulomb, fe_run, hertz_at
from bench.studies._scene import config
from meso_macro.fem.hertz import PROFILE_INNER, PROFILE_RING

PRESET_NAMES = ("fast", "default", "fine")
#: The mesh of the h_contact study, h_contact varied.
H_STUDY_MESH = {"r_refine": 3.0, "h_far": 1.5}


def _hertz_row(head: dict, mesh: dict) -> dict:
    """``head`` with the frictionless FE run on ``mesh``: its costs and, at the plate
    displacements 0.10 and 0.25 mm, the Hertz comparison (``<quantity>@<d>``)."""
    hist, model, c = fe_run(mesh, coulomb(0.0, mesh["h_contact"]))
    row = {**head, **c}
    for d in (0.10, 0.25):
        for k, v in hertz_at(hist, model, d).items():
            row[f"{k}@{d:g}"] = v
    return row


def fem_mesh(quick):
    """h_contact, h_far, r_refine against Hertz (frictionless, peer forces and a^3 = 3PR/4E*)."""
    law0 = lambda h: coulomb(0.0, h)
    out = {}
    hs = [0.8, 0.57, 0.4, 0.28] + ([] if quick else [0.2])
    rows = []
    for h in hs:
        row = _hertz_row({"h_contact": h}, dict(H_STUDY_MESH, h_contact=h))
        rows.append(row)
        print(f"  fem h_contact={h}: P(0.25)={row['P@0.25']:.4f} ({row['P_err_peer@0.25']:+.2%}"
              f" vs peer), a err {row['a_err@0.25']:+.2%}, {row['nodes']} nodes, "
              f"{row['time_build_s'] + row['time_run_s']:.1f} s", flush=True)
    ref = rows[-1]
    for row in rows:
        for d in (0.10, 0.25):
            row[f"P_err_finest@{d:g}"] = row[f"P@{d:g}"] / ref[f"P@{d:g}"] - 1
    hs = [r["h_contact"] for r in rows]
    orders = [harness.order(f"P(Δ = {d:g} mm) against the finest mesh", hs[:-1],
                            [abs(r[f"P_err_finest@{d:g}"]) for r in rows[:-1]], 2.0,
                            "trilinear hexahedra: energy-norm O(h), force O(h^2) at best",
                            "h_contact") for d in (0.10, 0.25)]
    orders += [harness.order(name, hs, [abs(r[key]) for r in rows], 1.0, why, "h_contact")
               for name, key, why in (
                   ("contact radius a (pressure moment) against a^3 = 3PR/4E*", "a_err@0.25",
                    "the contact edge is resolved to one element: O(h)"),
                   ("pressure profile, max nodal error for r < 0.8a", "profile_err@0.25",
                    "nodal tractions, O(h)"),
                   ("pressure profile, ring-mean error for r < 0.8a", "profile_ring_err@0.25",
                    "nodal tractions, O(h)"))]
    out["h_contact"] = {"rows": rows, "fixed": H_STUDY_MESH,
                        "profile": {"inner": PROFILE_INNER, "ring": PROFILE_RING},
                        "orders": orders,
                        "reference": "peer P (FElupe/CalculiX, full sphere) 0.297 N at 0.10 mm, "
                                     "1.231 N at 0.25 mm; Hertz a^3 = 3PR/(4E*) with the FE's "
                                     "own P; orders against the finest mesh"}
    # uniform refinement: every size scaled together (r_refine fixed)
    scales = [2.0, 2 ** 0.5] + ([1.0] if quick else [1.0, 2 ** -0.5])
    rows = []
    for sc in scales:
        mesh = {"h_contact": round(0.2 * sc, 4), "r_refine": 3.0, "h_far": round(1.5 * sc, 4)}
        rows.append(_hertz_row({"scale": sc, **mesh}, mesh))
    orders_u = []
    for d in (0.10, 0.25):
        P = [r_[f"P@{d:g}"] for r_ in rows]
        for r_ in rows:
            r_[f"P_err_finest@{d:g}"] = r_[f"P@{d:g}"] / P[-1] - 1
        # three finest grids, constant ratio sqrt(2): p = ln((P1-P2)/(P2-P3)) / ln(sqrt 2)
        p3 = float("nan")
        if len(P) >= 3 and (P[-2] - P[-1]) != 0 and (P[-3] - P[-2]) / (P[-2] - P[-1]) > 0:
            p3 = math.log((P[-3] - P[-2]) / (P[-2] - P[-1])) / math.log(2 ** 0.5)
        rows[-1][f"p_three_grid@{d:g}"] = p3
        orders_u.append(harness.order(f"P(Δ = {d:g} mm), uniform refinement, against the finest",
                              [r_["h_contact"] for r_ in rows[:-1]],
                              [abs(r_[f"P_err_finest@{d:g}"]) for r_ in rows[:-1]], 2.0,
                              "trilinear hexahedra: force O(h^2) at best", "h (all sizes)"))
        orders_u.append({"name": f"P(Δ = {d:g} mm), uniform refinement, three finest grids",
                         "knob": "h (all sizes)", "observed": p3, "expected": 2.0,
                         "why": "Richardson: ln((P1 - P2)/(P2 - P3)) / ln(√2)"})
    # the scatter of unstructured meshes: sizes perturbed by a few per cent
    jit = []
    for sc in (0.95, 1.0, 1.05):
        mesh = {"h_contact": round(0.2 * sc, 4), "r_refine": 3.0, "h_far": round(1.5 * sc, 4)}
        hist, model, c = fe_run(mesh, law0(mesh["h_contact"]))
        jit.append({"scale": sc, **mesh, "nodes": c["nodes"],
                    "P@0.1": hertz_at(hist, model, 0.10)["P"],
                    "P@0.25": hertz_at(hist, model, 0.25)["P"]})
    spread = {f"{d:g}": float((max(j[f"P@{d:g}"] for j in jit) - min(j[f"P@{d:g}"] for j in jit))
                              / np.mean([j[f"P@{d:g}"] for j in jit])) for d in (0.10, 0.25)}
    out["uniform"] = {"rows": rows, "orders": orders_u, "jitter": jit, "jitter_spread": spread,
                      "reference": "the finest row; h_contact = 0.2 × scale, h_far = 1.5 × "
                                   "scale, r_refine = 3 mm, frictionless"}
    print("  fem uniform: " + ", ".join(f"s={r_['scale']:.2f} P {r_['P@0.25']:.5f}"
                                        for r_ in rows), flush=True)
    # the preset meshes and a globally refined reference (the far field matters for P)
    series = [(pr, config({"preset": pr})["fem"]["mesh"]) for pr in PRESET_NAMES]
    if not quick:
        series.append(("reference", {"h_contact": 0.2, "r_refine": 5.0, "h_far": 0.75}))
    rows = []
    for label, mesh in series:
        rows.append(_hertz_row({"mesh": label, **mesh}, mesh))
    for row in rows:
        for d in (0.10, 0.25):
            row[f"P_err_ref@{d:g}"] = row[f"P@{d:g}"] / rows[-1][f"P@{d:g}"] - 1
    out["global"] = {"rows": rows, "reference": f"the last row ({rows[-1]['mesh']}: "
                                                f"{json.dumps(series[-1][1])})"}
    print("  fem global mesh: " + ", ".join(f"{r['mesh']} {r['P_err_ref@0.25']:+.2%}"
                                            for r in rows), flush=True)
    hb = 0.4 if quick else 0.2
    for knob, vals, base in (("h_far", [3.0, 2.0, 1.5] + ([] if quick else [1.0]),
                              {"h_contact": hb, "r_refine": 3.0}),
                             ("r_refine", [1.5, 2.0, 3.0] + ([] if quick else [4.0]),
                              {"h_contact": hb, "h_far": 1.5})):
        rows = []
        for v in vals:
            rows.append(_hertz_row({knob: v}, dict(base, **{knob: v})))
        ref = rows[-1] if knob == "r_refine" else rows[-1]
        for row in rows:
            row["P_err_ref@0.25"] = row["P@0.25"] / ref["P@0.25"] - 1
            row["P_err_ref@0.1"] = row["P@0.1"] / ref["P@0.1"] - 1
        out[knob] = {"rows": rows, "reference": f"the last row ({knob} = {vals[-1]}), "
                                                 f"h_contact = {hb} mm"}
        print(f"  fem {knob}: P(0.25) spread "
              f"{max(abs(r['P_err_ref@0.25']) for r in rows):.2%}", flush=True)
    return out
