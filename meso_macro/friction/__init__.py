"""Macroscale friction laws (spec §2): subloading friction and Coulomb, vectorised and jitted.

* :mod:`.state` — the state layout ``(n, 3) = [ft_x, ft_y, R]``, declared once.
* :mod:`.subloading` — the subloading-friction return mapping and consistent tangent.
* :mod:`.coulomb` — the Coulomb law with the same signature.
* :mod:`.laws` — the façade: :func:`make_law`, :func:`law_from_fit`, :func:`law_from_config`,
  :func:`stick_slip`.
* :mod:`.driver` — the point driver along prescribed histories ``p(t)`` or ``fn(t)`` and ``u(t)``.
"""

from .laws import Law, LawResult, law_from_config, law_from_fit, make_law, stick_slip

__all__ = ["Law", "LawResult", "make_law", "law_from_fit", "law_from_config", "stick_slip"]
