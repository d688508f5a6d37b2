"""Reading YAML files (configs, sweep files) that refuse a duplicated key.

PyYAML's ``safe_load`` keeps the last of two equal keys in a mapping and says nothing, so a
hand-edited ``material: {E: 1.5}`` followed by ``E: 15`` would run at E = 15.  YAML itself
requires the keys of a mapping to be unique; :func:`safe_load` enforces it at every depth and
names the key (dotted path from the root, ``[i]`` for a list item) and both line numbers.
"""

from __future__ import annotations

import yaml

from .errors import ConfigError


class UniqueKeyLoader(yaml.SafeLoader):
    """A :class:`yaml.SafeLoader` whose documents are checked for duplicated mapping keys.

    Notes
    -----
    The node tree is composed first (every node carries its ``start_mark``), walked once with
    the path of keys leading to each mapping, then constructed as by ``SafeLoader``.  The
    merge key ``<<`` is exempt (its entries are meant to be overridden).
    """

    def duplicate(self, node, path=""):
        """The first duplicated key below ``node`` as ``(dotted key, line1, line2)`` or None
        (lines 1-based)."""
        if isinstance(node, yaml.MappingNode):
            seen = {}
            for k, v in node.value:
                name = k.value if isinstance(k, yaml.ScalarNode) else k.start_mark.line
                full = f"{path}.{name}" if path else str(name)
                if name != "<<":
                    tag = (k.tag, name)
                    if tag in seen:
                        return full, seen[tag] + 1, k.start_mark.line + 1
                    seen[tag] = k.start_mark.line
                d = self.duplicate(v, full)
                if d:
                    return d
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                d = self.duplicate(item, f"{path}[{i}]")
                if d:
                    return d
        return None


def safe_load(text: str, path=None):
    """``yaml.safe_load(text)``, refusing a mapping that repeats a key.

    Parameters
    ----------
    text : str
        The YAML document.
    path : path-like, optional
        The file it came from (for the message).

    Returns
    -------
    object
        The document (None for an empty one).

    Raises
    ------
    yaml.YAMLError
        Malformed YAML (as ``yaml.safe_load``).
    ConfigError
        ``<path>: <key>: duplicate key at lines <i> and <j> (YAML keys must be unique)``.
    """
    loader = UniqueKeyLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        dup = loader.duplicate(node)
        if dup:
            key, first, second = dup
            raise ConfigError(f"duplicate key at lines {first} and {second} (YAML keys must be "
                              "unique; remove one)", path=path, key=key)
        return loader.construct_document(node)
    finally:
        loader.dispose()
