"""HDF5 artifacts: the contract between stages (see ``interface.md``).

Every artifact carries the root attributes ``schema`` (``"mmc.<stage>/<major>"``), ``stage``,
``mmc_version``, ``created`` (ISO 8601 UTC), ``config`` (the resolved config as YAML),
``config_sha256`` and ``inputs`` (JSON list of ``{path, sha256, schema}`` of upstream
artifacts).  Datasets carry a ``units`` attribute.

Writing is atomic: :func:`atomic_artifact` writes to a temporary file in the destination folder
and renames it over the destination only when the writer finished without an exception, so a
failed or interrupted stage never leaves a partial artifact and never destroys an older one.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
import os
import signal
import tempfile
from pathlib import Path

import numpy as np

from . import __version__
from .errors import ArtifactError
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

    Large arrays (> 1 MB) are chunked along their first axis; no compression (it rarely pays
    for float data, see environment.md).
    """
    arr = np.asarray(data)
    kw = {}
    if arr.ndim >= 1 and arr.nbytes > (1 << 20) and arr.shape[0] > 1:
        row = max(1, arr.nbytes // arr.shape[0])
        kw["chunks"] = (max(1, min(arr.shape[0], (1 << 20) // row)),) + arr.shape[1:]
    if name in group:
        del group[name]
    ds = group.create_dataset(name, data=arr, **kw)
    ds.attrs["units"] = units
    for k, v in attrs.items():
        ds.attrs[k] = v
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
    ds = group.create_dataset(name, **kwargs)
    ds.attrs["units"] = o.units
    ds.attrs["doc"] = o.doc
    return ds


def _table_row(group, stage: str, name: str):
    from .outputs import row

    return row(stage, f"{group.name.strip('/')}/{name}".lstrip("/"))


@contextlib.contextmanager
def deferred_interrupts():
    """Hold SIGINT/SIGTERM inside the block (a rename, a commit) and deliver them after it."""
    received = []
    handlers = {}

    def _hold(signum, frame):
        received.append(signum)

    try:
        for s in (signal.SIGINT, signal.SIGTERM):
            handlers[s] = signal.signal(s, _hold)
    except ValueError:  # not in the main thread
        handlers = {}
    try:
        yield
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)
        for s in received:
            os.kill(os.getpid(), s)


def _term_as_keyboard_interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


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
        with h5py.File(tmp, "w") as f:
            f.attrs["schema"] = schema_string(stage)
            f.attrs["stage"] = stage
            f.attrs["mmc_version"] = __version__
            f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
            f.attrs["config"] = config_text
            f.attrs["config_sha256"] = sha256_text(config_text)
            f.attrs["inputs"] = json.dumps(recs)
            yield f


@contextlib.contextmanager
def atomic_path(path):
    """A temporary path beside ``path``, renamed over it only if the block succeeds.

    Yields
    ------
    pathlib.Path
        The temporary file (created empty, with the umask's permissions) in ``path``'s
        folder (created if missing).

    Notes
    -----
    SIGTERM raises ``KeyboardInterrupt`` inside the block (so ``kill`` cleans up like
    Ctrl-C), from before the temporary file is created; SIGINT/SIGTERM are held while it is
    created and during the rename.  On any exception the temporary
    file is removed and whatever was at ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    old_term = None
    try:                                # before the temporary file exists: a kill in between
        old_term = signal.signal(signal.SIGTERM, _term_as_keyboard_interrupt)  # would leak it
    except ValueError:
        pass
    tmp, ok = None, False
    try:
        with deferred_interrupts():     # the file exists exactly when ``tmp`` names it
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
            os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)   # mkstemp's 0600 would make the artifact private
        yield Path(tmp)
        with deferred_interrupts():
            os.replace(tmp, path)
            ok = True
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
        if not ok and tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)


def open_artifact(path, stage: str | tuple | None = None):
    """Open an artifact read-only after checking it is one of ours.

    Raises
    ------
    ArtifactError
        Missing file, not HDF5, no ``schema``, another stage than ``stage`` or a schema major
        version this version of mmc does not read.
    """
    import h5py

    path = Path(path)
    if not path.exists():
        raise ArtifactError("no such file", path=path)
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise ArtifactError("not an HDF5 file (expected an mmc artifact)", path=path) from None
    try:
        schema = f.attrs.get("schema")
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
        :mod:`meso_macro.outputs` (``docs/outputs.md``).
    """
    from .outputs import required, required_attributes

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


def artifact_config(f) -> dict:
    """The resolved config recorded in an open artifact, as a dict."""
    import yaml

    return yaml.safe_load(str(f.attrs["config"]))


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
