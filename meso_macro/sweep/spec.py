"""The sweep file: a scene, a grid and explicit variants of ``--set`` overrides, as a plan.

Format (YAML)::

    scene: ../quick.yaml             # config path, relative to the sweep file
    grid:                            # the product of these lists gives variants
      surface.rz: [0.020, 0.0565]
      fem.press: [0.25, 0.35]
    variants:                        # optional, added to the grid's
      - {surface.rz: 0.020, fem.press: 0.45, localize.all_nodes: true}

Every swept key is checked against the one schema (:data:`meso_macro.config.SCHEMA`) up front;
the values are not: a bad value fails its own jobs with the stage's one-line message, and the
other variants go on.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError

#: The stages in loop order and the config sections each one reads (cumulative: a stage reads
#: its upstream's sections too).  A section not listed here (a new one) is taken as read by
#: every stage, which is safe: it only shares less.
STAGES = ("nft", "fit", "fem", "localize")
STAGE_SECTIONS = {
    "nft": ("preset", "surface", "material", "nft"),
    "fit": ("preset", "surface", "material", "nft", "fit"),
    "fem": ("preset", "surface", "material", "nft", "fit", "fem"),
    "localize": ("preset", "surface", "material", "nft", "fit", "fem", "localize"),
}
#: Folder of each stage's artifacts inside the sweep directory.
STAGE_DIRS = {"nft": "nft", "fit": "fit", "fem": "fem", "localize": "loc"}
#: Name of an artifact whose stage reads none of the swept keys.
BASE = "base"

_TOP_KEYS = ("scene", "grid", "variants")
_UNSAFE = re.compile(r"[^A-Za-z0-9.,+=~-]")


@dataclass(frozen=True)
class Variant:
    """One variant: its name and the overrides it sets, ``{dotted key: value}``."""

    name: str
    values: dict


@dataclass(frozen=True)
class Sweep:
    """A resolved sweep file.

    Attributes
    ----------
    path, scene : Path
        The sweep file and the scene config (absolute).
    keys : list of str
        Every swept key, in order of first appearance (grid first).
    variants : list of Variant
        Grid variants in product order, then the explicit ones (duplicates dropped).
    """

    path: Path
    scene: Path
    keys: list
    variants: list


# ---------------------------------------------------------------- reading and checking
def _schema_keys() -> dict:
    from ..config import all_keys

    return dict(all_keys())


def _check_key(key, where, known):
    """Refuse a swept key that is not a leaf of the schema (one line naming the key)."""
    import difflib

    if not isinstance(key, str) or key not in known:
        sections = {k.rsplit(".", 1)[0] for k in known if "." in k}
        what = ("is a section, not a key" if key in sections else "is not a config key")
        m = difflib.get_close_matches(str(key), list(known), n=1, cutoff=0.5)
        hint = f" (did you mean '{m[0]}'?)" if m else "; `mmc keys` lists them"
        raise InputError(f"{key!r} {what}{hint}", path=where[0], key=where[1])


def _grid_variants(grid, path, known) -> list[dict]:
    if grid is None:
        return []
    if not isinstance(grid, dict):
        raise InputError("must be a mapping section.key: [values]", path=path, key="grid")
    for k, vals in grid.items():
        _check_key(k, (path, "grid"), known)
        if not isinstance(vals, list) or not vals:
            raise InputError(f"{k}: must be a non-empty list of values", path=path, key="grid")
    names = list(grid)
    return [dict(zip(names, combo)) for combo in itertools.product(*grid.values())]


def _explicit_variants(variants, path, known) -> list[dict]:
    if variants is None:
        return []
    if not isinstance(variants, list):
        raise InputError("must be a list of mappings {section.key: value}", path=path,
                         key="variants")
    for i, v in enumerate(variants):
        if not isinstance(v, dict) or not v:
            raise InputError("must be a non-empty mapping {section.key: value}", path=path,
                             key=f"variants[{i}]")
        for k in v:
            _check_key(k, (path, f"variants[{i}]"), known)
    return [dict(v) for v in variants]


def _read_yaml(path: Path):
    import yaml

    from ..yamlio import safe_load

    if not path.is_file():
        raise InputError("no such sweep file", path=path)
    try:
        raw = safe_load(path.read_text(), path)
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read: {e.__class__.__name__}", path=path) from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise InputError(f"malformed YAML{at}", path=path) from None
    if not isinstance(raw, dict):
        raise InputError("must hold a mapping with scene, grid, variants", path=path)
    return raw


def load_sweep(path) -> Sweep:
    """Read and check a sweep file; the scene config is loaded once to check it too.

    Raises
    ------
    InputError
        One line naming the sweep file and the offending key: an unknown top-level key, a
        missing or broken scene, a swept key that is not in the schema, a grid entry that is
        not a non-empty list.
    """
    from ..config import load_config

    path = Path(path).resolve()
    raw = _read_yaml(path)
    for k in raw:
        if k not in _TOP_KEYS:
            raise InputError(f"unknown key; valid: {', '.join(_TOP_KEYS)}", path=path, key=k)
    if not isinstance(raw.get("scene"), str):
        raise InputError("must name the scene config (a path relative to the sweep file)",
                         path=path, key="scene")
    scene = (path.parent / raw["scene"]).resolve()
    if not scene.is_file():
        raise InputError(f"{raw['scene']!r}: no such config file (relative to the sweep "
                         "file)", path=path, key="scene")
    load_config(scene)
    known = _schema_keys()
    sets = (_grid_variants(raw.get("grid"), path, known)
            + _explicit_variants(raw.get("variants"), path, known))
    keys = list(dict.fromkeys(k for v in sets for k in v))
    labels = key_labels(keys)
    variants, seen = [], set()
    for values in sets or [{}]:
        name = subset_name(values, labels)
        if name not in seen:
            seen.add(name)
            variants.append(Variant(name, values))
    return Sweep(path, scene, keys, variants)


# ---------------------------------------------------------------- names
def key_labels(keys) -> dict:
    """``{dotted key: label}``: the last component, or the whole key where two collide."""
    last = [k.rsplit(".", 1)[-1] for k in keys]
    return {k: (s if last.count(s) == 1 else k) for k, s in zip(keys, last)}


def value_label(v) -> str:
    """A short, file-name-safe text of one value.

    Notes
    -----
    Numbers as Python's shortest round-trip text (``0.0565``), booleans and null as YAML
    (``true``, ``null``), lists as their items joined by ``,``, mappings (evaluation points) as
    their keys joined by ``+`` and ``~`` with 6 hex digits of the SHA-256 of their JSON, so
    that two point sets with the same names get different labels.  Characters outside
    ``[A-Za-z0-9.,+=~-]`` become ``~``.
    """
    if isinstance(v, bool) or v is None:
        text = json.dumps(v)
    elif isinstance(v, float):
        text = repr(v)
    elif isinstance(v, (list, tuple)):
        text = ",".join(value_label(x) for x in v)
    elif isinstance(v, dict):
        digest = hashlib.sha256(json.dumps(v, sort_keys=True).encode()).hexdigest()[:6]
        text = "+".join(map(str, v)) + "~" + digest
    else:
        text = str(v)
    return _UNSAFE.sub("~", text)


def subset_name(values: dict, labels: dict) -> str:
    """``rz-0.02_press-0.25``: ``label-value`` pairs in sweep-key order; ``base`` if empty."""
    parts = [f"{labels[k]}-{value_label(values[k])}" for k in labels if k in values]
    return "_".join(parts) or BASE


def first_stage(key: str) -> str:
    """The first stage that reads ``key`` (a section no stage lists: the first stage)."""
    section = key.split(".", 1)[0]
    for stage in STAGES:
        if section in STAGE_SECTIONS[stage]:
            return stage
    return STAGES[0]


def stage_values(values: dict, stage: str) -> dict:
    """The overrides of a variant that ``stage``'s artifact depends on."""
    reads = set(STAGES[:STAGES.index(stage) + 1])
    return {k: v for k, v in values.items() if first_stage(k) in reads}
