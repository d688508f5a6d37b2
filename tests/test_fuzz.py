"""The fuzz harness (tests/fuzz.py) over the four shipped scans and the quick scene's artifacts.

Every mutated file (truncated to 64 points, seeded byte flips, swapped extensions, empty) read
by mmc exits 0 or exits 2 with exactly one line, with no traceback and no partial or temporary
file left.  ``MMC_FUZZ_FLIPS`` sets the number of byte-flip cases per file (default 3).
"""

import os

import pytest

import fuzz

FLIPS = int(os.environ.get("MMC_FUZZ_FLIPS", "3"))


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    return fuzz.quick_artifacts(tmp_path_factory.mktemp("quick"))


def test_every_mutated_scan_exits_0_or_2_with_one_line_and_leaves_no_partial_file(tmp_path):
    """4 scans x (truncated, empty, 3 swapped extensions, FLIPS flips): no case fails; the
    truncated and empty files are refused (exit 2)."""
    out = fuzz.run_scans(tmp_path, seed=0, flips=FLIPS)
    c = fuzz.counts(out)
    assert c["cases"] == 4 * (5 + FLIPS)
    assert c["failed"] == 0, c["failures"]
    refused = {o.name for o in out if o.code == 2}
    assert all(f"{s}:truncated" in refused and f"{s}:empty" in refused for s in fuzz.SCANS)


def test_every_mutated_artifact_exits_0_or_2_with_one_line_and_leaves_no_partial_file(
        tmp_path, quick):
    """nft.h5, fit.h5, fem.h5 x (truncated at 64 float64 and at half, empty, FLIPS flips),
    each read by its downstream stage or ``mmc info``: no case fails, and every truncated or
    empty artifact is refused."""
    artifacts, cfg = quick
    out = fuzz.run_artifacts(tmp_path, artifacts, cfg, seed=0, flips=FLIPS)
    c = fuzz.counts(out)
    assert c["failed"] == 0, c["failures"]
    assert all(o.code == 2 for o in out if "truncated" in o.name or "empty" in o.name)
