r"""Checkpoints of a running FE analysis, and resuming from them (``mmc fem --resume``).

A checkpoint is everything the load stepping of :func:`meso_macro.fem.stepping.run` needs to
continue from its last converged step as if it had never stopped: the phase and time reached,
the step size the step control would try next, the committed state (solver unknowns ``x``,
friction-law state, tangential displacement ``u``, press, plate position), the state before it
(for the sliding-step extrapolation predictor) and every recorded step so far.  The mesh, the
stiffness and its factorisation are *not* stored: they are rebuilt from the config, which must
therefore be the same (the stepping is deterministic, so a resumed run reproduces the
uninterrupted one step for step).

File layout (HDF5, ``<output stem>.ckpt.h5`` beside the artifact; written atomically by
temporary file + rename, so a kill during the write keeps the previous checkpoint)::

    attrs: kind "mmc.fem-checkpoint/2", mmc_version, created, config (YAML), identity (JSON),
           phase, t (s), h (s), step, wall_s (s), saves
    committed/{x, state, u[, memo]} + attrs press, plate_x   previous/... (sliding phase only)
    history/<field> (T, ...) one row per recorded step  history/residuals + residual_offsets

The shape of every dataset is :data:`LAYOUT`, in the symbols ``N`` solver unknowns, ``c``
candidates, ``s`` law-state columns, ``T = step + 1`` recorded steps, ``K`` residuals of all
steps, ``m``/``m_previous`` rows of the kept preconditioner.

What must match on resume is the *identity*: the resolved config without the keys that only
shape the output or the checkpointing (:data:`FREE_KEYS`) and the SHA-256 of every upstream
artifact.  A mismatch names the first differing key.

Notes
-----
A checkpoint is verified like an artifact before anything is resumed from it
(docs/reliability.md, *Checkpoints*).  Every non-empty dataset is written with HDF5's
Fletcher32 checksum (:func:`meso_macro.integrity.checksummed`) in the v110 format, whose object
headers carry checksums; :func:`load` reads every attribute and chunk once
(:func:`meso_macro.integrity.verify_checksums`), refuses a dataset without its checksum
(:func:`~meso_macro.integrity.require_checksums`), then checks each dataset of :data:`LAYOUT`
(:func:`~meso_macro.integrity.check_array`: numeric, integer where the row says ``int``, of its
shape with ``N`` and ``c`` those of the rebuilt model and ``T`` the recorded step count, finite)
and the numeric attributes (finite).  Any failure is an
:class:`~meso_macro.errors.InputError` (exit 2) naming the file and the dataset; the file is
kept, and a run without ``--resume`` replaces it.  A checkpoint of format
``mmc.fem-checkpoint/1`` carries no dataset checksums and is refused the same way.
"""
from __future__ import annotations

import datetime as _dt
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import InputError
from .state import Committed, History, Snapshot

__all__ = ["Snapshot", "Checkpointer", "checkpoint_path", "identity", "save", "load",
           "FREE_KEYS", "KIND", "LAYOUT"]

#: Format tag of the checkpoint file.
KIND = "mmc.fem-checkpoint/2"
#: Format tags of checkpoints this version refuses, with the reason.
_OLD_KINDS = {"mmc.fem-checkpoint/1": "it carries no dataset checksums, so it cannot be "
                                      "verified"}

#: How a checkpoint that fails its verification is answered (it is kept, never resumed).
_ADVICE = ("the checkpoint is damaged (disk error, partial copy or an edit) and is not "
           "resumed from; it is kept: rerun without --resume, which replaces it")


@dataclass(frozen=True)
class Row:
    """One dataset of a checkpoint: its path, shape (symbols of the module docstring) and
    ``dtype`` (``"int"``: integers; ``""``: finite reals), as :func:`meso_macro.integrity
    .check_array` reads them."""

    name: str
    shape: str
    dtype: str = ""


def _state_rows(group: str, memo: str) -> tuple[Row, ...]:
    return (Row(f"{group}/x", "(N,)"), Row(f"{group}/state", "(c, s)"),
            Row(f"{group}/u", "(c, 2)"), Row(f"{group}/memo", f"({memo}, 11)"))


_INT = ("n_stick", "n_slip", "n_contact", "iterations", "cutbacks")
_HISTORY_SHAPES = {"force": "(T, 3)", "fn": "(T, c)", "R": "(T, c)", "p": "(T, c)",
                   "ft": "(T, c, 2)", "u": "(T, c, 2)", "x": "(T, N)"}

#: Every dataset a checkpoint may hold (``*/memo`` only with a kept preconditioner,
#: ``previous/*`` only mid-phase; the rest always).
LAYOUT: tuple[Row, ...] = (
    *_state_rows("committed", "m"), *_state_rows("previous", "m_previous"),
    *(Row(f"history/{k}", _HISTORY_SHAPES.get(k, "(T,)"), "int" if k in _INT else "")
      for k in History.SCALARS + History.ARRAYS),
    Row("history/residuals", "(K,)"), Row("history/residual_offsets", "(T + 1,)", "int"))

#: Config keys that may change between the interrupted run and its resumption.
FREE_KEYS = ("fem.checkpoint_every", "fem.field_every", "fem.xdmf", "preset")


def checkpoint_path(out) -> Path:
    """``fem.h5`` → ``fem.ckpt.h5`` (beside the artifact)."""
    out = Path(out)
    return out.with_name(out.stem + ".ckpt.h5")


def _strip(cfg: dict) -> dict:
    out = json.loads(json.dumps(cfg))
    for key in FREE_KEYS:
        *parents, leaf = key.split(".")
        d = out
        for p in parents:
            d = d.get(p, {})
        d.pop(leaf, None)
    return out


def identity(cfg: dict, upstream_sha: dict) -> dict:
    """What a resumed run must share with the checkpoint.

    Parameters
    ----------
    cfg : dict
        Resolved config.
    upstream_sha : dict
        ``{name: sha256}`` of the upstream artifacts (``{"fit": ...}`` or empty).
    """
    return {"config": _strip(cfg), "upstream": dict(sorted(upstream_sha.items()))}


def _put(group, name, data) -> None:
    """Dataset ``name`` stored as the artifacts' datasets are (Fletcher32 checksum, chunks of
    about 1 MB: :func:`meso_macro.integrity.storage`); a disk error stops the writer here
    (:func:`meso_macro.diskio.raise_if_failed`)."""
    from ..diskio import raise_if_failed
    from ..integrity import storage

    arr = np.asarray(data)
    group.create_dataset(name, data=arr, **storage(arr))
    raise_if_failed(group)


def _put_committed(g, c):
    _put(g, "x", c.x)
    _put(g, "state", c.state)
    _put(g, "u", c.u)
    g.attrs["press"] = float(c.press)
    g.attrs["plate_x"] = float(c.plate_x)
    if c.memo is not None:
        _put(g, "memo", c.memo)


def _get_committed(g):
    return Committed(x=g["x"][()], state=g["state"][()], u=g["u"][()],
                     press=float(g.attrs["press"]), plate_x=float(g.attrs["plate_x"]),
                     memo=g["memo"][()] if "memo" in g else None)


def save(path, snap: Snapshot, ident: dict, config_text: str = "", saves: int = 1) -> None:
    """Write ``snap`` to ``path`` atomically (temporary file + rename).

    Parameters
    ----------
    path : path-like
    snap : Snapshot
    ident : dict
        :func:`identity` of the run.
    config_text : str
        The resolved config as YAML (for the reader; the check uses ``ident``).
    saves : int
        Checkpoints written by this run so far (recorded).
    """
    from ..diskio import atomic_path, h5_writing

    with atomic_path(path) as tmp, h5_writing(tmp) as f:
        f.attrs["kind"] = KIND
        f.attrs["mmc_version"] = __version__
        f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        f.attrs["config"] = config_text
        f.attrs["identity"] = json.dumps(ident, sort_keys=True)
        f.attrs["phase"] = int(snap.phase)
        f.attrs["t"] = float(snap.t)
        f.attrs["h"] = float(snap.h)
        f.attrs["step"] = int(snap.step)
        f.attrs["wall_s"] = float(snap.wall_s)
        f.attrs["saves"] = int(saves)
        _put_committed(f.create_group("committed"), snap.committed)
        if snap.previous is not None:
            _put_committed(f.create_group("previous"), snap.previous)
        g = f.create_group("history")
        n = snap.step + 1
        for k, rows in snap.history.rows.items():
            _put(g, k, np.asarray(rows[:n]))
        res = snap.history.residuals[:n]
        _put(g, "residuals", np.array([r for seq in res for r in seq], float))
        _put(g, "residual_offsets", np.cumsum([0] + [len(seq) for seq in res]).astype(np.int64))


def _mismatch(path, ident, stored):
    from ..nested import first_difference

    for name in sorted(set(ident["upstream"]) | set(stored.get("upstream", {}))):
        a, b = ident["upstream"].get(name), stored.get("upstream", {}).get(name)
        if a != b:
            raise InputError(f"was written with another --{name} artifact (sha256 "
                             f"{str(b)[:12]}…, this run's is {str(a)[:12]}…); rerun without "
                             f"--resume or pass the same --{name}", path=path, key=f"--{name}")
    d = first_difference(ident["config"], stored.get("config", {}))
    if d:
        key, mine, theirs = d
        raise InputError(f"was written with {key} = {theirs!r} but this config has {mine!r}; "
                         f"resume needs the same config (only {', '.join(FREE_KEYS)} may "
                         f"change), or rerun without --resume", path=path, key=key)


def load(path, ident: dict, n_unknowns: int, n_candidates: int) -> Snapshot:
    """Read a checkpoint, verify it and check it belongs to this run.

    Parameters
    ----------
    path : path-like
    ident : dict
        :func:`identity` of the run about to resume.
    n_unknowns, n_candidates : int
        Size of the rebuilt model's solver unknowns and candidate set.

    Returns
    -------
    Snapshot

    Raises
    ------
    InputError
        Not a checkpoint, unreadable, of the format without checksums, failing a checksum,
        with a dataset written without one, of another config or upstream artifact (naming
        the first differing key), of another discretisation, or with a dataset or attribute
        not of its :data:`LAYOUT` row (dtype, shape, finite values), naming the dataset.

    Notes
    -----
    Order: the format tag; every checksum (:func:`_verify_checksums`); the identity; the
    discretisation; every dataset and numeric attribute (:func:`_check_layout`).  Only then
    is the snapshot built.  The file is never modified or removed here.
    """
    import h5py

    path = Path(path)
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise InputError(f"is not a readable HDF5 file (truncated or damaged): {_ADVICE}",
                         path=path) from None
    with f:
        _check_kind(f, path)
        _verify_checksums(f, path)
        try:
            stored = json.loads(str(f.attrs["identity"]))
            _mismatch(path, ident, stored)
            x, state = f["committed/x"].shape, f["committed/state"].shape
            if (len(x), len(state)) == (1, 2) and (x[0], state[0]) != (n_unknowns,
                                                                      n_candidates):
                raise InputError(f"holds {x[0]} unknowns / {state[0]} candidates but the "
                                 f"rebuilt model has {n_unknowns} / {n_candidates} (another "
                                 "gmsh version?); rerun without --resume", path=path)
            _check_layout(f, path, n_unknowns, n_candidates)
            committed = _get_committed(f["committed"])
            previous = _get_committed(f["previous"]) if "previous" in f else None
            hist = History()
            g = f["history"]
            for k in hist.rows:
                hist.rows[k] = list(g[k][()])
            flat, off = g["residuals"][()], g["residual_offsets"][()]
            hist.residuals = [tuple(float(r) for r in flat[a:b])
                              for a, b in zip(off[:-1], off[1:])]
            snap = Snapshot(phase=int(f.attrs["phase"]), t=float(f.attrs["t"]),
                            h=float(f.attrs["h"]), committed=committed, previous=previous,
                            history=hist, step=len(hist) - 1,
                            wall_s=float(f.attrs["wall_s"]))
        except (KeyError, ValueError, TypeError) as err:
            raise InputError(f"is incomplete or damaged ({err}); {_ADVICE}", path=path) from None
    return snap


def _check_kind(f, path) -> None:
    """The format tag: this version's, or a refused older one (named with its reason)."""
    from ..integrity import READ_ERRORS

    try:
        kind = str(f.attrs.get("kind", ""))
        version = str(f.attrs.get("mmc_version", "?"))
    except READ_ERRORS:
        raise InputError(f"unreadable root attributes; {_ADVICE}", path=path,
                         key="kind") from None
    if kind in _OLD_KINDS:
        raise InputError(f"is a checkpoint of format {kind!r} (mmc {version}); "
                         f"{_OLD_KINDS[kind]} and is not resumed from: rerun without "
                         "--resume, which replaces it", path=path, key="kind")
    if kind != KIND:
        raise InputError(f"is not an mmc fem checkpoint (kind {KIND!r}); it is not resumed "
                         "from: rerun without --resume", path=path, key="kind")


def _verify_checksums(f, path) -> None:
    """Every attribute and chunk read once (HDF5 verifies the checksums) and every dataset
    written with its checksum (:mod:`meso_macro.integrity`)."""
    from ..integrity import require_checksums, verify_checksums

    verify_checksums(f, path, rerun=_ADVICE)
    require_checksums(f, path, rerun=_ADVICE)


#: Where the checkpoint's shapes are documented (the shape messages cite it).
_TABLE = "docs/reliability.md, Checkpoints"


def _check_layout(f, path, n_unknowns: int, n_candidates: int) -> None:
    """Each dataset of :data:`LAYOUT` (required unless ``memo`` or under an absent
    ``previous``; no other dataset) against its row, ``N``, ``c`` and ``T`` bound in advance;
    the residual offsets a partition of the residuals; the numeric attributes finite.

    Raises
    ------
    InputError
        Naming the dataset or attribute.
    """
    import h5py

    from ..integrity import check_array

    step = f.attrs["step"]
    if np.asarray(step).dtype.kind not in "iu" or int(step) < 0:
        raise InputError(f"attribute step is {step!r}, expected an integer >= 0; {_ADVICE}",
                         path=path, key="step")
    T = int(step) + 1
    sizes = {"N": (n_unknowns, "the rebuilt model"), "c": (n_candidates, "the rebuilt model"),
             "T": (T, "attribute step + 1")}
    known = {r.name for r in LAYOUT}
    names = []
    f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
    for name in names:
        if name not in known:
            raise InputError(f"is not a dataset of a checkpoint ({_TABLE}); {_ADVICE}",
                             path=path, key=name)
    for row in LAYOUT:
        optional = row.name.endswith("/memo") or (row.name.startswith("previous/")
                                                  and "previous" not in f)
        if row.name not in f:
            if optional:
                continue
            raise InputError(f"missing dataset ({_TABLE}); {_ADVICE}", path=path, key=row.name)
        check_array(row.name, np.asarray(f[row.name][()]), row, sizes, path, advice=_ADVICE,
                    table=_TABLE)
    off = f["history/residual_offsets"][()]
    K = f["history/residuals"].shape[0]
    if off.size != T + 1 or off[0] != 0 or off[-1] != K or np.any(np.diff(off) < 0):
        raise InputError(f"is not T + 1 = {T + 1} non-decreasing offsets from 0 to the {K} "
                         f"residuals; {_ADVICE}", path=path, key="history/residual_offsets")
    for group, name in (("/", "phase"), ("/", "t"), ("/", "h"), ("/", "wall_s"),
                        ("committed", "press"), ("committed", "plate_x"),
                        ("previous", "press"), ("previous", "plate_x")):
        if group not in f:
            continue
        v = np.asarray(f[group].attrs[name])
        if v.dtype.kind not in "iuf" or v.shape != () or not np.isfinite(v):
            where = name if group == "/" else f"{group}.{name}"
            raise InputError(f"attribute {name!r} is {v!r}, expected a finite number; "
                             f"{_ADVICE}", path=path, key=where)


class Checkpointer:
    """An observer of the load stepping that writes its snapshots to a checkpoint file.

    Called with a :class:`~meso_macro.fem.state.Snapshot` after each committed step
    (:func:`meso_macro.fem.stepping.run` ``observers``), it keeps the latest and writes it
    when at least ``every_s`` seconds of wall time passed since the last write;
    :meth:`flush` (after an interrupt) writes the latest if it is not on disk yet.

    Parameters
    ----------
    path : path-like
        Checkpoint file.
    ident : dict
        :func:`identity` of the run.
    every_s : float
        Wall time between periodic checkpoints (s); 0 disables them (:meth:`flush` still
        writes one).
    config_text : str
        Resolved config (recorded for the reader).
    clock : callable
        Monotonic clock (s); injectable for tests.
    saved_step : int, optional
        Step already on disk (a resumed run: the step it continued from).

    Attributes
    ----------
    saves : int
        Checkpoints written.
    time_s : float
        Wall time spent writing them (s).
    last_step : int or None
        Step of the checkpoint on disk.
    """

    def __init__(self, path, ident, every_s, config_text="", clock=time.monotonic,
                 saved_step=None):
        self.path = Path(path)
        self.ident = ident
        self.every_s = float(every_s)
        self.config_text = config_text
        self.clock = clock
        self.saves = 0
        self.time_s = 0.0
        self.last_step = saved_step
        self._latest = None
        self._last = clock()

    def __call__(self, snap: Snapshot) -> None:
        """Observe a committed step: keep it, write it if a periodic checkpoint is due."""
        self._latest = snap
        if self.due():
            self.save(snap)

    def due(self) -> bool:
        """A periodic checkpoint is due."""
        return self.every_s > 0.0 and self.clock() - self._last >= self.every_s

    def flush(self) -> None:
        """Write the latest observed snapshot (nothing if none, or if it is on disk)."""
        if self._latest is not None:
            self.save(self._latest)

    def save(self, snap: Snapshot) -> None:
        """Write ``snap`` (skipped if that step is already on disk)."""
        if snap.step == self.last_step:
            return
        t0 = time.perf_counter()
        save(self.path, snap, self.ident, self.config_text, self.saves + 1)
        self.saves += 1
        self.time_s += time.perf_counter() - t0
        self.last_step = snap.step
        self._last = self.clock()
