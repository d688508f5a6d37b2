"""Frictionless pressing of the clamped hemisphere against Hertz and the peer codes.

Closed forms (R = 11 mm, E = 1.5 MPa, ν = 0.49, E* = E/(1 − ν²)):

* force–radius relation ``a³ = 3 P R / (4 E*)``;
* pressure profile ``p(r) = p0 sqrt(1 − r²/a²)``, ``p0 = 3 P / (2 π a²)``;
* the pressing displacement Δ of the clamped top face is not Hertz's approach, so ``P(Δ)`` is
  compared with the peer codes (FElupe and CalculiX, hex edge ≈ 0.2 mm near the pole):
  0.297 N at Δ = 0.10 mm and 1.231 N at Δ = 0.25 mm (whole sphere).

The FE contact radius is the one of the second moment of the pressure: for the Hertz profile
``∫ p r² dA / ∫ p dA = 0.4 a²``, so ``a = sqrt(2.5 Σ fn A r² / Σ fn A)``.  The profile is
compared ring by ring (area-weighted averages over rings of width h_contact), since the nodal
penalty tractions of the subdivided-tetrahedra hex mesh scatter from node to node; their rms
error is what falls under refinement.
"""

import numpy as np
import pytest

from meso_macro.fem.analysis import Schedule, build_model, run
from meso_macro.fem.contact import auto_contact_radius
from meso_macro.fem.mesh import hemisphere_mesh
from meso_macro.friction.laws import make_law

E, NU, R = 1.5, 0.49, 11.0
E_STAR = E / (1 - NU ** 2)
PEER = {0.10: 0.297, 0.25: 1.231}
MESHES = {0.4: (3.0, 2.0), 0.2: (3.0, 1.5)}        # h_contact: (r_refine, h_far)

pytestmark = pytest.mark.slow


def _measure(h):
    """Press to 0.25 mm in 5 frictionless steps; Hertz measures at Δ = 0.10 and 0.25 mm."""
    r_refine, h_far = MESHES[h]
    mesh = hemisphere_mesh(R, h, r_refine, h_far)
    model = build_model(mesh, E, NU, auto_contact_radius(R, 0.25, h))
    law = make_law("coulomb", mu=0.0, alpha_n=100 * E / h, alpha_t=100 * E / h)
    sch = Schedule(press=0.25, n_press=5, t_press=1.0, velocity=0.1, slide=0.0, dt=0.1,
                   dt_min=1e-6, dt_max=0.1)
    hist = run(model, law, sch).arrays()
    cs = model.contact
    out = {"nodes": mesh.n_nodes}
    for delta in PEER:
        k = int(np.argmin(np.abs(hist["press"] - delta)))
        fn, r, A = hist["fn"][k], cs.r, cs.area
        P = hist["force"][k, 2]
        a = np.sqrt(2.5 * np.sum(fn * A * r ** 2) / np.sum(fn * A))
        p0 = 3 * P / (2 * np.pi * a ** 2)
        exact = p0 * np.sqrt(np.clip(1 - r ** 2 / a ** 2, 0.0, None))
        inside = r < 0.8 * a
        rings = []
        edges = np.r_[np.arange(0.0, 0.8 * a, h), 0.8 * a]
        for lo, hi in zip(edges[:-1], edges[1:]):
            q = (r >= lo) & (r < hi)
            if q.any():
                rings.append(np.sum((fn[q] - exact[q]) * A[q]) / np.sum(A[q]) / p0)
        out[delta] = {
            "P": P, "P_err": P / PEER[delta] - 1.0,
            "a": a, "a3_err": a ** 3 / (3 * P * R / (4 * E_STAR)) - 1.0,
            "ring_err": float(np.max(np.abs(rings))),
            "rms_err": float(np.sqrt(np.mean(((fn - exact)[inside] / p0) ** 2))),
            "force_y": hist["force"][k, 1], "friction": np.abs(hist["ft"][k]).max(),
        }
    return out


@pytest.fixture(scope="module")
def results():
    return {h: _measure(h) for h in MESHES}


@pytest.mark.parametrize("delta", [0.10, 0.25])
def test_pressing_force_matches_the_peer_codes_within_3_percent(results, delta):
    """P(Δ) of the whole sphere (the half model's Fz doubled) within 3 % of FElupe/CalculiX."""
    r = results[0.2][delta]
    print(f"h = 0.2 mm, Δ = {delta}: P = {r['P']:.4f} N ({100 * r['P_err']:+.2f} % vs peers)")
    assert abs(r["P_err"]) < 0.03
    assert r["force_y"] == 0.0 and r["friction"] == 0.0      # frictionless, half model


@pytest.mark.parametrize("delta", [0.10, 0.25])
def test_contact_radius_follows_hertz_a3_equals_3PR_over_4Estar_within_5_percent(results, delta):
    """a³ = 3 P R / (4 E*) with the FE's own P and its second-moment contact radius."""
    r = results[0.2][delta]
    print(f"h = 0.2 mm, Δ = {delta}: a = {r['a']:.4f} mm, a³ error {100 * r['a3_err']:+.2f} %")
    assert abs(r["a3_err"]) < 0.05


@pytest.mark.parametrize("delta", [0.10, 0.25])
def test_pressure_profile_is_hertzian_within_10_percent_of_p0_inside_0_8a(results, delta):
    """Ring averages of fn − p0 sqrt(1 − r²/a²) within 0.1 p0 for r < 0.8 a."""
    r = results[0.2][delta]
    print(f"h = 0.2 mm, Δ = {delta}: ring error {100 * r['ring_err']:.1f} % of p0, nodal rms "
          f"{100 * r['rms_err']:.1f} %")
    assert r["ring_err"] < 0.10


def test_errors_fall_under_mesh_refinement(results):
    """From h = 0.4 to 0.2 mm the mean (over both Δ) errors of P, a³ and the nodal pressure
    profile (rms) all decrease."""
    def mean(h, key):
        return np.mean([abs(results[h][d][key]) for d in PEER])

    for key in ("P_err", "a3_err", "rms_err"):
        print(key, {h: f"{100 * mean(h, key):.2f} %" for h in MESHES})
        assert mean(0.2, key) < mean(0.4, key), key
