"""Validation of config values: one checker per kind of :class:`~.schema.Key`, in a table.

:func:`check_value` looks the key's ``kind`` up in :data:`CHECKERS`; each checker takes
``(value, key, where, name)`` and returns the normalised value (ints as ``int``, numbers as
``float``, lists as lists) or raises :class:`~meso_macro.errors.ConfigError` naming the file
(``where``) and the dotted key (``name``).  :func:`cross_checks` checks the relations between
keys of a resolved config.
"""

from __future__ import annotations

import math
import re

from ..errors import ConfigError
from .schema import Key

#: What each kind accepts, in words (error messages).
_TYPE_NAMES = {"float": "a number", "int": "an integer", "bool": "true or false",
               "str": "a string", "floats": "a list of numbers",
               "points": "a mapping NAME: [x, y]", "times": "auto or a list [t_A, t_B, t_C]",
               "float_or_null": "a number or null", "path": "a file path or null",
               "int_or_all": "an integer or all", "int_or_auto": "an integer or auto",
               "pairs": "a list of [x, y] pairs of numbers"}

#: Numbers YAML 1.1 (PyYAML) reads as strings: an exponent without a decimal point, ``1e-3``.
_EXP_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def type_name(k: Key) -> str:
    """What the key's kind accepts, in words (``"a number"``, ``"one of a, b"``, ...)."""
    if k.kind == "choice":
        return "one of " + ", ".join(map(str, k.choices))
    return _TYPE_NAMES[k.kind]


def range_text(k: Key) -> str:
    """The key's bounds as text (``"> 0 and <= 10"``; empty without bounds)."""
    parts = []
    if k.lo is not None:
        parts.append(("> " if k.lo_open else ">= ") + f"{k.lo:g}")
    if k.hi is not None:
        parts.append(("< " if k.hi_open else "<= ") + f"{k.hi:g}")
    return " and ".join(parts)


def _float_key(k: Key, unit=None) -> Key:
    """A ``float`` key with ``k``'s bounds (the items of a list, the value of a nullable)."""
    return Key(None, "float", k.unit if unit is None else unit, "", k.lo, k.hi, k.lo_open,
               k.hi_open)


def check_number(v, k: Key, where, key):
    """A ``float`` or ``int`` value: the type, finiteness and the bounds."""
    if isinstance(v, str) and _EXP_NUMBER.fullmatch(v.strip()):
        v = float(v)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"{v!r} is not {type_name(k)}"
                          + (f" ({range_text(k)}, {k.unit})" if k.unit != "-" else ""),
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
        raise ConfigError(f"{v!r} is out of range: must be {range_text(k)}{unit}",
                          path=where, key=key)
    return v


def _float_or_null(v, k: Key, where, key):
    return None if v is None else check_number(v, _float_key(k), where, key)


def _int_or_word(word: str):
    """The checker of an integer key that also takes the word ``word`` (``all``, ``auto``)."""

    def check(v, k: Key, where, key):
        """``word``, or an integer in the key's range (a digit string as ``--set`` gives)."""
        if v == word:
            return v
        if isinstance(v, str) and v.strip().lstrip("+-").isdigit():
            v = int(v)
        if isinstance(v, str):
            raise ConfigError(f"{v!r} is not allowed: an integer >= {k.lo:g} or {word}",
                              path=where, key=key)
        return check_number(v, Key(None, "int", k.unit, "", k.lo, k.hi), where, key)

    return check


def _path(v, k: Key, where, key):
    if v is not None and not (isinstance(v, str) and v.strip()):
        raise ConfigError(f"{v!r} is not a file path (a string) or null", path=where, key=key)
    return v


def _bool(v, k: Key, where, key):
    if not isinstance(v, bool):
        raise ConfigError(f"{v!r} is not true or false", path=where, key=key)
    return v


def _str(v, k: Key, where, key):
    if not isinstance(v, str):
        raise ConfigError(f"{v!r} is not a string", path=where, key=key)
    return v


def _choice(v, k: Key, where, key):
    if isinstance(v, bool) and "on" in k.choices and "off" in k.choices:
        v = "on" if v else "off"          # YAML 1.1 reads a bare on/off as a boolean
    if v not in k.choices:
        raise ConfigError(f"{v!r} is not allowed: choose one of "
                          + ", ".join(map(str, k.choices)), path=where, key=key)
    return v


def _floats(v, k: Key, where, key):
    if not isinstance(v, (list, tuple)):
        v = [v]
    if len(v) < k.min_len:
        raise ConfigError(f"must be a list of at least {k.min_len} number(s)", path=where,
                          key=key)
    item = _float_key(k)
    out = [check_number(x, item, where, f"{key}[{i}]") for i, x in enumerate(v)]
    if k.sorted_strict and any(b <= a for a, b in zip(out, out[1:])):
        raise ConfigError(f"{out} must be strictly increasing", path=where, key=key)
    return out


def _points(v, k: Key, where, key):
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
        out[name] = [check_number(c, item, where, f"{key}.{name}") for c in xy]
    return out


def _times(v, k: Key, where, key):
    if v == "auto":
        return v
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise ConfigError(f"{v!r} is not allowed: auto or [t_A, t_B, t_C] (s, increasing)",
                          path=where, key=key)
    item = Key(None, "floats", "s", "", lo=0.0, min_len=3, sorted_strict=True)
    return _floats(list(v), item, where, key)


def _pairs(v, k: Key, where, key):
    """A list of ``[x, y]`` pairs of numbers in the key's bounds (``material.viscoelastic``:
    ``[[E_k, t_k], ...]``), the second items distinct."""
    if not isinstance(v, (list, tuple)) or not all(
            isinstance(x, (list, tuple)) and len(x) == 2 for x in v):
        raise ConfigError(f"{v!r} is not {type_name(k)} ({k.unit})", path=where, key=key)
    item = _float_key(k, "")
    out = [[check_number(x, item, where, f"{key}[{i}]") for x in xy] for i, xy in enumerate(v)]
    second = [xy[1] for xy in out]
    if len(set(second)) != len(second):
        raise ConfigError(f"the second items {second} must be distinct", path=where, key=key)
    return out


#: kind -> checker ``(value, key, where, name) -> normalised value``.
CHECKERS = {"float": check_number, "int": check_number, "float_or_null": _float_or_null,
            "path": _path, "bool": _bool, "str": _str, "choice": _choice, "floats": _floats,
            "points": _points, "times": _times, "int_or_all": _int_or_word("all"),
            "int_or_auto": _int_or_word("auto"), "pairs": _pairs}


def check_value(v, k: Key, where=None, key=None):
    """Validate and normalise one value against its Key; raise ConfigError naming the key."""
    return CHECKERS[k.kind](v, k, where, key)


def cross_checks(cfg: dict, where) -> None:
    """The relations between keys of a resolved config (a file source names its file; the
    pressing is shallower than the hemisphere; the mesh sizes are ordered)."""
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
