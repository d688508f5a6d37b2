"""FE study (`fem`): the mesh against Hertz, Cattaneo–Mindlin, the sliding time step, the
Newton tolerance, the penalty stiffness and the half model against the full one.  Not a test.

    python -m bench.studies.fem [--quick]      # writes bench/results/fem.json

``MMC_BENCH_FE_BUDGET`` (s, default 240) bounds one FE run's wall time.
"""

from __future__ import annotations

import math

import numpy as np

from bench import harness
from bench.studies._fe import (E_MAT, FAST_MESH, MODELS, NU_MAT, SLIDE_REF, coulomb,
                               fe_run, hertz_at)
from bench.studies._fem_mesh import fem_mesh
from bench.studies._format import (fig_link, g, guide, loglog, mb, orders_table, pct,
                                   safe_rows, sec, sgn, table, tsum)
from bench.studies._scene import fitted_law

TITLE = "## FE (`fem`)"


def _stick_radius(hist, model, i):
    from meso_macro.friction.laws import stick_slip
    cs = model.contact
    st = np.column_stack([hist["ft"][i], hist["R"][i]])
    kind = stick_slip(st, hist["fn"][i])
    f = 2.0 if cs.half else 1.0
    c = math.sqrt(f * cs.area[kind == 1].sum() / math.pi)
    a = math.sqrt(f * cs.area[kind > 0].sum() / math.pi)
    return c, a


def fem_cattaneo(quick):
    """Cattaneo–Mindlin (Coulomb mu = 0.5, constant press 0.25 mm): stick radius, spring, mu."""
    mu = 0.5
    hs = [0.57, 0.4] + ([] if quick else [0.28, 0.2])
    rows = []
    G = E_MAT / (2 * (1 + NU_MAT))
    for h in hs:
        try:
            hist, model, c = fe_run({"h_contact": h, "r_refine": 3.0, "h_far": 1.5},
                                    coulomb(mu, h), slide=0.4, dt=0.05, n_press=10)
        except Exception as e:
            rows.append({"h_contact": h, "error": f"{type(e).__name__}: {str(e)[:200]}"})
            print(f"  fem CM h={h}: {rows[-1]['error']}", flush=True)
            continue
        sl = hist["plate_x"] > 0
        Q = hist["force"][:, 0]
        P = hist["force"][:, 2]
        i0 = int(np.flatnonzero(~sl)[-1])
        _, a0 = _stick_radius(hist, model, i0)
        P0 = P[i0]
        ratio = Q / (mu * P)
        row = {"h_contact": h, **c, "a_fe": a0}
        springs = {}
        for target in (0.3, 0.6):
            j = int(np.argmax(sl & (ratio >= target)))
            jm = j - 1
            w = (target - ratio[jm]) / (ratio[j] - ratio[jm])
            cj, _ = _stick_radius(hist, model, j)
            cm, _ = _stick_radius(hist, model, jm)
            c_fe = cm + w * (cj - cm)
            c_cm = a0 * (1 - target) ** (1 / 3)
            X = hist["plate_x"][jm] + w * (hist["plate_x"][j] - hist["plate_x"][jm])
            d_cm = 3 * mu * P0 * (2 - NU_MAT) / (16 * G * a0) * (1 - (1 - target) ** (2 / 3))
            springs[target] = (X - d_cm) / (target * mu * P0)          # compliance mm/N
            row[f"c_err_elems@{target:g}"] = (c_fe - c_cm) / h
            row[f"c_err@{target:g}"] = (c_fe - c_cm) / a0
        row["spring_spread"] = abs(springs[0.6] - springs[0.3]) / (0.5 * (springs[0.6] +
                                                                          springs[0.3]))
        row["compliance_mm_per_N"] = 0.5 * (springs[0.6] + springs[0.3])
        row["gross_mu_err"] = float(abs(Q[-1] / P[-1] - mu) / mu)
        rows.append(row)
        print(f"  fem CM h={h}: stick radius err {row['c_err_elems@0.3']:+.2f}/"
              f"{row['c_err_elems@0.6']:+.2f} elements, spring spread "
              f"{row['spring_spread']:.1%}, gross |Q/P-mu|/mu {row['gross_mu_err']:.1e}",
              flush=True)
    ok = [r for r in rows if "error" not in r]
    return {"rows": rows, "orders": [harness.order(
        "stick-zone radius at Q/muP = 0.6 against c = a (1 - Q/muP)^(1/3)",
        [r["h_contact"] for r in ok], [abs(r["c_err@0.6"]) for r in ok], 1.0,
        "a zone boundary resolved to one element: O(h)", "h_contact")],
        "reference": "Cattaneo–Mindlin with the FE's own a and P (Coulomb mu = 0.5, "
                     "alpha_n = alpha_t = 100 E/h, press 0.25 mm); the plate displacement "
                     "minus the CM displacement should be a linear spring"}


def fem_dt(quick):
    """Sliding time step against a reference with an 8x finer step (friction-force history)."""
    law = fitted_law()
    slide = SLIDE_REF[quick]
    ref_dt = 0.1 / 8
    dts = [0.4, 0.2, 0.1, 0.05] + ([] if quick else [0.025])
    href, _, _ = fe_run(None, law, n_press=5, slide=slide, dt=ref_dt, keep=True)
    tr, Fr = href["time"], href["force"][:, 0]
    scale = float(np.max(np.abs(Fr)))
    rows = []
    for dt in dts:
        try:
            h, _, c = fe_run(None, law, n_press=5, slide=slide, dt=dt)
        except Exception as e:
            rows.append({"dt": dt, "error": f"{type(e).__name__}: {str(e)[:200]}"})
            continue
        sl = h["plate_x"] > 0
        e = np.abs(h["force"][sl, 0] - np.interp(h["time"][sl], tr, Fr))
        rows.append({"dt": dt, **c, "err_max": float(e.max() / scale),
                     "err_end": float(abs(h["force"][-1, 0] - Fr[-1]) / abs(Fr[-1])),
                     "time_ratio": float("nan")})
    ok = [r for r in rows if "error" not in r]
    t_def = next((r["time_run_s"] for r in ok if r["dt"] == 0.1), float("nan"))
    for r in ok:
        r["time_ratio"] = r["time_run_s"] / t_def
    print(f"  fem dt: err at 0.1 s = "
          f"{next((r['err_max'] for r in ok if r['dt'] == 0.1), float('nan')):.2e}", flush=True)
    return {"rows": rows, "orders": [harness.order(
        "friction force history, max error", [r["dt"] for r in ok],
        [r["err_max"] for r in ok], 1.0, "backward Euler: first order in dt", "dt")],
        "reference": f"dt = {ref_dt} s (8x finer than the default 0.1 s), fitted subloading "
                     f"law, fast mesh, press 0.25 mm, slide {slide} mm"}


def fem_newton(quick):
    """Newton tolerance: friction-force error against tol = 1e-12, iterations, time."""
    law = fitted_law()
    slide = 0.3
    tols = [1e-3, 1e-4, 1e-6, 1e-8, 1e-10] + ([] if quick else [1e-12])
    runs = {}
    for tol in tols:
        try:
            h, _, c = fe_run(None, law, n_press=5, slide=slide, dt=0.1, tol=tol)
            runs[tol] = (h, c)
        except Exception as e:   # a tolerance below round-off: report, do not crash
            runs[tol] = (None, {"error": f"{type(e).__name__}: {str(e)[:160]}"})
    ok = [t for t in tols if runs[t][0] is not None]
    if not ok:
        return {"rows": [{"tol": t, **runs[t][1]} for t in tols],
                "reference": "none: every run failed"}
    ref = runs[min(ok)][0]
    scale = float(np.max(np.abs(ref["force"][:, 0])))
    rows = []
    for tol in tols:
        h, c = runs[tol]
        row = {"tol": tol, **c}
        if h is not None:
            n = min(h["time"].size, ref["time"].size)
            row["err_max"] = float(np.max(np.abs(h["force"][:n, 0] - ref["force"][:n, 0])) /
                                   scale) if np.allclose(h["time"][:n], ref["time"][:n]) else \
                float(np.max(np.abs(h["force"][:, 0] - np.interp(h["time"], ref["time"],
                                                                  ref["force"][:, 0]))) / scale)
            row["final_residual_max"] = float(np.max(h["residual"]))
        rows.append(row)
    print("  fem newton: iterations " + ", ".join(f"{r['tol']:.0e}:{r.get('iterations')}"
                                                   for r in rows), flush=True)
    return {"rows": rows, "reference": f"tol = {min(ok):.0e}; fitted subloading law, fast "
                                       "mesh, press 0.25 mm, slide 0.3 mm, dt 0.1 s"}


def fem_alpha_n(quick):
    """Penalty alpha_n (Coulomb mu = 0.5): force, penetration, iterations."""
    h = FAST_MESH["h_contact"]
    factors = [10, 30, 100, 300, 1000] + ([] if quick else [10000])
    rows = []
    for fct in factors:
        try:
            hist, _, c = fe_run(None, coulomb(0.5, h, fct), n_press=5, slide=0.3, dt=0.1)
        except Exception as e:
            rows.append({"factor": fct, "alpha_n": fct * E_MAT / h,
                         "error": f"{type(e).__name__}: {str(e)[:160]}"})
            continue
        i = int(np.flatnonzero(hist["plate_x"] == 0)[-1])
        rows.append({"factor": fct, "alpha_n": fct * E_MAT / h, **c,
                     "P": float(hist["force"][i, 2]), "Q_end": float(hist["force"][-1, 0]),
                     "p_max_over_press": float(np.max(hist["p"]) / 0.25)})
    ok = [r for r in rows if "P" in r]
    if not ok:
        return {"rows": rows, "reference": "none: every run failed"}
    ref = ok[-1]
    for r in ok:
        r["P_err"] = r["P"] / ref["P"] - 1
    print("  fem alpha_n: " + ", ".join(f"x{r['factor']}: P {r.get('P_err', float('nan')):+.2%}"
                                         f" it {r.get('iterations')}" for r in rows), flush=True)
    return {"rows": rows, "orders": [harness.order(
        "P against the stiffest penalty", [r["alpha_n"] for r in ok[:-1]],
        [abs(r["P_err"]) for r in ok[:-1]], -1.0, "penalty: penetration p = fn/alpha_n",
        "alpha_n")], "reference": f"alpha_n = {ref['factor']} E/h; Coulomb mu = 0.5, fast "
                                  "mesh, press 0.25 mm in 5 steps, slide 0.3 mm"}


def fem_half(quick):
    """Half against full model: frictionless P and the sliding friction-force history."""
    rows = []
    law = fitted_law()
    meshes = [FAST_MESH] + ([] if quick else [{"h_contact": 0.2, "r_refine": 3.0,
                                               "h_far": 1.5}])
    for mesh in meshes:
        res = {}
        try:
            for half in (True, False):
                hp, model, cp = fe_run(mesh, coulomb(0.0, mesh["h_contact"]), half=half)
                hs, _, cs = fe_run(mesh, law, n_press=5, slide=0.3, dt=0.1, half=half)
                res[half] = (hp, hs, cp, cs, model)
        except Exception as e:
            rows.append({"h_contact": mesh["h_contact"],
                         "error": f"{type(e).__name__}: {str(e)[:200]}"})
            continue
        (hp1, hs1, cp1, cs1, m1), (hp2, hs2, cp2, cs2, m2) = res[True], res[False]
        P1 = hertz_at(hp1, m1, 0.25)["P"]
        P2 = hertz_at(hp2, m2, 0.25)["P"]
        n = min(hs1["time"].size, hs2["time"].size)
        scale = float(np.max(np.abs(hs2["force"][:, 0])))
        rows.append({"h_contact": mesh["h_contact"], "P_half": P1, "P_full": P2,
                     "P_diff": P1 / P2 - 1,
                     "Fx_diff_max": float(np.max(np.abs(hs1["force"][:n, 0] -
                                                        hs2["force"][:n, 0])) / scale),
                     "Fy_full_max_over_Fx": float(np.max(np.abs(hs2["force"][:, 1])) / scale),
                     "nodes_half": cp1["nodes"], "nodes_full": cp2["nodes"],
                     "time_half_s": cp1["time_build_s"] + cs1["time_run_s"],
                     "time_full_s": cp2["time_build_s"] + cs2["time_run_s"],
                     "mem_half_mb": max(cp1["mem_mb"], cs1["mem_mb"]),
                     "mem_full_mb": max(cp2["mem_mb"], cs2["mem_mb"])})
        r = rows[-1]
        r["time_ratio_full_over_half"] = r["time_full_s"] / r["time_half_s"]
        print(f"  fem half/full h={mesh['h_contact']}: P diff {r['P_diff']:+.2%}, Fx diff "
              f"{r['Fx_diff_max']:.2%}, time x{r['time_ratio_full_over_half']:.1f}", flush=True)
    return {"rows": rows, "reference": "the full model (the half model's symmetry plane "
                                       "y = 0 is exact for sliding along x)"}


def run(quick: bool = False) -> dict:
    """Every FE sub-study; one that fails is recorded as failed, the others still run."""
    out = {}
    for name, fn in (("mesh", fem_mesh), ("cattaneo", fem_cattaneo), ("dt", fem_dt),
                     ("newton", fem_newton), ("alpha_n", fem_alpha_n), ("half", fem_half)):
        try:
            out[name] = fn(quick)
        except Exception as e:            # keep the other studies
            import traceback
            traceback.print_exc()
            out[name] = {"failed": f"{type(e).__name__}: {e}"}
    MODELS.clear()
    return out


def render(data: dict) -> str:
    """The section: one table per sub-study (and figure), then the fitted orders."""
    fe = data
    L = [TITLE, ""]
    ms = fe.get("mesh", {})
    if "h_contact" in ms:
        st = ms["h_contact"]
        fx = st["fixed"]
        L += [f"### Mesh: h_contact (r_refine = {fx['r_refine']:g}, h_far = {fx['h_far']:g} mm)",
              "",
              f"Frictionless pressing of the half model. Reference: {st['reference']}.", ""]
        rows = [[r["h_contact"], g(r["nodes"]), g(r["candidates"]), g(r["P@0.1"], 4),
                 pct(r["P_err_peer@0.1"]), g(r["P@0.25"], 4), pct(r["P_err_peer@0.25"]),
                 pct(r["P_err_finest@0.25"]), pct(r["a_err@0.1"]), pct(r["a_err@0.25"]),
                 pct(r["a_area_err@0.25"]), pct(r["profile_err@0.25"]),
                 pct(r["profile_ring_err@0.25"]),
                 sec(r["time_build_s"]), sec(r["time_run_s"]), mb(r["mem_mb"])]
                for r in safe_rows(st["rows"])]
        L.append(table(["h_contact", "nodes", "contact cand.", "P(0.10) N", "vs peer",
                        "P(0.25) N", "vs peer", "vs finest", "a err @0.10", "a err @0.25",
                        "a (area) err @0.25", "p(r) max nodal err", "p(r) ring-mean err",
                        "set-up", "pressing", "peak mem"], rows))
        pr = st["profile"]
        L.append("a: contact radius from the pressure moment a² = (5/2) Σ r² F / Σ F, against "
                 "Hertz's a³ = 3PR/(4E*) with the FE's own P; 'a (area)' from the touching "
                 f"nodes' tributary area; p(r): max over nodes with r < {pr['inner']:g}a of "
                 "|fn − p0 √(1 − r²/a²)| / p0 (nodal fn = force / tributary area scatters from "
                 f"node to node), and the same for the mean over rings {pr['ring']:g}a wide.\n")
        L.append(fig_link("fem_h.png", "h"))
    if "uniform" in ms:
        st = ms["uniform"]
        L += ["### Mesh: uniform refinement (all sizes together)", "",
              f"Reference: {st['reference']}.", ""]
        rows = [[g(r["scale"]), r["h_contact"], r["h_far"], g(r["nodes"]), g(r["P@0.1"], 5),
                 pct(r["P_err_finest@0.1"]), g(r["P@0.25"], 5), pct(r["P_err_finest@0.25"]),
                 pct(r["P_err_peer@0.25"]), pct(r["a_err@0.25"]),
                 pct(r["profile_ring_err@0.25"]),
                 sec(tsum(r, "time_build_s", "time_run_s")), mb(r["mem_mb"])]
                for r in safe_rows(st["rows"])]
        L.append(table(["scale", "h_contact", "h_far", "nodes", "P(0.10) N", "vs finest",
                        "P(0.25) N", "vs finest", "vs peer", "a err @0.25",
                        "p(r) ring-mean err", "time", "peak mem"], rows))
        if st.get("jitter"):
            sp = st["jitter_spread"]
            L.append("Scatter of the unstructured meshes: scaling every size by "
                     + ", ".join(f"{g(j['scale'])} ({j['nodes']} nodes)" for j in st["jitter"]) +
                     f" moves P(0.10) by {pct(sp['0.1'])} and P(0.25) by {pct(sp['0.25'])} "
                     "(max − min). Differences below that are not a convergence signal, which "
                     "is why the fitted orders of P under refinement are erratic.\n")
    if "global" in ms:
        st = ms["global"]
        L += ["### Mesh: the preset meshes against a globally refined one", "",
              "The clamped hemisphere's force depends on the whole body's stiffness, so the "
              "far field (r_refine, h_far) matters as much as h_contact. Frictionless, "
              f"half model. Reference: {st['reference']}.", ""]
        rows = [[r["mesh"], r["h_contact"], r["r_refine"], r["h_far"], g(r["nodes"]),
                 g(r["P@0.1"], 4), pct(r["P_err_ref@0.1"]), g(r["P@0.25"], 4),
                 pct(r["P_err_ref@0.25"]), pct(r["P_err_peer@0.25"]), pct(r["a_err@0.25"]),
                 sec(tsum(r, "time_build_s", "time_run_s")), mb(r["mem_mb"])]
                for r in safe_rows(st["rows"])]
        L.append(table(["mesh", "h_contact", "r_refine", "h_far", "nodes", "P(0.10) N",
                        "vs reference", "P(0.25) N", "vs reference", "vs peer",
                        "a err @0.25", "time (set-up + 10 steps)", "peak mem"], rows))
    for knob in ("h_far", "r_refine"):
        if knob in ms:
            st = ms[knob]
            L += [f"### Mesh: {knob}", "", f"Reference: {st['reference']}.", ""]
            rows = [[r[knob], g(r["nodes"]), g(r["P@0.25"], 4), pct(r["P_err_peer@0.25"]),
                     pct(r["P_err_ref@0.25"]), pct(r["P_err_ref@0.1"]), pct(r["a_err@0.25"]),
                     sec(tsum(r, "time_build_s", "time_run_s")), mb(r["mem_mb"])]
                    for r in safe_rows(st["rows"])]
            L.append(table([knob, "nodes", "P(0.25) N", "vs peer", "vs reference",
                            "P(0.10) vs ref.", "a err @0.25", "time", "peak mem"], rows))
    cm = fe.get("cattaneo", {})
    if "rows" in cm:
        L += ["### Cattaneo–Mindlin", "", f"Reference: {cm['reference']}.", ""]
        rows = [[r["h_contact"], g(r["a_fe"]), sgn(r["c_err_elems@0.3"]),
                 sgn(r["c_err_elems@0.6"]), pct(r["c_err@0.6"]), pct(r["spring_spread"]),
                 g(r["compliance_mm_per_N"]), g(r["gross_mu_err"]), g(r["steps"]),
                 g(r["iterations"]), g(r["cutbacks"]),
                 sec(tsum(r, "time_build_s", "time_run_s")), r["error"] or ""]
                for r in safe_rows(cm["rows"])]
        L.append(table(["h_contact", "a (mm)", "c err @Q/μP=0.3 (elements)",
                        "c err @0.6 (elements)", "c err @0.6 / a", "spring spread 0.3–0.6",
                        "spring (mm/N)", "|Q/P − μ|/μ gross sliding", "steps", "Newton it.",
                        "cut-backs", "time", "failure"], rows))
    for key, title, knob, cols in (
            ("dt", "Sliding time step", "dt", [("dt", "dt (s)", g), ("steps", "steps", g),
                                               ("err_max", "max error of Fx(t)", pct),
                                               ("err_end", "error of Fx at the end", pct),
                                               ("iterations", "Newton it.", g),
                                               ("cutbacks", "cut-backs", g),
                                               ("time_run_s", "time", sec),
                                               ("time_ratio", "time / default", g)]),
            ("newton", "Newton tolerance", "tol", [("tol", "tol", g),
                                                   ("err_max", "max error of Fx(t)", g),
                                                   ("iterations", "Newton it.", g),
                                                   ("cutbacks", "cut-backs", g),
                                                   ("time_run_s", "time", sec),
                                                   ("error", "failure", str)]),
            ("alpha_n", "Penalty stiffness αn", "alpha_n",
             [("factor", "αn / (E/h)", g), ("alpha_n", "αn (MPa/mm)", g),
              ("P_err", "P(0.25) vs stiffest", pct), ("p_max_over_press", "max p / press", pct),
              ("iterations", "Newton it.", g), ("cutbacks", "cut-backs", g),
              ("time_run_s", "time", sec), ("error", "failure", str)]),
            ("half", "Half against full model", "h_contact",
             [("h_contact", "h_contact", g), ("P_diff", "P(0.25) half/full − 1", pct),
              ("Fx_diff_max", "max ΔFx(t) / max Fx", pct),
              ("Fy_full_max_over_Fx", "full model |Fy| / max Fx", g),
              ("nodes_half", "nodes half", g), ("nodes_full", "nodes full", g),
              ("time_half_s", "time half", sec), ("time_full_s", "time full", sec),
              ("time_ratio_full_over_half", "time full / half", g),
              ("mem_half_mb", "mem half", mb), ("mem_full_mb", "mem full", mb)])):
        st = fe.get(key, {})
        if "rows" not in st:
            if "failed" in st:
                L.append(f"### {title}\n\nFailed: {st['failed']}\n")
            continue
        L += [f"### {title}", "", f"Reference: {st['reference']}.", ""]
        cols = cols + ([("error", "failure", str)] if all(c[0] != "error" for c in cols)
                       else [])
        rows = [[fmt(r.get(k)) if r.get(k) is not None else "–" for k, _, fmt in cols]
                for r in st["rows"]]
        L.append(table([c[1] for c in cols], rows))
        if key == "dt":
            L.append(fig_link("fem_dt.png", "dt"))
    orders = [o for k in ("h_contact", "uniform") for o in ms.get(k, {}).get("orders", [])]
    orders += [o for k in ("cattaneo", "dt", "newton", "alpha_n", "half")
               for o in fe.get(k, {}).get("orders", [])]
    L += ["### Convergence orders, observed against expected", "",
          "Least-squares slope of log(error) against log(knob) over the rows of each table "
          "(errors against the table's stated reference).", "", orders_table(orders)]
    return "\n".join(L)


def figures(data: dict, figs) -> list:
    """docs/accuracy/fem_h.png (Hertz errors against h_contact), fem_dt.png (Fx(t) error
    against dt)."""
    out = []
    st = data.get("mesh", {}).get("h_contact")
    if st:
        rows = st["rows"]
        hs = [r["h_contact"] for r in rows]
        out.append(loglog(
            figs / "fem_h.png", "Hertz, frictionless half model", "h_contact (mm)",
            "|relative error|",
            [("P(0.25) vs peer", hs, [abs(r["P_err_peer@0.25"]) for r in rows]),
             ("P(0.10) vs peer", hs, [abs(r["P_err_peer@0.1"]) for r in rows]),
             ("P(0.25) vs finest", hs[:-1], [abs(r["P_err_finest@0.25"]) for r in rows[:-1]]),
             ("a vs Hertz @0.25", hs, [abs(r["a_err@0.25"]) for r in rows]),
             ("p(r) @0.25", hs, [r["profile_err@0.25"] for r in rows])],
            guide(hs, [abs(r["P_err_finest@0.25"]) for r in rows], 2.0)))
    okr = [r for r in data.get("dt", {}).get("rows", []) if "err_max" in r]
    if okr:
        x = [r["dt"] for r in okr]
        out.append(loglog(figs / "fem_dt.png", "friction force history vs 8x finer step",
                          "dt (s)", "relative error",
                          [("max over t", x, [r["err_max"] for r in okr])],
                          guide(x, [r["err_max"] for r in okr], 1.0)))
    return out


if __name__ == "__main__":
    from bench.studies import run_module
    run_module(__file__)
