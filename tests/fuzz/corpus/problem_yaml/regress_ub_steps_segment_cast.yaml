problem: chamber-steps
reference: {hold_s: 1.0e-300}
