"""HDF5 artifacts: the contract between stages (see ``docs/outputs.md``).

Every artifact carries the root attributes ``schema`` (``"mmc.<stage>/<major>"``), ``stage``,
``mmc_version``, ``created`` (ISO 8601 UTC), ``config`` (the resolved config as YAML),
``config_sha256`` and ``inputs`` (JSON list of ``{path, sha256, schema}`` of upstream
artifacts).  Datasets carry a ``units`` attribute.

Writing is atomic: :func:`atomic_artifact` writes to a temporary file in the destination folder
and renames it over the destination only when the writer finished without an exception, so a
failed or interrupted stage never leaves a partial artifact and never destroys an older one;
a full disk is reported as :class:`~meso_macro.errors.WriteError` (:mod:`meso_macro.diskio`).

Integrity (:mod:`meso_macro.integrity`): every non-empty array is written with a Fletcher32
checksum (:func:`put`) and verified when the artifact is opened (:func:`open_artifact`); the
datasets a downstream stage reads are checked against their rows of :mod:`meso_macro.outputs`
(:func:`check_required`).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
from pathlib import Path

import numpy as np

from . import __version__
from .diskio import (atomic_path, deferred_interrupts, h5_writing,  # noqa: F401 (re-exported)
                     raise_if_failed)
from .errors import ArtifactError
from .integrity import checksummed, storage  # noqa: F401 (checksummed re-exported)
from .nested import first_difference

#: Current schema major version of every stage's artifact.
SCHEMA_MAJOR = {"nft": 1, "fit": 1, "fem": 1, "localize": 1}
STAGES = tuple(SCHEMA_MAJOR)


def schema_string(stage: str) -> str:
    """``"mmc.<stage>/<major>"`` for the current version of ``stage``."""
    return f"mmc.{stage}/{SCHEMA_MAJOR[stage]}"


def sha256_file(path, chunk=1 << 20) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while True:
            b = f.read(chunk)
            if not b:
                break
            h.update(b)
    return h.hexdigest()


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def put(group, name: str, data, units: str, **attrs):
    """Create dataset ``name`` in ``group`` with a ``units`` attribute (``"-"`` for none).

    Every non-empty array is chunked and checksummed (HDF5's Fletcher32 filter, so a changed
    byte fails the read: :mod:`meso_macro.integrity`); large arrays (> 1 MB) are chunked
    along their first axis in chunks of about 1 MB, smaller ones in one chunk.  A scalar or
    empty dataset cannot be chunked: it is stored contiguous (its header's checksum covers
    it).  No compression (it rarely pays for float data).
    """
    arr = np.asarray(data)
    kw = storage(arr)
    if name in group:
        del group[name]
    ds = group.create_dataset(name, data=arr, **kw)
    ds.attrs["units"] = units
    for k, v in attrs.items():
        ds.attrs[k] = v
    raise_if_failed(group)
    return ds


def write(group, stage: str, name: str, data, **attrs):
    """:func:`put` with the ``units`` and ``doc`` of the output table's row (``docs/outputs.md``).

    Parameters
    ----------
    group : h5py.Group
        Where to create the dataset; its path plus ``name`` is the dataset's name in the
        artifact, matched against the rows of ``stage`` (``{point}``, ``{form}``: any one
        path component).
    stage : str
    name : str
    data : array_like
    **attrs
        Further attributes (e.g. a pixel size).

    Raises
    ------
    KeyError
        The dataset is not in the table (a writer out of step with :mod:`meso_macro.outputs`).
    """
    o = _table_row(group, stage, name)
    return put(group, name, data, o.units, doc=o.doc, **attrs)


def create(group, stage: str, name: str, **kwargs):
    """An empty dataset filled by the caller (``group.create_dataset(name, **kwargs)``, e.g. a
    chunked field written step by step), with the ``units`` and ``doc`` of the output table's
    row as in :func:`write`."""
    o = _table_row(group, stage, name)
    shape = kwargs.get("shape")
    if shape and 0 not in tuple(np.atleast_1d(shape)):
        kwargs.setdefault("chunks", True)        # Fletcher32 needs chunks (as in put)
        kwargs.setdefault("fletcher32", True)
    ds = group.create_dataset(name, **kwargs)
    ds.attrs["units"] = o.units
    ds.attrs["doc"] = o.doc
    raise_if_failed(group)
    return ds


def _table_row(group, stage: str, name: str):
    from .outputs import row

    return row(stage, f"{group.name.strip('/')}/{name}".lstrip("/"))


@contextlib.contextmanager
def atomic_artifact(path, stage: str, config_text: str, inputs=()):
    """Open a new artifact for writing; publish it at ``path`` only on success.

    Parameters
    ----------
    path : path-like
        Destination. Its folder must exist (created if missing).
    stage : {"nft", "fit", "fem", "localize"}
    config_text : str
        The resolved config as YAML text (recorded with its SHA-256).
    inputs : iterable of path-like
        Upstream artifacts; their path, SHA-256 and schema are recorded.

    Yields
    ------
    h5py.File
        Open for writing (temporary file in the destination folder).

    Notes
    -----
    SIGTERM is turned into ``KeyboardInterrupt`` while the writer runs, so ``kill`` cleans up
    like Ctrl-C: the temporary file is removed and nothing is left at ``path``.
    """
    import h5py

    path = Path(path)
    recs = []
    for p in inputs:
        with h5py.File(p, "r") as f:
            sch = str(f.attrs.get("schema", ""))
        recs.append({"path": str(p), "sha256": sha256_file(p), "schema": sch})
    with atomic_path(path) as tmp:
        with h5_writing(tmp) as f:
            f.attrs["schema"] = schema_string(stage)
            f.attrs["stage"] = stage
            f.attrs["mmc_version"] = __version__
            f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
            f.attrs["config"] = config_text
            f.attrs["config_sha256"] = sha256_text(config_text)
            f.attrs["inputs"] = json.dumps(recs)
            yield f


def open_artifact(path, stage: str | tuple | None = None, verify: bool = True):
    """Open an artifact read-only after checking it is one of ours and unchanged.

    Parameters
    ----------
    path : path-like
    stage : str or tuple of str, optional
        The stage(s) it must be of.
    verify : bool
        Read every chunk once so that a changed byte fails its checksum here, naming the
        dataset (:func:`meso_macro.integrity.verify_checksums`).

    Raises
    ------
    ArtifactError
        Missing file, not HDF5 (or damaged beyond opening), no ``schema``, another stage than
        ``stage``, a schema major version this version of mmc does not read, or a dataset
        whose checksum fails.
    """
    import h5py

    from .integrity import READ_ERRORS, verify_checksums

    path = Path(path)
    if not path.exists():
        raise ArtifactError("no such file", path=path)
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise ArtifactError("not an HDF5 file, or a truncated or damaged one (expected an mmc "
                            "artifact)", path=path) from None
    try:
        try:
            schema = f.attrs.get("schema")
        except READ_ERRORS:
            raise ArtifactError("unreadable root attributes (damaged file)", path=path,
                                key="schema") from None
        if schema is None:
            raise ArtifactError("no 'schema' attribute: not an mmc artifact", path=path, key="schema")
        schema = str(schema)
        try:
            prefix, major = schema.split("/")
            st = prefix.split(".", 1)[1]
            major = int(major)
        except (ValueError, IndexError):
            raise ArtifactError(f"malformed schema {schema!r}", path=path, key="schema") from None
        wanted = (stage,) if isinstance(stage, str) else stage
        if wanted and st not in wanted:
            raise ArtifactError(
                f"is a '{st}' artifact; expected {' or '.join(repr(w) for w in wanted)}",
                path=path, key="stage")
        if st not in SCHEMA_MAJOR:
            raise ArtifactError(f"unknown stage {st!r}", path=path, key="schema")
        if major != SCHEMA_MAJOR[st]:
            raise ArtifactError(
                f"schema {schema!r} is not readable by mmc {__version__} "
                f"(reads {schema_string(st)!r})", path=path, key="schema")
        if verify:
            verify_checksums(f, path)
    except Exception:
        f.close()
        raise
    return f


def check_required(f, stage: str, reader: str, path=None) -> None:
    """Refuse an upstream ``stage`` artifact that lacks what ``reader`` reads from it.

    Parameters
    ----------
    f : h5py.File
        The open upstream artifact (schema already checked by :func:`open_artifact`).
    stage : str
        Its stage.
    reader : str
        The downstream stage about to run on it.
    path : path-like, optional
        For the message.

    Raises
    ------
    ArtifactError
        Naming the file and the first missing dataset or ``/group`` attribute, as listed in
        :mod:`meso_macro.outputs` (``docs/outputs.md``), or the first dataset ``reader`` reads
        (required or optional) that is not finite, not numeric or not of its row's shape
        (:func:`meso_macro.integrity.check_contents`).
    """
    from .integrity import check_contents
    from .outputs import read_by, required, required_attributes

    path = path if path is not None else getattr(f, "filename", None)
    for name in required(stage, reader):
        if name not in f or not hasattr(f[name], "shape"):
            raise ArtifactError(f"missing dataset '{name}' that {reader} reads (not a complete "
                                f"{stage} artifact; see docs/outputs.md)", path=path, key=name)
    for group, name in required_attributes(stage, reader):
        g = f[group] if group in f else None
        if g is None or name not in g.attrs:
            raise ArtifactError(f"missing attribute {name!r} of /{group} that {reader} reads "
                                f"(not a complete {stage} artifact; see docs/outputs.md)",
                                path=path, key=f"{group}.{name}")
    check_contents(f, read_by(stage, reader), required_attributes(stage, reader, True), path)


def artifact_config(f) -> dict:
    """The resolved config recorded in an open artifact, as a dict.

    A key the recorded config lacks (the artifact was made before the key existed) takes its
    default, the value that reproduces what that run computed.
    """
    import yaml

    from .config.walk import default_config

    return _with_defaults(yaml.safe_load(str(f.attrs["config"])), default_config())


def _with_defaults(cfg: dict, defaults: dict) -> dict:
    """``cfg`` with every key of ``defaults`` it lacks added (nested, ``cfg`` wins)."""
    out = dict(cfg)
    for k, v in defaults.items():
        if k not in out:
            out[k] = v
        elif isinstance(v, dict) and isinstance(out[k], dict):
            out[k] = _with_defaults(out[k], v)
    return out


#: Config sections every stage of one scene must share with its upstream artifacts.
SHARED_SECTIONS = ("surface", "material")


def check_upstream(cfg: dict, f, path) -> None:
    """Refuse an upstream artifact that belongs to another scene.

    The ``surface`` and ``material`` sections of the stage's resolved config must equal those
    recorded in the upstream artifact (both scales are the same rubber; the fit was identified
    on that surface).

    Raises
    ------
    ArtifactError
        Naming the first differing key and both values.
    """
    up = artifact_config(f)
    for sec in SHARED_SECTIONS:
        d = first_difference({sec: cfg.get(sec, {})}, {sec: up.get(sec, {})})
        if d:
            key, mine, theirs = d
            raise ArtifactError(
                f"was made with {key} = {theirs!r} but this config has {mine!r}; "
                f"the {', '.join(SHARED_SECTIONS)} sections must match along the loop",
                path=path, key=key)


def lineage(f) -> dict:
    """``{stage: sha256}`` of every ancestor artifact recorded in an open artifact."""
    return json.loads(str(f.attrs.get("lineage", "{}")))


def check_lineage(upstream: dict, paths: dict) -> dict:
    """Combine the upstream artifacts' lineages; refuse two that disagree on a common ancestor.

    Parameters
    ----------
    upstream : dict of str to h5py.File
        The open upstream artifacts by stage.
    paths : dict of str to path
        Their paths.

    Returns
    -------
    dict
        The lineage of the new artifact: ``{stage: sha256}`` of all ancestors.

    Raises
    ------
    ArtifactError
        E.g. ``--nft a.h5`` given to localize while ``--fem`` was fitted from another NFT.
    """
    out: dict[str, str] = {}
    origin: dict[str, str] = {}
    for stage, f in upstream.items():
        entries = dict(lineage(f))
        entries[stage] = sha256_file(paths[stage])
        for anc, sha in entries.items():
            if anc in out and out[anc] != sha:
                raise ArtifactError(
                    f"descends from another {anc} artifact than {origin[anc]} "
                    f"(sha256 {sha[:12]} vs {out[anc][:12]})", path=paths[stage], key=anc)
            out.setdefault(anc, sha)
            origin.setdefault(anc, str(paths[stage]))
    return out


def summary(path) -> dict:
    """A JSON-able summary of any artifact: root attributes and every dataset's shape/units."""
    f = open_artifact(path, None)
    with f:
        out = {k: (str(v) if not isinstance(v, (int, float)) else v) for k, v in f.attrs.items()
               if k != "config"}
        out["inputs"] = json.loads(out.get("inputs", "[]"))
        out["path"] = str(path)
        out["size_bytes"] = Path(path).stat().st_size
        ds = {}
        attrs = {}

        def visit(name, obj):
            import h5py
            if isinstance(obj, h5py.Dataset):
                ds[name] = {"shape": list(obj.shape), "dtype": str(obj.dtype),
                            "units": str(obj.attrs.get("units", ""))}
            elif len(obj.attrs):
                attrs[name] = {k: _jsonable(v) for k, v in obj.attrs.items()}

        f.visititems(visit)
        out["datasets"] = ds
        out["group_attrs"] = attrs
    return out


def _jsonable(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating,)):
        return float(v)
    if isinstance(v, bytes):
        return v.decode()
    return v if isinstance(v, (int, float, str, bool, list)) else str(v)
