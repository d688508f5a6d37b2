"""Macroscale friction laws (docs/model.md §2): subloading and Coulomb, vectorised and jitted.

* :mod:`.state` — the state layout ``(n, 3) = [ft_x, ft_y, R]``, declared once.
* :mod:`.tables` — monotone C¹ (PCHIP) tables of a function of fn: ``T(fn)``, ``αt(fn)``.
* :mod:`.subloading` — the subloading-friction return mapping and consistent tangent, with
  the pressure-dependence forms (exp | table sliding stress, constant | table stiffness).
* :mod:`.coulomb` — the Coulomb law with the same signature.
* :mod:`.laws` — the façade and the law registry: :func:`make_law`, :func:`stick_slip`.
* :mod:`.driver` — the point driver along prescribed histories ``p(t)`` or ``fn(t)`` and ``u(t)``.

The package takes parameters only: reading fit artifacts and config-derived defaults (the
penalty from ``fem.mesh.h_contact``) live in the stages (:mod:`meso_macro.stages.law`).
"""

from .laws import REGISTRY, Law, LawResult, make_law, stick_slip

__all__ = ["Law", "LawResult", "REGISTRY", "make_law", "stick_slip"]
