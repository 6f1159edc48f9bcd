name: t-sweep
problems: [chamber-sine]
solvers: [boxddp]
repeat: 1
modes: [open_loop, closed_loop]
sweep:
  horizon.N: [25, 50]
  cost.alpha_u: [1.0e-4, 1.0e-3]
closed_loop: {duration_s: 0.5, settle_s: 0.1, latency: "0", plant: rig}
