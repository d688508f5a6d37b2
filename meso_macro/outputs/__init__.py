"""Declarative outputs: every dataset of every stage's artifact, in one table.

Each row names a dataset (its path inside the HDF5 artifact), its ``units`` attribute, its
shape in the symbols of :mod:`.tables` and what it holds, plus the downstream stages that read
it (``required_by``) and, for a dataset written only under a config switch, that switch
(``when``, in the language of :mod:`.conditions`).  The table is the contract the artifacts
honour:

* a downstream stage refuses an upstream artifact that lacks a dataset it requires, before it
  runs (:func:`required` via :func:`meso_macro.artifacts.check_required`);
* ``docs/outputs.md`` is generated from it (:func:`outputs_markdown`; a test keeps it in sync);
* a test runs the quick scene and checks that each artifact holds exactly the datasets listed
  for its config, with these units.

Every stage's writer creates its datasets through :func:`meso_macro.artifacts.write` (or
:func:`meso_macro.artifacts.create` for a field filled step by step), which takes each
dataset's ``units`` and ``doc`` from its row (:func:`row`).

The package: :mod:`.rows` (the row types), :mod:`.tables` (the rows of every artifact, with
:mod:`.history` for the protocol and ensemble rows), :mod:`.conditions` (``when``),
:mod:`.lookup` (the queries the stages and tests ask) and :mod:`.markdown` (the rendering).
"""

from .conditions import conditions, enabled
from .lookup import expected, expected_attributes, read_by, required, required_attributes, row
from .markdown import outputs_markdown
from .rows import Attribute, Output
from .tables import ATTRIBUTES, FEM, FIT, FORMS, LOCALIZE, NFT, OUTPUTS

__all__ = ["ATTRIBUTES", "FEM", "FIT", "FORMS", "LOCALIZE", "NFT", "OUTPUTS", "Attribute",
           "Output", "conditions", "enabled", "expected", "expected_attributes",
           "outputs_markdown", "read_by", "required", "required_attributes", "row"]
