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

    attrs: kind "mmc.fem-checkpoint/1", mmc_version, created, config (YAML), identity (JSON),
           phase, t (s), h (s), step, wall_s (s), saves
    committed/{x, state, u[, memo]} + attrs press, plate_x   previous/... (sliding phase only)
    history/<field> (T, ...) one row per recorded step  history/residuals + residual_offsets

What must match on resume is the *identity*: the resolved config without the keys that only
shape the output or the checkpointing (:data:`FREE_KEYS`) and the SHA-256 of every upstream
artifact.  A mismatch names the first differing key.
"""
from __future__ import annotations

import datetime as _dt
import json
import time
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import InputError
from .state import Committed, History, Snapshot

__all__ = ["Snapshot", "Checkpointer", "checkpoint_path", "identity", "save", "load",
           "FREE_KEYS", "KIND"]

#: Format tag of the checkpoint file.
KIND = "mmc.fem-checkpoint/1"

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


def _put_committed(g, c):
    g.create_dataset("x", data=np.asarray(c.x))
    g.create_dataset("state", data=np.asarray(c.state))
    g.create_dataset("u", data=np.asarray(c.u))
    g.attrs["press"] = float(c.press)
    g.attrs["plate_x"] = float(c.plate_x)
    if c.memo is not None:
        g.create_dataset("memo", data=np.asarray(c.memo))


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
            g.create_dataset(k, data=np.asarray(rows[:n]))
        res = snap.history.residuals[:n]
        g.create_dataset("residuals", data=np.array([r for seq in res for r in seq], float))
        g.create_dataset("residual_offsets",
                         data=np.cumsum([0] + [len(seq) for seq in res]).astype(np.int64))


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
    """Read a checkpoint and check it belongs to this run.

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
        Not a checkpoint, unreadable, of another config or upstream artifact (naming the first
        differing key), or of another discretisation.
    """
    import h5py

    path = Path(path)
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise InputError("is not a readable HDF5 checkpoint; delete it or rerun without "
                         "--resume", path=path) from None
    with f:
        if str(f.attrs.get("kind", "")) != KIND:
            raise InputError(f"is not an mmc fem checkpoint (kind {KIND!r})", path=path,
                             key="kind")
        try:
            stored = json.loads(str(f.attrs["identity"]))
            _mismatch(path, ident, stored)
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
            raise InputError(f"is incomplete or damaged ({err}); delete it or rerun without "
                             "--resume", path=path) from None
    if committed.x.size != n_unknowns or committed.state.shape[0] != n_candidates:
        raise InputError(f"holds {committed.x.size} unknowns / {committed.state.shape[0]} "
                         f"candidates but the rebuilt model has {n_unknowns} / {n_candidates} "
                         "(another gmsh version?); rerun without --resume", path=path)
    lengths = {len(v) for v in hist.rows.values()} | {len(hist.residuals)}
    if len(lengths) != 1:
        raise InputError("has history fields of different lengths; delete it", path=path)
    return snap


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
