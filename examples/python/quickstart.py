"""Pneuma from Python: a problem from a dict, two solvers, a plot, a 2x2 sweep.

    /usr/bin/python3 examples/python/quickstart.py [OUT_DIR]

Writes OUT_DIR/quickstart.png (default: the current directory) and prints
the solves and the sweep's DataFrame.
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt

import pneuma

out_dir = sys.argv[1] if len(sys.argv) > 1 else "."

# A problem from a dict: the keys of a problem file (docs: the problem-file reference).
problem = pneuma.Problem.from_dict({
    "problem": "chamber-sine",
    "horizon": {"N": 120, "dt": 0.005},
    "reference": {"offset_kPa": 300, "amplitude_kPa": 120, "freq_hz": 3.0},
    "cost": {"alpha_u": 1e-3},
})
print(problem, "x0 =", problem.x0)

# Two backends on the same problem.
results = {name: pneuma.solve(problem, name) for name in ("boxddp", "ipopt-ms")}
for name, r in results.items():
    print(f"{name:9s} {r.status:10s} J = {r.cost:.10g}  {r.iterations:3d} iterations  {r.solve_time_s * 1e3:7.1f} ms")

# u and p of both, with the desired pressure.
fig, (ax_p, ax_u) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
t = problem.times
ax_p.plot(t, problem.pdes_kPa[:, 0], "k--", label="p_des")
for name, r in results.items():
    ax_p.plot(t, r.p_kPa[:, 0], label=name)
    ax_u.step(t[:-1], r.u[:, 0], where="post", label=name)
ax_p.set_ylabel("p [kPa]")
ax_u.set_ylabel("u [V]")
ax_u.set_xlabel("t [s]")
ax_p.legend()
fig.tight_layout()
png = os.path.join(out_dir, "quickstart.png")
fig.savefig(png, dpi=100)
print("wrote", png)

# A 2x2 sweep over the horizon and the command weight, as a DataFrame.
records = pneuma.sweep({
    "problems": ["chamber-sine"],
    "solvers": ["boxddp"],
    "repeat": 1,
    "sweep": {"horizon.N": [60, 120], "cost.alpha_u": [1e-4, 1e-2]},
}, jobs=2)
df = pneuma.to_dataframe(records)
print(df[["grid.horizon.N", "grid.cost.alpha_u", "status", "cost", "iterations"]].sort_values(
    ["grid.horizon.N", "grid.cost.alpha_u"]).to_string(index=False))
