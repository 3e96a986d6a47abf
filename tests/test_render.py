"""Figures drawn on two cores (a forked child) are the same PNG bytes as drawn in one process; a
failing child's share is drawn again here; a multi-threaded caller never forks."""
from __future__ import annotations

import os
import threading

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from slosh_ocp import parallel  # noqa: E402
from slosh_ocp.output import render  # noqa: E402

PARENT = os.getpid()


def _figure(name: str) -> plt.Figure:
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot([0, 1, 2], [0, len(name), 1])
    ax.set_title(name)
    return fig


def _serial(names: list[str]) -> dict[str, bytes]:
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(parallel.SERIAL_ENV, "1")
        assert not parallel.can_fork()
        return render.render_pngs(_figure, names)


@pytest.mark.skipif(not parallel.can_fork(), reason="forking is used only on Linux with more than one core")
def test_forked_figures_equal_the_serial_ones_in_order() -> None:
    names = ["a.png", "bb.png", "ccc.png", "dddd.png", "e.png"]
    forked = render.render_pngs(_figure, names)
    assert list(forked) == names
    assert forked == _serial(names)
    assert all(png.startswith(b"\x89PNG") for png in forked.values())


@pytest.mark.skipif(not parallel.can_fork(), reason="forking is used only on Linux with more than one core")
def test_a_failing_child_share_is_drawn_here() -> None:
    drawn_here = []

    def flaky(name: str) -> plt.Figure:
        if os.getpid() != PARENT:
            raise RuntimeError("the child fails")
        drawn_here.append(name)
        return _figure(name)

    names = ["a.png", "bb.png", "ccc.png"]
    assert render.render_pngs(flaky, names) == _serial(names)
    assert sorted(drawn_here) == names  # the child's share (a, ccc) again, then this process's (bb)


def test_a_threaded_caller_draws_everything_itself() -> None:
    stop = threading.Event()
    worker = threading.Thread(target=stop.wait)
    worker.start()
    try:
        assert not parallel.can_fork()
        pids = []

        def draw(name: str) -> plt.Figure:
            pids.append(os.getpid())
            return _figure(name)

        render.render_pngs(draw, ["a.png", "bb.png"])
        assert pids == [PARENT, PARENT]
    finally:
        stop.set()
        worker.join()
