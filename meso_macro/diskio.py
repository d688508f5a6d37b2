"""Writing files so that no failure leaves a partial one: temporary path, rename, disk errors.

Every file mmc writes (artifacts, checkpoints, XDMF side files, figures, sweep summaries,
reports) is written to a temporary path in the destination folder and renamed over the
destination only when the writer finished (:func:`atomic_path`), so an interrupted or failed
write leaves nothing partial and never destroys the previous file.

A full disk (``ENOSPC``), a file-size limit (``EFBIG``, ``ulimit -f``), a quota (``EDQUOT``)
or an I/O error (``EIO``) inside the block becomes :class:`~meso_macro.errors.WriteError`
("could not write X: no space left on device", exit 1).  ``SIGXFSZ`` is ignored
(:func:`ignore_sigxfsz`; CPython's own default, asserted for embedding programs) so that a
write over the file-size limit fails with ``EFBIG`` rather than killing the process.  HDF5
files are written through :class:`_GuardedFile` (:func:`h5_writing`): HDF5 does not survive
a failed write (under ``ulimit -f`` it printed destructor tracebacks, then crashed with a
segmentation fault), so it never sees one.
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


#: HDF5 file-format bounds of every file mmc writes: v110 object headers carry checksums
#: (:mod:`meso_macro.integrity`); HDF5 >= 1.10 reads them.
LIBVER = ("v110", "latest")


class _GuardedFile:
    """The file object HDF5 writes through (h5py's ``fileobj`` driver): a disk error is
    recorded, not returned to HDF5.

    Notes
    -----
    HDF5 does not survive a failed write: its later flushes fail again inside destructors
    (tracebacks printed from ``__dealloc__``) and it can crash (a segfault under ``ulimit
    -f``).  So the first ``ENOSPC``/``EFBIG``/``EDQUOT``/``EIO`` is kept in ``error`` and
    every later write is discarded (reported as done): HDF5 stays consistent, the file (a
    temporary one, about to be removed) closes cleanly and the error is raised afterwards
    (:func:`h5_writing`) or at the next dataset written (:func:`raise_if_failed`).
    """

    def __init__(self, path):
        self.f = open(path, "w+b", buffering=0)
        self.error: OSError | None = None

    def _guard(self, op, *args, default=None):
        if self.error is not None:
            return default
        try:
            return op(*args)
        except OSError as e:
            if disk_errno(e) is None:
                raise
            self.error = e
            return default

    def write(self, b) -> int:
        view = memoryview(b).cast("B")
        done = 0
        while done < len(view) and self.error is None:
            n = self._guard(self.f.write, view[done:], default=0)
            if not n and self.error is None:
                self.error = OSError(errno.EIO, "write returned 0 bytes")
            done += n or 0
        return len(view)

    def read(self, n=-1):
        return self.f.read(n)

    def readinto(self, b):
        return self.f.readinto(b)

    def seek(self, pos, whence=0):
        return self.f.seek(pos, whence)

    def tell(self):
        return self.f.tell()

    def truncate(self, size=None):
        self._guard(self.f.truncate, size)
        return size if size is not None else self.f.tell()

    def flush(self):
        self._guard(self.f.flush)

    def close(self):
        self.f.close()


#: The guarded files being written, by the ``filename`` h5py reports for them.
_OPEN: dict[str, _GuardedFile] = {}


def raise_if_failed(obj) -> None:
    """Raise the disk error recorded for the file of the h5py object ``obj`` (if any): the
    writer stops at the next dataset instead of computing on into a discarded file."""
    g = _OPEN.get(getattr(getattr(obj, "file", None), "filename", None))
    if g is not None and g.error is not None:
        raise g.error


@contextlib.contextmanager
def h5_writing(path):
    """``h5py.File`` for writing a new file at ``path`` (format :data:`LIBVER`) through
    :class:`_GuardedFile`: a disk error is raised (as OSError; :func:`writing` reports it)
    once HDF5 has closed the file cleanly."""
    import h5py

    raw = _GuardedFile(path)
    try:
        f = h5py.File(raw, "w", libver=LIBVER)
    except BaseException:
        raw.close()
        raise
    _OPEN[f.filename] = raw
    try:
        yield f
    finally:
        _OPEN.pop(f.filename, None)
        try:
            f.close()
        finally:
            raw.close()
    if raw.error is not None:
        raise raw.error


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
