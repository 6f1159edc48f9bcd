"""MPC in simulated time: the same controller against the planning model and the simulated rig.

    /usr/bin/python3 examples/python/closed_loop.py [OUT_DIR]

Writes OUT_DIR/closed_loop.png (default: the current directory) and prints
each run's tracking and compute metrics.
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import pneuma

out_dir = sys.argv[1] if len(sys.argv) > 1 else "."
problem = pneuma.Problem.from_dict({"problem": "chamber-steps", "horizon": {"N": 40}})

fig, (ax_p, ax_u) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
for plant in ("model", "rig"):
    run = pneuma.closed_loop(problem, "boxddp", plant=plant, duration_s=2.0, latency="measured")
    m = run["metrics"]
    print(f"{m['plant']:15s} rmse {m['rmse_kPa']:6.2f} kPa  max {m['max_error_kPa']:6.1f} kPa  "
          f"plan p50 {m['compute_ms_p50']:.2f} ms  deadline misses {m['deadline_misses']}")
    ax_p.plot(run["t"], run["p_kPa"][:, 0], label=m["plant"])
    ax_u.plot(run["t"], run["u"][:, 0], label=m["plant"])
ax_p.plot(run["t"], run["pdes_kPa"][:, 0], "k--", label="p_des")
ax_p.set_ylabel("p [kPa]")
ax_u.set_ylabel("u [V]")
ax_u.set_xlabel("t [s]")
ax_p.legend()
fig.tight_layout()
png = os.path.join(out_dir, "closed_loop.png")
fig.savefig(png, dpi=100)
print("wrote", png)
