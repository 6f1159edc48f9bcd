# relative problem files resolve against the study file's directory
name: files
problems: [my_problem.yaml, /nonexistent/abs.yaml, chamber-sine]
solvers: [ilqg]
