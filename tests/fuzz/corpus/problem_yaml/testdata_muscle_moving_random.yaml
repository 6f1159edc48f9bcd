# The moving muscle with its own stroke, tracking a low-passed random reference.
problem: muscle-moving
model:
  substeps: 12
  motion: {base_cm3: 2.5, l_amp_mm: 10.0, freq_hz: 0.8}
reference: {kind: random, low_kPa: 180, high_kPa: 520, hold_s: 0.2, cutoff_hz: 4.0, seed: 11}
cost: {penalty: smooth_abs, eps_p: 2.0e-3}
