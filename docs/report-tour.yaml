# The report tour (docs/report-tour.md): a closed-loop weight sweep on
# chamber-sine, 3 x 3 grid, 2 s of simulated rig per entry.
name: report-tour
problems: [chamber-sine]
solvers: [boxddp]
repeat: 1
modes: [closed_loop]
sweep:
  cost.alpha_u: [1.0e-5, 1.0e-4, 1.0e-3]
  cost.alpha_w: [0.0, 1.0e-4, 1.0e-3]
closed_loop: {duration_s: 2.0, settle_s: 0.25, latency: measured, plant: rig}
