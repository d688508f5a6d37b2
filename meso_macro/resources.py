"""Memory the machine can give: large allocations are estimated and refused before they are made.

:func:`require_memory` compares an estimate with the memory available now (``MemAvailable``
of ``/proc/meminfo``, capped by the cgroup's limit minus its current usage when one is set)
and raises :class:`~meso_macro.errors.ConfigError` naming the config key that reduces the
estimate, so a scene too large for the machine exits 2 at once instead of swapping or being
killed by the OOM killer an hour in.  Imports nothing of the package but :mod:`.errors`, so
every numerics package may call it.
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import ConfigError

#: Environment variable overriding the available bytes (tests; a batch job's own budget).
ENV = "MMC_MEMORY_BYTES"
_GB = 1e9


def _meminfo_available(path="/proc/meminfo") -> int | None:
    try:
        for line in Path(path).read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _read_int(path: Path) -> int | None:
    try:
        text = path.read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None     # "max": no limit


def _cgroup_room(root="/sys/fs/cgroup") -> int | None:
    """Bytes left under this process's cgroup memory limit (v2, else v1), or None."""
    root = Path(root)
    for limit, usage in (("memory.max", "memory.current"),
                         ("memory/memory.limit_in_bytes", "memory/memory.usage_in_bytes")):
        lim = _read_int(root / limit)
        if lim is not None and lim < (1 << 60):        # v1 writes ~2^63 for "no limit"
            used = _read_int(root / usage) or 0
            return max(0, lim - used)
    return None


def available_memory() -> int | None:
    """Bytes that can be allocated now: ``MMC_MEMORY_BYTES`` if set, else the smaller of
    ``MemAvailable`` and the cgroup's room; None when neither is known (no check)."""
    env = os.environ.get(ENV, "").strip()
    if env:
        try:
            return int(float(env))
        except ValueError:
            raise ConfigError(f"{env!r} is not a number of bytes", key=ENV) from None
    known = [b for b in (_meminfo_available(), _cgroup_room()) if b is not None]
    return min(known) if known else None


def require_memory(nbytes: int, what: str, key: str) -> None:
    """Refuse an allocation of an estimated ``nbytes`` bytes that the machine cannot give.

    Parameters
    ----------
    nbytes : int
        The estimate (the arrays about to be allocated, plus what they take to compute).
    what : str
        What needs it, e.g. ``"the NFT's (levels x realizations x points) arrays"``.
    key : str
        The config key that reduces it, e.g. ``"nft.realizations"``.

    Raises
    ------
    ConfigError
        ``<what> needs an estimated X GB, more than the Y GB available; reduce <key>``.
    """
    avail = available_memory()
    if avail is not None and nbytes > avail:
        raise ConfigError(f"{what} needs an estimated {nbytes / _GB:.3g} GB, more than the "
                          f"{avail / _GB:.3g} GB available; reduce {key}")
