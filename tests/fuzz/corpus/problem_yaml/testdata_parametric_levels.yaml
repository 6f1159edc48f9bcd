# A parametric chamber tracking explicit pressure levels, with both path constraints,
# its constants read from a separate (identified) params file.
problem: chamber-steps
name: levels-study
model:
  kind: parametric
  params_file: params/fit_5cm3.yaml   # relative to this file's directory
  params: {c9: 3.5}                   # overrides the params file
  volume_cm3: 6.5
horizon: {N: 80, dt: 0.005, t0: 0.1}
reference:
  kind: levels
  times_s: [0.0, 0.15, 0.3]
  levels_kPa: [200, 450, 300]
cost: {penalty: quadratic, alpha_w: 1.0e-3}
bounds: {u_min: -1.0, u_max: 1.0}
constraints: {p_max_kPa: 560, du_max: 0.4}
