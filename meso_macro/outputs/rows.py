"""The row types of the output table (:mod:`meso_macro.outputs`): one :class:`Output` per
dataset, one :class:`Attribute` per group or dataset attribute, and :func:`_o`, the one
constructor every table module writes its rows with."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Output:
    """One dataset of a stage's artifact.

    Attributes
    ----------
    name : str
        Path inside the artifact (``{point}``: one per evaluation point).
    units : str
        Its ``units`` attribute (``"-"``: dimensionless or an index).
    shape : str
        In the shape symbols of :mod:`.tables`, e.g. ``"(L, K, M)"``; ``"()"`` for a scalar.
    doc : str
        What it holds.
    required_by : tuple of str
        Downstream stages that refuse the artifact without it.
    when : str
        The config condition under which it is written (:mod:`.conditions`); ``""``:
        always.
    optional_for : tuple of str
        Downstream stages that read it when present (and do without it).
    dtype : str
        ``"int"``: integers (node numbers); ``"inf"``: reals that may be ``+inf`` (the
        stiffness of a rigid interface, BEM full contact); ``"nan"``: reals that may be NaN
        (an error that is not estimated); ``""``: any finite real.
    """

    name: str
    units: str
    shape: str
    doc: str
    required_by: tuple[str, ...] = ()
    when: str = ""
    optional_for: tuple[str, ...] = ()
    dtype: str = ""


@dataclass(frozen=True)
class Attribute:
    """An attribute of a group or dataset (``group`` ``"/"``: the root) that a downstream
    stage reads or the artifact documents; ``when``, ``optional_for`` as in :class:`Output`."""

    group: str
    name: str
    units: str
    doc: str
    required_by: tuple[str, ...] = ()
    when: str = ""
    optional_for: tuple[str, ...] = ()


# The tables are data, one _o(...) row per dataset: rows alike in shape are not code.
def _o(name, units, shape, doc, required_by=(), when="", optional_for=(), dtype=""):
    """The :class:`Output` row of these fields (lists of stages become tuples)."""
    return Output(name, units, shape, doc, tuple(required_by), when, tuple(optional_for), dtype)
