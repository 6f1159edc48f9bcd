"""The GIL is released while solving: threads solve at the same time."""
import os
import threading
import time

import pytest

import pneuma

# Long enough (a few hundred ms) that scheduling noise is small against it.
HAND = {"problem": "hand-40", "horizon": {"N": 400}}
SETTINGS = {"max_iterations": 50}


@pytest.fixture(scope="module")
def hand():
    return pneuma.Problem.from_dict(HAND)


def test_python_runs_while_a_solve_runs(hand):
    """A Python thread keeps running during the solve: the GIL is not held by it.

    With the GIL held, the ticker's timestamps would show a gap as long as the
    solve; released, its longest gap is a scheduling slice.
    """
    stamps = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            stamps.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=ticker)
    t.start()
    time.sleep(0.02)
    start = time.perf_counter()
    r = pneuma.solve(hand, "boxddp", settings=SETTINGS)
    end = time.perf_counter()
    stop.set()
    t.join()
    inside = [s for s in stamps if start <= s <= end]
    duration = end - start
    assert r.status == "converged"
    if duration < 0.05:
        pytest.skip(f"the solve took {duration * 1e3:.1f} ms: too short to tell a held GIL from scheduling")
    gaps = [b - a for a, b in zip([start] + inside, inside + [end])]
    assert max(gaps) < 0.5 * duration, (max(gaps), duration)


def test_threads_give_the_sequential_results(hand):
    expected = pneuma.solve(hand, "boxddp", settings=SETTINGS).cost
    costs = [None] * 3

    def work(i):
        costs[i] = pneuma.solve(hand, "boxddp", settings=SETTINGS).cost

    threads = [threading.Thread(target=work, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert costs == [expected] * 3


def test_two_threads_overlap_in_wall_time(hand):
    """Two solves in two threads take about as long as one on two free cores.

    Measured only on an unloaded machine with 2+ cores; the bound (1.6x one
    solve, where serialized solves take 2x) is generous.
    """
    cores = os.cpu_count() or 1
    if cores < 2:
        pytest.skip("needs two cores")
    if os.getloadavg()[0] > 0.5 * cores:
        pytest.skip(f"machine loaded (load {os.getloadavg()[0]:.1f} on {cores} cores): wall times say nothing")

    def one():
        pneuma.solve(hand, "boxddp", settings=SETTINGS)

    one()  # warm caches
    t0 = time.perf_counter()
    one()
    single = time.perf_counter() - t0
    threads = [threading.Thread(target=one) for _ in range(2)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    both = time.perf_counter() - t0
    print(f"one solve {single:.3f} s, two in parallel {both:.3f} s ({both / single:.2f}x)")
    assert both < 1.6 * single
