# The example of spec problems.md section 5, verbatim.
problem: chamber-sine          # a shipped problem to start from; keys below override it
model:
  kind: parametric             # parametric | thinplate
  params: {c2: -0.0330, c3: 15.210, c4: 1715.8, c5: 0, c6: 0, c7: 55.233, c8: 0.19238, c9: 3.2193, cg: 0.08124}
  volume_cm3: 5.0
supply: {pc_kPa: 620, pr_kPa: 101.325}
horizon: {N: 100, dt: 0.005}
x0: {p_kPa: 101.325, w: 0.0}
reference: {kind: sine, offset_kPa: 350, amplitude_kPa: 150, freq_hz: 2.0, phase_rad: 0.0}
cost: {alpha_p: 1.0, alpha_u: 1.0e-4, alpha_w: 1.0e-4, penalty: smooth_abs, eps_p: 1.0e-3, eps_u: 1.0e-2, udes: 0.0}
bounds: {u_min: -2.0, u_max: 2.0}
