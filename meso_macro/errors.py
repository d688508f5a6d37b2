"""Exception types shared by every stage.

``InputError`` is bad input (config, artifact, option): the CLI prints its one-line message and
exits with code 2.  ``NumericalError`` is a numerical failure that survived cut-back: exit 1.
"""


class InputError(Exception):
    """Bad input. ``str(err)`` is a single line naming the file, the key and what is allowed."""

    def __init__(self, message, *, path=None, key=None):
        self.path = None if path is None else str(path)
        self.key = key
        parts = []
        if self.path:
            parts.append(self.path)
        if key:
            parts.append(key)
        parts.append(str(message))
        super().__init__(": ".join(parts))


class ConfigError(InputError):
    """A config file or ``--set`` override is invalid."""


class ArtifactError(InputError):
    """An HDF5 artifact is missing, unreadable, of the wrong stage or of an unsupported schema."""


class NumericalError(Exception):
    """A numerical failure that survived cut-back; the message says where (stage, step, time)."""


class Interrupted(KeyboardInterrupt):
    """Ctrl-C / SIGTERM where there is more to say than "no artifact written": ``note`` says
    what was kept and how to continue (the CLI prints ``interrupted; <note>``)."""

    def __init__(self, note: str):
        super().__init__(note)
        self.note = note


class WriteError(Exception):
    """A file could not be written (disk full, file-size limit, quota, I/O error): exit 1.
    ``str(err)`` is ``could not write <path>: <reason>``; nothing partial is left."""

    def __init__(self, path, reason: str):
        self.path, self.reason = str(path), reason
        super().__init__(f"could not write {path}: {reason}")
