# Thin-plate chamber integrated by CVODES, a steps reference and custom valve/gas values.
problem: chamber-thinplate
model:
  kind: thinplate
  integrator: cvodes
  rtol: 1.0e-7
  atol: 1.0e-2
  volume_cm3: 4.0
  thinplate:
    a_seal: 2.0e-9
    delta: 0.004
    valve: {a_max: 7.5e-7, a_leak: 1.0e-10, b: 1.0, k: 2.6, u0: 0.38}
    gas: {kappa: 1.4, R: 8.314, M: 0.029, T: 296.0, C: 0.7, Z: 0.99}
horizon: {N: 40, dt: 0.005}
reference: {kind: steps, low_kPa: 200, high_kPa: 500, hold_s: 0.05, seed: 7}
bounds: {u_min: -1.5, u_max: 1.5}
