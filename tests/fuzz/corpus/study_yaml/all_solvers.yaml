name: default
problems: [chamber-sine, chamber-steps, chamber-random, chamber-thinplate, muscle-moving, joint-1dof, hand-40]
solvers: [ilqg, boxddp, alddp, ipopt-ms, ipopt-dircol]
repeat: 1
rule: realtime:5
settings:
  ilqg: {tolerance: 1.0e-8, time_limit_s: 2}
  alddp: {max_iterations: 50, threads: 2, separable: blocks}
  ipopt-dircol: {verbosity: 0}
