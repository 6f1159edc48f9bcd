# Parametric constants (pneumatics.md section 5), nested under params:
params:
  c2: -0.031
  c3: 15.0
  c4: 1700.0
  c5: 0
  c6: 0
  c7: 55.0
  c8: 0.19
  c9: 3.2
  cg: 0.08
