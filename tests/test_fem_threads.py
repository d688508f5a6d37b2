"""The FE's thread count: MMC_THREADS, make -jN, the process's cores; and the limit held."""
import os

import pytest

from meso_macro.fem.threads import ENV, limit_threads, thread_count


def _cores():
    return len(os.sched_getaffinity(0))


def test_mmc_threads_decides_the_thread_count_over_everything_else():
    """MMC_THREADS=3 gives 3 whatever MAKEFLAGS says (a sweep passes each job its share)."""
    assert thread_count({ENV: "3", "MAKEFLAGS": "-j8"}) == 3


@pytest.mark.parametrize("flags, jobs", [(" -j2 --jobserver-auth=3,4", 2), ("--jobs=4", 4),
                                         ("-j 2", 2), ("", 1), ("-k", 1)])
def test_make_jobs_divide_the_cores_among_the_jobs(flags, jobs):
    """Without MMC_THREADS, `make -jN` (MAKEFLAGS) gives max(1, cores // N): two jobs of
    `make -j2` on 2 cores get one thread each."""
    assert thread_count({"MAKEFLAGS": flags}) == max(1, _cores() // jobs)


@pytest.mark.parametrize("bad", ["0", "-1", "two", "1.5"])
def test_a_bad_mmc_threads_is_refused_naming_the_variable(bad):
    """Only positive integers are thread counts."""
    with pytest.raises(ValueError, match=ENV):
        thread_count({ENV: bad})


def test_the_limit_holds_every_blas_library_and_numba_and_is_undone_after():
    """Inside limit_threads(1) every BLAS/OpenMP pool threadpoolctl sees (NumPy's, SciPy's and
    the system OpenBLAS that CHOLMOD links) and numba run one thread; after it, the previous
    counts are back."""
    import numba
    import numpy  # noqa: F401  (loads its BLAS)
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_info

    before = {d["filepath"]: d["num_threads"] for d in threadpool_info()}
    numba_before = numba.get_num_threads()
    with limit_threads(1) as n:
        assert n == 1
        assert all(d["num_threads"] == 1 for d in threadpool_info())
        assert numba.get_num_threads() == 1
    after = {d["filepath"]: d["num_threads"] for d in threadpool_info()}
    assert {k: after[k] for k in before} == before      # (numba may have loaded OpenMP since)
    assert numba.get_num_threads() == numba_before


def test_mmc_fem_with_a_bad_mmc_threads_exits_2_naming_it_and_writes_nothing(tmp_path):
    """`MMC_THREADS=0 mmc fem ...`: exit code 2, one line naming MMC_THREADS, no artifact."""
    from pathlib import Path

    from click.testing import CliRunner

    from meso_macro.cli import main

    cfg = Path(__file__).resolve().parents[1] / "configs" / "quick.yaml"
    out = tmp_path / "fem.h5"
    r = CliRunner().invoke(main, ["fem", str(cfg), "--set", "fem.law.type=coulomb", "-o",
                                  str(out), "-q"], env={ENV: "0"})
    assert r.exit_code == 2, r.output
    assert ENV in r.output and "Traceback" not in r.output
    assert not out.exists()
