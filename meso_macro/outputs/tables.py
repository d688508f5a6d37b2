"""The output table: every dataset and attribute of every stage's artifact
(:mod:`meso_macro.outputs`; the row types in :mod:`.rows`, the ``when`` conditions in
:mod:`.conditions`, the protocol and ensemble rows in :mod:`.history`).

Shape symbols: ``L`` normal-stress levels, ``K`` realizations, ``M`` sliding points, ``T``
steps (FE steps; in ``loc.h5`` those used after ``localize.subsample``), ``n`` mesh nodes,
``m`` cells, ``c`` contact candidates, ``F`` stored displacement fields, ``I`` Newton
iterations of the whole run, ``n_top``/``n_sym`` nodes of the top face/symmetry plane, ``s``
the lattice side (``surface.n``), ``c'`` candidates that touch at some step, ``N`` asperities
of the surface (``s^2`` on the lattice, the summits of a height map), ``ny, nx`` pixels of a
height map, ``P`` asperities a patch or the zone places, ``Q`` map times (A, B, C and
``localize.map_time`` if set), ``cy, cx`` cells of a patch/zone grid, ``B`` radial bins,
``J`` the levels ``nft.model: auto`` judges, ``Kp`` the realizations the history protocols
ran on (``nft.protocol_realizations``).
``{point}`` in a name stands for each evaluation point of ``localize.points``, ``{form}`` for
each fitted form of :data:`FORMS` (``<sliding>-<stiffness>``; a form the data refuse holds no
datasets, only its attribute ``refused``).

Localize takes its surface from the nft artifact's config when ``--nft`` is given (the loop
checks it equals this config's).
"""

from __future__ import annotations

from . import history
from .rows import Attribute, Output, _o

#: The forms ``mmc fit`` fits side by side, as named in ``fit.h5`` ``forms/``; the one list
#: (:data:`meso_macro.fit.identify.FORMS` is derived from it).
FORMS = ("table-kt", "table-constant", "exp-kt", "exp-constant")

_HEIGHT_MAP = "surface.source!=gaussian"
#: The BEM solved a map (nft.model bem, or auto, which judges with a BEM on realization 0).
_BEM_MAP = "surface.source!=gaussian | nft.model!=gw"
#: A BEM campaign (auto: only when it chose bem, the nft.h5 root attribute ``model``): the
#: nft.h5 ``bem/`` group and the BEM maps of a point localization on it.
_BEM_LOC = "nft.model!=gw"
#: Light levels: a campaign (GW or BEM) with nft.light_contacts (Ll = 0 when its lowest level
#: lies at or below the load of nft.light_contacts).
_LIGHT = "nft.light_contacts!=0"
#: The law's rate terms fitted: fit.rate on (with auto also when the nft.h5 has the rate
#: protocols, which the config alone does not tell).
_RATE = "fit.rate=on"
#: A GW point localization on a surface with rate effects: driven in time
#: (:mod:`meso_macro.localization.time_point`).
_TIME_LOC = ("material.viscoelastic & nft.model=gw | material.junction=rate_state & "
             "nft.model=gw")
#: A point localization (GW or BEM) on a surface with rate effects: driven in time
#: (docs/model.md §8.9, §8.10).
_TIME_PEAKS = "material.viscoelastic | material.junction=rate_state"
#: A BEM point localization driven in time (docs/model.md §8.10).
_TIME_BEM = ("material.viscoelastic & nft.model!=gw | material.junction=rate_state & "
             "nft.model!=gw")

NFT = (
    _o("fn", "MPa", "(L,)", "normal stress levels", ["fit"]),
    _o("u", "mm", "(M,)", "sliding displacement of the flat along +x", ["fit"]),
    _o("ft", "MPa", "(L, K, M)", "friction stress (level, realization, u)",
       optional_for=["fit"]),
    _o("sr", "-", "(L, K, M)", "real contact ratio Sr = sum A_i / Aa", optional_for=["fit"]),
    _o("ft_mean", "MPa", "(L, M)", "realization mean of ft", ["fit"]),
    _o("ft_std", "MPa", "(L, M)", "realization standard deviation of ft (ddof 1)",
       optional_for=["fit"]),
    _o("mu_ss", "-", "(L, K)", "steady friction coefficient ft(u_max) / fn", ["fit"]),
    _o("kn", "MPa/mm", "(L, K)", "normal contact stiffness: GW sum 2 E* a_i / Aa; BEM "
       "-dfn/d(mean gap), inf in full contact", ["fit"], dtype="inf"),
    _o("kt", "MPa/mm", "(L, K)", "tangential contact stiffness: GW sum 8 G* a_i / Aa; "
       "BEM the stick stiffness of the pressed contact (initial slope of ft(u)), inf in full "
       "contact", ["fit"], dtype="inf"),
    _o("d", "mm", "(L, K)", "flat position above the mean plane of the heights (BEM: the "
       "mean gap, the same)"),
    _o("sr_mean", "-", "(L, M)", "realization mean of sr"),
    _o("sr_std", "-", "(L, M)", "realization standard deviation of sr (ddof 1)"),
    _o("mu_ss_mean", "-", "(L,)", "realization mean of mu_ss"),
    _o("mu_ss_std", "-", "(L,)", "realization standard deviation of mu_ss (ddof 1)"),
    _o("kn_mean", "MPa/mm", "(L,)", "realization mean of kn", dtype="inf"),
    _o("kt_mean", "MPa/mm", "(L,)", "realization mean of kt", dtype="inf"),
    _o("d_mean", "mm", "(L,)", "realization mean of d"),
    _o("n_contact", "-", "(L, K)", "asperities in contact (BEM: pixels carrying pressure)"),
    _o("delta_max", "mm", "(L, K)", "compression of the highest asperity (BEM: highest "
       "point of the map above d)"),
    _o("seeds", "-", "(K, 2)", "(seed, realization) key of each realization"),
    _o("surface/x", "mm", "(N,)", "asperity position x (realization 0)"),
    _o("surface/y", "mm", "(N,)", "asperity position y"),
    _o("surface/z", "mm", "(N,)", "asperity height about the mean plane"),
    _o("surface/beta", "mm", "(N,)", "asperity tip radius"),
    _o("surface/heights", "mm", "(ny, nx)", "levelled height map the summits were found on "
       "(attributes dx, dy); with nft.model bem or auto the very map the BEM solved "
       "(realization 0; the lattice: its paraboloid caps on nft.bem.pixels per side)",
       when=_BEM_MAP),
    _o("surface/filled", "-", "(ny, nx)",
       "1: missing point or spike, interpolated (no summit touches it)", when=_HEIGHT_MAP),
    _o("bem/radius_px", "-", "(L, K)", "BEM: mean contact-spot radius in pixels at the end of "
       "sliding, sqrt(contact pixels / (pi spots)); below 3 at the lowest level nft warns "
       "(nft.bem.pixels); auto: only when it chose bem", when=_BEM_LOC),
    _o("bem/iterations", "-", "(L, K)", "BEM: iterations of the normal solve; auto: only "
       "when it chose bem", when=_BEM_LOC),
    _o("bem/full_contact", "-", "(L, K)", "BEM: 1 where every pixel touches (Sr = 1, "
       "ft = tau for u > 0, kn = kt = inf: a rigid interface); auto: only when it chose bem",
       when=_BEM_LOC),
    _o("auto/gw_vs_bem", "-", "(J, 4)", "nft.model auto on realization 0: rows the judged "
       "levels (the lowest, fit.fn_ref, the highest; attribute fn), columns Sr, steady ft, kn, "
       "kt of GW over the BEM's (GW's kn, kt with the periodic cell's term, docs/model.md "
       "§6.7)", when="nft.model=auto"),
    _o("auto/sr", "-", "(J, 2)", "auto: Sr at u_max at the judged levels, columns GW, BEM",
       when="nft.model=auto"),
    _o("auto/ft", "MPa", "(J, 2)", "auto: ft at u_max at the judged levels, columns GW, BEM",
       when="nft.model=auto"),
    _o("auto/kn", "MPa/mm", "(J, 2)", "auto: kn at the judged levels, columns GW (with the "
       "cell's term), BEM", when="nft.model=auto", dtype="inf"),
    _o("auto/kt", "MPa/mm", "(J, 2)", "auto: kt at the judged levels, columns GW (with the "
       "cell's term), BEM", when="nft.model=auto", dtype="inf"),
    _o("auto/tolerance", "-", "(J, 4)", "auto: the tolerance of each ratio, "
       "max(nft.model_tol, the BEM's estimated error of the quantity); NaN: not estimated",
       when="nft.model=auto", dtype="nan"),
    *(_o("error/" + n, "-", "(L,)", f"estimated relative error of each level's {what} (the "
         "value the fit uses; attribute method: how it is estimated; NaN: not estimated): GW "
         "the standard error of the realization mean, BEM the grid error (docs/model.md §6.6)",
         optional_for=["fit"], dtype="nan") for n, what in (
        ("sr", "Sr at u_max"), ("ft_ss", "steady ft (ft at u_max)"), ("kn", "kn"),
        ("kt", "kt"))),
    *(_o(f"bem/{g}/{n}", u, sh, f"BEM: {what} ({doc})", when=_BEM_LOC, dtype=dt)
      for g, sh, doc in (
          ("grid", "(L, K)", "the campaign grid's raw value; the top-level datasets hold the "
           "extrapolated ones when nft.bem.extrapolate"),
          ("companion", "(L, K)", "on the companion grid, attribute companion_ratio of bem/ "
           "its pixel over the campaign's"))
      for n, u, what, dt in (("sr", "-", "Sr at u_max", ""), ("ft_ss", "MPa", "ft at u_max", ""),
                             ("kn", "MPa/mm", "kn", "inf"), ("kt", "MPa/mm", "kt", "inf"))),
    *(_o(f"bem/grid_error/{n}", "-", "(L,)", f"BEM: estimated relative error of the campaign "
         f"grid's raw {n} (realization mean; NaN: not estimated)", when=_BEM_LOC, dtype="nan")
      for n in ("sr", "ft_ss", "kn", "kt")),
    *history.NFT,
    *history.NFT_TIME,
    *(_o("light/" + n, u, sh, doc, optional_for=["fit"], when=_LIGHT) for n, u, sh, doc in (
        ("fn", "MPa", "(Ll,)", "light levels below min(nft.fn), increasing; Ll = 0 when the "
         "levels reach that load (docs/model.md §1.7; the BEM: its extrapolated values)"),
        ("ft_mean", "MPa", "(Ll, M)", "realization mean of ft at the light levels"),
        ("ft_std", "MPa", "(Ll, M)", "realization standard deviation of ft (ddof 1)"),
        ("sr", "-", "(Ll, K)", "real contact ratio at u_max (full sliding)"),
        ("kn", "MPa/mm", "(Ll, K)", "normal contact stiffness"),
        ("kt", "MPa/mm", "(Ll, K)", "tangential contact stiffness"),
        ("d", "mm", "(Ll, K)", "flat position"),
        ("n_contact", "-", "(Ll, K)", "asperities in contact"))),
    *(_o("light/grid/" + n, u, "(Ll, K)", f"BEM: {what} at the light levels, the campaign "
         "grid's raw value (light/ holds the extrapolated ones when nft.bem.extrapolate)",
         optional_for=["fit", "localize"], when=f"{_LIGHT} & {_BEM_LOC}", dtype=dt)
      for n, u, what, dt in (("sr", "-", "Sr at u_max", ""), ("ft_ss", "MPa", "ft at u_max", ""),
                             ("kn", "MPa/mm", "kn", "inf"), ("kt", "MPa/mm", "kt", "inf"))),
)

#: Measures of a fit written both for the selected form (top level) and per form (forms/).
_FIT_MEASURES = {
    "rms": ("MPa", "(L,)", "RMS of macro - meso curve along u, per level"),
    "rms_rel": ("-", "(L,)", "rms / ft_ss_meso"),
    "steady_err": ("-", "(L,)", "steady-window mean of the macro curve / ft_ss_meso - 1"),
    "slope_ratio": ("-", "(L,)", "initial slope of the macro curve alpha_t(fn) / the NFT's kt"),
}


def _fit_row(name: str, prefix: str = "") -> Output:
    return _o(prefix + name, *_FIT_MEASURES[name])


FIT = (
    _o("fn", "MPa", "(L,)", "normal-stress levels of the NFT (fem: the range the law was "
       "identified on, law/n_outside_nft_range)", optional_for=["fem"]),
    _o("u", "mm", "(M,)", "sliding path of the NFT"),
    _o("ft_ss_meso", "MPa", "(L,)",
       "mean steady friction stress of the NFT (mean over the steady window)"),
    _o("ft_ss_macro", "MPa", "(L,)", "sliding stress T(fn) of the macro law at the levels"),
    _o("ft_meso_ref", "MPa", "(M,)", "mean NFT curve at fn_ref"),
    _o("ft_macro_ref", "MPa", "(M,)", "macro law driven at fn_ref along u"),
    _fit_row("rms"),
    _o("ft_meso", "MPa", "(L, M)", "mean NFT curve per level"),
    _o("ft_macro", "MPa", "(L, M)", "macro law driven at each level along u"),
    _o("R_macro", "-", "(L, M)", "normal-sliding ratio of the macro law per level"),
    _o("ft_meso_std", "MPa", "(L, M)",
       "realization std of the NFT curves (written when nft.h5 has ft_std)"),
    _o("mu_ss_meso", "-", "(L,)", "ft_ss_meso / fn"),
    _o("mu_ss_meso_std", "-", "(L,)", "realization std of the steady-window mean ft / fn"),
    _o("mu_ss_macro", "-", "(L,)", "T(fn) / fn"),
    _o("mu_ss_nft", "-", "(L,)", "realization mean of the NFT's mu_ss"),
    _fit_row("rms_rel"),
    _fit_row("steady_err"),
    _fit_row("slope_ratio"),
    _o("alpha_t_levels", "MPa/mm", "(L,)",
       "tangential stiffness alpha_t(fn) of the macro law at the levels"),
    _o("se", "MPa", "(L,)",
       "standard error of each level's mean curve (the fit weights the level by 1/se)"),
    _o("kn", "MPa/mm", "(L,)", "realization mean NFT normal stiffness (inf: BEM full "
       "contact; the law uses 1/(1/kn + 1/k_max))", dtype="inf"),
    _o("kt", "MPa/mm", "(L,)", "realization mean NFT tangential stiffness (inf: BEM full "
       "contact; the law uses 1/(1/kt + 1/k_max))", dtype="inf"),
    _o("fitted", "-", "(L,)", "1: the level is in the least squares of alpha_t, r; 0: its "
       "stick-to-slip rise is resolved by fewer than 4 points of nft.u (a BEM level near or "
       "in full contact); its T and kt stay table knots"),
    _o("errors/T", "MPa", "(L,)", "absolute estimated error (1 estimated error) of the NFT's "
       "sliding stress T at the levels: nft.h5 error/sr times tau Sr (without nft.h5 sr: "
       "error/ft_ss times ft_ss_meso); attribute method: how it was estimated (nft.h5); NaN: "
       "not estimated (e.g. an nft.h5 without error/)", dtype="nan"),
    _o("errors/mu_ss", "-", "(L,)", "absolute estimated error of the NFT's steady mu_ss "
       "(mu_ss_nft): nft.h5 error/ft_ss times mu_ss_nft; attribute method; NaN: not "
       "estimated", dtype="nan"),
    _o("forms/{form}/ft_macro", "MPa", "(L, M)", "macro law of this form at each level"),
    _o("forms/{form}/ft_ss_macro", "MPa", "(L,)", "T(fn) of this form"),
    *(_fit_row(n, "forms/{form}/") for n in ("rms", "rms_rel", "steady_err", "slope_ratio")),
    _o("forms/{form}/alpha_t_levels", "MPa/mm", "(L,)",
       "tangential stiffness alpha_t(fn) of this form at the levels"),
    *history.FIT,
    *(_o("rate/" + n, u, sh, d, when=_RATE) for n, u, sh, d in (
        ("v", "mm/s", "(V,)", "steady sliding speeds of the NFT (nft.h5 rate/v)"),
        ("ft_ss_meso", "MPa", "(L, V)", "the NFT's steady friction stress (rate/ft_ss)"),
        ("ft_ss_macro", "MPa", "(L, V)", "the fitted law's steady stress g(V) F_ss(V) "
         "T(fn)/tau (docs/model.md §8.4)"),
        ("t_hold", "s", "(H,)", "hold times of the NFT's slide_hold_slide"),
        ("peak_meso", "MPa", "(L, H)", "the NFT's static peak after each hold"),
        ("peak_macro", "MPa", "(L, H)", "the fitted law's peak along the same history"),
        ("step_peak_meso", "MPa", "(L,)", "the NFT's peak |ft| after the velocity step up"),
        ("step_peak_macro", "MPa", "(L,)", "the fitted law's, along the same history"),
        ("step_length_meso", "mm", "(L,)", "the NFT's decay length after the step up: slip "
         "from the peak to where |ft| - ft(10 v) falls to 1/e of its peak value"),
        ("step_length_macro", "mm", "(L,)", "the fitted law's decay length"))),
    _o("errors/rate_mu_ss", "-", "(L,)", "largest |macro/meso - 1| of the steady stress over "
       "the NFT's speeds (target 2 %)", when=_RATE),
    _o("errors/rate_peak", "-", "(L,)", "largest |macro/meso - 1| of the peak after a hold "
       "over the hold times (target 3 %)", when=_RATE),
    _o("errors/rate_step", "-", "(L, 2)", "|macro/meso - 1| of the velocity-step peak and of "
       "its decay length (target 5 %)", when=_RATE),
)

FEM = (
    _o("mesh/nodes", "mm", "(n, 3)", "undeformed node coordinates; pole at the origin, centre "
       "(0, 0, R), top face z = R, plate z = 0", ["localize"]),
    _o("mesh/cells", "-", "(m, 8)", "hexahedra, VTK ordering", ["localize"], dtype="int"),
    _o("mesh/contact_nodes", "-", "(c,)", "node numbers of the contact candidates",
       ["localize"], dtype="int"),
    _o("mesh/contact_area", "mm^2", "(c,)",
       "tributary area projected on the plate (half model: symmetry-plane nodes half)"),
    _o("mesh/top", "-", "(n_top,)", "nodes of the pressed top face"),
    _o("mesh/symmetry", "-", "(n_sym,)", "nodes on the symmetry plane y = 0"),
    _o("time", "s", "(T,)", "step times; pressing on [0, t_press], then sliding", ["localize"]),
    _o("press", "mm", "(T,)", "pressing displacement of the top face"),
    _o("plate_x", "mm", "(T,)", "plate position along +x", ["localize"]),
    _o("force", "N", "(T, 3)", "force of the plate on the whole hemisphere (half model: x and "
       "z doubled, y = 0); x friction, z normal", ["localize"]),
    _o("contact/fn", "MPa", "(T, c)", "normal stress at the candidates", ["localize"]),
    _o("contact/ft", "MPa", "(T, c, 2)", "friction stress on the rubber", ["localize"]),
    _o("contact/u", "mm", "(T, c, 2)", "tangential displacement of the plate relative to the "
       "node, X e_x - (u_x, u_y)", ["localize"]),
    _o("contact/R", "-", "(T, c)", "normal-sliding ratio (Coulomb: |ft|/(mu fn))"),
    _o("contact/p", "mm", "(T, c)", "penetration -(z + u_z)"),
    _o("contact/velocity", "mm/s", "(T, c, 2)",
       "sliding velocity du/dt (backward differences; 0 at step 0)"),
    _o("contact/n_stick", "-", "(T,)", "touching candidates that stick"),
    _o("contact/n_slip", "-", "(T,)", "touching candidates that slip"),
    _o("contact/n_contact", "-", "(T,)", "candidates with fn > 0"),
    _o("contact/area", "mm^2", "(T,)",
       "apparent contact area of the whole body (tributary areas of touching nodes)"),
    _o("newton/iterations", "-", "(T,)", "Newton corrections per step"),
    _o("newton/residual", "-", "(T,)", "final force residual relative to the contact reaction"),
    _o("newton/history", "-", "(I,)", "relative residuals of every iteration"),
    _o("newton/history_offsets", "-", "(T + 1,)", "step k: history[offsets[k]:offsets[k+1]]"),
    _o("newton/cutbacks", "-", "(T,)", "failed attempts before the step"),
    _o("newton/wall", "s", "(T,)", "wall time of the step"),
    _o("phase", "-", "(T,)", "phase of each step: 0 press (and step 0), 1 slide, 2 hold "
       "(plate at rest, no plate motion; the law's F recovers over the real time step)",
       when="fem.protocol=slide_hold_slide"),
    _o("holds", "s", "(H,)", "the hold times fem.holds, in the order held",
       when="fem.protocol=slide_hold_slide"),
    _o("displacement", "mm", "(F, n, 3)", "nodal displacements at the steps displacement_steps",
       when="fem.field_every"),
    _o("displacement_steps", "-", "(F,)", "step numbers of the displacement fields",
       when="fem.field_every"),
)

def _placement(prefix: str, when: str) -> tuple[Output, ...]:
    """The datasets patch and zone share (``stages.localize._write_placement``)."""
    rows = (
        ("map_times", "s", "(Q,)", "the map times: A, B, C (and localize.map_time)"),
        ("map_steps", "-", "(Q,)", "their step indices"),
        ("x", "mm", "(P,)", "asperity positions x"),
        ("y", "mm", "(P,)", "asperity positions y"),
        ("beta", "mm", "(P,)", "tip radius of each asperity (float32)"),
        ("delta_beta", "-", "(Q, P)", "A_i / (pi beta_i^2) = delta_i / beta_i of each asperity "
         "at the map times (float32)"),
        ("state", "-", "(Q, P)", "0 open, 1 stick, 2 slip at the map times"),
        ("cell_x", "mm", "(cx,)", "cell centres along x"),
        ("cell_y", "mm", "(cy,)", "cell centres along y"),
        ("sr_map", "-", "(Q, cy, cx)", "real contact ratio per cell (NaN: no cell)"),
        ("ft_map", "MPa", "(Q, cy, cx, 2)", "friction stress per cell"),
        ("fn_map", "MPa", "(Q, cy, cx)", "normal stress per cell"),
        ("profile_r", "mm", "(B,)", "radius of the profile bins (centres)"),
        ("sr_profile", "-", "(Q, B)", "sr averaged over the cells in each radial bin"),
        ("ft_profile", "MPa", "(Q, B, 2)", "ft averaged over the cells in each radial bin"),
        ("fn_profile", "MPa", "(Q, B)", "fn averaged over the cells in each radial bin"),
        ("real_area", "mm^2", "(T,)", "real contact area sum A_i"),
        ("n_contact", "-", "(T,)", "asperities in contact"))
    return tuple(_o(prefix + n, u, sh, d, when=when) for n, u, sh, d in rows)


_PATCH, _ZONE = "localize.mode=patch", "localize.mode=zone"

LOCALIZE = (
    _o("time", "s", "(T,)", "FE step times used (every localize.subsample-th and the last)"),
    _o("asperity_xy", "mm", "(N, 2)", "summit positions of the height map: the maps' points",
       when=_HEIGHT_MAP),
    _o("points/{point}/time", "s", "(T,)", "the same step times"),
    _o("points/{point}/fn", "MPa", "(T,)", "FE normal stress at the point's node"),
    _o("points/{point}/u", "mm", "(T, 2)", "FE tangential displacement at the node"),
    _o("points/{point}/ft_meso", "MPa", "(T, 2)",
       "mesoscale friction stress of the asperities driven by fn(t), u(t) (a BEM NFT: u(t) "
       "or ft(t) per step, drive)"),
    _o("points/{point}/ft_macro", "MPa", "(T, 2)", "the FE's own friction stress at the node"),
    _o("points/{point}/sr", "-", "(T,)", "real contact ratio of the driven surface"),
    _o("points/{point}/d", "mm", "(T,)", "flat position solving fn(d) = fn(t)"),
    _o("points/{point}/map_times", "s", "(3,)", "characteristic times A, B, C of the maps"),
    _o("points/{point}/map_steps", "-", "(3,)", "their step indices"),
    _o("points/{point}/maps", "-", "(3, s, s)",
       "A_i / (pi beta^2) = delta_i / beta on the s x s lattice at A, B, C (height maps: "
       "(3, N), delta_i / beta_i per summit of asperity_xy; a BEM NFT: (3, ny, nx), 1 where "
       "the BEM pressure is positive, 0 elsewhere, attributes dx, dy)"),
    _o("points/{point}/pressure", "MPa", "(3, ny, nx)", "BEM NFT: contact pressure on the grid "
       "at A, B, C (attributes dx, dy); written when the nft.h5 model is bem", when=_BEM_LOC),
    _o("points/{point}/state", "-", "(3, ny, nx)", "BEM NFT: 0 open, 1 stick, 2 slip per pixel "
       "at A, B, C", when=_BEM_LOC),
    _o("points/{point}/hold_pressure", "MPa", "(H, ny, nx)", "BEM NFT, rate effects on "
       "(driven in time): contact pressure on the grid at the static peaks after each hold "
       "(hold_steps; attributes dx, dy)", when=_TIME_BEM),
    _o("points/{point}/hold_state", "-", "(H, ny, nx)", "BEM NFT, rate effects on: 0 open, "
       "1 stick, 2 slip per pixel at those peaks (a rate-and-state point sticks when it slips "
       "at less than 1 % of the flat's speed over the step)", when=_TIME_BEM),
    _o("points/{point}/drive", "-", "(T,)", "BEM NFT: what drove the surface at each step, "
       "b'displacement' (the node's u) or b'traction' (the node's ft, the flat's slide the "
       "unknown: where the interface is rigid for the FE, kt_meso > 10 alpha_t; docs/model.md "
       "§6.8); out of contact b'displacement'", when=_BEM_LOC),
    _o("points/{point}/u_meso", "mm", "(T, 2)", "BEM NFT: the flat's position in the node's "
       "frame (u at the first step of contact plus the slide since; equal to u while "
       "displacement-driven from contact on; out of contact u)", when=_BEM_LOC),
    _o("points/{point}/carry_ft", "-", "(T,)", "BEM NFT: the ratio ft_meso was carried by to "
       "the NFT's zero-pixel values, ft_ss / bem/grid/ft_ss of nft.h5 at the step's fn "
       "(docs/model.md §6.8); ones when not carried (attribute carried)", when=_BEM_LOC),
    _o("points/{point}/carry_sr", "-", "(T,)", "BEM NFT: the ratio sr was carried by, Sr / "
       "bem/grid/sr at the step's fn; ones when not carried", when=_BEM_LOC),
    _o("points/{point}/carry_u", "-", "(T,)", "BEM NFT: the factor on the grid's slide "
       "increments, (kt / ft_ss) / (bem/grid/kt / bem/grid/ft_ss) at the step's fn (the NFT's "
       "initial stiffness kept; docs/model.md §6.8); ones when not carried", when=_BEM_LOC),
    *(_o(f"points/{{point}}/{n}", u, sh, d, when=_TIME_PEAKS) for n, u, sh, d in (
        ("hold_steps", "-", "(H,)", "rate effects on (driven in time, GW or BEM): the step of "
         "the static peak max |ft_meso| over the sliding after each hold (fem.h5 phase; H = 0 "
         "without holds)"),
        ("hold_times", "s", "(H,)", "their times"),
        ("peak_meso", "MPa", "(H,)", "|ft_meso| at those steps"),
        ("peak_macro", "MPa", "(H,)", "|ft_macro| (the FE's) at those steps"))),
    *(_o(f"points/{{point}}/{n}", u, sh, d, when=_TIME_LOC) for n, u, sh, d in (
        ("map_state", "-", "(3 + H, s, s)", "0 open, 1 stick, 2 slip per asperity at A, B, C "
         "and the peaks after each hold (slip: its force grew by less than half its relaxed "
         "elastic increment 8 G* a |du| over the step; height maps: (3 + H, N))"),
        ("hold_maps", "-", "(H, s, s)", "delta_i / beta at the peaks after each hold, as maps "
         "(height maps: (H, N))"))),
    _o("field/candidates", "-", "(c',)", "candidate indices of the nodes that touch",
       when="localize.all_nodes"),
    _o("field/nodes", "-", "(c',)", "their node numbers", when="localize.all_nodes"),
    _o("field/xy", "mm", "(c', 2)", "their undeformed positions", when="localize.all_nodes"),
    _o("field/sr", "-", "(T, c')", "real contact ratio at every touching node",
       when="localize.all_nodes"),
    _o("field/ft_meso", "MPa", "(T, c', 2)", "mesoscale friction stress at every touching node",
       when="localize.all_nodes"),
    _o("field/closure_history", "-", "(c',)", "loop-closure error over the history per node",
       when="localize.all_nodes"),
    _o("field/closure", "-", "(c',)", "mean |ft_meso - ft_macro| / mean |ft_macro| over the "
       "closure window of steady sliding (realization: all: the mean's, the law's part); NaN "
       "for nodes not in contact over all of it",
       when="localize.all_nodes"),
    _o("field/map_steps", "-", "(3,)", "step indices of the characteristic times",
       when="localize.all_nodes"),
    _o("field/carry_ft", "-", "(T, c')", "BEM NFT: the ratio each node's ft_meso was carried "
       "by (as points/{point}/carry_ft); ones when not carried",
       when="localize.all_nodes & " + _BEM_LOC),
    _o("field/carry_sr", "-", "(T, c')", "BEM NFT: the ratio each node's sr was carried by; "
       "ones when not carried", when="localize.all_nodes & " + _BEM_LOC),
    _o("field/carry_u", "-", "(T, c')", "BEM NFT: the factor on each node's slide increments "
       "(as points/{point}/carry_u); ones when not carried",
       when="localize.all_nodes & " + _BEM_LOC),
    *history.LOCALIZE,
    *_placement("patch/{point}/", _PATCH),
    _o("patch/{point}/time", "s", "(T,)", "the step times", when=_PATCH),
    _o("patch/{point}/sr", "-", "(T,)", "real contact ratio of the patch sum A_i / L^2",
       when=_PATCH),
    _o("patch/{point}/ft_meso", "MPa", "(T, 2)", "friction stress of the patch sum q_i / L^2",
       when=_PATCH),
    _o("patch/{point}/fn_meso", "MPa", "(T,)", "normal stress of the patch sum w_i / L^2",
       when=_PATCH),
    _o("patch/{point}/force_meso", "N", "(T, 3)", "(sum q_x, sum q_y, sum w)", when=_PATCH),
    _o("patch/{point}/force_fem", "N", "(T, 3)", "the FE tractions interpolated at the "
       "asperity sites and summed times the area per asperity", when=_PATCH),
    *_placement("zone/", _ZONE),
    _o("zone/force_meso", "N", "(Q, 3)", "force of the plate on the whole body from the "
       "asperities (sum q_x, sum q_y, sum w) at the map times", when=_ZONE),
    _o("zone/force_fem", "N", "(Q, 3)", "fem.h5 force at the map times", when=_ZONE),
    _o("zone/force_meso_history", "N", "(T, 3)", "force_meso at every step", when=_ZONE),
    _o("zone/force_fem_history", "N", "(T, 3)", "fem.h5 force at every step", when=_ZONE),
    _o("zone/fem_xy", "mm", "(c', 2)",
       "contact nodes that touch at some step (half model: y >= 0)", when=_ZONE),
    _o("zone/fem_fn", "MPa", "(Q, c')", "their fn at the map times", when=_ZONE),
)

#: Every stage's datasets, in the order of the loop.
OUTPUTS: dict[str, tuple[Output, ...]] = {"nft": NFT, "fit": FIT, "fem": FEM,
                                          "localize": LOCALIZE}

#: Attributes of groups/datasets: those downstream stages read (the fitted law: docs/model.md §2's
#: parameters) and a few the artifacts document (the range honesty of fem, the surface).
ATTRIBUTES: dict[str, tuple[Attribute, ...]] = {
    "nft": (*history.NFT_TIME_ATTRIBUTES,
            Attribute("/", "model", "-", "the mesoscale model the campaign ran on: gw | bem",
                      optional_for=("localize",)),
            Attribute("surface", "source", "-", "surface.source of the NFT"),
            Attribute("surface", "count", "-", "asperities N of realization 0"),
            Attribute("surface/heights", "dx", "mm", "pixel size along x", when=_BEM_MAP),
            Attribute("surface/heights", "dy", "mm", "pixel size along y", when=_BEM_MAP),
            Attribute("auto", "choice", "-", "nft.model auto: the model chosen, gw | bem",
                      when="nft.model=auto")),
    "fit": tuple(Attribute("params", k, u, d, ("fem",)) for k, u, d in (
        ("alpha_n", "MPa/mm", "normal contact stiffness alpha_n = kn(fn_ref)"),
        ("alpha_t", "MPa/mm", "tangential elastic stiffness"),
        ("r", "1/mm", "evolution rate of the normal-sliding ratio R"),
        ("b", "1/MPa", "pressure sensitivity of T(fn) = tau (1 - exp(-b fn))"),
        ("tau", "MPa", "shear strength of an asperity contact")))
        + (Attribute("params", "evolution", "-", "U(R): cot | log", optional_for=("fem",)),
           Attribute("params", "fn_ref", "MPa", "reference normal stress of the fit"),
           Attribute("params", "sliding", "-", "form of T(fn): table | exp",
                     optional_for=("fem",)),
           Attribute("params", "stiffness", "-", "form of alpha_t(fn): kt | constant",
                     optional_for=("fem",)),
           Attribute("params", "fn_levels", "MPa", "abscissae of the law's tables",
                     when="fit.sliding=table | fit.stiffness=kt", optional_for=("fem",)),
           Attribute("params", "T_levels", "MPa", "sliding stress T at fn_levels",
                     when="fit.sliding=table", optional_for=("fem",)),
           Attribute("params", "alpha_t_levels", "MPa/mm", "alpha_t at fn_levels",
                     when="fit.stiffness=kt", optional_for=("fem",)),
           Attribute("params", "alpha_t_scale", "-", "alpha_t_levels / kt",
                     when="fit.stiffness=kt"),
           Attribute("params", "k_max", "MPa/mm", "rigid-interface stiffness in series "
                     "with kn and kt (fit.k_max)"))
        + tuple(Attribute("params", k, u, d, when=_RATE, optional_for=("fem",))
                for k, u, d in (
            ("kappa", "MPa/mm", "rate terms (docs/model.md §8.3): softening of F per unit "
             "plastic slip"),
            ("xi", "MPa/s", "recovery rate of F at rest"),
            ("F_s", "MPa", "static strength (T = g F T_0(fn)/tau)"),
            ("F_k", "MPa", "kinetic strength"),
            ("rate_c", "-", "direct rate coefficient c of g(V) = 1 + c ln((V + V_r)/V_0), "
             "V the plastic sliding speed (§8.4)"),
            ("rate_v0", "mm/s", "reference speed V_0 of g (the NFT's velocity)"),
            ("rate_vreg", "mm/s", "regularizing speed V_r of g (1e-3 V_0)"),
            ("rate_modes", "MPa, MPa, MPa/mm, MPa/s", "(J - 1, 4): [F_s, F_k, kappa, xi] of "
             "each ageing mode (§8.6), one per NFT hold time; absent: the single mode"))),
    "fem": (Attribute("law", "n_outside_nft_range", "-", "contact node-steps with fn outside "
                      "the NFT's levels (the law extrapolated there)"),
            Attribute("law", "nft_range", "MPa", "(fn_1, fn_L) of fit.h5 fn (NaN: coulomb)"),
            Attribute("law", "n_contact_node_steps", "-", "contact node-steps with fn > 0")),
    "localize": (Attribute("/", "model", "-", "the NFT model localized on (the nft.h5 root "
                           "attribute): gw | bem"),
                 Attribute("points/{point}", "closure", "-",
                           "loop-closure error in steady sliding (meso vs macro; "
                           "localize.realization: all: of the realization mean)"),
                 Attribute("points/{point}", "closure_spread", "-", "std over the "
                           "realizations of their signed closure", when=history.ALL),
                 Attribute("points/{point}", "node", "-", "the FE node of the point"),
                 Attribute("points/{point}", "carried", "-", "BEM NFT: the drive's ft and Sr "
                           "were carried to the NFT's zero-pixel values (nft.bem.extrapolate "
                           "and nft.h5 bem/grid/; docs/model.md §6.8)", when=_BEM_LOC),
                 Attribute("field", "carried", "-", "BEM NFT: the nodes' drives were "
                           "carried (as points/{point})",
                           when="localize.all_nodes & " + _BEM_LOC),
                 Attribute("points/{point}", "xy", "mm", "the requested position"),
                 Attribute("patch/{point}", "n_asperities", "-", "P of the patch",
                           when=_PATCH),
                 Attribute("zone", "n_asperities", "-", "P of the zone", when=_ZONE),
                 Attribute("zone", "half_mirrored", "-", "half model mirrored to y < 0",
                           when=_ZONE)),
}
