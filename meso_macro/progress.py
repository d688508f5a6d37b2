"""Progress bars of a stage: a factory ``bars(total, desc, unit)`` handed to it by the runner.

A stage never builds a bar itself: :func:`meso_macro.runner.run_stage` passes its ``run`` a
:class:`Bars` factory, by default :class:`TqdmBars` (tqdm on stderr, hidden with ``mmc -q``).
Each bar is a context manager whose ``update(n)`` the stage calls after each unit of work
(an NFT test, a converged FE step, a localized point), outside any block that holds signals;
:mod:`meso_macro.testing` hands in factories that interrupt or pause at a chosen update.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Protocol


class Bar(Protocol):
    """One progress bar: ``update(n)`` after ``n`` units of work, used in a ``with`` block."""

    def update(self, n: float = 1) -> object: ...

    def __enter__(self) -> Bar: ...

    def __exit__(self, *exc) -> object: ...


class Bars(Protocol):
    """The factory a stage makes its bars with.

    ``shown`` says whether bars are drawn (a stage's remaining direct tqdm bars follow it).
    """

    shown: bool

    def __call__(self, total: float, desc: str, unit: str = "test") -> Bar: ...


#: tqdm's format of a bar over simulated time (``unit="s"``: the fem stage).
TIME_FORMAT = "{l_bar}{bar}| t = {n:.3g}/{total:.3g} s [{elapsed}<{remaining}]"


@dataclass(frozen=True)
class TqdmBars:
    """tqdm bars on stderr that vanish when done; none drawn when ``shown`` is False."""

    shown: bool = True

    def __call__(self, total: float, desc: str, unit: str = "test") -> Bar:
        from tqdm import tqdm

        return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, disable=not self.shown,
                    leave=False, dynamic_ncols=True,
                    bar_format=TIME_FORMAT if unit == "s" else None)


#: No bars drawn: ``run_stage(..., bars=QUIET)`` (``mmc -q``).
QUIET = TqdmBars(shown=False)
