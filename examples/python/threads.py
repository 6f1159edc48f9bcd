"""Two solves in two threads against one: the wall-time ratio of the GIL release.

A figure, not a test: run it on an idle machine with two free cores
(`/usr/bin/python3 examples/python/threads.py`). 1.0x means the two solves
overlapped completely; 2.0x means they ran one after the other.
"""
import os
import statistics
import threading
import time

import pneuma

HAND = pneuma.Problem.from_dict({"problem": "hand-40", "horizon": {"N": 400}})
SETTINGS = {"max_iterations": 50}
REPEATS = 5


def one():
    pneuma.solve(HAND, "boxddp", settings=SETTINGS)


def wall(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def two_in_parallel():
    threads = [threading.Thread(target=one) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()


one()  # warm caches
ratios = [wall(two_in_parallel) / wall(one) for _ in range(REPEATS)]
print(f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}: two solves in two threads take "
      f"{statistics.median(ratios):.2f}x one solve (median of {REPEATS}, "
      f"spread {min(ratios):.2f}-{max(ratios):.2f}x; 1.0x = full overlap, 2.0x = serialized)")
