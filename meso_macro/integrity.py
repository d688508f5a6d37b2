"""Integrity of an artifact read back: checksums, and the datasets a stage reads against the table.

Two checks, both exit 2 naming the file and the dataset:

* **checksums** (:func:`verify_checksums`): every dataset of an artifact is written with HDF5's
  Fletcher32 filter (:func:`storage`, used by :func:`meso_macro.artifacts.put`) and every
  object header of the file format ``libver="v110"`` carries a checksum, so a changed byte in
  the data or the metadata fails its chunk's or header's checksum when read.  Every chunk of every dataset is read
  once when an artifact is opened (:func:`meso_macro.artifacts.open_artifact`); a scalar or
  empty dataset holds no chunk and is covered by its header's checksum only.
* **contents** (:func:`check_contents`): each numeric dataset a downstream stage reads is
  finite, of a numeric dtype (an integer one where the table says ``int``) and of the shape
  of its row in :mod:`meso_macro.outputs`: the right number of axes, literal sizes equal
  (``(T, c, 2)``: last axis 2), and one size per shape symbol across the datasets (``c`` in
  ``contact/fn`` (T, c) is ``mesh/contact_nodes`` (c,)).  The numeric attributes it reads
  (the fitted law's parameters) must be finite too.

The same checks verify a file that is not an artifact (an FE checkpoint,
:mod:`meso_macro.fem.checkpoint`): :func:`require_checksums` refuses a dataset written without
its checksum, and the keywords ``rerun``/``advice``/``table`` put that file's own advice and
layout reference in the messages.
"""

from __future__ import annotations

import re

import numpy as np

from .errors import ArtifactError

#: Errors h5py raises reading a damaged file (a failed checksum is an OSError).
READ_ERRORS = (OSError, KeyError, RuntimeError, ValueError, TypeError)
_RERUN = "the file changed after it was written (disk error or partial copy); rerun the stage"
#: What :func:`check_array` says of a non-finite value by default.
_BROKEN = "the upstream run is broken, rerun it"
#: Where :func:`check_array`'s shapes are documented by default.
_TABLE = "docs/outputs.md"


def checksummed(shape, dtype=None) -> dict:
    """``create_dataset`` keywords of a checksummed dataset of ``shape``: ``chunks`` (one
    chunk) and ``fletcher32``; ``{}`` for a scalar, an empty array or a variable-length
    string (not chunkable or not worth it)."""
    shape = tuple(shape)
    if not shape or 0 in shape or (dtype is not None and np.dtype(dtype).kind == "O"):
        return {}
    return {"chunks": shape, "fletcher32": True}


def storage(arr) -> dict:
    """``create_dataset`` keywords of the array ``arr`` as mmc writes it: :func:`checksummed`,
    and above 1 MB chunks of about 1 MB along the first axis (one chunk below)."""
    kw = checksummed(arr.shape, arr.dtype)
    if "chunks" in kw and arr.nbytes > (1 << 20) and arr.shape[0] > 1:
        row = max(1, arr.nbytes // arr.shape[0])
        kw["chunks"] = (max(1, min(arr.shape[0], (1 << 20) // row)),) + arr.shape[1:]
    return kw


def verify_checksums(f, path, *, rerun: str = _RERUN) -> None:
    """Read every attribute of every object and every chunk of every dataset of the open
    file ``f`` (HDF5 verifies the checksums as it reads).

    ``rerun`` is the advice the message ends with (default: rerun the stage).

    Raises
    ------
    ArtifactError
        Naming the group or dataset whose checksum (or header) fails.
    """
    import h5py

    names = []

    def visit(name, obj):
        names.append((name, isinstance(obj, h5py.Dataset)))

    try:
        f.visititems(visit)
    except READ_ERRORS:
        raise ArtifactError(f"unreadable group structure: {rerun}", path=path) from None
    for name, is_dataset in [("/", False)] + names:
        try:
            obj = f[name]
            dict(obj.attrs.items())
            if is_dataset:
                _read_all(obj)
        except READ_ERRORS:
            what = "checksum or read failure" if is_dataset else "unreadable attributes"
            raise ArtifactError(f"{what}: {rerun}", path=path, key=name) from None


def require_checksums(f, path, *, rerun: str = _RERUN) -> None:
    """Refuse a dataset of the open file ``f`` that could carry a Fletcher32 checksum but
    does not (every non-empty, non-scalar dataset of a fixed-size dtype is written with one:
    :func:`checksummed`).

    Raises
    ------
    ArtifactError
        Naming the first such dataset.
    """
    import h5py

    names = []
    f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
    for name in names:
        ds = f[name]
        chunkable = ds.shape and ds.size and ds.dtype.kind != "O"
        if chunkable and not ds.fletcher32:
            raise ArtifactError(f"written without its Fletcher32 checksum, so a changed byte "
                                f"would go unnoticed: {rerun}", path=path, key=name)


def _read_all(ds) -> None:
    """Read ``ds`` chunk by chunk (bounded memory), or whole when it is not chunked."""
    if ds.chunks is None or not ds.size:
        ds[()]
        return
    for sel in ds.iter_chunks():
        ds[sel]


_SHAPE = re.compile(r"^\((.*)\)$")


def shape_axes(shape: str) -> list[str]:
    """``"(T, c, 2)"`` -> ``["T", "c", "2"]``; ``"()"`` -> ``[]``."""
    m = _SHAPE.match(shape.strip())
    inner = m.group(1) if m else shape
    return [a.strip() for a in inner.split(",") if a.strip()]


def _check_shape(name, arr_shape, axes, sizes, path, table=_TABLE, tail="") -> None:
    if len(arr_shape) != len(axes):
        raise ArtifactError(f"has shape {tuple(arr_shape)}, expected {len(axes)} axes "
                            f"({', '.join(axes)}) ({table}){tail}", path=path, key=name)
    for ax, n in zip(axes, arr_shape):
        if ax.isdigit():
            ok = n == int(ax)
        elif ax.isidentifier():
            ok = sizes.setdefault(ax, (n, name))[0] == n
        else:                                   # an expression (T + 1): not bound
            ok = True
        if not ok:
            want = ax if ax.isdigit() else f"{ax} = {sizes[ax][0]} as in {sizes[ax][1]}"
            raise ArtifactError(f"has shape {tuple(arr_shape)}: axis {ax} is {n}, expected "
                                f"{want} ({table}){tail}", path=path, key=name)


def check_array(name: str, arr, row, sizes: dict, path, *, advice: str | None = None,
                table: str = _TABLE) -> None:
    """One dataset against its table row: dtype, shape (binding ``sizes``), finiteness.

    ``sizes`` maps a shape symbol to ``(size, where it was bound)``; pre-bound entries fix a
    symbol's size in advance.  ``advice`` ends every message (default: an artifact's, "the
    upstream run is broken, rerun it", after a non-finite value only), ``table`` is where the
    shapes are documented (default ``docs/outputs.md``).

    Raises
    ------
    ArtifactError
        Naming the dataset and what is wrong with it.
    """
    tail = f"; {advice}" if advice else ""
    kind = arr.dtype.kind
    want_int = getattr(row, "dtype", "") == "int"
    if kind not in ("iu" if want_int else "iuf"):
        want = "an integer" if want_int else "a numeric"
        raise ArtifactError(f"has dtype {arr.dtype}, expected {want} dtype ({table}){tail}",
                            path=path, key=name)
    _check_shape(name, arr.shape, shape_axes(row.shape), sizes, path, table, tail)
    if kind == "f":
        allow = getattr(row, "dtype", "")
        bad = (np.isinf(arr) if allow == "nan" else
               np.isnan(arr) | (np.isneginf(arr) if allow == "inf" else np.isinf(arr)))
        if bad.any():
            first = tuple(int(i) for i in np.argwhere(bad)[0])
            raise ArtifactError(f"holds {int(bad.sum())} NaN or infinite value(s) of {arr.size} "
                                f"(first at {first}); {advice or _BROKEN}", path=path,
                                key=name)


def check_contents(f, rows, attributes, path) -> None:
    """:func:`check_array` on the datasets ``rows`` present in ``f``; numeric attributes
    ``attributes`` (``(group, name)``) finite.

    Raises
    ------
    ArtifactError
    """
    sizes: dict = {}
    for row in rows:
        if row.name not in f:
            continue
        try:
            arr = f[row.name][()]
        except READ_ERRORS:
            raise ArtifactError(f"checksum or read failure: {_RERUN}", path=path,
                                key=row.name) from None
        check_array(row.name, np.asarray(arr), row, sizes, path)
    for group, name in attributes:
        v = f[group].attrs.get(name) if group in f else None
        a = np.asarray(v) if v is not None else None
        if a is not None and a.dtype.kind == "f" and not np.isfinite(a).all():
            shown = np.array2string(a.ravel(), threshold=8, max_line_width=10 ** 9)
            raise ArtifactError(f"attribute {name!r} of /{group} is not finite ({shown}); the "
                                "upstream run is broken, rerun it", path=path,
                                key=f"{group}.{name}")
