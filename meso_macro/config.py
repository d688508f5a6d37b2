"""The one config loader: defaults, types, ranges, units; unknown keys rejected.

A config is a YAML mapping with one section per stage plus the shared ``surface`` and
``material`` sections.  :data:`SCHEMA` below is the single place where every key is documented
(default, unit, allowed range, meaning); ``mmc config-doc`` prints it and the README's table
is generated from it.

:func:`load_config` resolves a file: fills defaults, applies ``--set section.key=value``
overrides (YAML-parsed values, nested keys with dots), checks every value, and rejects unknown
keys suggesting the nearest valid one.  The resolved config (plain dict) is what stages consume
and what artifacts record (:func:`dump_config`).
"""

from __future__ import annotations

import copy
import difflib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ConfigError

_NOTSET = object()


@dataclass(frozen=True)
class Key:
    """One config key.

    kind : "float" | "int" | "bool" | "str" | "choice" | "floats" | "points" | "times"
        | "float_or_null"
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
        # ---- the mesoscale model (issue 19; docs/bem.md) ----
        "model": Key("gw", "choice", "-", "mesoscale model of the NFT: gw = Greenwood-Williamson "
                     "(independent Hertz-Mindlin asperities, fast); bem = boundary elements on "
                     "the height map (elastic interaction, Tresca tau on the pressure support); "
                     "auto = GW if it is within nft.model_tol of a BEM on realization 0 at the "
                     "lowest and highest level, else BEM", choices=("gw", "bem", "auto")),
        "model_tol": _f(0.05, "-", "auto: largest relative difference |GW/BEM - 1| of Sr and of "
                        "the steady ft at the lowest and highest level for which GW is kept",
                        0.0, 10.0, lo_open=True),
        "bem": {
            "pixels": _i(500, "-", "BEM of the gaussian lattice: pixels per side of the "
                         "rendered paraboloid caps over surface.side (pixel surface.side/pixels; "
                         "1000 on a 1 mm side = 1 um); height-map sources solve their own map",
                         16, 16384),
            "tol": _f(1e-4, "-", "BEM solver tolerance (relative residual of the normal and "
                      "tangential solves)", 0.0, 0.1, lo_open=True),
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
    },
    "fem": {
        "radius": _f(11.0, "mm", "hemisphere radius", 0.0, 1e4, lo_open=True),
        "press": _f(0.25, "mm", "pressing displacement of the top face", 0.0, 1e3),
        "velocity": _f(0.1, "mm/s", "plate sliding velocity (+x)", 0.0, 1e6, lo_open=True),
        "slide": _f(1.0, "mm", "plate sliding distance", 0.0, 1e4),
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
        "realization": _i(0, "-", "surface realization (of the NFT's seed) to localize on",
                          0, 10000),
        "all_nodes": Key(False, "bool", "-", "also localize every contact node and write the "
                         "real-contact-ratio field Sr at the characteristic times"),
        "subsample": _i(1, "-", "use every k-th FE step of the history (1: all steps)", 1,
                        100000),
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


def _walk(schema, prefix=""):
    for k, v in schema.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            yield from _walk(v, name + ".")
        else:
            yield name, v


def all_keys() -> list[tuple[str, Key]]:
    """Every (dotted name, Key) of the schema, in documentation order."""
    return list(_walk(SCHEMA))


def default_config() -> dict:
    """The fully resolved default config (a fresh deep copy)."""

    def build(schema):
        return {k: build(v) if isinstance(v, dict) else copy.deepcopy(v.default)
                for k, v in schema.items()}

    return build(SCHEMA)


# ---------------------------------------------------------------- presets
#: Preset values applied on top of the defaults, before the file.  The measured error and cost
#: of each preset are in docs/accuracy.md.
PRESETS: dict[str, dict] = {
    "default": {},
    "fast": {"nft": {"realizations": 3, "n_u": 101},
             "fem": {"mesh": {"h_contact": 0.4, "r_refine": 2.5, "h_far": 2.5}, "dt": 0.25}},
    "fine": {"nft": {"realizations": 40, "n_u": 401}, "fit": {"substeps": 40},
             "fem": {"mesh": {"r_refine": 4.0, "h_far": 1.0}, "dt": 0.05}},
}


# ---------------------------------------------------------------- checking
def _type_name(k: Key) -> str:
    return {"float": "a number", "int": "an integer", "bool": "true or false",
            "str": "a string", "choice": "one of " + ", ".join(map(str, k.choices)),
            "floats": "a list of numbers", "points": "a mapping NAME: [x, y]",
            "times": "auto or a list [t_A, t_B, t_C]",
            "float_or_null": "a number or null", "path": "a file path or null"}[k.kind]


def _range_text(k: Key) -> str:
    parts = []
    if k.lo is not None:
        parts.append(("> " if k.lo_open else ">= ") + f"{k.lo:g}")
    if k.hi is not None:
        parts.append(("< " if k.hi_open else "<= ") + f"{k.hi:g}")
    return " and ".join(parts)


#: Numbers YAML 1.1 (PyYAML) reads as strings: an exponent without a decimal point, ``1e-3``.
_EXP_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def _check_number(v, k: Key, where, key):
    if isinstance(v, str) and _EXP_NUMBER.fullmatch(v.strip()):
        v = float(v)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"{v!r} is not {_type_name(k)}"
                          + (f" ({_range_text(k)}, {k.unit})" if k.unit != "-" else ""),
                          path=where, key=key)
    if k.kind == "int":
        if isinstance(v, float):
            if not v.is_integer():
                raise ConfigError(f"{v!r} is not an integer", path=where, key=key)
            v = int(v)
    else:
        v = float(v)
        if not math.isfinite(v):
            raise ConfigError(f"{v!r} is not a finite number", path=where, key=key)
    bad = ((k.lo is not None and (v <= k.lo if k.lo_open else v < k.lo))
           or (k.hi is not None and (v >= k.hi if k.hi_open else v > k.hi)))
    if bad:
        unit = "" if k.unit == "-" else f" {k.unit}"
        raise ConfigError(f"{v!r} is out of range: must be {_range_text(k)}{unit}",
                          path=where, key=key)
    return v


def check_value(v, k: Key, where=None, key=None):
    """Validate and normalise one value against its Key; raise ConfigError naming the key."""
    kind = k.kind
    if kind in ("float", "int"):
        return _check_number(v, k, where, key)
    if kind == "float_or_null":
        if v is None:
            return None
        return _check_number(v, Key(None, "float", k.unit, "", k.lo, k.hi, k.lo_open,
                                    k.hi_open), where, key)
    if kind == "path":
        if v is not None and not (isinstance(v, str) and v.strip()):
            raise ConfigError(f"{v!r} is not a file path (a string) or null", path=where, key=key)
        return v
    if kind == "bool":
        if not isinstance(v, bool):
            raise ConfigError(f"{v!r} is not true or false", path=where, key=key)
        return v
    if kind == "str":
        if not isinstance(v, str):
            raise ConfigError(f"{v!r} is not a string", path=where, key=key)
        return v
    if kind == "choice":
        if v not in k.choices:
            raise ConfigError(f"{v!r} is not allowed: choose one of "
                              + ", ".join(map(str, k.choices)), path=where, key=key)
        return v
    if kind == "floats":
        if not isinstance(v, (list, tuple)):
            v = [v]
        if len(v) < k.min_len:
            raise ConfigError(f"must be a list of at least {k.min_len} number(s)", path=where,
                              key=key)
        item = Key(None, "float", k.unit, "", k.lo, k.hi, k.lo_open, k.hi_open)
        out = [_check_number(x, item, where, f"{key}[{i}]") for i, x in enumerate(v)]
        if k.sorted_strict and any(b <= a for a, b in zip(out, out[1:])):
            raise ConfigError(f"{out} must be strictly increasing", path=where, key=key)
        return out
    if kind == "points":
        if not isinstance(v, dict) or not v:
            raise ConfigError("must be a non-empty mapping NAME: [x, y] (mm)", path=where, key=key)
        out = {}
        for name, xy in v.items():
            if not isinstance(name, str) or not name.replace("_", "").replace("-", "").isalnum():
                raise ConfigError(f"point name {name!r} must be letters, digits, '_' or '-'",
                                  path=where, key=key)
            if not isinstance(xy, (list, tuple)) or len(xy) != 2:
                raise ConfigError(f"point {name!r} must be [x, y] in mm", path=where, key=key)
            item = Key(None, "float", "mm", "")
            out[name] = [_check_number(c, item, where, f"{key}.{name}") for c in xy]
        return out
    if kind == "times":
        if v == "auto":
            return v
        item = Key(None, "floats", "s", "", lo=0.0, min_len=3, sorted_strict=True)
        if not isinstance(v, (list, tuple)) or len(v) != 3:
            raise ConfigError(f"{v!r} is not allowed: auto or [t_A, t_B, t_C] (s, increasing)",
                              path=where, key=key)
        return check_value(list(v), item, where, key)
    raise AssertionError(kind)  # pragma: no cover - schema bug


def _suggest(name, options):
    m = difflib.get_close_matches(name, list(options), n=1, cutoff=0.5)
    return f" (did you mean '{m[0]}'?)" if m else ""


def _merge(base: dict, new, schema: dict, where, prefix=""):
    """Merge mapping ``new`` into resolved ``base`` checking every key against ``schema``."""
    if not isinstance(new, dict):
        raise ConfigError(f"must be a mapping, got {type(new).__name__}", path=where,
                          key=prefix.rstrip(".") or None)
    for k, v in new.items():
        full = f"{prefix}{k}"
        if not isinstance(k, str) or k not in schema:
            valid = ", ".join(schema)
            raise ConfigError(f"unknown key{_suggest(str(k), schema)}; valid here: {valid}",
                              path=where, key=full)
        sub = schema[k]
        if isinstance(sub, dict):
            _merge(base[k], v if v is not None else {}, sub, where, full + ".")
        else:
            base[k] = check_value(v, sub, where, full)


def parse_override(text: str, where="--set"):
    """``"section.key=value"`` -> (["section", "key"], value parsed as YAML)."""
    import yaml

    if "=" not in text:
        raise ConfigError(f"{text!r} must be section.key=value", path=where)
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key:
        raise ConfigError(f"{text!r} must be section.key=value", path=where)
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError:
        raise ConfigError(f"value {raw!r} is not valid YAML", path=where, key=key) from None
    return key.split("."), value


def _nest(parts, value):
    d = value
    for p in reversed(parts):
        d = {p: d}
    return d


def resolve(raw: dict | None, overrides=(), where=None, preset: str | None = None) -> dict:
    """Resolve a raw mapping (from YAML) plus overrides into a checked config dict.

    Order: schema defaults; a ``preset:`` key in the mapping applies under the mapping's own
    values; then the mapping; then an explicit preset (the ``preset`` argument, i.e. the CLI's
    ``--preset``, or ``--set preset=...``), which wins over the file's values of the keys it
    sets (the user's latest word: ``mmc fem scene.yaml --preset fast`` is fast even when the
    scene file spells out every knob); then the ``--set`` overrides in order.
    """
    raw = {} if raw is None else raw
    if not isinstance(raw, dict):
        raise ConfigError("the file must hold a YAML mapping of sections", path=where)
    ov = [(parse_override(o) if isinstance(o, str) else o) for o in overrides]
    explicit = preset
    for parts, value in ov:
        if parts == ["preset"]:
            explicit = value
    if explicit is not None:
        explicit = check_value(explicit, SCHEMA["preset"], "--preset", "preset")
    in_file = check_value(raw.get("preset", "default"), SCHEMA["preset"], where, "preset")
    cfg = default_config()
    _merge(cfg, PRESETS[in_file], SCHEMA, "preset " + in_file)
    _merge(cfg, raw, SCHEMA, where)
    if explicit is not None:
        _merge(cfg, PRESETS[explicit], SCHEMA, "preset " + explicit)
    for parts, value in ov:
        if parts != ["preset"]:
            _merge(cfg, _nest(parts, value), SCHEMA, "--set")
    cfg["preset"] = explicit if explicit is not None else in_file
    _cross_checks(cfg, where)
    return cfg


def _cross_checks(cfg, where):
    s = cfg["surface"]
    if s["source"] == "file" and not s["file"]:
        raise ConfigError("must name a height map when surface.source is file", path=where,
                          key="surface.file")
    fem = cfg["fem"]
    if fem["press"] >= fem["radius"]:
        raise ConfigError(f"{fem['press']} must be smaller than fem.radius ({fem['radius']} mm)",
                          path=where, key="fem.press")
    m = fem["mesh"]
    if m["h_contact"] > m["h_far"]:
        raise ConfigError(f"{m['h_contact']} must be <= fem.mesh.h_far ({m['h_far']} mm)",
                          path=where, key="fem.mesh.h_contact")
    if m["r_refine"] > fem["radius"]:
        raise ConfigError(f"{m['r_refine']} must be <= fem.radius ({fem['radius']} mm)",
                          path=where, key="fem.mesh.r_refine")


def load_config(path, overrides=(), preset: str | None = None) -> dict:
    """Read a YAML config file and resolve it (see :func:`resolve`).

    Raises
    ------
    ConfigError
        Missing or unreadable file, malformed YAML, an unknown key, a value of the wrong type
        or out of range.  The message is one line naming the file and the key.
    """
    import yaml

    p = Path(path)
    if not p.is_file():
        raise ConfigError("no such config file", path=p)
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"cannot read: {e.__class__.__name__}", path=p) from None
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        prob = getattr(e, "problem", None) or "syntax error"
        raise ConfigError(f"malformed YAML{at}: {prob}", path=p) from None
    cfg = resolve(_relative_to(raw, p.parent), overrides, where=p, preset=preset)
    return _absolute_paths(cfg)


def _path_keys():
    return [name.split(".") for name, k in all_keys() if k.kind == "path"]


def _relative_to(raw, folder: Path):
    """``raw`` with its relative ``path`` values taken relative to ``folder`` (the config
    file's); ``--set`` values stay relative to the working directory."""
    if not isinstance(raw, dict):
        return raw
    raw = copy.deepcopy(raw)
    for parts in _path_keys():
        sec = raw
        for q in parts[:-1]:
            sec = sec.get(q) if isinstance(sec, dict) else None
        v = sec.get(parts[-1]) if isinstance(sec, dict) else None
        if isinstance(v, str) and v.strip() and not Path(v).expanduser().is_absolute():
            sec[parts[-1]] = str(folder / v)
    return raw


def _absolute_paths(cfg: dict) -> dict:
    """Every ``path`` value made absolute, so that artifacts record where it was read."""
    for parts in _path_keys():
        sec = cfg
        for q in parts[:-1]:
            sec = sec[q]
        if sec[parts[-1]]:
            sec[parts[-1]] = str(Path(sec[parts[-1]]).expanduser().resolve())
    return cfg


def dump_config(cfg: dict) -> str:
    """The resolved config as YAML text (what artifacts record; stable key order)."""
    import yaml

    return yaml.safe_dump(cfg, sort_keys=False, default_flow_style=None)


def config_doc_markdown() -> str:
    """A Markdown table of every key: name, default, unit, allowed values, meaning."""
    rows = ["| key | default | unit | allowed | meaning |", "|---|---|---|---|---|"]
    for name, k in all_keys():
        allowed = _range_text(k) if k.kind in ("float", "int", "floats", "float_or_null") else ""
        if k.kind == "choice":
            allowed = " \\| ".join(map(str, k.choices))
        elif k.kind == "bool":
            allowed = "true \\| false"
        elif k.kind == "times":
            allowed = "auto \\| [t_A, t_B, t_C]"
        d = k.default
        ds = "null" if d is None else (str(d).lower() if isinstance(d, bool) else str(d))
        rows.append(f"| `{name}` | `{ds}` | {k.unit} | {allowed} | {k.doc} |")
    return "\n".join(rows) + "\n"
