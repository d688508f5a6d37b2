"""Queries of the output table (:mod:`meso_macro.outputs`): the rows a downstream stage reads,
the row of a dataset path, and the datasets and attributes an artifact written with a config
holds."""

from __future__ import annotations

import functools
import re

from .conditions import enabled
from .rows import Output
from .tables import ATTRIBUTES, FORMS, OUTPUTS


def _reads(r, reader, optional) -> bool:
    return reader in r.required_by + (r.optional_for if optional else ())


def read_by(stage: str, reader: str, optional: bool = True) -> tuple[Output, ...]:
    """Rows of ``stage`` that ``reader`` reads: required, and optional ones if ``optional``."""
    return tuple(o for o in OUTPUTS[stage] if _reads(o, reader, optional))


def required(stage: str, reader: str) -> tuple[str, ...]:
    """Names of the datasets of ``stage``'s artifact that ``reader`` needs."""
    return tuple(o.name for o in read_by(stage, reader, optional=False))


def required_attributes(stage: str, reader: str, optional: bool = False):
    """``(group, attribute)`` of ``stage`` that ``reader`` needs (and may read: ``optional``)."""
    return tuple((a.group, a.name) for a in ATTRIBUTES.get(stage, ())
                 if _reads(a, reader, optional))


@functools.lru_cache(maxsize=None)
def _patterns(stage: str) -> tuple:
    return tuple((re.compile(re.escape(o.name).replace(r"\{point\}", "[^/]+")
                             .replace(r"\{form\}", "[^/]+")), o) for o in OUTPUTS[stage])


def row(stage: str, path: str) -> Output:
    """The row of ``stage`` whose name matches the dataset ``path`` (placeholders: any one
    path component).

    Raises
    ------
    KeyError
        No row matches.
    """
    for pattern, o in _patterns(stage):
        if pattern.fullmatch(path):
            return o
    raise KeyError(f"{stage}: dataset {path!r} is not in the output table "
                   "(meso_macro/outputs/tables.py)")


def _expand(name: str, points, forms) -> list[str]:
    names = [name.format(point=p, form="{form}") for p in points] if "{point}" in name \
        else [name]
    return [n.format(form=f) for n in names for f in forms] if "{form}" in name else names


def expected(stage: str, cfg: dict, points=(), forms=FORMS) -> dict[str, str]:
    """``{dataset name: units}`` a ``stage`` artifact written with ``cfg`` holds.

    Parameters
    ----------
    stage : str
    cfg : dict
        The resolved config the artifact was written with.
    points : iterable of str
        Evaluation point names substituted for ``{point}`` (default: ``localize.points``).
    forms : iterable of str
        Forms substituted for ``{form}``: the fitted ones (default: all of :data:`FORMS`;
        leave out those the data refused).
    """
    points = list(points) or list(cfg.get("localize", {}).get("points", {}))
    out = {}
    for o in OUTPUTS[stage]:
        if enabled(cfg, o.when):
            out.update(dict.fromkeys(_expand(o.name, points, forms), o.units))
    return out


def expected_attributes(stage: str, cfg: dict, points=()) -> dict[tuple[str, str], str]:
    """``{(group, attribute): units}`` of the table a ``stage`` artifact of ``cfg`` holds."""
    points = list(points) or list(cfg.get("localize", {}).get("points", {}))
    return {(g, a.name): a.units for a in ATTRIBUTES.get(stage, ()) if enabled(cfg, a.when)
            for g in _expand(a.group, points, FORMS)}

