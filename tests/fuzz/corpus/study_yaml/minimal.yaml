problems: [joint-1dof]
solvers: [alddp]
