"""The GIL is released while solving: threads solve at the same time."""
import sys
import threading

import pytest

import pneuma

# A solve of some tens of ms: long enough that the threads overlap.
HAND = {"problem": "hand-40", "horizon": {"N": 400}}
SETTINGS = {"max_iterations": 50}


@pytest.fixture(scope="module")
def hand():
    return pneuma.Problem.from_dict(HAND)


def test_python_runs_while_a_solve_runs(hand):
    """Another thread takes the GIL while a solve runs: the solve released it.

    No clock is read. The switch interval is set far beyond the test's length,
    so the worker thread never hands the GIL over on its own: the main thread,
    woken by `entered`, can only run before the solve returns if the solve
    released the GIL. Held, the worker would finish the solve first and the
    main thread would find `finished` set.
    """
    entered = threading.Event()
    state = {"finished": False, "seen_during_solve": None, "status": None}

    def worker():
        entered.set()
        state["status"] = pneuma.solve(hand, "boxddp", settings=SETTINGS).status
        state["finished"] = True

    old = sys.getswitchinterval()
    sys.setswitchinterval(60.0)
    try:
        t = threading.Thread(target=worker)
        t.start()
        entered.wait()
        state["seen_during_solve"] = not state["finished"]
        t.join()
    finally:
        sys.setswitchinterval(old)
    assert state["status"] == "converged"
    assert state["seen_during_solve"], "the main thread ran only after the solve returned: the GIL was held"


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
