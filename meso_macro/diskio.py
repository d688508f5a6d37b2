"""Writing files so that no failure leaves a partial one: temporary path, rename, disk errors.

Every file mmc writes (artifacts, checkpoints, XDMF side files, figures, sweep summaries,
reports) is written to a temporary path in the destination folder and renamed over the
destination only when the writer finished (:func:`atomic_path`), so an interrupted or failed
write leaves nothing partial and never destroys the previous file.

A full disk (``ENOSPC``), a file-size limit (``EFBIG``, ``ulimit -f``), a quota (``EDQUOT``)
or an I/O error (``EIO``) inside the block becomes :class:`~meso_macro.errors.WriteError`
("could not write X: no space left on device", exit 1).  ``SIGXFSZ`` is ignored while mmc
writes: its default action kills the process (HDF5 then dies mid-flush); ignored, the write
fails with ``EFBIG`` instead and is reported like a full disk.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import signal
import tempfile
from pathlib import Path

from .errors import WriteError

#: errno values that mean "the disk cannot take this file" (reported, exit 1).
DISK_ERRNOS = {errno.ENOSPC: "no space left on device", errno.EFBIG: "file too large "
               "(file-size limit reached)", errno.EDQUOT: "disk quota exceeded",
               errno.EIO: "input/output error"}
_H5_ERRNO = re.compile(r"errno\s*=\s*(\d+)")


def disk_errno(exc: BaseException) -> int | None:
    """The :data:`DISK_ERRNOS` value behind ``exc`` (an OSError, or h5py's OSError whose
    message carries HDF5's ``errno = N``), else None."""
    if not isinstance(exc, OSError):
        return None
    if exc.errno in DISK_ERRNOS:
        return exc.errno
    m = _H5_ERRNO.search(str(exc))
    if m and int(m.group(1)) in DISK_ERRNOS:
        return int(m.group(1))
    for code, text in ((errno.ENOSPC, "No space left"), (errno.EFBIG, "File too large"),
                       (errno.EDQUOT, "quota exceeded")):
        if text in str(exc):
            return code
    return None


def ignore_sigxfsz() -> None:
    """Make a write beyond ``RLIMIT_FSIZE`` fail with ``EFBIG`` instead of killing mmc (main
    thread only; elsewhere nothing changes)."""
    if hasattr(signal, "SIGXFSZ"):
        with contextlib.suppress(ValueError):
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


@contextlib.contextmanager
def writing(path):
    """Report a disk error raised inside the block as :class:`WriteError` naming ``path``."""
    ignore_sigxfsz()
    try:
        yield
    except OSError as e:
        code = disk_errno(e)
        if code is None:
            raise
        raise WriteError(path, DISK_ERRNOS[code]) from None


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
    created and during the rename.  On any exception the temporary file is removed and
    whatever was at ``path`` is untouched; a disk error (:func:`writing`) is raised as
    :class:`~meso_macro.errors.WriteError` naming ``path``.
    """
    path = Path(path)
    with writing(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        with _published(path) as tmp:
            yield tmp


@contextlib.contextmanager
def _published(path: Path):
    """:func:`atomic_path`'s temporary file, renamed over ``path`` on success, else removed."""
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
