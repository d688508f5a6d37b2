"""The config schema as data: every key's default, kind, unit, allowed range and meaning.

:data:`SCHEMA` is a nested dict: one section per stage plus the shared ``surface`` and
``material`` sections, each mapping a key to a :class:`Key` or to a nested dict (a
sub-section).  It is the single place where a key is documented; ``mmc keys`` prints it and the
generated key table (``tools/docs_config.py``, :func:`meso_macro.config.config_doc_markdown`)
is made from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Key:
    """One config key.

    kind : "float" | "int" | "bool" | "str" | "choice" | "floats" | "points" | "times"
        | "float_or_null" | "path" | "int_or_all" | "int_or_auto" | "pairs" (each has its checker in
        :data:`meso_macro.config.check.CHECKERS`)
    """

    default: Any
    kind: str
    unit: str
    doc: str
    lo: float | None = None          # inclusive lower bound
    hi: float | None = None          # inclusive upper bound
    lo_open: bool = False            # lower bound exclusive
    hi_open: bool = False            # upper bound exclusive
    choices: tuple = ()
    min_len: int = 0
    sorted_strict: bool = False


def _f(default, unit, doc, lo=None, hi=None, lo_open=False, hi_open=False):
    return Key(default, "float", unit, doc, lo, hi, lo_open, hi_open)


def _i(default, unit, doc, lo=None, hi=None):
    return Key(default, "int", unit, doc, lo, hi)


# ----------------------------------------------------------------------------------------------
# THE SCHEMA. Each section is a dict key -> Key, or key -> nested dict (a sub-section).
# Stand-in defaults for the paper's lost Table 1 are marked "(stand-in)".
# ----------------------------------------------------------------------------------------------
SCHEMA: dict[str, dict] = {
    "preset": Key("default", "choice", "-",
                  "accuracy/speed preset applied before the file's own values "
                  "(see docs/accuracy.md)", choices=("fast", "default", "fine")),
    "surface": {
        "rz": _f(0.020, "mm", "maximum roughness height Rz; heights are Normal(0, sigma^2), "
                 "sigma = Rz/6 (paper: 20.0 um and 56.5 um); self_affine: rms height Rz/6",
                 0.0, 10.0),
        "beta": _f(0.010, "mm", "asperity tip radius, shared by all asperities (stand-in); "
                   "source gaussian only: a height map gives each summit its own beta_i",
                   0.0, 100.0, lo_open=True),
        "n": _i(100, "-", "lattice side: N = n*n asperities (gaussian); pixels per side of the "
                "map (self_affine)", 1, 5000),
        "side": _f(1.0, "mm", "side L of the apparent area Aa = L*L", 0.0, 1000.0, lo_open=True),
        "seed": _i(0, "-", "seed of numpy's Generator; realization k uses (seed, k)", 0, 2**63 - 1),
        "source": Key("gaussian", "choice", "-", "gaussian: i.i.d. heights on the n x n lattice, "
                      "one tip radius beta; self_affine: summits of a fourier_synthesis map "
                      "(n x n pixels over side^2, sigma = rz/6); file: summits of the scan "
                      "surface.file (one realization)",
                      choices=("gaussian", "self_affine", "file")),
        "file": Key(None, "path", "-", "height map to read (source: file) through "
                    "SurfaceTopography: x3p, datx, MetroPro, sur, opd, plu, di, al3d, frt, npy, "
                    "xyz, ...; relative paths are relative to the config file"),
        "file_lx": Key(None, "float_or_null", "mm", "physical size along x, used only if the "
                       "file has none", lo=0.0, lo_open=True),
        "file_ly": Key(None, "float_or_null", "mm", "physical size along y, used only if the "
                       "file has none", lo=0.0, lo_open=True),
        "file_unit": Key("auto", "choice", "-", "height/length unit, used only if the file has "
                         "none", choices=("auto", "m", "mm", "um", "nm")),
        "detrend": Key("plane", "choice", "-", "levelling of a scan (source: file) by least "
                       "squares: none, height (mean), plane (tilt), curvature (quadratic); "
                       "recorded in surface/repairs", choices=("none", "height", "plane",
                                                               "curvature")),
        "missing": Key("fill", "choice", "-", "missing (masked) points of a scan: fill "
                       "(harmonic interpolation, no summit touches them) or refuse (exit 2); "
                       "never read as height zero", choices=("fill", "refuse")),
        "spikes": _f(10.0, "-", "a scan's points beyond this many robust standard deviations "
                     "(1.4826 MAD) of the levelled heights are spikes, treated as missing; 0: "
                     "off", 0.0, 1e6),
        "lowpass": _f(0.0, "mm", "Gaussian low-pass of the height map before the summit search, "
                      "transfer 1/2 at this wavelength; 0: off", 0.0, 1e6),
        "hurst": _f(0.8, "-", "Hurst exponent H of the self_affine PSD C(q) ~ q^(-2-2H)",
                    0.0, 1.0, lo_open=True, hi_open=True),
        "rms_slope": Key(None, "float_or_null", "-", "self_affine: rescale to this rms slope "
                         "instead of the rms height rz/6", lo=0.0, lo_open=True),
        "short_cutoff": Key(None, "float_or_null", "mm", "self_affine: short-wavelength cutoff; "
                            "null: 16 pixels (side/n); below 16 pixels a warning "
                            "(under-resolved)", lo=0.0, lo_open=True),
        "long_cutoff": Key(None, "float_or_null", "mm", "self_affine: long-wavelength cutoff "
                           "(PSD flat below q = 2 pi/long_cutoff); null: none", lo=0.0,
                           lo_open=True),
    },
    "material": {
        "E": _f(1.5, "MPa", "Young's modulus of the rubber (paper's PDMS)", 0.0, 1e6, lo_open=True),
        "nu": _f(0.49, "-", "Poisson's ratio; must be < 0.5", 0.0, 0.5, hi_open=True),
        "tau": _f(0.4, "MPa", "interfacial shear strength of an asperity contact (stand-in)",
                  0.0, 1e4),
        # ---- friction in time (docs/model.md §8) ----
        "viscoelastic": Key([], "pairs", "MPa, s", "Prony terms [[E_k, t_k], ...] of the "
                            "relaxation modulus E(t) = E + sum E_k exp(-t/t_k) (E the relaxed "
                            "modulus), each E_k > 0 MPa, t_k > 0 s, the t_k distinct; []: "
                            "elastic. Non-empty: the NFT also runs the time protocols, on GW or "
                            "the BEM (docs/model.md §8.7, §8.8)", lo=0.0, lo_open=True),
        "junction": Key("tresca", "choice", "-", "shear strength of an asperity junction: "
                        "tresca = tau; rate_state = tau0 + a ln(v/v0) + b ln(v0 theta/dc) "
                        "(arcsinh-regularized, ageing law; material.rate_state; docs/model.md "
                        "§8.2, §8.8 on GW, §8.10 per BEM contact point)",
                        choices=("tresca", "rate_state")),
        "rate_state": {
            "tau0": Key(None, "float_or_null", "MPa", "junction: rate_state: steady strength "
                        "at the slip speed v0 (required with it)", lo=0.0, lo_open=True),
            "a": Key(None, "float_or_null", "MPa", "junction: rate_state: direct effect "
                     "(required with it)", lo=0.0, lo_open=True),
            "b": Key(None, "float_or_null", "MPa", "junction: rate_state: evolution (ageing) "
                     "effect (required with it)", lo=0.0),
            "v0": Key(None, "float_or_null", "mm/s", "junction: rate_state: reference slip "
                      "speed (required with it)", lo=0.0, lo_open=True),
            "dc": Key(None, "float_or_null", "mm", "junction: rate_state: critical slip "
                      "distance D_c over which a contact's age is renewed (required with it)",
                      lo=0.0, lo_open=True),
        },
    },
    "nft": {
        "fn": Key([0.01, 0.025, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3], "floats", "MPa",
                  "normal stress levels, strictly increasing, each > 0", lo=0.0, lo_open=True,
                  min_len=1, sorted_strict=True),
        "realizations": _i(10, "-", "surface realizations per level (K)", 1, 10000),
        "u_max": _f(0.02, "mm", "sliding distance of the test", 0.0, 100.0, lo_open=True),
        "n_u": _i(201, "-", "sliding points recorded from 0 to u_max (M)", 2, 1_000_000),
        "method": Key("exact", "choice", "-",
                      "exact: sorted slip-onset path (no step error); incremental: the "
                      "time-stepped stick/slip kernel", choices=("exact", "incremental")),
        "light_contacts": _i(10, "-", "also run light levels below min(fn), geometric "
                             "(ratio <= nft.light_ratio) down to the median load at which this many "
                             "asperities touch; the fit's T(fn), kt(fn) tables interpolate "
                             "there instead of extrapolating (nft.h5 light/; docs/model.md "
                             "§7; on the BEM the same levels on its grid and companion); "
                             "0: none", 0, 1_000_000),
        "light_ratio": _f(2.0, "-", "largest ratio of neighbouring light levels (and of the "
                          "highest one to min(fn)); lower it where few asperities touch, "
                          "whose Sr(fn) the table's knots must follow (docs/model.md §7)",
                          1.0, 100.0, lo_open=True),
        "protocol_realizations": Key(1, "int_or_all", "-", "the history protocols run on the "
                                     "first this many realizations (all: every one); their "
                                     "mean is carried to the mean of all realizations by the "
                                     "ratio of the monotone tests' steady stresses (nft.h5 "
                                     "protocols/ attribute realizations; docs/protocols.md)",
                                     1, 100000),
        "velocity": Key(None, "float_or_null", "mm/s", "sliding speed of the time protocols "
                        "(velocity_step, slide_hold_slide, the steady speeds rate/v), run when "
                        "material.viscoelastic or material.junction: rate_state puts rate "
                        "effects on; null: fem.velocity (docs/protocols.md)", lo=0.0,
                        lo_open=True),
        "protocols": Key(True, "bool", "-", "also run the history protocols unload_reload, "
                         "fn_step_up, fn_step_down, turn_90, fn_ramp_down_partial on the "
                         "mesoscale the campaign runs on: GW's incremental kernel or the BEM "
                         "surface's incremental Tresca solver (fit reports the law's error on "
                         "each; docs/protocols.md)"),
        # ---- the mesoscale model (docs/bem.md) ----
        "model": Key("gw", "choice", "-", "mesoscale model of the NFT: gw = Greenwood-Williamson "
                     "(independent Hertz-Mindlin asperities, fast); bem = boundary elements on "
                     "the height map (elastic interaction, Tresca tau on the pressure support); "
                     "auto = GW if its Sr, steady ft, kn and kt are within tolerance of the "
                     "BEM's on realization 0 at the lowest level, fit.fn_ref and the highest, "
                     "else BEM (docs/bem.md)", choices=("gw", "bem", "auto")),
        "model_tol": _f(0.05, "-", "auto: largest relative difference |GW/BEM - 1| of Sr, the "
                        "steady ft, kn and kt (GW's with the periodic cell's term) at the judged "
                        "levels for which GW is kept; the BEM's estimated error of a quantity "
                        "replaces it where larger", 0.0, 10.0, lo_open=True),
        "bem": {
            "pixels": Key(500, "int_or_auto", "-", "BEM of the gaussian lattice: pixels per "
                          "side of the rendered paraboloid caps over surface.side (pixel "
                          "surface.side/pixels; 1000 on a 1 mm side = 1 um); height-map sources "
                          "solve their own map. auto: the pixels (lattice) or the map's "
                          "refinement (height maps) at which the estimated error of Sr at the "
                          "lowest level is at most nft.bem.sr_tol, within the memory (printed "
                          "before the campaign runs)", 16, 16384),
            "tol": _f(1e-4, "-", "BEM solver tolerance (relative residual of the normal and "
                      "tangential solves)", 0.0, 0.1, lo_open=True),
            "extrapolate": Key(True, "bool", "-", "Sr and the steady ft of every level "
                               "extrapolated to zero pixel size from the campaign grid and a "
                               "companion grid (first-order Richardson; the ft(u) rise scaled "
                               "to them); false: the campaign grid's values. The raw values "
                               "stay in nft.h5 bem/grid/, the errors in error/ either way "
                               "(docs/model.md §6.6)"),
            "sr_tol": _f(0.02, "-", "pixels auto: the largest estimated relative error of Sr "
                         "(the value the fit uses) at the lowest level", 0.0, 1.0,
                         lo_open=True, hi_open=True),
        },
    },
    "fit": {
        "fn_ref": _f(0.25, "MPa", "reference normal stress: alpha_n = kn(fn_ref), the start of "
                     "alpha_t and r (fitted over all levels) and the reported alpha_t "
                     "(must be one of nft.fn, or inside their range)", 0.0, 1e4, lo_open=True),
        "evolution": Key("cot", "choice", "-", "U(R): cot = r cot(pi R/2); log = -r ln R",
                         choices=("cot", "log")),
        "substeps": _i(20, "-", "backward-Euler sub-increments per NFT interval when the macro "
                       "law is driven along the NFT's u path (step error < 0.1 % at 20)",
                       1, 10000),
        "memory": Key("auto", "choice", "-", "the law's memory: none = the paper's single "
                      "subloading surface; iwan = the fitted skeleton carried by 16 parallel "
                      "slip elements (Masing unloading and reloading, the asperities' turning); "
                      "asperity = height groups of the GW surface whose capacity and stiffness "
                      "follow the asperities' laws as fn changes (docs/protocols.md); curve = "
                      "iwan's elements on the NFT's own mean curve at each level, with (when "
                      "the NFT ran the protocols) the release of force as T falls and turning "
                      "factors identified from turn_90 (params/turn_levels); auto = "
                      "asperity for a GW NFT, curve for a BEM NFT (fit.h5 params/memory; "
                      "params/fit_memory for curve, whose kernel is iwan)",
                      choices=("auto", "none", "iwan", "asperity", "curve")),
        "steady_window": _f(0.1, "-", "steady friction stress = mean of the NFT mean curve over "
                            "the last steady_window*u_max of sliding (0: the value at u_max)",
                            0.0, 1.0, hi_open=True),
        "sliding": Key("table", "choice", "-", "form of the sliding stress T(fn): table = PCHIP "
                       "of the NFT's full-sliding stresses tau*Sr at the levels (beyond them "
                       "the log-log tangent power law of the end level); exp = "
                       "tau (1 - exp(-b fn)), the paper's. Every form is fitted and compared "
                       "in fit.h5; this one is the law", choices=("table", "exp")),
        "stiffness": Key("kt", "choice", "-", "form of the tangential stiffness alpha_t(fn): "
                         "kt = c * kt(fn), PCHIP of the NFT's kt with one fitted scale c; "
                         "constant = one fitted alpha_t", choices=("kt", "constant")),
        "k_max": Key(None, "float_or_null", "MPa/mm", "rigid-interface stiffness: the NFT's kn "
                     "and kt (alpha_n and the alpha_t table) are taken in series with it, "
                     "1/(1/k + 1/k_max), so a BEM level in full contact (kn = kt = inf) gets "
                     "k_max. null: 1000 material.E / fem.mesh.h_contact (the interface "
                     "compliance then 0.1 % of a contact element's)",
                     lo=0.0, lo_open=True),
        "rate": Key("auto", "choice", "-", "the law's rate and state terms (kappa, xi, F_s, "
                    "F_k and the direct rate term rate_c, docs/model.md §8.3-8.4) identified "
                    "from the NFT's protocols/velocity_step, protocols/slide_hold_slide and "
                    "rate/ft_ss: on, off, or auto = on when the nft.h5 has them",
                    choices=("auto", "on", "off")),
    },
    "fem": {
        "radius": _f(11.0, "mm", "hemisphere radius", 0.0, 1e4, lo_open=True),
        "press": _f(0.25, "mm", "pressing displacement of the top face", 0.0, 1e3),
        "velocity": _f(0.1, "mm/s", "plate sliding velocity (+x)", 0.0, 1e6, lo_open=True),
        "slide": _f(1.0, "mm", "plate sliding distance", 0.0, 1e4),
        "protocol": Key("slide", "choice", "-", "load history after pressing: slide = slide "
                        "fem.slide at fem.velocity; slide_hold_slide = slide fem.slide, then "
                        "for each of fem.holds hold the plate at rest that long (16 steps, no "
                        "plate motion) and slide fem.slide again (docs/model.md §8.5)",
                        choices=("slide", "slide_hold_slide")),
        "holds": Key([1.0, 10.0, 100.0, 1000.0], "floats", "s", "hold times of "
                     "fem.protocol = slide_hold_slide, increasing, held in that order",
                     lo=0.0, lo_open=True, min_len=1, sorted_strict=True),
        "dt": _f(0.1, "s", "initial sliding time step (adaptive: cut back / grown)",
                 0.0, 1e6, lo_open=True),
        "n_press": _i(10, "-", "pressing increments (plate at rest)", 1, 100000),
        "half": Key(True, "bool", "-", "half model (y >= 0, u_y = 0 on y = 0); false: full"),
        "t_press": _f(1.0, "s", "duration of the pressing phase (pseudo-time: the model is "
                      "rate independent); sliding starts at t_press", 0.0, 1e6, lo_open=True),
        "dt_min": _f(1e-6, "s", "smallest step after cut-backs (halving); below it the stage "
                     "fails with exit code 1", 0.0, 1e6, lo_open=True),
        "dt_max": Key(None, "float_or_null", "s", "largest sliding step the step control may "
                      "grow to after easy steps; null: dt", lo=0.0, lo_open=True),
        "contact_radius": Key(None, "float_or_null", "mm",
                              "radius around the pole within which curved-surface nodes are "
                              "contact candidates; null: min(0.9 R, 1.3 sqrt(R press) + "
                              "3 h_contact); the run fails if contact reaches its outer ring",
                              lo=0.0, lo_open=True),
        "solver": Key("auto", "choice", "-", "sparse factorisation: auto (cholmod if "
                      "importable, else pardiso, else splu), cholmod, pardiso, splu (SciPy "
                      "SuperLU, slow beyond ~30k DOFs)",
                      choices=("auto", "cholmod", "pardiso", "splu")),
        "solver_mode": Key("condensed", "choice", "-", "condensed: factorise the stiffness once "
                           "and solve Newton on the contact DOFs (Schur complement), each "
                           "correction by GMRES preconditioned with a reused LU; condensed-lu: "
                           "the same with a dense LU at every iteration; refactor: factorise "
                           "K + contact tangent at every iteration (reference)",
                           choices=("condensed", "condensed-lu", "refactor")),
        "field_every": _i(1, "-", "store the displacement field of every k-th step (the last "
                          "is always stored); 0: none (no XDMF)", 0, 1_000_000),
        "xdmf": Key(True, "bool", "-", "write <output>_fields.xdmf/.h5/.vtu for ParaView "
                    "next to the artifact (needs field_every > 0)"),
        "checkpoint_every": _f(60.0, "s", "wall time between checkpoints of the last "
                               "converged step to <output stem>.ckpt.h5 (also written on "
                               "Ctrl-C/kill; removed on success; mmc fem --resume continues "
                               "from it); 0: only on interrupt", 0.0, 1e9),
        "mesh": {
            "h_contact": _f(0.2, "mm", "element edge near the pole", 0.0, 1e3, lo_open=True),
            "r_refine": _f(3.0, "mm", "radius around the pole meshed at h_contact", 0.0, 1e4),
            "h_far": _f(1.5, "mm", "element edge far from the contact", 0.0, 1e4, lo_open=True),
        },
        "law": {
            "type": Key("subloading", "choice", "-", "friction law at the contact nodes",
                        choices=("subloading", "coulomb")),
            "mu": _f(0.5, "-", "Coulomb friction coefficient (law.type = coulomb)", 0.0, 1e3),
            "alpha_n": Key(None, "float_or_null", "MPa/mm",
                           "normal contact stiffness; null: fitted value (subloading) or "
                           "100*E/h_contact (coulomb)", lo=0.0, lo_open=True),
            "alpha_t": Key(None, "float_or_null", "MPa/mm",
                           "tangential contact stiffness; null: fitted value (subloading) or "
                           "alpha_n (coulomb)", lo=0.0, lo_open=True),
        },
        "newton": {
            "tol": _f(1e-8, "-", "force residual tolerance relative to the reaction",
                      0.0, 1.0, lo_open=True),
            "max_iter": _i(25, "-", "Newton iteration limit per step", 1, 1000),
        },
    },
    "localize": {
        "points": Key({"center": [0.0, 0.0]}, "points", "mm",
                      "evaluation points NAME: [x, y] on the undeformed contact surface"),
        "times": Key("auto", "times", "s",
                     "characteristic times A (end of pressing), B (stick-slip transient), "
                     "C (steady sliding): auto or [t_A, t_B, t_C]"),
        "realization": Key(0, "int_or_all", "-", "surface realization (of the NFT's seed) to "
                           "localize on, or all: every one of nft.realizations, reporting "
                           "their mean and std and the closure split", 0, 10000),
        "all_nodes": Key(False, "bool", "-", "also localize every contact node and write the "
                         "real-contact-ratio field Sr at the characteristic times"),
        "subsample": _i(1, "-", "use every k-th FE step of the history (1: all steps)", 1,
                        100000),
        "node_groups": _i(1, "-", "all_nodes on a BEM NFT: split the touching contact nodes "
                          "into this many contiguous groups, one process (mmc sweep job) each, "
                          "assembled by mmc localize --merge; ignored on GW", 1, 100000),
        "node_group": _i(0, "-", "all_nodes on a BEM NFT: the group (0 .. node_groups - 1) "
                         "this process drives; with node_groups > 1 the artifact is that "
                         "group's part", 0, 99999),
        "bem_max_nodes": _i(100, "-", "all_nodes on a BEM NFT: most contact nodes one process "
                            "drives (each a whole-surface BEM drive, docs/bem.md); more exit 2 "
                            "before anything runs", 1, 1000000),
        "mode": Key("point", "choice", "-", "point: one node's fn(t), u(t) drive the whole "
                    "surface (the paper); patch: the surface's L x L patch around each point, "
                    "every asperity driven by the FE fields interpolated at its own position; "
                    "zone: the surface tiled over the whole contact zone (mirrored for the "
                    "half model)", choices=("point", "patch", "zone")),
        "cell": Key(None, "float_or_null", "mm", "side of the cells over which patch and zone "
                    "solve the local separation; null: holding 100 asperities on average, "
                    "sqrt(100 side^2 / n^2)", lo=0.0, lo_open=True),
        "map_time": Key(None, "float_or_null", "s", "patch and zone: the time of one more map "
                        "besides the characteristic times A, B, C (null: none)", lo=0.0),
    },
}

