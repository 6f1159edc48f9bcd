name: my-study
problems: [chamber-sine, chamber-steps]
solvers: [boxddp, ipopt-ms]
repeat: 3
rule: best-cost
settings: {boxddp: {max_iterations: 100}}
