"""Nested dicts (resolved configs): the first dotted key at which two of them differ."""

from __future__ import annotations


def first_difference(a, b, prefix=""):
    """First dotted key at which the nested dicts ``a`` and ``b`` differ (or None).

    Returns
    -------
    (key, value in a, value in b) or None
        A key missing on one side has the value ``"<missing>"`` there.
    """
    for k in list(a) + [k for k in b if k not in a]:
        va, vb = a.get(k, "<missing>"), b.get(k, "<missing>")
        if isinstance(va, dict) and isinstance(vb, dict):
            d = first_difference(va, vb, f"{prefix}{k}.")
            if d:
                return d
        elif va != vb:
            return f"{prefix}{k}", va, vb
    return None
