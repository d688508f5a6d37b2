"""Test oracles: independent computations the tests compare the library against.

:func:`fd_tangent` (central differences of a law's update, for its consistent tangent),
:func:`dataset_units` (the units of every dataset of an artifact) and
:func:`gw_asperity_law` (the asperity-memory law built from GW asperities directly).
"""

from __future__ import annotations


def fd_tangent(law, p, du, state, scale_u, rel=1e-6):
    """Central differences of ``(ft_x, ft_y, fn)`` w.r.t. ``(Δu_x, Δu_y, p)`` at one point.

    Parameters
    ----------
    law : meso_macro.friction.laws.Law
    p : float
        Penetration (mm).
    du : (2,) increment of u (mm).   state : (n_state,) ``[ft_x, ft_y, R, …]``.
    scale_u : float
        Smallest step scale of the Δu columns (mm); the step is ``rel`` times
        ``max(|Δu_x|, |Δu_y|, scale_u)`` for Δu and ``rel |p|`` for p.

    Returns
    -------
    C : ndarray, shape (3, 3)
        The tangent the law's consistent tangent is checked against.
    """
    import numpy as np

    x0 = np.array([du[0], du[1], p], float)
    scale = np.array([max(abs(du[0]), abs(du[1]), scale_u)] * 2 + [abs(p)])
    st = np.asarray(state, float).reshape(1, -1)

    def f(x):
        fn, ft, _, _ = law.update(np.array([x[2]]), x[:2].reshape(1, 2), st, tangent=False)
        return np.array([ft[0, 0], ft[0, 1], fn[0]])

    C = np.empty((3, 3))
    for j in range(3):
        h = rel * scale[j]
        e = np.zeros(3)
        e[j] = h
        C[:, j] = (f(x0 + e) - f(x0 - e)) / (2 * h)
    return C


def dataset_units(path) -> dict[str, str]:
    """``{name: units}`` of every dataset of the HDF5 file ``path`` (its ``units`` attribute,
    ``""`` where it has none): what the tests compare with :func:`meso_macro.outputs.expected`."""
    import h5py

    out = {}
    with h5py.File(path) as f:
        f.visititems(lambda n, o: out.__setitem__(n, str(o.attrs.get("units", "")))
                     if isinstance(o, h5py.Dataset) else None)
    return out


def gw_asperity_law(z, p, fn_levels, **base):
    """The ``memory="asperity"`` law whose height groups are the asperities ``z`` themselves.

    Parameters
    ----------
    z : (N,) heights, mm.   p : meso_macro.meso.asperities.AsperityParams (uniform ``β``).
    fn_levels : (L,) MPa.   base : the subloading scalars (``alpha_n``, ``alpha_t``, ...).

    Returns
    -------
    (law, d) : the law (``C_j = τπβ/Aa``, ``γ = πτ sqrt(β)/(8G*)``, ``T_l = τ Sr(d_l)``,
        ``kt_l = Σ 8G* a_i/Aa``,
        ``e_l = max z − d_l``) and the flat positions ``d`` (L,) of the levels (mm).
    """
    import math

    import numpy as np

    from meso_macro.friction.laws import make_law
    from meso_macro.meso.normal import solve_d

    z = np.asarray(z, dtype=np.float64)
    fn = np.asarray(fn_levels, dtype=np.float64)
    d = np.array([solve_d(z, float(f), p) for f in fn])
    C = np.full(z.size, p.tau * math.pi * p.beta / p.area)
    T = [float(np.sum(C * np.maximum(z - x, 0.0))) for x in d]
    kt = [float(np.sum(8.0 * p.G_star * np.sqrt(p.beta * np.maximum(z - x, 0.0))) / p.area)
          for x in d]
    law = make_law("subloading", **base, sliding="table", fn_levels=fn.tolist(), T_levels=T,
                   memory="asperity", e_levels=(z.max() - d).tolist(), kt_levels=kt,
                   h_elements=(z.max() - z).tolist(), c_elements=C.tolist(),
                   gamma=math.pi * p.tau * math.sqrt(p.beta) / (8.0 * p.G_star))
    return law, d


def fd_point(update, p, du, h=1e-8):
    """Central differences, step ``h``, of ``(ft_x, ft_y, fn)`` w.r.t. ``(Δu_x, Δu_y, p)``.

    ``update(p, du) -> (fn (1,), ft (1, 2))`` is one point's step of a law (any signature of
    its own bound in the closure).  Returns the (3, 3) tangent.
    """
    import numpy as np

    du = np.asarray(du, float)
    C = np.zeros((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        out = []
        for sgn in (1, -1):
            fn, ft = update(p + sgn * e[2], du + sgn * e[:2])
            out.append(np.r_[ft[0], fn[0]])
        C[:, j] = (out[0] - out[1]) / (2 * h)
    return C
