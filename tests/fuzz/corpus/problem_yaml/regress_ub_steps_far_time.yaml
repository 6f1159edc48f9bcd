problem: chamber-steps
horizon: {t0: 1.0e11, N: 3}
reference: {hold_s: 1.0e-9}
