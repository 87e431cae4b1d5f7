"""Ctrl-C during a solve stops it at its next SQP iteration and raises
``KeyboardInterrupt``, instead of running to the end with the GIL released."""

import _thread
import signal
import threading
import time

import numpy as np
import pytest

import vmc


def slow_rosenbrock(x):
    """Rosenbrock in 8 dimensions, 20 ms per evaluation: with central
    differences one iteration takes a third of a second, and the solve
    (49 iterations) far longer than the 0.3 s before the signal."""
    time.sleep(0.02)
    return float(np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2))


def test_ctrl_c_interrupts_minimize_promptly():
    # Python's own Ctrl-C handler, whatever an earlier test (a Dask cluster)
    # left installed
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, _thread.interrupt_main)
    start = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            vmc.minimize(
                slow_rosenbrock,
                np.full(8, -1.2),
                options={"maxiter": 1_000_000, "tol": 1e-300, "max_time": 600.0},
            )
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    elapsed = time.perf_counter() - start
    # the iteration running at the signal finishes first (0.34 s); the poll is 50 ms
    assert elapsed < 5.0, elapsed


def test_a_solve_without_a_signal_is_unchanged():
    r = vmc.minimize(lambda x: float((x[0] - 1.0) ** 2 + (x[1] + 2.0) ** 2), [0.0, 0.0])
    assert r.success and np.allclose(r.x, [1.0, -2.0], atol=1e-6)


def test_interrupted_is_a_status():
    assert vmc.Status.INTERRUPTED == "Interrupted"
    assert "Interrupted" in vmc._vmc.STATUS_NAMES


def test_the_multistart_tail_is_an_option_with_a_named_error():
    problem = vmc.scenarios.robot(1)
    off = vmc.solve(problem, vmc.Bvmc(), nodes=15, multistart=4, options={"multistart_tail": None})
    assert all(a["status"] != "Interrupted" for a in off.attempts)
    with pytest.raises(vmc.InvalidInputError) as err:
        vmc.solve(problem, vmc.Bvmc(), nodes=15, options={"multistart_tail": 0.5})
    assert err.value.field == "multistart_tail"
