"""Integrity of an artifact read back: checksums, and the datasets a stage reads against the table.

Two checks, both exit 2 naming the file and the dataset:

* **checksums** (:func:`verify_checksums`): every dataset of an artifact is written with HDF5's
  Fletcher32 filter (:func:`meso_macro.artifacts.put`) and every object header of the file
  format ``libver="v110"`` carries a checksum, so a changed byte in the data or the metadata
  fails its chunk's or header's checksum when read.  Every chunk of every dataset is read
  once when an artifact is opened (:func:`meso_macro.artifacts.open_artifact`); a scalar or
  empty dataset holds no chunk and is covered by its header's checksum only.
* **contents** (:func:`check_contents`): each numeric dataset a downstream stage reads is
  finite, of a numeric dtype (an integer one where the table says ``int``) and of the shape
  of its row in :mod:`meso_macro.outputs`: the right number of axes, literal sizes equal
  (``(T, c, 2)``: last axis 2), and one size per shape symbol across the datasets (``c`` in
  ``contact/fn`` (T, c) is ``mesh/contact_nodes`` (c,)).  The numeric attributes it reads
  (the fitted law's parameters) must be finite too.
"""

from __future__ import annotations

import re

import numpy as np

from .errors import ArtifactError

#: Errors h5py raises reading a damaged file (a failed checksum is an OSError).
READ_ERRORS = (OSError, KeyError, RuntimeError, ValueError, TypeError)
_RERUN = "the file changed after it was written (disk error or partial copy); rerun the stage"


def verify_checksums(f, path) -> None:
    """Read every attribute of every object and every chunk of every dataset of the open
    file ``f`` (HDF5 verifies the checksums as it reads).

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
        raise ArtifactError(f"unreadable group structure: {_RERUN}", path=path) from None
    for name, is_dataset in [("/", False)] + names:
        try:
            obj = f[name]
            dict(obj.attrs.items())
            if is_dataset:
                _read_all(obj)
        except READ_ERRORS:
            what = "checksum or read failure" if is_dataset else "unreadable attributes"
            raise ArtifactError(f"{what}: {_RERUN}", path=path, key=name) from None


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


def _check_shape(name, arr_shape, axes, sizes, path) -> None:
    if len(arr_shape) != len(axes):
        raise ArtifactError(f"has shape {tuple(arr_shape)}, expected {len(axes)} axes "
                            f"({', '.join(axes)}) (docs/outputs.md)", path=path, key=name)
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
                                f"{want} (docs/outputs.md)", path=path, key=name)


def check_array(name: str, arr, row, sizes: dict, path) -> None:
    """One dataset against its table row: dtype, shape (binding ``sizes``), finiteness.

    Raises
    ------
    ArtifactError
        Naming the dataset and what is wrong with it.
    """
    kind = arr.dtype.kind
    want_int = getattr(row, "dtype", "") == "int"
    if kind not in ("iu" if want_int else "iuf"):
        want = "an integer" if want_int else "a numeric"
        raise ArtifactError(f"has dtype {arr.dtype}, expected {want} dtype (docs/outputs.md)",
                            path=path, key=name)
    _check_shape(name, arr.shape, shape_axes(row.shape), sizes, path)
    if kind == "f":
        allow = getattr(row, "dtype", "")
        bad = (np.isinf(arr) if allow == "nan" else
               np.isnan(arr) | (np.isneginf(arr) if allow == "inf" else np.isinf(arr)))
        if bad.any():
            first = tuple(int(i) for i in np.argwhere(bad)[0])
            raise ArtifactError(f"holds {int(bad.sum())} NaN or infinite value(s) of {arr.size} "
                                f"(first at {first}); the upstream run is broken, rerun it",
                                path=path, key=name)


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
