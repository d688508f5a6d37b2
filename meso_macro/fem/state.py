r"""The data of a running FE analysis: committed state, step records, history, snapshot.

:class:`Committed`
    The converged state a step starts from (solver unknowns, friction-law state, ``u``).
:class:`LoadPoint`
    Where on the load path a state sits: ``(t, press, plate_x)``.
:class:`StepRecord`
    What one converged step records (:func:`record_step` builds it from a contact response).
:class:`History`
    Every step's record, appended in order (step 0 is the unloaded state).
:class:`Snapshot`
    The resumable state after a converged step (what a checkpoint stores).

Only data and pure constructors live here: the load stepping that produces them is
:mod:`meso_macro.fem.stepping`, their file format :mod:`meso_macro.fem.checkpoint`.

Notes
-----
Shapes: ``T`` steps (including step 0), ``c`` candidates, ``N`` solver unknowns (condensed:
``3c`` contact loads; refactorising: the free DOFs).  Forces are those of the plate on the
**whole** hemisphere: a half model doubles x and z and reports y = 0.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

__all__ = ["Committed", "LoadPoint", "StepRecord", "History", "Snapshot", "record_step"]


@dataclass(frozen=True)
class Committed:
    """Converged state a step starts from.

    Attributes
    ----------
    x : ndarray, shape (N,)
        The solver's unknowns (condensed: contact loads ``f`` (3c,); refactor: ``u_f``).
    state : ndarray, shape (c, 3)
        Friction-law state.
    u : ndarray, shape (c, 2)
        Tangential displacement ``u`` of the candidates (mm).
    press, plate_x : float
        Pressing displacement and plate position of that state (mm).
    memo : ndarray or None
        The solver's reusable state after the step (:meth:`~meso_macro.fem.solver.Solver
        .memo`; condensed: the tangent blocks of its preconditioner and the groups of its
        updated rows).
    """

    x: np.ndarray
    state: np.ndarray
    u: np.ndarray
    press: float = 0.0
    plate_x: float = 0.0
    memo: np.ndarray | None = None


@dataclass(frozen=True)
class LoadPoint:
    """A point of the load path: time (s), pressing displacement (mm), plate position (mm)."""

    t: float
    press: float
    plate_x: float


@dataclass(frozen=True)
class StepRecord:
    """What one converged step records (one row of :class:`History`).

    Attributes
    ----------
    time, press, plate_x : float
        Load point (s, mm, mm).
    force : ndarray, shape (3,)
        Force of the plate on the whole body (N).
    fn, R, p : ndarray, shape (c,)
        Normal stress (MPa), normal-sliding ratio, penetration (mm).
    ft, u : ndarray, shape (c, 2)
        Friction stress (MPa), tangential displacement (mm).
    x : ndarray, shape (N,)
        The solver's unknowns (for the displacement fields).
    n_stick, n_slip, n_contact : int
        Candidates sticking, slipping, touching (``fn > 0``).
    contact_area : float
        Apparent contact area of the whole body (mm²).
    iterations, cutbacks : int
        Newton corrections and failed attempts before the step.
    residual : float
        Final relative residual.
    wall : float
        Wall time of the step, failed attempts included (s).
    residuals : tuple of float
        The residual history of the step's Newton solve.
    """

    time: float
    press: float
    plate_x: float
    force: np.ndarray
    fn: np.ndarray
    ft: np.ndarray
    u: np.ndarray
    R: np.ndarray
    p: np.ndarray
    x: np.ndarray
    n_stick: int
    n_slip: int
    n_contact: int
    contact_area: float
    iterations: int = 0
    cutbacks: int = 0
    residual: float = 0.0
    wall: float = 0.0
    residuals: tuple = ()


#: Integer fields of :class:`StepRecord` (cast to int64 by :meth:`History.arrays`).
_INTEGER_FIELDS = ("n_stick", "n_slip", "n_contact", "iterations", "cutbacks")


def record_step(law, cs, point: LoadPoint, resp, x, result=None, cutbacks=0, wall=0.0):
    """The :class:`StepRecord` of a converged contact response.

    Parameters
    ----------
    law : meso_macro.friction.laws.Law
        For the stick/slip classification (``law.stick_slip(state, fn)``: 1 stick, 2 slip).
    cs : meso_macro.fem.contact.ContactSet
    point : LoadPoint
    resp : meso_macro.fem.contact.ContactResponse
        The converged response.
    x : ndarray, shape (N,)
        The solver's unknowns.
    result : meso_macro.fem.newton.NewtonResult, optional
        The Newton solve (None for the unloaded step 0).
    cutbacks : int
        Failed attempts before the step.
    wall : float
        Wall time of the step (s).

    Returns
    -------
    StepRecord

    Notes
    -----
    ``contact_area = Σ_{fn_i > 0} A_i`` (doubled in the half model); the arrays are copied.
    """
    kind = law.stick_slip(resp.state, resp.fn)
    touching = resp.fn > 0.0
    area = float(cs.area[touching].sum()) * (2.0 if cs.half else 1.0)
    return StepRecord(
        time=float(point.t), press=float(point.press), plate_x=float(point.plate_x),
        force=cs.body_force(resp.force), fn=resp.fn.copy(), ft=resp.ft.copy(),
        u=resp.u.copy(), R=resp.state[:, 2].copy(), p=resp.p.copy(), x=np.array(x),
        n_stick=int(np.sum(kind == 1)), n_slip=int(np.sum(kind == 2)),
        n_contact=int(np.sum(touching)), contact_area=area,
        iterations=0 if result is None else int(result.iterations), cutbacks=int(cutbacks),
        residual=0.0 if result is None else float(result.residual), wall=float(wall),
        residuals=() if result is None else tuple(float(r) for r in result.history))


class History:
    """Per-step records (lists while running; :meth:`arrays` at the end).

    Fields (``T`` steps, ``c`` candidates): those of :class:`StepRecord`, ``rows[name]`` one
    entry per step; ``residuals`` the list of the steps' residual histories.
    """

    #: Scalar fields (one number per step).
    SCALARS = ("time", "press", "plate_x", "n_stick", "n_slip", "n_contact", "contact_area",
               "iterations", "cutbacks", "residual", "wall")
    #: Array fields (one array per step).
    ARRAYS = ("force", "fn", "ft", "u", "R", "p", "x")

    def __init__(self):
        self.rows = {k: [] for k in self.SCALARS + self.ARRAYS}
        self.residuals = []

    def __len__(self):
        return len(self.rows["time"])

    def append(self, rec: StepRecord) -> None:
        """Append one step.

        The ``rows`` lists grow one after the other; a reader that slices them to a step
        number it was given (:class:`Snapshot` ``step``) sees a consistent history even if
        this was interrupted half-way.
        """
        for f in fields(StepRecord):
            if f.name == "residuals":
                continue
            self.rows[f.name].append(getattr(rec, f.name))
        self.residuals.append(tuple(rec.residuals))

    def wall_total(self, upto=None) -> float:
        """Sum of the steps' wall times up to step ``upto`` (all by default) (s)."""
        w = self.rows["wall"]
        return float(sum(w if upto is None else w[:upto + 1]))

    def arrays(self) -> dict:
        """All fields as arrays (and ``residuals`` as a list of tuples)."""
        out = {k: np.asarray(v) for k, v in self.rows.items()}
        for k in _INTEGER_FIELDS:
            out[k] = out[k].astype(np.int64)
        out["residuals"] = list(self.residuals)
        return out


@dataclass
class Snapshot:
    """The resumable state of a run after a converged step.

    Attributes
    ----------
    phase : int
        Index of the phase in :meth:`~meso_macro.fem.stepping.Schedule.phases` being stepped.
    t : float
        Time reached (s).
    h : float
        The step the step control tries next (s).
    committed, previous : Committed
        Last converged state and the one before it (``previous`` is None at a phase start).
    history : History
        Every step recorded so far (step 0 included); a resumed run appends to it.  Only its
        first ``step + 1`` rows belong to the snapshot.
    step : int
        Number of the last recorded step when the snapshot was taken.
    wall_s : float
        Wall time spent stepping so far, over all resumed sessions (s).
    """

    phase: int
    t: float
    h: float
    committed: Committed
    previous: Committed | None
    history: History
    step: int
    wall_s: float = 0.0
