# Pneuma problem file (spec problems.md section 5), written by ProblemConfigToYaml:
# every key is spelled out so that the study can be repeated exactly.
problem: hand-40
name: "hand-40"
description: "40 independent parametric actuators with seeded sine/random references (separable)"
model:
  kind: parametric
  params: {c2: -0.033, c3: 15.21, c4: 1715.8, c5: 0, c6: 0, c7: 55.233, c8: 0.19238, c9: 3.2193, cg: 0.08124}
  integrator: rk4
  substeps: 10
  rtol: 1e-08
  atol: 0.01
  thinplate:
    a_seal: 0
    delta: 0.005
    valve: {a_max: 8e-07, a_leak: 1e-10, b: 1, k: 2.5, u0: 0.4}
    gas: {kappa: 1.4, R: 8.314, M: 0.029, T: 293.15, C: 0.72, Z: 0.99}
  joint: {area: 6.8e-05, r_p: 0.01, l_mid: 0.01875, v_dead: 2e-06, inertia: 0.0005, b_j: 0.01, k_j: 0.05, th_max: 0.5}
supply: {pc_kPa: 620, pr_kPa: 101.325}
horizon: {N: 100, dt: 0.005, t0: 0}
x0: {p_kPa: 101.325, w: 0, th: 0, th_dot: 0}
cost:
  alpha_p: 1
  alpha_u: 0.0001
  alpha_w: 0.0001
  penalty: quadratic
  eps_p: 0.001
  eps_u: 0.01
  udes: 0
  alpha_th: 10
  alpha_cc: 0.001
bounds: {u_min: -2, u_max: 2}
hand: {n_act: 40, seed: 40}
