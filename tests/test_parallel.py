"""Work split over the cores by fork: the same results in the same order as in one process; a
failing or dying worker's work is done again here; the parametric series built over the cores is
bit for bit the serial one."""
from __future__ import annotations

import os

import pytest
from test_cache import G, assert_identical, one_tank

from slosh_ocp import cache, parallel
from slosh_ocp.model import parametric

PARENT = os.getpid()
forks = pytest.mark.skipif(not parallel.can_fork(), reason="fork is used only on Linux with more than one core, "
                           "from a single-threaded process")


@forks
def test_fork_map_keeps_the_order_and_runs_in_other_processes() -> None:
    out = parallel.fork_map(lambda k: (k * k, os.getpid()), range(7))
    assert [v for v, _ in out] == [k * k for k in range(7)]
    assert any(pid != PARENT for _, pid in out)


@forks
@pytest.mark.parametrize("failure", ["raises", "dies"])
def test_a_failed_worker_is_done_again_here(failure) -> None:
    def task(k: int) -> tuple[int, int]:
        if os.getpid() != PARENT:
            if failure == "raises":
                raise RuntimeError("a worker fails")
            os._exit(3)
        return k + 1, os.getpid()

    assert parallel.fork_map(task, range(4)) == [(k + 1, PARENT) for k in range(4)]


def test_serial_when_asked(monkeypatch) -> None:
    monkeypatch.setenv(parallel.SERIAL_ENV, "1")
    assert not parallel.can_fork()
    assert parallel.fork_map(lambda k: os.getpid(), range(3)) == [PARENT] * 3


@forks
def test_the_series_over_the_cores_is_the_serial_one(tmp_path, monkeypatch) -> None:
    """One tank over a fill range and a g box (a build task per g): forked and serial builds agree bit for bit."""
    box, cfg, built = (0.9 * G, 1.1 * G), one_tank(), {}
    for mode in ("0", "1"):
        monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / mode))
        monkeypatch.setenv(parallel.SERIAL_ENV, mode)
        monkeypatch.setattr(parametric, "_SERIES", {})
        built[mode] = parametric.tank_series(cfg, 0, box)
    assert built["0"].nodes[1] > 1  # g is an axis of the series: several tasks
    assert_identical(built["0"], built["1"])
