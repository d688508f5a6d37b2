"""The condition language of the output table's ``when`` (:mod:`meso_macro.outputs`).

A row's ``when`` is one condition on the resolved config, or several joined by `` | `` (any;
`` & `` binds tighter: all): ``"key"`` (a flag true or a count > 0), ``"key=value"`` or
``"key!=value"`` (the value compared as text, e.g. ``"localize.mode=zone"``,
``"surface.source!=gaussian"``); ``""`` always holds.
"""

from __future__ import annotations

import re


def conditions(when: str) -> list[tuple[str, str, str | None]]:
    """``when`` split into ``(key, op, value)``: op ``"="``, ``"!="`` or ``"on"`` (value None).

    Notes
    -----
    ``"a.b=v | c.d"`` -> ``[("a.b", "=", "v"), ("c.d", "on", None)]``; ``""`` -> ``[]``.
    """
    out = []
    for part in filter(None, (p.strip() for p in re.split(r"[|&]", when))):
        if "!=" in part:
            k, v = part.split("!=", 1)
            out.append((k.strip(), "!=", v.strip()))
        elif "=" in part:
            k, v = part.split("=", 1)
            out.append((k.strip(), "=", v.strip()))
        else:
            out.append((part, "on", None))
    return out


def _value(cfg: dict, key: str):
    v = cfg
    for part in key.split("."):
        v = v[part]
    return v


def enabled(cfg: dict, when: str) -> bool:
    """Whether a row with condition ``when`` (module docstring) is written under ``cfg``.

    Notes
    -----
    Any of the ``|``-joined conditions holds: ``key`` -- the value is true and, if a number,
    > 0; ``key=v`` / ``key!=v`` -- ``str(value) == v`` / ``!=``.  ``""`` always holds.
    """
    return any(all(_holds(cfg, *c) for c in conditions(part)) for part in when.split("|"))


def _holds(cfg, key, op, want) -> bool:
    v = _value(cfg, key)
    if op == "on":
        return bool(v) and not (isinstance(v, (int, float)) and v <= 0)
    return (str(v) == want) == (op == "=")
