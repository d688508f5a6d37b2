"""Frictionless pressing of the clamped hemisphere against Hertz and the peer codes.

Closed forms (R = 11 mm, E = 1.5 MPa, ν = 0.49, E* = E/(1 − ν²)):

* force–radius relation ``a³ = 3 P R / (4 E*)``;
* pressure profile ``p(r) = p0 sqrt(1 − r²/a²)``, ``p0 = 3 P / (2 π a²)``;
* the pressing displacement Δ of the clamped top face is not Hertz's approach, so ``P(Δ)`` is
  compared with the peer codes (FElupe and CalculiX, hex edge ≈ 0.2 mm near the pole):
  0.297 N at Δ = 0.10 mm and 1.231 N at Δ = 0.25 mm (whole sphere).

The measure is :func:`meso_macro.fem.hertz.hertz_measure`: the FE contact radius is the one of
the second moment of the pressure (for the Hertz profile ``∫ p r² dA / ∫ p dA = 0.4 a²``, so
``a = sqrt(2.5 Σ fn A r² / Σ fn A)``), and the profile is compared with Hertz's for the FE's
force ring by ring (means over rings of width 0.1 a inside 0.8 a), since the nodal penalty
tractions of the subdivided-tetrahedra hex mesh scatter from node to node; their rms error is
what falls under refinement.
"""

import numpy as np
import pytest

from meso_macro.fem.analysis import Schedule, build_model, run
from meso_macro.fem.contact import auto_contact_radius
from meso_macro.fem.hertz import PEER_FORCE, hertz_measure
from meso_macro.fem.mesh import hemisphere_mesh
from meso_macro.friction.laws import make_law

E, NU, R = 1.5, 0.49, 11.0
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
    for delta in PEER_FORCE:
        k = int(np.argmin(np.abs(hist["press"] - delta)))
        P = hist["force"][k, 2]
        m = hertz_measure(hist["fn"][k], cs.area, cs.r, P, R, E, NU)
        out[delta] = {
            "P": P, "P_err": P / PEER_FORCE[delta] - 1.0,
            "a": m.a_moment, "a3_err": (m.a_moment / m.a_hertz) ** 3 - 1.0,
            "ring_err": m.profile_ring_err, "rms_err": m.profile_rms_err,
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
    """Ring means of fn − p0 sqrt(1 − r²/a²) within 0.1 p0 for r < 0.8 a, with a and p0
    Hertz's for the FE's force: a³ = 3 P R / (4 E*), p0 = 3 P / (2 π a²)."""
    r = results[0.2][delta]
    print(f"h = 0.2 mm, Δ = {delta}: ring error {100 * r['ring_err']:.1f} % of p0, nodal rms "
          f"{100 * r['rms_err']:.1f} %")
    assert r["ring_err"] < 0.10


def test_errors_fall_under_mesh_refinement(results):
    """From h = 0.4 to 0.2 mm the mean (over both Δ) errors of P, a³ and the nodal pressure
    profile (rms) all decrease."""
    def mean(h, key):
        return np.mean([abs(results[h][d][key]) for d in PEER_FORCE])

    for key in ("P_err", "a3_err", "rms_err"):
        print(key, {h: f"{100 * mean(h, key):.2f} %" for h in MESHES})
        assert mean(0.2, key) < mean(0.4, key), key


def test_hertz_measure_of_the_hertz_profile_finds_hertz_radius_and_no_profile_error():
    """Nodes sampling p0 sqrt(1 − r²/a²) itself (one ring of area 2π r dr per node, 20 000
    rings to 1.5 a, a³ = 3 P R / (4 E*)): the second-moment radius sqrt(2.5 Σ fn A r² / Σ fn A)
    is a within 1e-4, and every profile error (nodal, ring mean, rms) is 0 to rounding."""
    P = 1.0
    a = (3 * P * R / (4 * (E / (1 - NU ** 2)))) ** (1 / 3)
    p0 = 3 * P / (2 * np.pi * a ** 2)
    dr = 1.5 * a / 20000
    r = (np.arange(20000) + 0.5) * dr
    fn = np.sqrt(np.clip(1 - (r / a) ** 2, 0, None)) * p0
    m = hertz_measure(fn, 2 * np.pi * r * dr, r, P, R, E, NU)
    assert m.a_hertz == pytest.approx(a, rel=1e-14) and m.p0 == pytest.approx(p0, rel=1e-14)
    assert abs(m.a_err) < 1e-4
    assert m.profile_err < 1e-12 and m.profile_ring_err < 1e-12 and m.profile_rms_err < 1e-12
