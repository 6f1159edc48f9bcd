# The antagonistic joint tracking angle steps (angles in rad: the _rad keys).
problem: joint-1dof
model:
  substeps: 6
  joint: {inertia: 6.0e-4, b_j: 0.02, th_max: 0.5}
x0: {p_kPa: 300, th: 0.05, th_dot: 0.0}
reference: {kind: steps, low_rad: -0.3, high_rad: 0.3, hold_s: 0.25, seed: 3}
cost: {alpha_th: 20.0, alpha_cc: 2.0e-3}
