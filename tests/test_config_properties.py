"""Property-based tests (hypothesis): valid configs resolve, invalid ones fail cleanly.

Invariants: every value drawn inside a key's documented range resolves and round-trips through
YAML; every value outside it (or an unknown key) raises ConfigError with one line naming that
key; arbitrary bytes as a config file give exit 0 or 2 from the CLI, never a traceback.
"""

import math

import yaml
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from meso_macro.cli import main
from meso_macro.config import all_keys, dump_config, resolve
from meso_macro.errors import ConfigError

KEYS = [(n, k) for n, k in all_keys() if n != "preset"]
CROSS = {"fem.press", "fem.radius", "fem.mesh.h_contact", "fem.mesh.h_far", "fem.mesh.r_refine",
         "surface.source"}    # surface.source: file needs surface.file (test_surface_sources)


def _nest(name, value):
    d = value
    for p in reversed(name.split(".")):
        d = {p: d}
    return d


def _num(k, integer):
    lo = -1e6 if k.lo is None else k.lo
    hi = 1e6 if k.hi is None else min(k.hi, 1e6)
    if integer:
        return st.integers(int(math.ceil(lo)) + (1 if k.lo_open else 0), int(hi))
    return st.floats(lo, hi, allow_nan=False, exclude_min=k.lo_open, exclude_max=k.hi_open)


def valid_value(k):
    if k.kind == "int":
        return _num(k, True)
    if k.kind == "float":
        return _num(k, False)
    if k.kind == "float_or_null":
        return st.none() | _num(k, False)
    if k.kind in ("int_or_all", "int_or_auto"):
        return st.just(k.kind.rsplit("_", 1)[1]) | _num(k, True)
    if k.kind == "bool":
        return st.booleans()
    if k.kind == "choice":
        return st.sampled_from(k.choices)
    if k.kind == "floats":
        return st.lists(st.floats(1e-6, 1e3), min_size=1, max_size=6, unique=True).map(sorted)
    if k.kind == "points":
        return st.dictionaries(st.from_regex(r"[a-z][a-z0-9_]{0,6}", fullmatch=True),
                               st.tuples(st.floats(-5, 5), st.floats(-5, 5)).map(list),
                               min_size=1, max_size=3)
    if k.kind == "path":
        return st.none() | st.sampled_from(["scan.x3p", "/data/scan.plu"])
    if k.kind == "times":
        return st.just("auto") | st.lists(st.floats(0, 100), min_size=3, max_size=3,
                                          unique=True).map(sorted)
    if k.kind == "pairs":
        return st.lists(st.tuples(st.floats(1e-3, 1e3), st.floats(1e-3, 1e3)), max_size=3,
                        unique_by=lambda xy: xy[1]).map(lambda v: [list(xy) for xy in v])
    raise AssertionError(k.kind)


def invalid_value(k):
    bad = st.sampled_from(["abc", [1, 2], {"x": 1}, float("nan"), float("inf")])
    if k.kind in ("int", "float", "float_or_null", "int_or_all", "int_or_auto"):
        outs = []
        if k.lo is not None:
            outs.append(st.just(k.lo - 1.0 if not k.lo_open else k.lo))
        if k.hi is not None:
            outs.append(st.just(k.hi + 1.0 if not k.hi_open else k.hi))
        if k.kind in ("int", "int_or_all", "int_or_auto"):
            outs.append(st.just(2.5))
        return st.one_of(bad, *outs)
    if k.kind == "bool":
        return st.sampled_from(["yes", 1, 0.0, None, [True]])
    if k.kind == "choice":
        return st.text(min_size=1, max_size=8).filter(lambda s: s not in k.choices)
    if k.kind == "floats":
        return st.sampled_from([[], [0.2, 0.1], [-1.0], ["a"], [0.1, float("nan")]])
    if k.kind == "points":
        return st.sampled_from([{}, {"a": [1.0]}, {"a": "x"}, [1, 2], {"a b": [0, 0]}])
    if k.kind == "path":
        return st.sampled_from([[1, 2], {"x": 1}, 3.0, "", True])
    if k.kind == "times":
        return st.sampled_from(["never", [1.0, 2.0], [3.0, 2.0, 1.0], [-1.0, 0.0, 1.0]])
    if k.kind == "pairs":
        return st.sampled_from(["x", [1.0], [[1.0]], [[0.0, 1.0]], [[1.0, -1.0]],
                                [[1.0, 1.0], [2.0, 1.0]], [["a", 1.0]]])
    raise AssertionError(k.kind)


@st.composite
def key_and_valid(draw):
    name, k = draw(st.sampled_from(KEYS))
    return name, draw(valid_value(k))


@st.composite
def key_and_invalid(draw):
    name, k = draw(st.sampled_from(KEYS))
    return name, draw(invalid_value(k))


@settings(max_examples=300, deadline=None)
@given(st.lists(key_and_valid(), min_size=1, max_size=6))
def test_values_inside_their_documented_range_resolve_and_round_trip(pairs):
    raw = {}
    for name, v in pairs:
        if name in CROSS:          # cross-key constraints are tested explicitly elsewhere
            continue
        sec = raw
        parts = name.split(".")
        for p in parts[:-1]:
            sec = sec.setdefault(p, {})
        sec[parts[-1]] = v
    cfg = resolve(raw)
    assert resolve(yaml.safe_load(dump_config(cfg))) == cfg


@settings(max_examples=300, deadline=None)
@given(key_and_invalid())
def test_values_outside_their_range_raise_one_line_naming_the_key(pair):
    name, v = pair
    try:
        resolve(_nest(name, v), where="f.yaml")
    except ConfigError as e:
        msg = str(e)
        assert msg.startswith(f"f.yaml: {name}"), msg
        assert "\n" not in msg
    else:
        raise AssertionError(f"{name}={v!r} was accepted")


@settings(max_examples=100, deadline=None)
@given(st.text(alphabet=st.characters(codec="utf-8"), max_size=12).filter(
    lambda s: s not in {n.split(".")[0] for n, _ in all_keys()}))
def test_unknown_top_level_keys_are_rejected(name):
    try:
        resolve({name: 1}, where="f.yaml")
    except ConfigError as e:
        assert "unknown key" in str(e) or "mapping" in str(e)
    else:
        raise AssertionError(name)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=200) | st.text(max_size=200).map(str.encode)
       | st.lists(key_and_valid() | key_and_invalid(), max_size=4).map(
           lambda ps: yaml.safe_dump({n.split(".")[0]: _nest(".".join(n.split(".")[1:]), v)
                                      if "." in n else v for n, v in ps}).encode()))
def test_the_cli_never_shows_a_traceback_for_any_config_file(tmp_path_factory, content):
    """`mmc config FILE`: exit 0 (valid) or 2 with one line on stderr (invalid)."""
    p = tmp_path_factory.mktemp("cfg") / "c.yaml"
    p.write_bytes(content)
    r = CliRunner().invoke(main, ["config", str(p)])
    assert r.exit_code in (0, 2), (r.exit_code, r.output, r.exception)
    if r.exit_code == 2:
        assert len(r.stderr.strip().splitlines()) == 1 and str(p) in r.stderr
    assert r.exception is None or isinstance(r.exception, SystemExit)
